"""Monitor node: pairwise separations of the live stick against Eq. 6, as diagnostics (DESIGN §5)."""

from __future__ import annotations

import bisect
import re
import time
from collections import Counter, deque
from dataclasses import dataclass, field

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseArray, PoseStamped
from rclpy.node import Node
from std_msgs.msg import String

from para_sim_ros.cluster import clearance
from para_sim_ros.cluster.clearance import Parts
from para_sim_ros.cluster.pairs import close_pairs, threshold_matrix
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.canopy import opened_by_time_law, trailing_parts
from para_sim_ros.physics.parameters import Parachute
from para_sim_ros.ros import messages, params
from para_sim_ros.ros.simulator import EVENTS, LATCHED, RELIABLE, stick_qos
from para_sim_ros.ros.spin import counts_line, spin

POSE_TOPIC = re.compile(r"^/airdrop/([A-Za-z0-9_]+)/pose$")
AIRBORNE = ("deploying", "inflating", "descending")


@dataclass
class Track:
    """One jumper: exit-order rank, parachute, newest pose stamp (s), phase events (time s, phase)."""

    rank: int
    parachute: Parachute
    stamp: float = -np.inf
    initial: str | None = None  # the first phase message (latched): the phase before any event heard
    latest: str | None = None   # the latest phase message
    events: list[tuple[float, str]] = field(default_factory=list)
    stretch: tuple[float, float] | None = None  # line stretch: (time s, speed m/s), for the canopy's fill
    heard: int = -(10**12)  # the monitor's pose count at this jumper's last pose

    def phase_at(self, t: float, *, evented: bool = True) -> str:
        """The phase at sim time t from the exact phase events (evented: the simulator sends them).

        Without events heard for this jumper up to t it is still in its first announced phase
        (aboard): never its latest phase message, which may be newer than t when the monitor
        lags. Only where no simulator publishes events is the latest message all there is.
        """
        if not evented:
            return self.latest or "aboard"
        k = bisect.bisect_right([e[0] for e in self.events], t + 1e-9)
        return self.events[k - 1][1] if k else self.initial or "aboard"


