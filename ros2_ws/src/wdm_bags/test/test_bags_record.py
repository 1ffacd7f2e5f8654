"""The recorder over DDS: same bytes back, clean close on signals, kill -9 + recover, errors."""

import os
import signal
import subprocess
import time

import pytest
import yaml

from wdm_bags import bagfile as bf

rclpy = pytest.importorskip('rclpy')
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from wdm_ros.supervisor import Announced  # noqa: E402

RIG_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)


def _start_recorder(nodes, name, *args):
    """The recorder under the supervisor (log: ``<tmp_path>/logs/<name>.log``, stdout and stderr)."""
    return nodes.start(name, 'wdm_bags', 'record', list(args))


def _wait_matched(nodes, rec, pub, timeout=20.0):
    """Until the recorder's subscription and ``pub`` have matched each other, from both ends: the
    recorder's own /wdm/ready announcement counts ``pub`` (reader side), and ``pub`` counts the
    recorder (writer side).  Then RELIABLE delivery loses nothing (wdm_ros/readiness.py)."""
    deadline = time.monotonic() + timeout
    nodes.wait_ready(rec, Announced({pub.topic_name: 1}), timeout)
    while pub.get_subscription_count() == 0:
        if rec.poll() is not None:
            raise AssertionError(f'recorder exited: {rec.tail(30)}')
        if time.monotonic() > deadline:
            raise AssertionError('the recorder never subscribed')
        time.sleep(0.05)


