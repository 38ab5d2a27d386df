"""Rebuild a Run (trajectories, phases, events) from a recording, so the offline pair code applies."""

from __future__ import annotations

import re
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from para_sim_ros.cluster.clearance import observed_parts
from para_sim_ros.cluster.neighbours import close_pairs
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.errors import ConfigError
from para_sim_ros.physics.dynamics import Phase
from para_sim_ros.physics.engine import Event, Summary, SystemParts
from para_sim_ros.physics.parameters import Scenario, scenario_from_text
from para_sim_ros.physics.run import Run, Trajectory
from para_sim_ros.physics.systems import System, x_axis
from para_sim_ros.recording import cdr
from para_sim_ros.recording.reader import RecordingError, Recovery, check_file, read

#: A drop's topic under its namespace: <ns>/airdrop/<rest> (`-r __ns:=/team2` puts it under /team2).
TOPIC = re.compile(r"^(?P<ns>(?:/[^/]+)*?)/airdrop/(?P<rest>.+)$")
PER_JUMPER = re.compile(r"^(?P<id>[A-Za-z0-9_]+)/(?P<kind>pose|twist|phase)$")
PHASES = {p.label: p for p in Phase}


def _secs(stamp: Any) -> float:
    """A decoded builtin_interfaces/Time in s."""
    return float(stamp.sec + stamp.nanosec * 1e-9)


@dataclass(frozen=True)
class Playback:
    """What a recording holds: the rebuilt run, phase sequences, the monitor's warnings, topic counts."""

    run: Run
    scenario: Scenario
    phases: dict[str, list[str]]
    warnings: dict[tuple[str, str], list[float]]  # WARN stamps per (leader, follower)
    counts: dict[str, int]
    ticks: np.ndarray
    parts_recorded: bool = False  # the parts as the engine had them (airdrop/deployment), else at their largest


#: The message type each recorded topic must carry (rosbag2 names), by its name under <ns>/airdrop/.
TYPES = {"pose": "geometry_msgs/msg/PoseStamped", "twist": "geometry_msgs/msg/TwistStamped",
         "phase": "std_msgs/msg/String", "poses": "geometry_msgs/msg/PoseArray",
         "twists": "trajectory_msgs/msg/MultiDOFJointTrajectory", "events": "diagnostic_msgs/msg/DiagnosticArray",
         "interaction_warnings": "diagnostic_msgs/msg/DiagnosticArray", "scenario": "std_msgs/msg/String",
         "deployment": "sensor_msgs/msg/JointState"}
#: The stick's bulk messages are read from their CDR by numpy and a plain loop: mcap-ros2's decoder took
#: ~10 ms a 1,000-pose message (measured on a 1,000-jumper drop at 50 Hz).
def _fast() -> dict[str, Callable[[bytes], Any]]:
    """The decoders of the stick's bulk messages (recording/cdr.py) for one recording."""
    return {TYPES["poses"]: cdr.pose_array, TYPES["twists"]: cdr.JointVelocities(),
            TYPES["deployment"]: cdr.JointPositions(),
            TYPES["events"]: cdr.diagnostic_array}  # events and interaction_warnings: both DiagnosticArray


def _kind(topic: str) -> tuple[str, str, str] | None:
    """(namespace, jumper id or "", kind) of one of the drop's own topics (a kind in TYPES); None for the rest."""
    g = TOPIC.match(topic)
    if g is None:
        return None
    rest = g.group("rest")
    jumper = PER_JUMPER.match(rest)
    kind = jumper.group("kind") if jumper is not None else rest
    return (g.group("ns"), jumper.group("id") if jumper is not None else "", kind) if kind in TYPES else None


def _wanted(topic: str) -> bool:
    """Whether playback decodes a topic's messages: the drop's own kinds; the rest are only counted.

    The markers, tf, phases, clock and diagnostics of a 1,000-jumper drop were most of the decoding.
    """
    return _kind(topic) is not None