class Monitor(Node):
    """Evaluates all pairs at every tick once every fresh jumper's pose of that tick has arrived.

    Poses are buffered per stamp, so callbacks served out of order across topics cannot
    make the monitor skip a tick; a tick is evaluated when a later one has begun (its phase
    events are in by then) or, for the last, after a short wait.
    """

    def __init__(self) -> None:
        super().__init__("monitor")
        self.scenario, self.values = params.load_scenario(self)
        self.add_on_set_parameters_callback(params.runtime_guard(self.values, lambda v: None))
        stick = build_stick(self.scenario)
        self.common = self.scenario.parachute
        self.tracks: dict[str, Track] = {}
        self.thresholds = np.zeros((0, 0))  # Eq. 6 for every pair of tracks, by exit rank
        self.pending: dict[float, dict[str, np.ndarray]] = {}
        self.pending_since: dict[float, float] = {}
        self.events_through = -np.inf  # the simulator has told us every phase event up to this stamp
        self.announced: deque[float] = deque()  # ticks the simulator announced (events) not yet accounted for
        self.missed_spans: list[list[float]] = []  # [first, last] sim s of ticks never evaluated
        self.create_subscription(DiagnosticArray, "/airdrop/events", self._events, EVENTS)
        self.poses_seen = 0  # poses received, all jumpers (the clock of staleness)
        self.stale_ticks = 2 * stick_qos(len(self.scenario.masses)).depth  # beyond any DDS skew
        for rank, s in enumerate(stick):
            self._track(s.id, rank, s.parachute)
        # Subscribed so a simulator waiting for its subscribers counts this monitor on every pose topic.
        self.create_subscription(PoseArray, "/airdrop/poses", lambda _m: None, RELIABLE)
        self.warn_pub = self.create_publisher(DiagnosticArray, "/airdrop/interaction_warnings", RELIABLE)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", RELIABLE)
        self.breaching: dict[tuple[str, str], float] = {}
        self.last_positions: dict[str, np.ndarray] = {}
        self.evaluated = -np.inf
        self.published: Counter[str] = Counter()
        self.stats = {"evaluations": 0, "pairs_checked": 0, "warnings": 0, "cleared": 0, "skipped_ticks": 0,
                      "missed_ticks": 0, "late_ticks": 0, "clearance_warnings": 0}
        self.create_timer(0.5, self._discover)
        self.create_timer(0.1, lambda: self._flush(final=True))
        self.create_timer(1.0 / self.values["diagnostics_rate_hz"], self._health)
        self.get_logger().info(f"monitoring {len(self.tracks)} configured systems (and any discovered)")

    def _track(self, jid: str, rank: int, parachute: Parachute) -> None:
        """Start following a jumper's pose and phase topics."""
        self.tracks[jid] = Track(rank=rank, parachute=parachute)
        self.create_subscription(PoseStamped, f"/airdrop/{jid}/pose", lambda m, j=jid: self._pose(j, m),
                                 stick_qos(len(self.scenario.masses)))
        self.create_subscription(String, f"/airdrop/{jid}/phase", lambda m, j=jid: self._phase(j, m), LATCHED)

    def _discover(self) -> None:
        """Follow jumpers that appear on the graph but are not in the configuration."""
        for name, _types in self.get_topic_names_and_types():
            m = POSE_TOPIC.match(name)
            if m and m.group(1) not in self.tracks:
                rank = len(self.tracks)
                self._track(m.group(1), rank, self.common)
                self.get_logger().info(f"discovered {m.group(1)} (exit rank {rank}, common parachute)")

    def _phase(self, jid: str, msg: String) -> None:
        """Keep the latest phase message; the first one (latched) is the phase before any event."""
        tr = self.tracks[jid]
        tr.initial = tr.initial or msg.data
        tr.latest = msg.data

    def _events(self, msg: DiagnosticArray) -> None:
        """Phase events at their exact sim time; the stamp says all events up to it are in, and is a tick."""
        stamp = messages.seconds(msg.header.stamp)
        if stamp < self.events_through - 1e-9:  # time went backwards: the simulator began a new drop
            self._new_drop()
        if stamp > self.events_through + 1e-9:
            self.announced.append(stamp)
        self.events_through = max(self.events_through, stamp)
        for st in msg.status:
            kv = {v.key: v.value for v in st.values}
            tr = self.tracks.get(kv.get("jumper", ""))
            if tr is not None and "time_s" in kv:
                tr.events.append((float(kv["time_s"]), kv["phase"]))
                tr.events.sort()
                if kv["phase"] == "inflating" and "speed" in kv:
                    tr.stretch = (float(kv["time_s"]), float(kv["speed"]))

    def _new_drop(self) -> None:
        """Forget the previous drop (after a ~/reset): its unevaluated ticks stay counted as missed."""
        self._account(None)
        self.get_logger().info("sim time went backwards: a new drop")
        self.events_through, self.evaluated = -np.inf, -np.inf
        self.pending.clear()
        self.pending_since.clear()
        self.breaching = {}
        for tr in self.tracks.values():
            tr.stamp, tr.events = -np.inf, []

    def _pose(self, jid: str, msg: PoseStamped) -> None:
        """Buffer the pose under its stamp, then evaluate every tick that is complete."""
        t = messages.seconds(msg.header.stamp)
        if t < self.tracks[jid].stamp - 1e-9:  # this jumper's time went backwards: a new drop
            self._new_drop()
        if t <= self.evaluated:
            return
        p = msg.pose.position
        self.pending.setdefault(t, {})[jid] = np.array([p.x, p.y, p.z, *messages.direction_of(msg.pose.orientation)])
        self.pending_since.setdefault(t, time.monotonic())
        tr = self.tracks[jid]
        tr.stamp = max(tr.stamp, t)
        self.poses_seen += 1
        tr.heard = self.poses_seen
        self._flush(final=False)

    def _flush(self, *, final: bool, closing: bool = False) -> None:
        """Evaluate complete ticks in order; drop ticks that can no longer complete (closing: wait no more)."""
        if not self.pending:
            return
        newest = max(tr.stamp for tr in self.tracks.values())
        # Counted in poses received, not in time: on a loaded machine (or after the monitor itself
        # stalled) one jumper's topic can be served seconds behind the others, and a time cut-off
        # then dropped its ticks or left it out of a tick's pairs. A jumper counts until the
        # others have sent stale_ticks ticks' worth of poses past its last one; a tick is given
        # up only when a missing jumper has moved past it (reliable, in order: it is lost).
        now = time.monotonic()
        limit = self.stale_ticks * max(1, len(self.tracks) - 1)
        fresh = [jid for jid, tr in self.tracks.items() if self.poses_seen - tr.heard <= limit]
        for t in sorted(self.pending):
            have = self.pending[t]
            missing = [jid for jid in fresh if jid not in have]
            complete = not missing and self._events_in(t)
            waited = closing or now - self.pending_since[t] > 0.2
            if complete and (t < newest or (final and waited)):
                self._evaluate(t, {jid: have[jid] for jid in fresh})
            elif missing and (closing or any(self.tracks[j].stamp > t + 1e-9 for j in missing)):
                self.stats["skipped_ticks"] += 1
            else:
                break  # later ticks wait for this one
            del self.pending[t], self.pending_since[t]

    def _events_in(self, t: float) -> bool:
        """Whether every phase event up to t has arrived (or no simulator publishes events)."""
        return self.events_through >= t - 1e-9 or self.count_publishers("/airdrop/events") == 0

    def _account(self, t: float | None) -> None:
        """Announced ticks before t (all, if None) that were not evaluated are missed: never an all-clear."""
        while self.announced and (t is None or self.announced[0] < t - 1e-9):
            tick = self.announced.popleft()
            self.stats["missed_ticks"] += 1
            if self._missing:
                self.missed_spans[-1][1] = tick
            else:
                self.missed_spans.append([tick, tick])
            self._missing = True
        if t is not None:
            if self.announced and abs(self.announced[0] - t) <= 1e-9:
                self.announced.popleft()
            self._missing = False

    _missing = False  # the last tick accounted for was missed (consecutive misses make one span)

    def _evaluate(self, t: float, positions: dict[str, np.ndarray]) -> None:
        """All pairs of airborne jumpers at stamp t: WARN each breach, OK each cleared one."""
        self._account(t)
        if time.monotonic() - self.pending_since.get(t, time.monotonic()) > self.values["stale_after_s"]:
            self.stats["late_ticks"] += 1  # evaluated more than stale_after_s (wall) after its first pose
        self.evaluated = t
        directions = {jid: v[3:] for jid, v in positions.items()}
        positions = {jid: v[:3] for jid, v in positions.items()}
        self.last_positions.update(positions)
        evented = np.isfinite(self.events_through)
        phases = {jid: self.tracks[jid].phase_at(t, evented=evented) for jid in positions}
        ids = sorted((jid for jid in positions if phases[jid] in AIRBORNE), key=lambda j: self.tracks[j].rank)
        statuses = []
        now: dict[tuple[str, str], float] = {}
        if len(ids) >= 2:
            pos = np.array([positions[j] for j in ids])
            if self.thresholds.shape[0] != len(self.tracks):  # built once per set of jumpers (ranks in order)
                self.thresholds = threshold_matrix([tr.parachute for tr in self.tracks.values()])
            ranks = [self.tracks[j].rank for j in ids]
            thr = self.thresholds[np.ix_(ranks, ranks)]
            ii, jj, dd = close_pairs(pos, thr)
            self.stats["pairs_checked"] += len(ids) * (len(ids) - 1) // 2
            geo = self._parts(ids, pos, np.array([directions[j] for j in ids]), phases)
            ci, cj, cd = self._near_parts(geo, pos)
            clear = dict(zip(zip(ci.tolist(), cj.tolist(), strict=True), cd.tolist(), strict=True))
            missing = [(i, j) for i, j in zip(ii.tolist(), jj.tolist(), strict=True) if (i, j) not in clear]
            if missing:  # every Eq. 6 warning carries its clearance
                a, b = np.array(missing).T
                clear.update(zip(missing, clearance.clearance(geo.take(a), geo.take(b)).tolist(), strict=True))
            for i, j, d in zip(ii, jj, dd, strict=True):
                key = (ids[i], ids[j])
                now[key] = float(d)
                statuses.append(messages.status(
                    DiagnosticStatus.WARN, f"airdrop/pair/{key[0]}-{key[1]}",
                    f"{key[0]}-{key[1]} {d:.2f} m apart, below the Eq. 6 distance {thr[i, j]:.2f} m",
                    leader=key[0], follower=key[1], separation_m=float(d), threshold_m=float(thr[i, j]),
                    clearance_m=float(clear[(int(i), int(j))]),
                    leader_phase=phases[key[0]], follower_phase=phases[key[1]], stamp=t))
            limit = self.values["monitor.clearance_threshold"]
            for (i, j), c in sorted(clear.items()):
                if c <= limit:
                    self.stats["clearance_warnings"] += 1
                    statuses.append(messages.status(
                        DiagnosticStatus.WARN, f"airdrop/clearance/{ids[i]}-{ids[j]}",
                        f"{ids[i]}-{ids[j]} parts {c:.2f} m apart, at or below the clearance threshold {limit:g} m",
                        leader=ids[i], follower=ids[j], clearance_m=float(c), clearance_threshold_m=float(limit),
                        leader_phase=phases[ids[i]], follower_phase=phases[ids[j]], stamp=t))
        for key in sorted(set(self.breaching) - set(now)):
            a, b = self.last_positions.get(key[0]), self.last_positions.get(key[1])
            sep = float(np.linalg.norm(a - b)) if a is not None and b is not None else float("nan")
            statuses.append(messages.status(
                DiagnosticStatus.OK, f"airdrop/pair/{key[0]}-{key[1]}", f"{key[0]}-{key[1]} clear ({sep:.2f} m)",
                leader=key[0], follower=key[1], separation_m=sep, threshold_m=float("nan"),
                leader_phase=self.tracks[key[0]].phase_at(t), follower_phase=self.tracks[key[1]].phase_at(t),
                stamp=t))
            self.stats["cleared"] += 1
        self.stats["evaluations"] += 1
        self.stats["warnings"] += len(now)
        self.breaching = now
        if statuses:
            self.warn_pub.publish(DiagnosticArray(header=messages.header(t), status=statuses))
            self.published["/airdrop/interaction_warnings"] += 1

    def _parts(self, ids: list[str], pos: np.ndarray, directions: np.ndarray, phases: dict[str, str]) -> Parts:
        """The systems' parts from poses and phases, each drawn at its largest (never nearer than it is).

        A pose carries the path direction but not how much has paid out: deploying, the segment is
        the whole deployed length. Inflating under the time law the fill follows from the line
        stretch event (Eq. 5 at v_s·(t - t2)), as the engine has it; under the distance law the
        disc is drawn full. Once open the canopy is the disc of projected diameter at the lines' end.
        """
        chutes = [self.tracks[j].parachute for j in ids]
        deployed = np.array([c.deployed_length for c in chutes])
        segment, disc_at, radius = trailing_parts(
            opened=np.array([self._opened(self.tracks[j], c, phases[j]) for j, c in zip(ids, chutes, strict=True)]),
            paid_out=np.where([phases[j] == "deploying" for j in ids], deployed, 0.0),
            lines=np.array([c.system_length for c in chutes]), deployed=deployed,
            projected_radius=np.array([0.5 * c.projected_diameter_ratio * c.nominal_diameter for c in chutes]))
        return clearance.parts(position=pos, direction=directions, segment=segment, disc_at=disc_at, radius=radius)

    def _opened(self, tr: Track, c: Parachute, phase: str) -> float:
        """sqrt((CA)s/(CA)0) of a canopy at the tick being evaluated (1: open, NaN: not stretched yet)."""
        if phase == "descending":
            return 1.0
        if phase != "inflating":
            return float("nan")
        if c.inflation_law != "time" or tr.stretch is None:
            return 1.0  # the fill is not known from poses: the largest disc
        return float(opened_by_time_law(self.evaluated - tr.stretch[0], tr.stretch[1], k1=c.k1,
                                        s1=c.initial_fill_distance, beta=c.beta, ca0=c.drag_area))

    def _near_parts(self, geo: Parts, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pairs (i < j) whose parts may be within the clearance threshold: (i, j, clearance m)."""
        reach = clearance.reach(np.linalg.norm(geo.tail - geo.jumper, axis=1), geo.radius)
        i, j = np.triu_indices(len(pos), 1)
        gap = np.linalg.norm(pos[i] - pos[j], axis=1) - reach[i] - reach[j]
        keep = gap <= self.values["monitor.clearance_threshold"]
        i, j = i[keep], j[keep]
        if not i.size:
            return i, j, np.zeros(0)
        return i, j, clearance.clearance(geo.take(i), geo.take(j))

    def _health(self) -> None:
        """Summary status on /diagnostics, once the drop is under way (a pose has arrived)."""
        if not np.isfinite(max((tr.stamp for tr in self.tracks.values()), default=-np.inf)):
            return
        t = self.evaluated if np.isfinite(self.evaluated) else 0.0
        active = sum(1 for tr in self.tracks.values() if tr.phase_at(t) in AIRBORNE)
        missed = self.stats["missed_ticks"]
        backlog = max(0.0, self.events_through - t) if np.isfinite(self.events_through) else 0.0
        if missed:
            level = DiagnosticStatus.ERROR
            msg = f"{missed} tick(s) NOT evaluated ({self.spans_text()} s): no all-clear for them"
        elif self.breaching or self.stats["late_ticks"] or backlog > self.values["stale_after_s"]:
            level = DiagnosticStatus.WARN
            msg = (f"{len(self.breaching)} pair(s) below the Eq. 6 distance" if self.breaching
                   else f"{backlog:.2f} s of sim behind the simulator" if backlog > self.values["stale_after_s"]
                   else f"{self.stats['late_ticks']} tick(s) evaluated late")
        else:
            level, msg = DiagnosticStatus.OK, "no pair below Eq. 6"
        st = messages.status(level, "airdrop/monitor", msg, tracked=len(self.tracks), airborne=active,
                             breaching_now=len(self.breaching), last_stamp=t, backlog_s=backlog,
                             missed_spans=self.spans_text(), **self.stats)
        self.diag_pub.publish(DiagnosticArray(header=messages.header(t), status=[st]))
        self.published["/diagnostics"] += 1

    def spans_text(self) -> str:
        """The missed ticks as 't0-t1' spans in sim s, comma-separated ('' if none)."""
        return ",".join(f"{a:.3f}-{b:.3f}" for a, b in self.missed_spans)

    def close(self) -> None:
        """Account for the ticks never evaluated; log the messages published and the coverage (live reads both)."""
        self._flush(final=True, closing=True)
        self._account(None)
        self.get_logger().info(counts_line("published", self.published))
        self.get_logger().info(f"coverage evaluated={self.stats['evaluations']} missed={self.stats['missed_ticks']} "
                               f"late={self.stats['late_ticks']} spans={self.spans_text() or '-'}")


def main(args: list[str] | None = None) -> int:
    """Run the monitor until Ctrl-C (exit 0); a bad parameter exits 2 with one log line."""
    return spin(Monitor, "monitor", args)


def entry() -> None:
    """Console script `monitor`."""
    raise SystemExit(main())


if __name__ == "__main__":
    entry()
