"""The basis as data (wdm_core/basis.py): the table, the parameters that follow its length, the renamed
beta0, estimates files that name their basis."""
import math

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
