"""A careless or malicious peer on the drop's DDS graph: a message a node cannot use is refused, never its death.

Real nodes (the installed `recorder`, `monitor`) over real DDS on loopback (issue 33 item 5).
"""

import rclpy
from conftest import NodeProcess, spin_until
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
EVENTS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def test_the_recorder_skips_a_topic_of_a_type_it_cannot_record_and_records_the_rest(ros_context, tmp_path):
    from std_srvs.srv import Trigger

    from para_sim_ros.recording.reader import topics

    node = rclpy.create_node("hostile_types")
    bad = node.create_publisher(Trigger.Event, "/airdrop/trigger_event", RELIABLE)  # a service's event type
    good = node.create_publisher(String, "/airdrop/scenario", RELIABLE)
    rec = NodeProcess("recorder", "--ros-args", "-p", f"output:={tmp_path / 'bag'}", log_dir=tmp_path)
    try:
        assert spin_until(node, lambda: good.get_subscription_count() > 0, 60.0), rec.stderr()
        for _ in range(5):
            good.publish(String(data="x"))
            bad.publish(Trigger.Event())
            spin_until(node, lambda: False, 0.1)
        assert spin_until(node, lambda: "not recording /airdrop/trigger_event" in rec.stderr(), 30.0), rec.stderr()
        assert rec.proc.poll() is None  # alive
    finally:
        code = rec.stop()
        node.destroy_node()
    assert code == 0, rec.stderr()
    assert "Traceback" not in rec.stderr()
    counts = {t: v["count"] for t, v in topics(tmp_path / "bag").items()}
    assert counts.get("/airdrop/scenario") == 5 and "/airdrop/trigger_event" not in counts


def test_the_monitor_counts_an_event_it_cannot_read_and_lives(ros_context, tmp_path):
    node = rclpy.create_node("hostile_events")
    pub = node.create_publisher(DiagnosticArray, "/airdrop/events", EVENTS)
    health = []
    node.create_subscription(DiagnosticArray, "/diagnostics", health.append, RELIABLE)
    mon = NodeProcess("monitor", "--ros-args", "-p", "monitor.diagnostics_rate_hz:=5.0", log_dir=tmp_path)
    try:
        assert spin_until(node, lambda: pub.get_subscription_count() > 0, 60.0), mon.stderr()
        for time_s in ("soon", "nan", "1e999"):
            kv = [KeyValue(key="jumper", value="j01"), KeyValue(key="phase", value="deploying"),
                  KeyValue(key="time_s", value=time_s)]
            pub.publish(DiagnosticArray(status=[DiagnosticStatus(name="airdrop/j01/phase", values=kv)]))

        def rejected() -> int:
            for arr in reversed(health):
                for st in arr.status:
                    kv = {v.key: v.value for v in st.values}
                    if st.name == "airdrop/monitor" and "rejected_messages" in kv:
                        return int(kv["rejected_messages"])
            return 0

        assert spin_until(node, lambda: rejected() == 3, 60.0), (rejected(), mon.stderr())
        assert mon.proc.poll() is None and "cannot use" in mon.stderr()
    finally:
        code = mon.stop()
        node.destroy_node()
    assert code == 0 and "Traceback" not in mon.stderr(), mon.stderr()


def test_a_stick_that_is_not_the_scenarios_turns_the_monitor_to_error_at_once(ros_context, tmp_path):
    # a valid scenario of 3 systems, pose arrays of 2: no tick can be evaluated, and the monitor's
    # diagnostics must say so now, not OK "no pair below Eq. 6" (issue 33 item 6)
    from geometry_msgs.msg import Pose, PoseArray

    from para_sim_ros.physics.parameters import Scenario, scenario_text
    from para_sim_ros.ros import messages

    node = rclpy.create_node("hostile_stick")
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    scenario = node.create_publisher(String, "/airdrop/scenario", latched)
    events = node.create_publisher(DiagnosticArray, "/airdrop/events", EVENTS)
    poses = node.create_publisher(PoseArray, "/airdrop/poses", RELIABLE)
    health = []
    node.create_subscription(DiagnosticArray, "/diagnostics", health.append, RELIABLE)
    values = {k: v for k, v in Scenario.from_values({"stick.masses": [90.0, 90.0, 90.0]}).values.items()
              if not k.startswith("monitor.")}
    mon = NodeProcess("monitor", "--ros-args", "-p", "monitor.diagnostics_rate_hz:=5.0", log_dir=tmp_path)

    def latest():
        for arr in reversed(health):
            for st in arr.status:
                if st.name == "airdrop/monitor":
                    return st
        return None

    try:
        assert spin_until(node, lambda: poses.get_subscription_count() > 0 and scenario.get_subscription_count() > 0,
                          60.0), mon.stderr()
        scenario.publish(String(data=scenario_text(values)))
        for k in range(10):
            t = 0.1 * k
            events.publish(DiagnosticArray(header=messages.header(t)))
            poses.publish(PoseArray(header=messages.header(t), poses=[Pose(), Pose()]))
            spin_until(node, lambda: False, 0.05)
        assert spin_until(node, lambda: latest() is not None and latest().level == DiagnosticStatus.ERROR
                          and "the poses list 2 systems, the scenario 3" in latest().message, 60.0), (
            latest(), mon.stderr())
    finally:
        code = mon.stop()
        node.destroy_node()
    assert code == 0 and "Traceback" not in mon.stderr(), mon.stderr()


def test_a_recorder_on_a_full_disk_says_so_once_and_keeps_what_it_wrote(ros_context, tmp_path):
    # a file-size limit (ulimit -f): the recorder died with a double traceback and no metadata.yaml
    # (issue 33 item 4); now one line, its status "failed", the complete chunks readable with --recover
    import json
    import os
    import resource
    import subprocess

    from conftest import executable

    from para_sim_ros.recording.reader import Recovery, read

    def limited():
        resource.setrlimit(resource.RLIMIT_FSIZE, (3 << 20, 3 << 20))

    status = tmp_path / "recorder.json"
    log = (tmp_path / "recorder.log").open("w")
    rec = subprocess.Popen([executable("recorder"), "--ros-args", "-p", f"output:={tmp_path / 'bag'}",
                            "-p", f"status_file:={status}"], stdout=log, stderr=subprocess.STDOUT,
                           env=os.environ.copy(), preexec_fn=limited)
    node = rclpy.create_node("full_disk")
    pub = node.create_publisher(String, "/airdrop/scenario", RELIABLE)
    try:
        assert spin_until(node, lambda: pub.get_subscription_count() > 0, 60.0)
        rng = __import__("random").Random(5)
        for _ in range(400):  # 40 MB of incompressible text against a 3 MB file limit
            pub.publish(String(data="".join(rng.choice("abcdefghijklmnopqrstuvwxyz0123456789") for _ in range(100_000))))
            spin_until(node, lambda: False, 0.01)
        text = lambda: (tmp_path / "recorder.log").read_text()  # noqa: E731
        assert spin_until(node, lambda: "cannot write the bag" in text(), 60.0), text()
    finally:
        rec.send_signal(__import__("signal").SIGINT)
        code = rec.wait(timeout=60)
        node.destroy_node()
    out = (tmp_path / "recorder.log").read_text()
    assert code == 0 and "Traceback" not in out and out.count("cannot write the bag") == 1, out[-3000:]
    doc = json.loads(status.read_text())
    assert doc["state"] == "failed" and doc["error"]
    report = Recovery()
    kept = sum(1 for _ in read(tmp_path / "bag", recover=True, report=report))
    assert kept > 0 and kept == report.messages
