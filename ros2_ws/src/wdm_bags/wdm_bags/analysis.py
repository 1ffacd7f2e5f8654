"""Tracking metrics of a run, per maneuver cycle.  Pure Python + numpy (no ROS).

Inputs are arrays in SI units (s, rad); reported numbers are in degrees and seconds.

Definitions (also in the report and the package README):
- error e = theta_d - theta (ControllerState.e, rad), reported in deg;
- per cycle (ControllerState.maneuver_cycle): RMS and max |e| over the cycle's samples;
- per-cycle settling time: seconds from the cycle's first sample until |e| stays inside
  +-band_deg (default 1.0 deg) for the rest of that cycle (None when the cycle's last sample
  is outside the band);
- run time to steady state: the start of the first cycle k from which every cycle's RMS
  error is <= (1 + rel_tol) * RMS_final + abs_tol_deg, where RMS_final is the median RMS of
  the last k = min(3, max(1, n // 3)) of the n cycles (so a short run is judged by its last
  cycle; defaults rel_tol = 0.10, abs_tol_deg = 0.05); reported as the cycle index and as
  seconds since the first sample of the run.
- safe-hold steps (ControllerState.e = NaN: no valid sample, the controller holds) are not
  errors: RMS, max and settling use only the steps with a finite e, and each cycle and the
  run count their safe-hold steps separately (``hold_steps``); a cycle with no valid step
  has RMS / max None.
"""

import math
from dataclasses import asdict, dataclass, field
from typing import Dict, List, Optional

import numpy as np


@dataclass
class CycleMetrics:
    """Numbers of one maneuver cycle (deg, s)."""

    cycle: int
    t_start_s: float
    t_end_s: float
    samples: int
    rms_error_deg: Optional[float]
    max_error_deg: Optional[float]
    settling_time_s: Optional[float]
    estimates_at_end: Dict[str, float] = field(default_factory=dict)
    hold_steps: int = 0


@dataclass
class RunMetrics:
    """Numbers of a whole run (deg, s)."""

    label: str
    cycles: List[CycleMetrics]
    rms_error_deg: Optional[float]
    max_error_deg: Optional[float]
    steady_state_cycle: Optional[int]
    time_to_steady_state_s: Optional[float]
    steady_state_rms_deg: Optional[float]
    definitions: Dict[str, float] = field(default_factory=dict)
    hold_steps: int = 0

    def to_dict(self) -> Dict:
        """Plain dict (for JSON)."""
        return asdict(self)


def _rms(x: np.ndarray) -> Optional[float]:
    return float(math.sqrt(float(np.mean(np.square(x))))) if x.size else None


def _max_abs(x: np.ndarray) -> Optional[float]:
    return float(np.max(np.abs(x))) if x.size else None


def settling_time(t: np.ndarray, e: np.ndarray, band: float) -> Optional[float]:
    """Seconds from t[0] until |e| stays <= band (same unit as e) to the end; None if never."""
    if t.size == 0:
        return None
    outside = np.nonzero(np.abs(e) > band)[0]
    if outside.size == 0:
        return 0.0
    last = int(outside[-1])
    if last == t.size - 1:
        return None
    return float(t[last + 1] - t[0])


def final_count(n: int) -> int:
    """How many of n cycles define the final (steady) RMS: min(3, max(1, n // 3))."""
    return min(3, max(1, n // 3))


def steady_state(rms: List[float], rel_tol: float, abs_tol: float) -> Optional[int]:
    """Index of the first cycle from which every RMS is within tolerance of the final RMS."""
    if not rms:
        return None
    final = float(np.median(rms[-final_count(len(rms)):]))
    limit = (1.0 + rel_tol) * final + abs_tol
    k = len(rms)
    while k > 0 and rms[k - 1] <= limit:
        k -= 1
    return k if k < len(rms) else None


def run_metrics(label: str, t: np.ndarray, e: np.ndarray, cycle: np.ndarray,
                est_t: Optional[np.ndarray] = None,
                estimates: Optional[Dict[str, np.ndarray]] = None,
                band_deg: float = 1.0, rel_tol: float = 0.10,
                abs_tol_deg: float = 0.05) -> RunMetrics:
    """Metrics of one run.

    t: step times (s); e: tracking error (rad, NaN = safe-hold step); cycle: maneuver cycle
    index per step;
    est_t / estimates: times (s) and named estimate series for the per-cycle end values.
    """
    e_deg = np.degrees(np.asarray(e, dtype=float))
    t = np.asarray(t, dtype=float)
    cycle = np.asarray(cycle)
    cycles: List[CycleMetrics] = []
    valid = np.isfinite(e_deg)
    for k in sorted(set(int(c) for c in cycle)):
        sel = cycle == k
        tk_all = t[sel]
        ok = valid[sel]
        tk, ek = tk_all[ok], e_deg[sel][ok]
        end_values: Dict[str, float] = {}
        if est_t is not None and estimates:
            idx = int(np.searchsorted(est_t, tk_all[-1], side='right')) - 1
            if idx >= 0:
                end_values = {name: float(series[idx]) for name, series in estimates.items()}
        cycles.append(CycleMetrics(
            cycle=k, t_start_s=float(tk_all[0] - t[0]), t_end_s=float(tk_all[-1] - t[0]),
            samples=int(tk.size), rms_error_deg=_rms(ek), max_error_deg=_max_abs(ek),
            settling_time_s=settling_time(tk, ek, band_deg), estimates_at_end=end_values,
            hold_steps=int(tk_all.size - tk.size)))
    measured = [c for c in cycles if c.rms_error_deg is not None]
    rms = [c.rms_error_deg for c in measured]
    ss = steady_state(rms, rel_tol, abs_tol_deg)
    e_ok = e_deg[valid]
    return RunMetrics(
        label=label, cycles=cycles, rms_error_deg=_rms(e_ok), max_error_deg=_max_abs(e_ok),
        steady_state_cycle=measured[ss].cycle if ss is not None else None,
        time_to_steady_state_s=measured[ss].t_start_s if ss is not None else None,
        steady_state_rms_deg=(float(np.median(rms[-final_count(len(rms)):])) if rms else None),
        hold_steps=int(e_deg.size - e_ok.size),
        definitions={'band_deg': band_deg, 'rel_tol': rel_tol, 'abs_tol_deg': abs_tol_deg})
