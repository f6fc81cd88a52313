"""A minimal client of the Foxglove WebSocket protocol (``websockets`` + ``protobuf``) for tests.

It speaks what the Foxglove app speaks: the ``foxglove.sdk.v1`` subprotocol, JSON control
messages (serverInfo, advertise, subscribe), binary message data (opcode 0x01, subscription
id u32 LE, log time u64 LE, payload), and it decodes protobuf payloads with the schema the
server advertised (a FileDescriptorSet), JSON payloads as JSON.
"""

from __future__ import annotations

import asyncio
import json
import struct
from base64 import b64decode
from dataclasses import dataclass, field
from typing import Any

import websockets
from google.protobuf import descriptor_pb2, descriptor_pool, json_format, message_factory

SUBPROTOCOL = "foxglove.sdk.v1"
_MESSAGE_DATA = 0x01
_HEADER = struct.Struct("<BIQ")


@dataclass
class Received:
    """One message: its topic, log time (ns) and decoded content."""

    topic: str
    log_time_ns: int
    content: Any


@dataclass
class FoxgloveClient:
    """Connected client: server info, advertised channels by topic, received messages."""

    ws: Any
    server_info: dict[str, Any]
    channels: dict[str, dict[str, Any]] = field(default_factory=dict)
    _subs: dict[int, dict[str, Any]] = field(default_factory=dict)
    _decoders: dict[int, Any] = field(default_factory=dict)

    @classmethod
    async def connect(cls, port: int, topics: set[str], timeout_s: float = 5.0) -> FoxgloveClient:
        """Connect and read until every topic of ``topics`` was advertised."""
        ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL])
        info = json.loads(await asyncio.wait_for(ws.recv(), timeout_s))
        client = cls(ws, info)
        while not topics <= set(client.channels):
            msg = json.loads(await asyncio.wait_for(ws.recv(), timeout_s))
            if msg["op"] == "advertise":
                client.channels.update({c["topic"]: c for c in msg["channels"]})
        return client

    async def subscribe(self, topics: list[str]) -> None:
        """Subscribe to ``topics`` (subscription ids 1, 2, ...)."""
        subs = []
        for sub_id, topic in enumerate(topics, start=len(self._subs) + 1):
            channel = self.channels[topic]
            self._subs[sub_id] = channel
            self._decoders[sub_id] = _decoder(channel)
            subs.append({"id": sub_id, "channelId": channel["id"]})
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    async def receive(self, until: Any, timeout_s: float = 10.0) -> list[Received]:
        """Messages until ``until(list_so_far)`` is true (AssertionError after the timeout)."""
        out: list[Received] = []
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout_s
        while not until(out):
            left = deadline - loop.time()
            if left <= 0:
                raise AssertionError(f"only {len(out)} messages in {timeout_s} s")
            try:
                raw = await asyncio.wait_for(self.ws.recv(), left)
            except TimeoutError:
                continue
            if isinstance(raw, bytes) and raw[0] == _MESSAGE_DATA:
                _, sub_id, log_time = _HEADER.unpack_from(raw)
                topic = self._subs[sub_id]["topic"]
                out.append(Received(topic, log_time, self._decoders[sub_id](raw[_HEADER.size :])))
        return out

    async def close(self) -> None:
        await self.ws.close()


def _decoder(channel: dict[str, Any]) -> Any:
    if channel["encoding"] == "json":
        return lambda payload: json.loads(payload)
    assert channel["encoding"] == "protobuf" and channel["schemaEncoding"] == "protobuf"
    return protobuf_decoder(channel["schemaName"], b64decode(channel["schema"]))


def protobuf_decoder(schema_name: str, file_descriptor_set: bytes) -> Any:
    """payload -> dict, for the message ``schema_name`` of a serialized FileDescriptorSet."""
    files = descriptor_pb2.FileDescriptorSet.FromString(file_descriptor_set)
    pool = descriptor_pool.DescriptorPool()
    for f in files.file:
        pool.Add(f)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))
    return lambda payload: json_format.MessageToDict(
        cls.FromString(payload), preserving_proto_field_name=True
    )