#: Most pose rows (a jumper at a tick) analyze takes per byte of the recording. It keeps ~240 bytes
#: a row (poses, velocities, parts, the rebuilt run): a drop's own recording holds 0.024 rows a
#: byte (1,000 jumpers at 50 Hz: 9.1 M rows in 374 MB), a compression bomb (one pose array
#: repeated in zstd chunks) 1,000 times more, and took 1.95 GB from a 1.8 MB file (issue 33
#: item 10). Refused as it is read, past ROWS_PER_BYTE × its size, or MIN_ROWS for a small file.
ROWS_PER_BYTE = 0.1
MIN_ROWS = 200_000


#: Fields every recorded phase event carries (DESIGN §6), parsed as finite numbers but jumper/phase.
EVENT_NUMBERS = ("time_s", "x", "y", "z", "speed", "path_angle")


def finite_number(value: str | float, what: str) -> float:
    """A recorded number; raises ValueError naming it if it is missing, not a number or not finite."""
    x = float(value)  # ValueError/TypeError for text such as 'soon'
    if not np.isfinite(x):
        raise ValueError(f"{what} is {value!r:.20}, not a finite number")
    return x


@dataclass(frozen=True)
class _Recorded:
    """One recorded phase event, checked (DESIGN §6); velocity None if recorded before version 2."""

    jumper: str
    phase: Phase
    time: float
    position: tuple[float, float, float]
    velocity: tuple[float, float, float] | None
    speed: float
    path_angle: float


def recorded_event(kv: dict[str, str]) -> _Recorded:
    """One recorded phase event, checked: jumper and phase names and finite numbers."""
    for key in ("jumper", "phase", *EVENT_NUMBERS):
        if key not in kv:
            raise ValueError(f"an event without {key!r}")
    if kv["phase"] not in PHASES:
        raise ValueError(f"phase {kv['phase']!r:.20} is not one of {', '.join(PHASES)}")
    num = {key: finite_number(kv[key], key) for key in (*EVENT_NUMBERS, "vx", "vy", "vz") if key in kv}
    velocity = (num["vx"], num["vy"], num["vz"]) if all(c in num for c in ("vx", "vy", "vz")) else None
    return _Recorded(kv["jumper"], PHASES[kv["phase"]], num["time_s"], (num["x"], num["y"], num["z"]), velocity,
                     num["speed"], num["path_angle"])


def as_event(e: _Recorded, k: int) -> Event:
    """A recorded event as the engine's Event of jumper index k (the monitor builds its own the same way)."""
    # recorded before version 2: the path lies in the x-z plane
    velocity = e.velocity or (e.speed * float(np.cos(e.path_angle)), 0.0, e.speed * float(np.sin(e.path_angle)))
    return Event(k, e.phase, e.time, e.position, velocity, e.speed, e.path_angle)


