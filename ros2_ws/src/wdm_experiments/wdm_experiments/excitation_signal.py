"""The open-loop excitation of the model validation: a multi-frequency wing incidence.

phi(t) = phi_offset + sum_i amplitude_i * sin(2 pi f_i t + phase_i), faded in and out over
``ramp_s`` (a raised-cosine window) so the run starts and ends at the offset.  The paper
applied "an input containing several frequencies" to the servo (Figs. 3-5).  Pure Python.
Units: rad, s, Hz.  :data:`SCHEMA`: the excitation node's parameters (one declaration each).
"""

import math
from dataclasses import dataclass, replace
from typing import Tuple

from wdm_core.control import SCHEMA as _CONTROLLER
from wdm_core.errors import ConfigError
from wdm_core.schema import Param, Schema

_CTL = _CONTROLLER.by_name

#: The excitation node's parameters (wdm_core.schema; all read-only).
SCHEMA = Schema('excitation', (
    Param('offset_deg', 0.0, 'mean wing incidence phi', unit='deg', min=-45.0, max=45.0),
    Param('amplitudes_deg', [4.0, 3.0, 2.0], 'amplitude of each sine', unit='deg'),
    Param('frequencies_hz', [0.2, 0.7, 1.4], 'frequency of each sine', unit='Hz'),
    Param('phases_deg', [0.0, 60.0, 150.0], 'phase of each sine; [] = all 0', unit='deg'),
    Param('duration_s', 30.0, 'length of the excitation; the node then exits', unit='s', min=0.1, max=3600.0),
    Param('ramp_s', 2.0, 'raised-cosine fade in/out', unit='s', min=0.0, max=600.0),
    Param('trigger', 'timer', "'timer' (real time, rate_hz) or 'sample' (one per encoder sample)",
          choices=('timer', 'sample')),
    Param('rate_hz', 61.03, 'command rate in timer mode', unit='Hz', min=1.0, max=1000.0),
    Param('min_subscribers', 1, 'start only once /wdm/wing_cmd has this many subscribers (plant or servo bridge, '
          '+ 1 for a recorder), so no command goes unrecorded', min=0, max=100),
    Param('ready_wait_for', '', 'comma-separated node names (e.g. plant_sim,wdm_bag_recorder) whose '
          '/wdm/ready announcement the first command waits for, /wdm/wing_cmd matched in both directions '
          '(wdm_ros.readiness); empty = only min_subscribers'),
    # the controller's input guard (wdm_core/input_guard.py): the same declarations, the excitation's ranges
    replace(_CTL['safe_phi_deg'], description='phi held while an encoder sample is rejected, marked fault by '
            'its source or (timer) not fresh', min=-45.0, max=45.0),
    replace(_CTL['stale_periods'], description='trigger timer: the newest good sample older than this many '
            'periods of rate_hz holds safe_phi_deg'),
    _CTL['theta_min_deg'], _CTL['theta_max_deg'], _CTL['max_theta_rate_deg_s'], _CTL['max_future_s'],
    replace(_CTL['resume_samples'], description='after a hold: consecutive good samples before the excitation '
            'resumes', min=1),
    replace(_CTL['resume_ramp_s'], description='after a hold: blend from safe_phi_deg back onto the excitation '
            'over this time'),
), checks=(lambda s: excitation(s).validate(),), settings_name='ExcitationSettings',
   namespace={'period': property(lambda self: 1.0 / self.rate_hz, doc='Command period 1/rate_hz, s.')})


def excitation(s) -> 'Excitation':
    """The Excitation of the node's settings ``s`` (SCHEMA.settings_type: fields in rad, Hz, s); not validated."""
    return Excitation(offset=s.offset, amplitudes=tuple(s.amplitudes), frequencies=tuple(s.frequencies_hz),
                      phases=tuple(s.phases), duration=s.duration_s, ramp=s.ramp_s)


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
