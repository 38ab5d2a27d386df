"""The live graph as a ROS user drives it, over real DDS: a monitor that configures itself, only its own
parameters, ~/reset, /clock at real time, namespaces side by side, a simulator that says when it is behind."""

import signal
import time

import numpy as np
import pytest
import rclpy
from conftest import NodeProcess, run_cli, spin_until, write_params
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseArray
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from para_sim_ros.cli import jump_result
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.ros.topics import EVENTS

RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
BEST_EFFORT = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
UNSAFE = {"aircraft.speed": 60.0, "aircraft.altitude": 80.0, "stick.masses": [90.0, 120.0, 70.0], "stick.queues": 2,
          "stick.interval": 0.4, "publish_rate_hz": 50.0, "real_time_factor": 2.0, "wait_for_subscribers": 1,
          "wait_timeout": 60.0}


def _stamp(msg) -> float:
    return round(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, 6)


def _kv(status) -> dict[str, str]:
    return {v.key: v.value for v in status.values}


def _pairs(arrays) -> dict[tuple[str, str], list[float]]:
    """Eq. 6 WARN stamps per pair in a list of warning arrays."""
    out: dict[tuple[str, str], list[float]] = {}
    for arr in arrays:
        for st in arr.status:
            if st.level == DiagnosticStatus.WARN and st.name.startswith("airdrop/pair/"):
                kv = _kv(st)
                out.setdefault((kv["leader"], kv["follower"]), []).append(_stamp(arr))
    return out


def _health(arrays, name: str = "airdrop/monitor") -> list[dict[str, str]]:
    return [{"level": st.level, "message": st.message, **_kv(st)} for a in arrays for st in a.status if st.name == name]


def _stop(*procs: NodeProcess) -> list[tuple[int, str]]:
    """SIGINT every node (in a finally: a failed test must not leave nodes on the graph); codes and logs."""
    out = []
    for p in procs:
        try:
            out.append((p.stop(), p.stderr()))
        except Exception as exc:  # noqa: BLE001 - a hung node is killed by stop(); report it, stop the rest
            out.append((-1, f"{exc}\n{p.stderr()}"))
    return out


def _clean(stopped: list[tuple[int, str]]) -> None:
    """Every node exited 0 on SIGINT without a traceback or a rosout complaint."""
    for code, text in stopped:
        assert code == 0 and "Traceback" not in text and "rosout" not in text, text


def test_monitor_declares_only_its_own_parameters(ros_context, tmp_path):
    cfg = write_params(tmp_path / "all.yaml", **UNSAFE, **{"monitor.clearance_threshold": 2.0})
    node = rclpy.create_node("monitor_params")
    mon = NodeProcess("monitor", "--ros-args", "--params-file", str(cfg), log_dir=tmp_path)
    try:
        client = AsyncParameterClient(node, "monitor")
        assert client.wait_for_services(timeout_sec=30.0), mon.stderr()
        future = client.list_parameters()
        assert spin_until(node, future.done, 10.0)
        assert set(future.result().result.names) == {"monitor.clearance_threshold", "monitor.diagnostics_rate_hz",
                                                      "monitor.stale_after_s", "use_sim_time", "status_file",
                                                      "start_type_description_service"}  # rclpy's own two
        for name, value in (("publish_rate_hz", 5.0), ("parachute.nominal_diameter", 30.0),
                            ("status_file", "/tmp/elsewhere.json")):  # where a launcher looks: read-only
            future = client.set_parameters([Parameter(name, value=value)])
            assert spin_until(node, future.done, 10.0)
            assert not future.result().results[0].successful, name  # not the monitor's: refused, not ignored
        future = client.get_parameters(["monitor.clearance_threshold"])
        assert spin_until(node, future.done, 10.0) and future.result().values[0].double_value == 2.0  # from the file
        future = client.set_parameters([Parameter("monitor.clearance_threshold", value=3.0)])
        assert spin_until(node, future.done, 10.0) and future.result().results[0].successful
        future = client.set_parameters([Parameter("monitor.clearance_threshold", value=-1.0)])
        assert spin_until(node, future.done, 10.0)
        result = future.result().results[0]
        assert not result.successful and "monitor.clearance_threshold" in result.reason
    finally:
        node.destroy_node()
        stopped = _stop(mon)
    _clean(stopped)


