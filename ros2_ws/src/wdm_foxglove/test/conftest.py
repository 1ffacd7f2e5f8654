"""Fixtures of the wdm_foxglove tests: a private DDS domain, real node processes, the bridge's URL."""

import os
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
WS = HERE.parents[2]
sys.path.insert(0, str(HERE))   # ws_client.py, the independent Foxglove-protocol client


def installed(pkg: str, exe: str) -> Path:
    """The console script colcon installed for `ros2 run PKG EXE`."""
    path = WS / 'install' / pkg / 'lib' / pkg / exe
    if not path.exists():
        pytest.skip(f'{path} not built (bash scripts/setup.sh)')
    return path


@pytest.fixture(scope='session')
def domain_id() -> int:
    value = os.environ.get('WDM_TEST_DOMAIN_ID')
    return int(value) if value else random.randint(100, 200)


@pytest.fixture(scope='session')
def ros_env(domain_id):
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['PYTHONUNBUFFERED'] = '1'
    return env


@pytest.fixture
def rclpy_context(domain_id):
    """An rclpy context on the private domain for the test's own node."""
    rclpy = pytest.importorskip('rclpy')
    from rclpy.context import Context
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)


class Procs:
    """Node processes started by a test, each logging to a file; all stopped (SIGTERM, then kill)."""

    def __init__(self, env, tmp_path):
        self.env, self.tmp, self.procs = env, tmp_path, []

    exe = staticmethod(installed)

    def start(self, name, cmd):
        log = self.tmp / f'{name}.log'
        proc = subprocess.Popen([str(c) for c in cmd], env=self.env, stdout=log.open('w'),
                                stderr=subprocess.STDOUT)
        proc.log = log
        self.procs.append(proc)
        return proc

    def bridge(self, name='bridge', *params):
        """Start foxglove_bridge on a free port; return (process, ws URL) once it listens."""
        args = ['--ros-args', '-p', 'port:=0', '-p', 'discovery_period_s:=0.2']
        for p in params:
            args += ['-p', p]
        proc = self.start(name, [installed('wdm_foxglove', 'foxglove_bridge'), *args])
        end = time.monotonic() + 30
        while time.monotonic() < end:
            m = re.search(r'listening on (ws://[0-9.]+:\d+)', proc.log.read_text())
            if m:
                return proc, m.group(1)
            assert proc.poll() is None, proc.log.read_text()
            time.sleep(0.05)
        raise AssertionError('bridge did not start: ' + proc.log.read_text())

    def stop(self):
        for proc in self.procs:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in self.procs:
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


@pytest.fixture
def procs(ros_env, tmp_path):
    p = Procs(ros_env, tmp_path)
    yield p
    p.stop()
