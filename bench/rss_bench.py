"""Memory over a long real-time run (issue 10, point 5): RSS of plant_sim and adaptive_controller.

``python bench/rss_bench.py [--duration-s 600] [--rates 61.03,1000] [--json OUT]`` runs, for each
plant publish rate, plant_sim (real time) + adaptive_controller (timer trigger, 61.03 Hz) in closed
loop for ``--duration-s`` and samples VmRSS of both processes from /proc every ``--sample-s``.
"Start" is the first sample after ``--warmup-s`` (imports, DDS discovery and the first maneuver's
allocations are done by then); "end" the last one.  Target: growth under 1 MB per process.
Needs `source scripts/env.sh`, a built workspace and $ROS_DOMAIN_ID (scripts/bench.sh sets them).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH))

from common import CTL_CFG, EXP_CFG, EXPERIMENT, PLANT_CFG, exe, log, machine, start, stop  # noqa: E402

TARGET_MB = 1.0


def rss_kb(pid: int) -> int:
    """Resident set size of ``pid``, kB (VmRSS in /proc/<pid>/status)."""
    with open(f'/proc/{pid}/status') as fh:
        for line in fh:
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    raise RuntimeError(f'no VmRSS for pid {pid}')


def run_one(rate_hz: float, duration_s: float, warmup_s: float, sample_s: float, work: Path) -> dict:
    """One closed-loop run at plant publish rate ``rate_hz`` (Hz); RSS in MB (MiB: kB / 1024)."""
    work.mkdir(parents=True, exist_ok=True)
    exp = EXP_CFG / f'{EXPERIMENT}.yaml'
    ctl = start([exe('wdm_controller', 'adaptive_controller'), '--ros-args',
                 '--params-file', CTL_CFG / 'adaptive_controller.yaml', '--params-file', exp,
                 '-p', 'trigger:=timer', '-p', 'use_sim_time:=false'], work / 'controller.log')
    plant = start([exe('wdm_plant_sim', 'plant_sim'), '--ros-args',
                   '--params-file', PLANT_CFG / 'plant_sim.yaml', '--params-file', exp,
                   '-p', 'lockstep:=false', '-p', f'publish_rate_hz:={rate_hz}'], work / 'plant.log')
    procs = {'plant_sim': plant, 'adaptive_controller': ctl}
    samples = {name: [] for name in procs}
    t0 = time.monotonic()
    try:
        next_t = t0
        while time.monotonic() - t0 < warmup_s + duration_s:
            for name, p in procs.items():
                if p.poll() is not None:
                    raise RuntimeError(f'{name} exited with {p.returncode} after '
                                       f'{time.monotonic() - t0:.0f} s; see {work}/*.log')
            t = time.monotonic() - t0
            if t >= warmup_s:
                for name, p in procs.items():
                    samples[name].append((round(t - warmup_s, 1), rss_kb(p.pid)))
            next_t += sample_s if t >= warmup_s else min(sample_s, warmup_s)
            time.sleep(max(0.0, min(next_t, t0 + warmup_s + duration_s) - time.monotonic()))
        for name, p in procs.items():                      # the end sample, at warm-up + duration
            samples[name].append((round(time.monotonic() - t0 - warmup_s, 1), rss_kb(p.pid)))
    finally:
        codes = stop(procs.values())
    out = {'plant_rate_hz': rate_hz, 'duration_s': duration_s, 'warmup_s': warmup_s, 'exit_codes': codes}
    for name, s in samples.items():
        start_mb, end_mb = s[0][1] / 1024.0, s[-1][1] / 1024.0
        out[name] = {'rss_start_mb': round(start_mb, 2), 'rss_end_mb': round(end_mb, 2),
                     'growth_mb': round(end_mb - start_mb, 2), 'rss_max_mb': round(max(v for _, v in s) / 1024.0, 2),
                     'span_s': s[-1][0] - s[0][0], 'samples_kb': s}
        late = [v for t, v in s if t >= 60.0]             # a first-minute step is warm-up (queues filling)
        out[name]['growth_after_60s_mb'] = round((late[-1] - late[0]) / 1024.0, 2) if len(late) > 1 else None
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--duration-s', type=float, default=600.0, help='measured run length per rate, s')
    ap.add_argument('--warmup-s', type=float, default=20.0, help='before the start sample, s')
    ap.add_argument('--sample-s', type=float, default=10.0, help='RSS sampling period, s')
    ap.add_argument('--rates', default='61.03,1000', help='plant publish rates, Hz (comma-separated)')
    ap.add_argument('--work', default='/tmp/wdm_rss_bench', help='scratch directory (node logs)')
    ap.add_argument('--json', help='write the results here')
    args = ap.parse_args(argv)
    res = {'machine': machine(), 'target_growth_mb': TARGET_MB, 'runs': []}
    ok = True
    for rate in [float(r) for r in args.rates.split(',') if r]:
        log(f'rss: plant {rate:g} Hz + controller 61.03 Hz for {args.duration_s:g} s (+{args.warmup_s:g} s warm-up)')
        run = run_one(rate, args.duration_s, args.warmup_s, args.sample_s, Path(args.work) / f'{rate:g}hz')
        res['runs'].append(run)
        for name in ('plant_sim', 'adaptive_controller'):
            r = run[name]
            verdict = 'ok' if r['growth_mb'] < TARGET_MB else 'OVER TARGET'
            ok &= r['growth_mb'] < TARGET_MB
            late = '' if r['growth_after_60s_mb'] is None else f'; from 60 s on {r["growth_after_60s_mb"]:+.2f} MB'
            print(f'  plant {rate:7g} Hz  {name:20s} RSS {r["rss_start_mb"]:7.2f} -> {r["rss_end_mb"]:7.2f} MB '
                  f'over {r["span_s"]:.0f} s: {r["growth_mb"]:+.2f} MB ({verdict}, target < {TARGET_MB:g} MB){late}',
                  flush=True)
        if args.json:
            Path(args.json).write_text(json.dumps(res, indent=1))
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
