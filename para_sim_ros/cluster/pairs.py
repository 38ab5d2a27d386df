"""Pairwise separations, the Eq. 6 safety distance and the critical distance at line stretch."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from types import SimpleNamespace

import numpy as np
from scipy.spatial import cKDTree

from para_sim_ros.cluster import clearance
from para_sim_ros.physics.atmosphere import G0
from para_sim_ros.physics.dynamics import Phase
from para_sim_ros.physics.engine import TIME_TOL, Event, finite_or_none
from para_sim_ros.physics.parameters import Parachute
from para_sim_ros.physics.run import Run, Sample, position_between, simulate
from para_sim_ros.physics.systems import System
from para_sim_ros.physics.wind import WindTable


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
    clearance: float = float("nan")           # m, nearest parts over the shared descent (cluster.clearance)
    clearance_time: float = float("nan")      # s
    critical_clearance: float = float("nan")  # m, nearest parts at the follower's line stretch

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


#: Sim time between rebuilds of the breach search's neighbour list, s.
NEIGHBOUR_WINDOW = 0.5


class PairTracker:
    """Adjacent-pair reports and all-pair breach spans from samples streamed in time order.

    Memory is O(N + breaching pairs): nothing is kept per sample. Critical distances are
    taken at each follower's line-stretch event, the leader placed by cubic Hermite between
    the two samples around it; minimum separations and breach spans are evaluated on the
    samples and at each exit instant between them (a follower is nearest as it leaves the
    door), crossings interpolated linearly. The all-pair breach search uses
    a neighbour list (scipy cKDTree) rebuilt every NEIGHBOUR_WINDOW s with a skin of the
    largest relative displacement possible in that window, so it checks exactly the pairs
    an all-pairs scan would flag.
    """

    def __init__(self, systems: Sequence[System], *, report_pairs: Sequence[tuple[int, int]] | None = None,
                 breach_pairs: Sequence[tuple[int, int]] | None = None, wind_max: float = 0.0) -> None:
        """report_pairs default: adjacent pairs in exit order; breach_pairs default: every pair.

        wind_max: the largest wind speed of the run, m/s. Drag acts on the air-relative
        velocity, so in a wind the ground speed can grow by up to 4·wind_max (headwind turned
        to tailwind, a shear crossed) beyond the g·t that bounds it in calm air.
        """
        self.systems = list(systems)
        self.wind_max = float(wind_max)
        n = len(self.systems)
        self.radius = np.array([s.parachute.nominal_diameter / 2.0 for s in self.systems])
        self.length = np.array([s.parachute.system_length for s in self.systems])
        self.exit_time = np.array([s.exit_time for s in self.systems])
        pairs = [(k, k + 1) for k in range(n - 1)] if report_pairs is None else list(report_pairs)
        self.rep = np.array(pairs, dtype=int).reshape(-1, 2)
        self.rep_safety = np.array([safety_distance_eq6(leader=self.systems[a].parachute,
                                                        follower=self.systems[b].parachute) for a, b in pairs])
        m = len(pairs)
        self.t2, self.crit = np.full(m, np.nan), np.full(m, np.nan)
        self.dmin, self.tmin = np.full(m, np.inf), np.full(m, np.nan)
        self.cl, self.cl_t, self.crit_cl = np.full(m, np.inf), np.full(m, np.nan), np.full(m, np.nan)
        self.deployed = np.array([s.parachute.deployed_length for s in self.systems])
        self.explicit = None if breach_pairs is None else np.unique(
            np.array(list(breach_pairs), dtype=int).reshape(-1, 2), axis=0)
        self.cand = self.explicit if self.explicit is not None else np.zeros((0, 2), dtype=int)
        self.cand_until = -np.inf
        self.prev_d = np.full(len(self.cand), np.nan)
        self.prev_td = np.full(len(self.cand), np.nan)  # when each prev_d was taken, s
        self.exited = np.zeros(n, dtype=bool)
        self.open: dict[tuple[int, int], list[float]] = {}
        self.spans: list[Breach] = []
        self.prev: Sample | None = None

    def _threshold(self, cand: np.ndarray) -> np.ndarray:
        """Eq. 6 distance of each (leader, follower) row, m (the same sum as safety_distance_eq6)."""
        return self.radius[cand[:, 0]] + self.length[cand[:, 1]]

    def _position(self, j: int, t: float, s: Sample) -> np.ndarray:
        """Jumper j's position at t in (prev.t, s.t], m."""
        p = self.prev
        if p is None or t >= s.t:
            return s.position[j].copy()
        return position_between(j, t, p.t, p.position[j], p.velocity[j], s.t, s.position[j], s.velocity[j],
                                s.events)

    def _distances(self, cand: np.ndarray, s: Sample) -> np.ndarray:
        """Separation of each pair, m; NaN unless both are airborne."""
        air = (s.phase > Phase.ABOARD) & (s.phase < Phase.LANDED)
        both = np.flatnonzero(air[cand[:, 0]] & air[cand[:, 1]])
        d = np.full(len(cand), np.nan)
        if both.size:
            diff = s.position[cand[both, 0]] - s.position[cand[both, 1]]
            d[both] = np.sqrt(np.einsum("ij,ij->i", diff, diff))
        return d

    def _neighbours(self, s: Sample) -> None:
        """Rebuild the candidate pairs for the next window (open spans always stay candidates)."""
        air = (s.phase > Phase.ABOARD) & (s.phase < Phase.LANDED)
        soon = (s.phase == Phase.ABOARD) & (self.exit_time <= s.t + NEIGHBOUR_WINDOW)
        idx = np.flatnonzero(air | soon)
        found = np.zeros((0, 2), dtype=int)
        if idx.size >= 2:
            vmax = (float(np.max(np.linalg.norm(s.velocity[idx], axis=1))) + G0 * NEIGHBOUR_WINDOW
                    + 4.0 * self.wind_max)
            reach = float(np.max(self.radius) + np.max(self.length)) + 2.0 * vmax * NEIGHBOUR_WINDOW
            found = idx[cKDTree(s.position[idx]).query_pairs(reach, output_type="ndarray")]
            found.sort(axis=1)
        if self.open:
            found = np.vstack([found, np.array(list(self.open), dtype=int)])
        self.cand = np.unique(found, axis=0) if found.size else found
        self.prev_d = (self._distances(self.cand, self.prev) if self.prev is not None
                       else np.full(len(self.cand), np.nan))
        self.prev_td = np.full(len(self.cand), self.prev.t if self.prev is not None else np.nan)
        self.cand_until = s.t + NEIGHBOUR_WINDOW

    def _phase_at(self, j: int, t: float, s: Sample) -> int:
        """Jumper j's phase at t in (prev.t, s.t]: the previous sample's, advanced by its events up to t."""
        ph = int(self.prev.phase[j])
        for ev in s.events:
            if ev.jumper == j and ev.time <= t:
                ph = max(ph, int(ev.phase))
        return ph

    def _exits(self, s: Sample) -> None:
        """Distances at each exit instant between samples: a follower is nearest its leader as it leaves.

        At its exit a jumper is at the door and every later sample finds it farther away, so the
        pairs of each jumper leaving are also evaluated at that instant (the others placed by
        cubic Hermite, as for the critical distance).
        """
        first = [ev for ev in s.events if not self.exited[ev.jumper]]
        for ev in first:
            self.exited[ev.jumper] = True
        if self.prev is None:
            return
        for ev in first:
            j, te = ev.jumper, ev.time
            if te >= s.t - TIME_TOL:
                continue  # the sample itself is the exit instant
            pe = np.array(ev.position)

            def dist(o: int, te: float = te, pe: np.ndarray = pe) -> float:
                ph = self._phase_at(o, te, s)
                if not Phase.ABOARD < ph < Phase.LANDED:
                    return float("nan")
                return float(np.linalg.norm(self._position(o, te, s) - pe))

            for col in np.flatnonzero((self.rep[:, 0] == j) | (self.rep[:, 1] == j)):
                d = dist(int(self.rep[col, 0] + self.rep[col, 1] - j))
                if d < self.dmin[col]:
                    self.dmin[col], self.tmin[col] = d, te
            for c in np.flatnonzero((self.cand[:, 0] == j) | (self.cand[:, 1] == j)):
                d = dist(int(self.cand[c, 0] + self.cand[c, 1] - j))
                key = (int(self.cand[c, 0]), int(self.cand[c, 1]))
                thr = float(self.radius[key[0]] + self.length[key[1]])
                if d < thr:
                    if key in self.open:
                        self.open[key][1] = min(self.open[key][1], d)
                    else:
                        self.open[key] = [te, d]
                self.prev_d[c], self.prev_td[c] = d, te

    def update(self, s: Sample) -> None:
        """Take the next sample (time order)."""
        if self.explicit is None and s.t >= self.cand_until:
            self._neighbours(s)
        self._exits(s)
        for ev in s.events:  # critical distance at each follower's line stretch
            if ev.phase != Phase.INFLATING:
                continue
            for col in np.flatnonzero(self.rep[:, 1] == ev.jumper):
                lead = self.rep[col, 0]
                self.t2[col] = ev.time
                lead_pos = self._position(lead, ev.time, s)
                self.crit[col] = float(np.linalg.norm(lead_pos - np.array(ev.position)))
                if s.parts is not None:
                    self._critical_clearance(col, lead, ev, lead_pos, s)
        if len(self.rep):
            d = self._distances(self.rep, s)
            closer = d < self.dmin
            self.dmin[closer], self.tmin[closer] = d[closer], s.t
            if s.parts is not None:
                self._clearances(d, s)
        self._breaches(s)
        self.prev = s

    def _clearances(self, d: np.ndarray, s: Sample) -> None:
        """Nearest parts of each report pair at this sample, computed only where it could be a new minimum."""
        _, _, segment, _, radius = s.parts
        reach = clearance.reach(segment, radius)
        lower = d - reach[self.rep[:, 0]] - reach[self.rep[:, 1]]
        with np.errstate(invalid="ignore"):
            cols = np.flatnonzero(lower < self.cl)
        if not cols.size:
            return
        geo = clearance.parts(position=s.parts[0], direction=s.parts[1], segment=segment, disc_at=s.parts[3],
                              radius=radius)
        c = clearance.clearance(geo.take(self.rep[cols, 0]), geo.take(self.rep[cols, 1]), bound=self.cl[cols])
        better = c < self.cl[cols]
        self.cl[cols[better]], self.cl_t[cols[better]] = c[better], s.t

    def _critical_clearance(self, col: int, lead: int, ev: Event, lead_pos: np.ndarray, s: Sample) -> None:
        """Nearest parts at the follower's line stretch: the follower's whole deployed length behind it."""
        pos, direction, segment, disc_at, radius = s.parts
        f = ev.jumper
        a = clearance.parts(position=lead_pos[None], direction=direction[[lead]], segment=segment[[lead]],
                            disc_at=disc_at[[lead]], radius=radius[[lead]])
        b = clearance.parts(position=np.array(ev.position)[None], direction=direction[[f]],
                            segment=self.deployed[[f]], disc_at=np.zeros(1), radius=np.zeros(1))
        c = float(clearance.clearance(a, b)[0])
        self.crit_cl[col] = c
        if c < self.cl[col]:
            self.cl[col], self.cl_t[col] = c, ev.time

    def _breaches(self, s: Sample) -> None:
        """Open, extend and close the spans closer than Eq. 6 at this sample."""
        if not len(self.cand):
            return
        thr = self._threshold(self.cand)
        d = self._distances(self.cand, s)
        with np.errstate(invalid="ignore"):
            inside, was = d < thr, self.prev_d < thr
        t0 = np.where(np.isfinite(self.prev_td), self.prev_td, s.t)
        for c in np.flatnonzero(inside):
            key = (int(self.cand[c, 0]), int(self.cand[c, 1]))
            if key not in self.open:
                start = _crossing(t0[c], self.prev_d[c], s.t, d[c], thr[c]) if np.isfinite(self.prev_d[c]) else s.t
                self.open[key] = [start, d[c]]
            else:
                self.open[key][1] = min(self.open[key][1], d[c])
        for c in np.flatnonzero(was & ~inside):
            key = (int(self.cand[c, 0]), int(self.cand[c, 1]))
            end = _crossing(t0[c], self.prev_d[c], s.t, d[c], thr[c]) if np.isfinite(d[c]) else t0[c]
            self._close(key, end, thr[c])
        self.prev_d = d
        self.prev_td = np.full(len(self.cand), s.t)

    def _close(self, key: tuple[int, int], end: float, threshold: float) -> None:
        if key not in self.open:  # inside at the previous sample before it was a candidate: cannot happen
            return                # with a valid skin; never raise over it
        start, dmin = self.open.pop(key)
        self.spans.append(Breach(leader=self.systems[key[0]].id, follower=self.systems[key[1]].id,
                                 start=float(start), end=float(end), min_distance=float(dmin),
                                 threshold=float(threshold)))

    def reports(self) -> list[PairReport]:
        """One PairReport per report pair (critical distance at line stretch, minimum over the descent)."""
        out = []
        for col, (a, b) in enumerate(self.rep):
            crit, t2 = float(self.crit[col]), float(self.t2[col])
            dmin, tmin = (float(self.dmin[col]), float(self.tmin[col])) if np.isfinite(self.dmin[col]) \
                else (float("nan"), float("nan"))
            if np.isfinite(crit) and not crit >= dmin:
                dmin, tmin = crit, t2
            safety = float(self.rep_safety[col])
            cl = float(self.cl[col]) if np.isfinite(self.cl[col]) else float("nan")
            out.append(PairReport(leader=self.systems[a].id, follower=self.systems[b].id, critical_time=t2,
                                  critical_distance=crit, safety_distance=safety, safe=bool(crit >= safety),
                                  min_distance=dmin, min_distance_time=tmin, clearance=cl,
                                  clearance_time=float(self.cl_t[col]), critical_clearance=float(self.crit_cl[col])))
        return out

    def breaches(self) -> list[Breach]:
        """Every span closer than Eq. 6 so far (open spans end at the last sample), in time order."""
        last = self.prev.t if self.prev is not None else 0.0
        spans = list(self.spans)
        thr = {key: float(self.radius[key[0]] + self.length[key[1]]) for key in self.open}
        spans += [Breach(leader=self.systems[a].id, follower=self.systems[b].id, start=float(v[0]), end=last,
                         min_distance=float(v[1]), threshold=thr[(a, b)]) for (a, b), v in self.open.items()]
        return sorted(spans, key=lambda br: (br.start, br.leader, br.follower))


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
        parts = None if tr.parts is None else tuple(a[i] for a in tr.parts)
        tracker.update(Sample(float(t), pos[i], vel[i], tr.phase[i], tuple(ev[lo:hi]), parts))
        lo = hi
    return tracker


