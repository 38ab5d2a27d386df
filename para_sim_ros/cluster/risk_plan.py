"""The planner under uncertainty: gaps that keep each adjacent pair's P(breach) at or below a target.

The deterministic planner's principle, run by run: systems do not interact, so the pair
(leader a, follower b) at gap g is a stick of two leaving g apart, priced by the pair ledger
`jump` uses (planner.measure). For run i (seeded SeedSequence([S, i]) as in the Monte Carlo,
the leader taking the draws of stick slot 0 and the follower those of slot 1, the run's wind
shared) the follower leaves g + e_b − e_a after the leader (e: the exit-time jitters). The
smallest gap g_i* from which run i stays beyond margin × Eq. 6 by the chosen criterion (the
closest approach, any_moment_separation, or the paper's critical_distance) is found by
bisection, every run and pair flown together at each step; P(breach at g) is the fraction of
runs with g_i* > g, and the planned gap the smallest whose Wilson 95 % upper bound is at or
below the target (so the true probability is below it with 97.5 % confidence). The same runs
price every candidate gap and every pair (common random numbers), so the comparison between
gaps is not noise. The planned stick is then checked by a full Monte Carlo of its own
(independent draws), whose P(breach) per pair the output reports.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from para_sim_ros.cluster.criteria import ANY_MOMENT, CRITICAL_DISTANCE
from para_sim_ros.cluster.dispersion import Dispersion, draw, heights
from para_sim_ros.cluster.montecarlo import MAX_BATCH_SYSTEMS, Z95, wilson
from para_sim_ros.cluster.pairs import safety_distance_eq6
from para_sim_ros.cluster.planner import (
    GAP_RESOLUTION,
    JUMPMASTER_RESOLUTION,
    MAX_GAP,
    PairFlights,
    PlanError,
    Schedule,
    best_order,
    check_inputs,
    door_distance,
    door_sides,
    measure,
    round_up,
)
from para_sim_ros.physics import wind as air
from para_sim_ros.physics.parameters import Scenario

#: Runs priced together in one flight, at most (fewer where runs × sides × (masses + masses²) systems would
#: pass the Monte Carlo's MAX_BATCH_SYSTEMS: what one engine flies in memory).
CHUNK = 200
#: Bisection steps on each run's gap, at most: it stops once every bracket is within GAP_RESOLUTION.
BISECTIONS = 24
#: The criteria a plan under uncertainty can be priced by (cluster/criteria.py).
PRICED_BY = (ANY_MOMENT, CRITICAL_DISTANCE)


def drawn_pairs(scenario: Scenario, dispersion: Dispersion, masses: Sequence[float], *, seed: int,
                runs: range) -> PairFlights:
    """Runs `runs`' systems of each distinct mass in the leader's and the follower's slot, their jitters and winds."""
    pair = replace(scenario, masses=(masses[0], masses[0]), exit_times=(0.0, 0.0),
                   parachutes=(scenario.parachute, scenario.parachute))
    leaders, followers, jitter, tables = [], [], [], []
    for i in runs:
        per_mass = [draw(replace(pair, masses=(mass, mass)), dispersion, seed=seed, index=i) for mass in masses]
        d0 = per_mass[0]
        jitter.append(d0.systems[1].exit_time - d0.systems[0].exit_time)
        tables.append(d0.wind)
        leaders.append(tuple(replace(d.systems[0], release=(0.0, 0.0)) for d in per_mass))
        followers.append(tuple(replace(d.systems[1], release=(0.0, 0.0)) for d in per_mass))
    wind = air.stack(tables, heights(scenario, dispersion))
    dy = door_distance(scenario)
    return PairFlights(tuple(leaders), tuple(followers), np.array(jitter), wind, wind is not None, scenario.dt,
                       scenario.dt_descent, dy, door_sides(dy, wind))


def gap_needed(flights: PairFlights, pairs: np.ndarray, *, need: float, floor: float,
               criterion: str = ANY_MOMENT) -> np.ndarray:
    """(R, Q) each run's smallest gap (s, ≥ floor) from which pairs[q] (leader, follower mass) stays beyond `need` m."""
    shape = (flights.jitter.size, len(pairs))

    def safe(gaps: np.ndarray) -> np.ndarray:
        return np.asarray(measure(flights, pairs, gaps, criterion=criterion) >= need)

    lo, hi = np.full(shape, floor), np.full(shape, floor + 1.0)
    ok_lo = safe(lo)
    while True:
        bad = ~safe(hi)
        if not bad.any():
            break
        if hi.max() >= MAX_GAP:
            raise PlanError("--probability", f"no gap up to {MAX_GAP:g} s keeps a run beyond {need:.2f} m")
        lo = np.where(bad, hi, lo)  # a gap that breaches bounds the answer from below
        hi = np.where(bad, np.minimum(2.0 * hi - floor, MAX_GAP), hi)
    for _ in range(BISECTIONS):
        if (hi - lo).max() <= GAP_RESOLUTION:
            break
        mid = 0.5 * (lo + hi)
        ok = safe(mid)
        hi, lo = np.where(ok, mid, hi), np.where(ok, lo, mid)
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
              margin: float, min_interval: float, runs: int, seed: int,
              criterion: str = ANY_MOMENT, resolution: float = JUMPMASTER_RESOLUTION) -> tuple[Schedule, np.ndarray]:
    """The order and gaps that keep every adjacent pair's P(breach by `criterion`) ≤ probability; the gap matrix (s).

    Returns the schedule and cost[a, b], the gap needed between distinct masses a then b,
    rounded up to a multiple of `resolution` s (what a jumpmaster can call).
    """
    if criterion not in PRICED_BY:
        raise PlanError("--criterion", f"must be one of {', '.join(PRICED_BY)}")
    if not 0.0 < probability < 1.0:
        raise PlanError("--probability", f"expected a probability in (0, 1), got {probability:g}")
    if not 1 <= runs <= 100_000:
        raise PlanError("--runs", f"expected a whole number in [1, 100000], got {runs}")
    check_inputs(masses, margin=margin, min_interval=min_interval, resolution=resolution)
    breaches_allowed(runs, probability)  # enough runs to show the target at all
    distinct = tuple(sorted(set(float(m) for m in masses)))
    need = margin * safety_distance_eq6(leader=scenario.parachute, follower=scenario.parachute)
    md = len(distinct)
    pairs = np.array([(a, b) for a in range(md) for b in range(md)], dtype=np.int64)
    stars = np.zeros((runs, md * md))
    per_run = 2 * (md + md * md)  # both doors at most
    chunk = max(1, min(CHUNK, MAX_BATCH_SYSTEMS // per_run))
    for start in range(0, runs, chunk):
        flights = drawn_pairs(scenario, dispersion, distinct, seed=seed, runs=range(start, min(start + chunk, runs)))
        stars[start:start + flights.jitter.size] = gap_needed(flights, pairs, need=need, floor=min_interval,
                                                             criterion=criterion)
    allowed = breaches_allowed(runs, probability)
    cost = np.sort(stars, axis=0)[runs - 1 - allowed].reshape(md, md)
    cost = round_up(np.maximum(cost, min_interval), resolution)
    idx = {mass: k for k, mass in enumerate(distinct)}
    labels = [idx[float(mass)] for mass in masses]
    order = best_order(cost, labels)
    gaps = [cost[labels[p], labels[q]] for p, q in zip(order, order[1:], strict=False)]
    times = np.concatenate([[0.0], np.cumsum(gaps)]).round(6)
    name = f"P(breach) <= {probability:g} per pair"
    return Schedule(name, tuple(float(masses[k]) for k in order), tuple(float(x) for x in times)), cost
