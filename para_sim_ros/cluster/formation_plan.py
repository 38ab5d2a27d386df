"""`plan --formation`: the smallest spacing of a formation's pattern that keeps its sticks apart.

One spacing of ``formation.pattern`` (in_trail, step_up or lateral) is searched, the others
fixed. A spacing is *safe* when every pair of systems from different aircraft stays beyond
margin × its Eq. 6 distance over the whole descent (deterministic), or, with a dispersion,
when no pair of aircraft has P(a cross-stick pair closer than Eq. 6) above the target (a Monte
Carlo of `runs` drops seeded alike at every spacing: common random numbers, so P changes with
the spacing and not with the draws).

Safety need not be monotone in the spacing (a trail element can fly into the canopies ahead
at one spacing and past them at a larger one), so the search scans a grid first and takes the
smallest grid value from which every larger grid value is safe, then bisects between it and
the unsafe grid value below it to `tolerance`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from para_sim_ros.cluster.pairs import MAX_CROSS_PAIRS
from para_sim_ros.errors import ConfigError
from para_sim_ros.physics.parameters import Scenario

#: The spacings a formation plan searches, and the pattern parameter each is.
SPACINGS = {"in_trail": "formation.pattern.in_trail", "step_up": "formation.pattern.step_up",
            "lateral": "formation.pattern.lateral"}
#: Grid values scanned before the bisection (the largest is --max).
GRID = 8
#: The bisection stops when the safe and unsafe values are this close, m.
TOLERANCE = 0.5

Check = Callable[[Scenario], tuple[bool, dict[str, Any]]]


@dataclass
class SpacingPlan:
    """The search's answer: the smallest safe value (None: none up to `high`) and every value tried."""

    spacing: str
    value: float | None
    high: float
    worst: dict[str, Any] | None
    tried: list[dict[str, Any]] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {"spacing": self.spacing, "value": self.value, "max": self.high, "worst_at_value": self.worst,
                "tried": sorted(self.tried, key=lambda r: r["value"])}


def with_spacing(scenario: Scenario, spacing: str, value: float) -> Scenario:
    """The scenario with one pattern spacing set (validated like any parameter)."""
    return Scenario.from_values({**scenario.values, SPACINGS[spacing]: value})


def deterministic_check(scenario: Scenario, *, margin: float) -> Check:
    """Safe when every cross-stick pair's closest approach is at least margin × its Eq. 6 distance.

    Refused (ConfigError) for a formation whose cross pairs are too many to follow one by one.
    """
    from para_sim_ros.cluster.jump import jump_result

    n = scenario.systems
    n_cross = (n * n - sum(a.count ** 2 for a in scenario.formation)) // 2
    if n_cross > MAX_CROSS_PAIRS:
        raise ConfigError("--formation", f"{n_cross:,} cross-stick pairs: a deterministic plan follows at most "
                          f"{MAX_CROSS_PAIRS:,} one by one (plan to a probability with --dispersion, or fewer jumpers)")

    def check(sc: Scenario) -> tuple[bool, dict[str, Any]]:
        result, _ = jump_result(sc)
        rows = [r["closest"] for r in result["formation"]["aircraft_pairs"] if r["closest"]]
        if not rows:
            return True, {}
        worst = min(rows, key=lambda c: c["distance"] / c["safety_distance"])
        return bool(worst["distance"] >= margin * worst["safety_distance"]), {
            "pair": f"{worst['leader']}-{worst['follower']}", "distance": worst["distance"],
            "needed": margin * worst["safety_distance"], "time": worst["time"]}
    return check


def probability_check(*, dispersion: Any, probability: float, runs: int, seed: int, workers: int) -> Check:
    """Safe when no pair of aircraft has P(a cross pair closer than Eq. 6) above `probability` in `runs` drops."""
    from para_sim_ros.cluster.montecarlo import StudyLost, aircraft_pairs, run_study
    from para_sim_ros.cluster.schedule import build_stick

    def check(sc: Scenario) -> tuple[bool, dict[str, Any]]:
        study = run_study(sc, dispersion, runs=runs, seed=seed, batch=64, workers=workers)
        if study.interrupted or study.lost:  # fewer runs than asked check nothing
            raise KeyboardInterrupt if study.interrupted else StudyLost(f"the plan's study {study.lost}")
        ok = ~study.runs.failed
        p = study.runs.cross_breach[ok].mean(axis=0) if ok.any() else np.ones(study.runs.cross_breach.shape[1])
        if not p.size:
            return True, {}
        q = int(np.argmax(p))
        a, b = aircraft_pairs(build_stick(sc))[q]
        return bool(p[q] <= probability), {"aircraft": [a, b], "p_breach": float(p[q]), "runs": int(ok.sum())}
    return check


def smallest_spacing(scenario: Scenario, *, spacing: str, high: float, check: Check,
                     progress: Callable[[float, str], None] | None = None,
                     tolerance: float = TOLERANCE) -> SpacingPlan:
    """The smallest value of `spacing` in [low, high] from which the formation is safe (see the module)."""
    if spacing not in SPACINGS:
        raise ConfigError("--formation", f"{spacing!r} is not one of {', '.join(SPACINGS)}")
    if not scenario.formation or not scenario.values["formation.pattern.elements"]:
        raise ConfigError("--formation", "plans a formation given as a pattern (formation.pattern.elements >= 1)")
    low = 0.0
    if not (np.isfinite(high) and high > low):
        raise ConfigError("--max", f"{high:g} m: expected a spacing above {low:g} m")
    with_spacing(scenario, spacing, high)  # --max itself must be a valid value
    plan = SpacingPlan(spacing=spacing, value=None, high=high, worst=None)
    seen: dict[float, tuple[bool, dict[str, Any]]] = {}
    total = GRID + int(np.ceil(np.log2(max((high - low) / GRID / tolerance, 1.0))))

    def safe(value: float) -> bool:
        if value not in seen:
            try:
                ok, worst = check(with_spacing(scenario, spacing, value))
            except ConfigError as exc:  # aircraft on top of each other at this spacing: not a formation
                ok, worst = False, {"refused": str(exc)}
            seen[value] = (ok, worst)
            plan.tried.append({"value": value, "safe": ok, "worst": worst})
            if progress is not None:
                progress(min(len(seen) / total, 1.0), f"{spacing} {value:.1f} m {'safe' if ok else 'unsafe'}")
        return seen[value][0]

    grid = [low + (high - low) * k / (GRID - 1) for k in range(GRID)]
    verdicts = [safe(v) for v in reversed(grid)][::-1]
    if not verdicts[-1]:
        return plan
    k = len(grid) - 1
    while k > 0 and verdicts[k - 1]:
        k -= 1
    if k == 0:
        plan.value, plan.worst = grid[0], seen[grid[0]][1]
        return plan
    lo, hi = grid[k - 1], grid[k]
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if safe(mid) else (mid, hi)
    plan.value, plan.worst = hi, seen[hi][1]
    return plan
