"""Damaged bags (no DDS): every reader checks chunk CRCs and the MCAP structure, reports
file, offset and time range with a sentence and a non-zero exit (unless --skip-damaged);
recover salvages every intact chunk before and after the damage and keeps the chunking.
Also compare's safe-hold steps (e = NaN)."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from wdm_bags import bagfile as bf
from wdm_bags import integrity

N_CHUNKS = 9
PER_CHUNK = 40          # ControllerState messages per chunk (+ 4 estimates)


def _have_wdm_msgs() -> bool:
    try:
        bf.message_definition('wdm_msgs/msg/ControllerState')
        return True
    except bf.MissingDefinitionError:
        return False


pytestmark = pytest.mark.skipif(not _have_wdm_msgs(), reason='wdm_msgs not on AMENT_PREFIX_PATH')


def _synthetic(path: Path, close: bool = True, nan_every: int = 0):
    """A closed-loop-like bag with N_CHUNKS chunks (flushed like the recorder); returns
    (bag dir, messages per topic)."""
    from wdm_bags.synthetic import SyntheticBag
    bag = SyntheticBag(path, custom_data={'wdm.experiment': 'damage'})
    bag.writer.flush_period_s = 1e9     # chunks only where flushed below, whatever the load
    k = 0
    for _chunk in range(N_CHUNKS):
        for i in range(PER_CHUNK):
            t = 100.0 + k * 0.01
            theta_d = 0.1 * math.sin(k * 0.05)
            extra = {'e': float('nan')} if nan_every and k % nan_every == 0 else {}
            bag.controller_state(t, theta_d, theta_d - 0.01 * (1 + (k // 120)), k // 120,
                                 **extra)
            if i % 10 == 0:
                bag.estimates(t, [0.1, 0.2, 0.3, 0.4], 1.0)
            k += 1
        bag.writer.flush()
    counts = {'/wdm/controller_state': N_CHUNKS * PER_CHUNK, '/wdm/estimates': N_CHUNKS * 4}
    if close:
        bag.close()
    else:
        bag.writer.abandon()
    return Path(path), counts


def _mcap(bag: Path) -> Path:
    return next(bag.glob('*.mcap'))


def _flip_middle_chunk(bag: Path):
    scan = integrity.scan_mcap(_mcap(bag))
    assert len(scan.chunks) == N_CHUNKS and scan.intact
    chunk = scan.chunks[N_CHUNKS // 2]
    with open(_mcap(bag), 'r+b') as handle:
        at = chunk.offset + chunk.length - 40   # inside the compressed data
        handle.seek(at)
        data = handle.read(16)
        handle.seek(at)
        handle.write(bytes(b ^ 0xFF for b in data))
    return chunk


def _tool(name, *args, env=None):
    module = name if '.' in name else f'wdm_bags.{name}'
    return subprocess.run([sys.executable, '-m', module, *map(str, args)],
                          capture_output=True, text=True, timeout=120, env=env)


def _assert_clean_refusal(res, code, *needles):
    assert res.returncode == code, res.stdout + res.stderr
    assert 'Traceback' not in res.stderr, res.stderr
    for needle in needles:
        assert needle in res.stderr, res.stderr


@pytest.fixture(scope='module')
def flipped(tmp_path_factory):
    bag, counts = _synthetic(tmp_path_factory.mktemp('flip') / 'run')
    chunk = _flip_middle_chunk(bag)
    return bag, counts, chunk


def test_flipped_chunk_is_refused_by_every_reader(flipped, tmp_path):
    bag, counts, chunk = flipped
    with pytest.raises(bf.BagDamagedError) as err:
        bf.BagReader(bag)
    text = str(err.value)
    assert f'at byte {chunk.offset}' in text and str(_mcap(bag)) in text
    assert 'damaged chunk' in text and 'messages logged' in text and '--skip-damaged' in text
    _assert_clean_refusal(_tool('play', bag, '--info'), 2, f'at byte {chunk.offset}',
                          'damaged chunk')
    _assert_clean_refusal(_tool('compare', bag, '--out', tmp_path / 'r', '--no-plots'), 1,
                          f'at byte {chunk.offset}')
    _assert_clean_refusal(_tool('wdm_experiments.validate_model', bag), 2, f'at byte {chunk.offset}')
    _assert_clean_refusal(_tool('whatif', bag, '--params-file', bag / 'metadata.yaml'), 2,
                          f'at byte {chunk.offset}')


def test_skip_damaged_reads_every_other_chunk(flipped, tmp_path):
    bag, counts, _chunk = flipped
    reader = bf.BagReader(bag, skip_damaged=True)
    got = {}
    times = []
    for m in reader.messages():
        got[m.topic] = got.get(m.topic, 0) + 1
        times.append(m.log_time)
    assert times == sorted(times)
    assert got == {'/wdm/controller_state': counts['/wdm/controller_state'] - PER_CHUNK,
                   '/wdm/estimates': counts['/wdm/estimates'] - 4}
    assert {t: reader.topics[t].message_count for t in got} == got
    res = _tool('compare', bag, '--out', tmp_path / 'r', '--no-plots', '--skip-damaged')
    assert res.returncode == 0, res.stderr
    assert 'damaged chunk' in res.stderr and 'nan' not in res.stdout


def test_recover_keeps_chunks_before_and_after_the_damage(flipped, tmp_path, user_readers):
    bag, counts, _chunk = flipped
    out = tmp_path / 'rescued'
    res = _tool('recover', bag, '--output', out)
    assert res.returncode == 0, res.stderr
    assert 'kept 320, lost 40' in res.stdout          # /wdm/controller_state
    assert 'kept 32, lost 4' in res.stdout            # /wdm/estimates
    reader = bf.BagReader(out)                        # intact now: no skip needed
    assert reader.topics['/wdm/controller_state'].message_count == 8 * PER_CHUNK
    scan = integrity.scan_mcap(_mcap(out))
    assert scan.intact and len(scan.chunks) == N_CHUNKS - 1   # the recorder's chunking kept
    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == 8 * PER_CHUNK + 8 * 4
    assert meta['custom_data']['wdm.experiment'] == 'damage'
    assert user_readers(out) == {'/wdm/controller_state': 8 * PER_CHUNK, '/wdm/estimates': 8 * 4}


def test_truncated_bag(tmp_path):
    bag, counts = _synthetic(tmp_path / 'half')
    path = _mcap(bag)
    chunks = integrity.scan_mcap(path).chunks
    with open(path, 'r+b') as handle:
        handle.truncate(path.stat().st_size // 2)
    whole = [c for c in chunks if c.offset + c.length <= path.stat().st_size]
    _assert_clean_refusal(_tool('play', bag), 2, str(path), 'the file ends inside')
    _assert_clean_refusal(_tool('compare', bag, '--out', tmp_path / 'r', '--no-plots'), 1,
                          str(path), 'the file ends inside')
    res = _tool('recover', bag)
    assert res.returncode == 0 and 'Traceback' not in res.stderr, res.stderr
    got = bf.BagReader(bag).topics['/wdm/controller_state'].message_count
    assert got >= len(whole) * PER_CHUNK > 0
    assert f'/wdm/controller_state: kept {got}, lost {counts["/wdm/controller_state"] - got}' \
        in res.stdout


def test_recover_then_truncate_still_salvages(tmp_path, user_readers):
    bag, counts = _synthetic(tmp_path / 'killed', close=False)   # as after kill -9
    with pytest.raises(bf.BagError, match='recording not closed.*recover'):
        bf.BagReader(bag)
    res = bf.recover_bag(bag)
    assert res.message_count == sum(counts.values())
    path = _mcap(bag)
    assert len(integrity.scan_mcap(path).chunks) == N_CHUNKS    # not one big chunk
    assert user_readers(bag) == counts                           # synthetic + recovered
    with open(path, 'r+b') as handle:
        handle.truncate(path.stat().st_size // 2)
    res2 = bf.recover_bag(bag)
    kept = res2.per_topic['/wdm/controller_state']
    assert kept >= (N_CHUNKS // 2 - 1) * PER_CHUNK
    assert res2.lost['/wdm/controller_state'] == counts['/wdm/controller_state'] - kept


def test_empty_file_and_bad_metadata(tmp_path):
    empty = tmp_path / 'empty'
    empty.mkdir()
    (empty / 'empty_0.mcap').write_bytes(b'')
    _assert_clean_refusal(_tool('play', empty), 2, 'empty file', 'empty_0.mcap')
    _assert_clean_refusal(_tool('compare', empty, '--out', tmp_path / 'r', '--no-plots'), 1,
                          'empty file')
    res = _tool('recover', empty)
    assert res.returncode == 0 and 'Traceback' not in res.stderr and 'kept 0' in res.stdout

    bad, _counts = _synthetic(tmp_path / 'badmeta')
    (bad / 'metadata.yaml').write_text('rosbag2_bagfile_information: [unclosed\n  : : x\n')
    _assert_clean_refusal(_tool('play', bad), 2, 'metadata.yaml is not valid YAML', 'recover')
    _assert_clean_refusal(_tool('compare', bad, '--out', tmp_path / 'r', '--no-plots'), 1,
                          'not valid YAML')
    (bad / 'metadata.yaml').write_text('just a string\n')
    _assert_clean_refusal(_tool('play', bad), 2, 'no rosbag2_bagfile_information')
    (bad / 'metadata.yaml').write_text(
        'rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n'
        '  relative_file_paths: [gone_0.mcap]\n  topics_with_message_count: []\n')
    _assert_clean_refusal(_tool('play', bad), 2, 'gone_0.mcap, which does not exist')
    (bad / 'metadata.yaml').unlink()
    res = _tool('recover', bad)                       # rebuilds metadata.yaml from the .mcap
    assert res.returncode == 0, res.stderr
    assert bf.BagReader(bad).message_count == N_CHUNKS * PER_CHUNK + N_CHUNKS * 4


def test_compare_counts_safe_hold_steps_instead_of_nan(tmp_path):
    bag, _counts = _synthetic(tmp_path / 'hold', nan_every=7)
    res = _tool('compare', bag, '--out', tmp_path / 'r', '--no-plots')
    assert res.returncode == 0, res.stderr
    assert 'nan' not in res.stdout
    summary = json.loads((tmp_path / 'r' / 'summary.json').read_text())[0]
    n = N_CHUNKS * PER_CHUNK
    holds = len(range(0, n, 7))
    assert summary['hold_steps'] == holds
    assert sum(c['hold_steps'] for c in summary['cycles']) == holds
    assert sum(c['samples'] for c in summary['cycles']) == n - holds
    # e = theta_d - theta = 0.01 * (1 + cycle) rad on every valid step
    for c in summary['cycles']:
        assert c['rms_error_deg'] == pytest.approx(math.degrees(0.01 * (1 + c['cycle'])))
    assert 'safe-hold' in (tmp_path / 'r' / 'report.md').read_text()
