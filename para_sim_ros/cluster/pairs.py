"""Pair reports and breach spans of a stick (the compiled ledger's adapter), Eq. 6 on parachutes, separations."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from para_sim_ros.cluster import criteria
from para_sim_ros.cluster.flight import fly
from para_sim_ros.cluster.ledger import Ledger
from para_sim_ros.cluster.neighbours import safety_distance
from para_sim_ros.physics.dynamics import Phase
from para_sim_ros.physics.engine import Engine, finite_or_none
from para_sim_ros.physics.parameters import Parachute
from para_sim_ros.physics.run import Run, Sample, simulate
from para_sim_ros.physics.systems import System
from para_sim_ros.physics.wind import WindTable


def safety_distance_eq6(*, leader: Parachute, follower: Parachute) -> float:
    """S = D0/2 + L0, m (Eq. 6): the inflated leader's radius plus the deployed follower's length."""
    return float(safety_distance(leader.nominal_diameter, follower.system_length))


@dataclass(frozen=True)
class PairReport:
    """One pair of systems: distances in m, times in s from the first exit."""

    leader: str
    follower: str
    critical_time: float
    critical_distance: float
    safety_distance: float
    safe: bool  # passes the paper's criterion (criteria.CRITICAL_DISTANCE; False where not judged)
    min_distance: float
    min_distance_time: float
    clearance: float = float("nan")           # m, nearest parts over the shared descent (cluster.clearance)
    clearance_time: float = float("nan")      # s
    critical_clearance: float = float("nan")  # m, nearest parts at the follower's line stretch
    deployed_min_distance: float = float("nan")  # m, closest from the follower's line stretch on (criteria)
    deployed_min_time: float = float("nan")      # s

    def as_dict(self) -> dict[str, object]:
        """JSON-ready fields (DESIGN §7 names; an unknown distance is None)."""
        return _json_ready(self)


def _json_ready(row: Any) -> dict[str, object]:
    """A row's fields as JSON allows them (NaN -> None); everything else as it is.

    Read field by field (the rows hold numbers and ids only): dataclasses.asdict's deep copy of
    each was a tenth of a 1,000-jumper `jump`.
    """
    out: dict[str, object] = {}
    for f in fields(row):
        v = getattr(row, f.name)
        out[f.name] = finite_or_none(v) if isinstance(v, float) else v
    return out


def separations(run: Run, pairs: np.ndarray) -> np.ndarray:
    """(n samples, P) separations, m, of each pair (rows of `pairs`: leader, follower) on the grid.

    NaN where either system is aboard or landed: only the shared descent counts.
    """
    tr = run.path()
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.sqrt((tr.x[:, i] - tr.x[:, j]) ** 2 + (tr.y[:, i] - tr.y[:, j]) ** 2 + (tr.z[:, i] - tr.z[:, j]) ** 2)
    airborne = (tr.phase > Phase.ABOARD) & (tr.phase < Phase.LANDED)
    return np.where(airborne[:, i] & airborne[:, j], d, np.nan)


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
        return _json_ready(self)


def all_pairs(n: int) -> list[tuple[int, int]]:
    """Every pair (leader, follower) in exit order, not only adjacent ones."""
    return [(a, b) for a in range(n) for b in range(a + 1, n)]


#: Most cross-stick pairs a formation's report follows one by one (a nine-ship of 18 each has
#: 11,664); beyond it only the all-pair breach search looks across sticks (still exact).
MAX_CROSS_PAIRS = 50_000


def stick_pairs(systems: Sequence[System]) -> list[tuple[int, int]]:
    """Adjacent pairs in exit order within each aircraft's stick (the paper's leader and follower).

    A formation's systems are in exit order across aircraft, so a stick's next system is the
    next one of the same aircraft, not the next index.
    """
    last: dict[str, int] = {}
    out = []
    for k, s in enumerate(systems):
        if s.aircraft in last:
            out.append((last[s.aircraft], k))
        last[s.aircraft] = k
    rank = {a: i for i, a in enumerate(dict.fromkeys(s.aircraft for s in systems))}
    return sorted(out, key=lambda p: (rank[systems[p[0]].aircraft], p[0]))  # stick by stick


def cross_pairs(systems: Sequence[System]) -> list[tuple[int, int]]:
    """Every pair of systems from different aircraft of a formation, the earlier exit first."""
    out = []
    for a in range(len(systems)):
        for b in range(a + 1, len(systems)):
            if systems[a].aircraft != systems[b].aircraft:
                out.append((a, b) if systems[a].exit_time <= systems[b].exit_time else (b, a))
    return out


def default_report_pairs(systems: Sequence[System]) -> list[tuple[int, int]]:
    """The pairs a report follows: adjacent ones per stick, then (to MAX_CROSS_PAIRS) cross-stick ones."""
    counts: dict[str, int] = {}
    for s in systems:
        counts[s.aircraft] = counts.get(s.aircraft, 0) + 1
    n_cross = (len(systems) ** 2 - sum(c * c for c in counts.values())) // 2
    return stick_pairs(systems) + (cross_pairs(systems) if 0 < n_cross <= MAX_CROSS_PAIRS else [])


def pair_thresholds(run: Run, pairs: list[tuple[int, int]]) -> np.ndarray:
    """Eq. 6 safety distance of each pair, m (leader = the earlier exit)."""
    s = run.systems
    return np.array([safety_distance_eq6(leader=s[a].parachute, follower=s[b].parachute) for a, b in pairs])


class PairTracker:
    """Adjacent-pair reports and all-pair breach spans of one stick, from samples streamed in time order.

    A thin adapter of the compiled ``ledger.Ledger`` (R = 1): memory O(N + breaching pairs),
    nothing kept per sample. See the ledger for what is evaluated where.
    """

    def __init__(self, systems: Sequence[System], *, report_pairs: Sequence[tuple[int, int]] | None = None,
                 breach_pairs: Sequence[tuple[int, int]] | None = None) -> None:
        """report_pairs default: ``default_report_pairs(systems)``; breach_pairs default: every pair ([] none)."""
        self.systems = list(systems)
        pairs = default_report_pairs(self.systems) if report_pairs is None else list(report_pairs)
        search: str | Sequence[tuple[int, int]] = "all" if breach_pairs is None else (
            list(breach_pairs) if len(breach_pairs) else "none")
        rep = np.array(pairs, dtype=np.int64).reshape(-1, 2)
        plane = np.array([s.aircraft for s in self.systems])
        d0 = np.array([s.parachute.nominal_diameter for s in self.systems])
        l0 = np.array([s.parachute.system_length for s in self.systems])
        cross = plane[rep[:, 0]] != plane[rep[:, 1]] if len(rep) else np.zeros(0, dtype=bool)
        # across sticks the clearance matters only inside Eq. 6 (following every far pair's parts
        # cost a nine-ship's jump 18 s): NaN there means the parts never came that near
        reach = np.where(cross, safety_distance(np.maximum(d0[rep[:, 0]], d0[rep[:, 1]]),
                                                np.maximum(l0[rep[:, 0]], l0[rep[:, 1]])), np.inf)
        self.ledger = Ledger(self.systems, report=rep, search=search, clearance_range=reach)

    def update(self, s: Sample) -> None:
        """Take the next sample (time order)."""
        self.ledger.update(t=s.t, position=s.position, velocity=s.velocity, phase=s.phase, events=s.events,
                           parts=s.parts)

    def reports(self) -> list[PairReport]:
        """One PairReport per report pair (critical distance at line stretch, minimum over the descent)."""
        lg = self.ledger
        dmin, tmin = lg.minimum()
        dsep, dsep_t = lg.deployed_minimum()
        cl = lg.clearance()
        return [PairReport(leader=self.systems[a].id, follower=self.systems[b].id, critical_time=float(lg.t2[c]),
                           critical_distance=float(lg.crit[c]), safety_distance=float(lg.crit_thr[c]),
                           safe=_passes(float(lg.crit[c]), float(lg.crit_thr[c])), min_distance=float(dmin[c]),
                           min_distance_time=float(tmin[c]), clearance=float(cl[c]), clearance_time=float(lg.cl_t[c]),
                           critical_clearance=float(lg.crit_cl[c]), deployed_min_distance=float(dsep[c]),
                           deployed_min_time=float(dsep_t[c]))
                for c, (a, b) in enumerate(zip(lg.rep_a.tolist(), lg.rep_b.tolist(), strict=True))]

    def breaches(self) -> list[Breach]:
        """Every span closer than Eq. 6 so far (open spans end at the last sample), in time order."""
        ids = [s.id for s in self.systems]
        return [Breach(leader=ids[r.leader], follower=ids[r.follower], start=float(r.start), end=float(r.end),
                       min_distance=float(r.min_distance), threshold=float(r.threshold))
                for r in self.ledger.spans()]


def _passes(crit: float, threshold: float) -> bool:
    """Whether a critical distance passes the paper's criterion, judged where every page judges it."""
    pair = {"critical_distance": crit, "safety_distance": threshold}
    return criteria.judge(pair, criteria.CRITICAL_DISTANCE) is False


