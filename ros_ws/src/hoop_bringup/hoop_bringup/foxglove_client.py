"""A minimal Foxglove WebSocket client (the graph tests and bench/bench_foxglove.py use it
to watch the bridge as the Foxglove app would).

Protocol (subprotocol ``foxglove.sdk.v1``, the SDK server's; ``foxglove.websocket.v1`` is
the same protocol): the server sends the JSON operations ``serverInfo`` then
``advertise`` (its channels: id, topic, encoding, schemaName, schema, schemaEncoding);
the client sends ``subscribe`` (its subscription ids for channel ids); the server then
sends binary frames: opcode 1 (message data: uint32 subscription id, uint64 log time
[ns], payload) and opcode 2 (time: uint64 [ns]), all little-endian.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Iterable
from dataclasses import dataclass, field

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA, TIME = 1, 2
TIMEOUT_S = 120.0  # generous: the machine may be loaded


@dataclass
class Session:
    """What a client saw: serverInfo, the advertised channels by topic, the message data
    frames per topic as (log time [ns], payload) and the broadcast times [ns]."""

    info: dict
    channels: dict[str, dict]
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)
    times: list[int] = field(default_factory=list)


def watch(url: str, topics: Iterable[str] | None = None, timeout: float = TIMEOUT_S) -> Session:
    """Connect to `url`, read serverInfo and advertise, subscribe to `topics` (default:
    every advertised one), then take every frame until the server closes the connection.
    Raises TimeoutError if nothing comes for `timeout` [s], KeyError for a topic that is
    not advertised."""
    with connect(url, subprotocols=[SUBPROTOCOL], open_timeout=timeout, max_size=None) as ws:
        if ws.subprotocol != SUBPROTOCOL:
            raise ValueError(f"{url} speaks {ws.subprotocol!r}, not {SUBPROTOCOL}")
        info = json.loads(ws.recv(timeout=timeout))
        advertise = json.loads(ws.recv(timeout=timeout))
        if info.get("op") != "serverInfo" or advertise.get("op") != "advertise":
            raise ValueError(f"expected serverInfo then advertise, got {info} and {advertise}")
        session = Session(info, {c["topic"]: c for c in advertise["channels"]})
        topics = list(session.channels if topics is None else topics)
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": i, "channelId": session.channels[t]["id"]} for i, t in enumerate(topics)]}))
        session.messages = {t: [] for t in topics}
        try:
            while True:
                frame = ws.recv(timeout=timeout)
                if isinstance(frame, str):
                    continue  # status and other JSON operations
                if frame[0] == MESSAGE_DATA:
                    subscription, log_time = struct.unpack_from("<IQ", frame, 1)
                    session.messages[topics[subscription]].append((log_time, frame[13:]))
                elif frame[0] == TIME:
                    session.times.append(struct.unpack_from("<Q", frame, 1)[0])
        except ConnectionClosed:
            pass
    return session
