"""Integration: plant_sim, adaptive_controller and the bag recorder as processes in lockstep over DDS.

The start-up handshake (wdm_ros.readiness) is wired as scripts/experiment.sh wires it: the plant waits
for the controller and the bag recorder, the controller for the plant and the bag recorder.

1. delta_adaptive for 3 maneuver cycles (50 s sim time): every step recorded,
   tracking error falls from cycle to cycle, the headless batch runner (wdm_core.batch, same params
   files) agrees with it to 1e-6 rad.
2. Under load (two CPU-bound processes started by the test): 10 short runs in a row, each started from
   scratch; every run's bag holds every step (counts exact; its controller streams read as wdm_bags export
   reads them), and the batch runner agrees with every run to 1e-6 rad.
"""
import math
import os
import random
import sys
import time
from pathlib import Path

import pytest

from wdm_core import batch
from wdm_ros.supervisor import Supervisor, find_executable

ROOT = Path(__file__).resolve().parents[4]
CFG = ROOT / 'ros2_ws' / 'src' / 'wdm_controller' / 'config'
PLANT_CFG = ROOT / 'ros2_ws' / 'src' / 'wdm_plant_sim' / 'config' / 'plant_sim.yaml'
EXP = ROOT / 'ros2_ws' / 'src' / 'wdm_experiments' / 'config' / 'delta_adaptive.yaml'
FILES = [str(PLANT_CFG), str(CFG / 'adaptive_controller.yaml'), str(EXP)]
CYCLES = 3
DURATION = CYCLES * 16.7
LOAD_RUNS = 10
LOAD_DURATION = 2.0        # s of sim time per loaded run (123 steps): the start-up is what is tested
RATE_HZ = 61.03

NODES = (('wdm_controller', 'adaptive_controller'), ('wdm_plant_sim', 'plant_sim'), ('wdm_bags', 'record'))


def _built() -> bool:
    try:
        for package, executable in NODES:
            find_executable(package, executable)       # on AMENT_PREFIX_PATH, where ros2 run looks
    except FileNotFoundError:
        return False
    return True


pytestmark = pytest.mark.skipif(not _built(), reason='build wdm_controller, wdm_plant_sim and wdm_bags first '
                                '(scripts/setup.sh)')


def _env():
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = os.environ.get('WDM_TEST_DOMAIN_ID') or str(random.randint(100, 200))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return env


def _steps(duration):
    return int(duration * RATE_HZ) + 1


def _per_cycle_rms(rows):
    acc = {}
    for r in rows:
        a = acc.setdefault(int(r['maneuver_cycle']), [0, 0.0])
        a[0] += 1
        a[1] += float(r['e']) ** 2
    return [math.degrees(math.sqrt(acc[c][1] / acc[c][0])) for c in sorted(acc)]


def _bag_rows(bag_dir):
    """{'controller_state' | 'estimates' | 'wing_cmd': [row dict]} of the bag, as wdm_bags export writes them."""
    from wdm_bags.export import read_tables
    return {name: [dict(zip(head, row)) for row in rows] for name, (head, rows) in read_tables(bag_dir).items()}


def _bag_counts(bag_dir):
    """Messages per topic in the bag's MCAP file (read with the mcap library), and the wall time (s)
    between the first and the last /wdm/encoder sample's arrival (the run itself, without start-up)."""
    from mcap.reader import make_reader
    counts, times = {}, []
    for path in sorted(Path(bag_dir).glob('*.mcap')):
        with open(path, 'rb') as fh:
            for _schema, channel, message in make_reader(fh).iter_messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                if channel.topic == '/wdm/encoder':
                    times.append(message.log_time)
    return counts, ((max(times) - min(times)) * 1e-9 if times else math.nan)


