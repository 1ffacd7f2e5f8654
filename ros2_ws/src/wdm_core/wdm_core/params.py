"""Plant and test-model parameter sets (frozen dataclasses) and their YAML loaders.

SI units inside: angles in rad, lengths in m, masses in kg, inertias in kg*m^2,
pressures in Pa, speeds in m/s.  In the YAML files a key ending in ``_deg`` is
given in degrees and converted once, here, to the field without the suffix
(``psi_deg: 30`` -> ``psi = 0.5236``).

Files live in ``wdm_core/data/`` (installed as package data).  A name without a
path separator or ``.yaml`` suffix (``'table1'``) is looked up there; anything
else is a file path.  A file may start from another one with ``base: <name or
path>`` and override some keys (see ``validation_fig4.yaml``).

Air speed rule (used by files, overrides and the plant node): when ``u_inf`` is
changed but ``q_inf`` is not given, ``q_inf`` is recomputed with the air density
of the base set, rho = 2 q_inf / u_inf^2 (Table 1: rho = 1.192 kg/m^3), so that
``load_plant_params('table1', u_inf=18.4)`` gives q_inf = 201.8 Pa.
"""

from __future__ import annotations

import math
import os
from dataclasses import MISSING, dataclass, fields, replace
from pathlib import Path
from typing import Any, Mapping, TypeVar

import yaml

from wdm_core.errors import ConfigError

DATA_DIR = Path(__file__).resolve().parent / 'data'

# Keys a data file may carry that are not dataclass fields (documentation only).
_META_KEYS = ('base', 'description', 'design', 'source')

PLANT_SETS = ('table1', 'table2', 'validation_fig4', 'experiment')
TEST_MODELS = ('none', 'delta_wing', 'f18', 'delta_wing_b', 'f18_b')


@dataclass(frozen=True)
class PlantParams:
    """Parameters of the manipulator of Eq. (2) (no test model).

    Fields (SI): psi (rad, arm attachment angle), gamma (rad, c.g. angle),
    c (m, c.g. distance from the pitch axle), mass (kg, the paper's W given as a
    mass; weight = mass * gravity), inertia (kg*m^2, manipulator alone, J),
    arm_length (m, l), wing_area (m^2, S, both control wings), q_inf (Pa),
    u_inf (m/s), lift_slope (1/rad: dL/dalpha = lift_slope * q_inf * S),
    drag_coeffs (d2 (1/rad^2), d1 (1/rad), d0 (-)): C_D = d2*a^2 + d1*a + d0,
    damping_scale (-, multiplies the induced angle alpha_i; the paper's 50 %
    damping increase is 1.5), angle_offset (rad, added to the *measured* pitch
    angle, i.e. the encoder's zero error; the paper's 0.47 deg),
    stall_enabled (bool), stall_angle (rad, centre of the lift break),
    stall_width (rad, half width of the smooth blend into post-stall lift),
    post_stall_lift (-, post-stall lift C_L = post_stall_lift*sin(2*alpha), a
    flat plate; see ``model.lift_coefficient``), arm_normal_cda (m^2, C_n * A of the arm and
    servo for the arm normal force N_arm; 0 = off, as in Table 1),
    gravity (m/s^2).
    """

    psi: float
    gamma: float
    c: float
    mass: float
    inertia: float
    arm_length: float
    wing_area: float
    q_inf: float
    u_inf: float
    lift_slope: float
    drag_coeffs: tuple[float, float, float]
    damping_scale: float = 1.0
    angle_offset: float = 0.0
    stall_enabled: bool = False
    stall_angle: float = math.radians(11.0)
    stall_width: float = math.radians(1.5)
    post_stall_lift: float = 1.0
    arm_normal_cda: float = 0.0
    gravity: float = 9.81

    @property
    def air_density(self) -> float:
        """Air density implied by q_inf and u_inf, rho = 2 q / U^2 (kg/m^3)."""
        return 2.0 * self.q_inf / (self.u_inf * self.u_inf)

    def validate(self) -> PlantParams:
        """Check every field; raise ConfigError naming the first bad one. Returns self."""
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == 'stall_enabled':
                if not isinstance(value, bool):
                    raise ConfigError(f.name, f'must be true or false, got {value!r}')
                continue
            if f.name == 'drag_coeffs':
                if len(value) != 3:
                    raise ConfigError(f.name, 'must be three numbers [d2, d1, d0] '
                                      '(C_D = d2*a^2 + d1*a + d0)')
                for v in value:
                    _finite(f.name, v)
                continue
            _finite(f.name, value)
        positive = {'inertia': 'kg*m^2', 'arm_length': 'm', 'wing_area': 'm^2',
                    'u_inf': 'm/s', 'stall_width': 'rad'}
        for name, unit in positive.items():
            if getattr(self, name) <= 0.0:
                raise ConfigError(name, f'must be > 0 ({unit}), got {getattr(self, name)!r}')
        non_negative = {'mass': 'kg', 'c': 'm', 'q_inf': 'Pa', 'lift_slope': '1/rad',
                        'damping_scale': '-', 'arm_normal_cda': 'm^2', 'gravity': 'm/s^2',
                        'post_stall_lift': '-'}
        for name, unit in non_negative.items():
            if getattr(self, name) < 0.0:
                raise ConfigError(name, f'must be >= 0 ({unit}), got {getattr(self, name)!r}')
        for name in ('psi', 'gamma'):
            if abs(getattr(self, name)) > 2.0 * math.pi:
                raise ConfigError(name, 'must be within +-360 deg')
        if abs(self.angle_offset) >= math.radians(10.0):
            raise ConfigError('angle_offset', 'must be within +-10 deg (an encoder zero error)')
        if not 0.0 < self.stall_angle < math.radians(45.0):
            raise ConfigError('stall_angle', 'must be in (0, 45) deg')
        if self.stall_width >= self.stall_angle:
            raise ConfigError('stall_width', 'must be smaller than stall_angle')
        return self

    def with_airspeed(self, u_inf: float, q_inf: float | None = None) -> PlantParams:
        """Copy with a new tunnel speed u_inf (m/s); q_inf (Pa) from this set's air density unless given."""
        _finite('u_inf', u_inf)
        if u_inf <= 0.0:
            raise ConfigError('u_inf', f'must be > 0 (m/s), got {u_inf!r}')
        if q_inf is None:
            q_inf = 0.5 * self.air_density * u_inf * u_inf
        return replace(self, u_inf=float(u_inf), q_inf=float(q_inf)).validate()


