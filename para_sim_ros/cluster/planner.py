"""Exit-schedule planner: an order and per-gap intervals that keep every adjacent pair safe.

Systems do not interact, so each system's flight relative to its own exit is the same
whenever it jumps. The planner flies each distinct system once, then evaluates the
critical distance of any (leader, follower, gap) from those two flights alone:
crit(g) = |P_lead(g + t2_f) - (P_f(t2_f) + (V·g, Δy, 0))|, with t2_f the follower's
deployment time and Δy the lateral offset between the doors. The order that minimises
the last exit is an open asymmetric travelling-salesman path over the minimal gaps,
solved exactly (Held-Karp over distinct masses) for the stick sizes of a pass.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from para_sim_ros.cluster import clearance
from para_sim_ros.cluster.pairs import safety_distance_eq6
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.errors import ConfigError
from para_sim_ros.physics import wind
from para_sim_ros.physics.canopy import trailing_parts
from para_sim_ros.physics.dynamics import Phase
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.run import Run, simulate
from para_sim_ros.physics.systems import System, track_axes

#: Longest gap the planner considers between two exits, s (beyond any door cadence).
MAX_GAP = 30.0
#: Resolution of the minimal gap, s (the door's cadence is set to tenths of a second).
GAP_RESOLUTION = 1e-3
#: Largest stick the exact ordering search accepts (Held-Karp is 2^n·n²).
MAX_EXACT = 14


class PlanError(ConfigError):
    """The plan cannot be made with these inputs."""


@dataclass(frozen=True)
class Flights:
    """Solo flights of distinct masses from exit, used to price any pair and gap."""

    masses: tuple[float, ...]
    run: Run
    scenario: Scenario

    def deployment_time(self, k: int) -> float:
        """Time from exit to line stretch of flight k, s."""
        return float(self.run.summary.line_stretch_time[k])

    def critical_clearance(self, leader: int, follower: int, gap: np.ndarray | float, dy: float) -> np.ndarray:
        """Clearance, m, at the follower's line stretch (cluster.clearance).

        The follower's whole deployed length trails it; the leader's lines and canopy are as its
        own flight has them then.
        """
        gaps = np.atleast_1d(np.asarray(gap, dtype=float))
        t2 = self.deployment_time(follower)
        tr, sc = self.run.path(), self.scenario
        ground, _, left = aircraft_axes(sc)
        chute = self.run.systems[leader].parachute
        out = np.empty(gaps.size)
        for i, g in enumerate(gaps):
            t = g + t2
            k = int(np.clip(np.searchsorted(tr.t, t), 1, tr.t.size - 1))
            lead_pos = tr.position_at(leader, t)
            ca = float(np.interp(t, tr.t, tr.canopy_drag_area[:, leader]))
            opened = np.sqrt(np.clip(ca / chute.drag_area, 0.0, 1.0)) if tr.phase[k, leader] >= Phase.INFLATING \
                else np.nan  # deploying: the whole deployed length, as the monitor draws it
            seg, disc_at, radius = trailing_parts(
                opened=np.array([opened]), paid_out=np.array([chute.deployed_length]),
                lines=np.array([chute.system_length]), deployed=np.array([chute.deployed_length]),
                projected_radius=np.array([0.5 * chute.projected_diameter_ratio * chute.nominal_diameter]))
            a = clearance.parts(position=lead_pos[None], direction=self._air_direction(leader, t)[None],
                                segment=seg, disc_at=disc_at, radius=radius)
            fpos = tr.position_at(follower, t2) + ground * g + left * dy
            b = clearance.parts(position=fpos[None], direction=self._air_direction(follower, t2)[None],
                                segment=np.array([self.run.systems[follower].parachute.deployed_length]),
                                disc_at=np.zeros(1), radius=np.zeros(1))
            out[i] = clearance.clearance(a, b)[0]
        return out

    def _air_direction(self, j: int, t: float) -> np.ndarray:
        """Flight j's air-relative path direction at t (its ground velocity less the wind)."""
        tr = self.run.path()
        v = np.array([np.interp(t, tr.t, c[:, j]) for c in (tr.vx, tr.vy, tr.vz)])
        z = float(np.interp(t, tr.t, tr.z[:, j]))
        v[:2] -= wind.at(self.scenario.wind, z)
        return v / max(float(np.linalg.norm(v)), 1e-12)

    def metric(self, objective: str, leader: int, follower: int, gap: np.ndarray | float, dy: float) -> np.ndarray:
        """The planner's objective at a gap: critical distance or critical clearance, m."""
        f = self.critical_clearance if objective == "clearance" else self.critical_distance
        return f(leader, follower, gap, dy)

    def critical_distance(self, leader: int, follower: int, gap: np.ndarray | float, dy: float) -> np.ndarray:
        """Critical distance, m, of leader flight then follower flight after `gap` s."""
        gaps = np.atleast_1d(np.asarray(gap, dtype=float))
        t2 = self.deployment_time(follower)
        tr = self.run.path()
        fpos = tr.position_at(follower, t2)
        lead = np.array([tr.position_at(leader, g + t2) for g in gaps])
        ground, _, left = aircraft_axes(self.scenario)
        rel = lead - (fpos + ground * gaps[:, None] + left * dy)
        return np.asarray(np.linalg.norm(rel, axis=1), dtype=float)