@pytest.fixture
def rclpy_context(nodes):
    """An rclpy context on the supervisor's domain (the recorder's) for the test's own nodes."""
    from rclpy.context import Context
    ctx = Context()
    rclpy.init(context=ctx, domain_id=nodes.domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _graph_offer(q):
    return bf.make_qos(int(q.history), q.depth, int(q.reliability), int(q.durability),
                       q.deadline.nanoseconds, q.lifespan.nanoseconds, int(q.liveliness),
                       q.liveliness_lease_duration.nanoseconds,
                       q.avoid_ros_namespace_conventions)


def _same_payload(recorded: bytes, sent: bytes) -> bool:
    """The recorded bytes are the serialized message, plus only the zero padding DDS adds
    to make the CDR payload a multiple of 4 bytes (Fast DDS sends it; rosbag2 stores it)."""
    pad = len(recorded) - len(sent)
    return (recorded[:len(sent)] == sent and 0 <= pad < 4 and recorded[len(sent):] == bytes(pad)
            and len(recorded) % 4 == 0)


def _same_message(recorded: bytes, msg) -> bool:
    """The recorded bytes decode to exactly ``msg`` and are its serialized length plus only the
    DDS padding to a multiple of 4.  Compared decoded, not byte for byte: rclpy's
    serialize_message leaves the alignment padding inside the CDR stream (after a string, before
    an int64) uninitialized, so those bytes differ from call to call (the wire's are zeros)."""
    sent = bytes(serialize_message(msg))
    pad = len(recorded) - len(sent)
    return deserialize_message(recorded, type(msg)) == msg and 0 <= pad < 4 and len(recorded) % 4 == 0


def _encoder_msgs(n):
    from wdm_msgs.msg import EncoderReading
    msgs = []
    for i in range(n):
        m = EncoderReading()
        m.header.stamp.sec, m.header.stamp.nanosec = 1234, i * 1000
        m.header.frame_id = f'enc{i}'
        m.counts, m.angle, m.counts_per_rev = i, i * 0.001, 2048
        msgs.append(m)
    return msgs


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_record_reads_back_the_same_bytes(tmp_path, nodes, rclpy_context, signum, user_readers):
    from wdm_msgs.msg import EncoderReading
    params = tmp_path / 'controller.yaml'
    params.write_text('adaptive_controller:\n  ros__parameters:\n    kp: 180.0\n')
    bag = tmp_path / 'bag'
    rec = _start_recorder(nodes, 'record', '-o', bag, '/wdm/encoder', '--experiment', 'readback',
                          '--test-model', 'delta_wing', '--params-file', params,
                          '--meta', 'operator=test')
    node = rclpy.create_node('bags_test_pub', context=rclpy_context)
    try:
        pub = node.create_publisher(EncoderReading, '/wdm/encoder', RIG_QOS)
        _wait_matched(nodes, rec, pub)
        msgs = _encoder_msgs(300)
        t_start = time.time_ns()
        for m in msgs:
            pub.publish(m)
            time.sleep(0.002)
        time.sleep(0.5)
        offered = [_graph_offer(p.qos_profile)
                   for p in node.get_publishers_info_by_topic('/wdm/encoder')]
        os.kill(rec.pid, signum)
        code = nodes.wait_exit(rec, timeout=20)
    finally:
        node.destroy_node()
    log = rec.log.read_text()
    assert code == 0, log
    assert 'record: closed' in log
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['message_count'] == 300
    reader = bf.BagReader(bag)
    got = list(reader.messages())
    assert len(got) == len(msgs)
    assert all(_same_message(g.data, m) for g, m in zip(got, msgs))
    # log time = receive time (system clock), not the header stamp
    assert all(t_start <= m.log_time <= time.time_ns() for m in got)
    info = reader.topics['/wdm/encoder']
    assert info.msgtype == 'wdm_msgs/msg/EncoderReading'
    assert info.type_hash == bf.type_hash_from_share('wdm_msgs/msg/EncoderReading') != ''
    assert info.qos[0]['reliability'] == 'reliable'
    assert info.qos[0]['durability'] == 'volatile'
    # the pre-subscribed topic's channel and metadata.yaml state what the publisher offered
    # (as the graph reports it), not the QoS the recorder assumed before it existed
    assert info.qos == offered
    assert bf.parse_qos(meta['topics_with_message_count'][0]['topic_metadata']
                        ['offered_qos_profiles']) == offered
    assert user_readers(bag) == {'/wdm/encoder': 300}
    cd = reader.custom_data
    assert cd['wdm.experiment'] == 'readback' and cd['wdm.test_model'] == 'delta_wing'
    assert cd['operator'] == 'test' and len(cd['wdm.git_revision']) >= 40
    assert ('controller.yaml', params.read_bytes()) in reader.attachments


def test_kill_9_then_recover_loses_at_most_about_a_second(tmp_path, exe, ros_env, nodes,
                                                          rclpy_context, user_readers):
    from wdm_msgs.msg import EncoderReading
    bag = tmp_path / 'killed'
    rec = _start_recorder(nodes, 'record', '-o', bag, '/wdm/encoder')
    node = rclpy.create_node('bags_test_pub_kill', context=rclpy_context)
    try:
        pub = node.create_publisher(EncoderReading, '/wdm/encoder', RIG_QOS)
        _wait_matched(nodes, rec, pub)
        msgs = _encoder_msgs(100_000)
        sent_at = []
        t0 = time.monotonic()
        i = 0
        while time.monotonic() - t0 < 3.0:          # 3 s at about 200 Hz
            pub.publish(msgs[i])
            sent_at.append(time.time_ns())
            i += 1
            time.sleep(0.005)
        os.kill(rec.pid, signal.SIGKILL)
        t_kill = time.time_ns()
        code = nodes.wait_exit(rec, timeout=10)
    finally:
        node.destroy_node()
    assert code == -signal.SIGKILL
    assert not (bag / 'metadata.yaml').exists()
    res = subprocess.run([str(exe('recover')), str(bag)], env=ros_env, capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert '/wdm/encoder: kept ' in res.stdout
    reader = bf.BagReader(bag)
    got = list(reader.messages())
    n = len(got)
    assert n > 0
    assert all(_same_message(g.data, m) for g, m in zip(got, msgs))
    # What was lost is only what was sent in the last second or so before the kill.
    lost_window_s = (t_kill - sent_at[n - 1]) / 1e9 if n < len(sent_at) else 0.0
    assert lost_window_s <= 1.2, f'lost {len(sent_at) - n} messages ({lost_window_s:.2f} s)'
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == n
    assert user_readers(bag) == {'/wdm/encoder': n}       # the recovered bag, in rosbags


def test_unwritable_output_is_refused_with_a_clear_message(exe, ros_env):
    res = subprocess.run([str(exe('record')), '-o', '/sys/wdm_bags_no_such/bag', '/x'],
                         env=ros_env, capture_output=True, text=True, timeout=30)
    assert res.returncode == 1
    assert 'cannot create the bag' in res.stderr and '/sys/wdm_bags_no_such' in res.stderr
    assert 'Fix:' in res.stderr


@pytest.fixture
def tiny_tmpfs(tmp_path):
    mnt = tmp_path / 'tiny'
    mnt.mkdir()
    if os.geteuid() != 0:
        pytest.skip('mounting a tmpfs needs root')
    res = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=192k', 'tmpfs', str(mnt)],
                         capture_output=True, text=True)
    if res.returncode != 0:
        pytest.skip(f'cannot mount a tmpfs here: {res.stderr.strip()}')
    yield mnt
    subprocess.run(['umount', '-l', str(mnt)], capture_output=True)


def test_full_disk_stops_with_a_clear_error_and_data_stays_readable(
        tmp_path, tiny_tmpfs, exe, ros_env, nodes, rclpy_context):
    from std_msgs.msg import String
    bag = tiny_tmpfs / 'bag'
    rec = _start_recorder(nodes, 'record', '-o', bag, '/big', '--compression', 'none',
                          '--flush-period', '0.1')
    node = rclpy.create_node('bags_test_pub_full', context=rclpy_context)
    sent = []
    try:
        pub = node.create_publisher(String, '/big', RIG_QOS)
        _wait_matched(nodes, rec, pub)
        deadline = time.monotonic() + 15
        i = 0
        while rec.poll() is None and time.monotonic() < deadline:
            msg = String(data=f'{i:08d}' + 'x' * 2000)
            pub.publish(msg)
            sent.append(bytes(serialize_message(msg)))
            i += 1
            time.sleep(0.004)
        code = nodes.wait_exit(rec, timeout=20)
    finally:
        node.destroy_node()
    log = rec.log.read_text()
    assert code == 1, log
    assert 'the disk is full' in log and 'recover' in log
    rescued = tmp_path / 'rescued'          # "after freeing space": recover elsewhere
    res = subprocess.run([str(exe('recover')), str(bag), '--output', str(rescued)],
                         env=ros_env, capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    got = [m.data for m in bf.BagReader(rescued).messages()]
    assert len(got) > 10
    assert all(_same_payload(g, s) for g, s in zip(got, sent))
