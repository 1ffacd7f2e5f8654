"""A test-only backend, built the way a new backend is (wdm_hw_bridge/backends/__init__.py): this module, one
REGISTRY line (added by the test) and its parameter file (config/hw_bridge_loopback.yaml).

The "device" is the core's plant in this process (wdm_hw_bridge.emulator.rig.Rig): the servo pulse it is sent
becomes the wing command through the configured servo map, and every poll advances the plant to ``now`` and
returns its encoder count.  No clock is read: every call gets ``now`` (s).
"""
from __future__ import annotations

from typing import Dict, Optional

from wdm_hw_bridge.backends.base import Backend, BackendError, EncoderSample, PollResult
from wdm_hw_bridge.emulator.rig import Rig, RigOptions
from wdm_hw_bridge.mapping import ServoMap


class LoopbackBackend(Backend):
    name = 'loopback'

    def __init__(self, cfg, safe_pulse_us: float) -> None:
        self.servo = ServoMap(cfg.servo_neutral_us, cfg.servo_us_per_rad, cfg.servo_min_us, cfg.servo_max_us)
        self.counts_per_rev = cfg.counts_per_rev
        self.pulse_us: Optional[float] = None
        self.safe_pulse_us = safe_pulse_us
        self.rig: Optional[Rig] = None
        self.t0: Optional[float] = None
        self.polls = 0

    def open(self, now: float) -> None:
        if self.rig is not None:
            raise BackendError('loopback: already open')
        self.rig = Rig(RigOptions(counts_per_rev=self.counts_per_rev))
        self.t0 = now

    def poll(self, now: float) -> PollResult:
        assert self.rig is not None and self.t0 is not None
        phi = self.servo.phi(self.pulse_us if self.pulse_us is not None else self.safe_pulse_us)
        self.rig.advance(now - self.t0, phi)
        self.polls += 1
        return PollResult(samples=[EncoderSample(t=now, counts=self.rig.counts())])

    def set_output(self, now: float, pulse_us: Optional[float]) -> None:
        self.pulse_us = pulse_us

    def close(self) -> None:
        self.pulse_us = None
        self.rig = None

    def stats(self) -> Dict[str, int]:
        return {'polls': self.polls}
