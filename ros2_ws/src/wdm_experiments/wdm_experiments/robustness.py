"""The robustness matrix: plant variants x maneuvers x adaptation laws, 30 cycles each, in one command.

    wdm_batch --robustness [--model-set paper|second|both] [--laws gradient,prediction_error] [--cycles 30]
              [--processes 2] [--integration-rate 250] [--out DIR] [--variants ...] [--maneuvers ...]

Each case is a paper experiment's configuration (the maneuver and test model of delta_adaptive,
delta_high_rate, delta_large_high_rate, f18_adaptive; with the second model set the test models
delta_wing_b / f18_b instead) on a plant variant, run by the compiled kernel (wdm_core.vec_kernel, the
batch runner's loop, checked against it) split over ``processes`` worker processes.

Per case: steady RMS (deg, wdm_core.metrics: mean of the last two cycles, against the encoder; also against the
true angle), time to steady (s, wdm_core.metrics: one-period sliding window), beta/Lambda drift over the
last 10 cycles (max_i |beta_i(end) - beta_i(end - 10 cycles)| in N m, |Lambda(end) - Lambda(end - 10)|),
and two failure flags:
  - **diverged**: the state became non-finite or |theta| > 10 rad (the arm went over; the kernel stops the
    case), or some cycle after the first two has max |e| > 10 deg, or the steady RMS exceeds 10 deg (the arm is
    pinned somewhere) or twice the best cycle's RMS plus 0.5 deg (the error grew back);
  - **transient**: some cycle's max |e| exceeded 10 deg at all (also a start-up excursion that recovered).
Outputs: a Markdown table (stdout and DIR/robustness.md), DIR/robustness.json and a PNG heat map
DIR/robustness.png (steady RMS per variant and maneuver/law, diverged cells marked).
"""
from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import time
from dataclasses import dataclass, replace
from typing import Any, Optional, Sequence

import numpy as np

from wdm_core import batch, vecsim
from wdm_core.errors import ConfigError
from wdm_core.model import PlantModel
from wdm_experiments.catalog import experiment_files

#: Maneuvers: (label, experiment whose configuration is used, test model of the paper set, of the second set).
MANEUVERS = {
    'baseline': ('delta_adaptive', 'delta_wing', 'delta_wing_b'),
    'high_rate': ('delta_high_rate', 'delta_wing', 'delta_wing_b'),
    'large_high_rate': ('delta_large_high_rate', 'delta_wing', 'delta_wing_b'),
    'f18': ('f18_adaptive', 'f18', 'f18_b'),
}
MODEL_SETS = {'paper': 1, 'second': 2}

#: Scale factors of the corners on (J, test-model moment, lift slope, c.g. distance, damping).
CORNERS = {
    'corner_all_up': (1.3, 1.3, 1.3, 1.3, 1.3),
    'corner_all_down': (0.7, 0.7, 0.7, 0.7, 0.7),
    'corner_heavy_weak': (1.3, 1.3, 0.7, 1.3, 0.7),    # heavier, weaker wing, less damping
    'corner_light_strong': (0.7, 0.7, 1.3, 0.7, 1.3),
}
#: Plant variants: realism (plant_sim parameters) or corner scales.
VARIANTS: dict[str, dict[str, Any]] = {
    'nominal': {},
    'turbulence': {'turbulence_rms': 0.05, 'turbulence_bandwidth_hz': 2.0},
    'turbulence_jitter': {'turbulence_rms': 0.05, 'turbulence_bandwidth_hz': 2.0, 'encoder_jitter_counts': 0.5},
    **{name: {'corner': scales} for name, scales in CORNERS.items()},
}
DIVERGED_MAX_DEG = 10.0
#: RK4 sub-step rate of the matrix (Hz): 4 sub-steps per control period instead of the plant's 17.  Over the
#: whole matrix the steady RMS differs from the 1 kHz run by at most the amount in docs/controller.md.
MATRIX_INTEGRATION_RATE_HZ = 250.0
DRIFT_CYCLES = 10


