"""Declaring a node's parameters with descriptions and ranges in one place."""

from dataclasses import dataclass
from typing import Any, Optional, Sequence

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange,
                                ParameterDescriptor)
from rclpy.node import Node


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name, default (its type fixes the parameter type), description, optional range.

    ``min_value``/``max_value`` become a FloatingPointRange (float default) or an
    IntegerRange (int default); rclpy then rejects out-of-range values at
    start-up and on set.  ``read_only`` parameters cannot change after start.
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
    if isinstance(spec.default, bool):
        raise ValueError(f'parameter {spec.name!r}: a bool cannot have a range')
    if isinstance(spec.default, int):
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

    A value outside its range makes rclpy raise
    ``rclpy.exceptions.InvalidParameterValueException``; ``run_node`` turns that
    into a clear start-up error.
    """
    values = {}
    for spec in specs:
        param = node.declare_parameter(spec.name, spec.default, _descriptor(spec))
        values[spec.name] = param.value
    return values
