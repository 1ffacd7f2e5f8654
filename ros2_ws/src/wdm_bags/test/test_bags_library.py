"""The bag writer against the libraries it relies on (issue 13): rosbags' own rosbag2 writer, rosidl.

* A bag of ours and the same messages written by ``rosbags.rosbag2.Writer`` (MCAP, version 9) have
  equal metadata (topics, types, QoS, type hashes, counts, times), equal channel QoS and message
  definitions that parse to the same types; the user's readers (rosbags, mcap_ros2) read ours.
* The RIHS01 hashes that rosbags computes equal rosidl's installed type descriptions.
* The message definition is the .msg text verbatim, as rosbag2 embeds it (a bag rosbag2 recorded,
  in the shared reference bags): rosbags' regenerated text drops the comments (the units), which
  is why the writer keeps the .msg text and takes only the parsing and the hashes from rosbags.
"""

import json
import os
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from wdm_bags import bagfile as bf

TALKER = Path(os.environ.get('WDM_REFERENCE_BAGS', Path(__file__).resolve().parents[5] / 'shared'
                             / 'reference-bags')) / 'talker'
ENCODER = 'wdm_msgs/msg/EncoderReading'
STATE = 'wdm_msgs/msg/ControllerState'
INF = QosTime(9223372036, 854775807)


def _have(msgtype: str) -> bool:
    try:
        bf.message_definition(msgtype)
        return True
    except bf.MissingDefinitionError:
        return False


needs_msgs = pytest.mark.skipif(not _have(ENCODER), reason='wdm_msgs not on AMENT_PREFIX_PATH')


def _installed_hash(msgtype: str) -> str:
    """rosidl's hash from the installed type description JSON (share/<pkg>/msg/<Type>.json)."""
    pkg, ns, name = msgtype.split('/')
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        path = Path(prefix) / 'share' / pkg / ns / f'{name}.json'
        if path.is_file():
            for entry in json.loads(path.read_text())['type_hashes']:
                if entry['type_name'] == msgtype:
                    return entry['hash_string']
    return ''


@needs_msgs
@pytest.mark.parametrize('msgtype', [ENCODER, STATE, 'wdm_msgs/msg/ParameterEstimates', 'wdm_msgs/msg/WingCommand',
                                     'wdm_msgs/msg/WingAngle', 'std_msgs/msg/Header', 'rosgraph_msgs/msg/Clock',
                                     'diagnostic_msgs/msg/DiagnosticArray'])
def test_rosbags_type_hash_equals_rosidl(msgtype):
    want = _installed_hash(msgtype)
    assert want.startswith('RIHS01_')
    assert bf.type_hash_from_share(msgtype) == want


@needs_msgs
def test_bag_equals_what_rosbags_writes(tmp_path, user_readers):
    defs = {t: bf.message_definition(t)[1] for t in (ENCODER, STATE)}
    store = get_typestore(Stores.EMPTY)
    for msgtype, text in defs.items():
        store.register(get_types_from_msg(text, msgtype))
    qos_rosbags = Qos(QosHistory.KEEP_LAST, 50, QosReliability.RELIABLE, QosDurability.VOLATILE, INF, INF,
                      QosLiveliness.AUTOMATIC, INF, False)
    qos_ours = bf.make_qos(1, 50, 1, 2)
    enc_cls, hdr, stamp = (store.types[ENCODER], store.types['std_msgs/msg/Header'],
                           store.types['builtin_interfaces/msg/Time'])
    zero = {'bool': False, 'string': ''}
    rest = {name: zero.get(desc[1][0], 0) for name, desc in store.fielddefs[ENCODER][1]
            if name not in ('header', 'counts', 'angle')}   # any further (scalar) field: its zero

    def encoder(k):
        return enc_cls(header=hdr(stamp=stamp(sec=1, nanosec=k * 1_000_000), frame_id='wdm_pitch'),
                       counts=k, angle=k * 1e-3, **rest)

    msgs = [(1_000_000_000 + k * 1_000_000, store.serialize_cdr(encoder(k), ENCODER)) for k in range(20)]

    ours = tmp_path / 'ours'
    w = bf.BagWriter(ours, fsync=False)
    w.open()
    cid = w.add_topic(bf.TopicInfo('/wdm/encoder', ENCODER, [qos_ours], bf.type_hash_from_share(ENCODER),
                                   schema_text=defs[ENCODER]))
    for t, data in msgs:
        w.write(cid, t, bytes(data), publish_time_ns=t)
    w.close()

    theirs = tmp_path / 'theirs'
    with Writer(theirs, version=9, storage_plugin=StoragePlugin.MCAP) as rw:
        conn = rw.add_connection('/wdm/encoder', ENCODER, typestore=store, offered_qos_profiles=[qos_rosbags])
        for t, data in msgs:
            rw.write(conn, t, data)

    def meta(bag):
        info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
        for key in ('ros_distro', 'custom_data', 'relative_file_paths'):   # writer identity, file name
            info.pop(key)
        for entry in info['files']:
            entry.pop('path')
        return info

    assert meta(ours) == meta(theirs)

    def channel(bag):
        mcap = next(bag.glob('*.mcap'))
        with open(mcap, 'rb') as handle:
            summary = make_reader(handle).get_summary()
        (ch,) = summary.channels.values()
        schema = summary.schemas[ch.schema_id]
        return (yaml.safe_load(ch.metadata['offered_qos_profiles']), schema.name, schema.encoding,
                get_types_from_msg(schema.data.decode(), ENCODER)), ch.metadata.get('topic_type_hash')

    (ours_channel, ours_hash), (theirs_channel, _) = channel(ours), channel(theirs)
    assert ours_channel == theirs_channel
    assert ours_hash == bf.type_hash_from_share(ENCODER)   # rosbag2 Jazzy's channel key (rosbags writes none)
    assert user_readers(ours) == {'/wdm/encoder': 20}


@pytest.mark.skipif(not (TALKER / 'metadata.yaml').is_file(), reason='no reference bags')
def test_definition_is_the_msg_text_as_rosbag2_embeds_it():
    mcap = next(TALKER.glob('*.mcap'))
    with open(mcap, 'rb') as handle:
        schemas = {s.name: s.data.decode() for s in make_reader(handle).get_summary().schemas.values()}
    recorded = schemas['std_msgs/msg/String']          # what ros2 bag record embedded
    assert recorded.startswith('# This was originally provided as an example message.')   # comments kept
    assert bf.message_definition('std_msgs/msg/String') == ('ros2msg', recorded)
    regenerated, _ = get_typestore(Stores.ROS2_JAZZY).generate_msgdef('std_msgs/msg/String', ros_version=2)
    assert regenerated == 'string data\n' != recorded   # rosbags' text: the fields only
