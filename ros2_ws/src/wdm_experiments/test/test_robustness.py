"""The robustness matrix: its kernel is the batch runner's loop (checked per law), its metrics, and a short
matrix in CI asserting no divergence.  The full matrix is scripts/robustness.sh (not a test)."""
import math

import numpy as np
import pytest
from wdm_experiments import robustness
from wdm_experiments.catalog import experiment_files

from wdm_core import batch, vecsim


def _case(exp, **ctl):
    files = experiment_files(exp)
    pv = batch.merged_params(files, 'plant_sim')
    cv = batch.merged_params(files, 'adaptive_controller', ctl)
    return pv, cv


@pytest.mark.parametrize('exp,ctl', [
    ('delta_adaptive', {}),                                        # the paper's law
    ('f18_adaptive', {}),                                          # with the inertia law
    ('delta_high_rate', {'adaptation_law': 'prediction_error'}),
    ('delta_adaptive', {'adaptation_law': 'prediction_error', 'servo_compensation': True}),
])
def test_kernel_agrees_with_the_batch_runner(exp, ctl):
    pv, cv = _case(exp, **ctl)
    ref = batch.run(pv, cv, cycles=1, keep_rows=True)
    res = vecsim.simulate([vecsim.case_from_values('x', pv, cv)], 1, keep_traces=True)
    n = len(ref.rows)
    theta = np.array([r['theta'] for r in ref.rows])
    phi = np.array([r['phi'] for r in ref.rows])
    assert res.steps == n
    assert np.max(np.abs(theta - res.theta[:n, 0])) <= 1e-9
    assert np.max(np.abs(phi - res.phi[:n, 0])) <= 1e-9
    assert res.rms_deg[0, 0] == pytest.approx(ref.cycles[0].rms_deg, abs=1e-9)
    assert np.allclose(res.beta[0, 0], ref.cycles[0].beta, atol=1e-9)
    assert res.inertia_ratio[0, 0] == pytest.approx(ref.cycles[0].inertia_ratio, abs=1e-12)


def test_matrix_metrics_are_the_batch_runners():
    """The matrix's per-cycle RMS/max (the kernel's sums) and steady RMS / time to steady (wdm_core.metrics on
    the kernel's per-step error) equal the batch runner's for the same case."""
    pv, cv = _case('delta_adaptive')
    ref = batch.run(pv, cv, cycles=3, keep_rows=False)
    res = vecsim.simulate([vecsim.case_from_values('x', pv, cv)], 3)
    assert np.allclose(res.rms_deg[0], [c.rms_deg for c in ref.cycles], atol=1e-9, rtol=0)
    assert np.allclose(res.max_deg[0], [c.max_deg for c in ref.cycles], atol=1e-9, rtol=0)
    steady, t_ss = ref.steady_state()
    m = robustness.case_metrics(res, 0)
    assert m['steady_rms_deg'] == pytest.approx(steady, abs=1e-9)
    assert m['time_to_steady_s'] == pytest.approx(t_ss, abs=1e-9)


def test_divergence_is_detected():
    """A case that goes over (the paper's gradient law with a 30x too large gain) is flagged."""
    built = robustness.build_cases(['paper'], ['nominal'], ['baseline'], ['gradient'], {'g1': 3.0})
    res = robustness.run_cases([c for _, c in built], cycles=2, processes=1)
    m = robustness.case_metrics(res, 0)
    assert m['diverged'], m


def test_short_matrix_has_no_divergence_with_the_prediction_error_law():
    """CI: both model sets, nominal and turbulence + jitter, all four maneuvers, 4 cycles, on 2 processes
    (without numba, where the kernel runs as plain Python at about the batch runner's speed: 2 maneuvers, 2 cycles)."""
    from wdm_core.vec_kernel import HAVE_NUMBA
    maneuvers = list(robustness.MANEUVERS) if HAVE_NUMBA else ['large_high_rate', 'f18']
    built = robustness.build_cases(['paper', 'second'], ['nominal', 'turbulence_jitter'], maneuvers,
                                   ['prediction_error'])
    res = robustness.run_cases([c for _, c in built], cycles=4 if HAVE_NUMBA else 2, processes=2)
    metrics = [robustness.case_metrics(res, i) for i in range(len(built))]
    bad = [(k.name, m['why']) for (k, _), m in zip(built, metrics) if m['diverged']]
    assert not bad, bad
    for (k, _), m in zip(built, metrics):
        assert m['steady_rms_deg'] < 0.8, (k.name, m['cycles_rms_deg'])
        assert 0.5 <= m['final_inertia_ratio'] <= 2.0


def test_matrix_writes_table_json_and_heat_map(tmp_path):
    import argparse
    ap = argparse.ArgumentParser()
    ap.add_argument('--cycles', type=float)
    ap.add_argument('--out')
    robustness.add_arguments(ap)
    args = ap.parse_args(['--cycles', '1', '--out', str(tmp_path), '--model-set', 'paper', '--variants', 'nominal',
                          '--maneuvers', 'baseline,f18', '--processes', '1'])
    assert robustness.main_matrix(args, {}) == 0
    for name in ('robustness.md', 'robustness.json', 'robustness.png'):
        assert (tmp_path / name).stat().st_size > 100
    assert (tmp_path / 'robustness.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_corner_scaling_scales_the_five_quantities():
    from wdm_core.model import PlantModel
    from wdm_core.params import load_plant_params, load_test_model
    m = PlantModel(load_plant_params('experiment'), load_test_model('delta_wing'))
    s = robustness.scaled_model(m, (1.3, 0.7, 0.7, 1.3, 0.7))
    assert s.p.inertia == pytest.approx(1.3 * m.p.inertia) and s.test_model.added_inertia == pytest.approx(1.3 * 0.0015)
    assert s.test_model.area == pytest.approx(0.7 * m.test_model.area)
    assert s.p.lift_slope == pytest.approx(0.7 * m.p.lift_slope) and s.p.c == pytest.approx(1.3 * m.p.c)
    assert s.p.damping_scale == pytest.approx(0.7 * m.p.damping_scale)
    assert math.isfinite(s.p.q_inf)


def test_second_model_set_is_what_docs_say():
    from wdm_core.model import model_gravity_moment, model_moment, natural_frequency_damping
    from wdm_core.params import load_plant_params, load_test_model
    p = load_plant_params('experiment')
    none, db, fb = load_test_model('none'), load_test_model('delta_wing_b'), load_test_model('f18_b')
    assert db.x_cp > 0.0 and load_test_model('delta_wing').x_cp < 0.0
    for deg in (0.0, 15.0, 30.0, 38.0):
        th = math.radians(deg)
        assert model_moment(th, 0.0, p, db) > 0.3        # nose-up, destabilizing
        for tm in (db, fb):
            wn, zeta = natural_frequency_damping(th, p, tm)   # raises when statically unstable
            assert wn > 5.0 and zeta > 0.0
    wn_none, _ = natural_frequency_damping(math.radians(15.0), p, none)
    wn_b, _ = natural_frequency_damping(math.radians(15.0), p, db)
    stiff = (wn_b ** 2 * (p.inertia + db.added_inertia)) / (wn_none ** 2 * p.inertia)
    assert stiff == pytest.approx(0.89, abs=0.02)            # 11 % less static stiffness at 15 deg
    assert model_gravity_moment(0.0, p, fb) == pytest.approx(0.9 * 9.81 * 0.03)   # c.g. behind: nose-up
    assert model_gravity_moment(0.0, p, load_test_model('f18')) < 0.0
