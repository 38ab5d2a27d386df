"""Pairwise separations, the Eq. 6 safety distance and the critical distance at line stretch."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from para_sim_ros.physics.engine import Phase
from para_sim_ros.physics.parameters import Parachute
from para_sim_ros.physics.run import Run


def safety_distance_eq6(*, leader: Parachute, follower: Parachute) -> float:
    """S = D0/2 + L0, m (Eq. 6): the inflated leader's radius plus the deployed follower's length."""
    return leader.nominal_diameter / 2.0 + follower.system_length


@dataclass(frozen=True)
class PairReport:
    """One pair of systems: distances in m, times in s from the first exit."""

    leader: str
    follower: str
    critical_time: float
    critical_distance: float
    safety_distance: float
    safe: bool
    min_distance: float
    min_distance_time: float

    def as_dict(self) -> dict[str, object]:
        """JSON-ready fields (DESIGN §7 names)."""
        return asdict(self)


def critical_distance(run: Run, *, leader: int, follower: int) -> tuple[float, float]:
    """(time, distance): separation of the two jumpers at the follower's line stretch t2."""
    t2 = float(run.summary.line_stretch_time[follower])
    if not np.isfinite(t2):
        return float("nan"), float("nan")
    d = run.trajectory.position_at(leader, t2) - run.trajectory.position_at(follower, t2)
    return t2, float(np.linalg.norm(d))


def separations(run: Run, pairs: np.ndarray) -> np.ndarray:
    """(n samples, P) separations, m, of each pair (rows of `pairs`: leader, follower) on the grid.

    NaN where either system is aboard or landed: only the shared descent counts.
    """
    tr = run.trajectory
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.sqrt((tr.x[:, i] - tr.x[:, j]) ** 2 + (tr.y[:, i] - tr.y[:, j]) ** 2 + (tr.z[:, i] - tr.z[:, j]) ** 2)
    airborne = (tr.phase > Phase.ABOARD) & (tr.phase < Phase.LANDED)
    return np.where(airborne[:, i] & airborne[:, j], d, np.nan)


def pair_reports(run: Run, *, pairs: list[tuple[int, int]] | None = None) -> list[PairReport]:
    """Reports for the given pairs (default: every adjacent pair in exit order)."""
    n = len(run.systems)
    if pairs is None:
        pairs = [(k, k + 1) for k in range(n - 1)]
    if not pairs:
        return []
    sep = separations(run, np.array(pairs, dtype=int))
    out = []
    for col, (a, b) in enumerate(pairs):
        sa, sb = run.systems[a], run.systems[b]
        safety = safety_distance_eq6(leader=sa.parachute, follower=sb.parachute)
        t2, crit = critical_distance(run, leader=a, follower=b)
        column = sep[:, col]
        if np.all(np.isnan(column)):
            dmin, tmin = float("nan"), float("nan")
        else:
            k = int(np.nanargmin(column))
            dmin, tmin = float(column[k]), float(run.trajectory.t[k])
        if np.isfinite(crit) and crit < dmin:
            dmin, tmin = crit, t2
        out.append(PairReport(leader=sa.id, follower=sb.id, critical_time=t2, critical_distance=crit,
                              safety_distance=safety, safe=bool(crit >= safety), min_distance=dmin,
                              min_distance_time=tmin))
    return out
