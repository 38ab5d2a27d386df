"""Exit-schedule planner: an order and per-gap intervals that keep every adjacent pair safe.

Systems do not interact, so a pair's critical distance at a gap g is that of a stick of two
leaving g apart. The planner prices it so, with the pair ledger `jump` uses (cluster.ledger):
every candidate gap of every pair of distinct masses is flown at once by the engine, one
leader per mass and a follower per (leader, follower, gap) in one run (``measure``), so what
the planner plans is what `jump` will judge. The order that minimises the last exit is an
open asymmetric travelling-salesman path over the minimal gaps, solved exactly (Held-Karp
over distinct masses) for the stick sizes of a pass.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from para_sim_ros.cluster.criteria import ANY_MOMENT, CRITICAL_DISTANCE
from para_sim_ros.cluster.flight import fly
from para_sim_ros.cluster.ledger import Ledger
from para_sim_ros.cluster.pairs import safety_distance_eq6
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.errors import ConfigError
from para_sim_ros.physics import wind
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.systems import System

#: Longest gap the planner considers between two exits, s (beyond any door cadence).
MAX_GAP = 30.0
#: Resolution of the minimal gap's search, s (a plan's gaps are then rounded up to its resolution).
GAP_RESOLUTION = 1e-3
#: The gaps a jumpmaster can call, s: a planned gap is rounded up to a multiple of this by default.
JUMPMASTER_RESOLUTION = 0.1
#: The grid on which a pair's first passing gap is looked for, s, before bisection below it.
GRID_STEP = 0.05
#: Grid gaps priced in one flight (2 s of gaps): a flight costs its longest gap, so the grid is
#: flown a window at a time, from the door's minimum up, until every pair has passed.
WINDOW = 40
#: How long after its exit a follower's line stretch is waited for, s (the paper's static line
#: stretches it in about 0.3 s; a pair not stretched by then never passes).
LINE_STRETCH_WAIT = 5.0
#: How long after the last exit a pair is watched for its closest approach, s: the interactions
#: of a stick are over within seconds of the last opening (a check Monte Carlo covers the descent).
HORIZON = 60.0
#: Largest stick the exact ordering search accepts (Held-Karp is 2^n·n²).
MAX_EXACT = 14


class PlanError(ConfigError):
    """The plan cannot be made with these inputs."""


@dataclass(frozen=True)
class PairFlights:
    """The systems the planners price pairs with: per run, a leader and a follower of each distinct mass.

    leaders[r][m], followers[r][m]: run r's system of distinct mass m in the leader's and the
    follower's slot (their exits and doors are set when a pair is flown); jitter (R,) s: how much
    later than planned run r's follower leaves after its leader; wind: one table for every run, or
    one per run (physics.wind.stack); dy: the lateral distance between the two doors, m (0: one
    queue); sides: the leader's door sides each pair is flown from (+1: the leader on the left, as
    j01-j02 of a stick; -1: on the right, as j02-j03), the worse side counting (``door_sides``).
    """

    leaders: tuple[tuple[System, ...], ...]
    followers: tuple[tuple[System, ...], ...]
    jitter: np.ndarray
    wind: wind.WindTable | wind.WindSet | None
    per_run_wind: bool
    dt: float
    dt_descent: float
    dy: float
    sides: tuple[float, ...]


def door_sides(dy: float, air: wind.WindTable | wind.WindSet | None) -> tuple[float, ...]:
    """The sides a pair is flown from: both with two doors in wind (the stick alternates them), else one.

    In calm air the two sides are mirror images of each other: the same distances.
    """
    return (1.0, -1.0) if dy > 0.0 and air is not None else (1.0,)


def nominal_pairs(scenario: Scenario, masses: Sequence[float]) -> PairFlights:
    """The scenario's systems of each of `masses` (its canopy and phase, as `jump` builds them), one run."""
    one = tuple(pair_system(scenario, m) for m in masses)
    dy = door_distance(scenario)
    return PairFlights((one,), (one,), np.zeros(1), scenario.wind, False, scenario.dt, scenario.dt_descent, dy,
                       door_sides(dy, scenario.wind))


def pair_system(scenario: Scenario, mass: float) -> System:
    """A system of `mass` with the scenario's common canopy, leaving the aircraft as `jump`'s would."""
    return System(id=f"m{mass:g}", mass=mass, parachute=scenario.parachute, jumper_drag_area=scenario.jumper_drag_area,
                  exit_time=0.0, lateral_offset=0.0, speed=scenario.speed, altitude=scenario.altitude,
                  elevation=scenario.elevation, heading=scenario.heading, start_phase=scenario.start_phase,
                  release=scenario.release)


def door_distance(scenario: Scenario) -> float:
    """Lateral distance between a pair's doors, m: the exit width with two queues, else 0."""
    return scenario.exit_width if scenario.queues == 2 else 0.0