def scaled_model(model: PlantModel, scales: Sequence[float]) -> PlantModel:
    """The plant with J, test-model moment, lift slope, c.g. distance and damping scaled (factors, -)."""
    s_j, s_m, s_l, s_c, s_d = scales
    p = replace(model.p, inertia=model.p.inertia * s_j, lift_slope=model.p.lift_slope * s_l, c=model.p.c * s_c,
                damping_scale=model.p.damping_scale * s_d)
    tm = model.test_model
    tm = replace(tm, added_inertia=tm.added_inertia * s_j, area=tm.area * s_m, mass=tm.mass * s_m,
                 damping=tm.damping * s_m)
    return PlantModel(p, tm)


@dataclass(frozen=True)
class CaseKey:
    """Where a case sits in the matrix."""

    model_set: str
    variant: str
    maneuver: str
    law: str

    @property
    def name(self) -> str:
        return f'{self.model_set}/{self.variant}/{self.maneuver}/{self.law}'


def build_cases(model_sets: Sequence[str], variants: Sequence[str], maneuvers: Sequence[str],
                laws: Sequence[str],
                controller_sets: Optional[dict[str, Any]] = None) -> list[tuple[CaseKey, vecsim.CaseSpec]]:
    """The matrix's cases: the experiment's params files, the variant, the law (ROS parameter overrides
    ``controller_sets`` for every case, e.g. servo_compensation)."""
    out = []
    memo: dict[tuple[Any, ...], dict[str, Any]] = {}

    def merged(files: list[str], node: str, extra: dict[str, Any]) -> dict[str, Any]:
        key = (tuple(files), node, repr(sorted(extra.items())))
        if key not in memo:
            memo[key] = batch.merged_params(files, node, extra)
        return dict(memo[key])

    for ms in model_sets:
        if ms not in MODEL_SETS:
            raise ConfigError('model_set', f'must be one of {list(MODEL_SETS)}, got {ms!r}')
        for var in variants:
            if var not in VARIANTS:
                raise ConfigError('variants', f'unknown variant {var!r}; choose from {list(VARIANTS)}')
            for man in maneuvers:
                if man not in MANEUVERS:
                    raise ConfigError('maneuvers', f'unknown maneuver {man!r}; choose from {list(MANEUVERS)}')
                exp, *models = MANEUVERS[man]
                files = experiment_files(exp)
                spec = dict(VARIANTS[var])
                corner = spec.pop('corner', None)
                plant_values = merged(files, 'plant_sim', {**spec, 'test_model': models[MODEL_SETS[ms] - 1]})
                for law in laws:
                    key = CaseKey(ms, var, man, law)
                    extra = dict(controller_sets or {})
                    law_name = law
                    if law.endswith('+comp'):
                        law_name = law[:-5]
                        extra['servo_compensation'] = True
                    if law_name != 'oracle':
                        extra['adaptation_law'] = law_name
                    ctl_values = merged(files, 'adaptive_controller', extra)
                    model = None
                    if corner is not None:
                        base = vecsim.case_from_values(key.name, plant_values, ctl_values,
                                                       law='oracle' if law_name == 'oracle' else None)
                        model = scaled_model(base.plant.plant_model, corner)
                    case = vecsim.case_from_values(key.name, plant_values, ctl_values,
                                                   law='oracle' if law_name == 'oracle' else None, plant_model=model)
                    out.append((key, case))
    return out


def _worker(args: tuple[list[vecsim.CaseSpec], float, Optional[float], list[int]]) -> vecsim.VecResult:
    cases, cycles, rate, seeds = args
    parts = [vecsim.simulate([c], cycles, integration_rate_hz=rate, seed=s) for c, s in zip(cases, seeds)]
    return _concat(parts)


