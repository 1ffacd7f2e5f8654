"""Messages recorded with an older definition of their type, brought to the installed one (used by ``play``).

``play`` republishes a bag's serialized bytes as they are; when a topic's recorded type hash differs from the
installed type's (the definition changed since the recording), the bytes no longer fit the type and a
subscriber would decode garbage.  Such a message is decoded with the definition embedded in the bag
(rosbags), its fields copied by name into the installed type (a field the old definition lacks keeps the
installed default, then :data:`FILL` completes it), and serialized again with rclpy.

The only such change so far: ParameterEstimates' ``float64[4] beta`` became ``float64[] beta`` plus
``string[] basis_names`` (wdm_core/basis.py); an old message's basis is the paper's four.
"""

from typing import Any, Callable, Dict, Optional

import numpy as np

from wdm_core import basis

from .bagfile import TopicInfo, message_definition, normalize_type, type_hash_from_share
from .decode import typestore_for

#: Definitions of wdm_msgs types as earlier versions recorded them (the type's own text; its dependencies are
#: unchanged), for tests and for writing bags as they were: ParameterEstimates before basis_names.
LEGACY_MSG: Dict[str, str] = {'wdm_msgs/msg/ParameterEstimates': """\
# The adaptive controller's parameter estimates after a control step.
# header.stamp: the time of the control step.
std_msgs/Header header
# Estimates beta_0..beta_3 of the unknown-moment basis weights, N*m.
float64[4] beta
# Inertia ratio Lambda = J_bar / J_nom (dimensionless).
float64 inertia_ratio
# Inertia estimate J_bar = Lambda * J_nom in kg*m^2.
float64 inertia
# True when adaptation is enabled.
bool adapting
# True when |e| was inside the deadband, so no update was made this step.
bool in_deadband
# Excitation and fit of the prediction-error law (adaptation_law prediction_error; NaN with the paper's law):
# running RMS of the prediction error, N*m (time constant pe_rms_time_s).
float64 prediction_error_rms
# Trace of the covariance P (mixed units: (N*m)^2 for beta, 1 for Lambda).
float64 covariance_trace
# Smallest eigenvalue of P (same units): the least-excited direction is the largest 1/eig.
float64 covariance_min_eig
"""}


def legacy_definition(msgtype: str) -> str:
    """The full definition (as a bag embeds it: the text, then its dependencies) of ``msgtype`` as an earlier
    version recorded it (:data:`LEGACY_MSG`, KeyError if none)."""
    sep = '\n' + '=' * 80 + '\n'
    current = message_definition(msgtype)[1]
    return LEGACY_MSG[msgtype] + (sep + current.split(sep, 1)[1] if sep in current else '')


def _fill_estimates(msg: Any) -> None:
    if not len(msg.basis_names):
        msg.basis_names = list(basis.names_of_recording([], len(msg.beta)))


#: Per type: completes a converted message whose old definition lacked fields (in place).
FILL: Dict[str, Callable[[Any], None]] = {'wdm_msgs/msg/ParameterEstimates': _fill_estimates}


def needs_upgrade(info: TopicInfo) -> bool:
    """Whether the topic was recorded with another definition of its type than the installed one
    (both type hashes known and different)."""
    installed = type_hash_from_share(info.msgtype)
    return bool(info.type_hash and installed and info.type_hash != installed)


def _copy(src: Any, cls: type) -> Any:
    """An instance of the rclpy message class ``cls`` with the fields of ``src`` (a rosbags message) copied
    by name, recursively; fields src lacks keep cls's defaults."""
    msg = cls()
    for name in cls.get_fields_and_field_types():
        if not hasattr(src, name):
            continue
        value = getattr(src, name)
        current = getattr(msg, name)
        if hasattr(current, 'get_fields_and_field_types'):          # nested message
            setattr(msg, name, _copy(value, type(current)))
        elif isinstance(value, np.ndarray):
            setattr(msg, name, value.tolist())
        elif isinstance(value, list) and value and hasattr(value[0], '__msgtype__'):
            raise TypeError(f'{cls.__name__}.{name}: a sequence of messages cannot be upgraded')
        else:
            setattr(msg, name, value)
    return msg


def upgrader(info: TopicInfo, cls: type) -> Optional[Callable[[bytes], bytes]]:
    """None when the recorded bytes fit the installed type; else a function turning the recorded CDR bytes
    of one message into the installed type's (decode with the bag's definition, copy, fill, serialize)."""
    if not needs_upgrade(info):
        return None
    from rclpy.serialization import serialize_message
    store = typestore_for([info])
    msgtype = normalize_type(info.msgtype)
    fill = FILL.get(msgtype)

    def convert(data: bytes) -> bytes:
        msg = _copy(store.deserialize_cdr(data, msgtype), cls)
        if fill is not None:
            fill(msg)
        return serialize_message(msg)

    return convert
