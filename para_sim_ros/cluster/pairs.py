"""Pairwise separations, the Eq. 6 safety distance and the critical distance at line stretch."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from para_sim_ros.physics.dynamics import Phase
from para_sim_ros.physics.engine import finite_or_none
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
        """JSON-ready fields (DESIGN §7 names; an unknown distance is None)."""
        return _json_ready(asdict(self))


def _json_ready(fields: dict[str, object]) -> dict[str, object]:
    """Floats as JSON allows them (NaN -> None); everything else as it is."""
    return {k: finite_or_none(v) if isinstance(v, float) else v for k, v in fields.items()}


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


@dataclass(frozen=True)
class Breach:
    """A time span in which a pair is closer than its Eq. 6 safety distance (m, s)."""

    leader: str
    follower: str
    start: float
    end: float
    min_distance: float
    threshold: float

    def as_dict(self) -> dict[str, object]:
        """JSON-ready fields."""
        return _json_ready(asdict(self))


def all_pairs(n: int) -> list[tuple[int, int]]:
    """Every pair (leader, follower) in exit order, not only adjacent ones."""
    return [(a, b) for a in range(n) for b in range(a + 1, n)]


def pair_thresholds(run: Run, pairs: list[tuple[int, int]]) -> np.ndarray:
    """Eq. 6 safety distance of each pair, m (leader = the earlier exit)."""
    s = run.systems
    return np.array([safety_distance_eq6(leader=s[a].parachute, follower=s[b].parachute) for a, b in pairs])


def _crossing(t0: float, d0: float, t1: float, d1: float, level: float) -> float:
    """Time at which a linearly interpolated distance crosses level."""
    return t0 if d1 == d0 else t0 + (level - d0) * (t1 - t0) / (d1 - d0)


def breach_spans(run: Run, *, pairs: list[tuple[int, int]] | None = None, chunk: int = 256) -> list[Breach]:
    """Every span in which any pair (default: all pairs) is closer than its Eq. 6 distance."""
    pairs = all_pairs(len(run.systems)) if pairs is None else pairs
    t = run.trajectory.t
    out: list[Breach] = []
    for lo in range(0, len(pairs), chunk):
        block = pairs[lo:lo + chunk]
        sep = separations(run, np.array(block, dtype=int))
        limit = pair_thresholds(run, block)
        inside = sep < limit  # NaN (not both airborne) compares False
        for col in np.flatnonzero(inside.any(axis=0)):
            a, b = block[col]
            flag = np.concatenate([[False], inside[:, col], [False]])
            starts = np.flatnonzero(~flag[:-1] & flag[1:])
            ends = np.flatnonzero(flag[:-1] & ~flag[1:])
            d, th = sep[:, col], limit[col]
            for k0, k1 in zip(starts, ends, strict=True):  # samples k0 .. k1-1 are inside
                t_start = t[k0] if k0 == 0 or np.isnan(d[k0 - 1]) else _crossing(t[k0 - 1], d[k0 - 1], t[k0], d[k0], th)
                last = k1 - 1
                t_end = t[last] if k1 >= t.size or np.isnan(d[k1]) else _crossing(t[last], d[last], t[k1], d[k1], th)
                out.append(Breach(leader=run.systems[a].id, follower=run.systems[b].id, start=float(t_start),
                                  end=float(t_end), min_distance=float(np.min(d[k0:k1])), threshold=float(th)))
    return sorted(out, key=lambda br: (br.start, br.leader, br.follower))


def threshold_matrix(parachutes: list[Parachute]) -> np.ndarray:
    """(n, n) Eq. 6 distances for systems in exit order, [a, b] with a the leader (symmetric).

    Built once per set of systems (the monitor caches it), so a Python loop over Eq. 6 is fine.
    """
    n = len(parachutes)
    out = np.zeros((n, n))
    for a in range(n):
        for b in range(a + 1, n):
            out[a, b] = out[b, a] = safety_distance_eq6(leader=parachutes[a], follower=parachutes[b])
    return out


def close_pairs(positions: np.ndarray, thresholds: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (i < j) of the (n, 3) positions closer than thresholds[i, j]: (i, j, distance), vectorised."""
    n = positions.shape[0]
    if n < 2:
        empty = np.zeros(0, dtype=int)
        return empty, empty, np.zeros(0)
    i, j = np.triu_indices(n, 1)
    d = np.linalg.norm(positions[i] - positions[j], axis=1)
    hit = d < thresholds[i, j]
    return i[hit], j[hit], d[hit]
