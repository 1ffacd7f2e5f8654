"""An independent Foxglove WebSocket client for the tests and the benchmark.

Speaks the Foxglove WebSocket protocol (subprotocol foxglove.sdk.v1) from its specification with
the `websockets` library, and decodes CDR with rosbags' typestore built from the schema text the
server advertises; nothing here imports foxglove-sdk or the bridge.
"""

from __future__ import annotations

import asyncio
import json
import struct
import time
from typing import Dict, List, Optional

import websockets

SUBPROTOCOL = 'foxglove.sdk.v1'
OP_MESSAGE_DATA = 0x01          # server -> client binary opcode
OP_CLIENT_MESSAGE_DATA = 0x01   # client -> server binary opcode


def typestore_from_schema(name: str, text: str):
    """A rosbags typestore holding ``name`` and its dependencies from a ros2msg definition text."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.EMPTY)
    types = {}
    parts = text.split('\n' + '=' * 80 + '\n')
    types.update(get_types_from_msg(parts[0], name))
    for part in parts[1:]:
        header, _, body = part.partition('\n')
        assert header.startswith('MSG: '), header
        types.update(get_types_from_msg(body, header[5:].strip()))
    store.register(types)
    return store


class FoxgloveClient:
    """One connection: channel advertisements, subscriptions, received messages with receipt times."""

    def __init__(self, ws) -> None:
        self.ws = ws
        self.server_info: Optional[dict] = None
        self.channels: Dict[str, dict] = {}       # topic -> advertised channel
        self.status: List[dict] = []
        self.idle = None
        self.next_sub = 0
        self.stores: Dict[tuple, object] = {}     # (schema name, text) -> rosbags typestore
        self.subs: Dict[int, str] = {}            # subscription id -> topic
        self.received: Dict[str, List[tuple]] = {}  # topic -> [(recv_ns, log_time_ns, payload)]

    @classmethod
    async def connect(cls, url: str) -> FoxgloveClient:
        ws = await websockets.connect(url, subprotocols=[SUBPROTOCOL], max_size=None)
        return cls(ws)

    async def pump(self, seconds: float, until=None) -> bool:
        """Handle incoming frames for ``seconds`` (or until ``until()`` is true); return until().

        ``self.idle`` (if set) is called between frames, at most every 2 ms, and at least every 10 ms.
        """
        end = time.monotonic() + seconds
        last_idle = 0.0
        while until is None or not until():
            now = time.monotonic()
            left = end - now
            if left <= 0:
                break
            if self.idle is not None and now - last_idle >= 0.002:
                self.idle()
                last_idle = now
            try:
                frame = await asyncio.wait_for(self.ws.recv(), min(left, 0.01))
            except asyncio.TimeoutError:
                continue
            recv_ns = time.time_ns()
            if isinstance(frame, bytes):
                if frame[0] == OP_MESSAGE_DATA:
                    sub_id, log_time = struct.unpack_from('<IQ', frame, 1)
                    topic = self.subs.get(sub_id)
                    if topic is not None:
                        self.received.setdefault(topic, []).append((recv_ns, log_time, frame[13:]))
                continue
            msg = json.loads(frame)
            op = msg.get('op')
            if op == 'serverInfo':
                self.server_info = msg
            elif op == 'advertise':
                for ch in msg['channels']:
                    self.channels[ch['topic']] = ch
            elif op == 'status':
                self.status.append(msg)
        return until() if until is not None else True

    async def subscribe(self, topics) -> None:
        subs = []
        for topic in topics:
            self.next_sub += 1
            sub_id = self.next_sub
            self.subs[sub_id] = topic
            subs.append({'id': sub_id, 'channelId': self.channels[topic]['id']})
        await self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))

    async def unsubscribe(self, topics) -> None:
        ids = [i for i, t in self.subs.items() if t in topics]
        for i in ids:
            del self.subs[i]
        await self.ws.send(json.dumps({'op': 'unsubscribe', 'subscriptionIds': ids}))

    async def subscribe_flowing(self, topics, attempts: int = 5, wait_s: float = 2.0) -> None:
        """Subscribe and wait for data; re-subscribe a channel that stays silent.

        foxglove-sdk 0.30.3 can answer a subscription sent right after a channel's advertisement
        with 'attempted to subscribe to unknown channel' (its log) and nothing else.
        """
        await self.subscribe(topics)
        for _ in range(attempts):
            if await self.pump(wait_s, lambda: all(self.received.get(t) for t in topics)):
                return
            silent = [t for t in topics if not self.received.get(t)]
            await self.unsubscribe(silent)
            await self.subscribe(silent)
        raise AssertionError(f'no data on {silent} after {attempts} subscriptions')

    async def advertise(self, channel_id: int, topic: str, schema_name: str, schema: str = '') -> None:
        await self.ws.send(json.dumps({'op': 'advertise', 'channels': [{
            'id': channel_id, 'topic': topic, 'encoding': 'cdr', 'schemaName': schema_name,
            'schemaEncoding': 'ros2msg', 'schema': schema}]}))

    async def publish(self, channel_id: int, payload: bytes) -> None:
        await self.ws.send(struct.pack('<BI', OP_CLIENT_MESSAGE_DATA, channel_id) + payload)

    def decode(self, topic: str, payload: bytes):
        """The message, deserialized by rosbags from the schema the server advertised."""
        ch = self.channels[topic]
        key = (ch['schemaName'], ch['schema'])
        if key not in self.stores:
            self.stores[key] = typestore_from_schema(*key)
        return self.stores[key].deserialize_cdr(payload, ch['schemaName'])

    async def close(self) -> None:
        await self.ws.close()
