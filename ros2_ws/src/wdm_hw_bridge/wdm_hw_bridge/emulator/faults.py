"""Fault injection shared by the device emulators (no clock: times are passed in, s).

Faults are requested by name, either scheduled from the command line
(``--fault freeze@2.0+1.5``) or at run time through the control file
(a line ``freeze 1.5`` written to ``<root>/emulator_ctl``):

- ``drop P``        drop a fraction P of the board's frames (serial)
- ``corrupt P``     corrupt a fraction P of frames (serial) or of count reads (sysfs: garbage text)
- ``corrupt_next N`` corrupt exactly the next N frames / count writes
- ``silence D``     the board sends nothing for D s (serial; firmware hang)
- ``disconnect D``  the device goes away for D s, then comes back (serial: the pty closes and a
                    new one appears behind the same link; sysfs: the count file disappears)
- ``freeze D``      the encoder count stops changing for D s (D <= 0: until ``clear``)
- ``jump N``        the count jumps by N counts at once (a glitch)
- ``reboot``        (serial) the board restarts: new boot_id, counts restart from the plant
- ``clear``         end all faults
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from typing import List, Optional, Tuple

NAMES = ('drop', 'corrupt', 'corrupt_next', 'silence', 'disconnect', 'freeze', 'jump', 'reboot', 'clear')


def parse_request(text: str) -> Tuple[str, float]:
    """``'freeze 1.5'`` -> ('freeze', 1.5); ValueError if not a known fault."""
    parts = text.split()
    if not parts or parts[0] not in NAMES:
        raise ValueError(f'unknown fault request {text!r}; known: {", ".join(NAMES)}')
    value = float(parts[1]) if len(parts) > 1 else 0.0
    return parts[0], value


def parse_schedule(spec: str) -> Tuple[float, str, float]:
    """``'freeze@2.0+1.5'`` -> (2.0, 'freeze', 1.5): at t = 2.0 s request ``freeze 1.5``."""
    name, _, rest = spec.partition('@')
    when, _, value = rest.partition('+')
    if name not in NAMES or not when:
        raise ValueError(f'bad --fault {spec!r}: use NAME@T[+VALUE], NAME one of {", ".join(NAMES)}')
    return float(when), name, float(value or 0.0)


@dataclass
class Faults:
    seed: int = 0
    drop_rate: float = 0.0
    corrupt_rate: float = 0.0
    silence_until: float = -1.0
    disconnect_until: float = -1.0
    freeze_until: Optional[float] = None     # None = not frozen; inf = until clear
    pending_jump: int = 0
    pending_corrupt: int = 0
    pending_reboot: bool = False
    schedule: List[Tuple[float, str, float]] = field(default_factory=list)
    log: List[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.rng = random.Random(self.seed)
        self.schedule.sort()

    def request(self, now: float, name: str, value: float) -> None:
        """Apply fault ``name`` with ``value`` at time ``now`` (s)."""
        self.log.append(f'{now:.3f} {name} {value:g}')
        if name == 'drop':
            self.drop_rate = value
        elif name == 'corrupt':
            self.corrupt_rate = value
        elif name == 'corrupt_next':
            self.pending_corrupt += int(value)
        elif name == 'silence':
            self.silence_until = now + value
        elif name == 'disconnect':
            self.disconnect_until = now + value
        elif name == 'freeze':
            self.freeze_until = now + value if value > 0 else float('inf')
        elif name == 'jump':
            self.pending_jump += int(value)
        elif name == 'reboot':
            self.pending_reboot = True
        elif name == 'clear':
            self.drop_rate = self.corrupt_rate = 0.0
            self.silence_until = self.disconnect_until = -1.0
            self.freeze_until = None

    def tick(self, now: float) -> None:
        """Run scheduled requests due at ``now`` and expire timed faults."""
        while self.schedule and self.schedule[0][0] <= now:
            _, name, value = self.schedule.pop(0)
            self.request(now, name, value)
        if self.freeze_until is not None and now >= self.freeze_until:
            self.freeze_until = None

    def frozen(self) -> bool:
        return self.freeze_until is not None

    def silent(self, now: float) -> bool:
        return now < self.silence_until

    def disconnected(self, now: float) -> bool:
        return now < self.disconnect_until

    def drop(self) -> bool:
        return self.drop_rate > 0.0 and self.rng.random() < self.drop_rate

    def corrupt(self) -> bool:
        if self.pending_corrupt > 0:
            self.pending_corrupt -= 1
            return True
        return self.corrupt_rate > 0.0 and self.rng.random() < self.corrupt_rate

    def corrupt_bytes(self, frame: bytes) -> bytes:
        """Flip one bit of a non-delimiter byte (the frame stays delimited)."""
        data = bytearray(frame)
        i = self.rng.randrange(0, max(len(data) - 1, 1))
        data[i] ^= 1 << self.rng.randrange(8)
        if data[i] == 0:
            data[i] = 0x55
        return bytes(data)
