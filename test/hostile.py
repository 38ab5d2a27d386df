"""A seeded corpus of hostile recordings made from a real one, and a driver that analyses them all.

The driver runs in its own process under an address-space limit, so a decompression or YAML
bomb shows up as a failure there, not as a test machine swapping.
"""

from __future__ import annotations

import json
import struct
import sys
from pathlib import Path

import numpy as np

DRIVER = r"""
import contextlib, io, json, resource, sys, time
resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))
from para_sim_ros.cli import main
out = {}
for path in sys.argv[2:]:
    err = io.StringIO()
    t0 = time.monotonic()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(["analyze", path, "--out", sys.argv[1] + "/" + path.rsplit("/", 1)[-1] + ".out", "--json",
                         "--no-figures"])
        except BaseException as exc:  # what escaped main is a failure of the test
            code = f"escaped {type(exc).__name__}: {exc}"
    out[path] = {"code": code, "stderr": err.getvalue(), "seconds": time.monotonic() - t0,
                 "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
print(json.dumps(out))
"""


def analyse_all(paths: list[Path], work: Path) -> dict[str, dict]:
    """Run `para-sim analyze --no-figures` on every path in one limited subprocess; per path: code, stderr, seconds.

    The figures are drawn from the numbers compared (a flip that leaves the analysis identical
    leaves them identical too); the untouched recording's analysis draws them.
    """
    import subprocess

    r = subprocess.run([sys.executable, "-c", DRIVER, str(work), *map(str, paths)], capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def messages(src: Path) -> list:
    """Every message of a recording (our reader), in file order."""
    from para_sim_ros.recording.reader import read

    return list(read(src))


def rewrite(src: list, dst: Path, transform) -> Path:  # noqa: ANN001 - (Decoded) -> list of (topic, type, bytes)
    """A new recording of src's messages passed through transform (None drops a message)."""
    from para_sim_ros.recording.writer import McapWriter

    with McapWriter(dst) as w:
        ids: dict[tuple[str, str], int] = {}
        for k, m in enumerate(src):
            for topic, type_name, data in transform(m) or []:
                if (topic, type_name) not in ids:
                    ids[(topic, type_name)] = w.add_channel(topic, type_name)
                w.write(ids[(topic, type_name)], data, log_time_ns=m.log_time + k)
    return dst


def keep(m) -> list:  # noqa: ANN001
    return [(m.topic, m.type_name, m.data)]


def _events_edit(edit):  # noqa: ANN001, ANN202 - edit(list of KeyValue) for each event
    from rclpy.serialization import serialize_message

    def transform(m):  # noqa: ANN001, ANN202
        if m.topic != "/airdrop/events" or not m.message.status:
            return keep(m)
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        arr = DiagnosticArray()
        arr.header.stamp.sec, arr.header.stamp.nanosec = m.message.header.stamp.sec, m.message.header.stamp.nanosec
        for st in m.message.status:
            kv = {x.key: x.value for x in st.values}
            edit(kv)
            arr.status.append(DiagnosticStatus(level=bytes([st.level]) if isinstance(st.level, int) else st.level,
                                               name=st.name, message=st.message,
                                               values=[KeyValue(key=k, value=v) for k, v in kv.items()]))
        return [(m.topic, m.type_name, serialize_message(arr))]
    return transform


def _string_on(topic_pred, text_of):  # noqa: ANN001, ANN202
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    def transform(m):  # noqa: ANN001, ANN202
        if topic_pred(m):
            return [(m.topic, "std_msgs/msg/String", serialize_message(String(data=text_of(m))))]
        return keep(m)
    return transform


def corpus(src_file: Path, tmp: Path, *, seed: int = 20261215) -> dict[str, tuple[Path, str]]:
    """name -> (file, what the analysis must name in its one error line or '' for exit 0 with full data)."""
    from geometry_msgs.msg import PoseArray, PoseStamped
    from rclpy.serialization import deserialize_message, serialize_message

    rng = np.random.default_rng(seed)
    data = src_file.read_bytes()
    msgs = messages(src_file)
    out: dict[str, tuple[Path, str]] = {}

    for k, cut in enumerate(sorted(rng.integers(16, len(data) - 1, 12))):
        p = tmp / f"cut{k:02d}.mcap"
        p.write_bytes(data[:cut])
        out[p.name] = (p, "truncated")
    chunks = chunk_ranges(data)
    for k, bit in enumerate(rng.integers(8 * 8, 8 * (len(data) - 8), 60)):
        b = bytearray(data)
        b[bit // 8] ^= 1 << (bit % 8)
        p = tmp / f"flip{k:02d}.mcap"
        p.write_bytes(bytes(b))
        # Inside a chunk's CRC-covered part (after its opcode, length and message start and end
        # times, which no checksum covers: a flip there must leave the analysis whole, as any
        # other flip outside the records).
        inside = any(a + 9 + 16 <= bit // 8 < e for a, e in chunks)
        out[p.name] = (p, "flip-chunk" if inside else "flip")

    def drop_topic(name):  # noqa: ANN001, ANN202
        return lambda m: None if m.topic == name else keep(m)

    def first_pose_per_jumper():  # noqa: ANN202
        seen: set[str] = set()

        def transform(m):  # noqa: ANN001, ANN202
            if m.topic.endswith(("/pose", "/poses")):  # the per-jumper topics and the stick's PoseArray
                if m.topic in seen:
                    return None
                seen.add(m.topic)
            return keep(m)
        return transform

    def nan_pose(m):  # noqa: ANN001, ANN202
        if m.topic.endswith("j01/pose"):
            msg = deserialize_message(m.data, PoseStamped)
            msg.pose.position.x = float("nan")
            return [(m.topic, m.type_name, serialize_message(msg))]
        return keep(m)

    def nan_in_pose_array(m):  # noqa: ANN001, ANN202
        if m.topic == "/airdrop/poses":
            msg = deserialize_message(m.data, PoseArray)
            msg.poses[-1].position.z = float("nan")
            return [(m.topic, m.type_name, serialize_message(msg))]
        return keep(m)

    bomb = "a: &a [" + ",".join(["x"] * 9) + "]\n" + "".join(
        f"{c}: &{c} [" + ",".join([f"*{p}"] * 9) + "]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True))
    cases = {
        "string_on_pose": (_string_on(lambda m: m.topic.endswith("j01/pose"), lambda m: "hello"), "/airdrop/j01/pose"),
        "event_without_x": (_events_edit(lambda kv: kv.pop("x", None)), "without 'x'"),
        "event_time_soon": (_events_edit(lambda kv: kv.update(time_s="soon")), "/airdrop/events"),
        "event_time_nan": (_events_edit(lambda kv: kv.update(time_s="nan")), "time_s"),
        "warning_without_leader": (_warnings_without_leader(), "leader"),
        "no_events": (drop_topic("/airdrop/events"), "/airdrop/events"),
        "no_scenario": (drop_topic("/airdrop/scenario"), "/airdrop/scenario"),
        "one_pose_per_jumper": (first_pose_per_jumper(), "tick"),
        "nan_pose": (nan_pose, "not a finite number"),
        "nan_in_pose_array": (nan_in_pose_array, "not a finite number"),
        "string_on_poses": (_string_on(lambda m: m.topic == "/airdrop/poses", lambda m: "hi"), "/airdrop/poses"),
        "empty_scenario": (_string_on(lambda m: m.topic == "/airdrop/scenario", lambda m: ""), "scenario"),
        "digits_scenario": (_string_on(lambda m: m.topic == "/airdrop/scenario",
                                       lambda m: "/**:\n  ros__parameters:\n    aircraft:\n      speed: "
                                       + "9" * 5000 + "\n"), "scenario"),
        "alias_bomb_scenario": (_string_on(lambda m: m.topic == "/airdrop/scenario", lambda m: bomb), "alias"),
    }
    for name, (transform, expect) in cases.items():
        out[name] = (rewrite(msgs, tmp / f"{name}.mcap", transform), expect)
    out["json_channel"] = (_raw(tmp / "json_channel.mcap", msgs, encoding="json"), "does not decode")
    out["missing_schema"] = (_raw(tmp / "missing_schema.mcap", msgs, schema_id=99), "schema")
    out["zstd_bomb"] = (_bomb(data, tmp / "zstd_bomb.mcap"), "plausible")
    return out


def _warnings_without_leader():  # noqa: ANN202
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.serialization import serialize_message

    done = {"n": 0}

    def transform(m):  # noqa: ANN001, ANN202
        if m.topic == "/airdrop/interaction_warnings" and done["n"] == 0:
            done["n"] = 1
            arr = DiagnosticArray()
            arr.status.append(DiagnosticStatus(level=b"\x01", name="pair", message="closer than Eq. 6",
                                               values=[KeyValue(key="follower", value="j02")]))
            return [(m.topic, m.type_name, serialize_message(arr))]
        return keep(m)
    return transform


def _raw(dst: Path, msgs: list, *, encoding: str = "cdr", schema_id: int | None = None) -> Path:
    """The recording with its first pose topic written as a foreign channel (JSON, or a missing schema)."""
    from mcap.writer import Writer

    from para_sim_ros.recording import schemas

    with dst.open("wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="hostile")
        sids: dict[str, int] = {}
        cids: dict[str, int] = {}
        for m in msgs:
            if m.topic not in cids:
                foreign = m.topic.endswith("j01/pose")
                if m.type_name not in sids:
                    sids[m.type_name] = w.register_schema(m.type_name, "ros2msg",
                                                          schemas.definition(m.type_name).encode())
                sid = schema_id if (foreign and schema_id is not None) else sids[m.type_name]
                enc = encoding if foreign else "cdr"
                cids[m.topic] = w.register_channel(m.topic, enc, sid)
            payload = b'{"x": 1}' if (m.topic.endswith("j01/pose") and encoding == "json") else m.data
            w.add_message(cids[m.topic], log_time=m.log_time, data=payload, publish_time=m.publish_time)
        w.finish()
    return dst


def chunk_ranges(data: bytes) -> list[tuple[int, int]]:
    """Byte ranges [start, end) of the Chunk records (opcode 0x06) of an MCAP file."""
    at, out = 8, []
    while at + 9 <= len(data):
        opcode, length = data[at], struct.unpack_from("<Q", data, at + 1)[0]
        if opcode == 0x06:
            out.append((at, at + 9 + length))
        if opcode == 0x02:  # the footer
            break
        at += 9 + length
    return out


def _bomb(data: bytes, dst: Path) -> Path:
    """The recording with its first chunk's declared uncompressed size set to 6 GiB."""
    at = 8  # after the magic: records of opcode (1 byte), length (8 bytes), body
    while data[at] != 0x06:
        at += 9 + struct.unpack_from("<Q", data, at + 1)[0]
    b = bytearray(data)
    struct.pack_into("<Q", b, at + 1 + 8 + 16, 6 << 30)
    dst.write_bytes(bytes(b))
    return dst
