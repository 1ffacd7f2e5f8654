"""wdm_core.schema: one declaration per parameter -> defaults, SI conversion, validation, dataclass, table."""
import dataclasses
import math
import re

import pytest

from wdm_core.errors import ConfigError
from wdm_core.schema import EDGE_UNITS, Param, Schema, check_value, read_only_reason


def _travel(cfg):
    if not cfg.phi_min < cfg.phi_max:
        raise ConfigError('phi_max_deg', 'must exceed phi_min_deg')


SCHEMA = Schema('demo_node', [
    Param('mode', 'a', 'mode', choices=('a', 'b')),
    Param('rate_hz', 61.03, 'rate', unit='Hz', min=1.0, max=1000.0),
    Param('phi_min_deg', -45.0, 'lower travel', unit='deg', min=-90.0, max=90.0),
    Param('phi_max_deg', 45.0, 'upper travel', unit='deg', min=-90.0, max=90.0, live=True),
    Param('slew_deg_s', 400.0, 'slew limit', unit='deg/s', min=1.0),
    Param('amplitudes_deg', [4.0, 3.0], 'amplitudes', unit='deg', min=0.0, length=2, live=True),
    Param('counts', 2048, 'counts', min=1),
    Param('flag', False, 'a flag', live=True),
    Param('scale', None, 'unset = the data file', kind='float', min=0.0),
], checks=(_travel,))


def test_settings_dataclass_is_generated_frozen_with_si_defaults():
    cls = SCHEMA.settings_type
    assert cls.__name__ == 'DemoNodeSettings' and dataclasses.is_dataclass(cls)
    s = cls()
    assert s.phi_min == math.radians(-45.0) and s.slew == math.radians(400.0)
    assert s.amplitudes == (math.radians(4.0), math.radians(3.0))
    assert s.rate_hz == 61.03 and s.counts == 2048 and s.scale is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.rate_hz = 1.0
    assert SCHEMA.build({}) == s


def test_one_conversion_rule_deg_and_deg_s_to_rad():
    assert [e[0] for e in EDGE_UNITS] == ['_deg_s', '_deg']
    s = SCHEMA.build({'phi_max_deg': 30.0, 'slew_deg_s': 90.0})
    assert s.phi_max == math.radians(30.0) and s.slew == math.pi / 2
    assert SCHEMA.values_of(s)['phi_max_deg'] == pytest.approx(30.0)
    with pytest.raises(ValueError, match='unit'):
        Param('angle_deg', 1.0, 'x', unit='rad')          # a _deg name is in deg
    with pytest.raises(ValueError, match='_deg'):
        Param('angle', 1.0, 'x', unit='deg')              # degrees only with a _deg name


@pytest.mark.parametrize('values, name, text', [
    ({'mode': 'c'}, 'mode', "one of 'a', 'b'"),
    ({'rate_hz': 0.5}, 'rate_hz', 'within [1, 1000] Hz'),
    ({'rate_hz': math.nan}, 'rate_hz', 'finite'),
    ({'rate_hz': math.inf}, 'rate_hz', 'finite'),
    ({'rate_hz': True}, 'rate_hz', 'a number'),
    ({'rate_hz': '61'}, 'rate_hz', 'a number'),
    ({'counts': 2.5}, 'counts', 'integer'),
    ({'flag': 1}, 'flag', 'true or false'),
    ({'phi_min_deg': 91.0}, 'phi_min_deg', 'within [-90, 90] deg, got 91 deg'),
    ({'phi_min_deg': 10.0, 'phi_max_deg': 5.0}, 'phi_max_deg', 'exceed'),      # cross-field check
    ({'amplitudes_deg': [1.0]}, 'amplitudes_deg', '2 values'),
    ({'amplitudes_deg': [1.0, -1.0]}, 'amplitudes_deg', 'within [0, inf]'),
    ({'amplitudes_deg': 'x'}, 'amplitudes_deg', 'list'),
    ({'scale': -1.0}, 'scale', 'within'),
    ({'rate_hx': 10.0}, 'rate_hx', "closest declared parameter is 'rate_hz'"),
])
def test_validation_names_the_parameter(values, name, text):
    with pytest.raises(ConfigError, match=re.escape(text)) as err:
        SCHEMA.build(values)
    assert err.value.param == name


def test_unset_parameter_stays_none_until_set():
    assert SCHEMA.build({}).scale is None
    assert SCHEMA.build({'scale': None}).scale is None
    assert SCHEMA.build({'scale': 1.5}).scale == 1.5
    with pytest.raises(ConfigError, match='must be set'):
        check_value(SCHEMA.by_name['rate_hz'], None)


def test_validate_checks_a_hand_built_instance_in_si():
    cls = SCHEMA.settings_type
    cls(phi_max=math.radians(90.0)).validate()
    with pytest.raises(ConfigError, match='phi_max_deg'):
        cls(phi_max=math.radians(90.5)).validate()     # the range in SI: 90.5 deg > 90 deg
    with pytest.raises(ConfigError, match='phi_max_deg'):
        cls(phi_max=-1.0).validate()                   # cross-field check


def test_update_accepts_live_refuses_read_only_and_invalid_unchanged():
    s = SCHEMA.build({})
    new = SCHEMA.update(s, {'phi_max_deg': 30.0, 'flag': True})
    assert new.phi_max == math.radians(30.0) and new.flag and s.phi_max == math.radians(45.0)
    with pytest.raises(ConfigError, match='read-only: restart the node to change rate_hz'):  # nothing applied
        SCHEMA.update(s, {'rate_hz': 100.0, 'flag': True})
    with pytest.raises(ConfigError, match='exceed'):
        SCHEMA.update(s, {'phi_max_deg': -50.0})        # the cross-field check runs on a live change
    assert SCHEMA.live == ('phi_max_deg', 'amplitudes_deg', 'flag')
    assert read_only_reason('x') == 'read-only: restart the node to change x'


def test_declaration_errors():
    with pytest.raises(ValueError, match='declared twice'):
        Schema('n', [Param('a', 1.0, 'x'), Param('a', 2.0, 'y')])
    with pytest.raises(ValueError, match='twice'):
        Schema('n', [Param('a_deg', 1.0, 'x', unit='deg'), Param('a', 2.0, 'y')])   # same field 'a'
    with pytest.raises(ConfigError, match='within'):
        Param('a', 5.0, 'x', max=1.0)                   # a default outside its own range
    with pytest.raises(ValueError, match='choices'):
        Param('a', 1.0, 'x', choices=('1',))


def test_markdown_table_lists_every_parameter_with_unit_range_live():
    table = SCHEMA.markdown().splitlines()
    assert table[0] == '| parameter | default | unit | range / choices | live | description |'
    assert len(table) == 2 + len(SCHEMA.params)
    assert '| `phi_max_deg` | `45.0` | deg | [-90, 90] | live | upper travel |' in table
    assert '| `mode` | `\'a\'` |  | `a`, `b` |  | mode |' in table
    assert '| `scale` | unset (float) |  | [0, ] |  | unset = the data file |' in table
