"""Section 5 of issue 6: the recorder (published against recorded) and the player's timing.

Recorder: wdm_bags' own benchmark (ros2_ws/src/wdm_bags/bench/bench_record.py, imported, not copied):
the installed ``record`` beside the load generator ``wdm_bags.rig_publisher`` (the five rig topics,
reliable, rig QoS, every message numbered), then the bag read back: per topic published, recorded,
missing, duplicates, order.  Runs: all topics at 61.03 Hz for ``rec_61_s`` (1800 s in the full run),
and the encoder at 1 kHz (the others at 61.03 Hz) for ``rec_1k_s``.

Player: ``play --timing-log`` of a recorded bag (all rig topics), with the probe subscribed (so the
player publishes to a real reader); the error of every inter-message interval, |(wall_(i+1) - wall_i)
- (log_(i+1) - log_i)|, over the merged stream, beside the plain absolute-deadline loop ticking in
its own process at the same time (the machine's limit for a Python process sleeping to deadlines).
"""
from __future__ import annotations

import csv
import importlib.util
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Dict

import numpy as np
from common import PERIOD, WS, exe, log, pcts, start, stop
from timing_baselines import period_error_stats

BENCH = Path(__file__).resolve().parent


def _bench_record():
    path = WS / 'src' / 'wdm_bags' / 'bench' / 'bench_record.py'
    spec = importlib.util.spec_from_file_location('wdm_bags_bench_record', path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def recording(rec_61_s: float, rec_1k_s: float, work: Path) -> Dict:
    """Published vs recorded per topic, for the 61.03 Hz and the 1 kHz-encoder runs."""
    br = _bench_record()
    out = {}
    for key, dur, hz in (('rig_61hz', rec_61_s, 61.03), ('encoder_1khz', rec_1k_s, 1000.0)):
        log(f'recording: {dur:g} s, encoder {hz:g} Hz')
        r = br.one_run(dur, hz, work)
        r['total_published'] = sum(t['published'] for t in r['topics'].values())
        r['total_recorded'] = sum(t['recorded'] for t in r['topics'].values())
        r['total_missing'] = sum(t['missing'] for t in r['topics'].values())
        r['total_duplicates'] = sum(t['duplicates'] for t in r['topics'].values())
        r['all_in_order'] = all(t['in_order'] for t in r['topics'].values())
        r['bag'] = str(work / f'bench_{int(dur)}s_{hz:g}hz')
        out[key] = r
    return out


def player(bag: Path, repeats: int, work: Path) -> Dict:
    """Inter-message timing error of the player (ms), medians over repeats, beside the plain loop."""
    from wdm_bags.bagfile import BagReader
    reader = BagReader(bag)
    span_s = (reader.end_ns - reader.start_ns) / 1e9
    runs = []
    for rep in range(repeats):
        w = work / f'play_{rep}'
        w.mkdir(parents=True, exist_ok=True)
        dur = span_s + 4.0
        probe = start([sys.executable, BENCH / 'probe.py', '--duration', f'{dur + 4:.1f}', '--out',
                       w / 'probe.npz'], w / 'probe.log')
        time.sleep(1.5)
        n_anchor = int(span_s / PERIOD)
        anchor = subprocess.Popen([sys.executable, BENCH / 'timing_baselines.py', 'plain', '--n', str(n_anchor),
                                   '--out', str(w / 'anchor_plain.json')])
        t0 = time.monotonic()
        play = subprocess.run([exe('wdm_bags', 'play'), str(bag), '--timing-log', str(w / 'timing.csv'),
                               '--exclude-topics', '/rosout', '/parameter_events'],
                              capture_output=True, text=True, timeout=dur + 120)
        wall = time.monotonic() - t0
        anchor.wait(timeout=120)
        stop([probe])
        with open(w / 'timing.csv', encoding='utf-8') as fh:
            rows = [(int(r['log_time_ns']), int(r['wall_ns'])) for r in csv.DictReader(fh)]
        lt, wt = np.array(rows).T
        err_ms = np.abs(np.diff(wt) - np.diff(lt)) * 1e-6
        lateness_ms = ((wt - wt[0]) - (lt - lt[0])) * 1e-6    # against the bag's own timeline
        a = json.loads((w / 'anchor_plain.json').read_text())
        runs.append({'play_rc': play.returncode, 'messages': len(rows), 'wall_s': wall,
                     'interval_err_ms': pcts(err_ms), 'lateness_ms': pcts(np.abs(lateness_ms)),
                     'anchor_plain': period_error_stats(a['ticks_s'], a['period_s'])})
        log(f"  play #{rep + 1}: {len(rows)} msgs, interval error p99 {runs[-1]['interval_err_ms']['p99']:.3f} ms, "
            f"plain loop p99 {runs[-1]['anchor_plain']['p99_ms']:.3f} ms")
    med = lambda f: float(np.median([f(r) for r in runs]))  # noqa: E731
    return {'bag': str(bag), 'repeats': repeats, 'runs': runs,
            'interval_err_p50_ms': med(lambda r: r['interval_err_ms']['p50']),
            'interval_err_p99_ms': med(lambda r: r['interval_err_ms']['p99']),
            'interval_err_max_ms': med(lambda r: r['interval_err_ms']['max']),
            'lateness_p99_ms': med(lambda r: r['lateness_ms']['p99']),
            'plain_p99_ms': med(lambda r: r['anchor_plain']['p99_ms']),
            'ratio_p99': med(lambda r: r['interval_err_ms']['p99'] / r['anchor_plain']['p99_ms'])}
