"""The installed `monitor`, fed by the installed `simulator`, over real DDS: warnings vs offline."""

import numpy as np
import pytest
import rclpy
from conftest import NodeProcess, spin_until, write_params
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseArray
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from para_sim_ros.cli import jump_result
from para_sim_ros.cluster.pairs import all_pairs, pair_thresholds
from para_sim_ros.physics.parameters import Scenario

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
BASE = {"aircraft.speed": 60.0, "aircraft.altitude": 80.0, "stick.masses": [90.0, 120.0, 70.0], "stick.queues": 2,
        "publish_rate_hz": 50.0, "real_time_factor": 2.0, "wait_for_subscribers": 2, "wait_timeout": 60.0,
        "exit_when_landed": True}
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _stamp(msg):
    return round(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, 6)


def _evaluated(health) -> float:
    """The last tick the monitor reports as evaluated (its /diagnostics health), s."""
    for arr in reversed(health):
        for st in arr.status:
            kv = {v.key: v.value for v in st.values}
            if "last_stamp" in kv:
                return float(kv["last_stamp"])
    return -1.0


def _fly(tmp, name, interval, *, late=False, monitor_args=(), **extra):
    """Run monitor + simulator on one stick; every warning array and pose-array stamp received.

    The monitor gets no stick parameters at all (only `monitor_args`): it configures itself from
    the simulator's latched scenario. late: the monitor starts after the simulator is up (it
    holds t = 0 for three subscribers: the monitor and this listener's two, the second made once
    the listener hears the monitor).
    """
    cfg = write_params(tmp / f"{name}.yaml", **{**BASE, "stick.interval": interval, **extra})
    node = rclpy.create_node(f"warn_listener_{name}")
    warnings, ticks, health, scenario = [], [], [], []
    node.create_subscription(DiagnosticArray, "/airdrop/interaction_warnings", warnings.append, RELIABLE)
    node.create_subscription(DiagnosticArray, "/diagnostics", health.append, RELIABLE)
    node.create_subscription(PoseArray, "/airdrop/poses", lambda m: ticks.append(_stamp(m)), RELIABLE)
    # the simulator counts a subscriber on its poses and its events: this listener is one of the two
    node.create_subscription(DiagnosticArray, "/airdrop/events", lambda m: None, RELIABLE)
    node.create_subscription(String, "/airdrop/scenario", scenario.append, LATCHED)
    procs = []
    try:
        if late:  # it holds t = 0 for a third subscriber: this listener's second, made once it hears the monitor
            procs.append(NodeProcess("simulator", "--ros-args", "--params-file", str(cfg),
                                     "-p", "wait_for_subscribers:=3", log_dir=tmp))
            assert spin_until(node, lambda: scenario, 60.0), procs[0].stderr()
        mon = NodeProcess("monitor", "--ros-args", *monitor_args, log_dir=tmp)
        procs.append(mon)
        # Hear the monitor before the drop begins (discovery of its publisher, then a settle): a
        # warning sent before this listener matched would never reach it (seen once, on a busy run).
        assert spin_until(node, lambda: node.count_publishers("/airdrop/interaction_warnings") > 0, 60.0)
        spin_until(node, lambda: False, 0.5)
        if late:
            node.create_subscription(PoseArray, "/airdrop/poses", lambda m: None, RELIABLE)
            node.create_subscription(DiagnosticArray, "/airdrop/events", lambda m: None, RELIABLE)
        else:
            procs.append(NodeProcess("simulator", "--ros-args", "--params-file", str(cfg), log_dir=tmp))
        sim = procs[0] if late else procs[1]
        assert spin_until(node, lambda: sim.proc.poll() is not None, 120.0), sim.stderr()
        # Wait for a state, not for wall time: the monitor's health reports the last tick it has
        # evaluated; on a busy machine it may lag the simulator by seconds.
        assert spin_until(node, lambda: _evaluated(health) >= max(ticks) - 1e-3, 90.0), (max(ticks), mon.stderr())
        spin_until(node, lambda: False, 0.5)
    finally:
        codes = {p.proc.args[0].rsplit("/", 1)[-1]: p.stop() for p in procs}
    node.destroy_node()
    assert codes == {"simulator": 0, "monitor": 0}, (codes, mon.stderr(), sim.stderr())
    for p in procs:  # a clean SIGINT: no rosout complaint, no traceback
        assert "rosout" not in p.stderr() and "Traceback" not in p.stderr(), p.stderr()
    assert "after the wait timeout" not in sim.stderr()  # both subscribers were there when it started
    return cfg, warnings, ticks, health