def fly_stick(systems: Sequence[System], *, dt: float, dt_descent: float, trajectory: bool = False,
              wind: WindTable | None = None) -> tuple[Run, PairTracker]:
    """Fly a stick with the pair analysis streaming alongside (memory O(N) unless trajectory)."""
    w = 0.0 if wind is None else float(np.max(np.hypot(wind[1], wind[2])))
    tracker = PairTracker(systems, wind_max=w)
    run = simulate(systems, dt=dt, dt_descent=dt_descent, trajectory=trajectory, observers=[tracker], wind=wind)
    return run, tracker


def pair_reports(run: Run, *, pairs: list[tuple[int, int]] | None = None) -> list[PairReport]:
    """Reports for the given pairs (default: every adjacent pair in exit order)."""
    return track(run, report_pairs=pairs, breach_pairs=[]).reports()


def breach_spans(run: Run, *, pairs: list[tuple[int, int]] | None = None) -> list[Breach]:
    """Every span in which any pair (default: all pairs) is closer than its Eq. 6 distance."""
    return track(run, report_pairs=[], breach_pairs=pairs).breaches()


def threshold_matrix(parachutes: list[Parachute]) -> np.ndarray:
    """(n, n) Eq. 6 distances for systems in exit order, [a, b] with a the leader (symmetric), m.

    Eq. 6 on whole columns (leader's D0 by row, follower's L0 by column): a 1,000-jumper stick's
    half a million pairs in milliseconds.
    """
    n = len(parachutes)
    d0 = np.array([p.nominal_diameter for p in parachutes], dtype=float).reshape(n, 1)
    l0 = np.array([p.system_length for p in parachutes], dtype=float).reshape(1, n)
    upper = np.triu(safety_distance_eq6(leader=SimpleNamespace(nominal_diameter=d0),  # type: ignore[arg-type]
                                        follower=SimpleNamespace(system_length=l0)), 1)  # type: ignore[arg-type]
    return upper + upper.T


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
