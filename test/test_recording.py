"""MCAP writer and reader: round trips through BytesIO and files, two independent decoders, bad files."""

import io

import numpy as np
import pytest
from mcap.reader import make_reader
from rclpy.serialization import serialize_message
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from std_msgs.msg import String

from para_sim_ros.recording import schemas
from para_sim_ros.recording.reader import RecordingError, read, topics
from para_sim_ros.recording.writer import McapWriter, qos_yaml
from para_sim_ros.ros import messages, serialised

QOS = [{"history": 1, "depth": 10, "reliability": 1, "durability": 2}]


def _poses(n):
    return [messages.pose_stamped(0.1 * k, (k, 2.0 * k, 1000.0 - k), (np.cos(0.01 * k), 0.0, -np.sin(0.01 * k))) for k in range(n)]


def _write(target, poses):
    with McapWriter(target) as w:
        cid = w.add_channel("/airdrop/j01/pose", "geometry_msgs/msg/PoseStamped", qos=QOS)
        sid = w.add_channel("/airdrop/j01/phase", "std_msgs/msg/String", qos=QOS)
        for k, p in enumerate(poses):
            w.write(cid, serialize_message(p), log_time_ns=1_000_000 + k)
        w.write(sid, serialize_message(String(data="landed")), log_time_ns=5_000_000)
    return w


def typestore_from(schema_name, text):
    """Register every type of a ros2msg schema with rosbags (an independent parser and CDR decoder)."""
    store = get_typestore(Stores.EMPTY)
    parts = text.split("\n" + schemas.SEPARATOR + "\n")
    types = get_types_from_msg(parts[0], schema_name)
    for part in parts[1:]:
        head, _, body = part.partition("\n")
        pkg, name = head.removeprefix("MSG: ").split("/")
        types.update(get_types_from_msg(body, f"{pkg}/msg/{name}"))
    store.register(types)
    return store


def test_round_trip_through_bytesio_with_the_mcap_library():
    buf = io.BytesIO()
    poses = _poses(50)
    _write(buf, poses)
    buf.seek(0)
    reader = make_reader(buf)
    summary = reader.get_summary()
    assert reader.get_header().profile == "ros2"
    chans = {c.topic: c for c in summary.channels.values()}
    assert chans["/airdrop/j01/pose"].message_encoding == "cdr"
    assert "reliability: 1" in chans["/airdrop/j01/pose"].metadata["offered_qos_profiles"]
    schema = summary.schemas[chans["/airdrop/j01/pose"].schema_id]
    assert schema.name == "geometry_msgs/msg/PoseStamped" and schema.encoding == "ros2msg"
    assert summary.chunk_indexes, "the file is chunked"
    msgs = [m for _, _, m in reader.iter_messages(topics=["/airdrop/j01/pose"])]
    assert [m.data for m in msgs] == [serialize_message(p) for p in poses]  # the bytes as given
    assert [m.publish_time for m in msgs] == [int(round(0.1 * k * 1e9)) for k in range(50)]  # header stamps
    assert [m.log_time for m in msgs] == [1_000_000 + k for k in range(50)]


def test_file_decodes_with_our_reader_and_with_rosbags(tmp_path):
    path = tmp_path / "r.mcap"
    poses = _poses(20)
    _write(path, poses)
    got = list(read(path))
    assert [m.topic for m in got][-1] == "/airdrop/j01/phase" and got[-1].message.data == "landed"
    for m, p in zip([g for g in got if g.topic.endswith("pose")], poses, strict=True):
        assert m.message.pose.position.x == p.pose.position.x and m.message.header.stamp.nanosec == p.header.stamp.nanosec
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    for ch in summary.channels.values():
        sc = summary.schemas[ch.schema_id]
        store = typestore_from(sc.name, sc.data.decode())
        for m in (g for g in got if g.topic == ch.topic):
            decoded = store.deserialize_cdr(m.data, sc.name)
            if sc.name.endswith("PoseStamped"):
                assert decoded.pose.position.z == m.message.pose.position.z
                assert decoded.header.frame_id == "map"
            else:
                assert decoded.data == "landed"
    assert topics(path)["/airdrop/j01/pose"]["count"] == 20


