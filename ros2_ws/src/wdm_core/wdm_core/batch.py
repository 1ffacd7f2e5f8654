"""Headless batch runner: the plant and the adaptive controller in one loop, no DDS.

The loop is the lockstep ROS run's, step for step (docs/controller.md, "Batch runner = lockstep ROS run"):

    k = 0: the plant at rest at t_0 = 0
    repeat: sample at t_k (stamp rounded to ns) -> controller.step(t_k, encoder angle) -> phi
            t_(k+1) = (k + 1) * step_period; stop if t_(k+1) > max_sim_time
            plant.advance(phi, t_(k+1))

with the same configuration files the ROS nodes read (``plant_sim:`` and ``adaptive_controller:``
``ros__parameters`` blocks, layered in order), so a batch run and a lockstep ROS run agree to
rounding (the integration test checks 1e-6 rad).

CLI: the console script ``wdm_batch`` of the wdm_experiments package (wdm_experiments.batch_cli),
which also knows the experiments and where their parameter files are::

    wdm_batch --experiment delta_adaptive --cycles 8 [--out DIR] [--set g1=0.008 ...] [--plant-set ...]
    wdm_batch --params base.yaml --params exp.yaml --cycles 4 --sweep g1=0.008,0.08 --sweep adaptation_units=rad,deg

Angles inside are rad; the summaries print degrees.
"""
from __future__ import annotations

import csv
import math
import os
import sys
from dataclasses import dataclass, field
from typing import Any, Iterable, Optional, Sequence

from wdm_core import basis
from wdm_core.control import AdaptiveController, StepResult, load_params_yaml, settings_from_params
from wdm_core.errors import ConfigError
from wdm_core.sim_config import build_plant, plant_sim_config


def steady_state(rms_deg: Sequence[float], t_end: Sequence[float], tol_deg: float = 0.05,
                 rel: float = 0.15) -> tuple[float, float]:
    """(steady-state RMS (deg): mean of the last two full cycles, time to steady state (s)).

    rms_deg: per-cycle RMS (deg, NaN = not a full cycle), t_end: each cycle's end time (s).
    Time to steady state: the start of the first cycle from which every cycle's RMS stays within
    rel*steady + tol_deg of the steady value (0.0 when the first cycle already is).
    """
    full = [(r, t) for r, t in zip(rms_deg, t_end) if r == r]
    if not full:
        return math.nan, math.nan
    tail = full[-2:]
    steady = sum(r for r, _ in tail) / len(tail)
    bound = steady * (1.0 + rel) + tol_deg
    start = len(full) - 1
    while start > 0 and full[start - 1][0] <= bound:
        start -= 1
    return steady, (full[start - 1][1] if start > 0 else 0.0)


@dataclass
class CycleStats:
    """Tracking-error statistics of one maneuver cycle (deg) and the estimates at its end."""

    cycle: int
    t_end: float            # s
    rms_deg: float
    max_deg: float
    rms_true_deg: float     # with the true (unquantized) angle
    saturated: int          # steps with phi clipped
    updates: int            # steps with an estimate update
    beta: tuple[float, ...]     # one per basis function (BatchResult.basis), N*m per unit of F_i
    inertia_ratio: float


@dataclass
class BatchResult:
    """A finished run: per-step rows (SI), per-cycle statistics, final estimates."""

    rows: list[dict[str, float]] = field(default_factory=list)
    cycles: list[CycleStats] = field(default_factory=list)
    estimates: dict[str, Any] = field(default_factory=dict)
    steps: int = 0
    basis: tuple[str, ...] = basis.PAPER_BASIS   # names of the basis functions (wdm_core.basis), one per beta

    def steady_state(self, tol_deg: float = 0.05, rel: float = 0.15) -> tuple[float, float]:
        """(steady-state RMS (deg): mean of the last two cycles, time to steady state (s)).

        Time to steady state: the start of the first cycle from which every cycle's RMS stays within
        rel*steady + tol_deg of the steady value (0.0 when the first cycle already is).
        """
        return steady_state([c.rms_deg for c in self.cycles], [c.t_end for c in self.cycles], tol_deg, rel)


def merged_params(files: Sequence[str], node: str, overrides: Optional[dict[str, Any]] = None) -> dict[str, Any]:
    """Parameters of ``node`` from ROS params files (later files win), then overrides."""
    values: dict[str, Any] = {}
    for path in files:
        values.update(load_params_yaml(path, node))
    values.update(overrides or {})
    return values


