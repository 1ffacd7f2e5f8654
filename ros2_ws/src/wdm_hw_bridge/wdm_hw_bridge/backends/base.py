"""The backend interface: open, poll encoder samples, set the servo pulse, close.

Backends do the device I/O only; they never read a clock: every call gets ``now``
(host monotonic time, s) and sample times are expressed on that time base.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Dict, List, Optional


class BackendError(RuntimeError):
    """The device cannot be opened or configured (message names the device and the fix)."""


@dataclass(frozen=True)
class EncoderSample:
    """One encoder sample: host monotonic time (s) it was taken, continuous raw counts."""

    t: float
    counts: int
    wing_counts: Optional[int] = None
    index_counts: Optional[int] = None   # raw count latched at the index pulse, once seen


@dataclass
class PollResult:
    """What one poll found."""

    samples: List[EncoderSample] = field(default_factory=list)
    frame_errors: int = 0      # CRC / COBS / length errors since the last poll
    read_errors: int = 0       # failed reads (I/O errors, unparsable values)
    dropped: int = 0           # frames missing by sequence number
    link_lost: str = ''        # non-empty: the device went away (reason)
    device_reset: bool = False  # the device restarted: its counts (and the zero) are not continuous
    messages: List[str] = field(default_factory=list)  # board-reported errors


class Backend(ABC):
    """A pitch encoder plus a servo output."""

    name = 'base'
    has_index = False
    has_wing = False

    @abstractmethod
    def open(self, now: float) -> None:
        """Open and configure the devices; raise BackendError if impossible."""

    @abstractmethod
    def poll(self, now: float) -> PollResult:
        """Read what the devices have (never blocks for long)."""

    @abstractmethod
    def set_output(self, now: float, pulse_us: Optional[float]) -> None:
        """Send pulse width ``pulse_us`` (us) to the servo; None switches the pulses off."""

    @abstractmethod
    def close(self) -> None:
        """Release the devices (the output is switched off first)."""

    def stats(self) -> Dict[str, int]:
        """Cumulative counters for diagnostics."""
        return {}
