"""`ros2 run wdm_bags compare RUN... [--out DIR]`: offline tracking comparison of runs.

Each RUN is a run directory (``bags/<run>/``), a bag directory or an ``.mcap`` file (wdm_bags.runpath);
runs are labelled by their names.

Runs without ROS: messages are decoded with rosbags from the definitions embedded in each
bag.  Writes PNG plots in the manner of the paper's Figs. 10-15 (command dashed, actual
solid, in deg), the error and the estimates against time, per-cycle RMS for all runs side
by side, ``report.md`` and ``summary.json`` into DIR.  Metric definitions: wdm_core/metrics.py (the
batch runner's, one definition), docs/metrics.md.
"""

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np

from wdm_core import basis
from wdm_core import metrics as core_metrics

from . import runpath
from .analysis import RunMetrics, maneuver_period, run_metrics
from .bagfile import BagReader, McapError
from .decode import typestore_for

STATE_TYPE = 'wdm_msgs/msg/ControllerState'
ESTIMATES_TYPE = 'wdm_msgs/msg/ParameterEstimates'


class Progress:
    """A text progress bar on stderr (shown when enabled and the total is known)."""

    def __init__(self, label: str, total: int, enabled: bool) -> None:
        self.label, self.total, self.enabled = label, max(1, total), enabled
        self.done = 0
        self._last = 0.0

    def step(self, n: int = 1) -> None:
        self.done += n
        now = time.monotonic()
        if self.enabled and (now - self._last > 0.2 or self.done >= self.total):
            self._last = now
            frac = min(1.0, self.done / self.total)
            bar = '#' * int(30 * frac)
            sys.stderr.write(f'\r{self.label} [{bar:<30}] {100 * frac:5.1f}% '
                             f'{self.done}/{self.total} msgs')
            sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write('\n')
            sys.stderr.flush()


@dataclass
class RunData:
    """Decoded series of one run (SI units; times in s since the run's first ControllerState stamp, t0_ns)."""

    label: str
    bag: Path
    info: Dict[str, str]
    t0_ns: int
    period: Optional[float]     # s, maneuver period (analysis.maneuver_period)
    period_source: str
    t: np.ndarray
    theta_d: np.ndarray
    theta: np.ndarray
    e: np.ndarray
    cycle: np.ndarray
    est_t: np.ndarray
    estimates: Dict[str, np.ndarray]   # beta_<name> (one per basis function, wdm_core.basis), inertia_ratio


