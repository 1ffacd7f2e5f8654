"""A Pololu Maestro servo controller on a pseudo-terminal, compact protocol (no rclpy, no clock).

Understands Set Target (0x84, channel, low 7 bits, high 7 bits; quarter-microseconds, 0 = off)
and Get Errors (0xA1 -> two bytes, low first, then cleared).  Other command bytes set the
"serial protocol error" bit (bit 4) and are skipped.  Its "Serial timeout" (bit 5): no command
for ``serial_timeout_s`` -> every channel goes to its home pulse (``home_us``; 0 = off).
"""

from __future__ import annotations

import errno
import os
import tty
from typing import Dict, Optional

ERR_PROTOCOL = 1 << 4
ERR_TIMEOUT = 1 << 5


class MaestroEmulator:
    def __init__(self, link: str, channel: int = 0, serial_timeout_s: float = 0.5, home_us: float = 1500.0) -> None:
        self.link = link
        self.channel = channel
        self.serial_timeout_s = serial_timeout_s
        self.home_us = home_us
        self.targets: Dict[int, int] = {}      # channel -> quarter-us
        self.errors = 0
        self.last_rx: Optional[float] = None
        self.timed_out = False
        self._buf = bytearray()
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        if os.path.lexists(link):
            os.unlink(link)
        os.symlink(os.ttyname(self.slave), link)

    @property
    def pulse_us(self) -> Optional[float]:
        """The pulse width on ``channel`` (us), None when off."""
        if self.timed_out:
            return self.home_us or None
        target = self.targets.get(self.channel, 0)
        return target / 4.0 if target else None

    def step(self, now: float) -> None:
        try:
            self._buf += os.read(self.master, 4096)
        except OSError as exc:
            if exc.errno not in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EIO):
                raise
        while self._buf:
            cmd = self._buf[0]
            if cmd == 0x84:
                if len(self._buf) < 4:
                    break
                ch, lo, hi = self._buf[1:4]
                del self._buf[:4]
                if (ch | lo | hi) & 0x80:
                    self.errors |= ERR_PROTOCOL
                    continue
                self.targets[ch] = lo | hi << 7
                self.last_rx, self.timed_out = now, False
            elif cmd == 0xA1:
                del self._buf[:1]
                os.write(self.master, bytes([self.errors & 0xFF, self.errors >> 8]))
                self.errors = 0
                self.last_rx, self.timed_out = now, False
            else:
                del self._buf[:1]
                self.errors |= ERR_PROTOCOL
        if self.serial_timeout_s > 0 and self.last_rx is not None and not self.timed_out \
                and now - self.last_rx > self.serial_timeout_s:
            self.timed_out = True
            self.errors |= ERR_TIMEOUT

    def close(self) -> None:
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass
        if os.path.lexists(self.link):
            os.unlink(self.link)
