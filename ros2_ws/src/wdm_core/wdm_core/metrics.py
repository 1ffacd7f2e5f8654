"""Tracking metrics of a run, one definition for every tool (batch runner, robustness matrix, compare).

Inputs per control step: its time t (s, ascending), the tracking error e = theta_d - theta (rad; NaN marks a
safe-hold step: no valid sample, not an error), its maneuver cycle index, and the maneuver period P (s).
Results are in degrees and seconds; times are counted from the run's first step.

1. **Cycle**: the steps with one maneuver cycle index.  Per cycle: RMS and max |e| over its steps with a finite
   e (NaN when it has none), its safe-hold steps counted apart.  A cycle is **complete** when its steps span at
   least P - 2.5 dt (dt: the median step interval), i.e. the record covers it but for the sample-grid offset
   and a step's timing jitter at either end; the first cycle of a record started late and the last of a run
   stopped early are not complete.
2. **Steady-state RMS** S: the mean of the per-cycle RMS of the last two complete cycles (the last one when
   there is only one).  Bound B = (1 + REL_TOL) * S + ABS_TOL_DEG, REL_TOL = 0.15, ABS_TOL_DEG = 0.05 deg.
3. **Sliding one-period RMS**: for every step i, the RMS of the finite e over the window of steps j with
   t_i <= t_j < t_i + P (one whole maneuver, every phase of it once, so it compares with a cycle's RMS
   wherever it starts).  A window is *inside the record* when t_last - t_i >= P - 2.5 dt (the completeness
   rule of 1); a window without a finite e counts as above any bound.
4. **Time to steady state** t_ss: the earliest step time from which every window inside the record has its
   RMS <= B (0.0 when the first window already is); None ("never") when the last window is above B (the
   error still grows) or no window is inside the record (a run shorter than one period).  The windows that
   start at cycle starts are the cycles, so this is the per-cycle rule ("the first cycle from which every
   cycle stays within the bound") resolved to one step instead of one 16.7 s cycle.
   **Steady cycle**: the cycle of the step at t_ss.
5. **Settling time of a cycle**: seconds from its first valid step until |e| stays within +-band_deg
   (default 1.0 deg) for the rest of that cycle (None when its last valid step is outside the band).

Why this definition: the steady value and the tolerances are the batch runner's (so the steady RMS of every
experiment and of the robustness matrix keeps its documented value); the median of the last n // 3 cycles
that compare used judged a short run by one cycle.  The sliding window resolves "steady within 60 s of a cold
start" (issue 11) to a step; the cycle granularity left only 50.1 s or 66.8 s.  docs/metrics.md has the
reasoning and an example.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike

REL_TOL = 0.15        # relative steady-state tolerance (-)
ABS_TOL_DEG = 0.05    # absolute steady-state tolerance (deg)
BAND_DEG = 1.0        # settling band of a cycle (deg)
EDGE_STEPS = 2.5      # a cycle / window may miss this many step intervals of P and still be complete


@dataclass
class CycleMetrics:
    """One maneuver cycle (deg, s since the run's first step)."""

    cycle: int
    t_start_s: float
    t_end_s: float
    samples: int                      # steps with a finite e
    hold_steps: int                   # safe-hold steps (e = NaN)
    complete: bool
    rms_error_deg: float              # NaN: no valid step
    max_error_deg: float
    settling_time_s: Optional[float]


@dataclass
class RunMetrics:
    """A whole run (deg, s); ``definitions``: the tolerances and period used."""

    cycles: list[CycleMetrics]
    rms_error_deg: float
    max_error_deg: float
    steady_state_rms_deg: float       # NaN: no complete cycle
    time_to_steady_state_s: Optional[float]
    steady_state_cycle: Optional[int]
    hold_steps: int
    definitions: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (for JSON)."""
        return asdict(self)


def step_interval(t: np.ndarray) -> float:
    """Median step interval (s) of step times t (s); 0.0 with fewer than two steps."""
    d = np.diff(t)
    d = d[d > 0.0]
    return float(np.median(d)) if d.size else 0.0


def settling_time(t: np.ndarray, e: np.ndarray, band: float) -> Optional[float]:
    """Seconds from t[0] (s) until |e| stays <= band (same unit as e) to the end; None if never."""
    if t.size == 0:
        return None
    outside = np.nonzero(np.abs(e) > band)[0]
    if outside.size == 0:
        return 0.0
    last = int(outside[-1])
    if last == t.size - 1:
        return None
    return float(t[last + 1] - t[0])


def steady_rms(cycle_rms_deg: Sequence[float], complete: Sequence[bool]) -> float:
    """Steady-state RMS (deg): mean of the last two complete cycles' RMS (deg); NaN without one."""
    full = [r for r, ok in zip(cycle_rms_deg, complete) if ok and math.isfinite(r)]
    tail = full[-2:]
    return sum(tail) / len(tail) if tail else math.nan


def window_rms_deg(t: np.ndarray, e: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """(RMS (deg) of the finite e over [t_i, t_i + period) for every step i, NaN when none is finite;
    inside: the window lies in the record).  t in s, e in rad, period in s."""
    ok = np.isfinite(e)
    sq = np.concatenate(([0.0], np.cumsum(np.where(ok, e, 0.0) ** 2)))
    cnt = np.concatenate(([0], np.cumsum(ok)))
    end = np.searchsorted(t, t + period, side='left')
    n = cnt[end] - cnt[:-1] if t.size else np.zeros(0)
    with np.errstate(invalid='ignore', divide='ignore'):
        r = np.degrees(np.sqrt((sq[end] - sq[:-1]) / n))
    r[n == 0] = np.nan
    inside = (t[-1] - t) >= period - EDGE_STEPS * step_interval(t) if t.size else np.zeros(0, bool)
    return r, inside


def time_to_steady(t: np.ndarray, e: np.ndarray, period: float, bound_deg: float) -> Optional[float]:
    """Time to steady state (s since t[0]; definition 4 of the module docstring) for the bound (deg)."""
    if t.size == 0 or not math.isfinite(bound_deg):
        return None
    r, inside = window_rms_deg(t, e, period)
    idx = np.nonzero(inside)[0]
    if idx.size == 0:
        return None
    above = ~(r[idx] <= bound_deg)          # NaN (no valid step) counts as above
    if above[-1]:
        return None
    if not above.any():
        return 0.0
    last = int(idx[np.nonzero(above)[0][-1]])
    return float(t[last + 1] - t[0])


def run_metrics(t: ArrayLike, e: ArrayLike, cycle: ArrayLike, period: float,
                band_deg: float = BAND_DEG, rel_tol: float = REL_TOL,
                abs_tol_deg: float = ABS_TOL_DEG) -> RunMetrics:
    """Metrics of one run: t (s), e (rad, NaN = safe-hold step), cycle (index per step), period (s)."""
    t_a = np.asarray(t, dtype=float)
    e_a = np.asarray(e, dtype=float)
    c_a = np.asarray(cycle, dtype=np.int64)
    if not (t_a.shape == e_a.shape == c_a.shape):
        raise ValueError(f'run_metrics: t, e and cycle differ in length ({t_a.size}, {e_a.size}, {c_a.size})')
    if not (period > 0.0 and math.isfinite(period)):
        raise ValueError(f'run_metrics: the maneuver period must be > 0 s, got {period!r}')
    if t_a.size and np.any(np.diff(t_a) < 0.0):
        order = np.argsort(t_a, kind='stable')
        t_a, e_a, c_a = t_a[order], e_a[order], c_a[order]
    t0 = float(t_a[0]) if t_a.size else 0.0
    dt = step_interval(t_a)
    e_deg = np.degrees(e_a)
    valid = np.isfinite(e_deg)
    cycles: list[CycleMetrics] = []
    for k in np.unique(c_a):
        sel = c_a == k
        tk_all = t_a[sel]
        ok = valid[sel]
        tk, ek = tk_all[ok], e_deg[sel][ok]
        cycles.append(CycleMetrics(
            cycle=int(k), t_start_s=float(tk_all[0] - t0), t_end_s=float(tk_all[-1] - t0), samples=int(tk.size),
            hold_steps=int(tk_all.size - tk.size),
            complete=bool(tk_all[-1] - tk_all[0] >= period - EDGE_STEPS * dt),
            rms_error_deg=float(np.sqrt(np.mean(np.square(ek)))) if ek.size else math.nan,
            max_error_deg=float(np.max(np.abs(ek))) if ek.size else math.nan,
            settling_time_s=settling_time(tk, ek, band_deg)))
    steady = steady_rms([c.rms_error_deg for c in cycles], [c.complete for c in cycles])
    t_ss = time_to_steady(t_a, e_a, period, (1.0 + rel_tol) * steady + abs_tol_deg)
    ss_cycle = None
    if t_ss is not None:
        ss_cycle = int(c_a[int(np.searchsorted(t_a - t0, t_ss - 1e-12))])
    e_ok = e_deg[valid]
    return RunMetrics(
        cycles=cycles, rms_error_deg=float(np.sqrt(np.mean(np.square(e_ok)))) if e_ok.size else math.nan,
        max_error_deg=float(np.max(np.abs(e_ok))) if e_ok.size else math.nan,
        steady_state_rms_deg=steady, time_to_steady_state_s=t_ss, steady_state_cycle=ss_cycle,
        hold_steps=int(e_deg.size - e_ok.size),
        definitions={'period_s': period, 'band_deg': band_deg, 'rel_tol': rel_tol, 'abs_tol_deg': abs_tol_deg})
