"""Rebuild a Run (trajectories, phases, events) from a recording, so the offline pair code applies."""

from __future__ import annotations

import re
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.dynamics import Phase
from para_sim_ros.physics.engine import Event, Summary
from para_sim_ros.physics.parameters import ConfigError, Scenario, flatten
from para_sim_ros.physics.run import Run, Trajectory
from para_sim_ros.recording.reader import RecordingError, read

POSE = re.compile(r"^/airdrop/([A-Za-z0-9_]+)/pose$")
TWIST = re.compile(r"^/airdrop/([A-Za-z0-9_]+)/twist$")
PHASE = re.compile(r"^/airdrop/([A-Za-z0-9_]+)/phase$")
PHASES = {p.label: p for p in Phase}


def _secs(stamp) -> float:  # noqa: ANN001 - a decoded builtin_interfaces/Time
    return stamp.sec + stamp.nanosec * 1e-9


@dataclass(frozen=True)
class Playback:
    """What a recording holds: the rebuilt run, phase sequences, the monitor's warnings, topic counts."""

    run: Run
    scenario: Scenario
    phases: dict[str, list[str]]
    warnings: dict[tuple[str, str], list[float]]  # WARN stamps per (leader, follower)
    counts: dict[str, int]
    ticks: np.ndarray


def load(path: str | Path, *, recover: bool = False) -> Playback:
    """Read every /airdrop message of a recording and rebuild the stick's trajectories."""
    poses: dict[str, dict[float, np.ndarray]] = defaultdict(dict)
    twists: dict[str, dict[float, np.ndarray]] = defaultdict(dict)
    phases: dict[str, list[str]] = defaultdict(list)
    events: list[dict[str, str]] = []
    warnings: dict[tuple[str, str], list[float]] = defaultdict(list)
    counts: dict[str, int] = defaultdict(int)
    scenario_text = None
    for m in read(path, recover=recover):
        counts[m.topic] += 1
        if (g := POSE.match(m.topic)) is not None:
            p = m.message.pose.position
            poses[g.group(1)][round(_secs(m.message.header.stamp), 9)] = np.array([p.x, p.y, p.z])
        elif (g := TWIST.match(m.topic)) is not None:
            v = m.message.twist.linear
            twists[g.group(1)][round(_secs(m.message.header.stamp), 9)] = np.array([v.x, v.y, v.z])
        elif (g := PHASE.match(m.topic)) is not None:
            phases[g.group(1)].append(m.message.data)
        elif m.topic == "/airdrop/events":
            events += [{kv.key: kv.value for kv in st.values} for st in m.message.status]
        elif m.topic == "/airdrop/interaction_warnings":
            for st in m.message.status:
                kv = {k.key: k.value for k in st.values}
                if st.level in (1, b"\x01"):  # byte: int from mcap-ros2, bytes from rclpy
                    warnings[(kv["leader"], kv["follower"])].append(round(_secs(m.message.header.stamp), 9))
        elif m.topic == "/airdrop/scenario":
            scenario_text = m.message.data
    if not poses:
        raise RecordingError(f"{path}: no /airdrop/<id>/pose topics in the recording")
    scenario = _scenario(scenario_text, n=len(poses), path=path)
    run, ticks = _rebuild(scenario, poses, twists, events)
    return Playback(run, scenario, dict(phases), dict(warnings), dict(counts), ticks)


