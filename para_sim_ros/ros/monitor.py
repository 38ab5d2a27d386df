"""Monitor node: every pair of the live stick against Eq. 6, tick by tick, as diagnostics (DESIGN §5, §8).

It configures itself from the simulator's latched `airdrop/scenario` (ids, exit order,
parachutes) and declares only its own parameters (monitor.*). A tick is the stick's
`airdrop/poses` PoseArray (every jumper, exit order, one message: a tick is complete or
lost, never half-heard); it is evaluated once the simulator's phase events up to it are in,
with the phases *at that tick*.
"""

from __future__ import annotations

import time
from collections import Counter, deque
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseArray
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from trajectory_msgs.msg import MultiDOFJointTrajectory

from para_sim_ros.analysis.playback import as_event, finite_number, recorded_event
from para_sim_ros.cluster import criteria
from para_sim_ros.cluster.neighbours import evaluate_tick, near_contacts
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.errors import ConfigError
from para_sim_ros.physics.parameters import scenario_from_text
from para_sim_ros.recording import cdr
from para_sim_ros.ros import messages, params, serialised
from para_sim_ros.ros.discovery import subscribe_raw
from para_sim_ros.ros.missed_ticks import MissedTicks
from para_sim_ros.ros.pair_feed import PairFeed
from para_sim_ros.ros.spin import counts_line, spin
from para_sim_ros.ros.status import StatusFile
from para_sim_ros.ros.topics import (
    CLOSEST_BREACH,
    DEPLOYMENT,
    DIAGNOSTICS,
    EVENTS,
    EVENTS_TOPIC,
    LATCHED,
    PHASES,
    POSES,
    RELIABLE,
    SCENARIO,
    TWISTS,
    WARNINGS,
)
from para_sim_ros.ros.tracks import AIRBORNE, PHASE_CODES, StickPhases, Tick, Track

#: The phases past line stretch (lines out: the deployed separation's moments).
STRETCHED = ("inflating", "descending")
#: Phase labels by code.
LABELS = {code: label for label, code in PHASE_CODES.items()}
#: Pose arrays the monitor's subscription keeps while it is busy (reliable keep-last: the
#: simulator's own history is the other half of what a stalled monitor can still get).
POSE_DEPTH = 1000
#: Wall time the monitor waits at exit for its subscribers to acknowledge its last messages, s.
ACK_TIMEOUT = 5.0
#: Evaluation latencies kept for the p50/p95 on diagnostics (the latest ones), ticks.
LATENCY_WINDOW = 10_000


def _phase_event(kv: dict[str, str]) -> tuple[float, str, float | None]:
    """(time s, phase, speed m/s or None) of an airdrop/events status; ValueError naming what is wrong."""
    t = finite_number(kv["time_s"], "time_s")  # as analysis.playback reads a recorded event
    speed = finite_number(kv["speed"], "speed") if "speed" in kv else None
    if kv["phase"] not in PHASE_CODES:
        raise ValueError(f"an event of {kv['jumper']!r:.20} with phase {kv['phase']!r:.20}")
    return t, kv["phase"], speed


def restarted(stamp: float, newest: float) -> bool:
    """Whether a stream's message at `stamp` begins a new drop after one whose newest stamp was `newest`.

    Time going back is one; a t = 0 message after any tick is another: every drop begins with a
    t = 0 tick, and after resets in a burst (a drop reset before its second tick) the stamps
    read 0, 0, 0 without going back, so the drops ran together and their ticks were neither
    evaluated nor counted missed (issue 22 item 7).
    """
    return stamp < newest - 1e-9 or (abs(stamp) <= 1e-9 and newest >= -1e-9)