def run(plant_values: dict[str, Any], controller_values: dict[str, Any], duration: Optional[float] = None,
        cycles: Optional[float] = None, keep_rows: bool = True,
        controller: Optional[AdaptiveController] = None) -> BatchResult:
    """Run plant + controller as the lockstep ROS run does; duration (s) or cycles (maneuvers).

    ``plant_values``/``controller_values``: the plant_sim / adaptive_controller parameters (ROS names).
    The run ends at max_sim_time_s = duration (or cycles * maneuver period); the last sample is the
    one at or before it, as in the plant node.
    """
    settings = settings_from_params(controller_values)
    ctl = controller if controller is not None else settings.make_controller()
    if duration is None:
        duration = (cycles if cycles is not None else 1.0) * ctl.trajectory.params.period
    plant_values = {**plant_values, 'lockstep': True, 'max_sim_time_s': float(duration)}
    pcfg = plant_sim_config(plant_values)
    plant = build_plant(pcfg)
    result = BatchResult(basis=ctl.config.basis)
    labels = basis.labels(ctl.config.basis)
    acc: dict[int, list[Any]] = {}   # per cycle: n, sums, max, counts, beta, ratio
    k = 0
    t_start_ns: Optional[int] = None
    while True:
        s = plant.sample()
        ns = int(round(s.t * 1e9))            # the stamp the plant node publishes (wdm_ros.time.to_stamp)
        if t_start_ns is None:
            t_start_ns = ns
        res = ctl.step((ns - t_start_ns) * 1e-9, s.theta_measured, True)
        _accumulate(acc, res, s.theta_true)
        if keep_rows:
            result.rows.append(_row(ns, res, s.theta_true, s.phi_measured, labels))
        t_next = (k + 1) * pcfg.step_period
        if pcfg.max_sim_time > 0.0 and t_next > pcfg.max_sim_time + 1e-12:
            break
        plant.advance(res.phi, t_next)
        k += 1
    result.steps = k + 1
    period = ctl.trajectory.params.period
    for c in sorted(acc):
        a = acc[c]
        n = a[0]
        full = (c + 1) * period <= duration + 1e-9
        result.cycles.append(CycleStats(
            cycle=c, t_end=min((c + 1) * period, duration),
            rms_deg=math.degrees(math.sqrt(a[1] / n)) if full else math.nan,
            max_deg=math.degrees(a[2]) if full else math.nan,
            rms_true_deg=math.degrees(math.sqrt(a[3] / n)) if full else math.nan,
            saturated=int(a[4]), updates=int(a[5]), beta=tuple(a[6]), inertia_ratio=a[7]))
    result.estimates = ctl.estimates()
    return result


def _accumulate(acc: dict[int, list[Any]], res: StepResult, theta_true: float) -> None:
    a = acc.setdefault(res.cycle, [0, 0.0, 0.0, 0.0, 0, 0, (), 1.0])
    a[0] += 1
    a[1] += res.e * res.e
    a[2] = max(a[2], abs(res.e))
    a[3] += (res.theta_d - theta_true) ** 2
    a[4] += res.saturated
    a[5] += res.updated
    a[6] = res.beta
    a[7] = res.inertia_ratio


def row_fields(names: Sequence[str] = basis.PAPER_BASIS) -> tuple[str, ...]:
    """Columns of the per-step rows (steps.csv): one ``beta_<name>`` per basis function (wdm_core.basis)."""
    return (('stamp_ns', 't', 'theta', 'theta_true', 'theta_dot', 'theta_ddot', 'theta_d', 'theta_d_dot',
             'theta_d_ddot', 'e', 'e1', 'xi', 'phi_cmd', 'phi', 'phi_measured', 'saturated')
            + basis.labels(names) + ('inertia_ratio', 'in_deadband', 'updated', 'cycle'))


def _row(ns: int, r: StepResult, theta_true: float, phi_measured: float,
         labels: Sequence[str]) -> dict[str, float]:
    return {'stamp_ns': ns, 't': r.t, 'theta': r.theta, 'theta_true': theta_true, 'theta_dot': r.theta_dot,
            'theta_ddot': r.theta_ddot, 'theta_d': r.theta_d, 'theta_d_dot': r.theta_d_dot,
            'theta_d_ddot': r.theta_d_ddot, 'e': r.e, 'e1': r.e1, 'xi': r.xi, 'phi_cmd': r.phi_cmd, 'phi': r.phi,
            'phi_measured': phi_measured, 'saturated': int(r.saturated), **dict(zip(labels, r.beta)),
            'inertia_ratio': r.inertia_ratio,
            'in_deadband': int(r.in_deadband), 'updated': int(r.updated), 'cycle': r.cycle}


