"""rosbag2-compatible recordings: MCAP (profile ros2, ros2msg schemas, cdr channels) and bag directories.

Written as rosbag2's Jazzy MCAP storage plugin writes them (rosbag2 `jazzy`,
rosbag2_storage_mcap/src/mcap_storage.cpp; rosbag2_storage yaml.hpp, metadata version 9):
channels carry `offered_qos_profiles` and `topic_type_hash`, a `rosbag2` metadata record
holds `serialized_metadata`, and the bag directory's `metadata.yaml` the same map.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path
from types import TracebackType
from typing import IO, Any, cast

import yaml
from mcap.writer import CompressionType, Writer

from para_sim_ros.fileio import atomic_write_text
from para_sim_ros.recording import schemas

#: Chunk size, bytes: a SIGKILL loses at most the open chunk (a fraction of a second of a stick).
CHUNK_SIZE = 64 * 1024
#: rmw's infinite duration as rosbag2 (metadata version 9) writes it.
INFINITE = {"sec": 9223372036, "nsec": 854775807}
#: rosbag2's metadata version in Jazzy (rosbag2_storage bag_metadata.hpp).
METADATA_VERSION = 9
#: The QoS keys of one offered profile, in rosbag2's order.
QOS_KEYS = ("history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
            "liveliness_lease_duration", "avoid_ros_namespace_conventions")
_QOS_DEFAULTS = {"history": "unknown", "depth": 0, "reliability": "reliable", "durability": "volatile",
                 "deadline": INFINITE, "lifespan": INFINITE, "liveliness": "automatic",
                 "liveliness_lease_duration": INFINITE, "avoid_ros_namespace_conventions": False}


def qos_profiles(profiles: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Offered QoS profiles with every key rosbag2 writes, in its order (policies by name, v9)."""
    def value(p: dict[str, Any], key: str) -> Any:
        v = p.get(key, _QOS_DEFAULTS[key])
        return dict(v) if isinstance(v, dict) else v  # a copy: shared dicts would become YAML anchors

    return [{k: value(p, k) for k in QOS_KEYS} for p in profiles]


def qos_yaml(profiles: list[dict[str, Any]]) -> str:
    """offered_qos_profiles as rosbag2 puts it in a channel's metadata: the YAML of the profile list."""
    return yaml.safe_dump(qos_profiles(profiles), sort_keys=False, default_flow_style=False) if profiles else ""


