"""Simulator node: steps the stick's RK4 dynamics on a steady timer and publishes it (DESIGN §5)."""

from __future__ import annotations

import time
from collections import Counter
from typing import Any

import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseArray, PoseStamped, TwistStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.engine import Engine, Event
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.ros import messages, params
from para_sim_ros.ros.spin import counts_line, spin

#: Reliable, keep last 100: DESIGN §5 says depth 10, but a Python recorder or monitor on a loaded
#: 2-core machine can lag more than 10 ticks at 10× real time, and keep-last then drops samples.
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
#: Samples kept per stick topic, spread over the stick's topics (a writer's history is what a
#: stalled reader can still get: a loaded machine's Python monitor lagged more than 100 ticks
#: and lost ticks). 1,000 per topic (20 s at 50 Hz) for small sticks, never below 100.
HISTORY_BUDGET = 20_000


def stick_qos(n_jumpers: int) -> QoSProfile:
    """Reliable keep-last QoS of the per-jumper topics: HISTORY_BUDGET samples over the stick's topics."""
    return QoSProfile(depth=int(min(1000, max(100, HISTORY_BUDGET // max(1, n_jumpers)))),
                      reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
#: The per-tick phase events: what the monitor evaluates each tick with and how it knows which
#: ticks exist, so they must survive a stalled reader: reliable, keep last 10,000 (100 s at
#: 100 Hz; keep-all would block the simulator behind a stopped monitor instead).
EVENTS = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE)
#: Timer period standing in for "as fast as possible" (real_time_factor 0), s.
FASTEST_PERIOD = 1e-4
#: Wall time to hold after the subscribers have matched, s: discovery completes on the
#: subscriber's side a moment after the publisher counts it (DESIGN §5: early messages are lost).
MATCH_SETTLE = 0.5


class Finished(Exception):
    """Every system has landed and exit_when_landed is set."""


class Simulator(Node):
    """Publishes every jumper's pose, twist and phase, the stick's PoseArray and markers."""

    def __init__(self) -> None:
        super().__init__("simulator")
        self.scenario, self.values = params.load_scenario(self)
        self.add_on_set_parameters_callback(params.runtime_guard(self.values, self._accepted))
        self.published: Counter[str] = Counter()
        self.ids = [s.id for s in build_stick(self.scenario)]
        qos = stick_qos(len(self.ids))
        self.pose_pubs = [self.create_publisher(PoseStamped, f"/airdrop/{i}/pose", qos) for i in self.ids]
        self.twist_pubs = [self.create_publisher(TwistStamped, f"/airdrop/{i}/twist", qos) for i in self.ids]
        self.phase_pubs = [self.create_publisher(String, f"/airdrop/{i}/phase", LATCHED) for i in self.ids]
        self.poses_pub = self.create_publisher(PoseArray, "/airdrop/poses", stick_qos(1))
        self.markers_pub = self.create_publisher(MarkerArray, "/airdrop/markers", RELIABLE)
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", BEST_EFFORT)
        # The scenario (for playback analysis), and each tick the phase events since the last
        # tick at their exact sim times (an empty array says "none up to this tick").
        self.scenario_pub = self.create_publisher(String, "/airdrop/scenario", LATCHED)
        self.events_pub = self.create_publisher(DiagnosticArray, "/airdrop/events", EVENTS)
        self.create_service(Trigger, "~/reset", self._reset)
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.timer = None
        self._start_timer()
        self.waiting_since = time.monotonic()
        self.matched_at: float | None = None
        self.running = self.values["wait_for_subscribers"] == 0
        self._begin_drop(self.scenario)
        self.get_logger().info(
            f"{len(self.ids)} systems, {self.values['publish_rate_hz']:g} Hz, real-time factor "
            f"{self.values['real_time_factor']:g}; waiting for {self.values['wait_for_subscribers']} subscriber(s)")

    # -- set-up --------------------------------------------------------------------------
    @staticmethod
    def _new_engine(scenario: Scenario) -> Engine:
        """A fresh engine with every system aboard at t = 0."""
        return Engine(build_stick(scenario), dt=scenario.dt, dt_descent=scenario.dt_descent, wind=scenario.wind)

    def _start_timer(self) -> None:
        """(Re)create the steady-clock timer at publish_rate_hz (or flat out for rtf 0)."""
        if self.timer is not None:
            self.destroy_timer(self.timer)
        rtf = self.values["real_time_factor"]
        period = FASTEST_PERIOD if rtf == 0 else 1.0 / self.values["publish_rate_hz"]
        self.timer = self.create_timer(period, self._tick, clock=self.steady)

    def _accepted(self, values: dict[str, Any]) -> None:
        """A validated runtime change: rates apply now, physics at the next ~/reset."""
        self._start_timer()
        self.get_logger().info("parameters accepted; physics changes apply at the next ~/reset")

    def _begin_drop(self, scenario: Scenario) -> None:
        """Everyone aboard at t = 0; announce the scenario and the phases (latched)."""
        self.scenario, self.engine = scenario, self._new_engine(scenario)
        self.k = 0
        self.fresh = True  # the t = 0 state has not been published yet
        self.last_phase: list[str | None] = [None] * len(self.ids)
        self.event_cursor = 0
        self._publish_scenario()
        self._publish_phases(tick=False)

    def _reset(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Restart the drop from t = 0 with the current parameters (validated when they were set)."""
        scenario = Scenario.from_values(self.values)
        if len(scenario.masses) != len(self.ids):
            response.success, response.message = False, "the number of systems cannot change at runtime"
            return response
        self._begin_drop(scenario)
        response.success, response.message = True, "drop restarted at t = 0"
        return response

    # -- the loop ------------------------------------------------------------------------
    def _sim_step(self) -> float:
        """Sim seconds per tick."""
        rtf = self.values["real_time_factor"]
        return (rtf if rtf > 0 else 1.0) / self.values["publish_rate_hz"]

    def _ready(self) -> bool:
        """Whether the drop may start (subscribers matched, or the wait timed out)."""
        if self.running:
            return True
        want = self.values["wait_for_subscribers"]
        have = min(pub.get_subscription_count() for pub in [self.poses_pub, *self.pose_pubs])
        now = time.monotonic()
        if have >= want:
            self.matched_at = self.matched_at or now
            self.running = now - self.matched_at >= MATCH_SETTLE
            if self.running:
                self.get_logger().info(f"drop started: {have} subscriber(s) matched on every pose topic")
        elif now - self.waiting_since > self.values["wait_timeout"]:
            self.get_logger().warning(f"starting with {have} of {want} subscribers after the wait timeout")
            self.running = True
        else:
            self.matched_at = None
        return self.running

    def _tick(self) -> None:
        """Advance sim time by one tick and publish the state."""
        if not self._ready():
            return
        if self.engine.done:
            if self.values["exit_when_landed"]:
                raise Finished
            return
        if self.fresh:
            self.fresh = False
        else:
            self.k += 1
            self.engine.advance_to(self.k * self._sim_step())
        self._publish()
        if self.engine.done:
            self.get_logger().info(f"all {len(self.ids)} systems landed at t = {self.engine.t:.2f} s")

    def _publish_scenario(self) -> None:
        """The validated parameters as a ROS parameter YAML, latched (recordings carry their scenario)."""
        text = yaml.safe_dump({"/**": {"ros__parameters": self.values}}, sort_keys=True)
        self._send(self.scenario_pub, String(data=text))

    def _publish_phases(self, *, tick: bool = True) -> None:
        """Publish every changed phase and, on a tick, the tick's phase events (always, stamped)."""
        new = self.engine.events[self.event_cursor:]
        for ev in new:
            self._send_phase(ev.jumper, ev.phase.label)
        if tick:
            self._publish_events(new)
        self.event_cursor = len(self.engine.events)
        for k, label in enumerate(self.engine.phase_labels()):
            self._send_phase(k, label)

    def _publish_events(self, new: list[Event]) -> None:
        """The phase events since the last tick, stamped with this tick (empty: none)."""
        self._send(self.events_pub, DiagnosticArray(header=messages.header(self.engine.t), status=[
            messages.status(DiagnosticStatus.OK, f"airdrop/{self.ids[ev.jumper]}/phase", ev.phase.label,
                            jumper=self.ids[ev.jumper], phase=ev.phase.label, time_s=repr(ev.time),
                            x=repr(ev.position[0]), y=repr(ev.position[1]), z=repr(ev.position[2]),
                            vx=repr(ev.velocity[0]), vy=repr(ev.velocity[1]), vz=repr(ev.velocity[2]),
                            speed=repr(ev.speed), path_angle=repr(ev.path_angle)) for ev in new]))

    def _send_phase(self, k: int, label: str) -> None:
        """One phase message (transient local: late joiners get the last)."""
        if label != self.last_phase[k]:
            self.last_phase[k] = label
            self._send(self.phase_pubs[k], String(data=label))

    def _send(self, publisher: Publisher, msg: object) -> None:
        """Publish and count (the counts are what a recording is checked against)."""
        publisher.publish(msg)
        self.published[publisher.topic_name] += 1

    def _publish(self) -> None:
        """Publish poses, twists, phases, the PoseArray, markers and /clock at the engine's time."""
        e, t = self.engine, self.engine.t
        pos, vel, direction, yaw = e.position(), e.velocity(), e.path_direction(), e.track_yaw()
        canopy, diameter = e.canopy_position(), e.canopy_diameter()
        self._publish_phases()  # before the poses, so a monitor sees each pose with its phase
        array = PoseArray(header=messages.header(t))
        markers = MarkerArray()
        for k in range(len(self.ids)):
            msg = messages.pose_stamped(t, pos[:, k], direction[:, k], yaw[k])
            self._send(self.pose_pubs[k], msg)
            self._send(self.twist_pubs[k], messages.twist_stamped(t, vel[:, k]))
            array.poses.append(msg.pose)
            markers.markers.extend(messages.system_markers(t, k, pos[:, k], canopy[:, k], diameter[k]))
        self._send(self.poses_pub, array)
        self._send(self.markers_pub, markers)
        if self.values["real_time_factor"] != 1.0:
            self._send(self.clock_pub, ClockMsg(clock=messages.stamp(t)))

    def close(self) -> None:
        """Log the messages published per topic (what a recording is checked against)."""
        self.get_logger().info(counts_line("published", self.published))


def main(args: list[str] | None = None) -> int:
    """Run the simulator node until Ctrl-C (exit 0), or until all have landed with exit_when_landed."""
    return spin(Simulator, "simulator", args, done=(Finished,))


def entry() -> None:
    """Console script `simulator`."""
    raise SystemExit(main())


if __name__ == "__main__":
    entry()
