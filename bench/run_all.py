"""Every benchmark of issue 6, one command: ``python bench/run_all.py [--quick]`` (scripts/bench.sh runs it).

Writes bench/results/<mode>_<UTC date-time>.json (and bench/results/latest_<mode>.json) after each
section, prints the table, and regenerates docs/benchmarks.md from the results (bench/report.py).
Needs `source scripts/env.sh`, a built workspace and $ROS_DOMAIN_ID (the nodes run on it).
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH))

import analysis_bench  # noqa: E402
import loop_bench  # noqa: E402
import rec_bench  # noqa: E402
import report  # noqa: E402
import sim_bench  # noqa: E402
from common import ROOT, log, machine, write_json  # noqa: E402

#: What each mode runs (seconds, counts, repeats).
PLANS = {
    'quick': {'loop_periods': 600, 'loop_repeats': 2, 'step_steps': 3000, 'step_repeats': 3,
              'sim_duration_s': 16.7, 'sim_repeats': 2, 'rec_61_s': 60.0, 'rec_1k_s': 20.0,
              'player_bag_s': 15.0, 'player_repeats': 2, 'analysis_s': 300.0, 'analysis_repeats': 2},
    'tiny': {'loop_periods': 150, 'loop_repeats': 1, 'step_steps': 500, 'step_repeats': 1,
             'sim_duration_s': 6.0, 'sim_repeats': 1, 'rec_61_s': 8.0, 'rec_1k_s': 5.0,
             'player_bag_s': 5.0, 'player_repeats': 1, 'analysis_s': 30.0, 'analysis_repeats': 1},
    'full': {'loop_periods': 3000, 'loop_repeats': 3, 'step_steps': 10000, 'step_repeats': 3,
             'sim_duration_s': 66.8, 'sim_repeats': 3, 'rec_61_s': 1800.0, 'rec_1k_s': 60.0,
             'player_bag_s': 30.0, 'player_repeats': 3, 'analysis_s': 1800.0, 'analysis_repeats': 2},
}
SECTIONS = ('loop', 'step', 'sim', 'analysis', 'player', 'recording')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--quick', action='store_true', help='short runs (about 10 minutes)')
    ap.add_argument('--sections', default=','.join(SECTIONS), help=f'subset of {",".join(SECTIONS)}')
    ap.add_argument('--smoke', action='store_true', help='one tiny measurement (the pytest smoke test)')
    ap.add_argument('--tiny', action='store_true', help='every section, minimal sizes (checks the pipeline)')
    ap.add_argument('--work', help='scratch directory (default: a temporary one, removed at the end)')
    ap.add_argument('--no-doc', action='store_true', help='do not rewrite docs/benchmarks.md')
    ap.add_argument('--resume', help='a results JSON of an interrupted run: run --sections into it (same plan)')
    args = ap.parse_args(argv)
    mode = 'tiny' if args.tiny else 'quick' if args.quick else 'full'
    plan = dict(PLANS[mode])
    if args.smoke:
        mode, args.no_doc = 'smoke', True
        plan.update(step_steps=200, step_repeats=1)
        args.sections = 'step'
    sections = [s for s in args.sections.split(',') if s]
    work = Path(args.work) if args.work else Path(tempfile.mkdtemp(prefix='wdm_bench_'))
    work.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime('%Y%m%d-%H%M%S', time.gmtime())
    out_json = ROOT / 'bench' / 'results' / f'{mode}_{stamp}.json'
    res = {'mode': mode, 'plan': plan, 'sections': sections, 'machine': machine(), 'started_utc': stamp}
    wall_before = 0.0
    if args.resume:
        out_json = Path(args.resume).resolve()
        res = json.loads(out_json.read_text())
        mode, plan = res['mode'], res['plan']
        wall_before = res.get('wall_s', 0.0)
        res.setdefault('resumed', []).append({'utc': stamp, 'sections': sections, 'machine': machine()})
        res['sections'] = sorted(set(res['sections']) | set(sections), key=SECTIONS.index)
    t_all = time.monotonic()

    def save():
        res['wall_s'] = wall_before + time.monotonic() - t_all
        if mode != 'smoke':
            write_json(out_json, res)
            write_json(out_json.parent / f'latest_{mode}.json', res)

    log(f'mode {mode}: sections {sections}; scratch {work}; results -> {out_json}')
    if 'loop' in sections:
        res['loop'] = loop_bench.run(list(loop_bench.MODES), plan['loop_periods'], plan['loop_repeats'],
                                     work / 'loop')
        save()
    if 'step' in sections:
        reps = [sim_bench.step_times(plan['step_steps']) for _ in range(plan['step_repeats'])]
        res['step'] = {'repeats': reps, 'n_steps': plan['step_steps']}
        for part in ('step_us', 'plant_advance_us'):
            for stat in ('p50', 'p99', 'max'):
                res['step'][f'{part[:-3]}_{stat}_us'] = float(np.median([r[part][stat] for r in reps]))
        save()
    if 'sim' in sections:
        res['sim'] = sim_bench.sim_speed(plan['sim_duration_s'], plan['sim_repeats'], work / 'sim')
        save()
    if 'analysis' in sections:
        res['analysis'] = analysis_bench.run(plan['analysis_s'], plan['analysis_repeats'], work / 'analysis')
        save()
    if 'player' in sections:
        br = rec_bench._bench_record()
        log(f"player: recording a {plan['player_bag_s']:g} s bag to play")
        made = br.one_run(plan['player_bag_s'], 61.03, work / 'player')
        bag = work / 'player' / f"bench_{int(plan['player_bag_s'])}s_61.03hz"
        res['player'] = rec_bench.player(bag, plan['player_repeats'], work / 'player')
        res['player']['bag_recording'] = made
        save()
    if 'recording' in sections:
        res['recording'] = rec_bench.recording(plan['rec_61_s'], plan['rec_1k_s'], work / 'recording')
        save()
    save()
    text = report.table(res)
    print(text)
    if not args.no_doc:
        report.write_doc(res, ROOT / 'docs' / 'benchmarks.md', out_json)
        log(f'wrote {ROOT / "docs" / "benchmarks.md"}')
    if not args.work:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
