"""Incremental pitch-axle encoder: quantization to counts (2048 counts/rev on the paper's rig)."""

from __future__ import annotations

import math

from wdm_core.errors import ConfigError


def _check_cpr(counts_per_rev: int) -> None:
    if isinstance(counts_per_rev, bool) or not isinstance(counts_per_rev, int) or counts_per_rev <= 0:
        raise ConfigError('counts_per_rev', f'must be a positive integer, got {counts_per_rev!r}')


def count_size(counts_per_rev: int) -> float:
    """One count in rad: 2 pi / counts_per_rev (2048 -> 0.1758 deg)."""
    _check_cpr(counts_per_rev)
    return 2.0 * math.pi / counts_per_rev


def nearest_count(x: float) -> int:
    """The integer nearest to x (a count, -), ties upward: floor(x + 0.5).

    The one rounding rule of every angle -> count conversion (the plant's encoder, the emulated devices, the
    bridge's encoder map and zeroing).  Not Python's round(): its banker's rounding makes ties depend on
    parity (round(0.5) == 0, round(1.5) == 2).  Raises ValueError on NaN or inf.
    """
    if not math.isfinite(x):
        raise ValueError(f'a count must come from a finite value, got {x!r}')
    return int(math.floor(x + 0.5))


def angle_to_counts(theta: float, counts_per_rev: int, zero_offset_counts: int = 0) -> int:
    """Encoder count (int) for the angle theta (rad): nearest count, ties upward (:func:`nearest_count`).

    Rounding to the nearest count gives the paper's +-half a count error
    (+-0.088 deg at 2048 counts/rev).
    """
    if not math.isfinite(theta):
        raise ValueError(f'angle must be finite, got {theta!r}')
    return nearest_count(theta / count_size(counts_per_rev)) + int(zero_offset_counts)


def counts_to_angle(counts: int, counts_per_rev: int, zero_offset_counts: int = 0) -> float:
    """Angle (rad) of an encoder count: (counts - zero_offset_counts) * 2 pi / counts_per_rev."""
    return (int(counts) - int(zero_offset_counts)) * count_size(counts_per_rev)


def quantize(theta: float, counts_per_rev: int) -> float:
    """theta (rad) as the encoder reports it (rad): counts_to_angle(angle_to_counts(theta))."""
    return counts_to_angle(angle_to_counts(theta, counts_per_rev), counts_per_rev)
