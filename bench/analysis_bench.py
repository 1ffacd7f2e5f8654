"""Section 6 of issue 6: the comparison CLI on a long bag, wall time.

The bag: the headless batch runner's closed loop (delta_adaptive, ``duration`` simulated seconds, 30
minutes in the full run) written as a rosbag2/MCAP bag with wdm_bags' own writer
(wdm_bags.synthetic.SyntheticBag -> bagfile.BagWriter), every rig topic at every step, as a recording of
that run would hold them: /wdm/encoder, /wdm/wing_angle, /wdm/wing_cmd, /wdm/controller_state,
/wdm/estimates (5 messages per 1/61.03 s).  Then, in the same run: the installed ``compare`` on it
(report + plots, the default), ``compare --no-plots``, and the anchor: reading every message of the bag
with wdm_bags' BagReader (no decoding).
"""
from __future__ import annotations

import math
import subprocess
import time
from pathlib import Path
from typing import Dict

import ivp_baseline as ib
import numpy as np
from common import EXPERIMENT, exe, log

from wdm_core import batch


def make_bag(duration: float, bag: Path) -> Dict:
    """Write the batch run of ``duration`` s as a bag; returns counts and timings."""
    from wdm_bags.synthetic import RIG_QOS, SyntheticBag
    pv, cv = ib.configs(EXPERIMENT)
    t0 = time.perf_counter()
    res = batch.run(pv, cv, duration=duration, keep_rows=True)
    t_batch = time.perf_counter() - t0
    sb = SyntheticBag(bag, custom_data={'experiment': EXPERIMENT, 'made_by': 'bench/analysis_bench.py (batch runner)'})
    j_nom = res.estimates.get('j_nom', 0.109)
    t0 = time.perf_counter()
    for r in res.rows:
        t = r['stamp_ns'] * 1e-9
        sb.encoder(t, r['theta'], counts=int(round(r['theta'] / (2 * math.pi / 2048))))
        sb.wing_angle(t, r['phi_measured'])
        sb._write('/wdm/wing_cmd', 'wdm_msgs/msg/WingCommand', RIG_QOS, t, phi=r['phi'], xi=r['xi'],
                  saturated=bool(r['saturated']))
        sb.controller_state(t, r['theta_d'], r['theta'], int(r['cycle']), theta_d_dot=r['theta_d_dot'],
                            theta_d_ddot=r['theta_d_ddot'], theta_dot=r['theta_dot'], theta_ddot=r['theta_ddot'],
                            e1=r['e1'], xi=r['xi'], phi_cmd=r['phi_cmd'])
        sb.estimates(t, [r[c] for c in r if c.startswith('beta_')], r['inertia_ratio'],
                     inertia=r['inertia_ratio'] * j_nom)
    sb.close()
    t_write = time.perf_counter() - t0
    size = sum(p.stat().st_size for p in Path(bag).iterdir())
    return {'duration_s': duration, 'steps': len(res.rows), 'messages': 5 * len(res.rows), 'bag_bytes': size,
            'batch_wall_s': t_batch, 'write_wall_s': t_write}


def time_compare(bag: Path, out: Path, repeats: int) -> Dict:
    """Wall time of `compare BAG` (plots), `compare --no-plots`, and of reading every message (anchor)."""
    from wdm_bags.bagfile import BagReader
    res = {'compare_s': [], 'compare_no_plots_s': [], 'read_all_s': []}
    for rep in range(repeats):
        t0 = time.monotonic()
        n = sum(1 for _ in BagReader(bag).messages())
        res['read_all_s'].append(time.monotonic() - t0)
        for key, extra in (('compare_s', []), ('compare_no_plots_s', ['--no-plots'])):
            t0 = time.monotonic()
            p = subprocess.run([exe('wdm_bags', 'compare'), str(bag), '--out', str(out / f'{key}_{rep}'),
                                '--no-progress', *extra], capture_output=True, text=True, timeout=1800)
            res[key].append(time.monotonic() - t0)
            if p.returncode != 0:
                raise RuntimeError(f'compare failed ({p.returncode}): {p.stderr[-2000:]}')
        log(f"  compare #{rep + 1}: {res['compare_s'][-1]:.1f} s (no plots {res['compare_no_plots_s'][-1]:.1f} s, "
            f"read all {n} msgs {res['read_all_s'][-1]:.1f} s)")
    for key in list(res):
        res[key + '_median'] = float(np.median(res[key]))
    res['compare_over_read_all'] = res['compare_s_median'] / res['read_all_s_median']
    return res


def run(duration: float, repeats: int, work: Path) -> Dict:
    bag = work / f'batch_{int(duration)}s'
    log(f'analysis: writing a {duration:g} s batch-runner bag')
    made = make_bag(duration, bag)
    log(f"  {made['messages']} messages, {made['bag_bytes'] / 1e6:.1f} MB (batch {made['batch_wall_s']:.1f} s, "
        f"write {made['write_wall_s']:.1f} s)")
    return {'bag': made, **time_compare(bag, work, repeats)}


if __name__ == '__main__':
    import json
    print(json.dumps(run(120.0, 1, Path('/tmp/b15_an')), indent=1, default=float))
