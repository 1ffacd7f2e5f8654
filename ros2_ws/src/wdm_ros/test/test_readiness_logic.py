"""The start-up handshake's decision logic (wdm_ros.readiness.gate_problems): each edge from both ends."""
import pytest

from wdm_ros.readiness import gate_problems, parse_wait_for

ENC, CMD = '/wdm/encoder', '/wdm/wing_cmd'


def test_open_only_when_every_named_node_announced():
    assert gate_problems({ENC: 2}, {ENC: 1}, {ENC: 2}, ['adaptive_controller', 'wdm_bag_recorder'],
                         {'adaptive_controller': {ENC: 1}}) == ['no announcement from wdm_bag_recorder yet']
    assert gate_problems({ENC: 2}, {ENC: 1}, {ENC: 2}, ['adaptive_controller', 'wdm_bag_recorder'],
                         {'adaptive_controller': {ENC: 1}, 'wdm_bag_recorder': {ENC: 1, CMD: 0}}) == []


def test_reader_side_not_matched_keeps_it_closed_although_the_writer_sees_the_reader():
    # the race of issue 9: the writer has matched the reader, the reader has not matched the writer yet
    problems = gate_problems({ENC: 1}, {ENC: 1}, {ENC: 1}, ['adaptive_controller'], {'adaptive_controller': {ENC: 0}})
    assert problems == ['adaptive_controller has matched 0 of 1 publisher(s) of /wdm/encoder']


def test_writer_side_not_matched_keeps_it_closed_although_the_reader_announced():
    problems = gate_problems({ENC: 0}, {ENC: 1}, {ENC: 0}, ['adaptive_controller'], {'adaptive_controller': {ENC: 1}})
    assert problems == ['/wdm/encoder: 0 of 1 subscription(s) matched here']


def test_an_extra_monitor_cannot_stand_in_for_an_unmatched_recorder():
    # two consumers announced; the writer has one match (a monitoring tool), the graph shows three subscriptions
    problems = gate_problems({ENC: 2}, {ENC: 1}, {ENC: 3}, ['a', 'b'], {'a': {ENC: 1}, 'b': {ENC: 1}})
    assert problems == ['/wdm/encoder: 2 of 3 subscription(s) matched here']


def test_a_node_that_does_not_subscribe_a_topic_is_not_waited_on_for_it():
    assert gate_problems({ENC: 1}, {ENC: 1}, {ENC: 1}, ['state_recorder', 'c'],
                         {'state_recorder': {CMD: 1}, 'c': {ENC: 1}}) == []


def test_parse_wait_for():
    assert parse_wait_for('') == []
    assert parse_wait_for(' adaptive_controller, wdm_bag_recorder ,') == ['adaptive_controller', 'wdm_bag_recorder']
    with pytest.raises(ValueError, match='not a ROS node name'):
        parse_wait_for('adaptive-controller')
