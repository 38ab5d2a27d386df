"""The safety criteria: each named once, judged from the pair ledger's numbers, and the verdict every page opens with.

A pair (leader = the earlier exit, follower) is judged by four criteria, each with a stable
name used in every output (`jump`, `analyze`, the monitor, `live`, `montecarlo`, `plan`):

- ``critical_distance`` — the paper's criterion (§4 and conclusion 3): the separation of the
  two jumpers at the follower's line stretch t2 (the "critical distance") against the Eq. 6
  safety distance S = D0/2 + L0. The verdict of record.
- ``deployed_separation`` — the design card's "whenever a separation falls below the Eq. 6
  threshold", made meaningful: the separation below Eq. 6 at any moment *from the follower's
  line stretch on*. Before it the follower's lines are not out, Eq. 6's L0 does not exist yet,
  and a stick leaving at 0.4 s is always inside Eq. 6 at the door (3–5 m apart). It contains
  the paper's instant, so a pair failing ``critical_distance`` fails it too.
- ``any_moment_separation`` — the raw one, kept: below Eq. 6 at any moment both are in the
  air, the exit included (every adjacent pair of a stick whose exits are closer than Eq. 6).
- ``near_contact`` — the physical clearance of the parts (jumper, lines, canopy disc;
  cluster.clearance) at or below a margin (CONTACT_MARGIN, 0 m: contact). Not in the paper:
  its §4 discusses collisions but judges by distance; this is the geometry the model draws.

Every number comes from one place, the pair ledger (cluster.ledger): its critical distance,
its closest approach from the critical instant on, its closest approach, its clearance. This
module only compares them with their thresholds and counts, so every page says the same.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from para_sim_ros.physics.units import SI, Display

CRITICAL_DISTANCE = "critical_distance"
DEPLOYED_SEPARATION = "deployed_separation"
ANY_MOMENT = "any_moment_separation"
NEAR_CONTACT = "near_contact"
#: The criterion a verdict is given by unless another is asked for: the paper's.
PRIMARY = CRITICAL_DISTANCE
#: A pair field: true where some moments of the pair's flight were not observed (a monitor's
#: missed ticks). Its values were measured across them: a failure is still one, a pass is not judged.
UNSEEN = "unseen_moments"
#: The parts' clearance at or below which a pair is in near contact, m: 0 (contact), the
#: monitor's default `monitor.clearance_threshold` (physics/registry.py).
CONTACT_MARGIN = 0.0


@dataclass(frozen=True)
class Criterion:
    """One criterion: its name, a phrase for a sentence, where it comes from, and the pair fields it reads."""

    name: str
    phrase: str
    source: str
    short: str  # the verdict line's note in brackets
    value: str  # the pair's field judged (m)
    threshold: str | None  # the pair's field it is judged against (m); None: the margin


CRITERIA: dict[str, Criterion] = {c.name: c for c in (
    Criterion(CRITICAL_DISTANCE, "the critical distance at the follower's line stretch against Eq. 6",
              "paper §4, conclusion 3; Eq. 6", "the paper's criterion", "critical_distance",
              "safety_distance"),
    Criterion(DEPLOYED_SEPARATION, "the separation from the follower's line stretch on against Eq. 6",
              "design card: a separation below Eq. 6 (paper Eq. 6), once both systems are deployed",
              "Eq. 6 from the follower's line stretch on", "deployed_min_distance", "safety_distance"),
    Criterion(ANY_MOMENT, "the separation at any moment in the air, exit included, against Eq. 6",
              "design card, raw: every moment both are airborne (paper Eq. 6)", "Eq. 6 at any moment, exit included",
              "min_distance", "safety_distance"),
    Criterion(NEAR_CONTACT, "the clearance of the parts (jumper, lines, canopy) against the contact margin",
              "the model's geometry (cluster.clearance); not a criterion of the paper", "the parts' clearance",
              "clearance", None),
)}


def _number(v: Any) -> float | None:
    """A finite float, or None (a value the pair never had: a follower that never stretched its lines)."""
    return float(v) if isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v) else None


def judge(pair: Mapping[str, Any], criterion: str, *, margin: float = CONTACT_MARGIN) -> bool | None:
    """Whether the pair fails the criterion (True), passes it (False), or cannot be judged (None)."""
    c = CRITERIA[criterion]
    value = _number(pair.get(c.value))
    limit = margin if c.threshold is None else _number(pair.get(c.threshold))
    if value is None or limit is None:
        return None
    fails = value <= limit if c.threshold is None else value < limit
    return True if fails else (None if pair.get(UNSEEN) else False)


def pair_criteria(pair: Mapping[str, Any], *, margin: float = CONTACT_MARGIN) -> dict[str, bool | None]:
    """{criterion: whether the pair fails it (None: not judged)} for every criterion."""
    return {name: judge(pair, name, margin=margin) for name in CRITERIA}


def _severity(pair: Mapping[str, Any], c: Criterion) -> float:
    """How deep a pair is into the criterion: value over threshold (distances), or the clearance itself."""
    value = _number(pair.get(c.value))
    if value is None:
        return math.inf
    if c.threshold is None:
        return value
    limit = _number(pair.get(c.threshold))
    return value / limit if limit else math.inf


def verdict(pairs: Sequence[Mapping[str, Any]], *, criterion: str = PRIMARY, margin: float = CONTACT_MARGIN,
            observed: bool = True) -> dict[str, Any]:
    """The one verdict over the pairs (adjacent pairs within each stick): JSON-ready.

    {criterion, safe (True; False if any pair fails; None if none fails but some could not be
    judged), pairs, judged, failing, failing_pairs [[leader, follower]], worst {leader,
    follower, value, threshold}: the failing pair deepest in (or, if none fails, the nearest
    to failing)}. observed False: the stick itself was never seen (a monitor that had no valid
    scenario, or was fed no tick): nothing passes, safe is None.
    """
    c = CRITERIA[criterion]
    judged = [(p, judge(p, criterion, margin=margin)) for p in pairs]
    failing = [p for p, f in judged if f]
    open_ = sum(1 for _, f in judged if f is None)
    ranked = sorted((p for p, f in judged if f is not None), key=lambda p: _severity(p, c))
    worst = ranked[0] if ranked else None
    return {"criterion": criterion, "safe": False if failing else (None if open_ or not observed else True),
            "pairs": len(pairs), "judged": len(pairs) - open_, "failing": len(failing),
            "failing_pairs": [[p["leader"], p["follower"]] for p in failing],
            "worst": None if worst is None else {
                "leader": worst["leader"], "follower": worst["follower"], "value": _number(worst.get(c.value)),
                "threshold": _number(margin if c.threshold is None else worst.get(c.threshold))},
            "margin": margin if c.threshold is None else None}


def verdicts(pairs: Sequence[Mapping[str, Any]], *, margin: float = CONTACT_MARGIN,
             observed: bool = True) -> dict[str, dict[str, Any]]:
    """The verdict by every criterion, the primary first."""
    return {name: verdict(pairs, criterion=name, margin=margin, observed=observed) for name in CRITERIA}


def with_criteria(pairs: Sequence[Mapping[str, Any]], *, margin: float = CONTACT_MARGIN) -> list[dict[str, Any]]:
    """Each pair's fields and, under `fails`, whether it fails each criterion (JSON-ready)."""
    return [{**p, "fails": pair_criteria(p, margin=margin)} for p in pairs]