def lockstep_run(out: Path, duration: float, env) -> dict:
    """One lockstep run from scratch: every node started together (by the supervisor), no sleeps; the
    handshake orders it.  A node that dies meanwhile fails the run at once, with its log's tail."""
    with Supervisor(out, env) as sup:
        sup.start('bag', 'wdm_bags', 'record', ['-o', out / 'bag', '--all', '--compression', 'none', '--params-file',
                                                EXP, '--params-file', CFG / 'adaptive_controller.yaml'])
        ctl = sup.start('ctl', 'wdm_controller', 'adaptive_controller',
                        ['--ros-args', '--params-file', CFG / 'adaptive_controller.yaml', '--params-file', EXP,
                         '-p', 'ready_wait_for:=plant_sim,wdm_bag_recorder'])
        t0 = time.monotonic()
        plant = sup.start('plant', 'wdm_plant_sim', 'plant_sim',
                          ['--ros-args', '--params-file', PLANT_CFG, '--params-file', EXP,
                           '-p', f'max_sim_time_s:={duration}',
                           '-p', 'ready_wait_for:=adaptive_controller,wdm_bag_recorder'],
                          expect_exit=True)
        code = sup.wait_exit(plant, timeout=90)
        wall = time.monotonic() - t0
        assert code == 0, plant.tail(30)
        # the controller first: it waits until every reader acknowledged its messages; then the recorder
        sup.stop(ctl)
        sup.stop_together([p for p in sup.procs if p.name == 'bag'])
    counts, run_wall = _bag_counts(out / 'bag')
    rows = _bag_rows(out / 'bag')
    return {'rows': rows.get('controller_state', []), 'cmds': rows.get('wing_cmd', []),
            'ests': rows.get('estimates', []), 'wall': wall, 'run_wall': run_wall, 'out': out, 'bag': counts}


def _worst_vs_batch(rows, res) -> float:
    ros = {int(r['stamp_ns']): r for r in rows}
    assert len(res.rows) == len(ros)
    worst = 0.0
    for row in res.rows:
        r = ros[row['stamp_ns']]
        for key in ('theta', 'e', 'theta_dot', 'phi_cmd', 'theta_d'):
            worst = max(worst, abs(float(r[key]) - row[key]))
    return worst


def _batch(duration):
    return batch.run(batch.merged_params(FILES, 'plant_sim'), batch.merged_params(FILES, 'adaptive_controller'),
                     duration=duration)


def _assert_complete(run, steps):
    for key in ('rows', 'cmds', 'ests'):
        assert len(run[key]) == steps, (key, len(run[key]), steps, run['out'])
    for topic in ('/wdm/encoder', '/wdm/wing_angle', '/clock', '/wdm/wing_cmd', '/wdm/controller_state',
                  '/wdm/estimates'):
        assert run['bag'].get(topic) == steps, (topic, run['bag'], steps, run['out'])


@pytest.fixture(scope='module')
def long_run(tmp_path_factory):
    return lockstep_run(tmp_path_factory.mktemp('lockstep'), DURATION, _env())


# How much faster than real time a lockstep run goes is a benchmark figure (bench/sim_bench.py,
# scripts/bench.sh), not a test: on a loaded 2-core machine a timed assertion only flakes.


def test_every_step_recorded_and_tracking_error_falls(long_run):
    _assert_complete(long_run, _steps(DURATION))
    rms = _per_cycle_rms(long_run['rows'])
    assert len(rms) >= CYCLES
    assert rms[CYCLES - 1] < 0.85 * rms[0], rms
    assert rms[1] < rms[0], rms


@pytest.fixture(scope='module')
def long_batch():
    return _batch(DURATION)


def test_batch_runner_agrees_with_lockstep_ros_run(long_run, long_batch):
    worst = _worst_vs_batch(long_run['rows'], long_batch)
    assert worst <= 1e-6, worst


def test_compare_on_the_run_reports_the_batch_runners_metrics(long_run, long_batch, tmp_path):
    """One definition (wdm_core.metrics): compare on the lockstep run's bag and wdm_batch on the same
    configuration report the same per-cycle RMS/max, steady-state RMS and time to steady state."""
    import json

    from wdm_bags import compare
    assert compare.main([str(long_run['out'] / 'bag'), '--out', str(tmp_path), '--no-plots', '--no-progress']) == 0
    got = json.loads((tmp_path / 'summary.json').read_text())[0]
    ref = long_batch.metrics
    assert [c['cycle'] for c in got['cycles']] == [c.cycle for c in ref.cycles]
    for c, r in zip(got['cycles'], ref.cycles):
        assert c['rms_error_deg'] == pytest.approx(r.rms_error_deg, abs=1e-6)
        assert c['max_error_deg'] == pytest.approx(r.max_error_deg, abs=1e-6)
        assert c['complete'] == r.complete
    assert got['steady_state_rms_deg'] == pytest.approx(ref.steady_state_rms_deg, abs=1e-6)
    assert got['definitions']['period_s'] == 16.7           # from the run configuration the bag carries
    t_ss = ref.time_to_steady_state_s
    assert (got['time_to_steady_state_s'] is None) == (t_ss is None)
    if t_ss is not None:
        assert got['time_to_steady_state_s'] == pytest.approx(t_ss, abs=1e-6)


