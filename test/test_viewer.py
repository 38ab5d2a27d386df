"""The live viewer (ros/viewer.py) over real DDS and a real Foxglove WebSocket on 127.0.0.1.

An independent client (test/foxglove_client.py: the protocol's frames by hand, mcap_ros2's
decoder) connects during a real `para-sim live --foxglove PORT` run and must hear the same
messages the recorder stored.
"""

import re
import socket
import subprocess

import pytest
from conftest import NodeProcess, run_cli
from foxglove_client import FoxgloveClient
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from para_sim_ros.recording.schemas import definition

STICK = """/**:
  ros__parameters:
    aircraft: {speed: 60.0, altitude: 120.0}
    stick: {masses: [90.0, 120.0, 70.0], queues: 2, interval: 0.4}
    publish_rate_hz: 20.0
    real_time_factor: 2.0
"""
def read_ros2_messages(path, topics):
    """Decoded messages of a bag's MCAP file (mcap's reader with mcap_ros2's decoder)."""
    with open(path, "rb") as f:
        for _, _, _, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=topics):
            yield msg


TOPICS = ["/airdrop/poses", "/airdrop/interaction_warnings", "/airdrop/scenario", "/tf", "/tf_static"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("viewer")
    (tmp / "stick.yaml").write_text(STICK)
    port = _free_port()
    client = FoxgloveClient(port, TOPICS)
    client.start()
    r = run_cli("live", "--config", str(tmp / "stick.yaml"), "--out", str(tmp / "out"), "--foxglove", str(port))
    got = client.finish()
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    return tmp / "out", got, r, port


def test_the_viewer_serves_every_drop_topic_with_its_ros2msg_schema(served):
    _, got, r, port = served
    assert not got.error, got.error
    assert f"ws://127.0.0.1:{port}" in r.stdout
    for topic in ("/airdrop/poses", "/airdrop/events", "/airdrop/markers", "/airdrop/j01/pose", "/diagnostics",
                  "/clock", "/airdrop/scenario", "/airdrop/interaction_warnings"):
        ch = got.channels[topic]
        assert ch["encoding"] == "cdr" and ch["schemaEncoding"] == "ros2msg", topic
    poses = got.channels["/airdrop/poses"]
    assert poses["schemaName"] == "geometry_msgs/msg/PoseArray"
    assert poses["schema"] == definition("geometry_msgs/msg/PoseArray")  # the text a bag holds


def test_what_the_client_decodes_is_what_the_recorder_stored(served):
    out, got, _, _ = served
    bag = next((out / "stick").glob("*.mcap"))
    stored = {}
    for m in read_ros2_messages(str(bag), topics=["/airdrop/poses"]):
        st = m.header.stamp
        stored[(st.sec, st.nanosec)] = [(p.position.x, p.position.y, p.position.z) for p in m.poses]
    heard = got.messages["/airdrop/poses"]
    # How many arrive depends on when the viewer joined and on a best-effort read under load (every
    # tick arrived in bench_live); what arrives must be what the recorder stored, value for value.
    assert len(stored) > 50 and len(heard) >= 10
    for _, msg in heard:
        key = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        assert [(p.position.x, p.position.y, p.position.z) for p in msg.poses] == stored[key]
    assert len({(m.header.stamp.sec, m.header.stamp.nanosec) for _, m in heard}) == len(heard)  # no duplicates
    # the warnings: the same statuses, field by field, as the recorder's
    rec = {}
    for m in read_ros2_messages(str(bag), topics=["/airdrop/interaction_warnings"]):
        st = m.header.stamp
        # a tick's Eq. 6 warnings, and (once its twists and deployment are in) its critical distances: two
        # messages may share a stamp
        rec.setdefault((st.sec, st.nanosec), []).append(
            [(s.name, s.level, [(v.key, v.value) for v in s.values]) for s in m.status])
    warned = got.messages["/airdrop/interaction_warnings"]
    assert warned and any(s.level == 1 for _, m in warned for s in m.status)  # WARN is 1
    for _, m in warned:
        key = (m.header.stamp.sec, m.header.stamp.nanosec)
        assert [(s.name, s.level, [(v.key, v.value) for v in s.values]) for s in m.status] in rec[key]
    # /tf: the aircraft and every jumper, as stored
    rec_tf = {}
    for m in read_ros2_messages(str(bag), topics=["/tf"]):
        st = m.transforms[0].header.stamp
        rec_tf[(st.sec, st.nanosec)] = [(t.child_frame_id, t.transform.translation.x, t.transform.translation.z,
                                         t.transform.rotation.w) for t in m.transforms]
    heard_tf = got.messages["/tf"]
    assert len(rec_tf) > 5 and len(heard_tf) >= 3
    for _, m in heard_tf:
        st = m.transforms[0].header.stamp
        assert [(t.child_frame_id, t.transform.translation.x, t.transform.translation.z, t.transform.rotation.w)
                for t in m.transforms] == rec_tf[(st.sec, st.nanosec)]
    assert [t.child_frame_id for t in got.messages["/tf_static"][-1][1].transforms] == ["drop_zone", "release_point"]
    # the latched scenario reached a client that connected before the drop
    assert "ros__parameters" in got.messages["/airdrop/scenario"][0][1].data


def test_the_viewer_process_exits_cleanly_and_counts_what_it_served(served):
    out, _, _, _ = served
    log = (out / "logs" / "viewer.log").read_text()
    assert re.search(r"served .*/airdrop/poses=\d+", log) and "Traceback" not in log


def test_a_bad_or_taken_port_exits_2_naming_it(tmp_path):
    r = run_cli("live", "--foxglove", "70000", "--out", str(tmp_path / "never"))
    assert r.returncode == 2 and "--foxglove" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "never").exists()
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        viewer = NodeProcess("viewer", "--ros-args", "-p", f"port:={port}", log_dir=tmp_path)
        try:
            code = viewer.proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            code = None
        finally:
            viewer.stop()
    assert code == 2 and "port" in viewer.stderr() and "Traceback" not in viewer.stderr(), viewer.stderr()



