"""validate_model and the excitation node (wdm_experiments; through the lockstep simulator) on bags, and whatif."""

import math
import re
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from wdm_bags import bagfile as bf

pytest.importorskip('wdm_core.model')


def _installed(pkg: str, exe: str) -> Path:
    """``<prefix>/lib/<pkg>/<exe>`` on AMENT_PREFIX_PATH (as ros2 run finds it); skips the test when not built."""
    from wdm_ros.supervisor import find_executable
    try:
        return find_executable(pkg, exe)
    except FileNotFoundError as exc:
        pytest.skip(str(exc))


def _fig4_bag(path: Path, duration: float) -> Path:
    """An open-loop run of wdm_core's plant stepper with the paper's Fig. 4 plant
    (damping_scale 1.5, angle_offset 0.47 deg), written with our own writer."""
    from wdm_experiments.excitation_signal import Excitation

    from wdm_bags.synthetic import SyntheticBag
    from wdm_core.model import PlantModel
    from wdm_core.params import load_plant_params, load_test_model
    from wdm_core.plant import Plant
    from wdm_core.servo import servo_params
    ex = Excitation(math.radians(10.0), tuple(math.radians(a) for a in (4.0, 3.0, 2.0)),
                    (0.2, 0.7, 1.4), (0.0, 1.0, 2.6), duration, 1.0).validate()
    pm = PlantModel(load_plant_params('table1', damping_scale=1.5,
                                      angle_offset=math.radians(0.47)),
                    load_test_model('none'))
    plant = Plant(pm, servo_params())
    bag = SyntheticBag(path, {'wdm.experiment': 'open_loop_excitation (wdm_core Plant)'})
    period = 1.0 / 61.03
    for _k in range(int(duration / period)):
        s = plant.sample()
        bag.encoder(20.0 + s.t, s.theta_measured, s.counts)
        bag.wing_angle(20.0 + s.t, s.phi_measured)
        plant.advance(ex.phi(s.t), s.t + period)
    return bag.close()


def _parse_validate(stdout: str):
    before = float(re.search(r'RMS error before fit: ([\d.]+) deg', stdout).group(1))
    after = float(re.search(r'RMS error after fit:\s+([\d.]+) deg', stdout).group(1))
    damping = float(re.search(r'damping_scale\s+\S+\s+([\d.]+)', stdout).group(1))
    offset = float(re.search(r'angle_offset\s+\S+ deg\s+([-\d.]+) deg', stdout).group(1))
    return before, after, damping, offset


