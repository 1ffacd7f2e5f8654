"""Conversions between device units and SI (no rclpy): encoder counts <-> rad, phi <-> pulse width."""

from __future__ import annotations

import math
from dataclasses import dataclass

from wdm_core.encoder import nearest_count


@dataclass
class EncoderMap:
    """Raw (unwrapped) x4 quadrature counts <-> angle.

    angle (rad) = direction * (counts - zero_offset_counts) * 2*pi / counts_per_rev.
    """

    counts_per_rev: int
    direction: int = 1
    zero_offset_counts: int = 0

    def angle(self, counts: int) -> float:
        """Angle in rad of a raw count."""
        return self.direction * (counts - self.zero_offset_counts) * 2.0 * math.pi / self.counts_per_rev

    def counts(self, angle: float) -> int:
        """Nearest raw count of an angle in rad (wdm_core.encoder.nearest_count: ties upward)."""
        return self.zero_offset_counts + self.direction * nearest_count(angle * self.counts_per_rev / (2.0 * math.pi))

    def zero_at(self, counts: int, angle: float) -> int:
        """Set the offset so that raw ``counts`` reads ``angle`` (rad); return the new offset (counts)."""
        counts_at_angle = nearest_count(angle * self.counts_per_rev / (2.0 * math.pi))
        self.zero_offset_counts = int(counts - self.direction * counts_at_angle)
        return self.zero_offset_counts


@dataclass(frozen=True)
class ServoMap:
    """Wing incidence phi (rad) <-> servo pulse width (us), linear about the neutral pulse."""

    neutral_us: float
    us_per_rad: float
    min_us: float
    max_us: float

    def pulse_us(self, phi: float) -> float:
        """Pulse width in us for phi in rad, clipped to [min_us, max_us]."""
        pulse = self.neutral_us + self.us_per_rad * phi
        return min(max(pulse, self.min_us), self.max_us)

    def phi(self, pulse_us: float) -> float:
        """Wing incidence in rad that a pulse of ``pulse_us`` us commands (no clipping)."""
        return (pulse_us - self.neutral_us) / self.us_per_rad


def unwrap_delta(raw: int, last_raw: int, modulus: int) -> int:
    """Signed count change from ``last_raw`` to ``raw`` on a counter wrapping modulo ``modulus``.

    The change is taken in [-modulus/2, modulus/2): the counter is read often
    enough that it never moves half its range between two reads.
    """
    delta = (raw - last_raw) % modulus
    if delta >= modulus // 2:
        delta -= modulus
    return delta