@dataclass
class _Drop:
    """What a recording holds of one namespace's drop, as read (one per namespace seen)."""

    poses: dict[str, dict[float, np.ndarray]] = field(default_factory=lambda: defaultdict(dict))
    twists: dict[str, dict[float, np.ndarray]] = field(default_factory=lambda: defaultdict(dict))
    stick_poses: dict[float, np.ndarray] = field(default_factory=dict)
    stick_twists: dict[float, tuple[list[str], np.ndarray]] = field(default_factory=dict)
    stick_parts: dict[float, tuple[list[str], np.ndarray]] = field(default_factory=dict)
    phases: dict[str, list[str]] = field(default_factory=lambda: defaultdict(list))
    events: list[_Recorded] = field(default_factory=list)
    warnings: dict[tuple[str, str], list[float]] = field(default_factory=lambda: defaultdict(list))
    scenario_text: str | None = None
    has_events: bool = False
    newest_pose: float = -np.inf
    rows: int = 0  # pose rows read (jumpers × ticks)
    restarts: int = 0  # times the stick's poses went back in time (~/reset)

    def add(self, kind: str, jumper: str, msg: Any) -> None:  # noqa: C901 - one branch per topic kind
        """One decoded message of this drop; raises ValueError/TypeError/... for a field it cannot hold.

        jumper: the id of a per-jumper topic ("" for the stick's); msg: as the reader decoded it
        (mcap-ros2's dynamic message, no static type: a field it lacks is an AttributeError),
        the stick's poses, twists and diagnostic arrays as recording.cdr reads them (_fast).
        """
        if kind == "pose":
            q, o = msg.pose.position, msg.pose.orientation
            self.poses[jumper][round(_secs(msg.header.stamp), 9)] = np.array(
                [finite_number(q.x, "x"), finite_number(q.y, "y"), finite_number(q.z, "z"),
                 *(finite_number(c, "orientation") for c in x_axis(o.x, o.y, o.z, o.w))])
            self.rows += 1
        elif kind == "poses":
            t, poses = msg
            if self.stick_poses and (t < self.newest_pose - 1e-9 or abs(t) <= 1e-9):
                self.restarts += 1  # back in time, or t = 0 again (the monitor's rule): a ~/reset's new drop
            self.newest_pose = t
            rows = np.column_stack([poses[:, :3], *x_axis(*poses[:, 3:].T)]) if len(poses) else np.zeros((0, 6))
            if not np.all(np.isfinite(rows)):
                raise ValueError("a pose that is not a finite number")
            self.stick_poses[round(t, 9)] = rows
            self.rows += len(rows)
        elif kind == "twist":
            v = msg.twist.linear
            self.twists[jumper][round(_secs(msg.header.stamp), 9)] = np.array(
                [finite_number(v.x, "vx"), finite_number(v.y, "vy"), finite_number(v.z, "vz")])
        elif kind == "twists":
            t, names, velocities = msg
            self.stick_twists[round(t, 9)] = (names, velocities[:, :3])
        elif kind == "deployment":
            t, names, position = msg
            if not np.all(np.isfinite(position)):
                raise ValueError("a trailing length or canopy radius that is not a finite number")
            self.stick_parts[round(t, 9)] = (names, position)
        elif kind == "phase":
            if msg.data not in PHASES:
                raise ValueError(f"phase {msg.data!r:.20} is not one of {', '.join(PHASES)}")
            self.phases[jumper].append(msg.data)
        elif kind == "events":
            self.has_events = True
            self.events += [recorded_event(kv) for _, _, kv in msg[1]]
        elif kind == "interaction_warnings":
            t, statuses = msg
            for level, name, kv in statuses:
                if name.startswith(("airdrop/clearance/", "airdrop/critical/")):  # not the per-tick Eq. 6 warnings
                    continue
                if level == cdr.WARN:
                    if "leader" not in kv or "follower" not in kv:
                        raise ValueError("a warning without leader and follower")
                    self.warnings[(kv["leader"], kv["follower"])].append(round(t, 9))
        else:
            self.scenario_text = msg.data