def _stamp(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def load_run(bag: Path, label: str, progress: bool, skip_damaged: bool = False) -> RunData:
    """Read a bag's ControllerState and ParameterEstimates streams (BagDamagedError on a
    damaged bag unless skip_damaged)."""
    reader = BagReader(bag, skip_damaged=skip_damaged)
    if reader.damage:
        from .integrity import summary_of
        print(f'compare: {bag} is damaged; --skip-damaged: using only the intact data:\n'
              f'{summary_of(reader.damage)}', file=sys.stderr, flush=True)
    state_topics = [t.name for t in reader.topics.values() if t.msgtype == STATE_TYPE]
    est_topics = [t.name for t in reader.topics.values() if t.msgtype == ESTIMATES_TYPE]
    if not state_topics:
        raise ValueError(f'{bag}: no {STATE_TYPE} topic (is this a closed-loop run?)')
    store = typestore_for(t for t in reader.topics.values() if t.name in
                          state_topics + est_topics)
    total = sum(reader.topics[n].message_count for n in state_topics + est_topics)
    bar = Progress(f'compare {label}', total, progress)
    rows, est_rows, names = [], [], None
    for item in reader.messages(topics=state_topics[:1] + est_topics[:1]):
        bar.step()
        if item.topic == state_topics[0]:
            m = store.deserialize_cdr(item.data, STATE_TYPE)
            rows.append((_stamp(m.header), m.theta_d, m.theta, m.e, m.maneuver_cycle))
        else:
            m = store.deserialize_cdr(item.data, ESTIMATES_TYPE)
            # a bag from before basis_names: float64[4] beta, the paper's four
            got = basis.names_of_recording(list(getattr(m, 'basis_names', [])), len(m.beta))
            if names is None:
                names = got
            elif got != names:
                raise ValueError(f'{bag}: the estimates change basis from {list(names)} to {list(got)}')
            est_rows.append((_stamp(m.header), *[float(b) for b in m.beta], m.inertia_ratio))
    bar.close()
    if not rows:
        raise ValueError(f'{bag}: the {STATE_TYPE} topic has no messages')
    rows.sort(key=lambda r: r[0])
    t0 = rows[0][0]
    # times from integer nanoseconds, as the batch runner's (stamp - first stamp) * 1e-9
    arr = np.array([((r[0] - t0) * 1e-9, *r[1:]) for r in rows], dtype=float)
    est_rows.sort(key=lambda r: r[0])
    labels = list(basis.labels(names or ())) + ['inertia_ratio']
    est = np.array([((r[0] - t0) * 1e-9, *r[1:]) for r in est_rows], dtype=float).reshape(-1, len(labels) + 1)
    cycle = arr[:, 4].astype(int)
    period, source = maneuver_period(reader.attachments, arr[:, 0], cycle)
    return RunData(label=label, bag=Path(bag), info=dict(reader.custom_data), t0_ns=t0, period=period,
                   period_source=source, t=arr[:, 0],
                   theta_d=arr[:, 1], theta=arr[:, 2], e=arr[:, 3],
                   cycle=cycle, est_t=est[:, 0],
                   estimates={n: est[:, i + 1] for i, n in enumerate(labels)})


# ------------------------------------------------------------------------------ plots
def _plot_run(run: RunData, metrics: RunMetrics, out: Path) -> List[str]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    files = []
    t = run.t - run.t[0]
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    axes[0].plot(t, np.degrees(run.theta_d), 'k--', lw=1.0, label='command')
    axes[0].plot(t, np.degrees(run.theta), 'b-', lw=1.0, label='actual')
    axes[0].set_ylabel('pitch angle (deg)')
    axes[0].legend(loc='upper right')
    axes[0].set_title(f'{run.label}: command vs actual')
    axes[1].plot(t, np.degrees(run.e), 'r-', lw=0.8)
    axes[1].set_ylabel('error (deg)')
    for c in metrics.cycles[1:]:
        axes[1].axvline(c.t_start_s, color='0.8', lw=0.5)
    if run.est_t.size:
        te = run.est_t - run.t[0]
        for name in run.estimates:
            if name != 'inertia_ratio':
                axes[2].plot(te, run.estimates[name], lw=1.0, label=name)
        axes[2].set_ylabel('beta (N m)')
        ax2 = axes[2].twinx()
        ax2.plot(te, run.estimates['inertia_ratio'], 'k:', lw=1.0, label='inertia_ratio')
        ax2.set_ylabel('inertia ratio (-)')
        axes[2].legend(loc='upper left', fontsize=8)
    else:
        axes[2].text(0.5, 0.5, 'no estimates recorded', ha='center', transform=axes[2].transAxes)
    axes[2].set_xlabel('time (s)')
    fig.tight_layout()
    name = f'{run.label}_tracking.png'
    fig.savefig(out / name, dpi=90)
    plt.close(fig)
    files.append(name)

    # First and last cycle, as the paper's Fig. 11 (just switched on) and Fig. 12 (steady).
    first, last = metrics.cycles[0].cycle, metrics.cycles[-1].cycle
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), sharey=True)
    for ax, k, title in ((axes[0], first, 'first'), (axes[1], last, 'last')):
        sel = run.cycle == k
        tk = run.t[sel] - run.t[sel][0]
        ax.plot(tk, np.degrees(run.theta_d[sel]), 'k--', lw=1.0, label='command')
        ax.plot(tk, np.degrees(run.theta[sel]), 'b-', lw=1.0, label='actual')
        ax.set_title(f'{run.label}: {title} cycle ({k})')
        ax.set_xlabel('time in cycle (s)')
    axes[0].set_ylabel('pitch angle (deg)')
    axes[0].legend()
    fig.tight_layout()
    name = f'{run.label}_first_last_cycle.png'
    fig.savefig(out / name, dpi=90)
    plt.close(fig)
    files.append(name)
    return files


def _plot_side_by_side(runs: List[RunData], metrics: List[RunMetrics], out: Path) -> List[str]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    for m in metrics:
        ks = [c.cycle for c in m.cycles]
        axes[0].plot(ks, [_nan(c.rms_error_deg) for c in m.cycles], 'o-', label=m.label)
        axes[1].plot(ks, [_nan(c.max_error_deg) for c in m.cycles], 'o-', label=m.label)
    axes[0].set_ylabel('RMS error (deg)')
    axes[1].set_ylabel('max |error| (deg)')
    for ax in axes:
        ax.set_xlabel('maneuver cycle')
        ax.legend()
    fig.tight_layout()
    fig.savefig(out / 'compare_cycles.png', dpi=90)
    plt.close(fig)
    fig, axes = plt.subplots(len(runs), 1, figsize=(10, 3 * len(runs)), squeeze=False)
    for ax, run, m in zip(axes[:, 0], runs, metrics):
        sel = run.cycle == m.cycles[-1].cycle
        tk = run.t[sel] - run.t[sel][0]
        ax.plot(tk, np.degrees(run.theta_d[sel]), 'k--', lw=1.0, label='command')
        ax.plot(tk, np.degrees(run.theta[sel]), 'b-', lw=1.0, label='actual')
        ax.set_title(f'{run.label}: last cycle, RMS {_fmt(m.cycles[-1].rms_error_deg, 2)} deg')
        ax.set_ylabel('deg')
    axes[-1, 0].set_xlabel('time in cycle (s)')
    axes[0, 0].legend()
    fig.tight_layout()
    fig.savefig(out / 'compare_last_cycle.png', dpi=90)
    plt.close(fig)
    return ['compare_cycles.png', 'compare_last_cycle.png']