@dataclass(frozen=True)
class TestModel:
    """A test model mounted on the manipulator's block (the paper's M_m and its inertia).

    The paper gives no formulas; this is a generic, documented form (see
    ``model.model_moment``):
      - added_inertia (kg*m^2): the model's inertia about the pitch axle (added to J);
      - mass (kg), cg_distance (m), cg_angle (rad): the model's gravity moment
        mass*g*cg_distance*cos(theta + cg_angle), the same convention as the
        manipulator's (cg_angle = 180 deg puts the c.g. ahead of the axle);
      - area (m^2), x_cp (m, centre of pressure along the model axis, > 0 ahead
        of the axle), incidence (rad, model axis to the arm's zero), cn_linear,
        cn_quadratic (-): normal force q*area*C_N(alpha_m) with
        C_N = cn_linear*sin(a)cos(a) + cn_quadratic*sin(a)|sin(a)| (Polhamus-type
        potential + vortex/separated-flow terms), alpha_m = theta + incidence +
        the induced angle of the centre of pressure;
      - damping (N*m*s/rad): an extra linear pitch damping -damping*theta_dot.
    """

    __test__ = False  # not a pytest test class despite the name

    name: str
    added_inertia: float = 0.0
    mass: float = 0.0
    cg_distance: float = 0.0
    cg_angle: float = 0.0
    area: float = 0.0
    x_cp: float = 0.0
    incidence: float = 0.0
    cn_linear: float = 0.0
    cn_quadratic: float = 0.0
    damping: float = 0.0

    def validate(self) -> TestModel:
        """Check every field; raise ConfigError naming the first bad one. Returns self."""
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError('test_model.name', 'must be a non-empty string')
        for f in fields(self):
            if f.name != 'name':
                _finite(f'test_model.{f.name}', getattr(self, f.name))
        for name in ('added_inertia', 'mass', 'cg_distance', 'area', 'damping'):
            if getattr(self, name) < 0.0:
                raise ConfigError(f'test_model.{name}', f'must be >= 0, got {getattr(self, name)!r}')
        if abs(self.x_cp) > 2.0:
            raise ConfigError('test_model.x_cp', 'must be within +-2 m of the pitch axle')
        return self


