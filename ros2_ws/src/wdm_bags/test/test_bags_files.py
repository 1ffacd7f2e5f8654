"""Bag files without DDS: layout, round trip, reference bags, recovery, write errors, compare."""

import errno
import io
import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader

from wdm_bags import bagfile as bf
from wdm_core.metrics import settling_time

HERE = Path(__file__).resolve().parent
PKG_SRC = HERE.parent
REFERENCE = Path(os.environ.get('WDM_REFERENCE_BAGS',
                                PKG_SRC.parents[3] / 'shared' / 'reference-bags'))
REFERENCE_BAGS = sorted(p for p in REFERENCE.iterdir() if p.is_dir()) if REFERENCE.is_dir() else []


def _have_wdm_msgs() -> bool:
    try:
        bf.message_definition('wdm_msgs/msg/EncoderReading')
        return True
    except bf.MissingDefinitionError:
        return False


needs_msgs = pytest.mark.skipif(not _have_wdm_msgs(), reason='wdm_msgs not on AMENT_PREFIX_PATH')


def _write_bag(path: Path, n: int, flush_period_s: float = 0.5, opener=None):
    w = bf.BagWriter(path, custom_data={'wdm.experiment': 'unit', 'note': 'a: b "c"'},
                     attachments=[('params.yaml', b'node:\n  ros__parameters:\n    k: 1\n')],
                     flush_period_s=flush_period_s, fsync=False, opener=opener)
    w.open()
    enc, text = 'ros2msg', 'int64 value\n'
    cid = w.add_topic(bf.TopicInfo('/a', 'pkg_x/msg/Value', [bf.make_qos(1, 50, 1, 2)],
                                   'RIHS01_' + '0' * 64, schema_encoding=enc, schema_text=text))
    payloads = []
    for i in range(n):
        data = bytes([0, 1, 0, 0]) + i.to_bytes(8, 'little')
        payloads.append(data)
        w.write(cid, 1_000_000_000 + i * 1_000_000, data, publish_time_ns=5 + i)
    return w, payloads


# ------------------------------------------------------------------ reference bags
@pytest.mark.skipif(not REFERENCE_BAGS, reason='no reference bags')
@pytest.mark.parametrize('bag', REFERENCE_BAGS, ids=lambda p: p.name)
def test_reference_bag_opens_and_reads_every_message(bag):
    reader = bf.BagReader(bag)
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    messages = list(reader.messages())
    assert len(messages) == meta['message_count'] == reader.message_count
    times = [m.log_time for m in messages]
    assert times == sorted(times)
    assert times[0] == meta['starting_time']['nanoseconds_since_epoch']
    assert times[-1] - times[0] == meta['duration']['nanoseconds']
    per_topic = {e['topic_metadata']['name']: e['message_count']
                 for e in meta['topics_with_message_count']}
    assert {t: reader.topics[t].message_count for t in per_topic} == per_topic
    for info in reader.topics.values():
        assert info.msgtype.count('/') == 2           # normalized pkg/msg/Type
        assert all(isinstance(q['reliability'], str) for q in info.qos)


