"""Reading recordings without rclpy: validation with clear errors, decoding with mcap-ros2-support."""

from __future__ import annotations

import zlib
from collections.abc import Callable, Iterator, Mapping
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


#: Largest metadata.yaml read, bytes (rosbag2's is a few kB; more is not a bag's).
MAX_METADATA_BYTES = 1 << 20


def bag_file(bag: Path) -> Path:
    """The .mcap a rosbag2 bag directory names in its metadata.yaml, inside the directory.

    Without metadata.yaml (a recorder killed by SIGKILL never writes it) the directory's one
    .mcap. Either way the file must be in the directory itself: a name with a path in it, or a
    symlink that leads out of the directory, is refused (never read for a caller).
    """
    meta = bag / "metadata.yaml"
    if meta.exists():
        import yaml

        if meta.is_symlink() and meta.resolve().parent != bag.resolve():
            raise RecordingError(f"{meta}: a symlink out of the bag directory (not read)")
        try:
            if not meta.is_file() or meta.stat().st_size > MAX_METADATA_BYTES:
                raise RecordingError(f"{meta}: not a regular file of at most {MAX_METADATA_BYTES} bytes")
            doc = yaml.safe_load(meta.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, yaml.YAMLError, RecursionError, ValueError):
            raise RecordingError(f"{meta}: not readable rosbag2 metadata (YAML)") from None
        info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
        names = info.get("relative_file_paths") if isinstance(info, dict) else None
        if not isinstance(names, list) or len(names) != 1 or not isinstance(names[0], str):
            raise RecordingError(f"{meta}: expected rosbag2_bagfile_information.relative_file_paths naming one file")
        name = names[0]
        if Path(name).name != name or name in ("", ".", ".."):
            raise RecordingError(f"{meta}: its file is not a plain name in the bag directory")
        p = bag / name
    else:
        files = sorted(bag.glob("*.mcap"))
        if len(files) != 1:
            raise RecordingError(f"{bag}: a bag directory with {len(files)} .mcap files (expected one)")
        p = files[0]
    if p.is_symlink() and p.resolve().parent != bag.resolve():
        raise RecordingError(f"{p}: a symlink out of the bag directory (not read)")
    return p


def check_file(path: str | Path) -> Path:
    """The path of an existing, non-empty file that starts with the MCAP magic (a bag directory: its file)."""
    p = Path(path)
    if p.is_dir():
        p = bag_file(p)
    if not p.is_file():
        raise RecordingError(f"{p}: no such file" if not p.exists() else f"{p}: not a regular file")
    try:
        if p.stat().st_size == 0:
            raise RecordingError(f"{p}: the file is empty")
        with p.open("rb") as f:
            if f.read(len(MAGIC)) != MAGIC:
                raise RecordingError(f"{p}: not an MCAP file (bad magic)")
    except OSError as exc:
        raise RecordingError(f"{p}: cannot read it ({exc.strerror})") from None
    return p


def _has_footer(p: Path) -> bool:
    """Whether the file ends with the MCAP magic (a finished file)."""
    with p.open("rb") as f:
        f.seek(0, 2)
        if f.tell() < 2 * len(MAGIC):
            return False
        f.seek(-len(MAGIC), 2)
        return f.read() == MAGIC


#: Largest chunk accepted once decompressed, bytes (a recorder writes 1 MiB chunks).
MAX_CHUNK = 256 << 20
#: Largest compression ratio believed of a chunk (zstd on pose streams: ~3-10); a chunk that
#: declares more is refused before anything is decompressed.
MAX_RATIO = 200


@dataclass
class Recovery:
    """What a read with recover kept: messages, and where and why it stopped (None: the whole file)."""

    messages: int = 0
    stopped_at: int | None = None  # byte offset of the record that could not be read
    file_size: int = 0
    reason: str | None = None

    def describe(self) -> str:
        """One line for the user."""
        if self.stopped_at is None:
            return f"read all {self.messages} messages"
        return (f"read {self.messages} messages; stopped at byte {self.stopped_at} of {self.file_size} "
                f"({self.file_size - self.stopped_at} bytes dropped): {self.reason}")


def _decompress(chunk: Chunk, where: str) -> bytes:
    """A chunk's records, decompressed within bounds and checked against the chunk's CRC."""
    size = chunk.uncompressed_size
    limit = min(MAX_CHUNK, max(1 << 20, MAX_RATIO * len(chunk.data)))
    if size > limit:
        raise RecordingError(f"{where}: chunk declares {size} bytes from {len(chunk.data)} compressed "
                             f"(more than {limit}): not a plausible chunk")
    if chunk.compression == "zstd":
        import io

        import zstandard

        with zstandard.ZstdDecompressor().stream_reader(io.BytesIO(chunk.data)) as r:
            data = r.read(size + 1)
    elif chunk.compression == "lz4":
        import lz4.frame

        data = lz4.frame.LZ4FrameDecompressor().decompress(chunk.data, max_length=size + 1)
    elif chunk.compression == "":
        data = chunk.data
    else:
        raise RecordingError(f"{where}: unknown chunk compression {chunk.compression!r:.20}")
    if len(data) != size:
        raise RecordingError(f"{where}: chunk holds {len(data)} bytes, declares {size}")
    if chunk.uncompressed_crc != 0 and zlib.crc32(data) != chunk.uncompressed_crc:
        raise RecordingError(f"{where}: chunk CRC mismatch (the file is damaged)")
    return data


