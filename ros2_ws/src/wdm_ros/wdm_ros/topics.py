"""Default topic names and QoS profiles of the WDM rig.

Every rig stream is RELIABLE + VOLATILE: a reliable recorder gets every
message, and a BEST_EFFORT monitoring tool (PlotJuggler, Foxglove, a quick
script) is still compatible with it.  The history is deep (KEEP_LAST 1000:
16 s at 61 Hz, 1 s of a 1 kHz encoder stream) so that a reliable subscriber
stalled by a loaded machine catches up instead of losing samples (a 30-minute
recording at 1 kHz lost 146 samples with depth 50, none with depth 1000).
/wdm/estimates is such a stream (every update, for the recorders).

/wdm/estimates_array is the latched "newest estimates" topic: RELIABLE,
TRANSIENT_LOCAL, KEEP_LAST 1.  The publisher keeps only its newest sample, so
a subscriber that joins late with TRANSIENT_LOCAL (any depth) receives exactly
that newest value as soon as it has matched, never a backlog of old ones (with
the former depth-1000 history a late joiner got up to 1000 stale values,
oldest first).  A live subscriber still gets every update at the rig's 61 Hz
(the test in wdm_controller/test/test_estimates_late_join.py counts them); at
lockstep speed it may skip values, and /wdm/estimates is the complete record.

/wdm/ready (wdm_ros.readiness) carries the lockstep start-up handshake.

Frame ids (``header.frame_id``), the same from the simulator and the hardware bridge: PITCH_FRAME on
/wdm/encoder (the pitch axle, Theta), WING_FRAME on /wdm/wing_angle (the control wings' axle, phi).
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

ENCODER = '/wdm/encoder'
WING_CMD = '/wdm/wing_cmd'
WING_ANGLE = '/wdm/wing_angle'
ESTIMATES = '/wdm/estimates'
ESTIMATES_ARRAY = '/wdm/estimates_array'
CONTROLLER_STATE = '/wdm/controller_state'
CLOCK = '/clock'
READY = '/wdm/ready'

PITCH_FRAME = 'pitch_axle'     # EncoderReading.header.frame_id: the pitch axle (Theta)
WING_FRAME = 'wing_axle'       # WingAngle.header.frame_id: the control wings' axle (phi)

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
    """QoS of /wdm/estimates (the complete stream): the rig QoS, RELIABLE, KEEP_LAST 1000, VOLATILE."""
    return rig_qos()


def latched_qos() -> QoSProfile:
    """QoS of /wdm/estimates_array (the newest estimates, latched): RELIABLE, KEEP_LAST 1, TRANSIENT_LOCAL."""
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