def write_csv(path: str, rows: Iterable[dict[str, float]], names: Sequence[str] = basis.PAPER_BASIS) -> None:
    """Per-step rows to CSV (SI units, stamp in ns); ``names`` the basis of the run (BatchResult.basis)."""
    with open(path, 'w', newline='', encoding='utf-8') as fh:
        w = csv.DictWriter(fh, fieldnames=row_fields(names))
        w.writeheader()
        for row in rows:
            w.writerow(row)


def summary_dict(result: BatchResult) -> dict[str, Any]:
    """JSON-ready summary: cycles (deg), steady state, final estimates."""
    steady, t_ss = result.steady_state()
    tail = [c.rms_true_deg for c in result.cycles if c.rms_true_deg == c.rms_true_deg][-2:]
    return {'steps': result.steps, 'basis': list(result.basis), 'steady_rms_deg': steady, 'time_to_steady_s': t_ss,
            'steady_rms_true_deg': sum(tail) / len(tail) if tail else math.nan,
            'estimates': result.estimates,
            'cycles': [{'cycle': c.cycle, 't_end': c.t_end, 'rms_deg': c.rms_deg, 'max_deg': c.max_deg,
                        'rms_true_deg': c.rms_true_deg, 'saturated_steps': c.saturated, 'updates': c.updates,
                        'beta': list(c.beta), 'inertia_ratio': c.inertia_ratio} for c in result.cycles]}


def format_summary(name: str, result: BatchResult) -> str:
    """Human-readable per-cycle table (deg) and the final estimates."""
    lines = [f'{name}: {result.steps} steps',
             ' cycle   t_end_s   rms_deg   max_deg  rms_true  sat  updates  inertia_ratio  beta (N*m)']
    for c in result.cycles:
        lines.append(f' {c.cycle:5d} {c.t_end:9.1f} {c.rms_deg:9.3f} {c.max_deg:9.3f} {c.rms_true_deg:9.3f} '
                     f'{c.saturated:4d} {c.updates:8d} {c.inertia_ratio:14.3f}  '
                     + ' '.join(f'{b:+.3f}' for b in c.beta))
    steady, t_ss = result.steady_state()
    tail = [c.rms_true_deg for c in result.cycles if c.rms_true_deg == c.rms_true_deg][-2:]
    true = sum(tail) / len(tail) if tail else math.nan
    lines.append(f' steady-state rms {steady:.3f} deg (true angle {true:.3f} deg), reached at {t_ss:.1f} s; '
                 f'estimates {result.estimates}')
    return '\n'.join(lines)


