"""The controller's schema (wdm_core.control.SCHEMA): one SPR check, live settings in the core, defaults."""
import math

import pytest

from wdm_core.control import PARAM_DEFAULTS, SCHEMA, ControllerConfig, controller_spr, settings_from_params
from wdm_core.controller_loop import ControllerLoop
from wdm_core.errors import ConfigError
from wdm_core.trajectory import Trajectory

T = 1.0 / 61.03


def test_settings_are_the_generated_dataclass_with_the_declared_defaults():
    s = settings_from_params({})
    assert isinstance(s, ControllerConfig) and s == ControllerConfig()
    assert s.deadband == math.radians(1.4) and s.phi_min == math.radians(-45.0) and s.period == 1.0 / 61.03
    assert PARAM_DEFAULTS == {p.name: p.default for p in SCHEMA.params}
    assert set(SCHEMA.live) == {'adapt', 'kp', 'kd', 'ke', 'g1', 'g2', 'deadband_deg', 'trajectory'}
    with pytest.raises(ConfigError, match="closest declared parameter is 'deadband_deg'"):
        settings_from_params({'deadband': 1.0})


def test_literal_spr_check_uses_the_known_terms_inertia():
    # pd_form literal, j_nom 0 = Table 2's J = 0.109 kg m^2: error dynamics 0.109 s^2 + kd s + kp, so kd = 1 N m s/rad
    # is kd/J = 9.17 1/s >= ke = 8 1/s: valid.  (The old validate divided by 1.0 and refused it: 1 < 8.)
    s = settings_from_params({'pd_form': 'literal', 'kp': 20.0, 'kd': 1.0, 'ke': 8.0})
    report = controller_spr(s)
    assert report.accepted and report.kd == pytest.approx(1.0 / 0.109)
    with pytest.raises(ConfigError, match='SPR condition violated'):       # kd/J = 7.3 < 8
        settings_from_params({'pd_form': 'literal', 'kp': 20.0, 'kd': 0.8, 'ke': 8.0})
    assert controller_spr(settings_from_params({'pd_form': 'literal', 'kp': 20.0, 'kd': 1.0, 'ke': 8.0,
                                                'j_nom': 0.125})).kd == pytest.approx(8.0)
    with pytest.raises(ConfigError, match='SPR condition violated'):       # the inertia_scaled form: kd < ke
        settings_from_params({'kd': 6.0})


def test_live_update_validates_the_whole_configuration():
    s = settings_from_params({})
    new = SCHEMA.update(s, {'kd': 6.0, 'ke': 5.0, 'g1': 0.0, 'deadband_deg': 2.0, 'trajectory': 'high_rate'})
    assert (new.kd, new.ke, new.g1, new.deadband, new.trajectory) == (6.0, 5.0, 0.0, math.radians(2.0), 'high_rate')
    with pytest.raises(ConfigError, match='SPR'):
        SCHEMA.update(s, {'ke': 9.0})
    with pytest.raises(ConfigError, match='read-only: restart the node to change rate_hz'):
        SCHEMA.update(s, {'rate_hz': 100.0})
    with pytest.raises(ConfigError, match="one of 'baseline'"):
        SCHEMA.update(s, {'trajectory': 'loop'})


def _steps(loop, k0, n):
    return [loop.step(int(round(k * T * 1e9)), math.radians(10.0), 0.0, True) for k in range(k0, k0 + n)]


def test_gains_apply_at_the_next_step_and_the_preset_at_the_next_maneuver():
    loop = ControllerLoop(settings_from_params({'trigger': 'sample'}), 0.0)
    out = _steps(loop, 0, 5)[-1]
    assert out.state['e1'] == pytest.approx(out.state['e_dot'] + 8.0 * out.state['e'], abs=1e-12)
    loop.reconfigure(SCHEMA.update(loop.settings, {'kd': 6.0, 'ke': 4.0, 'g1': 0.0, 'trajectory': 'high_rate'}))
    a, b = _steps(loop, 5, 2)
    assert a.state['e1'] == pytest.approx(a.state['e_dot'] + 4.0 * a.state['e'], abs=1e-12)
    assert a.estimates['beta'] == b.estimates['beta']                       # g1 = 0: no update
    baseline, high_rate = Trajectory.preset('baseline'), Trajectory.preset('high_rate')
    out = loop.step(int(10.0 * 1e9), math.radians(10.0), 0.0, True)         # maneuver 0 runs on
    assert out.state['theta_d'] == pytest.approx(baseline.evaluate(10.0)[0], abs=1e-9)
    out = loop.step(int(20.5 * 1e9), math.radians(10.0), 0.0, True)         # maneuver 1: the new preset
    assert out.state['maneuver_cycle'] == 1
    assert out.state['theta_d'] == pytest.approx(high_rate.evaluate(20.5)[0], abs=1e-9)
    assert abs(high_rate.evaluate(20.5)[0] - baseline.evaluate(20.5)[0]) > 1e-3
    loop.reconfigure(SCHEMA.update(loop.settings, {'adapt': False}))
    assert not _steps(loop, 1300, 1)[0].estimates['adapting']


def test_adapt_switch_respects_the_resume_ramp():
    """adapt set during a hold is the operator's wish: it applies when the protocol lets adaptation run."""
    loop = ControllerLoop(settings_from_params({'trigger': 'sample', 'adapt': False}), 0.0)
    _steps(loop, 0, 3)
    loop.hold(int(3 * T * 1e9), 0.0, 4, 'test')                             # HOLD_REJECTED
    loop.reconfigure(SCHEMA.update(loop.settings, {'adapt': True}))
    out = _steps(loop, 4, 1)[0]
    assert not out.estimates['adapting']       # recovering / ramping: adaptation frozen
    assert loop.safety.user_adapting


def test_a_hold_step_carries_the_maneuver_cycle_it_falls_in():
    """A safe-hold state names the maneuver cycle of its time (the summary counts it there), 0 before the start."""
    from wdm_core.input_guard import HOLD_STALE
    loop = ControllerLoop(settings_from_params({'trigger': 'sample'}), 0.0)
    assert loop.hold(0, math.inf, HOLD_STALE).state['maneuver_cycle'] == 0      # before the first step
    _steps(loop, 0, 3)
    period = loop.controller.trajectory.params.period
    out = loop.hold(int(round((1.5 * period) * 1e9)), math.inf, HOLD_STALE)
    assert math.isnan(out.state['e']) and out.state['maneuver_cycle'] == 1
