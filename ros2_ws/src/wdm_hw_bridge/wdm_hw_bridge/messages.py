"""Packing the bridge's plain results into ROS messages (used by node.py; no logic here)."""

from typing import Sequence, Tuple

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from wdm_msgs.msg import EncoderReading, WingAngle
from wdm_ros.topics import PITCH_FRAME, WING_FRAME

from .bridge import DiagStatus, Reading

HARDWARE_ID = 'wdm_rig'


def reading_msgs(r: Reading, stamp: Time, counts_per_rev: int) -> Tuple[EncoderReading, WingAngle]:
    """EncoderReading (frame PITCH_FRAME) and WingAngle (frame WING_FRAME, None without a wing angle)."""
    enc = EncoderReading(counts=r.counts, angle=r.theta, counts_per_rev=counts_per_rev, fault=r.fault)
    enc.header.stamp, enc.header.frame_id = stamp, PITCH_FRAME
    wing = None
    if r.phi is not None:
        wing = WingAngle(phi=r.phi)
        wing.header.stamp, wing.header.frame_id = stamp, WING_FRAME
    return enc, wing


def diagnostic_array(stamp: Time, statuses: Sequence[DiagStatus], lifecycle_state: str) -> DiagnosticArray:
    """The bridge's statuses (or one WARN when unconfigured), each with the lifecycle state added."""
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    if not statuses:
        arr.status.append(DiagnosticStatus(level=DiagnosticStatus.WARN, name='hw_bridge: encoder',
                                           message=f'lifecycle state {lifecycle_state}', hardware_id=HARDWARE_ID,
                                           values=[KeyValue(key='lifecycle_state', value=lifecycle_state)]))
    for s in statuses:
        values = [KeyValue(key=k, value=v) for k, v in s.values.items()]
        values.append(KeyValue(key='lifecycle_state', value=lifecycle_state))
        arr.status.append(DiagnosticStatus(level=bytes([s.level]), name=s.name, message=s.message,
                                           hardware_id=HARDWARE_ID, values=values))
    return arr