# ------------------------------------------------------------------------------ report
def _fmt(x: Optional[float], digits: int = 3) -> str:
    return '-' if x is None or not math.isfinite(x) else f'{x:.{digits}f}'


def _nan(x: Optional[float]) -> float:
    return float('nan') if x is None else x


def write_report(runs: List[RunData], metrics: List[RunMetrics], plots: Dict[str, List[str]],
                 out: Path) -> Path:
    d = metrics[0].definitions
    lines = ['# Tracking comparison', '',
             f'Generated {time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())} by '
             '`wdm_bags compare`.', '',
             '| run | bag | experiment | git revision | cycles | safe-hold steps | '
             'RMS error (deg) | max error (deg) | steady state begins in cycle | '
             'time to steady state (s) | '
             'steady-state RMS (deg) | maneuver period (s) |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|']
    for run, m in zip(runs, metrics):
        lines.append(
            f'| {m.label} | `{run.bag}` | {run.info.get("wdm.experiment", "-")} | '
            f'{run.info.get("wdm.git_revision", "-")[:12] or "-"} | {len(m.cycles)} | '
            f'{m.hold_steps} | '
            f'{_fmt(m.rms_error_deg)} | {_fmt(m.max_error_deg)} | '
            f'{m.steady_state_cycle if m.steady_state_cycle is not None else "-"} | '
            f'{_fmt(m.time_to_steady_state_s, 1)} | {_fmt(m.steady_state_rms_deg)} | '
            f'{_fmt(run.period, 3)} ({run.period_source}) |')
    lines += ['', '## Definitions (wdm_core/metrics.py, docs/metrics.md)', '',
              '- error e = theta_d - theta (ControllerState), in deg; one cycle = one value '
              'of ControllerState.maneuver_cycle; RMS, max and settling over the valid steps '
              '(finite e); safe-hold steps (e = NaN) are counted separately; a cycle is complete '
              f'when its steps span the maneuver period P less {core_metrics.EDGE_STEPS} step intervals.',
              f'- settling time of a cycle: seconds from its first sample until |e| stays '
              f'within +-{d["band_deg"]} deg to the end of the cycle ("-" = never).',
              f'- steady-state RMS S: mean RMS of the last two complete cycles; time to steady state: '
              f'the earliest step from which the RMS of every one-period window [t, t + P) inside the '
              f'record stays <= (1 + {d["rel_tol"]}) S + {d["abs_tol_deg"]} deg, seconds since the '
              f'run\'s first sample ("-" = never: the last window is above the bound); steady state '
              f'begins in the cycle of that step.', '']
    if 'side_by_side' in plots:
        lines += ['## Side by side', '']
        lines += [f'![{p}]({p})' for p in plots['side_by_side']] + ['']
    for run, m in zip(runs, metrics):
        lines += [f'## {m.label}', '', f'Bag `{run.bag}`.', '']
        for key in sorted(run.info):
            if key.startswith('wdm.') or not key.startswith('_'):
                lines.append(f'- {key}: `{run.info[key]}`')
        lines += ['', '| cycle | start (s) | complete | valid steps | safe-hold steps | RMS (deg) | '
                  'max (deg) | settling (s) | estimates at cycle end |',
                  '|---|---|---|---|---|---|---|---|---|']
        for c in m.cycles:
            est = ', '.join(f'{k}={v:.4g}' for k, v in c.estimates_at_end.items()) or '-'
            lines.append(f'| {c.cycle} | {c.t_start_s:.2f} | {"yes" if c.complete else "no"} | '
                         f'{c.samples} | {c.hold_steps} | '
                         f'{_fmt(c.rms_error_deg)} | {_fmt(c.max_error_deg)} | '
                         f'{_fmt(c.settling_time_s, 2)} | {est} |')
        lines += [''] + [f'![{p}]({p})' for p in plots.get(m.label, [])] + ['']
    path = out / 'report.md'
    path.write_text('\n'.join(lines) + '\n')
    return path


