"""run_node's spin (wdm_ros/run.py) and the start-up checks (wdm_ros/config_check.py).

The spin test counts what accumulates per executor wake-up (real rclpy, in-process): the
future's done-callbacks and the Python objects alive.  The same measurement on rclpy's
``spin_until_future_complete`` (the old runner) shows the growth, so the detector is live.
"""

import gc
import threading

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future

from wdm_core.schema import Param, Schema
from wdm_ros.config_check import check_params_file, check_ros_args, unknown_parameter_error
from wdm_ros.params import declare
from wdm_ros.run import spin_until_done

WAKEUPS = 600
FIRST = 100


@pytest.fixture
def context():
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


def _measure(context, spin):
    """Spin a node whose 1 ms timer completes a future after WAKEUPS ticks; return
    (callbacks, objects) at tick FIRST and at tick WAKEUPS."""
    node = Node('spin_probe', context=context)
    future = Future()
    seen = {}
    ticks = [0]

    def tick():
        ticks[0] += 1
        if ticks[0] in (FIRST, WAKEUPS):
            gc.collect()
            seen[ticks[0]] = (len(future._callbacks), len(gc.get_objects()))
        if ticks[0] == WAKEUPS:
            future.set_result(True)

    node.create_timer(0.001, tick)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        spin(executor, node, future)
    finally:
        executor.shutdown()
        node.destroy_node()
    assert future.done()
    return seen[FIRST], seen[WAKEUPS]


def test_spin_until_done_grows_nothing_per_wakeup(context):
    (cb0, obj0), (cb1, obj1) = _measure(context, spin_until_done)
    assert cb1 == cb0 <= 1
    assert obj1 - obj0 < 100, f'{obj1 - obj0} objects more after {WAKEUPS - FIRST} wake-ups'


def test_detector_sees_the_old_runner_leak(context):
    """rclpy's spin_until_future_complete (what run.py used to call): one callback per wake-up."""
    (cb0, obj0), (cb1, obj1) = _measure(context, lambda ex, node, fut: ex.spin_until_future_complete(fut))
    assert cb1 - cb0 >= (WAKEUPS - FIRST) * 0.9
    assert obj1 - obj0 >= (WAKEUPS - FIRST) * 0.9


def test_spin_until_done_returns_when_another_thread_completes_the_future(context):
    node = Node('spin_probe_thread', context=context)     # no timers: the executor sleeps in its wait set
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    future = Future()
    timer = threading.Timer(0.2, future.set_result, args=(True,))
    timer.start()
    done = threading.Event()

    def run():
        spin_until_done(executor, node, future)
        done.set()

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    try:
        assert done.wait(10.0), 'spin_until_done did not return after the future completed'
    finally:
        timer.cancel()
        executor.shutdown()
        node.destroy_node()


# ----------------------------------------------------------------- parameter names, params files

SPECS = Schema('cfg_probe', [Param('publish_rate_hz', 61.03, 'rate', unit='Hz', min=0.1, max=1e4),
                             Param('theta0_deg', 0.0, 'angle', unit='deg')])


def test_unknown_parameter_names_the_closest_declared(context):
    node = Node('cfg_probe', context=context, parameter_overrides=[
        Parameter('publish_rate', value=5.0), Parameter('use_sim_time', value=False),
        Parameter('qos_overrides./wdm/encoder.publisher.depth', value=5)])
    try:
        declare(node, SPECS)
        msg = unknown_parameter_error(node)
    finally:
        node.destroy_node()
    assert "'publish_rate' (closest declared parameter: 'publish_rate_hz')" in msg
    assert 'use_sim_time' not in msg and 'qos_overrides' not in msg


def test_declared_overrides_pass(context):
    node = Node('cfg_probe_ok', context=context, parameter_overrides=[
        Parameter('publish_rate_hz', value=5.0), Parameter('use_sim_time', value=False)])
    try:
        declare(node, SPECS)
        assert unknown_parameter_error(node) is None
    finally:
        node.destroy_node()


@pytest.mark.faults
@pytest.mark.parametrize('content, expected', [
    (None, 'does not exist'),
    ('plant_sim:\n  ros__parameters:\n    a: [1, 2\n', 'is not valid YAML at line'),
    ('plant_sim:\n  publish_rate_hz: 5.0\n', "no 'ros__parameters' section"),
    ('plant_sim:\n  ros__parameters:\n    publish_rate_hz: 5.0\n', None),
])
def test_params_file_checks(tmp_path, content, expected):
    path = tmp_path / 'p.yaml'
    if content is not None:
        path.write_text(content)
    problem = check_params_file(str(path))
    assert (problem is None) if expected is None else (expected in problem and str(path) in problem)


def test_check_ros_args_only_reads_ros_sections(tmp_path):
    missing = str(tmp_path / 'missing.yaml')
    assert check_ros_args(['node', '--params-file', missing]) is None     # not a ROS argument here
    assert 'does not exist' in check_ros_args(['node', '--ros-args', '--params-file', missing])
    assert 'last argument' in check_ros_args(['node', '--ros-args', '--params-file'])
