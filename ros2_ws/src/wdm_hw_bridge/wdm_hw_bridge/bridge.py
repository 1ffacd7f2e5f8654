"""The bridge logic between a backend and the ROS node (no rclpy, no clock).

``Bridge.step(now)`` polls the device, runs the safety checks and writes the servo;
it returns the encoder readings that may be published.  ``now`` is host monotonic
time in s; readings carry their sample time on the same base.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

from .backends import Backend, make_backend
from .config import BridgeConfig
from .mapping import EncoderMap, ServoMap
from .safety import Supervisor

OK, WARN, ERROR = 0, 1, 2


@dataclass(frozen=True)
class Reading:
    """A publishable sample: t (host monotonic s), raw counts, theta (rad), phi (rad) or None; fault: taken
    while a fault or the e-stop is latched (or the fault it revealed), so not valid for control or adaptation."""

    t: float
    counts: int
    theta: float
    phi: Optional[float]
    fault: bool = False


@dataclass(frozen=True)
class DiagStatus:
    name: str
    level: int
    message: str
    values: Dict[str, str]


class Bridge:
    """Backend + mapping + safety supervisor."""

    def __init__(self, cfg: BridgeConfig, backend: Optional[Backend] = None) -> None:
        self.cfg = cfg
        self.servo = ServoMap(cfg.servo_neutral_us, cfg.servo_us_per_rad, cfg.servo_min_us, cfg.servo_max_us)
        self.encoder = EncoderMap(cfg.counts_per_rev, cfg.encoder_direction, cfg.zero_offset_counts)
        self.wing = EncoderMap(cfg.wing_counts_per_rev, cfg.wing_direction, cfg.wing_zero_offset_counts)
        self.backend = backend or make_backend(cfg, self.servo.pulse_us(cfg.safe_phi))
        self.sup = Supervisor(cfg)
        self.is_open = False
        self.zero_source = ''
        self.pulse_us: Optional[float] = None
        self.counters: Dict[str, int] = {'published': 0, 'frame_errors': 0, 'read_errors': 0, 'dropped': 0,
                                         'link_lost': 0, 'device_resets': 0}
        self.last_messages: List[str] = []
        self._rate_ref: Optional[Tuple[float, int, int]] = None
        self.rates = {'encoder_hz': 0.0, 'command_hz': 0.0}
        self._write_errors = 0
        self.device_error = ''     # non-empty while the newest poll found the encoder device failing

    # ------------------------------------------------------------- lifecycle
    def open(self, now: float) -> None:
        """Open the devices (BackendError if impossible); encoder monitoring starts."""
        self.backend.open(now)
        self.is_open = True
        self.sup.start(now)
        self.backend.set_output(now, None)

    def activate(self, now: float) -> None:
        self.sup.enable_output(now)
        self._write(now)

    def begin_release(self, now: float) -> None:
        """Start driving the servo to safe; call ``step`` until ``released(now)``."""
        self.sup.begin_release(now)

    def released(self, now: float) -> bool:
        return self.sup.release_done(now)

    def close(self) -> None:
        if self.is_open:
            self.backend.close()
        self.is_open = False

    # ------------------------------------------------------------- periodic
    def step(self, now: float) -> List[Reading]:
        """Poll, check, write the servo; return the readings to publish (marked ``fault`` in a fault window)."""
        if not self.is_open:
            return []
        res = self.backend.poll(now)
        self.counters['frame_errors'] += res.frame_errors
        self.counters['read_errors'] += res.read_errors
        self.counters['dropped'] += res.dropped
        if res.messages:
            self.last_messages = (self.last_messages + res.messages)[-5:]
        if res.samples:
            self.device_error = ''
        elif res.link_lost or res.read_errors:
            self.device_error = f'device lost: {res.link_lost}' if res.link_lost else \
                (res.messages[-1] if res.messages else 'encoder read failed')
        if res.link_lost:
            self.counters['link_lost'] += 1
            self.sup.set_fault('device lost', res.link_lost)
        if res.device_reset:
            self.counters['device_resets'] += 1
            self.sup.zeroed = False
            self.zero_source = ''
            self.sup.last_counts = None
        if res.frame_errors:
            self.sup.frame_errors(now, res.frame_errors, 'frame errors')
        if res.read_errors:
            self.sup.frame_errors(now, res.read_errors, 'read errors')
        if self.cfg.index_zero and not self.sup.zeroed:
            for s in res.samples:
                if s.index_counts is not None:
                    self.encoder.zero_at(s.index_counts, self.cfg.index_angle)
                    self.sup.zeroed = True
                    self.zero_source = 'index'
                    break
        ok = self.sup.encoder_samples([(s.t, s.counts) for s in res.samples])
        readings = []
        for s, healthy in zip(res.samples, ok):
            phi = self.wing.angle(s.wing_counts) if s.wing_counts is not None else None
            readings.append(Reading(s.t, s.counts, self.encoder.angle(s.counts), phi,
                                    fault=not healthy or self.sup.estop_reason is not None))
        self.counters['published'] += len(readings)
        self._write(now)
        return readings

    def _write(self, now: float) -> None:
        phi = self.sup.update(now)
        self.pulse_us = None if phi is None else self.servo.pulse_us(phi)
        self.backend.set_output(now, self.pulse_us)
        write_errors = self.backend.stats().get('write_errors', 0)
        if write_errors > self._write_errors:        # a burst of them is a fault (servo to safe)
            self.sup.frame_errors(now, write_errors - self._write_errors, 'servo write errors')
            self._write_errors = write_errors

    # ------------------------------------------------------------- requests
    def command(self, now: float, phi: float) -> Tuple[bool, str]:
        """Offer a wing command phi (rad); the servo is updated at once when accepted."""
        ok, reason = self.sup.command(now, phi)
        if ok:
            self._write(now)
        return ok, reason

    def estop(self, now: float, reason: str = 'e-stop service') -> None:
        self.sup.estop(reason)
        self._write(now)

    def reset(self, now: float) -> Tuple[bool, str]:
        return self.sup.reset(now)

    def set_zero(self, now: float, reference_angle: float) -> Tuple[bool, str, int]:
        """Zero so that the current count reads ``reference_angle`` (rad, from an inclinometer)."""
        if not math.isfinite(reference_angle):
            return False, 'reference_angle not finite', self.encoder.zero_offset_counts
        if not self.sup.encoder_fresh(now) or self.sup.last_counts is None:
            return False, 'no fresh encoder sample', self.encoder.zero_offset_counts
        if self.sup.cmd_time is not None:
            return False, 'closed-loop commands are being followed; stop them first', \
                self.encoder.zero_offset_counts
        offset = self.encoder.zero_at(self.sup.last_counts, reference_angle)
        self.sup.zeroed = True
        self.zero_source = 'set_zero'
        return True, f'zeroed: count {self.sup.last_counts} reads {math.degrees(reference_angle):.3f} deg', offset

    # ------------------------------------------------------------- diagnostics
    def diagnostics(self, now: float) -> List[DiagStatus]:
        sup = self.sup
        n_cmd = sup.stats['commands_accepted']
        if self._rate_ref is not None and now > self._rate_ref[0]:
            dt = now - self._rate_ref[0]
            self.rates = {'encoder_hz': (self.counters['published'] - self._rate_ref[1]) / dt,
                          'command_hz': (n_cmd - self._rate_ref[2]) / dt}
        self._rate_ref = (now, self.counters['published'], n_cmd)
        enc_values = {k: str(v) for k, v in self.counters.items()}
        enc_values.update({f'backend_{k}': str(v) for k, v in self.backend.stats().items()})
        enc_values.update({'rate_hz': f"{self.rates['encoder_hz']:.1f}", 'backend': self.backend.name,
                           'zeroed': str(sup.zeroed), 'zero_source': self.zero_source,
                           'zero_offset_counts': str(self.encoder.zero_offset_counts),
                           'fault': sup.fault or '', 'last_messages': ' | '.join(self.last_messages)})
        enc_values.update({f'faults_{k.replace(" ", "_")}': str(v) for k, v in sup.faults.items()})
        if sup.fault:
            enc = DiagStatus('hw_bridge: encoder', ERROR, f'fault latched: {sup.fault}', enc_values)
        elif not self.is_open:
            enc = DiagStatus('hw_bridge: encoder', WARN, 'device closed', enc_values)
        elif not sup.zeroed and self.cfg.require_zero:
            enc = DiagStatus('hw_bridge: encoder', WARN, 'not zeroed', enc_values)
        else:
            enc = DiagStatus('hw_bridge: encoder', OK, 'ok', enc_values)
        srv_values = {'output_enabled': str(sup.output_enabled),
                      'pulse_us': '' if self.pulse_us is None else f'{self.pulse_us:.1f}',
                      'phi_out_deg': f'{math.degrees(sup.phi_out):.3f}',
                      'command_rate_hz': f"{self.rates['command_hz']:.1f}",
                      'watchdog_tripped': str(sup.watchdog_tripped),
                      'estop_latched': str(sup.estop_reason is not None),
                      'estop_reason': sup.estop_reason or ''}
        srv_values.update({k: str(v) for k, v in sup.stats.items()})
        srv_values.update({f'refused_{k.replace(" ", "_")}': str(v) for k, v in sup.refusals.items()})
        if sup.estop_reason:
            srv = DiagStatus('hw_bridge: servo', ERROR, f'e-stop latched: {sup.estop_reason}', srv_values)
        elif sup.fault:
            srv = DiagStatus('hw_bridge: servo', ERROR, 'safe position (encoder fault)', srv_values)
        elif sup.output_enabled and sup.watchdog_tripped:
            srv = DiagStatus('hw_bridge: servo', WARN, 'watchdog: commands stopped, safe position', srv_values)
        else:
            srv = DiagStatus('hw_bridge: servo', OK, 'active' if sup.output_enabled else 'released', srv_values)
        return [enc, srv]
