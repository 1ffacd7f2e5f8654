"""Safety logic of the bridge (no rclpy, no clock): every method takes ``now`` (host monotonic s).

- command watchdog: no command for ``command_timeout_s`` -> target the safe phi;
- travel limits [phi_min, phi_max] and a slew-rate limit on the output phi;
- a latched e-stop (and latched encoder faults) cleared only by ``reset``;
- encoder fault detection: read/frame (CRC) error bursts, stale data, implausible
  jumps, a frozen count while the output moves, a lost device;
- closed-loop commands refused until zeroed when ``require_zero``.
Angles in rad, rates in rad/s, times in s.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from typing import Deque, List, Optional, Sequence, Tuple

from .config import BridgeConfig


class Supervisor:
    """Decides what the servo gets and whether encoder samples may be published."""

    def __init__(self, cfg: BridgeConfig) -> None:
        self.cfg = cfg
        self.output_enabled = False
        self.estop_reason: Optional[str] = None
        self.fault: Optional[str] = None
        self.zeroed = False
        self.cmd_phi: Optional[float] = None
        self.cmd_time: Optional[float] = None
        self.watchdog_tripped = False
        self.phi_out = cfg.safe_phi
        self._t_out: Optional[float] = None
        self.release_at: Optional[float] = None
        self.last_sample_t: Optional[float] = None
        self.last_counts: Optional[int] = None
        self._t_start: Optional[float] = None
        self._error_times: Deque[float] = deque()
        self._frozen: Deque[Tuple[float, float, int]] = deque()
        self.stats: Counter = Counter()
        self.refusals: Counter = Counter()
        self.faults: Counter = Counter()

    # ------------------------------------------------------------- lifecycle
    def start(self, now: float) -> None:
        """Encoder monitoring starts (devices opened) at ``now``."""
        self._t_start = now
        self.last_sample_t = None
        self.last_counts = None
        self._frozen.clear()

    def enable_output(self, now: float) -> None:
        """Output enabled (activate): start at the safe phi, no command yet."""
        self.output_enabled = True
        self.release_at = None
        self.cmd_phi = None
        self.cmd_time = None
        self.phi_out = self.cfg.safe_phi
        self._t_out = now
        self._frozen.clear()

    def begin_release(self, now: float) -> None:
        """Drive to the safe phi and hold it for ``safe_hold_s`` before the output is released."""
        self.cmd_phi = None
        self.cmd_time = None
        if self.output_enabled and self.release_at is None:
            self.release_at = now + self.cfg.safe_hold_s

    def release_done(self, now: float) -> bool:
        """True (and the output disabled) once the safe phi has been held long enough."""
        if self.output_enabled and self.release_at is not None and now >= self.release_at \
                and abs(self.phi_out - self.cfg.safe_phi) < 1e-9:
            self.output_enabled = False
            self.release_at = None
        return not self.output_enabled

    # ------------------------------------------------------------- commands
    @property
    def healthy(self) -> bool:
        return self.estop_reason is None and self.fault is None

    def command(self, now: float, phi: float) -> Tuple[bool, str]:
        """Offer a wing command ``phi`` (rad); return (accepted, reason if refused)."""
        reason = ''
        if not self.output_enabled or self.release_at is not None:
            reason = 'output not active'
        elif self.estop_reason is not None:
            reason = f'e-stop latched ({self.estop_reason})'
        elif self.fault is not None:
            reason = f'encoder fault ({self.fault})'
        elif self.cfg.require_zero and not self.zeroed:
            reason = 'not zeroed (call set_zero)'
        elif not math.isfinite(phi):
            reason = 'phi not finite'
        if reason:
            self.refusals[reason.split(' (')[0]] += 1
            return False, reason
        clipped = min(max(phi, self.cfg.phi_min), self.cfg.phi_max)
        if clipped != phi:
            self.stats['commands_clipped'] += 1
        self.cmd_phi = clipped
        self.cmd_time = now
        self.watchdog_tripped = False
        self.stats['commands_accepted'] += 1
        return True, ''

    def estop(self, reason: str) -> None:
        """Latch the e-stop (servo to safe until ``reset``)."""
        if self.estop_reason is None:
            self.estop_reason = reason
            self.stats['estops'] += 1
        self.cmd_phi = None
        self.cmd_time = None

    def reset(self, now: float) -> Tuple[bool, str]:
        """Clear the e-stop and encoder faults, if the encoder is healthy at ``now``."""
        if not self.encoder_fresh(now):
            return False, 'encoder data not fresh; fix the encoder first'
        self.estop_reason = None
        self.fault = None
        self._error_times.clear()
        self._frozen.clear()
        self.watchdog_tripped = False
        return True, 'e-stop and faults cleared' + ('' if self.zeroed or not self.cfg.require_zero
                                                      else '; not zeroed yet')

    # ------------------------------------------------------------- encoder
    def encoder_fresh(self, now: float) -> bool:
        return self.last_sample_t is not None and now - self.last_sample_t <= self.cfg.encoder_stale_s

    def set_fault(self, kind: str, detail: str) -> None:
        """Latch an encoder fault of ``kind`` (servo to safe, no encoder publishing)."""
        self.faults[kind] += 1
        if self.fault is None:
            self.fault = f'{kind}: {detail}'
        self.cmd_phi = None
        self.cmd_time = None

    def frame_errors(self, now: float, n: int, kind: str = 'frame errors') -> None:
        """``n`` new CRC/COBS/read errors at ``now``; a burst of max_frame_errors is a fault."""
        for _ in range(n):
            self._error_times.append(now)
        while self._error_times and now - self._error_times[0] > self.cfg.frame_error_window_s:
            self._error_times.popleft()
        if len(self._error_times) >= self.cfg.max_frame_errors:
            self.set_fault(kind, f'{len(self._error_times)} within {self.cfg.frame_error_window_s:g} s')

    def encoder_samples(self, samples: Sequence[Tuple[float, int]]) -> List[bool]:
        """Check ``(t, counts)`` samples (t host monotonic s); return per sample: is it healthy (no encoder
        fault latched at or by it; the bridge publishes the others marked ``fault``)."""
        cpr = self.cfg.counts_per_rev
        ok = []
        for t, counts in samples:
            if self.last_counts is not None and self.last_sample_t is not None:
                dt = max(t - self.last_sample_t, 1e-3)
                limit = self.cfg.max_pitch_rate * dt * cpr / (2.0 * math.pi) + 2.0
                if abs(counts - self.last_counts) > limit:
                    self.set_fault('implausible jump', f'{counts - self.last_counts} counts in {dt:.4f} s')
            self.last_counts = counts
            self.last_sample_t = t if self.last_sample_t is None else max(t, self.last_sample_t)
            ok.append(self.fault is None)
        return ok

    # ------------------------------------------------------------- periodic
    def update(self, now: float) -> Optional[float]:
        """Run the checks at ``now``; return the phi (rad) for the servo, or None = output off."""
        ref = self.last_sample_t if self.last_sample_t is not None else self._t_start
        if ref is not None and now - ref > self.cfg.encoder_stale_s:
            self.set_fault('stale data', f'no encoder sample for {now - ref:.3f} s')
        if self.cmd_time is not None and now - self.cmd_time > self.cfg.command_timeout_s:
            self.watchdog_tripped = True
            self.stats['watchdog_trips'] += 1
            self.cmd_phi = None
            self.cmd_time = None
        if not self.output_enabled:
            return None
        target = self.cmd_phi if (self.cmd_phi is not None and self.healthy) else self.cfg.safe_phi
        dt = 0.0 if self._t_out is None else max(now - self._t_out, 0.0)
        step = self.cfg.phi_slew_limit * dt
        self.phi_out += min(max(target - self.phi_out, -step), step)
        self._t_out = now
        self._check_frozen(now)
        return self.phi_out

    def _check_frozen(self, now: float) -> None:
        if self.cfg.frozen_phi_range <= 0.0 or self.last_counts is None or self.fault is not None:
            return
        hist = self._frozen
        hist.append((now, self.phi_out, self.last_counts))
        while hist and now - hist[0][0] > self.cfg.frozen_window_s:
            hist.popleft()
        if now - hist[0][0] < 0.9 * self.cfg.frozen_window_s:
            return
        # the output moved in the first half of the window and the count has not changed since
        phis = [h[1] for h in hist if h[0] <= now - 0.5 * self.cfg.frozen_window_s]
        if phis and max(phis) - min(phis) >= self.cfg.frozen_phi_range and all(h[2] == hist[0][2] for h in hist):
            self.set_fault('frozen encoder', f'output moved {math.degrees(max(phis) - min(phis)):.1f} deg '
                           f'with no count change in {now - hist[0][0]:.2f} s')
