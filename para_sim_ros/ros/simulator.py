"""Simulator node: steps the stick's dynamics on a steady timer and publishes it (DESIGN §5, §8)."""

from __future__ import annotations

import time
from collections import Counter, deque
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseArray, PoseStamped, TwistStamped
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from rclpy.timer import Timer
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.errors import ConfigError
from para_sim_ros.physics.engine import Engine, Event
from para_sim_ros.physics.parameters import PER_JUMPER_LIMIT, Scenario, scenario_text
from para_sim_ros.physics.systems import aircraft_position, track_axes
from para_sim_ros.ros import messages, params, serialised
from para_sim_ros.ros.spin import counts_line, spin
from para_sim_ros.ros.status import StatusFile
from para_sim_ros.ros.topics import (
    CLOCK,
    CLOCK_QOS,
    DEPLOYMENT,
    DIAGNOSTICS,
    DROP_ZONE_FRAME,
    EVENTS,
    EVENTS_TOPIC,
    LATCHED,
    MARKERS,
    PHASES,
    PHASES_QOS,
    POSES,
    RELEASE_FRAME,
    RELIABLE,
    SCENARIO,
    STICK,
    TF,
    TF_QOS,
    TF_STATIC,
    TF_STATIC_QOS,
    TWISTS,
    stick_qos,
)

try:  # the vendored interface package (interfaces/tf2_msgs), built into the venv by `make`
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage
except ImportError:  # installed without it: everything but TF still runs
    TFMessage = None

#: Wall time the simulator waits, once every system has landed, for its reliable subscribers to
#: acknowledge everything, s (stopped by a signal: ACK_TIMEOUT_STOPPED; a killed subscriber is
#: only dropped by DDS after its lease, and must not hold a Ctrl-C that long).
ACK_TIMEOUT = 30.0
ACK_TIMEOUT_STOPPED = 2.0
#: Reset requests the service holds before answering them (a burst of concurrent ~/reset calls).
RESET_QUEUE = 1000
#: Below this fraction of the requested tick rate the simulator reports itself behind (WARN).
BEHIND = 0.95
#: Timer period standing in for "as fast as possible" (real_time_factor 0), s.
FASTEST_PERIOD = 1e-4
#: Wall time to hold after the subscribers have matched, s: discovery completes on the
#: subscriber's side a moment after the publisher counts it (DESIGN §5: early messages are lost).
MATCH_SETTLE = 0.5


class Finished(Exception):
    """Every system has landed and exit_when_landed is set."""


def per_jumper(setting: int, n_jumpers: int) -> bool:
    """Whether per-jumper topics are published: 1 on, 0 off, -1 on up to PER_JUMPER_LIMIT systems."""
    return setting == 1 or (setting == -1 and n_jumpers <= PER_JUMPER_LIMIT)