def test_after_reset_the_monitor_evaluates_the_new_drop(ros_context, tmp_path):
    cfg = write_params(tmp_path / "stick.yaml", **{**UNSAFE, "exit_when_landed": False})
    node = rclpy.create_node("reset_listener")
    warnings, health = [], []
    node.create_subscription(DiagnosticArray, "/airdrop/interaction_warnings", warnings.append, RELIABLE)
    node.create_subscription(DiagnosticArray, "/diagnostics", health.append, RELIABLE)
    procs = [NodeProcess("monitor", "--ros-args", log_dir=tmp_path)]
    mon = procs[0]
    try:
        # This listener hears the monitor before the drop begins (the first breach is 0.2 s in).
        assert spin_until(node, lambda: node.count_publishers("/airdrop/interaction_warnings") > 0, 60.0)
        spin_until(node, lambda: False, 0.5)
        procs.append(NodeProcess("simulator", "--ros-args", "--params-file", str(cfg), log_dir=tmp_path))

        def evaluated() -> float:
            h = _health(health)
            return float(h[-1]["last_stamp"]) if h else -1.0

        assert spin_until(node, lambda: evaluated() >= 4.0, 120.0), mon.stderr()
        first = _pairs(warnings)
        early = {p: [t for t in s if t <= 4.0] for p, s in first.items() if min(s) <= 4.0}
        assert early, "the 0.4 s stick breaches in its first seconds"
        n = len(warnings)
        reset = node.create_client(Trigger, "/simulator/reset")
        assert reset.wait_for_service(timeout_sec=10.0)
        future = reset.call_async(Trigger.Request())
        assert spin_until(node, future.done, 10.0) and future.result().success
        # The new drop is evaluated: health goes back to t < 4 s, then past it, with the same early warnings.
        assert spin_until(node, lambda: 0.0 <= evaluated() < 3.0, 60.0), mon.stderr()
        assert spin_until(node, lambda: evaluated() >= 4.0, 120.0), mon.stderr()
        again = _pairs(warnings[n:])
        assert {p: [t for t in s if t <= 4.0] for p, s in again.items() if min(s) <= 4.0} == early
    finally:
        node.destroy_node()
        stopped = _stop(*reversed(procs))
    _clean(stopped)


def test_clock_is_published_every_tick_at_real_time(ros_context, tmp_path):
    cfg = write_params(tmp_path / "rt.yaml", **{**UNSAFE, "real_time_factor": 1.0, "wait_for_subscribers": 1})
    node = rclpy.create_node("clock_listener")
    clocks, ticks = [], []
    node.create_subscription(Clock, "/clock", lambda m: clocks.append(round(m.clock.sec + m.clock.nanosec * 1e-9, 6)),
                             BEST_EFFORT)
    node.create_subscription(PoseArray, "/airdrop/poses", lambda m: ticks.append(_stamp(m)), RELIABLE)
    node.create_subscription(DiagnosticArray, "/airdrop/events", lambda m: None, EVENTS)
    sim = NodeProcess("simulator", "--ros-args", "--params-file", str(cfg), log_dir=tmp_path)
    try:
        assert spin_until(node, lambda: len(ticks) >= 100 and clocks, 120.0), sim.stderr()
    finally:
        node.destroy_node()
        stopped = _stop(sim)
    _clean(stopped)
    # The simulator's own count: one /clock per tick (the subscription is best effort, so what this
    # listener heard is a subset), and every /clock heard carries a tick's sim time.
    line = next(ln for ln in stopped[0][1].splitlines() if "]: published " in ln)
    counts = {k: int(v) for k, v in (item.rsplit("=", 1) for item in line.split("]: published ", 1)[1].split())}
    assert counts["/clock"] == counts["/airdrop/poses"] >= 100
    grid = {round(k * 0.02, 6) for k in range(int(max(clocks) / 0.02) + 2)}
    assert set(clocks) <= grid and set(ticks) <= grid