def _offline_breaches(cfg, ticks):
    """{(leader, follower): set of tick stamps} where the offline separation is below Eq. 6."""
    _, run = jump_result(Scenario.load(cfg), trajectory=True)
    s = run.summary
    pairs = all_pairs(len(run.systems))
    thr = pair_thresholds(run, pairs)
    out = {}
    for t in ticks:
        for (a, b), limit in zip(pairs, thr, strict=True):
            air = all(s.exit_time[k] <= t + 1e-9 and not s.landing_time[k] <= t for k in (a, b))
            if not air:
                continue
            d = np.linalg.norm(run.trajectory.position_at(a, t) - run.trajectory.position_at(b, t))
            if d < limit:
                out.setdefault((run.systems[a].id, run.systems[b].id), set()).add(t)
    return out


@pytest.mark.parametrize("late", [False, True], ids=["monitor-first", "monitor-joins-late"])
def test_unsafe_stick_warns_for_exactly_the_offline_pairs_and_spans(ros_context, tmp_path, late):
    # A 5 m clearance threshold: the monitor also warns where the parts (jumper, lines, canopy)
    # come within 5 m, drawn at their largest, so never later or farther than offline. The
    # monitor has no stick parameters: it reads the stick from the latched scenario.
    cfg, warnings, ticks, health = _fly(tmp_path, "unsafe", 0.4, late=late,
                                        monitor_args=("-p", "monitor.clearance_threshold:=5.0"))
    live, parts = {}, {}
    for arr in warnings:
        for st in arr.status:
            kv = {v.key: v.value for v in st.values}
            if st.name.startswith("airdrop/clearance/"):
                assert st.level == DiagnosticStatus.WARN and float(kv["clearance_m"]) <= 5.0
                key = (kv["leader"], kv["follower"])
                parts[key] = min(parts.get(key, np.inf), float(kv["clearance_m"]))
            elif st.level == DiagnosticStatus.WARN:
                live.setdefault((kv["leader"], kv["follower"]), set()).add(_stamp(arr))
                assert float(kv["separation_m"]) <= float(kv["threshold_m"])  # both to the mm: 13.8497 is "13.850"
                assert 0.0 <= float(kv["clearance_m"]) <= float(kv["separation_m"])
                assert kv["leader_phase"] and kv["follower_phase"]
    result, _ = jump_result(Scenario.load(cfg))
    for p in result["pairs"]:
        if p["clearance"] < 4.5:  # offline within the threshold: the monitor saw it, no farther
            assert parts[(p["leader"], p["follower"])] <= p["clearance"] + 0.5, p
    # The simulator's tick grid (not the ticks this listener happened to receive).
    grid = [round(k * 2.0 / 50.0, 6) for k in range(int(round(max(ticks) / 0.04)) + 1)]
    offline = _offline_breaches(cfg, grid)
    assert offline, "the 60 m/s, 0.4 s stick is unsafe"
    assert set(live) == set(offline)
    for pair, stamps in offline.items():
        assert live[pair] == stamps, pair
    cleared = {(kv["leader"], kv["follower"]) for arr in warnings for st in arr.status
               if st.level == DiagnosticStatus.OK and st.name.startswith("airdrop/pair/")
               for kv in [{v.key: v.value for v in st.values}]}
    assert cleared == set(offline)  # every breach is reported cleared
    assert health and health[-1].status[0].name == "airdrop/monitor"


def test_safe_stick_gets_no_warning(ros_context, tmp_path):
    cfg, warnings, ticks, health = _fly(tmp_path, "safe", 2.0)
    grid = [round(k * 2.0 / 50.0, 6) for k in range(int(round(max(ticks) / 0.04)) + 1)]
    assert not _offline_breaches(cfg, grid)
    assert not any(st.level == DiagnosticStatus.WARN and st.name.startswith("airdrop/pair/")
                   for arr in warnings for st in arr.status)
    values = {v.key: v.value for v in health[-1].status[0].values}
    assert int(values["evaluations"]) > 10 and health[-1].status[0].level == DiagnosticStatus.OK


@pytest.mark.parametrize(("args", "name"), [(["-p", "monitor.stale_after_s:=-1.0"], "monitor.stale_after_s"),
                                            (["-p", "parachute.size:=3.0"], "parachute.size"),
                                            # issue 22 item 2: inside the old (0, 100], a timer rcl cannot run
                                            (["-p", "monitor.diagnostics_rate_hz:=1e-12"],
                                             "monitor.diagnostics_rate_hz")])
def test_monitor_bad_parameter_exits_nonzero(tmp_path, args, name):
    mon = NodeProcess("monitor", "--ros-args", *args, log_dir=tmp_path)
    code = mon.proc.wait(timeout=30)
    mon.stop()
    errors = [ln for ln in mon.stderr().splitlines() if "ERROR" in ln]
    assert code == 2 and len(errors) == 1 and name in errors[0], mon.stderr()
    assert "Traceback" not in mon.stderr()