class Simulator(Node):
    """Publishes the stick each tick (PoseArray, twists, phases, markers, events, clock), per jumper if small."""

    def __init__(self) -> None:
        super().__init__("simulator")
        self.scenario, self.values = params.load_scenario(self)
        self.status = StatusFile(self)  # declared before the guard, which refuses other names
        self.add_on_set_parameters_callback(params.runtime_guard(self.values, self._accepted, self._same_stick))
        self.published: Counter[str] = Counter()
        stick = build_stick(self.scenario)
        self.ids = [s.id for s in stick]
        self.stick_phases = messages.StickPhases(self.ids)
        self.planes = messages.aircraft_frames(stick)
        qos = stick_qos(len(self.ids))
        self.per_jumper = per_jumper(self.values["per_jumper_topics"], len(self.ids))
        ids = self.ids if self.per_jumper else []
        self.pose_pubs = [self.create_publisher(PoseStamped, f"airdrop/{i}/pose", qos) for i in ids]
        self.twist_pubs = [self.create_publisher(TwistStamped, f"airdrop/{i}/twist", qos) for i in ids]
        self.phase_pubs = [self.create_publisher(String, f"airdrop/{i}/phase", PHASES_QOS) for i in ids]
        self.poses_pub = self.create_publisher(PoseArray, POSES, STICK)
        self.twists_pub = self.create_publisher(MultiDOFJointTrajectory, TWISTS, STICK)
        self.deployment_pub = self.create_publisher(JointState, DEPLOYMENT, STICK)
        self.phases_pub = self.create_publisher(DiagnosticArray, PHASES, PHASES_QOS)
        self.markers_pub = self.create_publisher(MarkerArray, MARKERS, RELIABLE)
        self.clock_pub = self.create_publisher(ClockMsg, CLOCK, CLOCK_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, RELIABLE)
        # The scenario (the monitor configures itself from it; recordings carry it), and each
        # tick the phase events since the last tick at their exact sim times (an empty array
        # says "none up to this tick").
        self.scenario_pub = self.create_publisher(String, SCENARIO, LATCHED)
        self.events_pub = self.create_publisher(DiagnosticArray, EVENTS_TOPIC, EVENTS)
        # TF: map → drop zone and release point (static), map → aircraft and each jumper (tf_rate_hz).
        self.tf_pubs: list[Publisher] = []
        if TFMessage is not None:
            self.tf_pub = self.create_publisher(TFMessage, TF, TF_QOS)
            self.tf_static_pub = self.create_publisher(TFMessage, TF_STATIC, TF_STATIC_QOS)
            self.tf_pubs = [self.tf_pub, self.tf_static_pub]
            self.tf_cdr = serialised.TransformsCdr(messages.FRAME, [*(p[0] for p in self.planes), *self.ids])
        else:
            self.get_logger().warning("tf2_msgs is not installed (a pip-only install): no /tf, /tf_static; "
                                      "`make venv .venv/.tf2_msgs` builds it into the venv")
        self.all_pubs = [self.poses_pub, self.twists_pub, self.deployment_pub, self.phases_pub, self.markers_pub,
                         self.events_pub, self.scenario_pub, self.diag_pub, self.clock_pub, *self.tf_pubs,
                         *self.pose_pubs, *self.twist_pubs, *self.phase_pubs]
        # Deep enough that a burst of reset requests is answered, every one (depth 10 dropped 39 of 50).
        self.create_service(Trigger, "~/reset", self._reset, qos_profile=QoSProfile(depth=RESET_QUEUE))
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.timer: Timer | None = None
        self.diag_timer: Timer | None = None
        self.finished = False  # every system landed and exit_when_landed: the run's natural end
        self._start_timer()
        self.waiting_since = time.monotonic()
        self.matched_at: float | None = None
        self.running = self.values["wait_for_subscribers"] == 0
        self.tick_walls: deque[float] = deque(maxlen=1000)  # wall times of the latest ticks (achieved rate)
        self.started_wall: float | None = None  # wall time of the drop's first tick
        self._begin_drop(self.scenario)
        self.get_logger().info(
            f"{len(self.ids)} systems, {self.values['publish_rate_hz']:g} Hz, real-time factor "
            f"{self.values['real_time_factor']:g}, per-jumper topics {'on' if self.per_jumper else 'off'}; "
            f"waiting for {self.values['wait_for_subscribers']} subscriber(s)")
        self.status.write("running" if self.running else "waiting", systems=len(self.ids))

    # -- set-up --------------------------------------------------------------------------
    @staticmethod
    def _new_engine(scenario: Scenario) -> Engine:
        """A fresh engine with every system aboard at t = 0."""
        return Engine(build_stick(scenario), dt=scenario.dt, dt_descent=scenario.dt_descent, wind=scenario.wind)

    def _start_timer(self) -> None:
        """(Re)create the steady-clock timers: ticks at publish_rate_hz (or flat out for rtf 0), diagnostics."""
        for timer in (self.timer, self.diag_timer):
            if timer is not None:
                self.destroy_timer(timer)
        rtf = self.values["real_time_factor"]
        period = FASTEST_PERIOD if rtf == 0 else 1.0 / self.values["publish_rate_hz"]
        self.timer = self.create_timer(period, self._tick, clock=self.steady)
        self.diag_timer = self.create_timer(1.0 / self.values["simulator.diagnostics_rate_hz"], self._health,
                                            clock=self.steady)

    def _accepted(self, values: dict[str, Any]) -> None:
        """A validated runtime change: rates apply from this tick on (sim time continues), physics at ~/reset."""
        self.base_t, self.base_k = self.engine.t, self.k
        if self.started_wall is not None:
            self.started_wall = time.monotonic()
            self.tick_walls.clear()
        self._start_timer()
        self.get_logger().info("parameters accepted; physics changes apply at the next ~/reset")

    def _same_stick(self, scenario: Scenario) -> None:
        """A runtime change may not change the systems' ids (they, their topics and tf frames are made at start-up)."""
        if scenario.systems != len(self.ids):
            raise ConfigError("stick.masses", f"the stick's {len(self.ids)} systems are fixed at start-up (their ids "
                              f"and topics are made then), got {scenario.systems}: restart the node for another")
        if [s.id for s in build_stick(scenario)] != self.ids:  # an id names its aircraft: the frames follow
            raise ConfigError("formation", "the systems' ids and aircraft are fixed at start-up (their topics and tf "
                              "frames are made then): restart the node for another formation")

    def _begin_drop(self, scenario: Scenario) -> None:
        """Everyone aboard at t = 0; announce the scenario and the phases (latched)."""
        self.scenario, self.engine = scenario, self._new_engine(scenario)
        self.planes = messages.aircraft_frames(self.engine.systems)  # a runtime aircraft.release moves them
        self.k: int = 0  # ticks since the drop began
        self.base_k = 0
        self.base_t = 0.0  # sim time at tick base_k: ticks after it are base_t + (k - base_k) · step
        self.fresh = True  # the t = 0 state has not been published yet
        self.last_phase: list[str | None] = [None] * len(self.ids)
        self.event_cursor = 0
        self.started_wall = None
        self.tick_walls.clear()
        self._publish_scenario()
        self._publish_static_frames()
        self._publish_phases(tick=False)

    def _reset(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Restart the drop from t = 0 with the current parameters (validated when they were set)."""
        self._begin_drop(Scenario.from_values(self.values))  # its size cannot have changed (_same_stick)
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
        have = min(pub.get_subscription_count() for pub in [self.poses_pub, self.events_pub])
        every = not self.values["wait_for_every_topic"] or all(p.get_subscription_count() > 0 for p in self.all_pubs)
        now = time.monotonic()
        if have >= want and every:
            self.matched_at = self.matched_at or now
            self.running = now - self.matched_at >= MATCH_SETTLE
            if self.running:
                self.get_logger().info(f"drop started: {have} subscriber(s) matched on the stick's topics")
        elif now - self.waiting_since > self.values["wait_timeout"]:
            self.get_logger().warning(f"starting with {have} of {want} subscribers after the wait timeout"
                                      + ("" if every else " (and a topic without any)"))
            self.running = True
        else:
            self.matched_at = None
        if self.running:  # it started at this call (a running drop returned above)
            self.status.write("running")
        return self.running

    def _tick(self) -> None:
        """Advance sim time by one tick and publish the state."""
        if not self._ready():
            return
        if self.engine.done:
            if self.values["exit_when_landed"]:
                self.finished = True
                raise Finished
            return
        if self.fresh:
            self.fresh = False
        else:
            self.k += 1
            self.engine.advance_to(self.base_t + (self.k - self.base_k) * self._sim_step())
        self._publish()
        now = time.monotonic()
        self.started_wall = self.started_wall or now
        self.tick_walls.append(now)
        if self.engine.done:
            self.get_logger().info(f"all {len(self.ids)} systems landed at t = {self.engine.t:.2f} s")

    def rate_and_lag(self, now: float | None = None) -> tuple[float, float]:
        """Achieved tick rate over the latest ticks (Hz) and how far sim time trails the wall clock × rtf at now (s)."""
        walls = self.tick_walls
        rate = (len(walls) - 1) / (walls[-1] - walls[0]) if len(walls) > 1 and walls[-1] > walls[0] else float("nan")
        rtf = self.values["real_time_factor"]
        if self.started_wall is None or rtf == 0:
            return rate, 0.0
        now = time.monotonic() if now is None else now
        return rate, max(0.0, (now - self.started_wall) - (self.k - self.base_k) * self._sim_step() / rtf)

    def _health(self) -> None:
        """The simulator's own status on diagnostics: WARN (and a log line) when it falls behind its rate."""
        if self.started_wall is None or self.engine.done:
            return
        rate, lag = self.rate_and_lag()
        want = self.values["publish_rate_hz"]
        settled = len(self.tick_walls) > want  # a rate over a second of ticks, not the first few
        behind = self.values["real_time_factor"] > 0 and ((settled and rate < BEHIND * want) or lag > 1.0)
        msg = (f"behind: {rate:.1f} of {want:g} Hz, sim time {lag:.2f} s (wall) behind" if behind
               else f"{rate:.1f} Hz, on time")
        if behind:
            self.get_logger().warning(msg, throttle_duration_sec=5.0)
        st = messages.status(DiagnosticStatus.WARN if behind else DiagnosticStatus.OK, "airdrop/simulator", msg,
                             requested_hz=float(want), achieved_hz=float(rate), lag_s=float(lag),
                             sim_time=float(self.engine.t), ticks=self.k + 1, systems=len(self.ids))
        self._send(self.diag_pub, DiagnosticArray(header=messages.header(self.engine.t), status=[st]))

    def _publish_scenario(self) -> None:
        """The validated parameters as a ROS parameter YAML, latched (recordings carry their scenario)."""
        # the flown scenario's values of this node's parameters: a profile's constants written out
        flown = {name: self.scenario.values[name] for name in self.values}
        self._send(self.scenario_pub, String(data=scenario_text(flown)))

    def _publish_static_frames(self) -> None:
        """tf_static (latched): the drop-zone target (the map's origin) and the release point on the ground."""
        if not self.tf_pubs:
            return
        sc = self.scenario
        frames = []
        for child, (x, y) in ((DROP_ZONE_FRAME, (0.0, 0.0)), (RELEASE_FRAME, sc.release)):
            tf = TransformStamped(header=messages.header(0.0), child_frame_id=child)
            tf.transform.translation.x, tf.transform.translation.y = float(x), float(y)
            tf.transform.rotation.w = 1.0
            frames.append(tf)
        self._send(self.tf_static_pub, TFMessage(transforms=frames))

    def _tf_due(self) -> bool:
        """Whether this tick publishes tf: every publish_rate_hz / tf_rate_hz ticks, and the last one."""
        every = max(1, round(self.values["publish_rate_hz"] / self.values["tf_rate_hz"]))
        return self.k % every == 0 or self.engine.done

    def _publish_phases(self, *, tick: bool = True) -> None:
        """Publish the changed phases (stick and per jumper) and, on a tick, the tick's phase events (always)."""
        new = self.engine.events[self.event_cursor:]
        for ev in new:
            self._send_phase(ev.jumper, ev.phase.label)
        if tick:
            self._publish_events(new)
        self.event_cursor = len(self.engine.events)
        labels = self.engine.phase_labels()
        changed = False
        for k, label in enumerate(labels):
            changed |= self._send_phase(k, label)
        if changed or new:
            self._send(self.phases_pub, self.stick_phases.message(self.engine.t, labels))

    def _publish_events(self, new: list[Event]) -> None:
        """The phase events since the last tick, stamped with this tick (empty: none)."""
        self._send(self.events_pub, messages.phase_events(self.engine.t, self.ids, new))

    def _send_phase(self, k: int, label: str) -> bool:
        """One jumper's phase if it changed (transient local: late joiners get the last); whether it changed."""
        if label == self.last_phase[k]:
            return False
        self.last_phase[k] = label
        if self.per_jumper:
            self._send(self.phase_pubs[k], String(data=label))
        return True

    def _send(self, publisher: Publisher, msg: object) -> None:
        """Publish and count (the counts are what a recording is checked against)."""
        publisher.publish(msg)
        self.published[publisher.topic_name] += 1

    def _publish(self) -> None:
        """Publish the tick at the engine's time: phases first, then the stick, per-jumper topics, clock."""
        e, t = self.engine, self.engine.t
        pos, vel, direction, yaw = e.position(), e.velocity(), e.path_direction(), e.track_yaw()
        self._publish_phases()  # before the poses, so a monitor sees each pose with its phase
        self._send(self.poses_pub, serialised.pose_array_cdr(t, pos, direction, yaw))
        self._send(self.twists_pub, serialised.twists_cdr(t, self.ids, vel))
        parts = e.parts()
        self._send(self.deployment_pub, serialised.deployment_cdr(t, self.ids, parts.segment, parts.radius))
        self._send(self.markers_pub, serialised.stick_markers_cdr(t, pos, e.canopy_position(), e.canopy_diameter()))
        if self.tf_pubs and self._tf_due():
            sc = self.scenario
            planes = np.column_stack([aircraft_position(t=t, speed=v, heading_deg=sc.heading, release=release,
                                                        altitude=altitude) for _, release, altitude, v in self.planes])
            along = track_axes(sc.heading)[0]  # the aircraft points along its track, level
            k = len(self.planes)
            rotation = messages.path_quaternions(
                np.column_stack([np.tile([[along[0]], [along[1]], [0.0]], k), direction]),
                np.concatenate([np.repeat(yaw[:1], k), yaw]))
            self._send(self.tf_pub, self.tf_cdr.message(t, np.column_stack([planes, pos]), rotation))
        for k in range(len(self.pose_pubs)):
            self._send(self.pose_pubs[k], messages.pose_stamped(t, pos[:, k], direction[:, k], yaw[k]))
            self._send(self.twist_pubs[k], messages.twist_stamped(t, vel[:, k]))
        # Every tick at any rtf: the stamps are sim time, and a use_sim_time node follows this.
        self._send(self.clock_pub, ClockMsg(clock=messages.stamp(t)))

    def close(self) -> None:
        """Wait for every reliable subscriber to acknowledge (a recording keeps its tail); log the counts."""
        wait = ACK_TIMEOUT if self.finished else ACK_TIMEOUT_STOPPED
        deadline = time.monotonic() + wait
        unacked = []
        for pub in self.all_pubs:
            left = max(0.0, deadline - time.monotonic())
            if not pub.wait_for_all_acked(Duration(seconds=left)):
                unacked.append(pub.topic_name)
        if unacked:
            self.get_logger().warning(f"not acknowledged within {wait:g} s: {' '.join(unacked)}")
        ticks: dict[str, float] = {}
        if self.started_wall is not None and len(self.tick_walls) > 1:
            span = self.tick_walls[-1] - self.started_wall
            rate = (self.k - self.base_k) / span if span > 0 else 0.0
            ticks = {"ticks": self.k + 1, "span_s": span, "rate_hz": rate,
                     "requested_hz": self.values["publish_rate_hz"], "lag_s": self.rate_and_lag(self.tick_walls[-1])[1]}
            self.get_logger().info(f"ticks {self.k + 1} in {span:.2f} s: {rate:.2f} Hz "
                                   f"of {self.values['publish_rate_hz']:g} requested, lag {ticks['lag_s']:.3f} s")
        self.get_logger().info(counts_line("published", self.published))
        self.status.write("finished", published=dict(self.published), landed=self.finished, **ticks)


def main(args: list[str] | None = None) -> int:
    """Run the simulator node until Ctrl-C (exit 0), or until all have landed with exit_when_landed."""
    return spin(Simulator, "simulator", args, done=(Finished,))


def entry() -> None:
    """Console script `simulator`."""
    raise SystemExit(main())


if __name__ == "__main__":
    entry()
