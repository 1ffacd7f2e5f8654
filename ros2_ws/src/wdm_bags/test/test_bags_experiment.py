"""End to end: bags of real experiment runs (scripts/experiment.sh, lockstep and real time)
read in the users' standard readers (rosbags Reader / AnyReader, mcap_ros2), and the player
delivering a bag from its first message to a subscriber process that was running before
`play` started (a project bag and rosbag2's talker bag)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from wdm_bags import bagfile as bf
from wdm_ros.supervisor import Announced, find_executable

WS = Path(__file__).resolve().parents[3]          # ros2_ws
ROOT = WS.parent
TALKER = Path(os.environ.get('WDM_REFERENCE_BAGS', ROOT.parent / 'shared' / 'reference-bags')) \
    / 'talker'
EXPERIMENT = ROOT / 'scripts' / 'experiment.sh'
LISTEN = Path(__file__).resolve().parent / 'listen.py'


def _built() -> bool:
    try:
        find_executable('wdm_plant_sim', 'plant_sim')
        find_executable('wdm_bags', 'record')
    except FileNotFoundError:
        return False
    return True


pytestmark = pytest.mark.skipif(not _built(), reason='build the workspace first (scripts/setup.sh)')


def _experiment(out: Path, env, *args) -> Path:
    res = subprocess.run(['bash', str(EXPERIMENT), 'delta_adaptive', '--out', str(out), *args],
                         env=env, capture_output=True, text=True, timeout=240)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    runs = sorted(out.glob('delta_adaptive_*'))
    assert len(runs) == 1
    return runs[0] / 'bag'


@pytest.fixture(scope='module')
def lockstep_bag(tmp_path_factory, ros_env):
    return _experiment(tmp_path_factory.mktemp('lockstep'), ros_env, '--cycles', '0.5')


@pytest.fixture(scope='module')
def realtime_bag(tmp_path_factory, ros_env):
    return _experiment(tmp_path_factory.mktemp('realtime'), ros_env, '--realtime',
                       '--cycles', '0.2')


RIG = ['/wdm/encoder', '/wdm/wing_cmd', '/wdm/wing_angle', '/wdm/estimates',
       '/wdm/controller_state', '/wdm/estimates_array']


def test_lockstep_experiment_bag_reads_in_rosbags_and_mcap_ros2(lockstep_bag, user_readers):
    counts = user_readers(lockstep_bag)
    print('lockstep bag, rosbags counts:', counts)
    for topic in RIG + ['/clock']:
        assert counts[topic] > 100, topic


def test_realtime_experiment_bag_reads_in_rosbags_and_mcap_ros2(realtime_bag, user_readers):
    counts = user_readers(realtime_bag)
    print('real-time bag, rosbags counts:', counts)
    for topic in RIG:
        assert counts[topic] > 50, topic


def _listen(nodes, name, topic, msgtype, count, out, timeout=60.0):
    """listen.py under the supervisor (not yet waited for): it writes what it receives to ``out``."""
    return nodes.start_cmd(name, [sys.executable, str(LISTEN), topic, msgtype, str(count),
                                  str(timeout), str(out)], expect_exit=True)


def _same(a: bytes, b: bytes) -> bool:
    # Fast DDS pads the CDR payload to a multiple of 4 bytes
    return a.rstrip(b'\0') == b.rstrip(b'\0')


@pytest.mark.skipif(not TALKER.is_dir(), reason='no reference bags')
def test_player_delivers_from_first_message_to_running_subscribers(lockstep_bag, exe, nodes, tmp_path):
    """Subscriber processes up before `play` (plain play, no --wait-subscribers) get every
    message from the first: rosbag2's talker bag and the lockstep run's controller state."""
    cases = [(TALKER, '/topic', 'std_msgs/msg/String', []),
             (lockstep_bag, '/wdm/controller_state', 'wdm_msgs/msg/ControllerState',
              ['--rate', '10'])]
    expected = [[m.data for m in bf.BagReader(bag).messages([topic])]
                for bag, topic, _t, _a in cases]
    outs = [tmp_path / f'listen{i}.hex' for i in range(len(cases))]
    listeners = [_listen(nodes, f'listen{i}', topic, msgtype, len(exp), out)
                 for i, ((_b, topic, msgtype, _a), exp, out) in enumerate(zip(cases, expected, outs))]
    for proc in listeners:     # each subscriber is up and has announced itself on /wdm/ready
        nodes.wait_ready(proc, Announced(), timeout=60)
    played = []
    for bag, topic, _t, args in cases:
        res = subprocess.run([str(exe('play')), str(bag), '--topics', topic, *args],
                             env=nodes.env, capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stderr
        assert 'waiting at most 5.0 s for the subscribers in the graph to match' \
            in res.stderr
        played.append(res.stderr)
    for proc in listeners:
        assert nodes.wait_exit(proc, timeout=60) is not None, proc.tail()
    for (bag, topic, _t, _a), exp, out, err in zip(cases, expected, outs, played):
        got = [bytes.fromhex(line) for line in out.read_text().split()]
        assert len(got) == len(exp), f'{bag}: {len(got)} of {len(exp)} on {topic}; play said:\n{err}'
        assert all(_same(a, b) for a, b in zip(got, exp)), topic
    assert len(expected[0]) == 10 and len(expected[1]) > 100
