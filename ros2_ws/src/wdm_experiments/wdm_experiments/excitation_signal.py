"""The open-loop excitation of the model validation: a multi-frequency wing incidence.

phi(t) = phi_offset + sum_i amplitude_i * sin(2 pi f_i t + phase_i), faded in and out over
``ramp_s`` (a raised-cosine window) so the run starts and ends at the offset.  The paper
applied "an input containing several frequencies" to the servo (Figs. 3-5).  Pure Python.
Units: rad, s, Hz.
"""

import math
from dataclasses import dataclass
from typing import Tuple

from wdm_core.errors import ConfigError


@dataclass(frozen=True)
class Excitation:
    """offset (rad), amplitudes (rad), frequencies (Hz), phases (rad), duration (s), ramp (s)."""

    offset: float
    amplitudes: Tuple[float, ...]
    frequencies: Tuple[float, ...]
    phases: Tuple[float, ...]
    duration: float
    ramp: float

    def validate(self) -> 'Excitation':
        """Raise ConfigError naming the bad field; returns self."""
        if not self.amplitudes or len(self.amplitudes) != len(self.frequencies):
            raise ConfigError('frequencies_hz', 'give one frequency per amplitude (>= 1)')
        if len(self.phases) not in (0, len(self.amplitudes)):
            raise ConfigError('phases_deg', 'give one phase per amplitude, or none')
        if any(f <= 0 or not math.isfinite(f) for f in self.frequencies):
            raise ConfigError('frequencies_hz', 'frequencies must be finite and > 0 Hz')
        if sum(abs(a) for a in self.amplitudes) + abs(self.offset) > math.radians(45.0):
            raise ConfigError('amplitudes_deg', 'offset + sum of amplitudes must stay within the '
                              'servo travel of 45 deg')
        if self.duration <= 0:
            raise ConfigError('duration_s', 'must be > 0 s')
        if self.ramp < 0 or 2 * self.ramp > self.duration:
            raise ConfigError('ramp_s', 'must be >= 0 and at most half the duration')
        return self

    def phi(self, t: float) -> float:
        """Wing incidence command (rad) at time t (s) since the start; offset outside [0, T]."""
        if t <= 0.0 or t >= self.duration:
            return self.offset
        phases = self.phases or tuple(0.0 for _ in self.amplitudes)
        value = sum(a * math.sin(2 * math.pi * f * t + p)
                    for a, f, p in zip(self.amplitudes, self.frequencies, phases))
        w = 1.0
        if self.ramp > 0:
            edge = min(t, self.duration - t)
            if edge < self.ramp:
                w = 0.5 - 0.5 * math.cos(math.pi * edge / self.ramp)
        return self.offset + w * value
