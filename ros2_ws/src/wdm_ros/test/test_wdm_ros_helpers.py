"""Tests of the shared rclpy helpers (real rclpy, in-process)."""

import pytest
import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from wdm_ros.params import ParamSpec, declare_params
from wdm_ros.time import from_stamp, ns_to_stamp, stamp_to_ns, to_stamp
from wdm_ros.topics import estimates_qos, latched_qos, monitor_qos, rig_qos


@pytest.fixture
def context():
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


def test_stamp_round_trip():
    stamp = to_stamp(12.345678901)
    assert (stamp.sec, stamp.nanosec) == (12, 345678901)
    assert from_stamp(stamp) == pytest.approx(12.345678901, abs=1e-9)
    assert stamp_to_ns(ns_to_stamp(61_030_000_123)) == 61_030_000_123
    # k periods of 1/61.03 s stamp exactly the same ns, however t was accumulated
    assert stamp_to_ns(to_stamp(3 / 61.03)) == stamp_to_ns(to_stamp(1 / 61.03 + 2 / 61.03))


def test_qos_profiles():
    assert rig_qos().reliability == ReliabilityPolicy.RELIABLE
    assert rig_qos().durability == DurabilityPolicy.VOLATILE
    assert estimates_qos() == rig_qos()   # /wdm/estimates: the complete stream
    assert latched_qos().durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert latched_qos().depth == 1        # the publisher keeps only the newest: a late joiner gets that
    assert monitor_qos().reliability == ReliabilityPolicy.BEST_EFFORT


def test_declare_params_defaults_overrides_and_ranges(context):
    specs = [
        ParamSpec('rate_hz', 61.03, 'publish rate, Hz', min_value=1.0, max_value=5000.0),
        ParamSpec('counts_per_rev', 2048, 'encoder counts per revolution', min_value=1),
        ParamSpec('lockstep', False, 'lockstep mode'),
        ParamSpec('test_model', 'none', 'test model name'),
    ]
    node = Node('helper_test', context=context,
                parameter_overrides=[Parameter('counts_per_rev', value=4096)])
    try:
        values = declare_params(node, specs)
        assert values == {'rate_hz': 61.03, 'counts_per_rev': 4096,
                          'lockstep': False, 'test_model': 'none'}
        desc = node.describe_parameter('rate_hz')
        assert desc.description == 'publish rate, Hz'
        assert desc.floating_point_range[0].to_value == 5000.0
    finally:
        node.destroy_node()

    bad = Node('helper_test_bad', context=context,
               parameter_overrides=[Parameter('counts_per_rev', value=0)])
    try:
        with pytest.raises(InvalidParameterValueException):
            declare_params(bad, specs)
    finally:
        bad.destroy_node()