def _records(p: Path, recover: bool, report: Recovery | None) -> Iterator[Schema | Channel | Message]:
    """Schema, channel and message records in file order, CRCs checked; with recover, stop at damage."""
    size = p.stat().st_size
    if report is not None:
        report.file_size = size
    with p.open("rb") as f:
        stream = StreamReader(f, skip_magic=False, emit_chunks=True, validate_crcs=True, record_size_limit=size)
        offset = 0
        try:
            for record in stream.records:
                where = f"{p} at byte {offset}"
                if isinstance(record, Chunk):
                    raw = _decompress(record, where)
                    try:
                        inner = breakup_chunk(Chunk(compression="", data=raw, message_start_time=0,
                                                    message_end_time=0, uncompressed_crc=0,
                                                    uncompressed_size=len(raw)))
                    except Exception as exc:  # noqa: BLE001 - any parse failure inside a CRC-valid chunk
                        raise RecordingError(f"{where}: records inside the chunk do not parse "
                                             f"({type(exc).__name__})") from None
                    yield from (r for r in inner if isinstance(r, (Schema, Channel, Message)))
                elif isinstance(record, (Schema, Channel, Message)):
                    yield record
                offset = stream._stream.count  # noqa: SLF001 - the reader's byte position, for the report
        except RecordingError as exc:
            if not recover:
                raise
            if report is not None:
                report.stopped_at, report.reason = offset, str(exc).split(": ", 1)[-1]
        except (McapError, EOFError, ValueError, OSError, Exception) as exc:  # the open chunk of a killed writer
            if not recover:
                raise RecordingError(f"{p}: truncated or corrupt MCAP at byte {offset} "
                                     f"({type(exc).__name__})") from None
            if report is not None:
                report.stopped_at, report.reason = offset, f"truncated or corrupt ({type(exc).__name__})"


def read(path: str | Path, *, recover: bool = False, report: Recovery | None = None,
         decode: Callable[[str], bool] | None = None,
         fast: Mapping[str, Callable[[bytes], Any]] | None = None) -> Iterator[Decoded]:
    """Every message, decoded, in file order.

    A file without its footer (a recorder killed by SIGKILL) or with a damaged record (CRCs
    are checked) is refused unless recover, which returns everything up to the damage and says
    in `report` where it stopped. A message that does not decode as its schema is refused
    naming its topic, whether or not recover.

    decode(topic): whether to decode that topic's messages (the others come with message None:
    counted, not read, so not checked either). fast: a decoder by schema name for CDR messages (recording/cdr.py: the
    stick's bulk arrays read by numpy); it raises ValueError for bytes that are not its type.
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
    wanted: dict[int, bool] = {}  # decode(topic), asked once per channel
    count: dict[int, int] = {}
    for rec in _records(p, recover, report):
        if isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            channels[rec.id] = rec
        else:
            ch = channels.get(rec.channel_id)
            if ch is None:
                continue
            n = count[rec.channel_id] = count.get(rec.channel_id, 0) + 1
            schema = schemas.get(ch.schema_id)
            if schema is None:
                raise RecordingError(f"{p}: channel {ch.topic!r:.80} refers to schema {ch.schema_id}, "
                                     "which the file does not define")
            if rec.channel_id not in wanted:
                wanted[rec.channel_id] = decode is None or decode(ch.topic)
            message = None  # a topic not decoded: counted, not read
            if wanted[rec.channel_id]:
                try:
                    if rec.channel_id not in decoders:
                        own = (fast or {}).get(schema.name)
                        decoders[rec.channel_id] = own if own is not None and ch.message_encoding == "cdr" else \
                            factory.decoder_for(ch.message_encoding, schema)
                    decoder = decoders[rec.channel_id]
                    if decoder is None:
                        raise ValueError(f"no decoder for {ch.message_encoding!r:.20}/{schema.encoding!r:.20}")
                    message = decoder(rec.data)
                except Exception as exc:  # noqa: BLE001 - a foreign or damaged message, named for the user
                    raise RecordingError(f"{p}: message {n} on {ch.topic!r:.80} does not decode as "
                                         f"{schema.name!r:.60} ({type(exc).__name__})") from None
            if report is not None:
                report.messages += 1
            yield Decoded(ch.topic, schema.name, rec.log_time, rec.publish_time, rec.data, message)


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