def _concat(parts: Sequence[vecsim.VecResult]) -> vecsim.VecResult:
    r0 = parts[0]

    def cat(attr: str) -> np.ndarray:
        return np.concatenate([getattr(p, attr) for p in parts])

    if any(p.basis != r0.basis for p in parts):
        raise ConfigError('basis', 'the cases of one matrix must share the basis functions')
    res = vecsim.VecResult(sum((p.names for p in parts), []), cat('rms_deg'), cat('max_deg'), cat('rms_true_deg'),
                           cat('beta'), cat('inertia_ratio'), cat('finite'), r0.period, max(p.steps for p in parts),
                           r0.basis)
    res.extra['excitation'] = np.concatenate([p.extra['excitation'] for p in parts])
    res.steady_rms_deg, res.time_to_steady_s = cat('steady_rms_deg'), cat('time_to_steady_s')
    return res


def run_cases(cases: Sequence[vecsim.CaseSpec], cycles: float, processes: int = 2,
              integration_rate_hz: Optional[float] = None, seed: int = 0) -> vecsim.VecResult:
    """Simulate the cases on ``processes`` worker processes (cases dealt round robin); results in case order.

    Case i draws its turbulence/jitter with seed + i, whatever the split.
    """
    n = len(cases)
    processes = max(1, min(processes, n))
    if processes == 1:
        return _worker((list(cases), cycles, integration_rate_hz, [seed + i for i in range(n)]))
    from wdm_core import vec_kernel
    vec_kernel.warm_up(cases[0].controller.config.basis)      # compile once here; the forked workers inherit it
    idx = [list(range(w, n, processes)) for w in range(processes)]
    jobs = [([cases[i] for i in ids], cycles, integration_rate_hz, [seed + i for i in ids]) for ids in idx]
    ctx = multiprocessing.get_context('fork')
    with ctx.Pool(processes) as pool:
        parts = pool.map(_worker, jobs)
    order = np.argsort(np.concatenate(idx))
    merged = _concat(parts)
    for attr in ('rms_deg', 'max_deg', 'rms_true_deg', 'beta', 'inertia_ratio', 'finite', 'steady_rms_deg',
                 'time_to_steady_s'):
        setattr(merged, attr, getattr(merged, attr)[order])
    merged.names = [merged.names[i] for i in order]
    merged.extra['excitation'] = merged.extra['excitation'][order]
    return merged


def case_metrics(res: vecsim.VecResult, i: int) -> dict[str, Any]:
    """Steady RMS, time to steady, drift, divergence of case i (module docstring), degrees and seconds."""
    rms = res.rms_deg[i]
    steady, t_ss = float(res.steady_rms_deg[i]), float(res.time_to_steady_s[i])
    tail = res.rms_true_deg[i][-2:]
    best = float(np.nanmin(rms)) if np.any(np.isfinite(rms)) else math.nan
    d = min(DRIFT_CYCLES, len(rms) - 1)
    beta_drift = float(np.max(np.abs(res.beta[i, -1] - res.beta[i, -1 - d]))) if d > 0 else math.nan
    ratio_drift = float(abs(res.inertia_ratio[i, -1] - res.inertia_ratio[i, -1 - d])) if d > 0 else math.nan
    max_e = float(np.nanmax(res.max_deg[i])) if np.any(np.isfinite(res.max_deg[i])) else math.inf
    late = res.max_deg[i][2:]
    max_late = float(np.nanmax(late)) if late.size and np.any(np.isfinite(late)) else 0.0
    reasons = []
    if not res.finite[i] or not np.all(np.isfinite(rms)):
        reasons.append('blew up')
    if max_late > DIVERGED_MAX_DEG:
        reasons.append(f'max |e| {max_late:.1f} deg after cycle 1')
    if math.isfinite(steady) and steady > DIVERGED_MAX_DEG:
        reasons.append(f'steady RMS {steady:.1f} deg')
    elif math.isfinite(steady) and steady > 2.0 * best + 0.5:
        reasons.append('error grew back')
    return {'name': res.names[i], 'steady_rms_deg': steady, 'steady_rms_true_deg': float(np.mean(tail)),
            'time_to_steady_s': t_ss, 'best_cycle_rms_deg': best, 'max_error_deg': max_e,
            'beta_drift_Nm': beta_drift, 'inertia_ratio_drift': ratio_drift,
            'basis': list(res.basis), 'final_beta': [float(b) for b in res.beta[i, -1]],
            'final_inertia_ratio': float(res.inertia_ratio[i, -1]),
            'pe_rms_Nm': float(res.extra['excitation'][i, 0]), 'cov_trace': float(res.extra['excitation'][i, 1]),
            'cov_min_eig': float(res.extra['excitation'][i, 2]),
            'diverged': bool(reasons), 'why': ', '.join(reasons), 'transient': max_e > DIVERGED_MAX_DEG,
            'cycles_rms_deg': [float(x) for x in rms]}


