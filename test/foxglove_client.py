"""An independent Foxglove WebSocket client (protocol `foxglove.sdk.v1`) for the viewer's tests.

Written from the protocol, not from foxglove-sdk: JSON text frames (serverInfo, advertise),
a subscribe request, and binary MessageData frames (opcode 1, uint32 subscription id, uint64
log time in ns, then the payload: here the message's CDR bytes), decoded with mcap_ros2's
dynamic decoder from the ros2msg schema the server advertised.
"""

from __future__ import annotations

import json
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from mcap_ros2._dynamic import generate_dynamic
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 1


@dataclass
class Received:
    """What the client heard: channels by topic, decoded messages by topic with their log times."""

    server: dict[str, Any] = field(default_factory=dict)
    channels: dict[str, dict[str, Any]] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, Any]]] = field(default_factory=dict)
    raw: dict[str, list[bytes]] = field(default_factory=dict)
    error: str = ""


class FoxgloveClient(threading.Thread):
    """Connects (retrying until `deadline`), subscribes to `topics` as they are advertised, decodes until stopped."""

    def __init__(self, port: int, topics: list[str], *, connect_within: float = 120.0, decode: bool = True) -> None:
        super().__init__(daemon=True)
        self.port, self.topics, self.connect_within, self.decode = port, topics, connect_within, decode
        self.got = Received()
        self.stop_event = threading.Event()
        self.connected = threading.Event()

    def run(self) -> None:
        deadline = time.monotonic() + self.connect_within
        while not self.stop_event.is_set():
            try:
                with connect(f"ws://127.0.0.1:{self.port}", subprotocols=[SUBPROTOCOL], open_timeout=5,
                             max_size=None) as ws:
                    self.connected.set()
                    self._session(ws)
                return
            except (OSError, ConnectionClosed) as exc:
                if self.connected.is_set() or time.monotonic() > deadline:
                    self.got.error = self.got.error or repr(exc)
                    return
                time.sleep(0.2)

    def _session(self, ws: Any) -> None:
        decoders: dict[int, tuple[str, Any]] = {}  # subscription id -> (topic, decoder)
        next_sub = 1
        while not self.stop_event.is_set():
            try:
                frame = ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            except ConnectionClosed:
                return
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg.get("op") == "serverInfo":
                    self.got.server = msg
                elif msg.get("op") == "advertise":
                    subs = []
                    for ch in msg["channels"]:
                        self.got.channels[ch["topic"]] = ch
                        if ch["topic"] in self.topics:
                            decode = generate_dynamic(ch["schemaName"], ch["schema"])[ch["schemaName"]]
                            decoders[next_sub] = (ch["topic"], decode)
                            subs.append({"id": next_sub, "channelId": ch["id"]})
                            next_sub += 1
                    if subs:
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                continue
            if frame[0] != MESSAGE_DATA:
                continue
            sub, stamp = struct.unpack_from("<IQ", frame, 1)
            topic, decode = decoders[sub]
            payload = bytes(frame[13:])
            self.got.raw.setdefault(topic, []).append(payload)
            if self.decode:  # a benchmark's client only takes the bytes (a viewer app decodes in its own process)
                self.got.messages.setdefault(topic, []).append((stamp, decode(payload)))

    def finish(self, timeout: float = 10.0) -> Received:
        """Stop listening and return what was heard."""
        self.stop_event.set()
        self.join(timeout)
        return self.got