def headline(v: Mapping[str, Any], *, what: str = "adjacent pairs", display: Display = SI) -> str:
    """The verdict's one line: safe or not, by which criterion, how many pairs fail, the worst with its number.

    display: the units its distances are written in (physics/units.py; default SI, metres).
    """
    c = CRITERIA[v["criterion"]]
    m = display.unit("m")
    state = {True: "SAFE", False: "UNSAFE", None: "NOT JUDGED"}[v["safe"]]
    text = f"{state} by {c.name} ({c.short}): "
    w = v["worst"]
    if v["pairs"] == 0:
        return text + (f"no {what} to judge" if v["safe"] is not None else "the stick was never seen")
    cmp, ok = ("<=", ">") if c.threshold is None else ("<", ">=")
    if w is not None:
        value, limit = display.value(w["value"], "m"), display.value(w["threshold"], "m")
        digits = 2 if f"{value:.2f}" != f"{limit:.2f}" else 4  # never "13.85 m < 13.85 m"
        near = (f"{w['leader']}-{w['follower']} {value:.{digits}f} {m} {cmp if v['failing'] else ok} "
                f"{limit:.{digits}f} {m}")
    if v["failing"]:
        return text + f"{v['failing']} of {v['pairs']} {what} fail; worst {near}"
    if v["safe"] is None:
        return text + f"none of {v['judged']} judged fails, {v['pairs'] - v['judged']} could not be judged" + (
            f"; nearest {near}" if w is not None else "")
    return text + f"all {v['pairs']} {what} pass; nearest {near}"


def table(all_verdicts: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """A Markdown table of every criterion's verdict (one row each)."""
    rows = ["| criterion | verdict | pairs failing | worst pair | value m | threshold m |", "|---|---|---|---|---|---|"]
    for name, v in all_verdicts.items():
        w = v["worst"]
        state = {True: "safe", False: "**unsafe**", None: "not judged"}[v["safe"]]
        pair = "-" if w is None else f"{w['leader']}-{w['follower']}"
        value = "-" if w is None or w["value"] is None else f"{w['value']:.2f}"
        thr = "-" if w is None or w["threshold"] is None else f"{w['threshold']:.2f}"
        rows.append(f"| `{name}` | {state} | {v['failing']} of {v['pairs']} | {pair} | {value} | {thr} |")
    return rows