def markdown_table(keys: Sequence[CaseKey], metrics: Sequence[dict[str, Any]]) -> str:
    """One row per case: steady RMS (encoder / true), time to steady, drift, divergence."""
    lines = ['| set | variant | maneuver | law | steady RMS (deg) | true-angle RMS (deg) | to steady (s) | '
             'beta drift (N m) | Lambda drift | Lambda | max abs(e) (deg) | diverged |',
             '|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---|']
    for k, m in zip(keys, metrics):
        lines.append(f"| {k.model_set} | {k.variant} | {k.maneuver} | {k.law} | {m['steady_rms_deg']:.3f} | "
                     f"{m['steady_rms_true_deg']:.3f} | {m['time_to_steady_s']:.0f} | {m['beta_drift_Nm']:.3f} | "
                     f"{m['inertia_ratio_drift']:.3f} | {m['final_inertia_ratio']:.3f} | "
                     f"{m['max_error_deg']:.1f}{' (transient)' if m['transient'] else ''} | "
                     f"{'**yes**: ' + m['why'] if m['diverged'] else 'no'} |")
    return '\n'.join(lines)


def heat_map(path: str, keys: Sequence[CaseKey], metrics: Sequence[dict[str, Any]], title: str) -> None:
    """PNG heat map: rows = (set, variant), columns = (maneuver, law); colour = steady RMS (log), X = diverged."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm
    rows = sorted({(k.model_set, k.variant) for k in keys}, key=lambda r: (r[0], list(VARIANTS).index(r[1])))
    cols = sorted({(k.maneuver, k.law) for k in keys}, key=lambda c: (list(MANEUVERS).index(c[0]), c[1]))
    grid = np.full((len(rows), len(cols)), np.nan)
    div = np.zeros_like(grid, dtype=bool)
    trans = np.zeros_like(grid, dtype=bool)
    for k, m in zip(keys, metrics):
        r, c = rows.index((k.model_set, k.variant)), cols.index((k.maneuver, k.law))
        grid[r, c] = m['steady_rms_deg'] if math.isfinite(m['steady_rms_deg']) else np.nan
        div[r, c] = m['diverged']
        trans[r, c] = m['transient']
    fig, ax = plt.subplots(figsize=(1.1 * len(cols) + 3, 0.45 * len(rows) + 2))
    finite = grid[np.isfinite(grid)]
    vmax = max(1.0, float(finite.max()) if finite.size else 1.0)
    norm = LogNorm(vmin=max(0.05, float(finite.min()) if finite.size else 0.05), vmax=vmax)
    im = ax.imshow(np.where(np.isfinite(grid), grid, vmax), cmap='viridis', norm=norm, aspect='auto')
    for r in range(len(rows)):
        for c in range(len(cols)):
            text = 'DIV' if div[r, c] else f'{grid[r, c]:.2f}' + ('*' if trans[r, c] else '')
            ax.text(c, r, text, ha='center', va='center', fontsize=7, color='red' if div[r, c] else 'white')
    ax.set_xticks(range(len(cols)), [f'{m}\n{law}' for m, law in cols], fontsize=7, rotation=45, ha='right')
    ax.set_yticks(range(len(rows)), [f'{s}: {v}' for s, v in rows], fontsize=7)
    fig.colorbar(im, ax=ax, label='steady RMS (deg)')
    ax.set_title(title + '\n(DIV = diverged, * = a transient above 10 deg)', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The matrix's options of wdm_batch."""
    ap.add_argument('--robustness', action='store_true', help='run the robustness matrix (wdm_experiments.robustness)')
    ap.add_argument('--model-set', default='both', help='paper, second or both (robustness)')
    ap.add_argument('--laws', default='gradient,prediction_error',
                    help='comma list of gradient, prediction_error, oracle, each optionally +comp (servo-lag '
                         'compensation) (robustness)')
    ap.add_argument('--variants', default=','.join(VARIANTS), help='comma list of plant variants (robustness)')
    ap.add_argument('--maneuvers', default=','.join(MANEUVERS), help='comma list of maneuvers (robustness)')
    ap.add_argument('--processes', type=int, default=2, help='worker processes (robustness; default 2 = both cores)')
    ap.add_argument('--integration-rate', type=float, default=MATRIX_INTEGRATION_RATE_HZ,
                    help='RK4 sub-step rate, Hz (robustness; default %(default)s: the matrix statistics agree with '
                         '1000 Hz, the plant_sim rate, docs/controller.md; 0 = the plant_sim file\'s rate)')