def _events_msg(t, events=()):
    """An airdrop/events array stamped t with (jumper, phase, time) events, as the simulator sends them."""
    from para_sim_ros.ros import messages

    return DiagnosticArray(header=messages.header(t), status=[
        messages.status(DiagnosticStatus.OK, f"airdrop/{j}/phase", ph, jumper=j, phase=ph, time_s=repr(te),
                        speed="60.0") for j, ph, te in events])


@pytest.mark.parametrize("first", ["events", "poses"])
def test_after_reset_each_tick_is_evaluated_with_its_own_drops_events(ros_context, first):
    # After ~/reset both streams go back to t = 0, in either order, and an old-drop pose may still
    # be queued: the new drop's exit event must survive, the old pose must not be taken for the new drop.
    import time as _time

    import yaml

    from para_sim_ros.ros import serialised
    from para_sim_ros.ros.monitor import Monitor

    mon = Monitor()
    try:
        scenario = {"/**": {"ros__parameters": {"stick.masses": [90.0, 90.0], "stick.interval": 0.4}}}
        mon._scenario(String(data=yaml.safe_dump(scenario)))
        pos = np.array([[0.0, 0.0], [0.0, 500.0], [1000.0, 1000.0]])  # far apart: nothing to warn
        direction = np.array([[1.0, 1.0], [0.0, 0.0], [0.0, 0.0]])

        def pose(t):
            mon._poses(serialised.pose_array_cdr(t, pos, direction, np.zeros(2)), {"source_timestamp": _time.time_ns()})

        for k in range(11):  # the first drop, 0 … 0.4 s
            t = round(0.04 * k, 6)
            mon._events(_events_msg(t, [("j01", "deploying", 0.0)] if k == 0 else []))
            pose(t)
        assert mon.stats["evaluations"] == 11 and mon.tracks["j01"].phase_at(0.0) == "deploying"
        restart = [lambda: mon._events(_events_msg(0.0, [("j01", "deploying", 0.0)])), lambda: pose(0.0)]
        pose(0.44)  # the old drop's last pose, queued: its events never come
        for step in (restart if first == "events" else restart[::-1]):
            step()
        for k in range(1, 11):
            t = round(0.04 * k, 6)
            mon._events(_events_msg(t))
            pose(t)
        assert mon.tracks["j01"].phase_at(0.2) == "deploying"  # the new drop's exit event survived
        assert mon.stats["evaluations"] == 22 and mon.evaluated == pytest.approx(0.4)
        assert mon.stats["missed_ticks"] == 0  # 0.44 was never announced: not a tick
    finally:
        mon.destroy_node()


def test_a_monitor_joining_after_the_events_history_takes_the_latched_phases(ros_context):
    # Joined 50 s into a drop whose early exit events have left the events' history: the latched
    # airdrop/phases says who is airborne; without it both would count as aboard and their pair,
    # 2 m apart, would go unchecked.
    import time as _time

    import yaml

    from para_sim_ros.ros import messages, serialised
    from para_sim_ros.ros.monitor import Monitor

    mon = Monitor()
    try:
        scenario = {"/**": {"ros__parameters": {"stick.masses": [90.0, 90.0], "stick.interval": 0.4}}}
        mon._scenario(String(data=yaml.safe_dump(scenario)))
        def phases(t: float, state: str) -> DiagnosticArray:
            return DiagnosticArray(header=messages.header(t), status=[messages.status(
                DiagnosticStatus.OK, "airdrop/phases", "phase per jumper", j01=state, j02=state)])

        # the topic's history, oldest first, then a stale one late: the newest is kept
        for t, state in ((10.0, "aboard"), (50.0, "descending"), (20.0, "aboard")):
            mon._joined(phases(t, state))
        assert mon.joined is not None and mon.joined[0] == 50.0
        mon._events(_events_msg(50.02))
        pos = np.array([[0.0, 2.0], [0.0, 0.0], [500.0, 500.0]])
        direction = np.array([[0.0, 0.0], [0.0, 0.0], [-1.0, -1.0]])
        mon._poses(serialised.pose_array_cdr(50.02, pos, direction, np.zeros(2)), {"source_timestamp": _time.time_ns()})
        assert mon.stats["evaluations"] == 1 and mon.stats["pairs_checked"] == 1
        assert set(mon.breaching) == {("j01", "j02")}  # 2 m apart, below Eq. 6
        assert mon.tracks["j01"].phase_at(49.0) == "aboard"  # before it joined: not known, never assumed
        mon._joined(phases(60.0, "landed"))  # after its first evaluation the events say every change
        assert mon.joined[0] == 50.0
    finally:
        mon.destroy_node()