def _finite(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(name, f'must be a number, got {value!r}')
    if not math.isfinite(value):
        raise ConfigError(name, f'must be finite, got {value!r}')


def resolve_data_path(path_or_name: str) -> Path:
    """Path of a data file: a bare name ('table1') is looked up in wdm_core/data/, else a file path."""
    text = str(path_or_name)
    if os.sep not in text and '/' not in text and not text.endswith(('.yaml', '.yml')):
        path = DATA_DIR / f'{text}.yaml'
    else:
        path = Path(text).expanduser()
    return path


def _read_yaml(path_or_name: str, param: str, known: tuple[str, ...], _depth: int = 0) -> dict[str, Any]:
    """Read a data file into a dict of SI field values, following ``base:`` chains."""
    if _depth > 8:
        raise ConfigError(param, f'base: chain too deep at {path_or_name!r}')
    path = resolve_data_path(path_or_name)
    if not path.is_file():
        raise ConfigError(param, f'no such file {str(path)!r}: give a YAML path or one of '
                          f'{", ".join(known)}')
    try:
        raw = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ConfigError(param, f'{path}: not valid YAML ({exc})') from exc
    if not isinstance(raw, dict):
        raise ConfigError(param, f'{path}: must be a mapping of keys to values')
    values: dict[str, Any] = {}
    if 'base' in raw:
        base = str(raw['base'])
        if '/' in base and not os.path.isabs(base):
            base = str(path.parent / base)
        values = _read_yaml(base, param, known, _depth + 1)
    own = {k: v for k, v in raw.items() if k not in _META_KEYS}
    return _merge(values, _to_si(own))


def _to_si(raw: Mapping[str, Any]) -> dict[str, Any]:
    """Convert ``*_deg`` keys to rad under the key without the suffix; lists to tuples."""
    out: dict[str, Any] = {}
    for key, value in raw.items():
        if isinstance(value, list):
            value = tuple(value)
        if key.endswith('_deg'):
            name = key[:-4]
            if isinstance(value, tuple):
                value = tuple(math.radians(_number(key, v)) for v in value)
            else:
                value = math.radians(_number(key, value))
            out[name] = value
        else:
            out[key] = value
    return out


def _number(key: str, value: Any) -> float:
    _finite(key, value)
    return float(value)


def _merge(base: dict[str, Any], new: dict[str, Any]) -> dict[str, Any]:
    """Apply ``new`` over ``base``; a new u_inf without q_inf rescales q_inf (same air density)."""
    merged = dict(base)
    if 'u_inf' in new and 'q_inf' not in new and 'q_inf' in base and 'u_inf' in base:
        rho = 2.0 * float(base['q_inf']) / float(base['u_inf']) ** 2
        _finite('u_inf', new['u_inf'])
        merged['q_inf'] = 0.5 * rho * float(new['u_inf']) ** 2
    merged.update(new)
    return merged


_Built = TypeVar('_Built', 'PlantParams', 'TestModel')   # what _build makes


def _build(cls: type[_Built], values: dict[str, Any], param: str) -> _Built:
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ConfigError(f'{param}.{unknown[0]}', f'unknown key; known keys: {sorted(names)} '
                          '(angles may be given as <name>_deg)')
    missing = sorted(f.name for f in fields(cls)
                     if f.name not in values and f.default is MISSING)
    if missing:
        raise ConfigError(f'{param}.{missing[0]}', 'missing from the parameter file')
    typed: dict[str, Any] = {}
    for f in fields(cls):
        if f.name not in values:
            continue
        v = values[f.name]
        if f.name == 'drag_coeffs':
            if not isinstance(v, (tuple, list)):
                raise ConfigError(f.name, 'must be a list [d2, d1, d0]')
            v = tuple(_number(f.name, x) for x in v)
        elif f.name == 'stall_enabled':
            if not isinstance(v, bool):
                raise ConfigError(f.name, f'must be true or false, got {v!r}')
        elif f.name == 'name':
            v = str(v)
        else:
            v = _number(f.name, v)
        typed[f.name] = v
    return cls(**typed).validate()


def load_plant_params(path_or_name: str = 'table1', **overrides: Any) -> PlantParams:
    """Load a PlantParams from a YAML data file ('table1', 'table2', 'validation_fig4' or a path).

    ``overrides`` are field names in SI units or ``<field>_deg`` in degrees,
    applied after the file (u_inf without q_inf keeps the file's air density).
    Raises ConfigError naming the bad key or field.
    """
    values = _read_yaml(path_or_name, 'plant_params', PLANT_SETS)
    values = _merge(values, _to_si(overrides))
    return _build(PlantParams, values, 'plant_params')


def load_test_model(name_or_path: str = 'none', **overrides: Any) -> TestModel:
    """Load a TestModel ('none', 'delta_wing', 'f18' or a YAML path); ConfigError if unknown/invalid."""
    values = _read_yaml(name_or_path, 'test_model', TEST_MODELS)
    values = _merge(values, _to_si(overrides))
    values.setdefault('name', resolve_data_path(name_or_path).stem)
    return _build(TestModel, values, 'test_model')


def load_design_notes(path_or_name: str) -> dict[str, Any]:
    """The ``design:`` block of a data file (documentation/check values, degrees as written)."""
    path = resolve_data_path(path_or_name)
    raw = yaml.safe_load(path.read_text()) or {}
    return dict(raw.get('design') or {})