def main_matrix(args: argparse.Namespace, controller_sets: dict[str, Any]) -> int:
    """Run the matrix from parsed wdm_batch arguments; print the table; write DIR/robustness.{md,json,png}."""
    sets = ['paper', 'second'] if args.model_set == 'both' else [s.strip() for s in args.model_set.split(',')]
    laws = [s.strip() for s in args.laws.split(',') if s.strip()]
    cycles = args.cycles if args.cycles is not None else 30.0
    t0 = time.perf_counter()
    built = build_cases(sets, [v.strip() for v in args.variants.split(',')],
                        [m.strip() for m in args.maneuvers.split(',')], laws, controller_sets)
    keys = [k for k, _ in built]
    t1 = time.perf_counter()
    res = run_cases([c for _, c in built], cycles, args.processes, args.integration_rate or None)
    t2 = time.perf_counter()
    metrics = [case_metrics(res, i) for i in range(len(keys))]
    n_div = sum(m['diverged'] for m in metrics)
    n_tr = sum(m['transient'] for m in metrics)
    sim_s = len(keys) * cycles * res.period
    summary = (f'robustness matrix: {len(keys)} cases x {cycles:g} cycles = {sim_s:.0f} s simulated; '
               f'{n_div} diverged, {n_tr} with a transient above 10 deg; wall {t2 - t0:.1f} s '
               f'(set-up {t1 - t0:.1f} s, simulation {t2 - t1:.1f} s, '
               f'{args.processes} processes, {sim_s / max(t2 - t0, 1e-9):.0f}x real time)')
    table = markdown_table(keys, metrics)
    print(table)
    print(summary, flush=True)
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        with open(os.path.join(args.out, 'robustness.md'), 'w', encoding='utf-8') as fh:
            fh.write(table + '\n\n' + summary + '\n')
        with open(os.path.join(args.out, 'robustness.json'), 'w', encoding='utf-8') as fh:
            json.dump({'summary': summary, 'wall_s': t2 - t0,
                       'cases': [{**k.__dict__, **m} for k, m in zip(keys, metrics)]}, fh, indent=1)
        heat_map(os.path.join(args.out, 'robustness.png'), keys, metrics, summary.split(';')[0])
        print(f'wrote {args.out}/robustness.md, robustness.json, robustness.png')
    return 0
