"""The planner under uncertainty: gaps that keep each adjacent pair's P(breach) at or below a target.

The deterministic planner's principle, run by run: systems do not interact and the air is
steady, so a system's flight relative to its own exit is the same whenever it jumps, and the
pair (leader a, follower b) at gap g is priced from two solo flights. For run i (seeded
SeedSequence([S, i]) as in the Monte Carlo, the leader taking the draws of stick slot 0 and
the follower those of slot 1, the run's wind shared) the follower leaves g + e_b − e_a after
the leader (e: the exit-time jitters). Its closest approach d_i(g) over the follower's samples,
its exit instant and its line stretch (the leader placed by cubic Hermite) gives the smallest
gap g_i* from which run i stays beyond margin × Eq. 6; P(breach at g) is the fraction of runs
with g_i* > g, and the planned gap the smallest whose Wilson 95 % upper bound is at or below the
target (so the true probability is below it with 97.5 % confidence). The same runs price every
candidate gap and every pair (common random numbers),
so the comparison between gaps is not noise. The planned stick is then checked by a full Monte
Carlo of its own (independent draws), whose P(breach) per pair the output reports.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from para_sim_ros.cluster.dispersion import Dispersion, draw, heights
from para_sim_ros.cluster.montecarlo import Z95, wilson
from para_sim_ros.cluster.pairs import safety_distance_eq6
from para_sim_ros.cluster.planner import GAP_RESOLUTION, MAX_GAP, PlanError, Schedule, best_order, check_inputs
from para_sim_ros.physics import wind as air
from para_sim_ros.physics.dynamics import INFLATING, LANDED
from para_sim_ros.physics.interpolation import hermite
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.run import simulate
from para_sim_ros.physics.systems import track_axes

#: How long after the follower's exit the pair is watched, s: the interactions of a stick are
#: over within seconds of the last opening (the check Monte Carlo covers the whole descent).
HORIZON = 60.0
#: Runs priced together in one engine (bounds memory: runs × 2 slots × masses trajectories).
CHUNK = 200
#: Bisection steps on each run's gap (2^-16 of the bracket: below GAP_RESOLUTION).
BISECTIONS = 16


@dataclass(frozen=True)
class Solo:
    """Solo flights from exit at t = 0 of runs × (slot 0, slot 1) × distinct masses, on one time grid.

    t (K,) s; pos, vel (K, R, 2, M, 3) m and m/s over the ground; airborne (K, R, 2, M);
    t2 (R, 2, M) line-stretch time s and p2 (R, 2, M, 3) position there; jitter (R,) e_b − e_a s;
    ground (R, 3) the aircraft's ground velocity m/s.
    """

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    airborne: np.ndarray
    t2: np.ndarray
    p2: np.ndarray
    jitter: np.ndarray
    ground: np.ndarray


def fly_solo(scenario: Scenario, dispersion: Dispersion, masses: Sequence[float], *, seed: int,
             runs: range) -> Solo:
    """The solo flights of runs `runs` for every distinct mass in both slots."""
    m = len(masses)
    systems, tables, jitter, ground = [], [], [], []
    along, _ = track_axes(scenario.heading)
    pair = replace(scenario, masses=(masses[0], masses[0]), exit_times=(0.0, 0.0),
                   parachutes=(scenario.parachute, scenario.parachute))
    for i in runs:
        per_mass = [draw(replace(pair, masses=(mass, mass)), dispersion, seed=seed, index=i) for mass in masses]
        d0 = per_mass[0]
        jitter.append(d0.systems[1].exit_time - d0.systems[0].exit_time)
        tables.append(d0.wind)
        ground.append(np.append(air.ground_velocity(d0.wind, speed=scenario.speed, along=along, z=scenario.altitude),
                                0.0))
        for slot in (0, 1):
            for d in per_mass:
                systems.append(replace(d.systems[slot], exit_time=0.0, lateral_offset=0.0, release=(0.0, 0.0)))
    r = len(runs)
    wind = air.stack(tables, heights(scenario, dispersion))
    index = None if wind is None else np.repeat(np.arange(r), 2 * m)
    run = simulate(systems, dt=scenario.dt, dt_descent=scenario.dt_descent, t_max=HORIZON + MAX_GAP + 2.0,
                   wind=wind, wind_index=index)
    tr = run.path()
    shape = (tr.t.size, r, 2, m)
    pos = np.stack([tr.x, tr.y, tr.z], axis=-1).reshape(*shape, 3)
    vel = np.stack([tr.vx, tr.vy, tr.vz], axis=-1).reshape(*shape, 3)
    t2 = run.summary.line_stretch_time.reshape(r, 2, m)
    p2 = np.full((r * 2 * m, 3), np.nan)
    for ev in run.events:
        if ev.phase == INFLATING and ev.time == run.summary.line_stretch_time[ev.jumper]:
            p2[ev.jumper] = ev.position
    airborne = ((tr.phase > 0) & (tr.phase < LANDED)).reshape(shape)
    return Solo(tr.t, pos, vel, airborne, t2, p2.reshape(r, 2, m, 3),
                np.array(jitter), np.array(ground))


def closest(solo: Solo, a: int, b: int, gaps: np.ndarray, dy: float, left: np.ndarray) -> np.ndarray:
    """(R,) closest approach, m, of leader mass a (slot 0) and follower mass b (slot 1) at gap gaps[i].

    Evaluated at the follower's samples from its exit (its first) to HORIZON and at its line
    stretch, the leader placed by cubic Hermite at the same instant; both door sides (±dy).
    """
    t = solo.t
    lag = gaps + solo.jitter  # the follower's exit, s after the leader's
    keep = t <= HORIZON
    tau = np.concatenate([t[keep][:, None] * np.ones((1, lag.size)), solo.t2[None, :, 1, b]], axis=0)  # (K', R)
    fol = np.concatenate([solo.pos[keep][:, :, 1, b], solo.p2[None, :, 1, b]], axis=0)
    fol_air = np.concatenate([solo.airborne[keep][:, :, 1, b], np.isfinite(solo.t2[None, :, 1, b])], axis=0)
    tl = tau + lag[None, :]
    k = np.clip(np.searchsorted(t, tl) - 1, 0, t.size - 2)
    cols = np.broadcast_to(np.arange(lag.size), k.shape)
    lead, _ = hermite(tl, t[k], solo.pos[k, cols, 0, a], solo.vel[k, cols, 0, a], t[k + 1],
                      solo.pos[k + 1, cols, 0, a], solo.vel[k + 1, cols, 0, a])
    lead_air = solo.airborne[k + 1, cols, 0, a] & (tl <= t[-1])
    rel = lead - fol - (solo.ground * lag[:, None])[None]
    best = np.full(lag.size, np.inf)
    for side in (1.0, -1.0):
        d = np.linalg.norm(rel - side * dy * left[None, None, :], axis=-1)
        d = np.where(fol_air & lead_air, d, np.inf)
        best = np.minimum(best, d.min(axis=0))
    return best


def gap_needed(solo: Solo, a: int, b: int, *, need: float, dy: float, left: np.ndarray, floor: float) -> np.ndarray:
    """(R,) each run's smallest gap (s, ≥ floor) beyond which the pair stays at or beyond `need` m."""
    r = solo.jitter.size
    lo, hi = np.full(r, floor), np.full(r, floor + 1.0)
    ok_lo = closest(solo, a, b, lo, dy, left) >= need
    while True:
        bad = closest(solo, a, b, hi, dy, left) < need
        if not bad.any():
            break
        if hi.max() >= MAX_GAP:
            raise PlanError("--probability", f"no gap up to {MAX_GAP:g} s keeps a run beyond {need:.2f} m")
        hi = np.where(bad, np.minimum(2.0 * hi - floor, MAX_GAP), hi)
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        safe = closest(solo, a, b, mid, dy, left) >= need
        hi, lo = np.where(safe, mid, hi), np.where(safe, lo, mid)
    return np.where(ok_lo, floor, hi)


