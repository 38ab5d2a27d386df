"""The installed `simulator` over real DDS (loopback, the session's domain id), launch-free."""

import re
import time

import numpy as np
import pytest
import rclpy
import yaml
from conftest import NodeProcess, spin_until, write_params
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, PoseStamped
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from para_sim_ros.cli import jump_result
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.ros.topics import EVENTS

RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
STICK = {"aircraft.speed": 60.0, "aircraft.altitude": 80.0, "stick.masses": [90.0, 120.0, 70.0],
         "stick.queues": 2, "stick.interval": 0.4, "publish_rate_hz": 50.0, "real_time_factor": 2.0,
         "wait_for_subscribers": 1, "wait_timeout": 20.0, "exit_when_landed": True}
IDS = ["j01", "j02", "j03"]


def _stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


@pytest.fixture(scope="module")
def live_drop(ros_context, tmp_path_factory):
    """One whole drop: every pose, phase and PoseArray the simulator published, with wall times."""
    tmp = tmp_path_factory.mktemp("sim")
    cfg = write_params(tmp / "stick.yaml", **STICK)
    node = rclpy.create_node("sim_listener")
    poses = {j: [] for j in IDS}
    phases = {j: [] for j in IDS}
    arrays = []
    for j in IDS:
        node.create_subscription(PoseStamped, f"/airdrop/{j}/pose", lambda m, j=j: poses[j].append(m), RELIABLE)
        node.create_subscription(String, f"/airdrop/{j}/phase", lambda m, j=j: phases[j].append(m.data), LATCHED)
    node.create_subscription(PoseArray, "/airdrop/poses", lambda m: arrays.append((time.monotonic(), m)), RELIABLE)
    node.create_subscription(DiagnosticArray, "/airdrop/events", lambda m: None, EVENTS)  # what the drop waits for
    tf, tf_static = [], []
    node.create_subscription(TFMessage, "/tf", tf.append, QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    node.create_subscription(TFMessage, "/tf_static", tf_static.append, LATCHED)
    sim = NodeProcess("simulator", "--ros-args", "--params-file", str(cfg), log_dir=tmp)
    try:
        finished = spin_until(node, lambda: sim.proc.poll() is not None, timeout=120.0)
        spin_until(node, lambda: False, timeout=0.5)  # drain
    finally:
        code = sim.stop()
    node.destroy_node()
    assert finished, sim.stderr()
    return {"code": code, "poses": poses, "phases": phases, "arrays": arrays, "cfg": cfg, "log": sim.stderr(),
            "tf": tf, "tf_static": tf_static}


def test_exits_0_when_all_have_landed(live_drop):
    assert live_drop["code"] == 0, live_drop["log"]
    assert "all 3 systems landed" in live_drop["log"]


def test_publishes_every_jumper_every_tick(live_drop):
    arrays = live_drop["arrays"]
    assert len(arrays) > 50
    # Every tick the simulator reports (its own count; no wall-time rate asserted on a shared machine).
    ticks = re.search(r"ticks (\d+) in [\d.]+ s: [\d.]+ Hz of 50 requested", live_drop["log"])
    assert ticks and int(ticks.group(1)) == len(arrays), live_drop["log"]
    counts = {j: len(p) for j, p in live_drop["poses"].items()}
    assert set(counts.values()) == {len(arrays)}, counts
    assert all(len(m.poses) == 3 for _, m in arrays)


def test_stamps_strictly_increase_and_advance_by_rtf_over_rate(live_drop):
    for j in IDS:
        t = np.array([_stamp(m) for m in live_drop["poses"][j]])
        assert np.all(np.diff(t) > 0)
        assert np.allclose(np.diff(t), 2.0 / 50.0, atol=1e-6)
        assert live_drop["poses"][j][0].header.frame_id == "map"


def test_positions_equal_the_offline_jump_trajectory(live_drop):
    _, run = jump_result(Scenario.load(live_drop["cfg"]), trajectory=True)
    worst = 0.0
    for k, j in enumerate(IDS):
        for m in live_drop["poses"][j]:
            t = _stamp(m)
            if t > run.summary.landing_time[k]:
                t = run.summary.landing_time[k]
            p = m.pose.position
            offline = run.trajectory.position_at(k, t)
            worst = max(worst, float(np.max(np.abs(np.array([p.x, p.y, p.z]) - offline))))
    assert worst < 1e-6


def test_tf_has_the_aircraft_and_every_jumper_where_the_poses_are(live_drop):
    # /tf at tf_rate_hz (10 Hz of the 50 Hz ticks: every 5th), one transform per jumper and the
    # aircraft, the jumpers' where the same tick's PoseArray puts them; /tf_static latched.
    arrays = {_stamp(m): m for _, m in live_drop["arrays"]}
    tf = live_drop["tf"]
    assert len(tf) >= 5
    stamps = [_stamp(m.transforms[0]) for m in tf]
    step = STICK["real_time_factor"] / STICK["publish_rate_hz"]  # sim s per tick
    # every 5th tick once this listener is matched (reliable: none lost), then the last one
    assert np.allclose(np.diff(stamps[:-1]), 5 * step, atol=1e-6), np.diff(stamps)
    for msg in tf:
        assert [t.child_frame_id for t in msg.transforms] == ["aircraft", *IDS]
        assert {t.header.frame_id for t in msg.transforms} == {"map"}
        when = _stamp(msg.transforms[0])
        poses = arrays[when].poses
        for t, p in zip(msg.transforms[1:], poses, strict=True):
            assert (t.transform.translation.x, t.transform.translation.y, t.transform.translation.z) == \
                (p.position.x, p.position.y, p.position.z)
            q = t.transform.rotation
            assert (q.x, q.y, q.z, q.w) == (p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w)
        plane = msg.transforms[0].transform.translation
        assert plane.x == pytest.approx(STICK["aircraft.speed"] * when) and plane.z == STICK["aircraft.altitude"]
    ticks = sorted(arrays)
    assert _stamp(tf[-1].transforms[0]) == ticks[-1]  # the landed state is in the last one
    static = live_drop["tf_static"][-1]
    assert [t.child_frame_id for t in static.transforms] == ["drop_zone", "release_point"]


def test_orientation_points_along_the_flight_path(live_drop):
    last_air = [m for m in live_drop["poses"]["j01"] if m.pose.position.z > 5.0][-1]
    q = last_air.pose.orientation
    pitch = 2.0 * np.arctan2(q.y, q.w)  # rotation about +y
    assert pitch == pytest.approx(np.pi / 2, abs=0.05)  # steady descent: x axis points down


def test_phase_sequence(live_drop):
    for j in IDS:
        assert live_drop["phases"][j] == ["aboard", "deploying", "inflating", "descending", "landed"]


def _wait_for_poses(node, store, n, timeout=30.0):
    start = len(store)
    return spin_until(node, lambda: len(store) >= start + n, timeout)


@pytest.mark.parametrize(("args", "name"), [
    (["-p", "stick.masses:=[-90.0]"], "stick.masses[0]"),
    (["-p", "publish_rate_hz:=0.0"], "publish_rate_hz"),
    (["-p", "parachute.colour:=red"], "parachute.colour"),
])
def test_bad_parameter_at_startup_exits_nonzero_with_one_line(tmp_path, args, name):
    sim = NodeProcess("simulator", "--ros-args", *args, log_dir=tmp_path)
    code = sim.proc.wait(timeout=30)
    sim.stop()
    errors = [ln for ln in sim.stderr().splitlines() if "ERROR" in ln]
    assert code != 0
    assert len(errors) == 1 and name in errors[0], sim.stderr()
    assert "Traceback" not in sim.stderr()


def test_runtime_change_is_refused_with_a_reason_and_the_drop_goes_on(ros_context, tmp_path):
    cfg = write_params(tmp_path / "slow.yaml", **{**STICK, "real_time_factor": 1.0, "exit_when_landed": False,
                                                   "aircraft.altitude": 300.0})
    node = rclpy.create_node("param_client")
    stamps = []
    node.create_subscription(PoseStamped, "/airdrop/j01/pose", lambda m: stamps.append(_stamp(m)), RELIABLE)
    node.create_subscription(PoseArray, "/airdrop/poses", lambda m: None, RELIABLE)
    node.create_subscription(DiagnosticArray, "/airdrop/events", lambda m: None, EVENTS)
    sim = NodeProcess("simulator", "--ros-args", "--params-file", str(cfg), log_dir=tmp_path)
    try:
        assert _wait_for_poses(node, stamps, 10), sim.stderr()
        from rclpy.parameter_client import AsyncParameterClient

        client = AsyncParameterClient(node, "simulator")
        assert client.wait_for_services(timeout_sec=10.0)
        # issue 22: a rate inside the old (0, 100] that rcl's timer cannot run (it killed the node), and a
        # sounding whose scenario document the monitor could not read (it kept checking the old one)
        sounding = [v for k in range(100_000) for v in (10.0 + 0.01 * k, 5.0, 270.0)]
        for bad, says in ((Parameter("stick.masses", value=[-1.0, 90.0, 90.0]), "stick.masses"),
                          (Parameter("publish_rate_hz", value=0.0), "publish_rate_hz"),
                          (Parameter("aircraft.speed", value=float("nan")), "aircraft.speed"),
                          (Parameter("simulator.diagnostics_rate_hz", value=1e-12), "0.01"),
                          (Parameter("wind.table", value=sounding), "bytes its readers"),
                          # item 12: accepted, then refused by every ~/reset; now refused when set
                          (Parameter("stick.masses", value=[90.0, 90.0]), "fixed at start-up")):
            future = client.set_parameters([bad])
            assert spin_until(node, future.done, 30.0)
            result = future.result().results[0]
            assert not result.successful and says in result.reason, (bad.name, result.reason)
        future = client.set_parameters([Parameter("simulator.diagnostics_rate_hz", value=0.01)])  # the slowest: runs
        assert spin_until(node, future.done, 10.0) and future.result().results[0].successful
        # An array parameter is settable at runtime (rclpy hands it over as array('d')): its own value.
        for same in (Parameter("stick.masses", value=[90.0, 120.0, 70.0]), Parameter("stick.exit_times", value=[0.0, 0.5, 1.0])):
            future = client.set_parameters([same])
            assert spin_until(node, future.done, 10.0)
            assert future.result().results[0].successful, future.result().results[0].reason
        future = client.get_parameters(["stick.masses", "publish_rate_hz"])
        assert spin_until(node, future.done, 10.0)
        values = future.result().values
        assert list(values[0].double_array_value) == [90.0, 120.0, 70.0] and values[1].double_value == 50.0
        before = stamps[-1]
        assert _wait_for_poses(node, stamps, 10)
        assert stamps[-1] > before  # the drop continues
        assert np.all(np.diff(stamps) > 0)
        # ~/reset restarts the drop at t = 0.
        from std_srvs.srv import Trigger

        reset = node.create_client(Trigger, "/simulator/reset")
        assert reset.wait_for_service(timeout_sec=10.0)
        n_before = len(stamps)
        future = reset.call_async(Trigger.Request())
        assert spin_until(node, future.done, 10.0) and future.result().success
        assert _wait_for_poses(node, stamps, 5)
        after = stamps[n_before:]
        assert min(after) <= 0.02 + 1e-9 < before  # back to the first ticks of a new drop
    finally:
        code = sim.stop()
        node.destroy_node()
    assert code == 0, sim.stderr()


def test_a_sounding_file_is_read_once_at_start_and_never_for_a_caller(ros_context, tmp_path):
    # Issue 22 items 3, 4: the simulator reads wind.table_file from its own parameter file at
    # start-up and keeps the rows: ~/reset after the file vanished goes on, the latched scenario
    # carries rows and no path, and a caller cannot make it read a file.
    from rclpy.parameter_client import AsyncParameterClient
    from std_srvs.srv import Trigger

    sounding = tmp_path / "sounding.csv"
    sounding.write_text("height_m,speed_m_s,from_deg\n0,4,270\n1000,6,280\n")
    secret = tmp_path / "secret.env"
    secret.write_text("export TOKEN=hunter2\n")
    cfg = write_params(tmp_path / "wind.yaml", **{**STICK, "real_time_factor": 1.0, "exit_when_landed": False,
                                                   "aircraft.altitude": 300.0, "wind.profile": "table",
                                                   "wind.table_file": str(sounding), "model": "fill_time"})
    node = rclpy.create_node("sounding_client")
    stamps, scenario = [], []
    node.create_subscription(PoseStamped, "/airdrop/j01/pose", lambda m: stamps.append(_stamp(m)), RELIABLE)
    node.create_subscription(PoseArray, "/airdrop/poses", lambda m: None, RELIABLE)
    node.create_subscription(DiagnosticArray, "/airdrop/events", lambda m: None, EVENTS)
    node.create_subscription(String, "/airdrop/scenario", scenario.append,
                             QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    sim = NodeProcess("simulator", "--ros-args", "--params-file", str(cfg), log_dir=tmp_path)
    try:
        assert _wait_for_poses(node, stamps, 10), sim.stderr()
        assert spin_until(node, lambda: scenario, 10.0)
        text = scenario[-1].data
        assert str(sounding) not in text and "1000.0" in text and "280.0" in text  # the rows, not the path
        # issue 18: the node takes the profile like any parameter; the document carries its constants
        doc = yaml.safe_load(text)["/**"]["ros__parameters"]
        assert (doc["model"], doc["parachute.inflation_law"], doc["parachute.fill_constant"]) == ("fill_time", "time", 8.0)
        sounding.unlink()
        client = AsyncParameterClient(node, "simulator")
        assert client.wait_for_services(timeout_sec=10.0)
        future = client.set_parameters([Parameter("wind.table_file", value=str(secret))])
        assert spin_until(node, future.done, 10.0)
        result = future.result().results[0]
        assert not result.successful and "never for a caller" in result.reason and "hunter2" not in result.reason
        future = client.set_parameters([Parameter("model", value="paper")])  # every constant follows it
        assert spin_until(node, future.done, 10.0) and future.result().results[0].successful
        reset = node.create_client(Trigger, "/simulator/reset")
        assert reset.wait_for_service(timeout_sec=10.0)
        before = stamps[-1]
        future = reset.call_async(Trigger.Request())
        assert spin_until(node, future.done, 10.0) and future.result().success, sim.stderr()
        assert _wait_for_poses(node, stamps, 5), sim.stderr()
        assert min(stamps[-5:]) < before  # a new drop, flown with the rows it kept
        assert spin_until(node, lambda: "distance" in scenario[-1].data, 10.0)
        doc = yaml.safe_load(scenario[-1].data)["/**"]["ros__parameters"]
        assert (doc["model"], doc["parachute.inflation_law"], doc["parachute.fill_constant"]) == ("paper", "distance", 7.112)
        assert "280.0" in scenario[-1].data
    finally:
        code = sim.stop()
        node.destroy_node()
    assert code == 0 and "Traceback" not in sim.stderr() and "hunter2" not in sim.stderr(), sim.stderr()
