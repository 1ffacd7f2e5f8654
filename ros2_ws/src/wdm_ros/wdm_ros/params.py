"""Declaring a node's parameters with descriptions and ranges in one place."""

from dataclasses import dataclass
from typing import Any, Optional, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name, default (its type fixes the parameter type), description, optional range.

    ``min_value``/``max_value`` become a FloatingPointRange (float default) or an
    IntegerRange (int default); rclpy then rejects out-of-range values at
    start-up and on set.  ``read_only`` parameters cannot change after start.
    A ``default`` that is a ``rclpy.parameter.Parameter.Type`` (e.g. ``Parameter.Type.DOUBLE``)
    declares the parameter with that type and no value: it is unset (``None`` from
    ``declare_params``) unless a params file or ``-p`` sets it, so the node can tell "set"
    from "left alone" (a parameter-file value is never replaced by a default nobody set).
    """

    name: str
    default: Any
    description: str
    min_value: Optional[float] = None
    max_value: Optional[float] = None
    read_only: bool = True


def _descriptor(spec: ParamSpec) -> ParameterDescriptor:
    desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    if spec.min_value is None and spec.max_value is None:
        return desc
    kind = spec.default if isinstance(spec.default, Parameter.Type) else None
    if isinstance(spec.default, bool) or kind not in (None, Parameter.Type.INTEGER, Parameter.Type.DOUBLE):
        raise ValueError(f'parameter {spec.name!r}: only an int or float parameter can have a range')
    if kind == Parameter.Type.INTEGER or (kind is None and isinstance(spec.default, int)):
        desc.integer_range = [IntegerRange(
            from_value=int(spec.min_value if spec.min_value is not None else -(2**63)),
            to_value=int(spec.max_value if spec.max_value is not None else 2**63 - 1),
            step=0)]
    else:
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(spec.min_value if spec.min_value is not None else -1e308),
            to_value=float(spec.max_value if spec.max_value is not None else 1e308),
            step=0.0)]
    return desc


def declare_params(node: Node, specs: Sequence[ParamSpec]) -> dict:
    """Declare every spec on ``node`` and return ``{name: value}`` as set (file, CLI or default).

    A spec declared with a type and no default (``Parameter.Type``) that nobody set gives ``None``.

    A value outside its range makes rclpy raise
    ``rclpy.exceptions.InvalidParameterValueException``; ``run_node`` turns that
    into a clear start-up error.
    """
    values = {}
    for spec in specs:
        param = node.declare_parameter(spec.name, spec.default, _descriptor(spec))
        values[spec.name] = param.value
    return values
