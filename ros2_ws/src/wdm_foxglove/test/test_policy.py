"""The bridge's decisions without ROS: parameters, topic selection, client-publish refusals;
and the node refusing an invalid configuration (exit 2, naming the parameter)."""

import pytest

from wdm_core.errors import ConfigError
from wdm_foxglove import policy

GOOD = dict(address='127.0.0.1', port=8765, topics=[''], topic_regex=policy.DEFAULT_TOPIC_REGEX,
            client_publish=False, reliable=True, discovery_period_s=1.0)


def test_defaults_are_loopback_and_read_only():
    cfg = policy.make_config(GOOD)
    assert policy.is_loopback(cfg.address) and cfg.port == 8765 and not cfg.client_publish
    assert not policy.is_loopback('0.0.0.0')


@pytest.mark.parametrize('key,value,named', [
    ('address', 'lab-pc', "'address'"), ('address', '', "'address'"),
    ('port', 70000, "'port'"), ('topics', ['wdm/estimates'], "'topics'"),
    ('topic_regex', '^/wdm/(', "'topic_regex'"), ('discovery_period_s', float('nan'), 'discovery_period_s')])
def test_invalid_parameters_are_named(key, value, named):
    with pytest.raises(ConfigError, match=named):
        policy.make_config({**GOOD, key: value})


def test_selection_default_list_and_regex():
    sel = policy.TopicSelection([], policy.DEFAULT_TOPIC_REGEX)
    for topic in ('/wdm/estimates', '/wdm/controller_state', '/wdm/new_topic', '/diagnostics', '/clock'):
        assert sel(topic)
    for topic in ('/rosout', '/parameter_events', '/diagnostics_agg', '/other/wdm/x'):
        assert not sel(topic)
    only = policy.TopicSelection(['/wdm/estimates'], policy.DEFAULT_TOPIC_REGEX)
    assert only('/wdm/estimates') and not only('/wdm/encoder')
    assert policy.TopicSelection([], '^/wdm/est')('/wdm/estimates_array')


def test_client_publish_refusals():
    ok = dict(encoding='cdr', schema_name='std_msgs/msg/String', graph_type=None)
    assert 'disabled' in policy.client_publish_refusal(False, '/chatter', **ok)
    assert policy.client_publish_refusal(True, '/chatter', **ok) is None
    for enabled in (False, True):
        assert policy.client_publish_refusal(enabled, '/wdm/wing_cmd', 'cdr', 'wdm_msgs/msg/WingCommand',
                                             'wdm_msgs/msg/WingCommand') is not None
    assert 'never' in policy.client_publish_refusal(True, '/wdm/wing_cmd', **ok)
    assert 'json' in policy.client_publish_refusal(True, '/chatter', 'json', 'std_msgs/msg/String', None)
    assert policy.client_publish_refusal(True, '/chatter', 'cdr', 'String', None) is not None
    assert 'carries' in policy.client_publish_refusal(True, '/chatter', 'cdr', 'std_msgs/msg/String',
                                                      'std_msgs/msg/Int32')


@pytest.mark.parametrize('override,named', [('address:=lab-pc', "'address'"),
                                            ('topic_regex:=(', "'topic_regex'")])
def test_node_refuses_invalid_configuration(nodes, override, named):
    proc = nodes.start('bridge', 'wdm_foxglove', 'foxglove_bridge', ['--ros-args', '-p', override],
                       expect_exit=True)
    code = nodes.wait_exit(proc, timeout=60)
    log = proc.log.read_text()
    assert code == 2, log
    assert named in log


def test_node_refuses_a_busy_port(nodes):
    import socket
    sock = socket.socket()
    sock.bind(('127.0.0.1', 0))
    sock.listen()
    port = sock.getsockname()[1]
    try:
        proc = nodes.start('bridge', 'wdm_foxglove', 'foxglove_bridge', ['--ros-args', '-p', f'port:={port}'],
                           expect_exit=True)
        code = nodes.wait_exit(proc, timeout=60)
    finally:
        sock.close()
    log = proc.log.read_text()
    assert code == 2, log
    assert "'port'" in log and 'another port' in log
