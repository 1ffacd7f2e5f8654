"""Plant realism for testing (wdm_core.plant.Realism): off by default, deterministic under a seed,
with the RMS, bandwidth and jitter it is configured for."""
import math

import numpy as np
import pytest
from wdm_experiments.catalog import experiment_files  # the experiments' params files (test input)

from wdm_core import batch
from wdm_core.encoder import count_size
from wdm_core.errors import ConfigError
from wdm_core.model import PlantModel
from wdm_core.params import load_plant_params, load_test_model
from wdm_core.plant import Plant, Realism
from wdm_core.servo import servo_params
from wdm_core.sim_config import REALISM_DEFAULTS


def _plant(**realism):
    model = PlantModel(load_plant_params('experiment'), load_test_model('delta_wing'))
    return Plant(model, servo_params(), theta0=math.radians(15.0), realism=Realism(**realism))


def _run(plant, steps=2000, period=1 / 61.03):
    out = []
    for k in range(steps):
        plant.advance(plant.last_command, (k + 1) * period)
        s = plant.sample()
        out.append((s.counts, s.theta_true, plant.turbulence))
    return np.array(out)


def test_defaults_are_off_and_leave_the_trajectory_bit_for_bit():
    assert REALISM_DEFAULTS['turbulence_rms'] == 0.0 and REALISM_DEFAULTS['encoder_jitter_counts'] == 0.0
    a = _run(_plant(), 300)
    b = _run(_plant(seed=7), 300)   # a seed alone changes nothing
    assert np.array_equal(a, b)
    assert np.all(a[:, 2] == 0.0)


def test_same_seed_same_run_other_seed_other_run():
    a = _run(_plant(turbulence_rms=0.05, encoder_jitter_counts=0.5, seed=3), 500)
    b = _run(_plant(turbulence_rms=0.05, encoder_jitter_counts=0.5, seed=3), 500)
    c = _run(_plant(turbulence_rms=0.05, encoder_jitter_counts=0.5, seed=4), 500)
    assert np.array_equal(a, b)
    assert not np.array_equal(a[:, 1], c[:, 1])


def test_turbulence_has_its_rms_and_correlation_time():
    p = _plant(turbulence_rms=0.05, turbulence_bandwidth_hz=2.0, seed=1)
    d = _run(p, 61 * 100)[:, 2]
    assert np.std(d) == pytest.approx(0.05, rel=0.15)
    # samples T apart of an OU process correlate by exp(-2 pi f_b T)
    lag1 = np.corrcoef(d[:-1], d[1:])[0, 1]
    assert lag1 == pytest.approx(math.exp(-2 * math.pi * 2.0 / 61.03), abs=0.03)


def test_encoder_jitter_has_its_standard_deviation_and_a_resent_sample_is_the_same():
    p = _plant(encoder_jitter_counts=2.0, seed=5)
    cs = count_size(2048)
    diffs = []
    for k in range(3000):
        s1 = p.sample()
        assert p.sample().counts == s1.counts       # the same sample time: the same jitter
        diffs.append(s1.counts - s1.theta_true / cs)
        p.advance(p.last_command, (k + 1) / 61.03)
    # quantization adds 1/12 count^2 of variance
    assert np.std(diffs) == pytest.approx(math.sqrt(4.0 + 1 / 12), rel=0.1)


@pytest.mark.parametrize('key,bad', [('turbulence_rms', -0.1), ('turbulence_rms', math.nan),
                                     ('turbulence_bandwidth_hz', 0.0), ('encoder_jitter_counts', math.inf),
                                     ('noise_seed', -1), ('noise_seed', 1.5)])
def test_bad_realism_parameters_are_refused_with_their_name(key, bad):
    files = experiment_files('delta_adaptive')
    values = batch.merged_params(files, 'plant_sim', {key: bad})
    from wdm_core.sim_config import plant_sim_config
    with pytest.raises(ConfigError) as err:
        plant_sim_config(values)
    assert err.value.param == key


def test_batch_reports_rms_against_the_true_angle_with_jitter():
    files = experiment_files('delta_adaptive')
    res = batch.run(batch.merged_params(files, 'plant_sim', {'encoder_jitter_counts': 1.0, 'noise_seed': 2}),
                    batch.merged_params(files, 'adaptive_controller'), cycles=1, keep_rows=False)
    c = res.cycles[0]
    assert math.isfinite(c.rms_true_deg) and c.rms_true_deg != c.rms_deg
    assert 'steady_rms_true_deg' in batch.summary_dict(res)