def measure(flights: PairFlights, pairs: np.ndarray, gaps: np.ndarray, *, criterion: str) -> np.ndarray:
    """(R, Q) what the pair ledger measures, m, for query q = (leader mass, follower mass) = pairs[q] at gaps[r, q] s.

    Every query of every run is flown at once, by the engine with the pair ledger `jump` uses
    (cluster.flight.fly): each run holds its leaders (one per leader mass and side), exiting
    together, and a follower per query and side, leaving gaps[r, q] + jitter[r] s after its
    leader. Systems do not interact, so a follower's pair is the same as in a stick of two.
    criterion: ``critical_distance`` (the ledger's crit), ``clearance`` (its clearance at the
    critical instant) or ``any_moment_separation`` (its closest approach, flown HORIZON s past
    the last exit). NaN (no line stretch in time) never passes a threshold.
    """
    runs, nq = gaps.shape
    sides = flights.sides
    lead_masses = sorted(set(int(a) for a in pairs[:, 0]))
    slot = {a: k for k, a in enumerate(lead_masses)}
    n_lead = len(lead_masses) * len(sides)
    per_run = n_lead + nq * len(sides)
    lag = gaps + flights.jitter[:, None]
    start = np.maximum(0.0, -lag.min(axis=1))  # every exit at t >= 0: the leaders leave later where a lag is < 0
    half = 0.5 * flights.dy
    systems: list[System] = []
    report = []
    for r in range(runs):
        base = len(systems)
        for si, side in enumerate(sides):
            for a in lead_masses:
                systems.append(replace(flights.leaders[r][a], id=f"r{r}L{a}s{si}", exit_time=float(start[r]),
                                       lateral_offset=side * half))
        for si, side in enumerate(sides):
            for q in range(nq):
                report.append((base + si * len(lead_masses) + slot[int(pairs[q, 0])], len(systems)))
                systems.append(replace(flights.followers[r][int(pairs[q, 1])], id=f"r{r}F{q}s{si}",
                                       exit_time=float(start[r] + lag[r, q]), lateral_offset=-side * half))
    index = np.repeat(np.arange(runs), per_run) if flights.per_run_wind else None
    engine = Engine(systems, dt=flights.dt, dt_descent=flights.dt_descent, wind=flights.wind, wind_index=index)
    ledger = Ledger(systems, runs=runs, report=np.array(report, dtype=np.int64), search="none",
                    clearance_range=np.zeros(len(report)))
    last = float((start[:, None] + np.maximum(lag, 0.0)).max())
    fly(ledger, engine, t_max=last + (HORIZON if criterion == ANY_MOMENT else LINE_STRETCH_WAIT))
    value = {CRITICAL_DISTANCE: ledger.crit, "clearance": ledger.crit_cl, ANY_MOMENT: ledger.minimum()[0]}[criterion]
    return np.asarray(value.reshape(runs, len(sides), nq).min(axis=1), dtype=float)


def minimal_gaps(flights: PairFlights, *, need: float, floor: float, objective: str = "critical") -> np.ndarray:
    """(M, M) the smallest gap >= floor (s) at which each pair of distinct masses (leader, follower) reaches `need` m.

    The first gap of the grid floor + k·GRID_STEP at which the ledger's measure reaches need
    (the grid priced a window at a time), then bisection to GAP_RESOLUTION below it, rounded up.
    """
    m = len(flights.leaders[0])
    criterion = "clearance" if objective == "clearance" else CRITICAL_DISTANCE
    pairs = np.array([(a, b) for a in range(m) for b in range(m)], dtype=np.int64)
    first = np.full(len(pairs), -1, dtype=np.int64)  # the grid index of each pair's first passing gap
    k0, top = 0, int(math.ceil((MAX_GAP - floor) / GRID_STEP))
    while (first < 0).any():
        if k0 >= top:
            raise PlanError("--margin", f"no gap up to {MAX_GAP:g} s reaches {need:.2f} m; lower the margin")
        todo = np.flatnonzero(first < 0)
        ks = np.arange(k0, min(k0 + WINDOW, top))
        grid = floor + GRID_STEP * ks
        q_pairs = np.repeat(pairs[todo], ks.size, axis=0)
        value = measure(flights, q_pairs, np.tile(grid, todo.size)[None], criterion=criterion)
        ok = (value[0] >= need).reshape(todo.size, ks.size)
        hit = ok.any(axis=1)
        first[todo[hit]] = ks[ok[hit].argmax(axis=1)]
        k0 += ks.size
    lo = floor + GRID_STEP * (first - 1)
    hi = floor + GRID_STEP * first
    while True:
        open_ = np.flatnonzero((first > 0) & (hi - lo > GAP_RESOLUTION))
        if open_.size == 0:
            break
        mid = 0.5 * (lo[open_] + hi[open_])
        safe = measure(flights, pairs[open_], mid[None], criterion=criterion)[0] >= need
        hi[open_], lo[open_] = np.where(safe, mid, hi[open_]), np.where(safe, lo[open_], mid)
    gap = np.where(first == 0, floor, round_up(hi, GAP_RESOLUTION))
    return gap.reshape(m, m)