def test_a_topic_is_read_only_while_watched_and_a_late_subscriber_gets_the_latched_state(ros_context, tmp_path):
    # The viewer alone beside a simulator: nothing read until a client watches a topic (the graph
    # pays nothing for an idle viewer); a client that subscribes after the scenario was latched gets it.
    import rclpy
    from conftest import spin_until, write_params

    port = _free_port()
    cfg = write_params(tmp_path / "stick.yaml", **{"aircraft.speed": 60.0, "aircraft.altitude": 300.0,
                                                   "stick.masses": [90.0, 120.0], "real_time_factor": 1.0})
    node = rclpy.create_node("viewer_watch")
    viewer = NodeProcess("viewer", "--ros-args", "-p", f"port:={port}", log_dir=tmp_path)
    sim = NodeProcess("simulator", "--ros-args", "--params-file", str(cfg), log_dir=tmp_path)
    clients = []
    try:
        assert spin_until(node, lambda: "serving /airdrop/twists" in viewer.stderr(), 60.0), viewer.stderr()
        spin_until(node, lambda: False, 1.0)
        assert node.count_subscribers("/airdrop/twists") == 0  # advertised, not read
        watcher = FoxgloveClient(port, ["/airdrop/twists"])
        clients.append(watcher)
        watcher.start()
        assert spin_until(node, lambda: node.count_subscribers("/airdrop/twists") == 1, 30.0)
        assert spin_until(node, lambda: len(watcher.got.raw.get("/airdrop/twists", [])) > 5, 30.0)
        late = FoxgloveClient(port, ["/airdrop/scenario"])  # long after the scenario was latched
        clients.append(late)
        late.start()
        assert spin_until(node, lambda: late.got.messages.get("/airdrop/scenario"), 30.0), viewer.stderr()
        assert "ros__parameters" in late.got.messages["/airdrop/scenario"][0][1].data
        watcher.finish()
        assert spin_until(node, lambda: node.count_subscribers("/airdrop/twists") == 0, 30.0)  # reading stops
    finally:
        for c in clients:
            c.finish()
        codes = [p.stop() for p in (sim, viewer)]
        node.destroy_node()
    assert codes == [0, 0] and "Traceback" not in viewer.stderr(), viewer.stderr()