# ------------------------------------------------------------------ our layout
def test_written_bag_layout_matches_rosbag2(tmp_path):
    w, payloads = _write_bag(tmp_path / 'run1', 50)
    w.close()
    bag = tmp_path / 'run1'
    assert sorted(p.name for p in bag.iterdir()) == ['metadata.yaml', 'run1_0.mcap']
    text = (bag / 'metadata.yaml').read_text()
    assert text.startswith('rosbag2_bagfile_information:\n  version: 9\n')
    meta = yaml.safe_load(text)['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == 'mcap'
    assert meta['relative_file_paths'] == ['run1_0.mcap']
    assert meta['message_count'] == 50
    assert meta['ros_distro'] == 'jazzy'
    assert meta['custom_data']['note'] == 'a: b "c"'
    assert meta['duration']['nanoseconds'] == 49 * 1_000_000
    topic = meta['topics_with_message_count'][0]
    assert topic['message_count'] == 50
    tm = topic['topic_metadata']
    assert tm['type_description_hash'].startswith('RIHS01_')
    assert tm['offered_qos_profiles'][0]['reliability'] == 'reliable'
    assert tm['offered_qos_profiles'][0]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    with open(bag / 'run1_0.mcap', 'rb') as handle:
        reader = make_reader(handle)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        (channel,) = summary.channels.values()
        assert channel.message_encoding == 'cdr'
        assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
        qos = yaml.safe_load(channel.metadata['offered_qos_profiles'])
        assert qos[0]['history'] == 'keep_last' and qos[0]['depth'] == 50
        assert summary.schemas[channel.schema_id].encoding == 'ros2msg'
        records = {m.name: m.metadata for m in reader.iter_metadata()}
        inner = yaml.safe_load(records['rosbag2']['serialized_metadata'])
        assert inner['version'] == 9 and inner['message_count'] == 50
        assert records[bf.RUN_CONFIG_RECORD]['wdm.experiment'] == 'unit'


def test_round_trip_same_bytes_and_run_config(tmp_path):
    w, payloads = _write_bag(tmp_path / 'rt', 300, flush_period_s=0.0)
    w.close()
    reader = bf.BagReader(tmp_path / 'rt')
    got = list(reader.messages())
    assert [m.data for m in got] == payloads
    assert [m.publish_time for m in got] == [5 + i for i in range(300)]
    assert reader.custom_data['wdm.experiment'] == 'unit'
    assert reader.attachments[0][0] == 'params.yaml'
    assert b'ros__parameters' in reader.attachments[0][1]


@needs_msgs
def test_message_definition_includes_dependencies_like_rosbag2():
    enc, text = bf.message_definition('wdm_msgs/msg/ControllerState')
    assert enc == 'ros2msg'
    sep = '=' * 80
    assert f'\n{sep}\nMSG: std_msgs/Header\n' in text
    assert f'\n{sep}\nMSG: builtin_interfaces/Time\n' in text
    assert text.count('MSG: builtin_interfaces/Time') == 1
    assert bf.type_hash_from_share('wdm_msgs/msg/ControllerState').startswith('RIHS01_')


# ------------------------------------------------------------------ recovery
@pytest.mark.parametrize('keep', [0.35, 0.7, 0.95])
def test_recover_truncated_file_keeps_every_flushed_chunk(tmp_path, keep):
    bag = tmp_path / 'cut'
    w, payloads = _write_bag(bag, 400, flush_period_s=0.0)   # one chunk per message batch
    # flush every 40 messages, like the recorder's periodic flush
    w.abandon()
    bag2 = tmp_path / 'cut2'
    w2 = bf.BagWriter(bag2, fsync=False, flush_period_s=1e9)
    w2.open()
    cid = w2.add_topic(bf.TopicInfo('/a', 'pkg_x/msg/Value', [], '', schema_text='int64 v\n'))
    flushed = 0
    for i, data in enumerate(payloads):
        w2.write(cid, 1_000 + i, data)
        if i % 40 == 39:
            w2.flush()
            flushed = i + 1
    w2.abandon()                                          # as after SIGKILL: no summary
    path = bag2 / 'cut2_0.mcap'
    size = path.stat().st_size
    with open(path, 'r+b') as handle:
        handle.truncate(int(size * keep))
    assert not (bag2 / 'metadata.yaml').exists()
    res = bf.recover_bag(bag2)
    assert res.truncated
    reader = bf.BagReader(bag2)
    got = [m.data for m in reader.messages()]
    # Every message is whole, in order, a prefix of what was written, and nothing of a
    # complete chunk is lost: the loss is at most the chunks after the cut.
    assert got == payloads[:len(got)]
    assert len(got) % 40 == 0 and 0 < len(got) <= flushed
    assert len(got) >= int(keep * flushed) - 80
    meta = yaml.safe_load((bag2 / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == len(got) and meta['version'] == 9


class _FullDisk(io.FileIO):
    """A file that fails with ENOSPC once `limit` bytes are written (injected at the file layer)."""

    def __init__(self, path, limit):
        super().__init__(path, 'xb')
        self.limit = limit

    def write(self, data):
        if self.tell() + len(data) > self.limit:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return super().write(data)


def test_injected_disk_full_gives_clear_error_and_keeps_data(tmp_path):
    bag = tmp_path / 'full'
    w = bf.BagWriter(bag, fsync=False, flush_period_s=1e9,
                     opener=lambda p: _FullDisk(p, 20_000))
    w.open()
    cid = w.add_topic(bf.TopicInfo('/a', 'pkg_x/msg/Value', [], '', schema_text='int64 v\n'))
    with pytest.raises(bf.BagWriteError, match='disk is full'):
        for i in range(100_000):
            w.write(cid, 1_000 + i, os.urandom(64))
            if i % 50 == 49:
                w.flush()
    flushed = w.flushed_count
    assert flushed > 0
    w.abandon()
    out = tmp_path / 'rescued'
    res = bf.recover_bag(bag, out_dir=out)
    assert res.message_count == flushed
    assert bf.BagReader(out).message_count == flushed


def test_unwritable_path_is_a_clear_error(tmp_path):
    target = Path('/sys/wdm_bags_test_unwritable/bag')
    w = bf.BagWriter(target)
    with pytest.raises(bf.BagWriteError) as info:
        w.open()
    assert str(target.parent) in str(info.value) or str(target) in str(info.value)
    assert 'permission denied' in str(info.value) or 'read-only' in str(info.value) \
        or 'not permitted' in str(info.value)


# ------------------------------------------------------------------ analysis + compare
def test_settling_and_steady_state_definitions():
    t = np.arange(10.0)
    e = np.array([5, 3, 2, 0.5, 0.2, 1.5, 0.1, 0.1, 0.1, 0.1])
    assert settling_time(t, e, 1.0) == 6.0
    assert settling_time(t, np.zeros(10), 1.0) == 0.0
    assert settling_time(t, np.ones(10) * 2, 1.0) is None
    # steady state: wdm_core/test/test_core_metrics.py (the one definition)


AMPS_DEG = [2.0, 1.0, 0.5, 0.25, 0.1, 0.1, 0.1]
FS, CYCLE_S, F_ERR, T0 = 61.03, 10.0, 1.0, 5000.0


def _synthetic_run(path: Path, amps):
    from wdm_bags.synthetic import SyntheticBag
    bag = SyntheticBag(path, {'wdm.experiment': 'synthetic'})
    n = int(len(amps) * CYCLE_S * FS)
    for i in range(n):
        t = i / FS
        k = min(int(t // CYCLE_S), len(amps) - 1)
        theta_d = math.radians(10.0) * math.sin(2 * math.pi * 0.2 * t)
        e = math.radians(amps[k]) * math.sin(2 * math.pi * F_ERR * t)
        bag.controller_state(T0 + t, theta_d, theta_d - e, k)
        if i % 4 == 0:
            bag.estimates(T0 + t, [0.01 * t, -0.5, 0.0, 0.25], 1.0 + 0.001 * t)
    return bag.close()


@needs_msgs
def test_compare_numbers_on_synthetic_bag(tmp_path, py):
    a = _synthetic_run(tmp_path / 'adaptive', AMPS_DEG)
    b = _synthetic_run(tmp_path / 'fixed', [1.0] * len(AMPS_DEG))
    out = tmp_path / 'report'
    proc = subprocess.run([py, '-m', 'wdm_bags.compare', str(a), str(b), '--out', str(out),
                           '--band-deg', '0.5', '--progress'],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert '100.0%' in proc.stderr                       # the progress bar ran to the end
    summary = {m['label']: m for m in json.loads((out / 'summary.json').read_text())}
    run = summary['adaptive']
    assert [c['cycle'] for c in run['cycles']] == list(range(len(AMPS_DEG)))
    for c, amp in zip(run['cycles'], AMPS_DEG):
        # a sine of amplitude A over whole periods: RMS A/sqrt(2), max A
        assert c['rms_error_deg'] == pytest.approx(amp / math.sqrt(2), rel=0.01)
        assert c['max_error_deg'] == pytest.approx(amp, rel=0.01)
        if amp <= 0.5:
            assert c['settling_time_s'] == 0.0
        else:
            # |A sin(2 pi f t)| <= 0.5 deg for good after its last crossing in the cycle,
            # at asin(0.5 / A) / (2 pi f) before the cycle's end
            last = (c['cycle'] + 1) * CYCLE_S - math.asin(0.5 / amp) / (2 * math.pi * F_ERR)
            assert c['settling_time_s'] == pytest.approx(last - c['t_start_s'], abs=1.5 / FS)
        t_end = c['t_end_s']
        assert c['estimates_at_end']['beta_gravity'] == pytest.approx(0.01 * t_end, abs=0.01 * 4 / FS)
    # wdm_core.metrics: steady RMS S = 0.1 / sqrt(2) (the last two cycles), bound B = 1.15 S + 0.05 deg; a
    # one-period window starting at fraction x of cycle 3 (0.25 deg) has RMS^2 = ((1 - x) 0.25^2 + x 0.1^2) / 2
    assert run['definitions']['period_s'] == pytest.approx(CYCLE_S, abs=1.0 / FS)   # from the cycle boundaries
    bound = 1.15 * 0.1 / math.sqrt(2) + 0.05
    x = 1.0 - (2 * bound ** 2 - 0.1 ** 2) / (0.25 ** 2 - 0.1 ** 2)
    assert run['steady_state_cycle'] == 3
    assert run['time_to_steady_state_s'] == pytest.approx((3 + x) * CYCLE_S, abs=0.2)
    total = math.sqrt(sum(a_ ** 2 / 2 for a_ in AMPS_DEG) / len(AMPS_DEG))
    assert run['rms_error_deg'] == pytest.approx(total, rel=0.01)
    assert summary['fixed']['steady_state_cycle'] == 0
    report = (out / 'report.md').read_text()
    assert '| adaptive |' in report and '| fixed |' in report
    for name in ('adaptive_tracking.png', 'fixed_first_last_cycle.png', 'compare_cycles.png'):
        assert (out / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@needs_msgs
def test_compare_runs_without_ros(tmp_path, py):
    bag = _synthetic_run(tmp_path / 'noros', [1.0, 0.5, 0.5, 0.5])
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(('AMENT', 'COLCON', 'ROS_', 'RMW', 'CMAKE', 'PYTHONPATH'))}
    # wdm_bags and the pure-Python core (wdm_core: the metrics, the basis table), nothing of ROS
    code = (f'import sys; sys.path[:0] = [{str(PKG_SRC)!r}, {str(PKG_SRC.parent / "wdm_core")!r}]; '
            f'from wdm_bags import compare; '
            f'rc = compare.main([{str(bag)!r}, "--out", {str(tmp_path / "out")!r}, "--no-progress"]); '
            'bad = [m for m in sys.modules '
            'if m.split(".")[0] in ("rclpy", "wdm_msgs", "rosidl_runtime_py")]; '
            'print("ros modules:", bad); sys.exit(rc or (3 if bad else 0))')
    proc = subprocess.run([py, '-c', code], env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert 'ros modules: []' in proc.stdout
    summary = json.loads((tmp_path / 'out' / 'summary.json').read_text())
    assert summary[0]['cycles'][1]['rms_error_deg'] == pytest.approx(0.5 / math.sqrt(2),
                                                                     rel=0.01)


@needs_msgs
def test_compare_takes_what_the_runner_makes(tmp_path):
    """Two runs in the project's layout (bags/<run>/bag/): compare accepts the run directories, their bag
    directories and .mcap files, labels each run by its name, and refuses a directory without a bag."""
    from wdm_bags import compare
    runs = []
    for name, amps in (('delta_adaptive_20260101-000000', [1.0, 0.5, 0.5]),
                       ('delta_beyond_20260101-000100', [0.5, 0.2, 0.2])):
        (tmp_path / 'bags' / name).mkdir(parents=True)
        _synthetic_run(tmp_path / 'bags' / name / 'bag', amps)
        runs.append(tmp_path / 'bags' / name)
    mcap = sorted((runs[1] / 'bag').glob('*.mcap'))[0]
    for args, want in (([runs[0], runs[1]], [r.name for r in runs]),
                       ([runs[0] / 'bag', mcap], [r.name for r in runs]),
                       ([runs[0], runs[0] / 'bag'], None)):          # one run twice: still distinct labels
        out = tmp_path / f'out{len(list(tmp_path.iterdir()))}'
        assert compare.main([str(a) for a in args] + ['--out', str(out), '--no-plots', '--no-progress']) == 0
        labels = [m['label'] for m in json.loads((out / 'summary.json').read_text())]
        assert len(set(labels)) == 2, labels
        if want:
            assert labels == want
    (tmp_path / 'empty_run').mkdir()
    assert compare.main([str(tmp_path / 'empty_run'), '--out', str(tmp_path / 'x')]) == 2


def test_one_resolver_for_run_dirs_bag_dirs_and_mcap_files(tmp_path):
    from wdm_bags import runpath
    run = tmp_path / 'bags' / 'f18_adaptive_20260101-000000'
    (run / 'bag').mkdir(parents=True)
    (run / 'bag' / 'bag_0.mcap').write_bytes(b'')
    (run / 'logs').mkdir()
    for given in (run, run / 'bag', run / 'bag' / 'bag_0.mcap'):
        loc = runpath.resolve(given)
        assert loc.run_dir == run.resolve() or loc.run_dir == run, given
        assert loc.bag_dir in (run / 'bag', (run / 'bag').resolve()) and loc.label == run.name
    other = tmp_path / 'recorded_elsewhere'
    other.mkdir()
    (other / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}\n')
    assert runpath.resolve(other).label == 'recorded_elsewhere' and runpath.resolve(other).run_dir is None
    for bad, why in ((tmp_path / 'nothing', 'no such'), (run / 'logs', 'no bag/'),
                     (tmp_path / 'bags', 'no bag/')):
        with pytest.raises(runpath.RunPathError, match=why):
            runpath.resolve(bad)
    (tmp_path / 'notes.txt').write_text('x')
    with pytest.raises(runpath.RunPathError, match='not an .mcap'):
        runpath.resolve(tmp_path / 'notes.txt')
    a, b = tmp_path / 'day1' / 'run' / 'bag', tmp_path / 'day2' / 'run' / 'bag'
    for d in (a, b):
        d.mkdir(parents=True)
        (d / 'bag_0.mcap').write_bytes(b'')
    assert runpath.labels([runpath.resolve(a), runpath.resolve(b)]) == ['day1-run', 'day2-run']
    assert runpath.labels([runpath.resolve(a), runpath.resolve(a)]) == ['day1-run-1', 'day1-run-2']


def test_recorder_topic_selection():
    from wdm_bags.record import build_parser, make_selector
    sel = make_selector(build_parser().parse_args([]))               # default: the rig topics
    assert sel('/wdm/encoder') and sel('/clock') and not sel('/rosout')
    sel = make_selector(build_parser().parse_args(['/a', '/_hidden/x']))
    assert sel('/a') and sel('/_hidden/x') and not sel('/wdm/encoder')
    sel = make_selector(build_parser().parse_args(['--all', '--exclude', '^/rosout$']))
    assert sel('/anything') and not sel('/rosout') and not sel('/x/_service_event')
    sel = make_selector(build_parser().parse_args(['--regex', '^/wdm/(encoder|wing_.*)$']))
    assert sel('/wdm/encoder') and sel('/wdm/wing_cmd') and not sel('/wdm/estimates')


def test_play_remap_parsing_and_cli_split():
    from wdm_bags.cliargs import split_ros_args
    from wdm_bags.play import parse_remaps
    assert parse_remaps(['/a:=/b', 'c:=/d']) == {'/a': '/b', 'c': '/d'}
    with pytest.raises(ValueError):
        parse_remaps(['/a=/b'])
    ours, ros = split_ros_args(['play', 'bag', '--remap', '/a:=/b', '--ros-args', '-p',
                                'x:=1', '--', '--rate', '2'])
    assert ours == ['bag', '--remap', '/a:=/b', '--rate', '2']
    assert ros == ['play', '--ros-args', '-p', 'x:=1']