class Monitor(Node):
    """Evaluates all pairs of airborne jumpers at every tick the simulator announced."""

    def __init__(self) -> None:
        super().__init__("monitor")
        self.values = params.load_own(self, "monitor")
        self.status = StatusFile(self)  # declared before the guard, which refuses other names
        self.warnings_cdr = serialised.StatusesCdr()
        self.add_on_set_parameters_callback(params.runtime_guard(self.values, self._accepted))
        self.scenario_text: str | None = None
        self.ids: list[str] = []
        self.index: dict[str, int] = {}  # id -> exit-order index
        self.tracks: dict[str, Track] = {}
        self.board = StickPhases(0)  # the stick's phases tick by tick (ros/tracks.py)
        self.events: dict[str, list[tuple[float, str, float | None]]] = {}  # heard before the scenario, too
        self.recorded: list[Any] = []  # this drop's events as analysis.playback reads them (for the pair feed)
        self.feed: PairFeed | None = None  # the adjacent pairs judged by the ledger (ros/pair_feed.py)
        self.carried: list[serialised.Status] = []  # its statuses, to go out with the next tick's warnings
        self.twists_cdr, self.deployment_cdr = cdr.JointVelocities(), cdr.JointPositions()
        self.pending: deque[Tick] = deque()
        self.events_through = -np.inf  # the simulator has told us every phase event up to this stamp
        self.last_pose = -np.inf
        # A drop starts again at t = 0 (~/reset): each stream counts its own restarts, so a tick is
        # evaluated only with the events of its own drop, whichever topic shows the restart first.
        self.pose_drop = self.event_drop = 0
        self.last_sent = float("nan")  # send time (wall s) of the newest tick evaluated
        self.coverage = MissedTicks()  # the ticks the simulator announced (events), and those never evaluated
        self.latencies: deque[float] = deque(maxlen=LATENCY_WINDOW)  # send → evaluated, s
        self.warn_latencies: deque[float] = deque(maxlen=LATENCY_WINDOW)  # send → warning published, s
        self.create_subscription(String, SCENARIO, self._scenario, LATCHED)
        self.create_subscription(DiagnosticArray, EVENTS_TOPIC, self._events, EVENTS)
        self.create_subscription(DiagnosticArray, PHASES, self._joined, LATCHED)
        self.joined: tuple[float, dict[str, str]] | None = None  # the phases this monitor joined the drop with
        subscribe_raw(self, PoseArray, POSES, self._poses,
                      QoSProfile(depth=POSE_DEPTH, reliability=ReliabilityPolicy.RELIABLE))
        subscribe_raw(self, MultiDOFJointTrajectory, TWISTS, self._twists,
                      QoSProfile(depth=POSE_DEPTH, reliability=ReliabilityPolicy.RELIABLE))
        subscribe_raw(self, JointState, DEPLOYMENT, self._deployment,
                      QoSProfile(depth=POSE_DEPTH, reliability=ReliabilityPolicy.RELIABLE))
        self.warn_pub = self.create_publisher(DiagnosticArray, WARNINGS, RELIABLE)
        self.closest_pub = self.create_publisher(Float64MultiArray, CLOSEST_BREACH, RELIABLE)
        self.diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, RELIABLE)
        self.breaching: dict[tuple[str, str], float] = {}
        self.last_positions: dict[str, np.ndarray] = {}
        self.evaluated = -np.inf
        self.published: Counter[str] = Counter()
        self.stats = {"evaluations": 0, "pairs_checked": 0, "warnings": 0, "cleared": 0, "missed_ticks": 0,
                      "late_ticks": 0, "clearance_warnings": 0, "deployed_warnings": 0, "critical_unsafe": 0,
                      "critical_safe": 0, "critical_unjudged": 0, "rejected_messages": 0}
        self.scenario_error = ""
        self.mismatch = ""  # why the newest tick could not be evaluated (its poses are not the scenario's stick)
        self.health_timer = self.create_timer(1.0 / self.values["monitor.diagnostics_rate_hz"], self._health)
        self.get_logger().info(f"waiting for the stick on {self.resolve_topic_name(SCENARIO)}")

    def _accepted(self, values: dict[str, Any]) -> None:
        """A validated runtime change: thresholds apply from the next tick, the health rate now."""
        self.destroy_timer(self.health_timer)
        self.health_timer = self.create_timer(1.0 / values["monitor.diagnostics_rate_hz"], self._health)

    # -- what the simulator says ----------------------------------------------------------
    def _scenario(self, msg: String) -> None:
        """Configure the stick (ids in exit order, parachutes, Eq. 6 matrix) from the latched scenario."""
        if msg.data == self.scenario_text:
            return
        try:
            scenario = scenario_from_text(msg.data, field=self.resolve_topic_name(SCENARIO))
        except ConfigError as exc:
            # Never check against the previous stick: from now on nothing is evaluated (ERROR on
            # diagnostics, every tick counted as missed) until a scenario that validates arrives.
            self.scenario_text, self.scenario_error = msg.data, str(exc)
            self.ids, self.index, self.tracks, self.breaching, self.feed = [], {}, {}, {}, None
            self.pending.clear()
            self.get_logger().error(f"the scenario does not validate, nothing is evaluated until one does: {exc}")
            return
        stick = build_stick(scenario)
        changed = self.scenario_text is not None
        self.scenario_text, self.scenario_error = msg.data, ""
        self.ids = [s.id for s in stick]
        self.index = index = {j: k for k, j in enumerate(self.ids)}
        self.tracks = {s.id: Track(parachute=s.parachute) for s in stick}
        self.board = StickPhases(len(self.ids))
        self.feed = PairFeed(stick)
        self.feed.add_events([as_event(r, index[r.jumper]) for r in self.recorded if r.jumper in index])
        for jid, evs in self.events.items():
            for ev in evs:
                if jid in self.tracks:
                    self.tracks[jid].add(*ev)
                    self.board.add(index[jid], ev[0], ev[1])
        self._seed_joined()
        self.breaching = {}
        self.get_logger().info(f"{'new scenario' if changed else 'scenario'}: monitoring {len(self.ids)} systems "
                               f"at {scenario.speed:g} m/s, {len(self.events)} with phase events so far")
        self._flush()  # ticks that waited for the stick

    def _events(self, msg: DiagnosticArray) -> None:
        """Phase events at their exact sim time; the stamp says all events up to it are in, and is a tick."""
        stamp = messages.seconds(msg.header.stamp)
        if restarted(stamp, self.events_through):  # the simulator began a new drop
            self._new_drop()
        if stamp > self.events_through + 1e-9:
            self.coverage.announce(stamp)
        self.events_through = max(self.events_through, stamp)
        index = self.index
        for st in msg.status:
            kv = {v.key: v.value for v in st.values}
            if "jumper" not in kv or "time_s" not in kv or "phase" not in kv:
                continue
            try:
                ev = _phase_event(kv)
            except ValueError as exc:
                self._reject(EVENTS_TOPIC, exc)
                continue
            self.events.setdefault(kv["jumper"], []).append(ev)
            if kv["jumper"] in self.tracks:
                self.tracks[kv["jumper"]].add(*ev)
                self.board.add(index[kv["jumper"]], ev[0], ev[1])
            try:
                rec = recorded_event(kv)  # the jumper's state too, checked as `analyze` reads the recording
            except ValueError:
                continue  # a phase alone (not the simulator's whole event): the tracks have it, the ledger not
            self.recorded.append(rec)
            if self.feed is not None and rec.jumper in index:
                self.feed.add_events([as_event(rec, index[rec.jumper])])
        self._flush()  # ticks that waited for these events

    def _reject(self, topic: str, exc: Exception) -> None:
        """A message (or a status of one) the monitor cannot use: counted and logged, never its death."""
        self.stats["rejected_messages"] += 1
        self.get_logger().error(f"{self.resolve_topic_name(topic)}: a message it cannot use ({exc})",
                                throttle_duration_sec=5.0)

    def _read(self, topic: str, decode: Any, data: bytes) -> tuple[float, list[str], np.ndarray] | None:
        """A stick message's stamp, names and numbers, read by numpy from its CDR; None (rejected) if it cannot be."""
        try:
            read: tuple[float, list[str], np.ndarray] = decode(data)
        except ValueError as exc:
            self._reject(topic, exc)
            return None
        return read

    def _twists(self, data: bytes, _info: dict[str, Any]) -> None:
        """A tick's velocities (airdrop/twists), for the pair feed: fed with the next tick evaluated."""
        read = self._read(TWISTS, self.twists_cdr, data)
        if read is not None and self.feed is not None:
            self.feed.add_twists(read[0], np.ascontiguousarray(read[2][:, :3]))

    def _deployment(self, data: bytes, _info: dict[str, Any]) -> None:
        """A tick's trailing lengths and canopy radii (airdrop/deployment), for the pair feed."""
        read = self._read(DEPLOYMENT, self.deployment_cdr, data)
        n = len(self.ids)
        if read is not None and self.feed is not None and read[2].size == 2 * n and np.all(np.isfinite(read[2])):
            self.feed.add_deployment(read[0], read[2][:n], read[2][n:])

    def _joined(self, msg: DiagnosticArray) -> None:
        """The stick's phases latched when this monitor joined: the newest heard before its first evaluation.

        The topic keeps its last messages for a late reader (topics.PHASES_QOS), so a monitor
        joining mid-drop may hear several, oldest first; it keeps the newest. Once it evaluates,
        the events say every change and later phases are not read.
        """
        if not msg.status or self.stats["evaluations"]:
            return
        stamp = messages.seconds(msg.header.stamp)
        if self.joined is None or stamp > self.joined[0]:
            self.joined = (stamp, {v.key: v.value for v in msg.status[0].values})
            self._seed_joined()

    def _seed_joined(self) -> None:
        """Give each track the phase it had when the monitor joined (used only where it has no events)."""
        if self.joined is not None:
            stamp, phases = self.joined
            for jid, tr in self.tracks.items():
                tr.joined = (stamp, phases[jid]) if phases.get(jid) in PHASE_CODES else None
            self.board.join(stamp, [phases.get(j) if phases.get(j) in PHASE_CODES else None for j in self.ids])

    def _new_drop(self) -> None:
        """The events went back in time (~/reset): forget the previous drop; its unevaluated ticks stay missed."""
        self._account(None)
        self._send_carried()  # the previous drop's, under its own newest tick
        self.get_logger().info("sim time went backwards: a new drop")
        self.event_drop += 1
        self.events_through, self.evaluated = -np.inf, -np.inf
        self.breaching = {}
        self.events = {}
        self.recorded = []
        if self.feed is not None:
            self.feed = PairFeed(self.feed.systems)
        self.joined = None  # a new drop starts with everyone aboard and its events all heard
        for jid, tr in self.tracks.items():
            self.tracks[jid] = Track(parachute=tr.parachute)
        self.board = StickPhases(len(self.ids))

    def _poses(self, data: bytes, info: dict[str, Any]) -> None:
        """Queue a tick (the whole stick's poses, CDR read by numpy); evaluate what is ready."""
        try:
            t, rows = cdr.pose_array(data)
            position, orientation = rows[:, :3], rows[:, 3:]
        except ValueError as exc:
            self._reject(POSES, exc)
            return
        if restarted(t, self.last_pose):  # the pose stream began a new drop: what is queued is the old drop's
            self.pose_drop += 1
            self.pending = deque(tk for tk in self.pending if tk.drop == self.pose_drop)
        self.last_pose = t
        if self.scenario_error:  # no valid stick to check it against: the tick is counted missed
            return
        sent = info.get("source_timestamp")
        self.pending.append(Tick(t, position, messages.directions_of(orientation),
                                 sent * 1e-9 if sent else time.time(), self.pose_drop))
        self._flush()

    # -- evaluation -----------------------------------------------------------------------
    def _flush(self) -> None:
        """Evaluate queued ticks in order once their drop's phase events up to them are in (and the stick is known)."""
        while self.pending and self.ids:
            tick = self.pending[0]
            if tick.drop < self.event_drop or (tick.drop == self.event_drop and tick.t <= self.evaluated):
                self.pending.popleft()  # an earlier drop's (counted as missed), or already evaluated
                continue
            if tick.drop > self.event_drop or self.events_through < tick.t - 1e-9:
                return  # its events are not in yet
            self.pending.popleft()
            if len(tick.position) != len(self.ids):  # not this scenario's stick: cannot be evaluated
                self.mismatch = (f"the poses list {len(tick.position)} systems, the scenario {len(self.ids)}: "
                                 "ticks cannot be evaluated")
                self.get_logger().error(self.mismatch, throttle_duration_sec=5.0)
                self._account(tick.t)  # the ticks before it were not evaluated either
                continue
            self.mismatch = ""
            self._evaluate(tick)

    def _account(self, t: float | None) -> int:
        """Announced ticks before t (all, if None) that were not evaluated are missed: never an all-clear; how many."""
        missed = self.coverage.account(t)
        self.stats["missed_ticks"] += missed
        return missed

    def _evaluate(self, tick: Tick) -> None:
        """All pairs of airborne jumpers at the tick: WARN each breach, OK each cleared one."""
        t = tick.t
        after_gap = self._account(t) > 0
        if time.time() - tick.sent > self.values["monitor.stale_after_s"]:
            self.stats["late_ticks"] += 1  # evaluated more than stale_after_s (wall) after it was sent
        self.evaluated, self.last_sent = t, tick.sent
        codes = self.board.at(t)  # every jumper's phase at the tick, from the events up to it
        air = np.flatnonzero((codes > PHASE_CODES["aboard"]) & (codes < PHASE_CODES["landed"]))
        statuses = []
        now: dict[tuple[str, str], float] = {}
        if air.size >= 2:
            pos, directions = tick.position[air], tick.direction[air]
            ids = [self.ids[k] for k in air]
            for j, p in zip(ids, pos, strict=True):
                self.last_positions[j] = p
            ph = [LABELS[int(c)] for c in codes[air]]
            tracks = [self.tracks[j] for j in ids]
            verdict = evaluate_tick(position=pos, direction=directions, parachutes=[tr.parachute for tr in tracks],
                                    phase=codes[air], t=t,
                                    stretch={k: tr.stretch for k, tr in enumerate(tracks) if tr.stretch is not None})
            self.stats["pairs_checked"] += air.size * (air.size - 1) // 2
            for i, j, d, thr, c in zip(verdict.i.tolist(), verdict.j.tolist(), verdict.distance.tolist(),
                                       verdict.threshold.tolist(), verdict.clearance.tolist(), strict=True):
                key = (ids[i], ids[j])
                now[key] = d
                # lines out: both past line stretch (the deployed separation); before it the raw one only
                deployed = ph[i] in STRETCHED and ph[j] in STRETCHED
                self.stats["deployed_warnings"] += deployed
                when = "lines out" if deployed else "before line stretch"
                statuses.append(serialised.pair_status(
                    DiagnosticStatus.WARN, "pair", key,
                    f"{d:.2f} m apart, below the Eq. 6 distance {thr:.2f} m ({when})",
                    separation_m=d, threshold_m=thr, clearance_m=c, leader_phase=ph[i], follower_phase=ph[j], stamp=t,
                    criterion=criteria.DEPLOYED_SEPARATION if deployed else criteria.ANY_MOMENT))
        for key in sorted(set(self.breaching) - set(now)):
            a, b = self.last_positions.get(key[0]), self.last_positions.get(key[1])
            sep = float(np.linalg.norm(a - b)) if a is not None and b is not None else float("nan")
            statuses.append(serialised.pair_status(
                DiagnosticStatus.OK, "pair", key, f"clear ({sep:.2f} m)", separation_m=sep, threshold_m=float("nan"),
                leader_phase=self.tracks[key[0]].phase_at(t), follower_phase=self.tracks[key[1]].phase_at(t), stamp=t))
            self.stats["cleared"] += 1
        self.stats["evaluations"] += 1
        self.stats["warnings"] += len(now)
        self.breaching = now
        if self.feed is not None:  # the ledger's judgements of the ticks now whole go out with this one's
            self.feed.add_tick(t, tick.position, tick.direction, codes, after_gap=after_gap)
            self._feed()
        statuses, self.carried = self.carried + statuses, []
        if statuses:  # written as CDR directly (serialised.StatusesCdr: rclpy's way cost ~20 ms at 400 pairs)
            self.warn_pub.publish(self.warnings_cdr.message(t, statuses))
            self.published[self.warn_pub.topic_name] += 1
        self._publish_closest(verdict if now else None)
        latency = max(0.0, time.time() - tick.sent)
        self.latencies.append(latency)
        if now:
            self.warn_latencies.append(latency)

    def _feed(self) -> None:
        """Hand whole ticks to the pair ledger; each pair's critical distance, and the parts in near contact, to send.

        The paper's criterion live (`airdrop/critical/<leader>-<follower>`, once per pair, at the
        follower's line stretch): ERROR if the critical distance is below Eq. 6, OK if not. Near
        contact (`airdrop/clearance/<leader>-<follower>`, WARN) from the parts as the simulator had
        them (airdrop/deployment), at each fed tick. They go out with the next evaluated tick's
        warnings (one message a tick: a second publish a tick was a seventh of the monitor's time
        at 1,000 jumpers, 50 Hz), or from the health timer if no tick comes.
        """
        assert self.feed is not None
        feed = self.feed
        judged, fed = feed.feed()
        limit = float(self.values["monitor.clearance_threshold"])
        for t, sample in fed:
            statuses = []
            if limit >= 0.0:
                air = np.flatnonzero((sample.phase > PHASE_CODES["aboard"]) & (sample.phase < PHASE_CODES["landed"]))
                if air.size >= 2:
                    pt = sample.parts
                    assert pt is not None
                    ni, nj, nc = near_contacts(position=pt.position[air], direction=pt.direction[air],
                                               segment=pt.segment[air], disc_at=pt.disc_at[air],
                                               radius=pt.radius[air], limit=limit)
                    for i, j, c in sorted(zip(air[ni].tolist(), air[nj].tolist(), nc.tolist(), strict=True)):
                        self.stats["clearance_warnings"] += 1
                        statuses.append(serialised.pair_status(
                            DiagnosticStatus.WARN, "clearance", (self.ids[i], self.ids[j]),
                            f"parts {c:.2f} m apart, at or below the clearance threshold {limit:g} m", clearance_m=c,
                            clearance_threshold_m=limit, leader_phase=LABELS[int(sample.phase[i])],
                            follower_phase=LABELS[int(sample.phase[j])], stamp=t,
                            criterion=criteria.NEAR_CONTACT))
            now, judged = [c for c in judged if feed.tracker.ledger.t2[c] <= t], [
                c for c in judged if feed.tracker.ledger.t2[c] > t]
            for c in now:  # at the sample that holds the pair's critical instant
                row = feed.critical(c)
                if row["unjudged"]:  # said on the topic too: a listener learns the pair is not judged
                    self.stats["critical_unjudged"] += 1
                    statuses.append(serialised.pair_status(
                        DiagnosticStatus.STALE, "critical", (row["leader"], row["follower"]),
                        f"critical distance NOT JUDGED: ticks around the follower's line stretch (t2 = "
                        f"{row['critical_time']:.3f} s) were missed", critical_time_s=row["critical_time"],
                        threshold_m=row["safety_distance"], stamp=t, criterion=criteria.CRITICAL_DISTANCE))
                    continue
                self.stats["critical_unsafe" if row["unsafe"] else "critical_safe"] += 1
                cmp = "below" if row["unsafe"] else "not below"
                statuses.append(serialised.pair_status(
                    DiagnosticStatus.ERROR if row["unsafe"] else DiagnosticStatus.OK, "critical",
                    (row["leader"], row["follower"]),
                    f"critical distance {row['critical_distance']:.2f} m at the follower's line stretch "
                    f"(t2 = {row['critical_time']:.3f} s), {cmp} the Eq. 6 distance {row['safety_distance']:.2f} m",
                    critical_distance_m=row["critical_distance"], threshold_m=row["safety_distance"],
                    critical_time_s=row["critical_time"], critical_clearance_m=row["critical_clearance"], stamp=t,
                    criterion=criteria.CRITICAL_DISTANCE))
            self.carried += statuses  # one message a tick: sent with the next tick's warnings (_evaluate)

    def _send_carried(self) -> None:
        """The ledger's judgements not yet sent (no tick evaluated since), on their own under the newest tick."""
        if self.carried and np.isfinite(self.evaluated):
            self.warn_pub.publish(self.warnings_cdr.message(self.evaluated, self.carried))
            self.published[self.warn_pub.topic_name] += 1
            self.carried = []

    def _publish_closest(self, verdict: Any) -> None:
        """The tick's deepest breach (smallest separation / Eq. 6 distance): a number a plot can draw.

        [separation m, its Eq. 6 distance m, its parts' clearance m, pairs breaching]; NaN and 0
        on a tick without a breach (a plot's gap: nobody inside Eq. 6).
        """
        if verdict is None:
            data = [float("nan"), float("nan"), float("nan"), 0.0]
        else:
            k = int(np.argmin(verdict.distance / verdict.threshold))
            data = [float(verdict.distance[k]), float(verdict.threshold[k]), float(verdict.clearance[k]),
                    float(len(verdict.distance))]
        self.closest_pub.publish(messages.closest_breach(data))
        self.published[self.closest_pub.topic_name] += 1

    # -- reporting ------------------------------------------------------------------------
    def latency_ms(self, which: deque[float] | None = None) -> tuple[float, float]:
        """p50 and p95 of the send → evaluation latency (or of `which`), ms (NaN before any)."""
        data = self.latencies if which is None else which
        if not data:
            return float("nan"), float("nan")
        p50, p95 = np.percentile(np.fromiter(data, float), [50, 95])
        return 1e3 * float(p50), 1e3 * float(p95)

    def _health(self) -> None:
        """Summary status on diagnostics, once a tick has been heard: coverage, backlog, latency."""
        if self.feed is not None:
            self._feed()  # the ticks whole since the last one evaluated (the drop's end)
        self._send_carried()
        if not np.isfinite(self.events_through) and not self.pending:
            return
        t = self.evaluated if np.isfinite(self.evaluated) else 0.0
        active = sum(1 for j in self.ids if self.tracks[j].phase_at(t) in AIRBORNE)
        missed = self.stats["missed_ticks"]
        newest = max(self.events_through, self.last_pose)
        backlog = max(0.0, newest - t) if np.isfinite(newest) else 0.0  # sim s heard but not evaluated yet
        # How far behind the monitor runs: the newest evaluated tick's send-to-evaluation time (wall s).
        # (The executor takes one message per topic a pass, so what DDS still queues is not in `backlog`.)
        lag = self.latencies[-1] if self.latencies else 0.0
        p50, p95 = self.latency_ms()
        w50, w95 = self.latency_ms(self.warn_latencies)
        stale = self.values["monitor.stale_after_s"]
        if missed or not self.ids or self.mismatch:
            level = DiagnosticStatus.ERROR
            spans = self.coverage.spans_text()
            msg = (self.mismatch if self.mismatch
                   else f"{missed} tick(s) NOT evaluated ({spans} s): no all-clear for them" if missed
                   else f"no valid scenario on {self.resolve_topic_name(SCENARIO)}: nothing can be evaluated"
                   + (f" ({self.scenario_error})" if self.scenario_error else ""))
        elif self.breaching or self.stats["late_ticks"] or lag > stale:
            level = DiagnosticStatus.WARN
            msg = (f"{len(self.breaching)} pair(s) below the Eq. 6 distance" if self.breaching
                   else f"{lag:.2f} s (wall) behind the simulator" if lag > stale
                   else f"{self.stats['late_ticks']} tick(s) evaluated late")
        else:
            level, msg = DiagnosticStatus.OK, "no pair below Eq. 6"
        st = messages.status(level, "airdrop/monitor", msg, tracked=len(self.ids), airborne=active,
                             breaching_now=len(self.breaching), last_stamp=t, backlog_s=backlog, lag_s=lag,
                             queued_ticks=len(self.pending), latency_p50_ms=p50, latency_p95_ms=p95,
                             warning_latency_p50_ms=w50, warning_latency_p95_ms=w95,
                             missed_spans=self.coverage.spans_text(), **self.stats)
        self.diag_pub.publish(DiagnosticArray(header=messages.header(t), status=[st]))
        self.published[self.diag_pub.topic_name] += 1

    def close(self) -> None:
        """Account for the ticks never evaluated; log and report (status file) its counts, coverage, latency."""
        self._flush()
        self.pending.clear()
        self._account(None)
        if self.feed is not None:
            self._feed()
        self._send_carried()
        for pub in (self.warn_pub, self.closest_pub, self.diag_pub):  # the last ones reach the recorder before it stops
            pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT))
        p50, p95 = self.latency_ms()
        w50, w95 = self.latency_ms(self.warn_latencies)
        pairs = self.feed.pairs() if self.feed is not None else []
        seen = self.feed is not None and self.feed.fed > 0
        margin = float(self.values["monitor.clearance_threshold"])
        verdict = criteria.verdict(pairs, observed=seen)
        judged = {"verdict": verdict, "criteria": criteria.verdicts(pairs, margin=margin, observed=seen),
                  "pairs": pairs,
                  "fed_ticks": self.feed.fed if self.feed else 0, "unfed_ticks": self.feed.dropped if self.feed else 0}
        self.get_logger().info(criteria.headline(verdict))
        self.get_logger().info(counts_line("published", self.published))
        self.get_logger().info(f"coverage evaluated={self.stats['evaluations']} missed={self.stats['missed_ticks']} "
                               f"late={self.stats['late_ticks']} spans={self.coverage.spans_text() or '-'}")
        self.get_logger().info(f"latency p50={p50:.1f} p95={p95:.1f} warning_p50={w50:.1f} warning_p95={w95:.1f} ms")
        self.status.write("finished", published=dict(self.published),
                          coverage={"evaluated": self.stats["evaluations"], "missed": self.stats["missed_ticks"],
                                    "late": self.stats["late_ticks"],
                                    "spans": self.coverage.spans()},
                          latency_ms={"p50": p50, "p95": p95, "warning_p50": w50, "warning_p95": w95},
                          stats=dict(self.stats), **judged)


def main(args: list[str] | None = None) -> int:
    """Run the monitor until Ctrl-C (exit 0); a bad parameter exits 2 with one log line."""
    return spin(Monitor, "monitor", args)


def entry() -> None:
    """Console script `monitor`."""
    raise SystemExit(main())


if __name__ == "__main__":
    entry()