def test_a_scenario_that_does_not_validate_stops_every_all_clear(ros_context):
    # Issue 22 item 1: a monitor that cannot take the current scenario never goes on checking
    # against the previous one: nothing is evaluated, /diagnostics says ERROR, and every tick
    # announced meanwhile is counted missed, until a scenario that validates arrives.
    import time as _time

    import yaml

    from para_sim_ros.ros import serialised
    from para_sim_ros.ros.monitor import Monitor

    mon = Monitor()
    health = []
    mon.diag_pub.publish = health.append  # what it would say on /diagnostics
    try:
        good = {"/**": {"ros__parameters": {"stick.masses": [90.0, 90.0], "stick.interval": 0.4}}}
        mon._scenario(String(data=yaml.safe_dump(good)))
        pos = np.array([[0.0, 2.0], [0.0, 0.0], [500.0, 500.0]])  # 2 m apart: a breach
        direction = np.array([[0.0, 0.0], [0.0, 0.0], [-1.0, -1.0]])

        def tick(t):
            mon._events(_events_msg(t, [("j01", "descending", 0.0), ("j02", "descending", 0.0)] if t == 1.0 else []))
            mon._poses(serialised.pose_array_cdr(t, pos, direction, np.zeros(2)), {"source_timestamp": _time.time_ns()})

        tick(1.0)
        assert mon.stats["evaluations"] == 1 and set(mon.breaching) == {("j01", "j02")}
        bad = {"/**": {"ros__parameters": {"stick.masses": [90.0, -5.0], "stick.interval": 0.4}}}
        mon._scenario(String(data=yaml.safe_dump(bad)))
        assert mon.ids == [] and mon.breaching == {}
        for t in (1.02, 1.04, 1.06):
            tick(t)
        assert mon.stats["evaluations"] == 1  # nothing checked against the old stick
        mon._health()
        status = health[-1].status[0]
        assert status.level == DiagnosticStatus.ERROR and "stick.masses" in status.message, status.message
        mon._scenario(String(data=yaml.safe_dump(good)))  # a valid one again: checking resumes
        tick(1.08)
        assert mon.stats["evaluations"] == 2 and mon.stats["missed_ticks"] == 3  # the three, never an all-clear
    finally:
        mon.destroy_node()


def test_a_tick_zero_after_any_tick_is_a_new_drop():
    from para_sim_ros.ros.monitor import restarted

    assert not restarted(0.0, -np.inf)  # the first drop's first tick
    assert restarted(0.0, 0.0) and restarted(0.0, 0.02)  # a reset before, or after, the drop's second tick
    assert restarted(0.5, 1.0) and not restarted(0.04, 0.02) and not restarted(0.02, 0.02)


def test_a_burst_of_resets_loses_no_tick_and_every_request_is_answered(ros_context, tmp_path):
    # Issue 22 item 7: 50 resets in 1.2 s left 39 ticks neither evaluated nor counted missed, and 39
    # of 50 concurrent requests were never answered. Every tick the simulator announces must end
    # evaluated or counted missed.
    import re

    from std_srvs.srv import Trigger

    cfg = write_params(tmp_path / "burst.yaml", **{**BASE, "real_time_factor": 1.0})
    node = rclpy.create_node("reset_burst")
    node.create_subscription(PoseArray, "/airdrop/poses", lambda m: None, RELIABLE)
    node.create_subscription(DiagnosticArray, "/airdrop/events", lambda m: None, RELIABLE)
    mon = NodeProcess("monitor", log_dir=tmp_path)
    sim = None
    try:
        assert spin_until(node, lambda: node.count_publishers("/airdrop/interaction_warnings") > 0, 60.0)
        sim = NodeProcess("simulator", "--ros-args", "--params-file", str(cfg), log_dir=tmp_path)
        reset = node.create_client(Trigger, "/simulator/reset")
        assert reset.wait_for_service(timeout_sec=60.0)
        assert spin_until(node, lambda: "drop started" in sim.stderr(), 60.0), sim.stderr()
        for _ in range(2):  # a burst of 25 at once, twice, as a hostile client would
            futures = [reset.call_async(Trigger.Request()) for _ in range(25)]
            assert spin_until(node, lambda fs=futures: all(f.done() for f in fs), 60.0)
            assert all(f.result().success for f in futures)
        assert spin_until(node, lambda: sim.proc.poll() is not None, 180.0), sim.stderr()
    finally:
        codes = [p.stop() for p in (sim, mon) if p is not None]
        node.destroy_node()
    assert codes == [0, 0], (sim.stderr()[-2000:], mon.stderr()[-2000:])
    announced = int(re.search(r"published .*/airdrop/events=(\d+)", sim.stderr()).group(1))
    m = re.search(r"coverage evaluated=(\d+) missed=(\d+)", mon.stderr())
    evaluated, missed = int(m.group(1)), int(m.group(2))
    assert evaluated + missed == announced, (evaluated, missed, announced)
    assert mon.stderr().count("a new drop") >= 2  # the bursts began new drops (a reset with no tick between makes none)
