"""`ros2 run wdm_bags summary RUN [--markdown] [--out DIR]`: the per-cycle summary of a recorded run, from its bag.

RUN is a run directory (``bags/<run>/``), a bag directory or an ``.mcap`` file (wdm_bags.runpath).  Prints the
batch runner's table (wdm_core.batch.format_summary: per-cycle RMS / max error in deg, saturated steps,
estimate updates, the estimates at each cycle's end, steady-state RMS and the time it is reached, as
wdm_core.metrics defines them) and writes ``summary.txt``, ``summary.json`` and, when the run has estimates,
``estimates.yaml`` (the final estimates; pass it to ``scripts/experiment.sh --warm``) into DIR (default: the run
directory, else the bag directory).  ``scripts/experiment.sh`` runs it at the end of every closed-loop run.
No ROS needed.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Optional, Sequence

from . import runpath
from .analysis import maneuver_period
from .bagfile import BagReader, McapError
from .export import read_tables


def summarize(bag: Path, skip_damaged: bool = False, period: Optional[float] = None):
    """(wdm_core.batch.BatchResult of the bag's run, the final estimates row as a dict or None, period (s),
    how the period was found).  Raises ValueError for a bag without /wdm/controller_state."""
    from wdm_core.batch import summarize_steps
    tables = read_tables(bag, skip_damaged)
    if 'controller_state' not in tables or not tables['controller_state'][1]:
        raise ValueError(f'{bag}: no /wdm/controller_state messages (is this a closed-loop run?)')
    head, rows = tables['controller_state']
    i_e, i_c = head.index('e'), head.index('maneuver_cycle')
    state = [(int(r[0]), float(r[i_e]), int(r[i_c])) for r in rows]
    est_head, est = tables.get('estimates', ([], []))
    betas = [i for i, h in enumerate(est_head) if h.startswith('beta_')]   # beta_<name> (wdm_core.basis)
    i_lam = est_head.index('inertia_ratio') if est else -1
    estimates = [(int(r[0]), [float(r[i]) for i in betas], float(r[i_lam])) for r in est]
    cmd_head, cmds = tables.get('wing_cmd', ([], []))
    saturated = [int(r[0]) for r in cmds if int(r[cmd_head.index('saturated')])]
    source = '--period-s'
    if period is None:
        t0 = state[0][0]
        period, source = maneuver_period(BagReader(bag, skip_damaged=skip_damaged).attachments,
                                         [(ns - t0) * 1e-9 for ns, _, _ in state], [c for _, _, c in state])
    if period is None:
        raise ValueError(f'{bag}: cannot tell the maneuver period (no trajectory preset in the run configuration, '
                         f'fewer than two cycle boundaries); give --period-s')
    last = dict(zip(est_head, est[-1])) if est else None
    names = [est_head[i][len('beta_'):] for i in betas]
    return summarize_steps(state, estimates, saturated, period, names), last, period, source


def main(argv: Optional[Sequence[str]] = None) -> int:
    from wdm_core.batch import format_markdown, format_summary, summary_dict
    from wdm_core.control import save_estimates_yaml
    p = argparse.ArgumentParser(prog='summary', description=__doc__.split('\n')[0])
    p.add_argument('run', metavar='RUN', help='run directory (bags/<run>/), bag directory or .mcap file')
    p.add_argument('--out', help='directory for summary.txt, summary.json, estimates.yaml (default: the run\'s)')
    p.add_argument('--markdown', action='store_true', help='print the per-cycle table as Markdown')
    p.add_argument('--period-s', type=float, default=None,
                   help='maneuver period (s; default: from the bag\'s run configuration or its cycle boundaries)')
    p.add_argument('--skip-damaged', action='store_true',
                   help='summarize the intact chunks of a damaged bag instead of refusing it')
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        loc = runpath.resolve(args.run)
        result, last, period, source = summarize(loc.bag, args.skip_damaged, args.period_s)
    except (ValueError, OSError, McapError) as exc:
        print(f'summary: {str(exc) or exc.__class__.__name__}', file=sys.stderr)
        return 2
    text = (format_markdown if args.markdown else format_summary)(loc.label, result)
    print(text, flush=True)
    out = Path(args.out) if args.out else (loc.run_dir or loc.bag_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'summary.txt').write_text(text + '\n', encoding='utf-8')
    with open(out / 'summary.json', 'w', encoding='utf-8') as fh:
        json.dump({'name': loc.label, 'bag': str(loc.bag), 'period_s': period, 'period_source': source,
                   **summary_dict(result)}, fh, indent=1)
    if last is not None:
        betas = [float(v) for k, v in last.items() if k.startswith('beta_')]   # beta_<name> (wdm_core.basis)
        ratio, inertia = float(last['inertia_ratio']), float(last['inertia'])
        save_estimates_yaml(str(out / 'estimates.yaml'),
                            {'beta': betas, 'basis': list(result.basis), 'inertia_ratio': ratio, 'inertia': inertia,
                             'j_nom': inertia / ratio},
                            t=int(last['stamp_ns']) * 1e-9)
    return 0


if __name__ == '__main__':
    sys.exit(main())
