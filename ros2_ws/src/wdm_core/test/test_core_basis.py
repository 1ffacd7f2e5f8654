"""The basis as data (wdm_core/basis.py): the table, the parameters that follow its length, the renamed
beta0, estimates files that name their basis."""
import math
from pathlib import Path

import pytest

from wdm_core import adaptation, basis
from wdm_core.control import RENAMED_PARAMS, load_estimates_yaml, save_estimates_yaml, settings_from_params
from wdm_core.errors import ConfigError


def test_table_rows_are_complete_and_finite():
    for name, row in basis.BASIS_FUNCTIONS.items():
        assert row.name == name and name == name.lower() and ' ' not in name
        assert row.unit and row.description and row.pe_bound > 0.0
        for theta, theta_dot in ((0.0, 0.0), (0.4, -2.0), (-1.2, 3.0)):
            assert math.isfinite(row.function(theta, theta_dot, math.radians(30.0), 18.5))
    assert basis.labels(basis.PAPER_BASIS) == ('beta_gravity', 'beta_stiffness', 'beta_damping', 'beta_stiffness_nl')


def test_per_basis_parameters_follow_the_chosen_basis():
    three = ['gravity', 'damping', 'stiffness']
    cfg = settings_from_params({'basis': three}).config
    assert cfg.basis == tuple(three)
    assert cfg.beta_initial == (0.0, 0.0, 0.0) and cfg.gain_weights == (1.0, 1.0, 1.0)
    bounds = tuple(basis.BASIS_FUNCTIONS[n].pe_bound for n in three)
    assert cfg.pe.beta_max == bounds and cfg.pe.beta_min == tuple(-b for b in bounds)
    # the default: the paper's four, the prediction-error box of the table
    cfg = settings_from_params({}).config
    assert cfg.basis == basis.PAPER_BASIS and len(cfg.beta_initial) == 4
    assert cfg.pe == adaptation.settings_from_params({}, cfg.period)
    # a set value is kept, and must have one entry per function
    set_value = settings_from_params({'basis': three, 'beta_initial': [1.0, 2.0, 3.0]}).config.beta_initial
    assert set_value == (1.0, 2.0, 3.0)
    with pytest.raises(ConfigError) as info:
        settings_from_params({'basis': three, 'beta_initial': [0.0] * 4})
    assert info.value.param == 'beta_initial'
    assert '3 (one per basis function: gravity, damping, stiffness)' in str(info.value)


def test_old_name_beta0_is_refused_naming_the_new_one():
    with pytest.raises(ConfigError) as info:
        settings_from_params({'beta0': [0.0, 0.0, 0.0, 0.0]})
    assert info.value.param == 'beta0' and "renamed 'beta_initial'" in str(info.value)
    assert 'beta0' in RENAMED_PARAMS


def test_estimates_file_names_its_basis_and_old_files_are_the_papers_four(tmp_path):
    ctl = settings_from_params({}).make_controller()
    ctl.beta = [0.1, 0.2, 0.3, 0.4]
    path = tmp_path / 'est.yaml'
    save_estimates_yaml(str(path), ctl.estimates())
    assert load_estimates_yaml(str(path))['basis'] == list(basis.PAPER_BASIS)
    warm = settings_from_params({'estimates_file': str(path)}).make_controller()
    assert warm.beta == [0.1, 0.2, 0.3, 0.4]
    # a file written before the basis had names: four values are the paper's four
    old = tmp_path / 'old.yaml'
    old.write_text('beta: [0.5, 0.6, 0.7, 0.8]\ninertia_ratio: 1.1\n')
    assert settings_from_params({'estimates_file': str(old)}).make_controller().beta == [0.5, 0.6, 0.7, 0.8]
    # estimates for another basis refuse start-up (as out-of-range ones do), never applied to other functions
    other = ['gravity', 'damping', 'stiffness', 'stiffness_nl']
    with pytest.raises(ConfigError) as info:
        settings_from_params({'estimates_file': str(path), 'basis': other,
                              'estimates_file_required': False}).make_controller()
    assert info.value.param == 'estimates_file' and 'holds estimates for the basis' in str(info.value)


# ----------------------------------------------------------------------------- a fifth basis function
FIVE = [*basis.PAPER_BASIS, 'damping_nl']
SRC = Path(__file__).resolve().parents[2]


def _experiment(name, **ctl):
    from wdm_core.batch import merged_params
    files = [str(SRC / 'wdm_plant_sim/config/plant_sim.yaml'),
             str(SRC / 'wdm_controller/config/adaptive_controller.yaml'),
             str(SRC / 'wdm_experiments/config' / f'{name}.yaml')]
    return merged_params(files, 'plant_sim'), merged_params(files, 'adaptive_controller', ctl)


def test_a_fifth_basis_function_enters_the_law_by_its_weight():
    from wdm_core.control import control_law
    from wdm_core.params import load_plant_params
    known = load_plant_params('table2')
    args = (0.3, 0.8, 0.32, 0.4, 1.0)
    xi4, _, f4 = control_law(*args, [0.1, 0.2, 0.3, 0.4], 0.12, 180.0, 8.0, known)
    xi5, _, f5 = control_law(*args, [0.1, 0.2, 0.3, 0.4, 50.0], 0.12, 180.0, 8.0, known,
                             fns=basis.functions(FIVE))
    r = 0.8 / known.u_inf
    assert f5[:4] == f4 and f5[4] == pytest.approx(-r * abs(r) * math.cos(0.3), rel=1e-12)
    assert xi4 - xi5 == pytest.approx(50.0 * f5[4], rel=1e-12)


@pytest.mark.parametrize('law', ['gradient', 'prediction_error'])
def test_five_functions_batch_runner_and_kernel_agree(law, monkeypatch):
    """With basis: [the paper's four, damping_nl] the batch runner (the lockstep loop) and the robustness kernel
    agree step for step, and the fifth estimate moves (it is adapted like the others).  The kernel runs as the
    plain Python it is without numba (numba compiles it anew for five functions: ~30-100 s on this machine);
    WDM_SLOW_TESTS=1 runs the compiled kernel."""
    import os

    from wdm_core import batch, vec_kernel, vecsim
    if not os.environ.get('WDM_SLOW_TESTS') and vec_kernel.HAVE_NUMBA:
        monkeypatch.setattr(vec_kernel, 'HAVE_NUMBA', False)      # compiled_basis: the plain functions
        monkeypatch.setattr(vec_kernel, '_run_cases', vec_kernel._run_cases.py_func)
        monkeypatch.setattr(vec_kernel, 'run_case', vec_kernel.run_case.py_func)
    pv, cv = _experiment('delta_high_rate', basis=FIVE, adaptation_law=law)
    ref = batch.run(pv, cv, cycles=0.3, keep_rows=True)
    assert ref.basis == tuple(FIVE) and len(ref.cycles[0].beta) == 5 and ref.cycles[0].beta[4] != 0.0
    assert 'beta_damping_nl' in ref.rows[-1]
    res = vecsim.simulate([vecsim.case_from_values('five', pv, cv)], 0.3, keep_traces=True)
    n = len(ref.rows)
    assert res.steps == n and res.basis == tuple(FIVE)
    assert max(abs(r['theta'] - res.theta[k, 0]) for k, r in enumerate(ref.rows)) <= 1e-9
    assert max(abs(r['phi'] - res.phi[k, 0]) for k, r in enumerate(ref.rows)) <= 1e-9
    assert res.beta.shape[2] == 5 and max(abs(a - b) for a, b in zip(res.beta[0, 0], ref.cycles[0].beta)) <= 1e-9
