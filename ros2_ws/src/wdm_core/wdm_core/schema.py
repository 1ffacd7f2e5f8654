"""One declaration per node parameter, and everything generated from it (pure Python, no rclpy).

A node's :class:`Schema` is a list of :class:`Param` (name, type, unit, range or choices, description,
default, live or read-only) plus its cross-field checks.  From it come:

- the ROS parameter declarations (``wdm_ros.params.declare_schema``: descriptors with the ranges and the
  read-only flag, an on-set callback that accepts only the live parameters, validated);
- the unit conversion at the edge, by ONE rule (:data:`EDGE_UNITS`): a parameter named ``X_deg`` is in
  degrees and its settings field ``X`` in rad; ``X_deg_s`` is in deg/s and ``X`` in rad/s; every other
  parameter keeps its name and value (already SI);
- validation (:meth:`Schema.build` and the settings' ``validate()``): type, finiteness, range or choices,
  list length, then the cross-field checks, each failure a ``ConfigError`` naming the ROS parameter;
- the frozen settings dataclass (:attr:`Schema.settings_type`), fields in SI units with the defaults;
- the README parameter tables (:meth:`Schema.markdown`, ``scripts/readme_tables.py``).

A parameter whose default is ``None`` is declared without a value ("unset"): the node's settings hold
``None`` unless a params file or ``-p`` sets it, so a value from a data file it refers to (e.g. the plant
parameter set of plant_sim) is never replaced by a default nobody set.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import sys
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence

from wdm_core.errors import ConfigError

#: The one unit-conversion rule at the edges: (name suffix, unit of the parameter, SI unit of the field).
#: The field is the name without the suffix and holds ``math.radians`` of the value (element-wise for lists).
EDGE_UNITS: tuple[tuple[str, str, str], ...] = (('_deg_s', 'deg/s', 'rad/s'), ('_deg', 'deg', 'rad'))

KINDS = ('bool', 'int', 'float', 'str', 'float[]', 'int[]', 'str[]')
_PY_TYPES: dict[str, Any] = {'bool': bool, 'int': int, 'float': float, 'str': str,
                             'float[]': tuple, 'int[]': tuple, 'str[]': tuple}


def _kind_of(default: Any) -> str:
    if isinstance(default, bool):
        return 'bool'
    if isinstance(default, int):
        return 'int'
    if isinstance(default, float):
        return 'float'
    if isinstance(default, str):
        return 'str'
    if isinstance(default, (list, tuple)) and default:
        inner = _kind_of(default[0])
        if inner == 'int' and any(isinstance(v, float) for v in default):
            inner = 'float'
        return inner + '[]'
    raise ValueError(f'cannot infer the type of default {default!r}; give kind=')


def edge_unit(name: str) -> Optional[tuple[str, str, str]]:
    """The :data:`EDGE_UNITS` entry whose suffix ends ``name`` (None: no conversion)."""
    for entry in EDGE_UNITS:
        if name.endswith(entry[0]):
            return entry
    return None


@dataclass(frozen=True)
class Param:
    """One node parameter.

    ``default`` (its type fixes ``kind`` unless given; None = declared without a value, "unset"),
    ``unit`` of the value as set (``deg``/``deg/s`` exactly when the name ends ``_deg``/``_deg_s``),
    ``min``/``max`` (inclusive, in ``unit``, element-wise for lists), ``choices`` (strings),
    ``length`` (lists), ``live`` (a set call takes effect at the next step; else it is refused).
    ``field``: name in the settings dataclass (default: by :data:`EDGE_UNITS`).
    """

    name: str
    default: Any
    description: str
    unit: str = ''
    min: Optional[float] = None
    max: Optional[float] = None
    choices: tuple[str, ...] = ()
    live: bool = False
    kind: str = ''
    length: Optional[int] = None
    field: str = ''

    def __post_init__(self) -> None:
        kind = self.kind or _kind_of(self.default)
        if kind not in KINDS:
            raise ValueError(f'parameter {self.name!r}: kind {kind!r} is not one of {KINDS}')
        object.__setattr__(self, 'kind', kind)
        edge = edge_unit(self.name)
        if edge is not None and self.unit != edge[1]:
            raise ValueError(f'parameter {self.name!r}: a {edge[0]} name has unit {edge[1]!r}, not {self.unit!r}')
        if edge is None and self.unit in ('deg', 'deg/s'):
            raise ValueError(f'parameter {self.name!r}: a value in {self.unit} needs a _deg or _deg_s name')
        if not self.field:
            object.__setattr__(self, 'field', self.name[:-len(edge[0])] if edge else self.name)
        if (self.min is not None or self.max is not None) and kind not in ('int', 'float', 'float[]', 'int[]'):
            raise ValueError(f'parameter {self.name!r}: only numbers have a range')
        if self.choices and kind != 'str':
            raise ValueError(f'parameter {self.name!r}: only a string has choices')
        if self.default is not None:
            check_value(self, self.default)

    @property
    def converts(self) -> bool:
        """True if the field holds ``math.radians`` of the value (see :data:`EDGE_UNITS`)."""
        return edge_unit(self.name) is not None

    @property
    def si_unit(self) -> str:
        """Unit of the settings field."""
        edge = edge_unit(self.name)
        return edge[2] if edge else self.unit

    def to_si(self, value: Any) -> Any:
        """The field value for a (checked) parameter value: radians for ``_deg``/``_deg_s``, tuples for lists."""
        if value is None:
            return None
        if self.kind.endswith('[]'):
            return tuple(math.radians(v) if self.converts else v for v in value)
        return math.radians(value) if self.converts else value

    def from_si(self, value: Any) -> Any:
        """The parameter value (ROS units) for a field value (the inverse of :meth:`to_si`)."""
        if value is None:
            return None
        if self.kind.endswith('[]'):
            return [math.degrees(v) if self.converts else v for v in value]
        return math.degrees(value) if self.converts else value


def _fmt(value: Any) -> str:
    return f'{value:g}' if isinstance(value, float) else repr(value)


def _check_scalar(p: Param, kind: str, value: Any, lo: Optional[float], hi: Optional[float],
                  unit: str, scale: Callable[[float], float]) -> Any:
    """Type, finiteness, range and choices of one scalar; returns it (floats as float)."""
    if kind == 'bool':
        if not isinstance(value, bool):
            raise ConfigError(p.name, f'must be true or false, got {value!r}')
        return value
    if kind == 'str':
        if not isinstance(value, str):
            raise ConfigError(p.name, f'must be a string, got {value!r}')
        if p.choices and value not in p.choices:
            raise ConfigError(p.name, f"must be one of {', '.join(repr(c) for c in p.choices)}, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(p.name, f'must be {"an integer" if kind == "int" else "a number"}, got {value!r}')
    if kind == 'int':
        if not isinstance(value, int):
            raise ConfigError(p.name, f'must be an integer, got {value!r}')
    else:
        value = float(value)
    if not math.isfinite(value):
        raise ConfigError(p.name, f'must be a finite number, got {value!r}')
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        u = f' {p.unit}' if p.unit else ''
        raise ConfigError(p.name, f'must be within [{_fmt(p.min) if p.min is not None else "-inf"}, '
                          f'{_fmt(p.max) if p.max is not None else "inf"}]{u}, got {_fmt(scale(value))}{u}')
    return value


def check_value(p: Param, value: Any, si: bool = False) -> Any:
    """``value`` checked against ``p`` (ConfigError naming ``p.name`` if not); ``si``: the value is a
    settings field (rad where the parameter is in deg).  Lists come back as tuples."""
    if value is None:
        if p.default is None:
            return None
        raise ConfigError(p.name, 'must be set (it has no "unset" meaning)')
    lo, hi = p.min, p.max
    scale: Callable[[float], float] = lambda v: v   # noqa: E731
    if si and p.converts:
        lo = math.radians(lo) if lo is not None else None
        hi = math.radians(hi) if hi is not None else None
        scale = math.degrees
    if not p.kind.endswith('[]'):
        return _check_scalar(p, p.kind, value, lo, hi, p.unit, scale)
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
        raise ConfigError(p.name, f'must be a list, got {value!r}')
    if p.length is not None and len(value) != p.length:
        raise ConfigError(p.name, f'must be {p.length} values, got {len(value)}: {list(value)!r}')
    return tuple(_check_scalar(p, p.kind[:-2], v, lo, hi, p.unit, scale) for v in value)


Check = Callable[[Any], None]


class Schema:
    """A node's parameters and cross-field checks (see the module docstring).

    ``Schema(node, params, checks, settings_name, namespace)``: ``checks`` are functions of the settings
    (SI) raising ConfigError naming the ROS parameter; ``namespace`` adds methods and properties to the
    generated dataclass ``settings_type`` (named ``settings_name``).
    """

    def __init__(self, node: str, params: Iterable[Param], checks: Sequence[Check] = (),
                 settings_name: str = '', namespace: Optional[dict[str, Any]] = None,
                 derive: Optional[Callable[[dict[str, Any]], None]] = None, module: str = '') -> None:
        self.node = node
        #: ``derive(values)`` fills, in place, unset parameters whose value follows from others (ROS units),
        #: e.g. the per-basis-function lists from the chosen basis; None = nothing derived.
        self.derive = derive
        self.params: tuple[Param, ...] = tuple(params)
        self.by_name: dict[str, Param] = {}
        fields_seen: set[str] = set()
        for p in self.params:
            if p.name in self.by_name or p.field in fields_seen:
                raise ValueError(f'{node}: parameter {p.name!r} (field {p.field!r}) declared twice')
            self.by_name[p.name] = p
            fields_seen.add(p.field)
        self.checks = tuple(checks)
        derived_defaults = self.resolve({})   # the field defaults: declared defaults, unset ones derived
        ns = dict(namespace or {})
        ns.setdefault('validate', _validate_method)
        ns['schema'] = self
        ns.setdefault('__doc__', f'Settings of the {node} node (SI units; generated from its schema in '
                      f'{self._origin()}).')
        self.settings_type: Any = dataclasses.make_dataclass(
            settings_name or ''.join(w.capitalize() for w in node.split('_')) + 'Settings',
            [(p.field, Optional[_PY_TYPES[p.kind]] if p.default is None else _PY_TYPES[p.kind],
              dataclasses.field(default=p.to_si(check_value(p, derived_defaults[p.name]))))
             for p in self.params],
            frozen=True, namespace=ns)
        # the module that binds the class under its name (so pickle, e.g. multiprocessing, finds it)
        self.settings_type.__module__ = module or sys._getframe(1).f_globals.get('__name__', __name__)

    @staticmethod
    def _origin() -> str:
        return 'wdm_core'

    # -- facts
    @property
    def names(self) -> tuple[str, ...]:
        """The parameter names, in declaration order."""
        return tuple(p.name for p in self.params)

    @property
    def live(self) -> tuple[str, ...]:
        """The names of the live parameters."""
        return tuple(p.name for p in self.params if p.live)

    def defaults(self) -> dict[str, Any]:
        """``{name: default}`` (ROS units; None = unset)."""
        return {p.name: p.default for p in self.params}

    # -- validation and conversion
    def unknown_error(self, name: str) -> ConfigError:
        """The error for a parameter ``name`` this node does not declare (names the closest one)."""
        close = difflib.get_close_matches(name, self.names, n=1, cutoff=0.0)
        hint = f"; the closest declared parameter is '{close[0]}'" if close else ''
        return ConfigError(name, f'unknown parameter of {self.node}{hint}')

    def resolve(self, values: Mapping[str, Any], ignore: Iterable[str] = ('use_sim_time',)) -> dict[str, Any]:
        """Every parameter's value (ROS units): ``values`` checked, the rest their defaults; unknown names refused."""
        skip = set(ignore)
        out = self.defaults()
        for name, value in values.items():
            if name in skip:
                continue
            if name not in self.by_name:
                raise self.unknown_error(name)
            out[name] = value
        if self.derive is not None:
            self.derive(out)
        for p in self.params:
            out[p.name] = check_value(p, out[p.name])
            if isinstance(out[p.name], tuple):
                out[p.name] = list(out[p.name])
        return out

    def build(self, values: Mapping[str, Any] = {}, **kw: Any) -> Any:   # noqa: B006 - read only
        """The validated settings (an instance of :attr:`settings_type`) for parameter values (ROS names,
        ROS units; missing = default).  ConfigError names the first bad parameter."""
        resolved = self.resolve(values, **kw)
        settings = self.settings_type(**{p.field: p.to_si(resolved[p.name]) for p in self.params})
        return settings.validate()

    def values_of(self, settings: Any) -> dict[str, Any]:
        """The parameter values (ROS names and units) of a settings instance."""
        return {p.name: p.from_si(getattr(settings, p.field)) for p in self.params}

    def update(self, settings: Any, changes: Mapping[str, Any]) -> Any:
        """New settings with the live ``changes`` (ROS names and units) applied, validated as a whole;
        ConfigError (nothing changed) for an unknown or read-only name or an invalid result."""
        for name in changes:
            if name not in self.by_name:
                raise self.unknown_error(name)
            if not self.by_name[name].live:
                raise ConfigError(name, read_only_reason(name))
        fields = {}
        for name, value in changes.items():
            p = self.by_name[name]
            fields[p.field] = p.to_si(check_value(p, value))
        return dataclasses.replace(settings, **fields).validate()

    # -- documentation
    def rows(self) -> list[tuple[str, str, str, str, str, str]]:
        """(name, default, unit, range or choices, live, description) per parameter, as README cells."""
        rows = []
        for p in self.params:
            default = f'unset ({p.kind})' if p.default is None else '`' + repr(p.default) + '`'
            if p.choices:
                rng = ', '.join(f'`{c}`' for c in p.choices)
            elif p.min is not None or p.max is not None:
                rng = f'[{"" if p.min is None else _fmt(p.min)}, {"" if p.max is None else _fmt(p.max)}]'
            else:
                rng = ''
            rows.append((p.name, default, p.unit, rng, 'live' if p.live else '', p.description))
        return rows

    def markdown(self) -> str:
        """The README table of the parameters."""
        lines = ['| parameter | default | unit | range / choices | live | description |',
                 '|---|---|---|---|---|---|']
        for row in self.rows():
            name, *cells = (c.replace('|', '\\|').replace('\n', ' ') for c in row)
            lines.append(f'| `{name}` | ' + ' | '.join(cells) + ' |')
        return '\n'.join(lines)


def read_only_reason(name: str) -> str:
    """The reason a set call of a read-only parameter is refused."""
    return f'read-only: restart the node to change {name}'


def _validate_method(self: Any) -> Any:
    """Check every field (type, finite, range in SI, choices, length) and the cross-field checks;
    ConfigError names the ROS parameter.  Returns self."""
    schema: Schema = type(self).schema
    for p in schema.params:
        check_value(p, getattr(self, p.field), si=True)
    for check in schema.checks:
        check(self)
    return self