def breaches_allowed(runs: int, probability: float) -> int:
    """The most pricing runs that may breach at a gap so that the Wilson 95 % upper bound stays <= probability.

    So the planned gaps keep the true P(breach) at or below the target with 97.5 % confidence
    (one-sided), not merely its point estimate. Raises PlanError if `runs` cannot show it at all.
    """
    if wilson(0, runs)[1] > probability:
        need = math.ceil(Z95 ** 2 * (1.0 - probability) / probability)
        raise PlanError("--runs", f"{runs} runs cannot show P(breach) <= {probability:g} at 95 % confidence; "
                        f"give at least {need}")
    k = 0
    while k < runs and wilson(k + 1, runs)[1] <= probability:
        k += 1
    return k


def risk_plan(scenario: Scenario, masses: Sequence[float], dispersion: Dispersion, *, probability: float,
              margin: float, min_interval: float, runs: int, seed: int) -> tuple[Schedule, np.ndarray]:
    """The order and gaps that keep every adjacent pair's P(breach) ≤ probability; and the gap matrix (s).

    Returns the schedule and cost[a, b], the gap needed between distinct masses a then b.
    """
    if not 0.0 < probability < 1.0:
        raise PlanError("--probability", f"expected a probability in (0, 1), got {probability:g}")
    if not 1 <= runs <= 100_000:
        raise PlanError("--runs", f"expected a whole number in [1, 100000], got {runs}")
    check_inputs(masses, margin=margin, min_interval=min_interval)
    breaches_allowed(runs, probability)  # enough runs to show the target at all
    distinct = tuple(sorted(set(float(m) for m in masses)))
    need = margin * safety_distance_eq6(leader=scenario.parachute, follower=scenario.parachute)
    dy = scenario.exit_width if scenario.queues == 2 else 0.0
    _, left = track_axes(scenario.heading)
    left3 = np.append(left, 0.0)
    md = len(distinct)
    stars = np.zeros((md, md, runs))
    for start in range(0, runs, CHUNK):
        solo = fly_solo(scenario, dispersion, distinct, seed=seed, runs=range(start, min(start + CHUNK, runs)))
        for a in range(md):
            for b in range(md):
                stars[a, b, start:start + solo.jitter.size] = gap_needed(solo, a, b, need=need, dy=dy, left=left3,
                                                                         floor=min_interval)
    allowed = breaches_allowed(runs, probability)
    srt = np.sort(stars, axis=2)
    cost = srt[:, :, runs - 1 - allowed]
    cost = np.ceil(np.maximum(cost, min_interval) / GAP_RESOLUTION - 1e-9) * GAP_RESOLUTION
    idx = {mass: k for k, mass in enumerate(distinct)}
    labels = [idx[float(mass)] for mass in masses]
    order = best_order(cost, labels)
    gaps = [cost[labels[p], labels[q]] for p, q in zip(order, order[1:], strict=False)]
    times = np.concatenate([[0.0], np.cumsum(gaps)]).round(6)
    name = f"P(breach) <= {probability:g} per pair"
    return Schedule(name, tuple(float(masses[k]) for k in order), tuple(float(x) for x in times)), cost