def test_schema_text_holds_each_dependency_once():
    text = schemas.definition("visualization_msgs/msg/MarkerArray")
    names = [ln for ln in text.splitlines() if ln.startswith("MSG: ")]
    assert len(names) == len(set(names))
    assert "MSG: std_msgs/Header" in names and "MSG: builtin_interfaces/Time" in names
    assert all(sep == "=" * 80 for sep in (ln for ln in text.splitlines() if ln.startswith("===")))
    typestore_from("visualization_msgs/msg/MarkerArray", text)  # parses
    data = serialised.stick_markers_cdr(1.0, np.array([[1.0], [2.0], [3.0]]), np.array([[1.0], [2.0], [10.0]]),
                                      np.array([8.0]))
    store = typestore_from("visualization_msgs/msg/MarkerArray", text)  # an independent CDR decoder
    markers = store.deserialize_cdr(data, "visualization_msgs/msg/MarkerArray").markers
    assert len(markers) == 4 and markers[3].points[0].z == 10.0  # DELETEALL, jumpers, lines, one canopy size


def test_qos_yaml_is_rosbag2s_layout():
    text = qos_yaml(QOS)
    assert text.startswith("- history: 1\n  depth: 10\n  reliability: 1\n  durability: 2\n  deadline:\n"
                           "    sec: 9223372036\n    nsec: 854775807\n  lifespan:")  # rmw's infinite, as rosbag2 v9
    assert "&" not in text and "*" not in text  # no YAML anchors: every profile spelled out, as rosbag2 writes it


def test_bad_files_are_refused_with_one_clear_reason(tmp_path):
    with pytest.raises(RecordingError, match="no such file"):
        list(read(tmp_path / "missing.mcap"))
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(RecordingError, match="empty"):
        list(read(empty))
    text = tmp_path / "notes.mcap"
    text.write_text("hello, not a recording\n")
    with pytest.raises(RecordingError, match="not an MCAP"):
        list(read(text))
    good = tmp_path / "good.mcap"
    _write(good, _poses(2000))
    cut = tmp_path / "cut.mcap"
    data = good.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(RecordingError, match="truncated"):
        list(read(cut))
    recovered = list(read(cut, recover=True))
    assert 0 < len(recovered) < 2001
    assert all(m.message.header.frame_id == "map" for m in recovered)


def test_a_bag_directory_is_read_by_its_metadata_and_never_out_of_itself(tmp_path):
    # issue 22 item 12: analyze read whatever single .mcap was in the directory and followed a
    # symlink out of it. Now metadata.yaml names the file; a path or a symlink leaving the bag is refused.
    from para_sim_ros.recording.reader import RecordingError, check_file
    from para_sim_ros.recording.writer import BagWriter

    bag = tmp_path / "run"
    with BagWriter(bag) as w:
        cid = w.add_channel("/airdrop/j01/phase", "std_msgs/msg/String", qos=QOS)
        w.write(cid, serialize_message(String(data="landed")), log_time_ns=1, publish_time_ns=1)
    named = check_file(bag)
    assert named.parent == bag and named.name.endswith(".mcap")
    (bag / "stray.mcap").write_bytes(named.read_bytes())  # a second file: the metadata still says which
    assert check_file(bag) == named
    meta = bag / "metadata.yaml"
    text = meta.read_text()
    outside = tmp_path / "outside.mcap"
    outside.write_bytes(named.read_bytes())
    for bad, says in ((text.replace(named.name, "../outside.mcap"), "not a plain name"),
                      ("\x00\x01 not yaml: [", "not readable rosbag2 metadata"),
                      ("rosbag2_bagfile_information: {relative_file_paths: []}", "naming one file"),
                      ("[" * 100_000, "not readable rosbag2 metadata")):  # RecursionError in the parser
        meta.write_text(bad)
        with pytest.raises(RecordingError) as e:
            check_file(bag)
        assert says in str(e.value) and "outside" not in str(e.value).replace(str(tmp_path), "")
    meta.unlink()
    (tmp_path / "meta.yaml").write_text(text)
    meta.symlink_to(tmp_path / "meta.yaml")  # the metadata itself a symlink out of the bag
    with pytest.raises(RecordingError, match="symlink out of the bag"):
        check_file(bag)
    meta.unlink()
    meta.write_text(text)
    named.unlink()
    named.symlink_to(outside)  # the named file, but a symlink out of the bag
    with pytest.raises(RecordingError, match="symlink out of the bag"):
        check_file(bag)
    meta.unlink()  # no metadata (a SIGKILLed recorder): the one .mcap, and still not out of the directory
    (bag / "stray.mcap").unlink()
    with pytest.raises(RecordingError, match="symlink out of the bag"):
        check_file(bag)


