"""A formation's interactions across sticks: per pair of aircraft, the closest cross pair and the breaches.

Within a stick the report is the paper's (adjacent pairs, the critical distance at line
stretch, Eq. 6); across sticks nobody is anyone's planned follower, so what matters is how
close any two systems of two aircraft came, when, in what phase each was, how near their
parts came, and which pairs came inside their own Eq. 6 distance (leader = the earlier exit).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from para_sim_ros.cluster.pairs import Breach, PairReport
from para_sim_ros.physics.engine import Summary, finite_or_none
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.systems import System


def split_reports(systems: Sequence[System], reports: Sequence[PairReport]) -> tuple[list[PairReport],
                                                                                       list[PairReport]]:
    """(within-stick, cross-stick) reports, by the aircraft of each pair's two systems."""
    plane = {s.id: s.aircraft for s in systems}
    within = [r for r in reports if plane[r.leader] == plane[r.follower]]
    cross = [r for r in reports if plane[r.leader] != plane[r.follower]]
    return within, cross


def aircraft_pairs(systems: Sequence[System], cross: Sequence[PairReport], breaches: Sequence[Breach],
                   summary: Summary) -> list[dict[str, Any]]:
    """One row per pair of aircraft: its closest cross pair (with each one's phase then) and its breaches.

    `cross` empty (a formation of more than pairs.MAX_CROSS_PAIRS cross pairs is not followed
    pair by pair): each row says ``followed: false`` and has only the breaches, which the
    all-pair search finds whatever the size.
    """
    index = {s.id: k for k, s in enumerate(systems)}
    plane = {s.id: s.aircraft for s in systems}
    planes = list(dict.fromkeys(s.aircraft for s in systems))
    rank = {a: i for i, a in enumerate(planes)}

    def key(a: str, b: str) -> tuple[str, str]:
        return (a, b) if rank[a] < rank[b] else (b, a)

    mine: dict[tuple[str, str], list[PairReport]] = {}
    for r in cross:
        mine.setdefault(key(plane[r.leader], plane[r.follower]), []).append(r)
    spans: dict[tuple[str, str], list[Breach]] = {}
    for x in breaches:
        if plane[x.leader] != plane[x.follower]:
            spans.setdefault(key(plane[x.leader], plane[x.follower]), []).append(x)
    out = []
    for i, a in enumerate(planes):
        for b in planes[i + 1:]:
            rows, hits = mine.get((a, b), []), spans.get((a, b), [])
            row: dict[str, Any] = {"aircraft": [a, b], "followed": bool(cross), "pairs": len(rows),
                                   "breaching_pairs": len({(x.leader, x.follower) for x in hits}),
                                   "breach_spans": len(hits), "closest": None}
            if hits:
                row["deepest_breach"] = min(hits, key=lambda x: x.min_distance - x.threshold).as_dict()
            near = [r for r in rows if r.min_distance == r.min_distance]  # NaN: never both in the air
            if near:
                r = min(near, key=lambda r: r.min_distance)
                t = r.min_distance_time
                row["closest"] = {
                    "leader": r.leader, "follower": r.follower, "distance": finite_or_none(r.min_distance),
                    "time": finite_or_none(t), "safety_distance": finite_or_none(r.safety_distance),
                    "leader_phase": summary.phase_at(index[r.leader], t),
                    "follower_phase": summary.phase_at(index[r.follower], t),
                    "clearance": finite_or_none(r.clearance), "clearance_time": finite_or_none(r.clearance_time)}
            out.append(row)
    return out


def formation_block(scenario: Scenario, systems: Sequence[System]) -> dict[str, Any]:
    """The formation as flown: each aircraft's offset, green light, release point at t = 0 and stick."""
    rows = []
    for a in scenario.formation:
        mine = [s for s in systems if s.aircraft == a.id]
        rows.append({"id": a.id, "offset": [a.along, a.across, a.up], "delay": a.delay, "speed": a.speed,
                     "queues": a.queues, "interval": a.interval, "exit_width": a.exit_width,
                     "green_light": min(s.exit_time for s in mine), "release": list(mine[0].release),
                     "altitude": mine[0].altitude, "systems": len(mine)})
    return {"aircraft": rows}
