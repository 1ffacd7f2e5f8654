"""Run a device emulator (real pty / real directory tree) in a background thread (tests, demos)."""

import threading
import time

from .faults import Faults
from .rig import Rig, RigOptions
from ..mapping import ServoMap

SERVO = ServoMap(1500.0, 636.62, 1000.0, 2000.0)


class EmulatorThread:
    """Calls ``device.step(now)`` every ``period`` s in a background thread (now = s since start)."""

    def __init__(self, device, period=0.002):
        self.device = device
        self.period = period
        self.t0 = time.monotonic()
        self._stop = threading.Event()
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def now(self):
        return time.monotonic() - self.t0

    def _run(self):
        while not self._stop.is_set():
            with self.lock:
                self.device.step(self.now())
            time.sleep(self.period)

    def request(self, name, value=0.0):
        with self.lock:
            self.device.faults.request(self.now(), name, value)

    def stop(self):
        self._stop.set()
        self.thread.join(timeout=2)
        self.device.close()


def make_rig(**kw):
    return Rig(RigOptions(**kw))


def run_for(backend, seconds, step=0.005, pulse=None):
    """Poll ``backend`` for ``seconds`` of wall time; return all PollResults."""
    out = []
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        now = time.monotonic()
        out.append(backend.poll(now))
        if pulse is not None:
            backend.set_output(now, pulse(now) if callable(pulse) else pulse)
        time.sleep(step)
    return out


def faults():
    return Faults(seed=3)
