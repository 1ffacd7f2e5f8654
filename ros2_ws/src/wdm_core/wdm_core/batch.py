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
import sys
from dataclasses import dataclass, field
from typing import Any, Iterable, Optional, Sequence

from wdm_core import basis
from wdm_core.control import AdaptiveController, StepResult, load_params_yaml, settings_from_params
from wdm_core.metrics import ABS_TOL_DEG, REL_TOL, RunMetrics, run_metrics
from wdm_core.sim_config import build_plant, plant_sim_config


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
    metrics: Optional[RunMetrics] = None     # wdm_core.metrics of the run (the one definition)

    def steady_state(self) -> tuple[float, float]:
        """(steady-state RMS (deg), time to steady state (s; NaN = never)), as wdm_core.metrics defines them."""
        if self.metrics is None:
            return math.nan, math.nan
        t_ss = self.metrics.time_to_steady_state_s
        return self.metrics.steady_state_rms_deg, (math.nan if t_ss is None else t_ss)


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
    acc: dict[int, list[Any]] = {}   # per cycle: n, -, -, sum (theta_d - theta_true)^2, counts, beta, ratio
    ts: list[float] = []
    es: list[float] = []
    cs: list[int] = []
    k = 0
    t_start_ns: Optional[int] = None
    while True:
        s = plant.sample()
        ns = int(round(s.t * 1e9))            # the stamp the plant node publishes (wdm_ros.time.to_stamp)
        if t_start_ns is None:
            t_start_ns = ns
        res = ctl.step((ns - t_start_ns) * 1e-9, s.theta_measured, True)
        _accumulate(acc, res, s.theta_true)
        ts.append(res.t)
        es.append(res.e)
        cs.append(res.cycle)
        if keep_rows:
            result.rows.append(_row(ns, res, s.theta_true, s.phi_measured, labels))
        t_next = (k + 1) * pcfg.step_period
        if pcfg.max_sim_time > 0.0 and t_next > pcfg.max_sim_time + 1e-12:
            break
        plant.advance(res.phi, t_next)
        k += 1
    result.steps = k + 1
    period = ctl.trajectory.params.period
    result.metrics = run_metrics(ts, es, cs, period)
    for cm in result.metrics.cycles:
        c = cm.cycle
        a = acc[c]
        n = a[0]
        full = cm.complete
        result.cycles.append(CycleStats(
            cycle=c, t_end=min((c + 1) * period, duration),
            rms_deg=cm.rms_error_deg if full else math.nan,
            max_deg=cm.max_error_deg if full else math.nan,
            rms_true_deg=math.degrees(math.sqrt(a[3] / n)) if full else math.nan,
            saturated=int(a[4]), updates=int(a[5]), beta=tuple(a[6]), inertia_ratio=a[7]))
    result.estimates = ctl.estimates()
    return result


def _accumulate(acc: dict[int, list[Any]], res: StepResult, theta_true: float) -> None:
    a = acc.setdefault(res.cycle, [0, 0.0, 0.0, 0.0, 0, 0, (), 1.0])
    a[0] += 1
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


def _reached(t_ss: float) -> str:
    return f'reached at {t_ss:.1f} s' if math.isfinite(t_ss) else 'not reached (the last window is above the bound)'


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
    lines.append(f' steady-state rms {steady:.3f} deg (true angle {true:.3f} deg), {_reached(t_ss)}; '
                 f'estimates {result.estimates}')
    return '\n'.join(lines)


def summarize_steps(state: Sequence[tuple[int, float, int]],
                    estimates: Sequence[tuple[int, Sequence[float], float]],
                    saturated: Iterable[int], period: float,
                    names: Optional[Sequence[str]] = None) -> BatchResult:
    """Per-cycle statistics of a recorded run (wdm_bags' ``summary`` reads them from the bag).

    state: (stamp ns, e rad (NaN = safe hold), maneuver cycle) per control step; estimates: (stamp ns, beta
    (N m), inertia ratio) per estimates message; saturated: stamps (ns) of saturated wing commands; period: the
    maneuver period (s); names: the basis functions of the beta values (wdm_core.basis; None: four values are
    the paper's four).  The numbers are wdm_core.metrics' (a cycle counts when it is complete; safe-hold steps
    are not errors).  Estimates per cycle are the last ones stamped in it; a step counts as an update when its
    estimates differ from the previous step's, as saturated when its wing command says so.
    """
    est_rows = sorted(estimates, key=lambda r: r[0])
    by_stamp = {ns: (tuple(b), lam) for ns, b, lam in est_rows}
    # an update is a step whose estimates differ from the previous step's
    updated = {ns for (_, b0, l0), (ns, b, lam) in zip(est_rows, est_rows[1:])
               if (tuple(b), lam) != (tuple(b0), l0)}
    sat = set(saturated)
    est: dict[int, tuple[tuple[float, ...], float]] = {}
    acc: dict[int, list[int]] = {}
    state = sorted(state, key=lambda r: r[0])
    for ns, e, c in state:
        a = acc.setdefault(c, [0, 0])
        if e == e:
            a[0] += ns in sat
            a[1] += ns in updated
        if ns in by_stamp:
            est[c] = by_stamp[ns]
    t0 = state[0][0] if state else 0
    m = run_metrics([(ns - t0) * 1e-9 for ns, _, _ in state], [e for _, e, _ in state], [c for _, _, c in state],
                    period)
    n_beta = len(est_rows[-1][1]) if est_rows else len(names or basis.PAPER_BASIS)
    names = tuple(names) if names else basis.names_of_recording([], n_beta)
    result = BatchResult(steps=sum(cm.samples for cm in m.cycles), metrics=m, basis=names)
    for cm in m.cycles:
        n_sat, n_upd = acc[cm.cycle]
        beta, lam = est.get(cm.cycle, ((math.nan,) * n_beta, math.nan))
        result.cycles.append(CycleStats(cycle=cm.cycle, t_end=cm.t_end_s,
                                        rms_deg=cm.rms_error_deg if cm.complete else math.nan,
                                        max_deg=cm.max_error_deg if cm.complete else math.nan, rms_true_deg=math.nan,
                                        saturated=n_sat, updates=n_upd, beta=beta, inertia_ratio=lam))
    if est_rows:
        _, b, lam = est_rows[-1]
        result.estimates = {'beta': list(b), 'basis': list(names), 'inertia_ratio': lam}
    return result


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
    lines += ['', f'steady-state RMS {steady:.3f} deg (mean of the last two cycles), {_reached(t_ss)} '
              f'(wdm_core.metrics: every one-period window from then on within {100 * REL_TOL:.0f} % + '
              f'{ABS_TOL_DEG} deg of it)', '']
    return '\n'.join(lines)


if __name__ == '__main__':
    sys.exit('wdm_core.batch is the batch math; its command line moved to the wdm_experiments package: '
             'run `wdm_batch ...` or `python -m wdm_experiments.batch_cli ...` (same options)')
