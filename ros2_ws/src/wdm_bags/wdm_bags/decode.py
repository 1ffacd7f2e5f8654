"""Decode bag messages from the definitions embedded in the bag itself (no ROS needed).

The typestore starts empty apart from rosbags' built-in ROS 2 base types and gets every
type from the bag's schemas, so a bag recorded with wdm_msgs decodes on a laptop without
the workspace.  Pure Python (rosbags).
"""

from typing import Any, Dict, Iterable

from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

from .bagfile import TopicInfo


def typestore_for(topics: Iterable[TopicInfo]) -> Any:
    """A rosbags Typestore holding the types of the given topics (from their schemas)."""
    store = get_typestore(Stores.EMPTY)
    types: Dict[str, Any] = {}
    for info in topics:
        if not info.schema_text:
            continue
        if info.schema_encoding == 'ros2idl':
            types.update(get_types_from_idl(info.schema_text))
        else:
            types.update(get_types_from_msg(info.schema_text, info.msgtype))
    store.register(types)
    return store


def serializer_for(msgdefs: Dict[str, str]) -> Any:
    """A typestore from {msgtype: full ros2msg text} (used to write synthetic bags)."""
    store = get_typestore(Stores.EMPTY)
    types: Dict[str, Any] = {}
    for msgtype, text in msgdefs.items():
        types.update(get_types_from_msg(text, msgtype))
    store.register(types)
    return store