def test_a_recording_of_two_drops_is_refused_not_merged(tmp_path):
    # a ~/reset starts a second drop in the same bag: analyze merged them and reported "DISAGREE (5 vs
    # 11 pairs)" (issue 33 item 11); it refuses them now, naming how many drops it holds
    import numpy as np

    from para_sim_ros.analysis import playback
    from para_sim_ros.recording.reader import RecordingError
    from para_sim_ros.recording.writer import BagWriter
    from para_sim_ros.ros import serialised

    bag = tmp_path / "two_drops"
    with BagWriter(bag) as w:
        cid = w.add_channel("/airdrop/poses", "geometry_msgs/msg/PoseArray", qos=QOS)
        for k, t in enumerate([0.0, 0.1, 0.2, 0.0, 0.1]):  # the reset: back to t = 0
            data = serialised.pose_array_cdr(t, np.zeros((3, 2)), np.tile([[1.0], [0.0], [0.0]], 2), np.zeros(2))
            w.write(cid, data, log_time_ns=k + 1, publish_time_ns=k + 1)
    with pytest.raises(RecordingError, match=r"holds 2 drops .*~/reset"):
        playback.load(bag)


def test_a_compression_bomb_of_pose_arrays_is_refused_in_bounded_memory(tmp_path):
    # one 1,000-pose array repeated in zstd chunks: 1.8 MB took analyze to 1.95 GB (issue 33 item 10);
    # refused as read, the analysing process's peak (ru_maxrss, its own process) is ~120 MB. Bound:
    # 1,000 MB, half the unbounded read's: once, in a loaded 4-worker suite (fresh-clone CI of
    # session 15), it peaked at 681 MB, not yet understood (a kernel compiled in the process would
    # explain it), and refused the file all the same.
    import json
    import subprocess
    import sys

    import numpy as np

    from para_sim_ros.recording.writer import BagWriter
    from para_sim_ros.ros import serialised

    bag = tmp_path / "bomb"
    n = 1000
    direction = np.tile([[1.0], [0.0], [0.0]], n)
    with BagWriter(bag) as w:
        cid = w.add_channel("/airdrop/poses", "geometry_msgs/msg/PoseArray", qos=QOS)
        for k in range(3000):
            data = serialised.pose_array_cdr(0.02 * k, np.zeros((3, n)), direction, np.zeros(n))
            w.write(cid, data, log_time_ns=k + 1, publish_time_ns=k + 1)
    size = sum(f.stat().st_size for f in bag.iterdir())
    assert size < 1_000_000  # under a MB on disk, 168 MB of poses inside
    driver = ("import json, resource, sys\nfrom para_sim_ros.cli import main\n"
              "code = main(['analyze', sys.argv[1], '--out', sys.argv[2], '--no-figures'])\n"
              "print(json.dumps({'code': code, 'peak_mb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))")
    r = subprocess.run([sys.executable, "-c", driver, str(bag), str(tmp_path / "o")], capture_output=True, text=True,
                       timeout=300)
    result = json.loads(r.stdout.strip().splitlines()[-1])
    assert result["code"] == 2 and result["peak_mb"] < 1000, (result, r.stderr[-500:])
    assert "poses (jumpers × ticks)" in r.stderr and "refused before it exhausts memory" in r.stderr
    assert not (tmp_path / "o").exists()
