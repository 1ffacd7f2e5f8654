"""Integration: plant_sim and adaptive_controller as processes in lockstep over DDS.

Runs the delta_adaptive experiment for 3 maneuver cycles (50 s sim time) and checks that
  - the lockstep run is faster than real time,
  - the tracking error falls from cycle to cycle,
  - the headless batch runner (wdm_core.batch, same params files) agrees with it to 1e-6 rad.
"""
import csv
import math
import os
import random
import signal
import subprocess
import time
from pathlib import Path

import pytest

from wdm_core import batch

ROOT = Path(__file__).resolve().parents[4]
INSTALL = ROOT / 'ros2_ws' / 'install'
CTL_EXE = INSTALL / 'wdm_controller' / 'lib' / 'wdm_controller' / 'adaptive_controller'
REC_EXE = INSTALL / 'wdm_controller' / 'lib' / 'wdm_controller' / 'state_recorder'
PLANT_EXE = INSTALL / 'wdm_plant_sim' / 'lib' / 'wdm_plant_sim' / 'plant_sim'
CFG = ROOT / 'ros2_ws' / 'src' / 'wdm_controller' / 'config'
PLANT_CFG = ROOT / 'ros2_ws' / 'src' / 'wdm_plant_sim' / 'config' / 'plant_sim.yaml'
CYCLES = 3
DURATION = CYCLES * 16.7

pytestmark = pytest.mark.skipif(not (CTL_EXE.exists() and PLANT_EXE.exists()),
                                reason='build wdm_controller and wdm_plant_sim first (scripts/setup.sh)')


def _env():
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = os.environ.get('WDM_TEST_DOMAIN_ID') or str(random.randint(100, 200))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return env


def _stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _per_cycle_rms(rows):
    acc = {}
    for r in rows:
        a = acc.setdefault(int(r['maneuver_cycle']), [0, 0.0])
        a[0] += 1
        a[1] += float(r['e']) ** 2
    return [math.degrees(math.sqrt(acc[c][1] / acc[c][0])) for c in sorted(acc)]


@pytest.fixture(scope='module')
def lockstep_run(tmp_path_factory):
    out = tmp_path_factory.mktemp('lockstep')
    env = _env()
    exp = str(CFG / 'delta_adaptive.yaml')
    logs = {n: open(out / f'{n}.log', 'w', buffering=1) for n in ('ctl', 'rec', 'plant')}
    ctl = subprocess.Popen([str(CTL_EXE), '--ros-args', '--params-file', str(CFG / 'adaptive_controller.yaml'),
                            '--params-file', exp, '-p', 'wait_for_subscribers:=1'],
                           env=env, stdout=logs['ctl'], stderr=subprocess.STDOUT)
    rec = subprocess.Popen([str(REC_EXE), '--ros-args', '-p', f'out_dir:={out}/csv'], env=env,
                           stdout=logs['rec'], stderr=subprocess.STDOUT)
    try:
        end = time.monotonic() + 60.0   # the recorder must see the controller before the plant's first sample
        while 'ready' not in (out / 'rec.log').read_text() and time.monotonic() < end:
            time.sleep(0.1)
        assert 'ready' in (out / 'rec.log').read_text(), 'state_recorder never discovered the controller'
        time.sleep(0.5)
        t0 = time.monotonic()
        plant = subprocess.run([str(PLANT_EXE), '--ros-args', '--params-file', str(PLANT_CFG), '--params-file', exp,
                                '-p', f'max_sim_time_s:={DURATION}', '-p', 'wait_for_subscribers:=1'],
                               env=env, stdout=logs['plant'],
                               stderr=subprocess.STDOUT, timeout=120)
        wall = time.monotonic() - t0
        time.sleep(1.0)
    finally:
        _stop(ctl)
        _stop(rec)
        for fh in logs.values():
            fh.close()
    assert plant.returncode == 0, (out / 'plant.log').read_text()
    with open(out / 'csv' / 'controller_state.csv') as fh:
        rows = list(csv.DictReader(fh))
    return {'rows': rows, 'wall': wall, 'out': out}


def test_lockstep_faster_than_real_time(lockstep_run):
    assert lockstep_run['wall'] < DURATION, f"{lockstep_run['wall']:.1f} s wall for {DURATION} s sim"


def test_every_step_recorded_and_tracking_error_falls(lockstep_run):
    rows = lockstep_run['rows']
    expected = int(DURATION * 61.03) + 1
    assert len(rows) == expected
    rms = _per_cycle_rms(rows)
    assert len(rms) >= CYCLES
    assert rms[CYCLES - 1] < 0.85 * rms[0], rms
    assert rms[1] < rms[0], rms


def test_batch_runner_agrees_with_lockstep_ros_run(lockstep_run):
    files = [str(PLANT_CFG), str(CFG / 'adaptive_controller.yaml'), str(CFG / 'delta_adaptive.yaml')]
    res = batch.run(batch.merged_params(files, 'plant_sim'), batch.merged_params(files, 'adaptive_controller'),
                    duration=DURATION)
    ros = {int(r['stamp_ns']): r for r in lockstep_run['rows']}
    assert len(res.rows) == len(ros)
    worst = 0.0
    for row in res.rows:
        r = ros[row['stamp_ns']]
        for key in ('theta', 'e', 'theta_dot', 'phi_cmd', 'theta_d'):
            worst = max(worst, abs(float(r[key]) - row[key]))
    assert worst <= 1e-6, worst
