"""Write synthetic WDM bags with our own writer (tests, demos).  Pure Python (rosbags CDR).

The message definitions come from the installed wdm_msgs (AMENT_PREFIX_PATH), or, for a type given in
``definitions`` (full definition text), from that text: a bag as an older wdm_msgs recorded it (its type hash
computed by rosbags).  The bag is written exactly like a recorded one, so compare/validate_model read it the
same way.
"""

import dataclasses
from pathlib import Path
from typing import Dict, Optional, Sequence

import numpy as np

from wdm_core import basis

from . import bagfile as bf
from .decode import serializer_for

RIG_QOS = bf.make_qos(1, 50, 1, 2)
_ZERO = {'float': 0.0, 'int': 0, 'bool': False, 'str': ''}   # ROS defaults of the scalar field types


class SyntheticBag:
    """Open a bag and add messages of wdm_msgs types from plain numbers (SI units)."""

    def __init__(self, bag_dir: Path, custom_data: Optional[Dict[str, str]] = None,
                 definitions: Optional[Dict[str, str]] = None) -> None:
        self.writer = bf.BagWriter(Path(bag_dir), custom_data=custom_data or {}, fsync=False)
        self.writer.open()
        self.channels: Dict[str, int] = {}
        self.types: Dict[str, str] = {}
        defs = {}
        for name in ('ControllerState', 'ParameterEstimates', 'EncoderReading', 'WingAngle',
                     'WingCommand'):
            msgtype = f'wdm_msgs/msg/{name}'
            defs[msgtype] = bf.message_definition(msgtype)[1]
        self.given = dict(definitions or {})
        defs.update(self.given)
        self.defs = defs
        self.store = serializer_for(defs)

    def _channel(self, topic: str, msgtype: str, qos: Dict) -> int:
        if topic not in self.channels:
            self.channels[topic] = self.writer.add_topic(bf.TopicInfo(
                name=topic, msgtype=msgtype, qos=[qos],
                type_hash=(self.store.hash_rihs01(msgtype) if msgtype in self.given
                           else bf.type_hash_from_share(msgtype)),
                schema_text=self.defs[msgtype]))
            self.types[topic] = msgtype
        return self.channels[topic]

    def _header(self, t: float):
        header_cls = self.store.types['std_msgs/msg/Header']
        time_cls = self.store.types['builtin_interfaces/msg/Time']
        ns = int(round(t * 1e9))
        return header_cls(stamp=time_cls(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id='')

    def _write(self, topic: str, msgtype: str, qos: Dict, t: float, **fields) -> None:
        cls = self.store.types[msgtype]
        for field in dataclasses.fields(cls):   # fields not given: the ROS default (0, false, '')
            if field.name != 'header' and field.name not in fields and field.type in _ZERO:
                fields[field.name] = _ZERO[field.type]
        msg = cls(header=self._header(t), **fields)
        cid = self._channel(topic, msgtype, qos)
        self.writer.write(cid, int(round(t * 1e9)), bytes(self.store.serialize_cdr(msg, msgtype)))

    def controller_state(self, t: float, theta_d: float, theta: float, cycle: int,
                         **extra: float) -> None:
        """One ControllerState at time t (s); e = theta_d - theta (rad)."""
        fields = dict(theta_d=theta_d, theta_d_dot=0.0, theta_d_ddot=0.0, theta=theta,
                      theta_dot=0.0, theta_ddot=0.0, e=theta_d - theta, e_dot=0.0, e1=0.0,
                      xi=0.0, phi_cmd=0.0, maneuver_cycle=int(cycle), sample_age=0.0)
        fields.update(extra)
        self._write('/wdm/controller_state', 'wdm_msgs/msg/ControllerState', RIG_QOS, t,
                    **fields)

    def estimates(self, t: float, beta: Sequence[float], inertia_ratio: float,
                  inertia: float = 0.0, basis_names: Optional[Sequence[str]] = None) -> None:
        """One ParameterEstimates at time t (s); ``basis_names`` one per beta (wdm_core.basis; four values
        without names: the paper's four).  With an old definition lacking basis_names, only beta is written."""
        msgtype = 'wdm_msgs/msg/ParameterEstimates'
        fields = dict(beta=np.array(beta, dtype=np.float64), inertia_ratio=inertia_ratio, inertia=inertia,
                      adapting=True, in_deadband=False)
        if any(f.name == 'basis_names' for f in dataclasses.fields(self.store.types[msgtype])):
            fields['basis_names'] = list(basis.names_of_recording(basis_names or [], len(beta)))
        self._write('/wdm/estimates', msgtype, RIG_QOS, t, **fields)

    def encoder(self, t: float, angle: float, counts: int = 0) -> None:
        """One EncoderReading at time t (s), angle in rad."""
        self._write('/wdm/encoder', 'wdm_msgs/msg/EncoderReading', RIG_QOS, t, counts=counts,
                    angle=angle, counts_per_rev=2048)

    def wing_angle(self, t: float, phi: float) -> None:
        """One WingAngle at time t (s), phi in rad."""
        self._write('/wdm/wing_angle', 'wdm_msgs/msg/WingAngle', RIG_QOS, t, phi=phi)

    def close(self) -> Path:
        """Finish the bag; returns its directory."""
        return self.writer.close()
