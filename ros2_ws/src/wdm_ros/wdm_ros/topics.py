"""Default topic names and QoS profiles of the WDM rig.

Every rig publisher is RELIABLE + VOLATILE: a reliable recorder gets every
message, and a BEST_EFFORT monitoring tool (PlotJuggler, Foxglove, a quick
script) is still compatible with it.  The estimates are additionally
TRANSIENT_LOCAL with depth 1, so a tool that starts late receives the newest
estimate at once; volatile subscribers are compatible with that too.
"""

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile,
                       ReliabilityPolicy)

ENCODER = '/wdm/encoder'
WING_CMD = '/wdm/wing_cmd'
WING_ANGLE = '/wdm/wing_angle'
ESTIMATES = '/wdm/estimates'
ESTIMATES_ARRAY = '/wdm/estimates_array'
CONTROLLER_STATE = '/wdm/controller_state'
CLOCK = '/clock'

RIG_QOS_DEPTH = 50


def rig_qos() -> QoSProfile:
    """QoS of the rig's streams: RELIABLE, KEEP_LAST 50, VOLATILE."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=RIG_QOS_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


def estimates_qos() -> QoSProfile:
    """QoS of the parameter estimates: RELIABLE, KEEP_LAST 1, TRANSIENT_LOCAL."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


def monitor_qos() -> QoSProfile:
    """QoS for a monitoring subscriber: BEST_EFFORT, KEEP_LAST 10, VOLATILE."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=10,
        reliability=ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE,
    )