def test_validate_model_recovers_damping_and_offset(tmp_path, exe, ros_env):
    bag = _fig4_bag(tmp_path / 'fig4', 12.0)
    res = subprocess.run([str(_installed('wdm_experiments', 'validate_model')), str(bag), '--out', str(tmp_path / 'v')],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    before, after, damping, offset = _parse_validate(res.stdout)
    assert after < before / 3
    assert after < 0.1                          # about the encoder quantization (0.05 deg rms)
    assert damping == pytest.approx(1.5, abs=0.1)
    assert offset == pytest.approx(0.47, abs=0.03)
    assert (tmp_path / 'v' / 'validation.png').stat().st_size > 1000


def test_open_loop_excitation_through_the_lockstep_simulator(tmp_path, exe, ros_env, nodes):
    from wdm_ros.supervisor import Announced
    plant_cfg = tmp_path / 'plant.yaml'
    plant_cfg.write_text('plant_sim:\n  ros__parameters:\n    lockstep: true\n'
                         '    damping_scale: 1.5\n    angle_offset_deg: 0.47\n'
                         '    max_sim_time_s: 60.0\n')
    ex_cfg = tmp_path / 'excitation.yaml'
    ex_cfg.write_text('excitation:\n  ros__parameters:\n    trigger: sample\n'
                      '    duration_s: 10.0\n    offset_deg: 10.0\n')
    bag = tmp_path / 'open_loop'
    # The plant waits for its first command (lockstep); the excitation starts once the recorder has
    # announced on /wdm/ready that it matched the plant's streams, and waits itself until the recorder
    # and the plant both subscribe to its commands (min_subscribers 2).
    rec = nodes.start('record', 'wdm_bags', 'record', ['-o', bag, '--experiment', 'open_loop_excitation'])
    plant = nodes.start('plant', 'wdm_plant_sim', 'plant_sim', ['--ros-args', '--params-file', plant_cfg])
    nodes.wait_ready(rec, Announced({'/wdm/encoder': 1, '/wdm/wing_angle': 1, '/clock': 1}), timeout=60)
    nodes.run('excitation', 'wdm_experiments', 'excitation',
              ['--ros-args', '--params-file', ex_cfg, '-p', 'min_subscribers:=2'], timeout=60)   # ends by itself
    time.sleep(0.5)
    nodes.stop(plant)
    assert nodes.stop(rec) == 0, rec.tail(30)
    reader = bf.BagReader(bag)
    counts = {n: t.message_count for n, t in reader.topics.items()}
    # every command of the 10 s excitation, and every sample it answered, was recorded
    assert counts['/wdm/wing_cmd'] >= int(10.0 * 61.03)
    assert counts['/wdm/encoder'] >= counts['/wdm/wing_cmd']
    res = subprocess.run([str(_installed('wdm_experiments', 'validate_model')), str(bag)], env=ros_env,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    before, after, damping, offset = _parse_validate(res.stdout)
    assert after < before and after < 0.15
    assert damping == pytest.approx(1.5, abs=0.15)
    assert offset == pytest.approx(0.47, abs=0.05)


def test_whatif_runs_the_controller_on_a_recorded_encoder_stream(tmp_path, exe, ros_env,
                                                                 user_readers):
    _installed('wdm_controller', 'adaptive_controller')
    from wdm_bags.decode import typestore_for
    from wdm_bags.synthetic import SyntheticBag
    src = SyntheticBag(tmp_path / 'source', {'wdm.experiment': 'recorded run'})
    n = int(4.0 * 61.03)
    for i in range(n):
        t = i / 61.03
        src.encoder(70.0 + t, math.radians(5.0) * math.sin(2 * math.pi * 0.3 * t), i)
    src = src.close()
    params = tmp_path / 'gains.yaml'
    params.write_text('adaptive_controller:\n  ros__parameters:\n    g1: 0.5\n    kp: 120.0\n')
    out = tmp_path / 'whatif'
    res = subprocess.run([str(exe('whatif')), str(src), '--params-file', str(params), '-o',
                          str(out), '--rate', '2'], env=ros_env, capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    reader = bf.BagReader(out)
    assert reader.topics['/wdm/encoder'].message_count == n
    assert reader.topics['/wdm/controller_state'].message_count == n   # one step per sample
    assert reader.custom_data['whatif.source_bag'] == str(src.resolve())
    assert ('gains.yaml', params.read_bytes()) in reader.attachments
    counts = user_readers(out)                           # the whatif bag, in rosbags
    assert counts['/wdm/encoder'] == counts['/wdm/controller_state'] == n
    store = typestore_for(reader.topics.values())
    stamps_enc, stamps_state, betas = [], [], []
    for item in reader.messages(['/wdm/encoder', '/wdm/controller_state', '/wdm/estimates']):
        m = store.deserialize_cdr(item.data, reader.topics[item.topic].msgtype)
        stamp = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        if item.topic == '/wdm/encoder':
            stamps_enc.append(stamp)
        elif item.topic == '/wdm/controller_state':
            stamps_state.append(stamp)
        else:
            betas.append(np.array(m.beta))
    assert sorted(stamps_state) == sorted(stamps_enc)   # steps at the recorded stamps
    assert np.max(np.abs(betas[-1])) > 0                 # the new gains adapted
