"""Estimates that name their basis (ParameterEstimates: float64[] beta + string[] basis_names), and bags from
before (float64[4] beta): compare, the users' readers (rosbags AnyReader, mcap_ros2) and play read both."""

from pathlib import Path

import pytest

from wdm_bags import bagfile as bf
from wdm_bags.synthetic import SyntheticBag
from wdm_bags.upgrade import legacy_definition, needs_upgrade, upgrader
from wdm_core import basis

T = 'wdm_msgs/msg/ParameterEstimates'
OLD_HASH = 'RIHS01_5db4257a404de0fb28e993f1b641904c5b22b9a3716baa041eab92cc68dd00dc'   # as main recorded it
THREE = ['gravity', 'damping', 'stiffness']


def _beta(i, n):
    return [0.1 * (k + 1) + 0.001 * i for k in range(n)]


def _write(path: Path, legacy: bool, names=None) -> Path:
    n = 4 if names is None else len(names)
    bag = SyntheticBag(path, definitions={T: legacy_definition(T)} if legacy else None)
    for i in range(40):
        t = 10.0 + i / 61.03
        bag.controller_state(t, theta_d=0.3, theta=0.3 - 0.001 * i, cycle=0)
        bag.estimates(t, _beta(i, n), inertia_ratio=1.0 + 0.01 * i, basis_names=names)
    return bag.close()


@pytest.mark.parametrize('legacy,names', [(True, None), (False, None), (False, THREE)])
def test_compare_and_the_users_readers_read_old_and_new_estimates(tmp_path, legacy, names):
    from wdm_bags.compare import load_run
    bag = _write(tmp_path / 'bag', legacy, names)
    info = bf.BagReader(bag).topics['/wdm/estimates']
    assert needs_upgrade(info) == legacy and (info.type_hash == OLD_HASH) == legacy
    expect_names = list(basis.PAPER_BASIS) if names is None else names
    run = load_run(bag, 'run', False)
    assert list(run.estimates) == [*basis.labels(expect_names), 'inertia_ratio']
    for k, label in enumerate(basis.labels(expect_names)):
        assert run.estimates[label].tolist() == [_beta(i, len(expect_names))[k] for i in range(40)]
    # rosbags' AnyReader, from the definitions in the bag
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == '/wdm/estimates']
        msgs = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=conns)]
    assert [m.beta.tolist() for m in msgs] == [_beta(i, len(expect_names)) for i in range(40)]
    assert all(list(getattr(m, 'basis_names', expect_names)) == expect_names for m in msgs)
    assert hasattr(msgs[0], 'basis_names') != legacy
    # mcap_ros2's decoder, from the schema in the file
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(next(bag.glob('*.mcap')), 'rb') as fh:
        decoded = [d for _, _, _, d in make_reader(fh, decoder_factories=[DecoderFactory()])
                   .iter_decoded_messages(topics=['/wdm/estimates'])]
    assert [list(d.beta) for d in decoded] == [_beta(i, len(expect_names)) for i in range(40)]


def test_upgrader_converts_an_old_message_to_the_installed_definition(tmp_path):
    pytest.importorskip('rclpy')
    from rclpy.serialization import deserialize_message

    from wdm_msgs.msg import ParameterEstimates
    bag = _write(tmp_path / 'old', legacy=True)
    reader = bf.BagReader(bag)
    convert = upgrader(reader.topics['/wdm/estimates'], ParameterEstimates)
    assert convert is not None
    item = next(reader.messages(topics=['/wdm/estimates']))
    msg = deserialize_message(convert(item.data), ParameterEstimates)
    assert msg.beta.tolist() == _beta(0, 4) and list(msg.basis_names) == list(basis.PAPER_BASIS)
    assert msg.header.stamp.sec == 10 and msg.inertia_ratio == 1.0 and msg.adapting
    # a bag of the installed definition is played as recorded
    new = bf.BagReader(_write(tmp_path / 'new', legacy=False))
    assert upgrader(new.topics['/wdm/estimates'], ParameterEstimates) is None
    # damaged bytes raise (play stops with the error; nothing is published half-converted)
    from rosbags.serde import SerdeError
    with pytest.raises(SerdeError):
        convert(item.data[:12])