def aircraft_axes(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The aircraft's ground velocity, and unit vectors along and to the left of its heading (map frame, (3,)).

    The ground velocity (m/s) is the airspeed along the heading plus the wind at its height.
    """
    along, left = track_axes(scenario.heading)
    ground = wind.ground_velocity(scenario.wind, speed=scenario.speed, along=along, z=scenario.altitude)
    return np.append(ground, 0.0), np.append(along, 0.0), np.append(left, 0.0)


def fly_distinct(scenario: Scenario, masses: Sequence[float]) -> Flights:
    """Fly each distinct mass once from t = 0 (vectorised) with the scenario's canopy."""
    distinct = tuple(sorted(set(float(m) for m in masses)))
    systems = [System(id=f"m{m:g}", mass=m, parachute=scenario.parachute, jumper_drag_area=scenario.jumper_drag_area,
                      exit_time=0.0, lateral_offset=0.0, speed=scenario.speed, altitude=scenario.altitude,
                      elevation=scenario.elevation, heading=scenario.heading, start_phase=scenario.start_phase)
               for m in distinct]
    horizon = MAX_GAP + 2.0
    run = simulate(systems, dt=scenario.dt, dt_descent=scenario.dt_descent, t_max=horizon, wind=scenario.wind)
    return Flights(distinct, run, scenario)


def minimal_gap(flights: Flights, leader: int, follower: int, *, need: float, dy: float, floor: float,
                objective: str = "critical") -> float:
    """Smallest gap >= floor (s) at which the pair's objective (critical distance or clearance) reaches `need` m."""
    grid = np.arange(floor, MAX_GAP, 0.05)
    if objective == "clearance":  # costly per gap: a coarse grid first (the clearance grows with the gap)
        grid = np.arange(floor, MAX_GAP, 0.25)
    crit = flights.metric(objective, leader, follower, grid, dy)
    ok = np.flatnonzero(crit >= need)
    if ok.size == 0:
        raise PlanError("--margin", f"no gap up to {MAX_GAP:g} s reaches {need:.2f} m; lower the margin")
    k = int(ok[0])
    if k == 0:
        return float(floor)
    lo, hi = float(grid[k - 1]), float(grid[k])
    while hi - lo > GAP_RESOLUTION:
        mid = 0.5 * (lo + hi)
        if flights.metric(objective, leader, follower, mid, dy)[0] >= need:
            hi = mid
        else:
            lo = mid
    return float(np.ceil(hi / GAP_RESOLUTION) * GAP_RESOLUTION)


def best_order(cost: np.ndarray, labels: Sequence[int], *, bottleneck: bool = False) -> list[int]:
    """Order of items (indices into labels' cost matrix) minimising the sum (or max) of gaps.

    Exact Held-Karp over the multiset of items for n <= MAX_EXACT; identical items are
    interchangeable so any optimum among them is returned.
    """
    n = len(labels)
    if n == 1:
        return [0]
    if n > MAX_EXACT:
        raise PlanError("--masses", f"{n} systems: the exact ordering search takes at most {MAX_EXACT}")
    c = [[float(cost[labels[j], labels[k]]) for k in range(n)] for j in range(n)]
    inf = float("inf")
    full = 1 << n
    best = [[inf] * n for _ in range(full)]
    back = [[-1] * n for _ in range(full)]
    for j in range(n):
        best[1 << j][j] = 0.0
    for mask in range(1, full):
        row = best[mask]
        for j in range(n):
            here = row[j]
            if here == inf:
                continue
            cj = c[j]
            for k in range(n):
                bit = 1 << k
                if mask & bit:
                    continue
                v = max(here, cj[k]) if bottleneck else here + cj[k]
                nxt = mask | bit
                if v < best[nxt][k] - 1e-12:
                    best[nxt][k], back[nxt][k] = v, j
    last = best[full - 1]
    end = min(range(n), key=last.__getitem__)
    order, mask = [end], full - 1
    while back[mask][order[-1]] >= 0:
        prev = back[mask][order[-1]]
        mask ^= 1 << order[-1]
        order.append(prev)
    return order[::-1]


@dataclass(frozen=True)
class Schedule:
    """Masses in exit order and their exit times, s from the first exit."""

    name: str
    order: tuple[float, ...]
    exit_times: tuple[float, ...]

    @property
    def last_exit_time(self) -> float:
        """When the last system leaves, s."""
        return self.exit_times[-1]


def check_inputs(masses: Sequence[float], *, margin: float, min_interval: float) -> None:
    """The planners' common inputs, refused before any work (PlanError names the flag)."""
    if not masses:
        raise PlanError("--masses", "give at least one mass, kg")
    if not (margin > 0 and math.isfinite(margin)):
        raise PlanError("--margin", f"{margin:g} must be a finite number > 0 (a multiple of the Eq. 6 distance)")
    if not (0 <= min_interval <= MAX_GAP):
        raise PlanError("--min-interval", f"{min_interval:g} must be in [0, {MAX_GAP:g}] s")
    if len(masses) > MAX_EXACT:
        raise PlanError("--masses", f"{len(masses)} systems: the exact ordering search takes at most {MAX_EXACT}")


def plan(scenario: Scenario, masses: Sequence[float], *, margin: float, min_interval: float,
         objective: str = "critical", min_clearance: float = 2.0) -> tuple[Schedule, list[Schedule]]:
    """The planned schedule and the baselines it is compared with (fixed 0.4 s, heavy last, best fixed).

    objective "critical": each adjacent pair's critical distance ≥ margin × Eq. 6; "clearance":
    the nearest parts of the two systems at the follower's line stretch ≥ min_clearance (m).
    """
    if objective not in ("critical", "clearance"):
        raise PlanError("--objective", f"must be critical or clearance, got {objective!r:.20}")
    if objective == "clearance" and not 0.0 <= min_clearance <= 100.0:
        raise PlanError("--min-clearance", f"{min_clearance:g} must be in [0, 100] m")
    check_inputs(masses, margin=margin, min_interval=min_interval)
    flights = fly_distinct(scenario, masses)
    idx = {m: k for k, m in enumerate(flights.masses)}
    labels = [idx[float(m)] for m in masses]
    need = margin * safety_distance_eq6(leader=scenario.parachute, follower=scenario.parachute) \
        if objective == "critical" else min_clearance
    dy = scenario.exit_width if scenario.queues == 2 else 0.0
    nd = len(flights.masses)
    cost = np.array([[minimal_gap(flights, a, b, need=need, dy=dy, floor=min_interval, objective=objective)
                      for b in range(nd)] for a in range(nd)])

    def schedule(name: str, order: list[int], gaps: list[float]) -> Schedule:
        times = np.concatenate([[0.0], np.cumsum(gaps)]).round(6)
        return Schedule(name, tuple(float(masses[k]) for k in order), tuple(float(t) for t in times))

    order = best_order(cost, labels)
    planned = schedule("planned", order, [cost[labels[a], labels[b]] for a, b in itertools.pairwise(order)])
    given = list(range(len(masses)))
    fixed = schedule("fixed 0.4 s", given, [max(0.4, min_interval)] * (len(masses) - 1))
    heavy_last = sorted(given, key=lambda k: masses[k])
    postpone = schedule("postpone heavy, 0.4 s", heavy_last, [max(0.4, min_interval)] * (len(masses) - 1))
    b_order = best_order(cost, labels, bottleneck=True)
    width = max([cost[labels[a], labels[b]] for a, b in itertools.pairwise(b_order)], default=min_interval)
    best_fixed = schedule(f"best safe fixed interval ({width:.3f} s)", b_order, [width] * (len(masses) - 1))
    return planned, [fixed, postpone, best_fixed]


def stick_for(scenario: Scenario, schedule: Schedule) -> list[System]:
    """The systems of a schedule, ready to re-simulate from scratch (the scenario's common canopy)."""
    return build_stick(scenario, masses=schedule.order, exit_times=schedule.exit_times,
                       parachutes=[scenario.parachute] * len(schedule.order))
