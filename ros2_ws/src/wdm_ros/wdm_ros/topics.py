"""Default topic names and QoS profiles of the WDM rig.

Every rig publisher is RELIABLE + VOLATILE: a reliable recorder gets every
message, and a BEST_EFFORT monitoring tool (PlotJuggler, Foxglove, a quick
script) is still compatible with it.  The history is deep (KEEP_LAST 1000:
16 s at 61 Hz, 1 s of a 1 kHz encoder stream) so that a reliable subscriber
stalled by a loaded machine catches up instead of losing samples (a 30-minute
recording at 1 kHz lost 146 samples with depth 50, none with depth 1000).
The estimates are additionally TRANSIENT_LOCAL, so a tool that starts late
receives the newest estimates at once (up to its own history depth; a
subscriber with depth 1 gets just the newest); volatile subscribers are
compatible with that too.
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

RIG_QOS_DEPTH = 1000


def rig_qos() -> QoSProfile:
    """QoS of the rig's streams: RELIABLE, KEEP_LAST 1000, VOLATILE."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=RIG_QOS_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


def estimates_qos() -> QoSProfile:
    """QoS of the parameter estimates: RELIABLE, KEEP_LAST 1000, TRANSIENT_LOCAL."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=RIG_QOS_DEPTH,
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


class SubscriberGate:
    """True once every given publisher has had at least ``count`` matched subscribers for ``settle_s``.

    Lockstep runs use it so that no step is published before the recorders listen: a
    publisher can see a subscription matched (``get_subscription_count``) a little before
    that subscriber has matched the publisher, and samples sent in between are lost to a
    VOLATILE reader.  ``settle_s`` (s of monotonic time) covers that gap.
    """

    def __init__(self, publishers, count: int, settle_s: float = 1.0) -> None:
        self.publishers = list(publishers)
        self.count = count
        self.settle_s = settle_s
        self.since = None
        self.open = count <= 0

    def ready(self, now_s: float) -> bool:
        """Whether the gate is open at monotonic time ``now_s`` (s); once open it stays open."""
        if self.open:
            return True
        if min(p.get_subscription_count() for p in self.publishers) < self.count:
            self.since = None
            return False
        if self.since is None:
            self.since = now_s
        self.open = now_s - self.since >= self.settle_s
        return self.open
