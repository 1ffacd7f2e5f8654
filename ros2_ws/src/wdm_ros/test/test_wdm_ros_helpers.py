"""Tests of the shared rclpy helpers (real rclpy, in-process)."""

import pytest
import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from wdm_core.schema import Param, Schema
from wdm_ros.params import declare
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


def test_declare_from_schema_defaults_overrides_ranges_and_unset(context):
    specs = Schema('helper_test', [
        Param('rate_hz', 61.03, 'publish rate', unit='Hz', min=1.0, max=5000.0, live=True),
        Param('counts_per_rev', 2048, 'encoder counts per revolution', min=1),
        Param('lockstep', False, 'lockstep mode'),
        Param('test_model', 'none', 'test model name', choices=('none', 'f18')),
        Param('scale', None, 'unset = the data file', kind='float'),
    ])
    node = Node('helper_test', context=context,
                parameter_overrides=[Parameter('counts_per_rev', value=4096)])
    try:
        values = declare(node, specs)
        assert values == {'rate_hz': 61.03, 'counts_per_rev': 4096,
                          'lockstep': False, 'test_model': 'none', 'scale': None}
        desc = node.describe_parameter('rate_hz')
        assert desc.description == 'publish rate [Hz]' and not desc.read_only
        assert desc.floating_point_range[0].to_value == 5000.0
        desc = node.describe_parameter('test_model')
        assert desc.read_only and 'one of: none, f18' in desc.additional_constraints
    finally:
        node.destroy_node()

    bad = Node('helper_test_bad', context=context,
               parameter_overrides=[Parameter('counts_per_rev', value=0)])
    try:
        with pytest.raises(InvalidParameterValueException):
            declare(bad, specs)
    finally:
        bad.destroy_node()


def test_schema_params_live_set_validated_read_only_refused_with_the_reason(context):
    from wdm_core.errors import ConfigError
    from wdm_ros.params import SchemaParams

    def travel(s):
        if not s.lo < s.hi:
            raise ConfigError('hi_deg', 'must exceed lo_deg')

    schema = Schema('live_probe', [Param('lo_deg', -10.0, 'lower', unit='deg', live=True),
                                   Param('hi_deg', 10.0, 'upper', unit='deg', live=True),
                                   Param('rate_hz', 61.03, 'rate', unit='Hz', min=1.0)], checks=(travel,))

    class Probe(SchemaParams, Node):
        def __init__(self):
            super().__init__('live_probe', context=context)
            self.applied = []
            self.declare_schema(schema)

        def on_live_settings(self, settings):
            super().on_live_settings(settings)
            self.applied.append(settings)

    node = Probe()
    try:
        assert node.describe_parameter('rate_hz').read_only and not node.describe_parameter('hi_deg').read_only
        r = node.set_parameters([Parameter('rate_hz', value=30.0)])[0]
        assert (r.successful, r.reason) == (False, 'read-only: restart the node to change rate_hz')
        r = node.set_parameters_atomically([Parameter('hi_deg', value=20.0), Parameter('rate_hz', value=30.0)])
        assert not r.successful and 'rate_hz' in r.reason and node.get_parameter('hi_deg').value == 10.0
        r = node.set_parameters([Parameter('hi_deg', value=-20.0)])[0]        # the cross-field check
        assert not r.successful and "'hi_deg': must exceed lo_deg" in r.reason
        assert node.get_parameter('hi_deg').value == 10.0 and node.applied == []
        r = node.set_parameters([Parameter('hi_deg', value=30.0)])[0]
        assert r.successful and node.get_parameter('hi_deg').value == 30.0
        assert node.applied[-1].hi == pytest.approx(0.5235987755982988) and node.settings is node.applied[-1]
    finally:
        node.destroy_node()