def header_stamp_ns(data: bytes) -> int:
    """The stamp (ns) at the start of a CDR payload whose first field is a Header or a Time."""
    little = data[1] in (0x01, 0x03)  # CDR_LE / PL_CDR_LE encapsulation
    sec, nanosec = struct.unpack_from("<iI" if little else ">iI", data, 4)
    return int(sec) * 1_000_000_000 + int(nanosec)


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
        self._own = isinstance(output, (str, Path))
        self._stream: _DirectFile | IO[bytes] = _DirectFile(output) if isinstance(output, (str, Path)) else output
        self._writer = Writer(cast(IO[Any], self._stream), chunk_size=chunk_size, compression=CompressionType.ZSTD)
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

    def add_channel(self, topic: str, type_name: str, *, qos: list[dict[str, Any]] | None = None,
                    type_hash: str = "") -> int:
        """Register a topic of a type ('pkg/msg/Type', its RIHS01_ hash if known); returns the channel id."""
        pkg, name = schemas.normalise(type_name)
        full = f"{pkg}/msg/{name}"
        if full not in self._schemas:
            self._schemas[full] = self._writer.register_schema(
                name=full, encoding="ros2msg", data=schemas.definition(full).encode())
        cid = self._writer.register_channel(topic=topic, message_encoding="cdr", schema_id=self._schemas[full],
                                            metadata={"offered_qos_profiles": qos_yaml(qos or []),
                                                      "topic_type_hash": type_hash})
        self._stamped[cid] = schemas.stamped(full)
        self._topics[cid] = topic
        self.counts.setdefault(topic, 0)
        return cid

    def write(self, channel_id: int, data: bytes, *, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Write CDR bytes as received; publish time the send time (rosbag2), else the header stamp if any."""
        if publish_time_ns is not None:
            publish = publish_time_ns
        else:
            publish = header_stamp_ns(data) if self._stamped[channel_id] and len(data) >= 12 else log_time_ns
        self._writer.add_message(channel_id=channel_id, log_time=log_time_ns, data=data, publish_time=publish,
                                 sequence=self.counts[self._topics[channel_id]])
        self.counts[self._topics[channel_id]] += 1

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """An MCAP metadata record (rosbag2 writes `rosbag2` with `serialized_metadata`)."""
        self._writer.add_metadata(name, data)

    def finish(self) -> None:
        """Write the summary and indexes and close the file (idempotent)."""
        if self._finished:
            return
        self._finished = True
        self._writer.finish()  # type: ignore[no-untyped-call]  # mcap's Writer.finish carries no annotations
        if self._own:
            self._stream.close()


def bag_file_name(directory: Path) -> str:
    """The .mcap rosbag2 writes inside a bag directory: <bag name>_0.mcap."""
    return f"{directory.name}_0.mcap"


class BagWriter:
    """A rosbag2 bag directory: `<name>_0.mcap` and, once finished, `metadata.yaml` (version 9).

    log_time is the receive time and publish_time the send time, as rosbag2 records them.
    The `rosbag2` metadata record inside the MCAP carries the same map as metadata.yaml
    (without its `rosbag2_bagfile_information` key). A bag cut by SIGKILL has no metadata.yaml
    (as rosbag2's): `analyze --recover` reads its .mcap.
    """

    def __init__(self, directory: str | Path, *, chunk_size: int = CHUNK_SIZE) -> None:
        d = Path(directory)
        if d.exists() and (not d.is_dir() or any(d.iterdir())):
            raise FileExistsError(f"{d} exists and is not an empty directory (a bag is never overwritten)")
        d.mkdir(parents=True, exist_ok=True)
        self.directory = d
        self.mcap_path = d / bag_file_name(d)
        self.mcap = McapWriter(self.mcap_path, chunk_size=chunk_size)
        self._topics: dict[int, dict[str, Any]] = {}
        self._first: int | None = None
        self._last = 0
        self._finished = False

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.finish()

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic."""
        return self.mcap.counts

    def add_channel(self, topic: str, type_name: str, *, qos: list[dict[str, Any]] | None = None,
                    type_hash: str = "") -> int:
        """Register a topic; returns the channel id."""
        cid = self.mcap.add_channel(topic, type_name, qos=qos, type_hash=type_hash)
        pkg, name = schemas.normalise(type_name)
        self._topics[cid] = {"name": topic, "type": f"{pkg}/msg/{name}", "serialization_format": "cdr",
                             "offered_qos_profiles": qos_profiles(qos or []), "type_description_hash": type_hash}
        return cid

    def write(self, channel_id: int, data: bytes, *, log_time_ns: int, publish_time_ns: int) -> None:
        """One message as received: receive time (log time) and send time (publish time), ns since the epoch."""
        self.mcap.write(channel_id, data, log_time_ns=log_time_ns, publish_time_ns=publish_time_ns)
        self._first = log_time_ns if self._first is None else min(self._first, log_time_ns)
        self._last = max(self._last, log_time_ns)

    def metadata(self) -> dict[str, Any]:
        """The bag's rosbag2_bagfile_information map (metadata version 9)."""
        start = self._first if self._first is not None else 2**63 - 1  # rosbag2's empty bag
        duration = self._last - self._first if self._first is not None else 0
        total = sum(self.counts.values())
        name = self.mcap_path.name
        return {
            "version": METADATA_VERSION, "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration}, "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": total,
            "topics_with_message_count": [{"topic_metadata": meta, "message_count": self.counts[meta["name"]]}
                                          for meta in self._topics.values()],
            "compression_format": "", "compression_mode": "", "relative_file_paths": [name],
            "files": [{"path": name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": total}],
            "custom_data": None, "ros_distro": os.environ.get("ROS_DISTRO", "jazzy")}

    def finish(self) -> None:
        """The rosbag2 record and the MCAP's summary, then metadata.yaml (idempotent)."""
        if self._finished:
            return
        self._finished = True
        info = self.metadata()
        self.mcap.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(info, sort_keys=False)})
        self.mcap.finish()
        atomic_write_text(self.directory / "metadata.yaml",
                          yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False))