def summarize_recording(directory: str, period: float = 16.7) -> BatchResult:
    """Per-cycle statistics from a recorded run (state_recorder's controller_state.csv, estimates.csv, wing_cmd.csv).

    Cycles come from the maneuver_cycle field; a cycle counts as full when the next one follows it or it
    spans at least 99 % of ``period`` (s).  Rows of a held safe command (e = NaN) are left out.
    Estimates per cycle are the last ones stamped in it; a step counts as an update when its estimates
    differ from the previous step's, as saturated when its wing command says so.  The beta columns are
    ``beta_<name>`` (wdm_core.basis), or in a recording from before the basis had names beta0..beta3 (the
    paper's four).
    """
    state_path = os.path.join(directory, 'controller_state.csv')
    if not os.path.isfile(state_path):
        raise ConfigError('recording', f'no controller_state.csv in {directory!r}')
    est: dict[int, tuple[tuple[float, ...], float]] = {}
    est_rows = []
    names: tuple[str, ...] = basis.PAPER_BASIS
    est_path = os.path.join(directory, 'estimates.csv')
    if os.path.isfile(est_path):
        with open(est_path, encoding='utf-8') as fh:
            reader = csv.DictReader(fh)
            if reader.fieldnames:     # (empty: the controller published no estimates)
                columns, names = _beta_columns(list(reader.fieldnames), est_path)
                est_rows = [(int(r['stamp_ns']), tuple(float(r[c]) for c in columns), float(r['inertia_ratio']))
                            for r in reader]
    by_stamp = {ns: (b, lam) for ns, b, lam in est_rows}
    # an update is a step whose estimates differ from the previous step's
    updated = {ns for (_, b0, l0), (ns, b, lam) in zip(est_rows, est_rows[1:]) if (b, lam) != (b0, l0)}
    saturated: set[int] = set()
    cmd_path = os.path.join(directory, 'wing_cmd.csv')
    if os.path.isfile(cmd_path):
        with open(cmd_path, encoding='utf-8') as fh:
            saturated = {int(r['stamp_ns']) for r in csv.DictReader(fh) if int(r['saturated'])}
    acc: dict[int, list[Any]] = {}
    t0: Optional[int] = None
    with open(state_path, encoding='utf-8') as fh:
        for r in csv.DictReader(fh):
            e = float(r['e'])
            if e != e:      # a held safe command (no sample) carries NaN
                continue
            ns = int(r['stamp_ns'])
            t0 = ns if t0 is None else t0
            c = int(r['maneuver_cycle'])
            a = acc.setdefault(c, [0, 0.0, 0.0, ns, ns, 0, 0])
            a[0] += 1
            a[1] += e * e
            a[2] = max(a[2], abs(e))
            a[4] = ns
            a[5] += ns in saturated
            a[6] += ns in updated
            if ns in by_stamp:
                est[c] = by_stamp[ns]
    result = BatchResult(steps=sum(a[0] for a in acc.values()), basis=names)
    for c in sorted(acc):
        n, sq, mx, first, last, n_sat, n_upd = acc[c]
        full = c != max(acc) or (last - first) * 1e-9 >= 0.99 * period - 0.05   # followed by the next cycle
        beta, lam = est.get(c, ((math.nan,) * len(names), math.nan))
        result.cycles.append(CycleStats(cycle=c, t_end=(last - (t0 or 0)) * 1e-9,
                                        rms_deg=math.degrees(math.sqrt(sq / n)) if full else math.nan,
                                        max_deg=math.degrees(mx) if full else math.nan, rms_true_deg=math.nan,
                                        saturated=n_sat, updates=n_upd, beta=beta, inertia_ratio=lam))
    if est_rows:
        _, b, lam = est_rows[-1]
        result.estimates = {'beta': list(b), 'basis': list(names), 'inertia_ratio': lam}
    return result


def _beta_columns(header: Sequence[str], path: str) -> tuple[list[str], tuple[str, ...]]:
    """(beta columns in order, basis names) of an estimates.csv header: ``beta_<name>`` columns, or the
    paper's four as beta0..beta3 (recordings from before the basis had names)."""
    cols = [h for h in header if h.startswith('beta_')]
    if cols:
        return cols, tuple(h[len('beta_'):] for h in cols)
    old = [f'beta{i}' for i in range(len(basis.PAPER_BASIS))]
    if all(c in header for c in old):
        return old, basis.PAPER_BASIS
    raise ConfigError('recording', f'{path!r} has no beta columns (beta_<name> or beta0..beta3): {list(header)}')


def format_markdown(name: str, result: BatchResult) -> str:
    """Markdown table rows: cycle, RMS and max error (deg), estimates at the cycle's end; then steady state."""
    betas = ', '.join(basis.labels(result.basis))
    lines = [f'**{name}**', '', f'| cycle | end (s) | RMS (deg) | max (deg) | {betas} | Lambda |',
             '|---:|---:|---:|---:|---|---:|']
    for c in result.cycles:
        if c.rms_deg != c.rms_deg:
            continue
        lines.append(f'| {c.cycle} | {c.t_end:.1f} | {c.rms_deg:.3f} | {c.max_deg:.3f} | '
                     + ', '.join(f'{b:+.3f}' for b in c.beta) + f' | {c.inertia_ratio:.3f} |')
    steady, t_ss = result.steady_state()
    lines += ['', f'steady-state RMS {steady:.3f} deg (mean of the last two cycles), reached at {t_ss:.1f} s', '']
    return '\n'.join(lines)


if __name__ == '__main__':
    sys.exit('wdm_core.batch is the batch math; its command line moved to the wdm_experiments package: '
             'run `wdm_batch ...` or `python -m wdm_experiments.batch_cli ...` (same options)')
