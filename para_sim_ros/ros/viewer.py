"""Viewer node: the drop's topics served live to Foxglove over its WebSocket protocol (foxglove-sdk).

What foxglove_bridge does, without a ROS install: every matching topic (the drop's, /tf,
/tf_static, diagnostics, clock) taken raw and served on a Foxglove channel with its ros2msg
schema (the .msg text with its dependencies, as a bag holds it) and the CDR bytes as received,
advertised as the topic appears. The server listens on 127.0.0.1 only. It never slows the
graph: a topic is read only while a client watches it, best-effort with a short queue (a
reader that falls behind loses samples, the simulator never waits for it), and the server
drops the oldest messages for a client that cannot keep up (its per-client backlog). A
latched state topic's last message is sent again when a client subscribes to it later (the
scenario, the phases, /tf_static). Between drops (no publishers) a topic has no reader; the
next drop's publishers give it a new one, with their QoS.
"""

from __future__ import annotations

import functools
import threading
import time
from typing import Any

import foxglove
from foxglove.websocket import ChannelView, Client, ServerListener
from rclpy.node import Node

from para_sim_ros.errors import ConfigError
from para_sim_ros.recording.schemas import SchemaError, definition
from para_sim_ros.ros.discovery import (
    latched,
    message_class,
    new_topics,
    own_parameter,
    reader_qos,
    subscribe_raw,
    topic_patterns,
)
from para_sim_ros.ros.spin import counts_line, spin
from para_sim_ros.ros.status import StatusFile
from para_sim_ros.ros.topics import EVENTS_TOPIC

#: The default topics, relative to the viewer's namespace, and the TF trees.
DEFAULT_TOPICS = ["airdrop/.*", "clock", "diagnostics", "tf", "tf_static"]
#: Foxglove's usual port (foxglove_bridge's default).
DEFAULT_PORT = 8765
#: The host the server binds: this machine only (the product never serves beyond loopback).
HOST = "127.0.0.1"
#: Reader depth of a stream topic: a few ticks; older samples are dropped, never waited for.
STREAM_DEPTH = 5
#: Messages queued per client before the server drops the oldest (foxglove-sdk's backlog).
CLIENT_BACKLOG = 256


class _Resend(ServerListener):
    """Server listener: a client subscribing to a latched state topic gets its last message again.

    Only the latched states (the scenario, the phases, tf_static; not the events' history): the SDK
    logs to every subscribed client, so the clients already watching get that one message twice,
    which for a state is harmless (a stream with history, such as the events, is not re-sent).
    """

    def __init__(self) -> None:
        self.last: dict[int, tuple[Any, bytes, int]] = {}  # channel id -> (channel, data, log time)
        self.lock = threading.Lock()

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        """Called from the server's thread when a client subscribes."""
        with self.lock:
            held = self.last.get(channel.id)
        if held is not None:
            ch, data, stamp = held
            ch.log(data, log_time=stamp)



class Viewer(Node):
    """Serves every topic matching `topics` (regexes) to Foxglove clients on 127.0.0.1:`port`."""

    def __init__(self) -> None:
        super().__init__("viewer")
        self.patterns = topic_patterns(own_parameter(self, "topics", DEFAULT_TOPICS), self.get_namespace())
        port = own_parameter(self, "port", DEFAULT_PORT)
        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise ConfigError("port", f"{port!r} is not a TCP port in [0, 65535] (0: any free port)")
        self.resend = _Resend()
        try:
            self.server = foxglove.start_server(name="para_sim_ros", host=HOST, port=port,
                                                server_listener=self.resend, message_backlog_size=CLIENT_BACKLOG)
        except RuntimeError as exc:  # the port is taken
            raise ConfigError("port", f"cannot serve on {HOST}:{port} ({exc})") from None
        self.channels: dict[str, foxglove.Channel | None] = {}  # None: a type it cannot serve
        self.types: dict[str, str] = {}
        self.readers: dict[str, Any] = {}  # topic -> its subscription, while a client watches it
        self.counts: dict[str, int] = {}
        self.create_timer(0.2, self._discover)
        self._discover()
        self.get_logger().info(f"serving {[p.pattern for p in self.patterns]} to Foxglove at "
                               f"ws://{HOST}:{self.server.port}")
        self.status = StatusFile(self)
        self.status.write("serving", address=f"ws://{HOST}:{self.server.port}")

    def _discover(self) -> None:
        """Advertise a channel for each new matching topic; read a topic only while a client subscribes to it.

        As foxglove_bridge does: a topic nobody watches costs the graph nothing (no reader, no
        DDS delivery); a latched topic's reader, made when a client subscribes, gets its last
        message from DDS (transient local).
        """
        for topic, type_name, _infos in new_topics(self, self.patterns, self.channels):
            try:
                schema = foxglove.Schema(name=type_name, encoding="ros2msg", data=definition(type_name).encode())
            except SchemaError as exc:  # a type whose .msg is not installed: say so once, skip it
                self.get_logger().warning(f"not serving {topic}: {exc}")
                self.channels[topic] = None
                continue
            self.channels[topic] = foxglove.Channel(topic, schema=schema, message_encoding="cdr")
            self.types[topic] = type_name
            self.get_logger().info(f"serving {topic} [{type_name}]")
        for topic, channel in self.channels.items():
            if channel is None:
                continue
            watched, reading = channel.has_sinks(), topic in self.readers
            if watched and not reading:  # a reader's QoS is made from publishers that exist
                infos = self.get_publishers_info_by_topic(topic)
                if not infos:
                    continue
                # a latched state, not the events (a latched stream with history; DDS discovery
                # does not carry a writer's depth, so the stream is known by its name)
                state = latched(infos) and not topic.endswith("/" + EVENTS_TOPIC)
                self.readers[topic] = subscribe_raw(
                    self, message_class(self.types[topic]), topic,
                    functools.partial(self._forward, topic, channel, keep=state),
                    reader_qos(infos, depth=STREAM_DEPTH, best_effort=True))
            elif reading and (not watched or self.count_publishers(topic) == 0):
                # nobody watches, or the publishers went (between drops: the next one's QoS may differ)
                self.destroy_subscription(self.readers.pop(topic))
                with self.resend.lock:
                    self.resend.last.pop(channel.id(), None)  # a later subscriber gets no stale message

    def _forward(self, topic: str, channel: foxglove.Channel, data: bytes, info: dict[str, Any], keep: bool) -> None:
        """One message to every subscribed client, stamped with its receive time (ns since the epoch)."""
        stamp = info.get("received_timestamp") or time.time_ns()
        channel.log(data, log_time=stamp)
        if keep:
            with self.resend.lock:
                self.resend.last[channel.id()] = (channel, data, stamp)
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def close(self) -> None:
        """Stop the server and report what was served."""
        self.server.stop()
        self.get_logger().info(counts_line("served", self.counts))
        self.status.write("finished", served=dict(self.counts))


def main(args: list[str] | None = None) -> int:
    """Serve until SIGINT or SIGTERM; exit 0 (2 on a bad parameter, or a port that is taken)."""
    return spin(Viewer, "viewer", args)


def entry() -> None:
    """Console script `viewer`."""
    raise SystemExit(main())


if __name__ == "__main__":
    entry()
