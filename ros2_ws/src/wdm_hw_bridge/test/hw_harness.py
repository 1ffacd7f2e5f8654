"""Test harness of the wdm_hw_bridge tests (test code, not shipped in the package): a device emulator (real
pty / real directory tree) in a background thread; the emulator process started by wdm_ros.supervisor (which
starts, waits for and stops every process of these tests), its state and control files."""

import threading
import time

from wdm_hw_bridge.emulator.faults import Faults
from wdm_hw_bridge.emulator.rig import Rig, RigOptions
from wdm_hw_bridge.mapping import ServoMap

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


# ------------------------------------------------ processes (integration tests): by wdm_ros.supervisor

def start_emulator(sup, mode, root, extra=(), timeout=20.0, name='emulator'):
    """Start wdm_hw_bridge's ``emulator`` in the supervisor ``sup`` (the ``nodes`` fixture or one of the
    test's own); it is ready when it has written ``<root>/emulator.json`` (a device, not a ROS node).
    Return (its wdm_ros.supervisor.Proc, that file's contents as a dict)."""
    import json
    from pathlib import Path

    from wdm_ros.supervisor import FileExists
    info_path = Path(root) / 'emulator.json'
    info_path.unlink(missing_ok=True)
    proc = sup.start(name, 'wdm_hw_bridge', 'emulator', ['--mode', mode, '--root', str(root), *extra],
                     ready=FileExists(info_path), timeout=timeout)
    return proc, json.loads(info_path.read_text())


def read_state(info):
    """The emulator's state.json (pulse_us, theta_deg, phi_deg, ...), or {} if not written yet."""
    import json
    try:
        with open(info['state']) as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return {}


def request_fault(info, line):
    """Ask the running emulator for a fault (see faults.py), e.g. 'freeze 1.0'."""
    with open(info['ctl'], 'a') as fh:
        fh.write(line + '\n')