def main(argv: Optional[List[str]] = None) -> int:
    p = argparse.ArgumentParser(prog='compare', description=__doc__.split('\n')[0])
    p.add_argument('bags', nargs='+', metavar='RUN',
                   help='run directories (bags/<run>/), bag directories or .mcap files')
    p.add_argument('--out', help='output directory (default bags/reports/<timestamp>)')
    p.add_argument('--labels', help='comma-separated run labels (default: the runs\' names, made distinct)')
    p.add_argument('--band-deg', type=float, default=core_metrics.BAND_DEG, help='settling band (deg)')
    p.add_argument('--rel-tol', type=float, default=core_metrics.REL_TOL,
                   help='steady-state relative tolerance (default: wdm_core.metrics)')
    p.add_argument('--abs-tol-deg', type=float, default=core_metrics.ABS_TOL_DEG,
                   help='steady-state absolute tolerance (deg; default: wdm_core.metrics)')
    p.add_argument('--period-s', type=float, default=None,
                   help='maneuver period (s; default: from the run configuration the bag carries, '
                        'else estimated from its cycle boundaries)')
    p.add_argument('--no-plots', action='store_true', help='only report.md and summary.json')
    p.add_argument('--skip-damaged', action='store_true',
                   help='use the intact chunks of a damaged bag instead of refusing it')
    bar = p.add_mutually_exclusive_group()
    bar.add_argument('--progress', action='store_true', help='always show the progress bar')
    bar.add_argument('--no-progress', action='store_true', help='never show it')
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        locations = [runpath.resolve(b) for b in args.bags]
    except runpath.RunPathError as exc:
        print(f'compare: {exc}', file=sys.stderr)
        return 2
    labels = args.labels.split(',') if args.labels else runpath.labels(locations)
    if len(labels) != len(args.bags) or len(set(labels)) != len(labels):
        print(f'compare: --labels needs one distinct label per bag ({len(args.bags)} bags, got '
              f'{args.labels!r}); leave it out to label each run by its name', file=sys.stderr)
        return 2
    if args.out:
        out = Path(args.out)
    else:
        from .runinfo import repo_root
        out = repo_root() / 'bags' / 'reports' / time.strftime('%Y%m%d-%H%M%S', time.gmtime())
    out.mkdir(parents=True, exist_ok=True)
    show = args.progress or (sys.stderr.isatty() and not args.no_progress)
    runs, metrics = [], []
    for loc, label in zip(locations, labels):
        bag = loc.bag
        try:
            run = load_run(bag, label, show, args.skip_damaged)
        except (ValueError, OSError, McapError) as exc:
            print(f'compare: {str(exc) or exc.__class__.__name__}', file=sys.stderr)
            return 1
        if args.period_s is not None:
            run.period, run.period_source = args.period_s, '--period-s'
        if run.period is None or not run.period > 0.0:
            print(f'compare: {bag}: cannot tell the maneuver period (no trajectory preset in the bag\'s '
                  f'run configuration and fewer than two cycle boundaries); give --period-s', file=sys.stderr)
            return 2
        runs.append(run)
        metrics.append(run_metrics(label, run.t, run.e, run.cycle, run.period, run.est_t, run.estimates,
                                   args.band_deg, args.rel_tol, args.abs_tol_deg))
    plots: Dict[str, List[str]] = {}
    if not args.no_plots:
        for run, m in zip(runs, metrics):
            plots[m.label] = _plot_run(run, m, out)
        if len(runs) > 1:
            plots['side_by_side'] = _plot_side_by_side(runs, metrics, out)
    report = write_report(runs, metrics, plots, out)
    (out / 'summary.json').write_text(json.dumps([m.to_dict() for m in metrics], indent=1))
    for m in metrics:
        print(f'{m.label}: {len(m.cycles)} cycles, RMS {_fmt(m.rms_error_deg)} deg, max '
              f'{_fmt(m.max_error_deg)} deg over the valid steps, {m.hold_steps} safe-hold '
              f'steps (e = NaN), steady state from cycle {m.steady_state_cycle} '
              f'(t = {_fmt(m.time_to_steady_state_s, 1)} s)')
        for c in m.cycles:
            print(f'  cycle {c.cycle}: RMS {_fmt(c.rms_error_deg)} deg, max '
                  f'{_fmt(c.max_error_deg)} deg over {c.samples} steps'
                  + (f', {c.hold_steps} safe-hold steps' if c.hold_steps else ''))
    print(f'compare: wrote {report}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