def track(run: Run, *, report_pairs: Sequence[tuple[int, int]] | None = None,
          breach_pairs: Sequence[tuple[int, int]] | None = None) -> PairTracker:
    """A PairTracker fed with a run's trajectory samples (playback, studies, small runs)."""
    tr = run.trajectory
    if tr is None:
        raise ValueError("the run was simulated without a trajectory; pass a PairTracker as an observer")
    tracker = PairTracker(run.systems, report_pairs=report_pairs, breach_pairs=breach_pairs)
    ev = sorted(tr.events, key=lambda e: e.time)
    times = np.array([e.time for e in ev])
    pos = np.stack([tr.x, tr.y, tr.z], axis=2)
    vel = np.stack([tr.vx, tr.vy, tr.vz], axis=2)
    lo = 0
    for i, t in enumerate(tr.t):
        hi = int(np.searchsorted(times, t, side="right")) if i < tr.t.size - 1 else len(ev)
        parts = None if tr.parts is None else tr.parts.at(i)
        tracker.update(Sample(float(t), pos[i], vel[i], tr.phase[i], tuple(ev[lo:hi]), parts))
        lo = hi
    return tracker


def fly_stick(systems: Sequence[System], *, dt: float, dt_descent: float, trajectory: bool = False,
              wind: WindTable | None = None, t_max: float = 36_000.0) -> tuple[Run, PairTracker]:
    """Fly a stick with the pair analysis alongside (memory O(N) unless trajectory).

    Without a trajectory the flight and the ledger run in one compiled loop (``flight.fly``);
    with one, ``run.simulate`` samples it in Python and feeds the same ledger.
    """
    tracker = PairTracker(systems)
    if trajectory:
        return simulate(systems, dt=dt, dt_descent=dt_descent, trajectory=True, observers=[tracker], wind=wind,
                        t_max=t_max), tracker
    engine = Engine(systems, dt=dt, dt_descent=dt_descent, wind=wind)
    fly(tracker.ledger, engine, t_max=t_max)
    return Run(tuple(systems), engine.summary, None, tuple(engine.events)), tracker


def pair_reports(run: Run, *, pairs: list[tuple[int, int]] | None = None) -> list[PairReport]:
    """Reports for the given pairs (default: every adjacent pair in exit order within each stick)."""
    return track(run, report_pairs=stick_pairs(run.systems) if pairs is None else pairs, breach_pairs=[]).reports()


def breach_spans(run: Run, *, pairs: list[tuple[int, int]] | None = None) -> list[Breach]:
    """Every span in which any pair (default: all pairs) is closer than its Eq. 6 distance."""
    return track(run, report_pairs=[], breach_pairs=pairs).breaches()
