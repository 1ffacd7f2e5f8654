"""Conversions between ROS time stamps and seconds (float)."""

from builtin_interfaces.msg import Time

_NS_PER_S = 1_000_000_000


def to_stamp(t_s: float) -> Time:
    """Return a builtin_interfaces/Time for ``t_s`` seconds (rounded to the nearest ns)."""
    ns = int(round(t_s * _NS_PER_S))
    return Time(sec=ns // _NS_PER_S, nanosec=ns % _NS_PER_S)


def stamp_to_ns(stamp: Time) -> int:
    """Return the stamp as integer nanoseconds."""
    return stamp.sec * _NS_PER_S + stamp.nanosec


def from_stamp(stamp: Time) -> float:
    """Return the stamp in seconds (float)."""
    return stamp_to_ns(stamp) / _NS_PER_S


def ns_to_stamp(ns: int) -> Time:
    """Return a builtin_interfaces/Time for integer nanoseconds ``ns``."""
    return Time(sec=ns // _NS_PER_S, nanosec=ns % _NS_PER_S)