def test_summary_and_export_of_the_run_come_from_its_bag(long_run, long_batch, tmp_path):
    """wdm_bags summary (what scripts/experiment.sh prints) on the run's bag gives the batch runner's per-cycle
    table and steady state; wdm_bags export writes one CSV row per recorded message with the CSV columns."""
    import csv
    import json

    from wdm_bags import export, summary
    assert summary.main([str(long_run['out'] / 'bag'), '--out', str(tmp_path)]) == 0
    got = json.loads((tmp_path / 'summary.json').read_text())
    ref = batch.summary_dict(long_batch)
    assert [c['cycle'] for c in got['cycles']] == [c['cycle'] for c in ref['cycles']]
    for mine, theirs in zip(got['cycles'], ref['cycles']):
        for key in ('rms_deg', 'max_deg'):
            assert (mine[key] != mine[key] and theirs[key] != theirs[key]) or \
                mine[key] == pytest.approx(theirs[key], abs=1e-6), (key, mine, theirs)
        assert (mine['updates'], mine['saturated_steps']) == (theirs['updates'], theirs['saturated_steps'])
    assert got['steady_rms_deg'] == pytest.approx(ref['steady_rms_deg'], abs=1e-6)
    assert got['time_to_steady_s'] == pytest.approx(ref['time_to_steady_s'], abs=1e-6)
    assert (tmp_path / 'estimates.yaml').is_file()
    assert (tmp_path / 'summary.txt').read_text().startswith(long_run['out'].name + ':')
    assert export.main([str(long_run['out'] / 'bag'), '--out', str(tmp_path / 'csv')]) == 0
    steps = _steps(DURATION)
    with open(tmp_path / 'csv' / 'controller_state.csv') as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == steps and list(rows[0])[:3] == ['stamp_ns', 'theta_d', 'theta_d_dot']
    with open(tmp_path / 'csv' / 'estimates.csv') as fh:
        head = next(csv.reader(fh))
    assert head[:7] == ['stamp_ns', 'beta_gravity', 'beta_stiffness', 'beta_damping', 'beta_stiffness_nl',
                        'inertia_ratio', 'inertia']


def test_plant_frame_ids_are_the_shared_constants(long_run):
    """plant_sim stamps its samples with wdm_ros.topics' frame ids, the ones the hardware bridge uses."""
    from wdm_bags.bagfile import BagReader
    from wdm_bags.decode import typestore_for
    from wdm_ros.topics import PITCH_FRAME, WING_FRAME
    reader = BagReader(long_run['out'] / 'bag')
    store = typestore_for(reader.topics.values())
    frames = {}
    for item in reader.messages(topics=['/wdm/encoder', '/wdm/wing_angle']):
        msgtype = reader.topics[item.topic].msgtype
        frames.setdefault(item.topic, set()).add(store.deserialize_cdr(item.data, msgtype).header.frame_id)
    assert frames == {'/wdm/encoder': {PITCH_FRAME}, '/wdm/wing_angle': {WING_FRAME}}


def test_ten_lockstep_runs_under_load_record_every_step(tmp_path, cpu_load):
    env = _env()
    res = _batch(LOAD_DURATION)
    steps = _steps(LOAD_DURATION)
    report = []
    t_all = time.monotonic()
    for i in range(LOAD_RUNS):
        assert all(p.poll() is None for p in cpu_load), 'a load process ended early'
        out = tmp_path / f'run{i}'
        out.mkdir()
        run = lockstep_run(out, LOAD_DURATION, env)
        _assert_complete(run, steps)
        worst = _worst_vs_batch(run['rows'], res)
        assert worst <= 1e-6, (i, worst)
        report.append(f'run {i}: {len(run["rows"])}/{steps} steps, bag {run["bag"]}, '
                      f'worst |ros - batch| {worst:.2e} rad, {run["wall"]:.1f} s wall (steps {run["run_wall"]:.1f} s)')
    report.append(f'{LOAD_RUNS} runs in {time.monotonic() - t_all:.1f} s, load average {os.getloadavg()}')
    print('\n'.join(report), file=sys.stderr)


@pytest.mark.parametrize('package, executable', NODES[1::-1], ids=['plant_sim', 'adaptive_controller'])
def test_a_malformed_ready_wait_for_refuses_to_start(package, executable, nodes):
    proc = nodes.start('node', package, executable,
                       ['--ros-args', '-p', 'lockstep:=true', '-p', 'ready_wait_for:=adaptive-controller'],
                       expect_exit=True)
    assert nodes.wait_exit(proc, timeout=60) == 2, proc.tail(30)
    log = proc.log.read_text()
    assert "invalid parameter 'ready_wait_for'" in log and 'not a ROS node name' in log
