"""Recorder node: raw subscriptions to matching topics written to a rosbag2 bag (`ros2 bag record -s mcap`)."""

from __future__ import annotations

import functools
import time
from pathlib import Path
from typing import Any

from rclpy.duration import Duration
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.qos import QoSProfile

from para_sim_ros.errors import ConfigError
from para_sim_ros.recording.schemas import SchemaError
from para_sim_ros.recording.writer import INFINITE, BagWriter
from para_sim_ros.ros.discovery import (
    message_class,
    new_topics,
    own_parameter,
    reader_qos,
    subscribe_raw,
    topic_patterns,
)
from para_sim_ros.ros.spin import counts_line, spin
from para_sim_ros.ros.status import StatusFile

#: The default topics, relative to the recorder's namespace (`-r __ns:=/team2` records that drop).
DEFAULT_TOPICS = ["airdrop/.*", "clock", "diagnostics", "tf", "tf_static"]
#: Wall time the recorder spends at most taking already-delivered messages after a stop signal, s.
DRAIN_TIMEOUT = 10.0
#: Subscription depth: deep enough that a burst from a fast simulator is not dropped on our side.
DEPTH = 1000


def _duration(d: Duration) -> dict[str, int]:
    """A QoS duration in rosbag2's sec/nsec form (rmw's infinite is rosbag2's infinite)."""
    ns = max(0, d.nanoseconds)
    if ns // 1_000_000_000 >= INFINITE["sec"]:
        return dict(INFINITE)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def offered(profile: QoSProfile) -> dict[str, Any]:
    """A publisher's QoS as rosbag2 (metadata version 9) writes it in offered_qos_profiles: policies by name."""
    return {"history": profile.history.short_key, "depth": int(profile.depth),
            "reliability": profile.reliability.short_key, "durability": profile.durability.short_key,
            "deadline": _duration(profile.deadline), "lifespan": _duration(profile.lifespan),
            "liveliness": profile.liveliness.short_key,
            "liveliness_lease_duration": _duration(profile.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions)}


def type_hash(infos: list[Any]) -> str:
    """The topic's RIHS01_ type hash if every publisher reports the same one, else "" (as rosbag2)."""
    hashes = {str(i.topic_type_hash) for i in infos}
    return hashes.pop() if len(hashes) == 1 and next(iter(hashes), "").startswith("RIHS") else ""


class Recorder(Node):
    """Subscribes raw to every topic matching `topics` (regexes), also those that appear later."""

    def __init__(self) -> None:
        super().__init__("recorder")
        self.patterns = topic_patterns(own_parameter(self, "topics", DEFAULT_TOPICS), self.get_namespace())
        out = Path(str(own_parameter(self, "output", "recording")))
        if out.suffix == ".mcap" or not out.name:
            raise ConfigError("output", f"{out}: give the bag directory (rosbag2 writes <dir>/<dir>_0.mcap and "
                                        "metadata.yaml), not a file name")
        try:
            self.writer = BagWriter(out)
        except FileExistsError as exc:
            raise ConfigError("output", str(exc)) from None
        except OSError as exc:
            raise ConfigError("output", f"cannot create {out}: {exc.strerror}") from None
        self.output = out
        self.channels: dict[str, int] = {}
        self.skipped: set[str] = set()  # topics matching `topics` whose type cannot be recorded
        self.failed = ""  # why the file system refused a write (the recording stopped there)
        self.status = StatusFile(self)
        self.status.write("recording", topics=[])
        self.create_timer(0.2, self._discover)
        self._discover()
        self.get_logger().info(f"recording {[p.pattern for p in self.patterns]} to the bag {out}")

    def _discover(self) -> None:
        """Subscribe to matching topics not yet recorded, with QoS compatible with their publishers."""
        known = len(self.channels)
        for topic, type_name, infos in new_topics(self, self.patterns, self.channels.keys() | self.skipped):
            try:  # a type it has no message class or .msg for (a service's event topic): said once, skipped
                cls = message_class(type_name)
                cid = self.writer.add_channel(topic, type_name, qos=[offered(i.qos_profile) for i in infos],
                                              type_hash=type_hash(infos))
            except (SchemaError, ImportError, AttributeError, ValueError) as exc:
                self.skipped.add(topic)
                self.get_logger().error(f"not recording {topic}: its type {type_name!r:.80} cannot be recorded "
                                        f"({type(exc).__name__})")
                continue
            self.channels[topic] = cid
            subscribe_raw(self, cls, topic, functools.partial(self._write, cid),
                          reader_qos(infos, depth=DEPTH))
            self.get_logger().info(f"recording {topic} [{type_name}]")
        if len(self.channels) > known:  # the new ones said once per pass
            self.status.write("recording", topics=sorted(self.channels))

    def _write(self, channel: int, data: bytes, info: dict[str, Any]) -> None:
        """One message: log time the receive time, publish time the send time (rmw's, ns since the epoch).

        A write the file system refuses (a full disk, a file-size limit) stops the recording, said
        once: what was written stays readable (`analyze --recover`), never a traceback a message.
        """
        if self.failed:
            return
        received = info.get("received_timestamp") or time.time_ns()
        try:
            self.writer.write(channel, data, log_time_ns=received,
                              publish_time_ns=info.get("source_timestamp") or received)
        except OSError as exc:
            self.failed = exc.strerror or type(exc).__name__
            self.get_logger().error(f"cannot write the bag {self.output} ({self.failed}): recording stopped; what "
                                    "was written is kept (read it with analyze --recover)")

    def drain(self, executor: Executor) -> None:
        """Before finishing: take every message DDS has already delivered, until a round adds none (bounded)."""
        end = time.monotonic() + DRAIN_TIMEOUT
        last = -1
        while time.monotonic() < end and sum(self.writer.counts.values()) != last:
            last = sum(self.writer.counts.values())
            for _ in range(20):
                executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        """Finish the file (summary, indexes) and report what was written; a refused write is said, not raised."""
        try:
            self.writer.finish()
        except OSError as exc:  # the summary or metadata.yaml could not be written either
            self.failed = self.failed or exc.strerror or type(exc).__name__
            self.get_logger().error(f"cannot finish the bag {self.output} ({exc.strerror}): its complete chunks "
                                    "are readable with analyze --recover")
        self.get_logger().info(counts_line("recorded", self.writer.counts))
        self.status.write("failed" if self.failed else "finished", recorded=dict(self.writer.counts),
                          **({"error": self.failed} if self.failed else {}))


def main(args: list[str] | None = None) -> int:
    """Record until SIGINT or SIGTERM, then finish the file; exit 0 (2 on a bad parameter)."""
    return spin(Recorder, "recorder", args)


def entry() -> None:
    """Console script `recorder`."""
    raise SystemExit(main())


if __name__ == "__main__":
    entry()
