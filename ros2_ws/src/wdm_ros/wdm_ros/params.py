"""A node's parameters from its schema (wdm_core.schema): declarations, live set calls, read-only refusals.

``SchemaParams`` is a mixin for an rclpy ``Node`` (put it first: ``class N(SchemaParams, Node)``).
``self.declare_schema(schema)`` declares every parameter with a descriptor generated from its
:class:`wdm_core.schema.Param` (description with the unit, FloatingPointRange/IntegerRange, read_only
for every parameter that is not live; a parameter whose default is None is declared with its type and
no value, so it stays unset unless a params file or ``-p`` sets it) and returns the validated settings
(``ConfigError`` on an invalid configuration: ``run_node`` makes that exit 2).

A set call (``ros2 param set``, the parameter services, ``set_parameters``):

- of a read-only parameter is refused with the reason ``read-only: restart the node to change NAME``;
- of live parameters is validated as a whole with the other settings (``Schema.update``: types, ranges,
  choices and every cross-field check); an invalid one is refused with the check's sentence and nothing
  changes; a valid one is handed to ``on_live_settings(settings)`` (the node applies it at its next step).
"""
from __future__ import annotations

from typing import Any, List

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.parameter import Parameter

from wdm_core.errors import ConfigError
from wdm_core.schema import Param, Schema, read_only_reason

_TYPES = {'bool': Parameter.Type.BOOL, 'int': Parameter.Type.INTEGER, 'float': Parameter.Type.DOUBLE,
          'str': Parameter.Type.STRING, 'float[]': Parameter.Type.DOUBLE_ARRAY,
          'int[]': Parameter.Type.INTEGER_ARRAY, 'str[]': Parameter.Type.STRING_ARRAY}


def descriptor(p: Param) -> ParameterDescriptor:
    """The ROS descriptor of ``p``: description (with unit), range, read_only unless live."""
    text = p.description + (f' [{p.unit}]' if p.unit else '')
    desc = ParameterDescriptor(description=text, read_only=not p.live)
    constraints = []
    if p.choices:
        constraints.append('one of: ' + ', '.join(p.choices))
    if p.length is not None:
        constraints.append(f'{p.length} values')
    if not p.live:
        constraints.append('read-only: restart the node to change it')
    desc.additional_constraints = '; '.join(constraints)
    if p.kind == 'int' and (p.min is not None or p.max is not None):
        desc.integer_range = [IntegerRange(from_value=int(p.min if p.min is not None else -(2**63)),
                                           to_value=int(p.max if p.max is not None else 2**63 - 1), step=0)]
    elif p.kind == 'float' and (p.min is not None or p.max is not None):
        desc.floating_point_range = [FloatingPointRange(from_value=float(p.min if p.min is not None else -1e308),
                                                        to_value=float(p.max if p.max is not None else 1e308),
                                                        step=0.0)]
    return desc


def declare(node: Any, schema: Schema) -> dict[str, Any]:
    """Declare every parameter of ``schema`` on ``node``; ``{name: value as set}`` (None = unset).

    A value outside a declared range makes rclpy raise InvalidParameterValueException, a wrong type
    InvalidParameterTypeException (``run_node`` turns both into exit 2 with the sentence).
    """
    values = {}
    for p in schema.params:
        default = _TYPES[p.kind] if p.default is None else (list(p.default) if isinstance(p.default, tuple)
                                                             else p.default)
        param = node.declare_parameter(p.name, default, descriptor(p))
        value = param.value
        values[p.name] = list(value) if value is not None and p.kind.endswith('[]') else value
    return values


class SchemaParams:
    """Mixin for rclpy nodes declaring their parameters from a schema (see the module docstring)."""

    param_schema: Schema
    settings: Any

    def declare_schema(self, schema: Schema) -> Any:
        """Declare ``schema``'s parameters, build and keep the validated settings (``self.settings``) and
        accept live set calls from now on.  Returns the settings; ConfigError if invalid."""
        self.param_schema = schema
        self.settings = schema.build(declare(self, schema))
        self.add_on_set_parameters_callback(self._on_set_schema_parameters)   # type: ignore[attr-defined]
        return self.settings

    def on_live_settings(self, settings: Any) -> None:
        """Called with the new validated settings after an accepted live set call (override it)."""
        self.settings = settings

    # rclpy checks a descriptor's read_only flag before any callback, with a reason that does not say
    # what to do; these two public entry points (the parameter services call the atomic one) give ours.
    def _read_only_refusal(self, parameter_list: List[Parameter]):
        schema = getattr(self, 'param_schema', None)
        for param in parameter_list:
            p = schema.by_name.get(param.name) if schema is not None else None
            if p is not None and not p.live:
                return SetParametersResult(successful=False, reason=read_only_reason(param.name))
        return None

    def set_parameters_atomically(self, parameter_list: List[Parameter]) -> SetParametersResult:
        return self._read_only_refusal(parameter_list) or super().set_parameters_atomically(parameter_list)  # type: ignore[misc]

    def set_parameters(self, parameter_list: List[Parameter]) -> List[SetParametersResult]:
        results = []
        for param in parameter_list:   # (a loop: super() does not work inside a comprehension)
            results.append(self._read_only_refusal([param]) or super().set_parameters([param])[0])  # type: ignore[misc]
        return results

    def _on_set_schema_parameters(self, parameter_list: List[Parameter]) -> SetParametersResult:
        changes = {p.name: (list(p.value) if p.type_.name.endswith('ARRAY') else p.value)
                   for p in parameter_list if p.name in self.param_schema.by_name}
        if not changes:
            return SetParametersResult(successful=True)
        try:
            settings = self.param_schema.update(self.settings, changes)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.on_live_settings(settings)
        return SetParametersResult(successful=True)

