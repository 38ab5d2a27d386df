"""rosbag2-compatible MCAP writer (profile ros2, ros2msg schemas, cdr channels with QoS metadata)."""

from __future__ import annotations

import os
import struct
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from mcap.writer import CompressionType, Writer

from para_sim_ros.recording import schemas

#: Chunk size, bytes: a SIGKILL loses at most the open chunk (a fraction of a second of a stick).
CHUNK_SIZE = 64 * 1024
#: rosbag2's encoding of an infinite duration in offered_qos_profiles.
INFINITE = {"sec": 2147483647, "nsec": 4294967295}


def qos_yaml(profiles: list[dict[str, Any]]) -> str:
    """offered_qos_profiles in rosbag2's YAML (history, depth, reliability, durability, durations)."""
    lines = []
    for p in profiles:
        lines.append(f"- history: {p.get('history', 1)}")
        for key in ("depth", "reliability", "durability"):
            lines.append(f"  {key}: {p.get(key, 0)}")
        for key in ("deadline", "lifespan"):
            d = p.get(key, INFINITE)
            lines += [f"  {key}:", f"    sec: {d['sec']}", f"    nsec: {d['nsec']}"]
        lines.append(f"  liveliness: {p.get('liveliness', 1)}")
        d = p.get("liveliness_lease_duration", INFINITE)
        lines += ["  liveliness_lease_duration:", f"    sec: {d['sec']}", f"    nsec: {d['nsec']}"]
        avoid = str(p.get("avoid_ros_namespace_conventions", False)).lower()
        lines.append(f"  avoid_ros_namespace_conventions: {avoid}")
    return "\n".join(lines) + ("\n" if lines else "")


def header_stamp_ns(data: bytes) -> int:
    """The stamp (ns) at the start of a CDR payload whose first field is a Header or a Time."""
    little = data[1] in (0x01, 0x03)  # CDR_LE / PL_CDR_LE encapsulation
    sec, nanosec = struct.unpack_from("<iI" if little else ">iI", data, 4)
    return sec * 1_000_000_000 + nanosec


class _DirectFile:
    """A file whose every write reaches the OS at once (not RawIOBase, which mcap would buffer)."""

    def __init__(self, path: str | Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._offset = 0

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
            self._offset += n
        return len(data)

    def tell(self) -> int:
        return self._offset

    def flush(self) -> None:
        """Nothing is held back."""

    def close(self) -> None:
        os.close(self._fd)


class McapWriter:
    """Context-managed MCAP writer: one schema per type, one channel per topic, raw CDR messages."""

    def __init__(self, output: str | Path | IO[bytes], *, chunk_size: int = CHUNK_SIZE) -> None:
        # Unbuffered: every finished chunk reaches the file at once, so a SIGKILL loses only the open one.
        self._own = not hasattr(output, "write")
        self._stream = _DirectFile(output) if self._own else output
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="para_sim_ros")
        self._schemas: dict[str, int] = {}
        self._stamped: dict[int, bool] = {}
        self.counts: dict[str, int] = {}
        self._topics: dict[int, str] = {}
        self._finished = False

    def __enter__(self) -> McapWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.finish()

    def add_channel(self, topic: str, type_name: str, *, qos: list[dict[str, Any]] | None = None) -> int:
        """Register a topic of a type ('pkg/msg/Type'); returns the channel id."""
        pkg, name = schemas.normalise(type_name)
        full = f"{pkg}/msg/{name}"
        if full not in self._schemas:
            self._schemas[full] = self._writer.register_schema(
                name=full, encoding="ros2msg", data=schemas.definition(full).encode())
        cid = self._writer.register_channel(topic=topic, message_encoding="cdr", schema_id=self._schemas[full],
                                            metadata={"offered_qos_profiles": qos_yaml(qos or [])})
        self._stamped[cid] = schemas.stamped(full)
        self._topics[cid] = topic
        self.counts.setdefault(topic, 0)
        return cid

    def write(self, channel_id: int, data: bytes, *, log_time_ns: int) -> None:
        """Write CDR bytes as received; publish time is the header stamp where there is one."""
        publish = header_stamp_ns(data) if self._stamped[channel_id] and len(data) >= 12 else log_time_ns
        self._writer.add_message(channel_id=channel_id, log_time=log_time_ns, data=data, publish_time=publish,
                                 sequence=self.counts[self._topics[channel_id]])
        self.counts[self._topics[channel_id]] += 1

    def finish(self) -> None:
        """Write the summary and indexes and close the file (idempotent)."""
        if self._finished:
            return
        self._finished = True
        self._writer.finish()
        if self._own:
            self._stream.close()
