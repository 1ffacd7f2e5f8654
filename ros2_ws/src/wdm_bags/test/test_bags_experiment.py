"""End to end: bags of real experiment runs (scripts/experiment.sh, lockstep and real time)
read in the users' standard readers (rosbags Reader / AnyReader, mcap_ros2), and the player
delivering a bag from its first message to a subscriber process that was running before
`play` started (a project bag and rosbag2's talker bag)."""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from wdm_bags import bagfile as bf

WS = Path(__file__).resolve().parents[3]          # ros2_ws
ROOT = WS.parent
TALKER = Path(os.environ.get('WDM_REFERENCE_BAGS', ROOT.parent / 'shared' / 'reference-bags')) \
    / 'talker'
EXPERIMENT = ROOT / 'scripts' / 'experiment.sh'
LISTEN = Path(__file__).resolve().parent / 'listen.py'

pytestmark = pytest.mark.skipif(
    not (WS / 'install' / 'wdm_plant_sim').is_dir() or not (WS / 'install' / 'wdm_bags').is_dir(),
    reason='build the workspace first (scripts/setup.sh)')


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
                       '--cycles', '0.25')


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


def _listen(env, topic, msgtype, count, timeout=40.0):
    proc = subprocess.Popen([sys.executable, str(LISTEN), topic, msgtype, str(count),
                             str(timeout)], env=env, stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == 'ready'
    time.sleep(1.0)       # the subscriber is up and announced before play starts
    return proc


def _play_to_running_subscriber(exe, env, bag, topic, msgtype, *play_args):
    expected = [m.data for m in bf.BagReader(bag).messages([topic])]
    listener = _listen(env, topic, msgtype, len(expected))
    try:
        res = subprocess.run([str(exe('play')), str(bag), '--topics', topic, *play_args],
                             env=env, capture_output=True, text=True, timeout=120)
        out, _ = listener.communicate(timeout=60)
    finally:
        if listener.poll() is None:
            listener.kill()
    assert res.returncode == 0, res.stderr
    assert 'waiting at most 5.0 s for the subscribers in the graph to match' in res.stderr
    got = [bytes.fromhex(line) for line in out.split()]
    return expected, got


def _same(a: bytes, b: bytes) -> bool:
    # Fast DDS pads the CDR payload to a multiple of 4 bytes
    return a.rstrip(b'\0') == b.rstrip(b'\0')


def test_player_delivers_project_bag_from_first_message(lockstep_bag, exe, ros_env):
    expected, got = _play_to_running_subscriber(
        exe, ros_env, lockstep_bag, '/wdm/controller_state', 'wdm_msgs/msg/ControllerState',
        '--rate', '4')
    assert len(got) == len(expected) > 100
    assert all(_same(a, b) for a, b in zip(got, expected))


@pytest.mark.skipif(not TALKER.is_dir(), reason='no reference bags')
def test_player_delivers_rosbag2_talker_bag_from_first_message(exe, ros_env):
    expected, got = _play_to_running_subscriber(exe, ros_env, TALKER, '/topic',
                                                'std_msgs/msg/String')
    assert len(expected) == 10
    assert len(got) == 10 and all(_same(a, b) for a, b in zip(got, expected))