def load(path: str | Path, *, recover: bool = False, report: Recovery | None = None) -> Playback:
    """Read every airdrop message of a recording and rebuild the stick's trajectories.

    The stick topics (airdrop/poses, airdrop/twists) carry every tick; recordings without
    them (version 1) have the per-jumper topics. A recording holds one drop: its topics may
    sit under a namespace (`-r __ns:=/team2`); two namespaces' drops are refused. Raises
    RecordingError naming the topic and message for anything a para_sim_ros recording cannot
    hold: a foreign type on a known topic, a missing field, a non-finite number.
    """
    drops: dict[str, _Drop] = defaultdict(_Drop)
    counts: dict[str, int] = defaultdict(int)
    size = check_file(path).stat().st_size
    most = max(MIN_ROWS, int(ROWS_PER_BYTE * size))
    for m in read(path, recover=recover, report=report, decode=_wanted, fast=_fast()):
        counts[m.topic] += 1
        known = _kind(m.topic)
        if known is None:
            continue
        ns, jumper_id, kind = known
        expected = TYPES[kind]
        where = f"{path}: {m.topic} message {counts[m.topic]}"
        if m.type_name != expected:
            raise RecordingError(f"{where}: type {m.type_name!r:.60}, expected {expected}")
        try:
            drops[ns].add(kind, jumper_id, m.message)
        except (AttributeError, TypeError, ValueError, KeyError, OverflowError, IndexError) as exc:
            raise RecordingError(f"{where}: {exc}") from None
        if drops[ns].rows > most:
            raise RecordingError(f"{path}: more than {most:,} poses (jumpers × ticks) in a {size:,}-byte file, "
                                 f"{ROWS_PER_BYTE:g} a byte, which no recording of a drop holds (a drop's own: "
                                 "0.024): refused before it exhausts memory")
    spaces = sorted(ns for ns, d in drops.items() if d.scenario_text is not None) or sorted(drops)
    if len(spaces) > 1:
        raise RecordingError(f"{path}: drops of {len(spaces)} namespaces ({', '.join(s or '/' for s in spaces)}): "
                             "record one drop per bag")
    ns = spaces[0] if spaces else ""
    d = drops[ns]
    if d.restarts:
        raise RecordingError(f"{path}: holds {d.restarts + 1} drops (sim time goes back to a new drop, a ~/reset, "
                             f"{d.restarts} time(s)): one drop is analysed at a time, and their ticks would be "
                             "taken for one drop's; record each drop in its own bag")
    if not d.poses and not d.stick_poses:
        raise RecordingError(f"{path}: no {ns}/airdrop/poses (nor per-jumper pose topics) in the recording")
    if not d.has_events:
        raise RecordingError(f"{path}: no {ns}/airdrop/events in the recording: the phases (who is airborne when) "
                             "cannot be known")
    n = len(next(iter(d.stick_poses.values()))) if d.stick_poses else len(d.poses)
    scenario = _scenario(d.scenario_text, n=n, path=path)
    systems = build_stick(scenario)
    ids = [s.id for s in systems]
    if d.stick_poses:  # the stick topics are the record; the per-jumper ones (if any) repeat them
        ticks, rows, vel = _stick_arrays(ids, d.stick_poses, d.stick_twists, path)
    else:
        ticks, rows, vel = _jumper_arrays(ids, d.poses, d.twists)
    if recover and d.stick_parts:  # a cut file: its last ticks' deployment (published after the poses) may be lost
        whole = np.array([round(t, 9) in d.stick_parts for t in ticks.tolist()])
        last = int(np.flatnonzero(whole)[-1]) + 1 if whole.any() else 0
        ticks, rows, vel = ticks[:last], rows[:last], vel[:last]
    drawn = _recorded_parts(ids, ticks, d.stick_parts, path) if d.stick_parts else None
    run = _rebuild(systems, ticks, rows, vel, d.events, drawn)
    return Playback(run, scenario, dict(d.phases), dict(d.warnings), dict(counts), ticks, drawn is not None)