def _scenario(text: str | None, *, n: int, path: str | Path) -> Scenario:
    """The recorded scenario (the simulator latches it on /airdrop/scenario)."""
    if text is None:
        raise RecordingError(f"{path}: no /airdrop/scenario message (not recorded from a para_sim_ros simulator)")
    try:
        doc = yaml.safe_load(text)
        values = flatten(doc["/**"]["ros__parameters"])
        scenario = Scenario.from_values(values)
    except (ConfigError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise RecordingError(f"{path}: the recorded scenario does not validate ({exc})") from None
    if len(scenario.masses) != n:
        raise RecordingError(f"{path}: {n} jumpers recorded but the scenario has {len(scenario.masses)}")
    return scenario


def _rebuild(scenario: Scenario, poses: dict, twists: dict, events: list[dict[str, str]]) -> tuple[Run, np.ndarray]:
    """A Run on the recorded tick grid, with the recorded phase events as exact samples."""
    systems = build_stick(scenario)
    ids = [s.id for s in systems]
    missing = [j for j in ids if j not in poses]
    if missing:
        raise RecordingError(f"recording lacks the poses of {', '.join(missing)}")
    ticks = np.array(sorted(set().union(*(poses[j].keys() for j in ids))))
    n, m = ticks.size, len(ids)
    pos = np.full((n, m, 3), np.nan)
    vel = np.zeros((n, m, 3))
    for k, j in enumerate(ids):
        tj = np.array(sorted(poses[j]))
        pj = np.array([poses[j][t] for t in tj])
        for d in range(3):
            pos[:, k, d] = np.interp(ticks, tj, pj[:, d])
        for i, t in enumerate(ticks):
            if t in twists.get(j, {}):
                vel[i, k] = twists[j][t]
    summary = Summary.empty(np.array([s.exit_time for s in systems]))
    ev_objs: list[Event] = []
    field = {Phase.DEPLOYING: "exit_time", Phase.INFLATING: "line_stretch_time",
             Phase.DESCENDING: "full_inflation_time", Phase.LANDED: "landing_time"}
    for e in events:
        if e.get("jumper") not in ids or e.get("phase") not in PHASES or "time_s" not in e:
            continue
        k, ph, t = ids.index(e["jumper"]), PHASES[e["phase"]], float(e["time_s"])
        speed, angle = float(e["speed"]), float(e["path_angle"])
        if "vx" in e:
            velocity = (float(e["vx"]), float(e["vy"]), float(e["vz"]))
        else:  # recorded before version 2: the path lies in the x-z plane
            velocity = (speed * np.cos(angle), 0.0, speed * np.sin(angle))
        ev_objs.append(Event(k, ph, t, (float(e["x"]), float(e["y"]), float(e["z"])), velocity, speed, angle))
        if ph in field:
            getattr(summary, field[ph])[k] = t
        if ph == Phase.LANDED:
            summary.landing_x[k], summary.landing_y[k] = float(e["x"]), float(e["y"])
            summary.landing_speed[k] = float(e["speed"])
    phase = np.zeros((n, m), dtype=int)
    for ev in sorted(ev_objs, key=lambda e: e.time):
        phase[ticks >= ev.time - 1e-9, ev.jumper] = int(ev.phase)
    speed = np.linalg.norm(vel, axis=2)
    traj = Trajectory(t=ticks, x=pos[:, :, 0], y=pos[:, :, 1], z=pos[:, :, 2], vx=vel[:, :, 0], vy=vel[:, :, 1],
                      vz=vel[:, :, 2],
                      speed=speed, phase=phase, canopy_drag_area=np.zeros((n, m)), events=tuple(ev_objs))
    return Run(tuple(systems), summary, traj), ticks


def tick_breaches(pb: Playback) -> dict[tuple[str, str], list[float]]:
    """Recorded ticks at which each pair (both airborne) is closer than Eq. 6: what a monitor should warn."""
    from para_sim_ros.cluster.pairs import all_pairs, pair_thresholds, separations

    run = pb.run
    pairs = all_pairs(len(run.systems))
    if not pairs:
        return {}
    sep = separations(run, np.array(pairs))
    thr = pair_thresholds(run, pairs)
    out: dict[tuple[str, str], list[float]] = {}
    for col, (a, b) in enumerate(pairs):
        hit = np.flatnonzero(sep[:, col] < thr[col])
        if hit.size:
            out[(run.systems[a].id, run.systems[b].id)] = [float(round(t, 9)) for t in pb.ticks[hit]]
    return out
