"""What the Foxglove bridge forwards and what it lets clients publish (pure Python, no rclpy).

The bridge's node (``wdm_foxglove.bridge``) only wires; the decisions are here so that
they are tested without ROS.
"""

from __future__ import annotations

import ipaddress
import re
from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

from wdm_core.errors import ConfigError
from wdm_core.schema import Param, Schema

# Every /wdm/* topic, /diagnostics and /clock: the rig's whole graph as the bags record it.
DEFAULT_TOPIC_REGEX = r'^/wdm/.*$|^/diagnostics$|^/clock$'

# Never published by the bridge, whatever its parameters: the servo's command reaches the
# servo only through the controller and hw_bridge's safety checks.
FORBIDDEN_CLIENT_TOPICS = ('/wdm/wing_cmd',)

# The wire encodings of a forwarded channel (the rig's raw CDR and its ROS 2 .msg definition).
MESSAGE_ENCODING = 'cdr'
SCHEMA_ENCODING = 'ros2msg'


#: The foxglove_bridge node's parameters (wdm_core.schema; all read-only); :func:`make_config` normalizes them.
SCHEMA = Schema('foxglove_bridge', (
    Param('address', '127.0.0.1', "IP address the WebSocket server binds to: 127.0.0.1 = this computer only; the "
          "rig computer's lab address (or 0.0.0.0) opens it to the network"),
    Param('port', 8765, 'TCP port of the WebSocket server (0 = any free port, logged)', min=0, max=65535),
    Param('topics', [''], "forward exactly these topics ([''] = use topic_regex)"),
    Param('topic_regex', DEFAULT_TOPIC_REGEX, 'forward the graph topics matching this regular expression (when '
          'topics is empty)'),
    Param('client_publish', False, 'let Foxglove clients publish into the graph (never on /wdm/wing_cmd)'),
    Param('reliable', True, 'RELIABLE subscriptions, KEEP_LAST 100 (never blocks a publisher); false = BEST_EFFORT'),
    Param('discovery_period_s', 1.0, 'period of looking for new topics', unit='s', min=0.01, max=60.0),
), settings_name='FoxgloveBridgeSettings')


@dataclass(frozen=True)
class BridgeConfig:
    """The bridge's validated parameters, normalized (:data:`SCHEMA`; topics without empty entries)."""

    address: str
    port: int
    topics: Tuple[str, ...]
    topic_regex: str
    client_publish: bool
    reliable: bool
    discovery_period_s: float


def make_config(values: dict) -> BridgeConfig:
    """Validate the parameter values (:data:`SCHEMA`: types, ranges, then the checks below); raise ConfigError
    naming the parameter and the fix."""
    values = SCHEMA.resolve(values)
    address = str(values['address']).strip()
    try:
        ipaddress.ip_address(address)
    except ValueError:
        raise ConfigError('address', f"{values['address']!r} is not an IP address; use "
                          "127.0.0.1 (this computer only, the default) or the rig computer's "
                          "lab-network address (0.0.0.0 = every interface)") from None
    port = int(values['port'])
    if not 0 <= port <= 65535:
        raise ConfigError('port', f"{port} is outside 0..65535 (Foxglove's default is 8765; "
                          "0 = any free port, printed at start-up)")
    topics = tuple(str(t) for t in values['topics'] if str(t))
    for topic in topics:
        if not topic.startswith('/'):
            raise ConfigError('topics', f"entry {topic!r} is not an absolute topic name "
                              "(write it with its leading '/', e.g. /wdm/estimates)")
    regex = str(values['topic_regex'])
    try:
        re.compile(regex)
    except re.error as exc:
        raise ConfigError('topic_regex', f"{regex!r} is not a regular expression ({exc})") from None
    period = float(values['discovery_period_s'])
    if not period > 0.0:
        raise ConfigError('discovery_period_s', f"{period} must be > 0 s")
    return BridgeConfig(address=address, port=port, topics=topics, topic_regex=regex,
                        client_publish=bool(values['client_publish']),
                        reliable=bool(values['reliable']), discovery_period_s=period)


def is_loopback(address: str) -> bool:
    """Whether ``address`` (an IP address string) is reachable from this computer only."""
    return ipaddress.ip_address(address).is_loopback


class TopicSelection:
    """Which graph topics the bridge forwards: an explicit list, else the regex.

    An explicit ``topics`` list wins over the regex (as ``record TOPICS...`` over ``--regex``).
    """

    def __init__(self, topics: Sequence[str], regex: str = DEFAULT_TOPIC_REGEX) -> None:
        self.topics = frozenset(topics)
        self.pattern = re.compile(regex or DEFAULT_TOPIC_REGEX)

    def __call__(self, topic: str) -> bool:
        if self.topics:
            return topic in self.topics
        return self.pattern.search(topic) is not None


def client_publish_refusal(enabled: bool, topic: str, encoding: str, schema_name: str,
                           graph_type: Optional[str]) -> Optional[str]:
    """Why a client's advertised channel must not be published into the graph (None = allowed).

    ``graph_type`` is the type the ROS graph already has on ``topic`` ('pkg/msg/Type'), or None.
    """
    if not enabled:
        return (f'client publishing is disabled on this bridge (refused {topic!r}); the rig '
                'operator enables it with the parameter client_publish:=true')
    if topic in FORBIDDEN_CLIENT_TOPICS:
        return (f'{topic} is never published by the bridge: wing commands reach the servo only '
                'through the controller and the hardware bridge')
    if encoding != MESSAGE_ENCODING:
        return f'channel {topic!r} has encoding {encoding!r}; the bridge publishes only cdr'
    if schema_name.count('/') != 2:
        return (f'channel {topic!r}: schema name {schema_name!r} is not a ROS 2 type '
                "('pkg/msg/Type')")
    if graph_type is not None and graph_type != schema_name:
        return f'{topic} carries {graph_type} in the graph, not {schema_name}'
    return None