def rounded_gaps(flights: PairFlights, gaps: np.ndarray, *, need: float, floor: float, resolution: float,
                 objective: str = "critical") -> np.ndarray:
    """(M, M) the minimal gaps rounded up to multiples of `resolution` s, each the smallest such that passes.

    Rounding the search's GAP_RESOLUTION answer up again could skip a multiple just below it that
    passes too (a threshold within a millisecond under it): that multiple is flown once and kept
    where it reaches `need`.
    """
    up = round_up(gaps, resolution)
    lower = np.round(up - resolution, 9)
    ask = np.flatnonzero(((lower >= floor - 1e-9) & (lower > gaps - GAP_RESOLUTION - 1e-9)).ravel())
    if ask.size:
        m = gaps.shape[0]
        pairs = np.array([(k // m, k % m) for k in ask], dtype=np.int64)
        criterion = "clearance" if objective == "clearance" else CRITICAL_DISTANCE
        ok = measure(flights, pairs, lower.ravel()[ask][None], criterion=criterion)[0] >= need
        flat = up.ravel().copy()
        flat[ask[ok]] = lower.ravel()[ask[ok]]
        up = flat.reshape(up.shape)
    return up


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


def round_up(gap: np.ndarray, resolution: float) -> np.ndarray:
    """Gaps (s) rounded up to multiples of `resolution` s (a hair's float error below one is not rounded up)."""
    return np.round(np.ceil(np.asarray(gap, dtype=float) / resolution - 1e-9) * resolution, 9)


def check_inputs(masses: Sequence[float], *, margin: float, min_interval: float,
                 resolution: float = JUMPMASTER_RESOLUTION) -> None:
    """The planners' common inputs, refused before any work (PlanError names the flag)."""
    if not GAP_RESOLUTION <= resolution <= 5.0:
        raise PlanError("--resolution", f"{resolution:g} must be in [{GAP_RESOLUTION:g}, 5] s")
    if not masses:
        raise PlanError("--masses", "give at least one mass, kg")
    if not (margin > 0 and math.isfinite(margin)):
        raise PlanError("--margin", f"{margin:g} must be a finite number > 0 (a multiple of the Eq. 6 distance)")
    if not (0 <= min_interval <= MAX_GAP):
        raise PlanError("--min-interval", f"{min_interval:g} must be in [0, {MAX_GAP:g}] s")
    if len(masses) > MAX_EXACT:
        raise PlanError("--masses", f"{len(masses)} systems: the exact ordering search takes at most {MAX_EXACT}")


def plan(scenario: Scenario, masses: Sequence[float], *, margin: float, min_interval: float,
         objective: str = "critical", min_clearance: float = 2.0,
         resolution: float = JUMPMASTER_RESOLUTION) -> tuple[Schedule, list[Schedule]]:
    """The planned schedule and the baselines it is compared with (fixed 0.4 s, heavy last, best fixed).

    objective "critical": each adjacent pair's critical distance ≥ margin × Eq. 6; "clearance":
    the nearest parts of the two systems at the follower's line stretch ≥ min_clearance (m).
    Every gap is the smallest meeting it, rounded up to a multiple of `resolution` s (what a
    jumpmaster can call; the order is chosen on the rounded gaps).
    """
    if objective not in ("critical", "clearance"):
        raise PlanError("--objective", f"must be critical or clearance, got {objective!r:.20}")
    if objective == "clearance" and not 0.0 <= min_clearance <= 100.0:
        raise PlanError("--min-clearance", f"{min_clearance:g} must be in [0, 100] m")
    check_inputs(masses, margin=margin, min_interval=min_interval, resolution=resolution)
    distinct = tuple(sorted(set(float(m) for m in masses)))
    flights = nominal_pairs(scenario, distinct)
    idx = {m: k for k, m in enumerate(distinct)}
    labels = [idx[float(m)] for m in masses]
    need = margin * safety_distance_eq6(leader=scenario.parachute, follower=scenario.parachute) \
        if objective == "critical" else min_clearance
    fine = minimal_gaps(flights, need=need, floor=min_interval, objective=objective)
    cost = rounded_gaps(flights, fine, need=need, floor=min_interval, resolution=resolution, objective=objective)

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
    best_fixed = schedule(f"best safe fixed interval ({width:g} s)", b_order, [width] * (len(masses) - 1))
    return planned, [fixed, postpone, best_fixed]


def stick_for(scenario: Scenario, schedule: Schedule) -> list[System]:
    """The systems of a schedule, ready to re-simulate from scratch (the scenario's common canopy)."""
    return build_stick(scenario, masses=schedule.order, exit_times=schedule.exit_times,
                       parachutes=[scenario.parachute] * len(schedule.order))
