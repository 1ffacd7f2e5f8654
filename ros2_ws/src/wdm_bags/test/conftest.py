"""Fixtures of the wdm_bags tests: a private DDS domain, the installed executables.

Node processes (the recorder, the subscribers of the player tests) run under the ``nodes``
supervisor of ros2_ws/src/conftest.py; ``exe`` finds the one-shot command-line tools (recover,
play, whatif) as ``ros2 run`` does, for subprocess.run.
"""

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
    """The console script of `ros2 run wdm_bags <name>`: ``<prefix>/lib/wdm_bags/<name>`` on
    AMENT_PREFIX_PATH (wdm_ros.supervisor.find_executable); skips the test when it is not built."""
    from wdm_ros.supervisor import find_executable
    try:
        return find_executable('wdm_bags', name)
    except FileNotFoundError as exc:
        pytest.skip(str(exc))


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


# ------------------------------------------------------------------ the users' readers
def _plain(value):
    """A message (rosbags dataclass or mcap_ros2 dynamic object) as nested plain values."""
    import dataclasses
    import math

    import numpy as np
    if dataclasses.is_dataclass(value):
        # ROS 2 field names are lower case; UPPER_CASE names are constants, __msgtype__ rosbags'
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if f.name[:1].islower()}
    if hasattr(value, '__slots__') and not isinstance(value, (str, bytes)):
        return {k: _plain(getattr(value, k)) for k in value.__slots__}
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, (list, tuple, bytes, bytearray)):
        return [_plain(v) for v in value]
    if isinstance(value, float) and math.isnan(value):
        return 'NaN'
    if isinstance(value, np.generic):
        return _plain(value.item())
    return value


def check_user_readers(bag: Path) -> dict:
    """Assert what a user's standard readers see in a bag directory, and return the counts:
    every MCAP channel's offered_qos_profiles equals metadata.yaml's; rosbags.rosbag2.Reader
    and rosbags.highlevel.AnyReader yield exactly metadata.yaml's count for every topic; the
    messages AnyReader decodes equal mcap_ros2's, message by message."""
    import yaml
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader

    from wdm_bags.bagfile import parse_qos
    bag = Path(bag)
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    want = {t['topic_metadata']['name']: t['message_count']
            for t in meta['topics_with_message_count']}
    yaml_qos = {t['topic_metadata']['name']: parse_qos(t['topic_metadata']['offered_qos_profiles'])
                for t in meta['topics_with_message_count']}
    mcap_path = bag / meta['relative_file_paths'][0]
    decoded_mcap = {}
    with open(mcap_path, 'rb') as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for channel in reader.get_summary().channels.values():
            assert parse_qos(channel.metadata['offered_qos_profiles']) == yaml_qos[channel.topic], \
                channel.topic
            assert yaml_qos[channel.topic], f'{channel.topic}: no offered QoS recorded'
        for _schema, channel, msg, obj in reader.iter_decoded_messages(log_time_order=True):
            decoded_mcap.setdefault(channel.topic, []).append((msg.log_time, _plain(obj)))
    with Reader(bag) as r:
        got = {}
        for conn, _t, _d in r.messages():
            got[conn.topic] = got.get(conn.topic, 0) + 1
    assert {k: got.get(k, 0) for k in want} == want, 'rosbags.rosbag2.Reader'
    decoded_any = {}
    with AnyReader([bag]) as r:
        for conn, t, data in r.messages():
            decoded_any.setdefault(conn.topic, []).append(
                (t, _plain(r.deserialize(data, conn.msgtype))))
    assert {k: len(decoded_any.get(k, [])) for k in want} == want, 'rosbags AnyReader'
    for topic, items in decoded_any.items():
        # same messages; order among equal log times may differ between the readers
        assert sorted(items, key=repr) == sorted(decoded_mcap[topic], key=repr), topic
    return want


@pytest.fixture(scope='session')
def user_readers():
    pytest.importorskip('mcap_ros2')
    pytest.importorskip('rosbags')
    return check_user_readers
