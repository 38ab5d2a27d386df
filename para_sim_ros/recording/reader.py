"""Reading recordings without rclpy: validation with clear errors, decoding with mcap-ros2-support."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_ros2.decoder import DecoderFactory

MAGIC = b"\x89MCAP0\r\n"


class RecordingError(ValueError):
    """A recording is missing, empty, not MCAP, truncated or without the expected topics."""


@dataclass(frozen=True)
class Decoded:
    """One message: topic, type ('pkg/msg/Type'), log and publish time (ns), raw CDR and decoded object."""

    topic: str
    type_name: str
    log_time: int
    publish_time: int
    data: bytes
    message: Any


def check_file(path: str | Path) -> Path:
    """The path of an existing, non-empty file that starts with the MCAP magic."""
    p = Path(path)
    if not p.is_file():
        raise RecordingError(f"{p}: no such file")
    if p.stat().st_size == 0:
        raise RecordingError(f"{p}: the file is empty")
    with p.open("rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise RecordingError(f"{p}: not an MCAP file (bad magic)")
    return p


def _has_footer(p: Path) -> bool:
    """Whether the file ends with the MCAP magic (a finished file)."""
    with p.open("rb") as f:
        f.seek(0, 2)
        if f.tell() < 2 * len(MAGIC):
            return False
        f.seek(-len(MAGIC), 2)
        return f.read() == MAGIC


def _records(p: Path, recover: bool) -> Iterator[Schema | Channel | Message]:
    """Schema, channel and message records in file order; with recover, stop quietly at a broken tail."""
    with p.open("rb") as f:
        stream = StreamReader(f, skip_magic=False)
        try:
            for record in stream.records:
                if isinstance(record, Chunk):
                    yield from (r for r in breakup_chunk(record) if isinstance(r, (Schema, Channel, Message)))
                elif isinstance(record, (Schema, Channel, Message)):
                    yield record
        except (McapError, EOFError, ValueError, OSError, Exception) as exc:  # the open chunk of a killed writer
            if not recover:
                raise RecordingError(f"{p}: truncated or corrupt MCAP ({type(exc).__name__})") from None


def read(path: str | Path, *, topics: set[str] | None = None, recover: bool = False) -> Iterator[Decoded]:
    """Every message (optionally only some topics), decoded, in file order.

    A file without its footer (a recorder killed by SIGKILL) is refused unless recover,
    which returns everything up to the last complete chunk.
    """
    p = check_file(path)
    if not recover and not _has_footer(p):
        raise RecordingError(f"{p}: truncated MCAP (no footer: the recorder did not finish); "
                             "use --recover to read its complete chunks")
    if not recover:
        try:
            with p.open("rb") as f:
                summary = make_reader(f).get_summary()
        except (McapError, Exception):  # noqa: BLE001 - any parse failure is a corrupt file
            raise RecordingError(f"{p}: corrupt MCAP summary") from None
        if summary is None:
            raise RecordingError(f"{p}: MCAP without a summary (not finished)")
    factory = DecoderFactory()
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    decoders: dict[int, Any] = {}
    for rec in _records(p, recover):
        if isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            channels[rec.id] = rec
        else:
            ch = channels.get(rec.channel_id)
            if ch is None or (topics is not None and ch.topic not in topics):
                continue
            schema = schemas[ch.schema_id]
            if rec.channel_id not in decoders:
                decoders[rec.channel_id] = factory.decoder_for(ch.message_encoding, schema)
            yield Decoded(ch.topic, schema.name, rec.log_time, rec.publish_time, rec.data,
                          decoders[rec.channel_id](rec.data))


def topics(path: str | Path, *, recover: bool = False) -> dict[str, dict[str, Any]]:
    """Per topic: type, message count and QoS metadata (from the summary, or by scanning)."""
    p = check_file(path)
    out: dict[str, dict[str, Any]] = {}
    if not recover and _has_footer(p):
        with p.open("rb") as f:
            summary = make_reader(f).get_summary()
        if summary is not None and summary.statistics is not None:
            for cid, ch in summary.channels.items():
                out[ch.topic] = {"type": summary.schemas[ch.schema_id].name, "metadata": dict(ch.metadata),
                                 "count": summary.statistics.channel_message_counts.get(cid, 0)}
            return out
    for msg in read(p, recover=True):
        entry = out.setdefault(msg.topic, {"type": msg.type_name, "metadata": {}, "count": 0})
        entry["count"] += 1
    return out