def _stick_arrays(ids: list[str], stick_poses: dict[float, np.ndarray],
                  stick_twists: dict[float, tuple[list[str], np.ndarray]], path: str | Path
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The stick topics' rows (exit order) on their ticks: ticks, pose rows (ticks × n × 6), velocities (× 3).

    Checked against the scenario's ids; a tick without its twists keeps velocity 0.
    """
    ticks = np.array(sorted(stick_poses))
    for t, rows in stick_poses.items():
        if len(rows) != len(ids):
            raise RecordingError(f"{path}: a pose array of {len(rows)} poses at t = {t:g} s for {len(ids)} systems")
    pose_rows = np.stack([stick_poses[t] for t in ticks.tolist()]) if ticks.size else np.zeros((0, len(ids), 6))
    vel = np.zeros((ticks.size, len(ids), 3))
    at = {t: i for i, t in enumerate(ticks.tolist())}
    for t, (names, v) in stick_twists.items():
        if names != ids or len(v) != len(ids):
            raise RecordingError(f"{path}: airdrop/twists at t = {t:g} s does not list the scenario's systems")
        if t in at:
            vel[at[t]] = v
    return ticks, pose_rows, vel


def _recorded_parts(ids: list[str], ticks: np.ndarray, stick_parts: dict[float, tuple[list[str], np.ndarray]],
                    path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """airdrop/deployment on the pose ticks: (trailing length, canopy radius), each ticks × n, m.

    Every pose tick must have its deployment (a recording that lost one cannot draw the parts
    as they were, and is refused rather than drawn otherwise at that tick).
    """
    names = cdr.deployment_names(ids)
    segment, radius = np.zeros((ticks.size, len(ids))), np.zeros((ticks.size, len(ids)))
    for i, t in enumerate(ticks.tolist()):
        got = stick_parts.get(t)
        if got is None:
            raise RecordingError(f"{path}: airdrop/deployment has no message at t = {t:g} s, a tick of the poses")
        if got[0] != names or got[1].size != 2 * len(ids):
            raise RecordingError(f"{path}: airdrop/deployment at t = {t:g} s does not list the scenario's systems")
        segment[i], radius[i] = got[1][:len(ids)], got[1][len(ids):]
    return segment, radius


def _jumper_arrays(ids: list[str], poses: dict[str, dict[float, np.ndarray]],
                   twists: dict[str, dict[float, np.ndarray]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-jumper topics (recordings before version 2) on the union of their stamps, each interpolated onto it."""
    missing = [j for j in ids if j not in poses]
    if missing:
        raise RecordingError(f"recording lacks the poses of {', '.join(missing)}")
    ticks = np.array(sorted(set().union(*(poses[j].keys() for j in ids))))
    rows = np.zeros((ticks.size, len(ids), 6))
    vel = np.zeros((ticks.size, len(ids), 3))
    for k, j in enumerate(ids):
        tj = np.array(sorted(poses[j]))
        pj = np.array([poses[j][t] for t in tj])
        for d in range(6):
            rows[:, k, d] = np.interp(ticks, tj, pj[:, d])
        for i, t in enumerate(ticks):
            if t in twists.get(j, {}):
                vel[i, k] = twists[j][t]
    return ticks, rows, vel


def _scenario(text: str | None, *, n: int, path: str | Path) -> Scenario:
    """The recorded scenario (the simulator latches it on /airdrop/scenario)."""
    if text is None:
        raise RecordingError(f"{path}: no /airdrop/scenario message (not recorded from a para_sim_ros simulator)")
    try:
        scenario = scenario_from_text(text, field="/airdrop/scenario")
    except ConfigError as exc:
        raise RecordingError(f"{path}: the recorded scenario does not validate ({exc})") from None
    if scenario.systems != n:
        raise RecordingError(f"{path}: {n} jumpers recorded but the scenario has {scenario.systems}")
    return scenario


def _rebuild(systems: list[System], ticks: np.ndarray, rows: np.ndarray, vel: np.ndarray,
             events: list[_Recorded], drawn: tuple[np.ndarray, np.ndarray] | None = None) -> Run:
    """A Run on the recorded tick grid (pose rows: position, path direction); the phase events as exact samples.

    drawn: the recorded trailing lengths and canopy radii (airdrop/deployment), ticks × n each;
    None (a recording made before it was published) draws the parts at their largest.
    """
    ids = [s.id for s in systems]
    if ticks.size < 2:
        raise RecordingError(f"only {ticks.size} tick recorded: nothing to rebuild a flight from")
    if not np.all(np.isfinite(ticks)):
        raise RecordingError("a pose stamp is not a finite time")
    n, m = ticks.size, len(ids)
    pos, direction = np.ascontiguousarray(rows[:, :, :3]), np.ascontiguousarray(rows[:, :, 3:])
    summary = Summary.empty(np.array([s.exit_time for s in systems]))
    ev_objs: list[Event] = []
    field = {Phase.DEPLOYING: "exit_time", Phase.INFLATING: "line_stretch_time",
             Phase.DESCENDING: "full_inflation_time", Phase.LANDED: "landing_time"}
    for e in events:
        if e.jumper not in ids:
            raise RecordingError(f"an event names jumper {e.jumper!r:.20}, not one of the recorded {len(ids)}")
        ev = as_event(e, ids.index(e.jumper))
        k, ph, t, speed = ev.jumper, ev.phase, ev.time, ev.speed
        ev_objs.append(ev)
        if ph in field:
            getattr(summary, field[ph])[k] = t
        if ph == Phase.LANDED:
            summary.landing_x[k], summary.landing_y[k] = e.position[0], e.position[1]
            summary.landing_speed[k] = speed
    phase = np.zeros((n, m), dtype=int)
    for ev in sorted(ev_objs, key=lambda e: e.time):
        phase[ticks >= ev.time - 1e-9, ev.jumper] = int(ev.phase)
    speed = np.linalg.norm(vel, axis=2)
    parts = (_parts(systems, ticks, pos, direction, phase, ev_objs) if drawn is None
             else _as_recorded(systems, pos, direction, phase, *drawn))
    traj = Trajectory(t=ticks, x=pos[:, :, 0], y=pos[:, :, 1], z=pos[:, :, 2], vx=vel[:, :, 0], vy=vel[:, :, 1],
                      vz=vel[:, :, 2], speed=speed, phase=phase, canopy_drag_area=np.zeros((n, m)),
                      events=tuple(ev_objs), parts=parts)
    return Run(tuple(systems), summary, traj)


def _parts(systems: list, ticks: np.ndarray, pos: np.ndarray, direction: np.ndarray, phase: np.ndarray,
           events: list[Event]) -> SystemParts:
    """The systems' parts at every tick as the monitor draws them (clearance.observed_parts).

    The recording has the path direction (pose orientation) and the phase events, not the
    paid-out length.
    """
    stretch = {e.jumper: (e.time, e.speed) for e in events if e.phase == Phase.INFLATING}
    segment, disc_at, radius = observed_parts(parachutes=[s.parachute for s in systems], phase=phase, t=ticks,
                                              stretch=stretch)
    return SystemParts(pos, direction, segment, disc_at, radius)


def _as_recorded(systems: list[System], pos: np.ndarray, direction: np.ndarray, phase: np.ndarray,
                 segment: np.ndarray, radius: np.ndarray) -> SystemParts:
    """The parts as the engine had them at every tick (recorded_parts)."""
    return recorded_parts(np.array([s.parachute.system_length for s in systems], dtype=float), pos, direction, phase,
                          segment, radius)


def recorded_parts(lines: np.ndarray, pos: np.ndarray, direction: np.ndarray, phase: np.ndarray,
                   segment: np.ndarray, radius: np.ndarray) -> SystemParts:
    """The parts from airdrop/deployment: its trailing length and radius, the disc the lines L0 behind once stretched.

    One tick (n,) or every tick (ticks, n); the monitor and `analyze` both draw them so.
    """
    stretched = (phase == Phase.INFLATING) | (phase == Phase.DESCENDING)
    return SystemParts(pos, direction, segment, np.where(stretched, lines, 0.0), radius)


def tick_breaches(pb: Playback) -> dict[tuple[str, str], list[float]]:
    """Recorded ticks at which each pair (both airborne) is closer than Eq. 6: what a monitor should warn.

    Tick by tick, by the ledger's compiled neighbour search over the airborne jumpers (the
    monitor's own ``close_pairs``): memory O(n) per tick, not O(ticks × n²).
    """
    run, tr = pb.run, pb.run.path()
    ids = [s.id for s in run.systems]
    if len(ids) < 2:
        return {}
    d0 = np.array([s.parachute.nominal_diameter for s in run.systems], dtype=float)
    l0 = np.array([s.parachute.system_length for s in run.systems], dtype=float)
    airborne = (tr.phase > Phase.ABOARD) & (tr.phase < Phase.LANDED)
    out: dict[tuple[str, str], list[float]] = {}
    for i, t in enumerate(pb.ticks):
        idx = np.flatnonzero(airborne[i])
        if idx.size < 2:
            continue
        pos = np.stack([tr.x[i, idx], tr.y[i, idx], tr.z[i, idx]], axis=1)
        a, b, _ = close_pairs(pos, d0=d0[idx], l0=l0[idx])  # local i < j and idx ascending: a is the leader
        for x, y in zip(idx[a].tolist(), idx[b].tolist(), strict=True):
            out.setdefault((ids[x], ids[y]), []).append(float(round(t, 9)))
    return {k: sorted(v) for k, v in out.items()}
