"""Test harness of the wdm_hw_bridge tests (test code, not shipped in the package): a device emulator (real
pty / real directory tree) in a background thread, the emulator and node processes, their environment."""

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


# ---------------------------------------------------------------- processes (integration tests, demos)

def executable(name, package='wdm_hw_bridge'):
    """Path of an installed console script: <prefix>/lib/<package>/<name>."""
    import os

    from ament_index_python.packages import get_package_prefix
    path = os.path.join(get_package_prefix(package), 'lib', package, name)
    if not os.path.exists(path):
        raise FileNotFoundError(f'{path} missing: build {package} with colcon first')
    return path


def pick_domain_id():
    """WDM_TEST_DOMAIN_ID if set, else a random id in 100..200 (team convention)."""
    import os
    import random
    value = os.environ.get('WDM_TEST_DOMAIN_ID')
    return int(value) if value else random.randint(100, 200)


def child_env(domain_id):
    import os
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED='1')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return env


def start_emulator(mode, root, env, extra=(), timeout=20.0):
    """Start the ``emulator`` executable; return (Popen, info dict from <root>/emulator.json)."""
    import json
    import os
    import subprocess
    info_path = os.path.join(root, 'emulator.json')
    log = open(os.path.join(root, 'emulator.log'), 'w')
    proc = subprocess.Popen([executable('emulator'), '--mode', mode, '--root', root, *extra],
                            stdout=log, stderr=subprocess.STDOUT, env=env)
    t_end = time.monotonic() + timeout
    while not os.path.exists(info_path):
        if proc.poll() is not None or time.monotonic() > t_end:
            proc.kill()
            raise RuntimeError(f'emulator did not start: {open(log.name).read()}')
        time.sleep(0.05)
    with open(info_path) as fh:
        return proc, json.load(fh)


def realtime_permitted(priority=20):
    """True if this process may start children at SCHED_FIFO ``priority`` (root or an rtprio limit)."""
    import os
    import resource
    if not hasattr(os, 'sched_setscheduler'):
        return False
    return os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_RTPRIO)[0] >= priority


def fifo(priority):
    """A Popen ``preexec_fn`` that runs the child at SCHED_FIFO ``priority`` (1..99): the rig's real-time
    processes ahead of the host's other work, as a rig computer runs them (ros2_control's thread_priority)."""
    import os

    def preexec():
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    return preexec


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


def stop(proc, timeout=10.0):
    """SIGINT, wait, then kill; return the exit code."""
    import signal
    import subprocess
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode
