"""Fixtures of the wdm_bags tests: a private DDS domain, the installed executables."""

import os
import random
import subprocess
import sys
from pathlib import Path

import pytest

PKG_SRC = Path(__file__).resolve().parents[1]
WS = PKG_SRC.parents[1]
REFERENCE_BAGS = Path(os.environ.get('WDM_REFERENCE_BAGS',
                                     WS.parent.parent / 'shared' / 'reference-bags'))


@pytest.fixture(scope='session')
def domain_id() -> int:
    """WDM_TEST_DOMAIN_ID if set, else a random id in 100..200."""
    value = os.environ.get('WDM_TEST_DOMAIN_ID')
    return int(value) if value else random.randint(100, 200)


@pytest.fixture(scope='session')
def ros_env(domain_id):
    """The environment for child processes: this one plus the private ROS_DOMAIN_ID."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['PYTHONUNBUFFERED'] = '1'
    return env


def installed(name: str) -> Path:
    """The console script colcon installed for `ros2 run wdm_bags <name>`."""
    path = WS / 'install' / 'wdm_bags' / 'lib' / 'wdm_bags' / name
    if not path.exists():
        pytest.skip(f'{path} not built (colcon build --packages-select wdm_bags)')
    return path


@pytest.fixture(scope='session')
def exe():
    return installed


@pytest.fixture
def rclpy_context(domain_id):
    """An rclpy context on the private domain for the test's own nodes."""
    rclpy = pytest.importorskip('rclpy')
    from rclpy.context import Context
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def run(cmd, env, timeout=60, **kw):
    """subprocess.run with text output, for the CLI tools."""
    return subprocess.run([str(c) for c in cmd], env=env, capture_output=True, text=True,
                          timeout=timeout, **kw)


@pytest.fixture(scope='session')
def py():
    return sys.executable