def test_two_namespaces_run_two_drops_without_cross_talk(ros_context, tmp_path):
    safe = {**UNSAFE, "stick.masses": [90.0, 100.0], "stick.interval": 3.0, "real_time_factor": 4.0,
            "exit_when_landed": True}
    cfg = {"a": write_params(tmp_path / "a.yaml", **{**UNSAFE, "real_time_factor": 4.0, "exit_when_landed": True}),
           "b": write_params(tmp_path / "b.yaml", **{**safe, "wait_for_subscribers": 2})}
    node = rclpy.create_node("two_drops")
    warnings = {ns: [] for ns in ("a", "b", "")}
    health = {ns: [] for ns in ("a", "b")}
    ticks = {ns: [] for ns in ("a", "b")}
    for ns in ("a", "b", ""):
        prefix = f"/{ns}" if ns else ""
        node.create_subscription(DiagnosticArray, f"{prefix}/airdrop/interaction_warnings", warnings[ns].append,
                                 RELIABLE)
    for ns in ("a", "b"):
        node.create_subscription(DiagnosticArray, f"/{ns}/diagnostics", health[ns].append, RELIABLE)
        node.create_subscription(PoseArray, f"/{ns}/airdrop/poses", lambda m, ns=ns: ticks[ns].append(_stamp(m)),
                                 RELIABLE)
    bag = tmp_path / "b_bag"
    procs = {"rec_b": NodeProcess("recorder", "--ros-args", "-r", "__ns:=/b", "-p", f"output:={bag}",
                                  log_dir=tmp_path)}
    for ns in ("a", "b"):
        (tmp_path / ns).mkdir()
        procs[f"mon_{ns}"] = NodeProcess("monitor", "--ros-args", "-r", f"__ns:=/{ns}", log_dir=tmp_path / ns)
    try:
        # This listener hears both monitors before the drops begin (the first breach is 0.1 s in).
        assert spin_until(node, lambda: all(node.count_publishers(f"/{ns}/airdrop/interaction_warnings") > 0
                                            for ns in ("a", "b")), 60.0)
        spin_until(node, lambda: False, 0.5)
        for ns in ("a", "b"):
            procs[f"sim_{ns}"] = NodeProcess("simulator", "--ros-args", "-r", f"__ns:=/{ns}", "--params-file",
                                             str(cfg[ns]), log_dir=tmp_path / ns)
        for ns in ("a", "b"):
            sim = procs[f"sim_{ns}"]
            assert spin_until(node, lambda sim=sim: sim.proc.poll() is not None, 180.0), sim.stderr()

        def done(ns: str) -> bool:
            h = _health(health[ns])
            return bool(h and ticks[ns] and float(h[-1]["last_stamp"]) >= max(ticks[ns]) - 1e-3)

        assert spin_until(node, lambda: done("a") and done("b"), 90.0), procs["mon_a"].stderr()
        spin_until(node, lambda: False, 0.5)
    finally:
        node.destroy_node()
        stopped = _stop(*procs.values())
    _clean(stopped)
    offline, _ = jump_result(Scenario.load(cfg["a"]))
    unsafe = {(p["leader"], p["follower"]) for p in offline["pairs"] if not p["safe"]}
    assert unsafe and unsafe <= set(_pairs(warnings["a"]))  # /a warns its own stick's breaches
    assert not _pairs(warnings["b"]) and not warnings[""]  # /b is safe; nothing on the root topics
    assert _health(health["a"])[-1]["tracked"] == "3" and _health(health["b"])[-1]["tracked"] == "2"
    assert int(_health(health["b"])[-1]["missed_ticks"]) == 0
    from para_sim_ros.recording.reader import topics

    recorded = topics(bag)
    assert recorded and all(t.startswith("/b/") for t in recorded), sorted(recorded)
    r = run_cli("analyze", str(bag), "--out", str(tmp_path / "an_b"), "--json")
    assert r.returncode == 0, r.stderr
    assert r.stdout.count('"id": "j0') == 2


def test_simulator_reports_when_it_falls_behind_its_rate(ros_context, tmp_path):
    # A simulator stopped for 3 s (SIGSTOP, as a busy machine would) is 3 s behind the wall clock
    # when it resumes: it must say so on /diagnostics (achieved rate, lag) and in its log.
    cfg = write_params(tmp_path / "stall.yaml", **{**UNSAFE, "aircraft.altitude": 1000.0, "real_time_factor": 1.0,
                                                   "wait_for_subscribers": 0})
    node = rclpy.create_node("behind_listener")
    diag = []
    node.create_subscription(DiagnosticArray, "/diagnostics", diag.append, RELIABLE)
    sim = NodeProcess("simulator", "--ros-args", "--params-file", str(cfg), log_dir=tmp_path)
    try:
        assert spin_until(node, lambda: len(_health(diag, "airdrop/simulator")) >= 2, 60.0), sim.stderr()
        sim.proc.send_signal(signal.SIGSTOP)
        time.sleep(3.0)  # the stall itself (what is asserted is what the simulator reports of it)
        sim.proc.send_signal(signal.SIGCONT)
        assert spin_until(node, lambda: any(float(h["lag_s"]) > 2.0 for h in _health(diag, "airdrop/simulator")),
                          60.0), sim.stderr()
    finally:
        node.destroy_node()
        stopped = _stop(sim)
    _clean(stopped)
    behind = [h for h in _health(diag, "airdrop/simulator") if float(h["lag_s"]) > 2.0][0]
    assert behind["level"] == DiagnosticStatus.WARN and "behind" in behind["message"]
    assert float(behind["requested_hz"]) == 50.0 and float(behind["lag_s"]) < 60.0
    assert "behind:" in stopped[0][1]


@pytest.mark.parametrize("n", [150])
def test_a_large_stick_over_the_stick_topics_is_recorded_losslessly(tmp_path, n):
    masses = np.resize([90.0, 120.0, 70.0, 145.0], n).tolist()
    cfg = write_params(tmp_path / "big.yaml", **{"aircraft.speed": 60.0, "aircraft.altitude": 100.0,
                                                  "stick.masses": masses, "stick.queues": 2, "stick.interval": 0.3,
                                                  "publish_rate_hz": 20.0, "real_time_factor": 10.0})
    r = run_cli("live", "--config", str(cfg), "--out", str(tmp_path / "out"))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "every published message recorded" in r.stdout
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "not evaluated: 0**" in summary and "agree tick by tick" in summary
    assert "/pose`" not in summary and "`/airdrop/poses`" in summary  # per-jumper topics off
    for name in ("simulator", "monitor", "recorder"):
        log = (tmp_path / "out" / "logs" / f"{name}.log").read_text()
        assert "Traceback" not in log and "rosout" not in log, log[-2000:]
