"""Tracking metrics of a recorded run, per maneuver cycle: wdm_core.metrics (the one definition, shared
with the batch runner and the robustness matrix) plus the estimates at each cycle's end.  No ROS.

Inputs are arrays in SI units (s, rad); reported numbers are in degrees and seconds.  The definitions
(complete cycle, steady-state RMS, the sliding one-period window of the time to steady state, settling
time) are in wdm_core/metrics.py and docs/metrics.md.
"""

import math
from dataclasses import dataclass, field, fields
from typing import Any, Dict, List, Optional

import numpy as np

from wdm_core import metrics as core
from wdm_core.trajectory import PRESETS


@dataclass
class CycleMetrics(core.CycleMetrics):
    """wdm_core.metrics.CycleMetrics and the named estimates at the cycle's last step."""

    estimates_at_end: Dict[str, float] = field(default_factory=dict)


@dataclass
class RunMetrics(core.RunMetrics):
    """wdm_core.metrics.RunMetrics of one labelled run."""

    label: str = ''

    def to_dict(self) -> Dict[str, Any]:
        """Plain dict for JSON (NaN -> None)."""
        return _no_nan(super().to_dict())


def _no_nan(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _no_nan(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_no_nan(v) for v in x]
    return x


def run_metrics(label: str, t: np.ndarray, e: np.ndarray, cycle: np.ndarray, period: float,
                est_t: Optional[np.ndarray] = None,
                estimates: Optional[Dict[str, np.ndarray]] = None,
                band_deg: float = core.BAND_DEG, rel_tol: float = core.REL_TOL,
                abs_tol_deg: float = core.ABS_TOL_DEG) -> RunMetrics:
    """Metrics of one run: t (s), e (rad, NaN = safe-hold step), cycle index per step, period (s);
    est_t / estimates: times (s, same origin as t) and named estimate series for the per-cycle end values."""
    t = np.asarray(t, dtype=float)
    cycle = np.asarray(cycle)
    m = core.run_metrics(t, e, cycle, period, band_deg, rel_tol, abs_tol_deg)
    cycles: List[CycleMetrics] = []
    t0 = float(t.min()) if t.size else 0.0
    for c in m.cycles:
        end_values: Dict[str, float] = {}
        if est_t is not None and estimates and est_t.size:
            idx = int(np.searchsorted(est_t, t0 + c.t_end_s, side='right')) - 1
            if idx >= 0:
                end_values = {name: float(series[idx]) for name, series in estimates.items()}
        cycles.append(CycleMetrics(**{f.name: getattr(c, f.name) for f in fields(c)},
                                   estimates_at_end=end_values))
    base = {f.name: getattr(m, f.name) for f in fields(m)}
    base['cycles'] = cycles
    return RunMetrics(**base, label=label)


def maneuver_period(attachments: List[tuple], t: np.ndarray, cycle: np.ndarray) -> tuple[Optional[float], str]:
    """(maneuver period (s), how it was found) of a recorded run.

    From the run configuration the recorder attached (the ``trajectory`` preset of the adaptive_controller
    parameter files: wdm_core.trajectory.PRESETS) when every attached file names a preset of one period;
    otherwise estimated from the record's cycle boundaries (the first step of each cycle, accurate to a
    step interval divided by the cycles between the first and the last boundary); None when neither works.
    """
    import yaml
    periods = set()
    for name, data in attachments:
        if not str(name).endswith(('.yaml', '.yml')):
            continue
        try:
            doc = yaml.safe_load(data)
        except yaml.YAMLError:
            continue
        block = ((doc or {}).get('adaptive_controller') or {}).get('ros__parameters') or {} \
            if isinstance(doc, dict) else {}
        preset = block.get('trajectory') if isinstance(block, dict) else None
        if isinstance(preset, str) and preset in PRESETS:
            periods.add(PRESETS[preset].period)
    if len(periods) == 1:
        return periods.pop(), 'from the run configuration (trajectory preset)'
    t = np.asarray(t, dtype=float)
    cycle = np.asarray(cycle)
    firsts = [(int(k), float(t[np.argmax(cycle == k)])) for k in np.unique(cycle)]
    bounds = [(k, tk) for (k0, _), (k, tk) in zip(firsts, firsts[1:]) if k == k0 + 1]
    if len(bounds) >= 2 and bounds[-1][0] > bounds[0][0]:
        return ((bounds[-1][1] - bounds[0][1]) / (bounds[-1][0] - bounds[0][0]),
                'estimated from the cycle boundaries')
    if len(bounds) == 1 and firsts[0][0] == 0:
        return bounds[0][1] - float(t[0]), 'estimated from the first cycle boundary'
    return None, 'unknown'
