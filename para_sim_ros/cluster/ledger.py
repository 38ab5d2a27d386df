"""The pair ledger: how close the systems of R runs × N jumpers came, compiled (issue 17).

One implementation for every caller: `jump` and the planners (R = 1, fed each sample as it
is flown), the Monte Carlo (R = a batch, each run fed at its own samples; cluster.flight flies
the engine and this ledger in one compiled loop), `analyze`'s replay of a recording. The one-tick
search it shares with the monitor is cluster.neighbours. It owns, per run:

- each report pair's distance at every sample and at every exit instant between samples (a
  follower is nearest its leader as it leaves the door), its minimum and time;
- the critical distance at the line stretch of whichever of the two left *later* (the pair is
  the order they actually left in: a jittered Monte Carlo exit may swap them), the leader
  placed by cubic Hermite between its samples, its events as exact knots, the follower at the
  kernel's own event state; never measured to a jumper still aboard;
- the nearest distance between their parts (cluster.clearance), at the critical instant and
  over the descent (computed only where a bound says it could be a new minimum);
- every span in which any pair of the run is closer than its Eq. 6 distance (leader = the one
  that left first), found at each sample by the neighbour sweep over the jumpers in the air (an
  exact all-pairs search: every pair within the largest Eq. 6 distance is looked at),
  crossings interpolated linearly between a pair's evaluations.

The state is a ``LedgerState`` of numpy arrays and numba typed containers; each update is one
compiled call (``ledger_kernel.take_sample``) over the jumpers in the air, so a 10,000-jumper
stick with a few hundred airborne costs what those few hundred cost.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from para_sim_ros.cluster.ledger_kernel import LedgerState, allow, containers, span_rows, take_sample
from para_sim_ros.cluster.neighbours import safety_distance
from para_sim_ros.physics.engine import Event, SystemParts
from para_sim_ros.physics.jit import entry_point
from para_sim_ros.physics.systems import System


@dataclass(frozen=True)
class SpanRow:
    """One span closer than Eq. 6: indices of leader and follower (the one that left first leads), s, m."""

    leader: int
    follower: int
    start: float
    end: float
    min_distance: float
    threshold: float


class Ledger:
    """Pair analysis of R runs of N jumpers each (jumper r·N + k is slot k of run r), fed sample by sample.

    systems: the R·N systems (their parachutes give Eq. 6 and the parts); report: (P, 2) pairs
    of global indices (leader slot, follower slot) whose critical distance, minimum and
    clearance are kept; search: "all" (every pair's Eq. 6 spans), "none", or a sequence of
    (a, b) pairs to search only; clearance_range: (P,) m, each pair's clearance over the descent
    is followed only while it may be below this (default inf: always; NaN is left where the
    parts never came that near).
    """

    def __init__(self, systems: Sequence[System], *, runs: int = 1, report: np.ndarray,
                 search: str | Sequence[tuple[int, int]] = "all", clearance_range: np.ndarray | None = None) -> None:
        big_j = len(systems)
        if runs < 1 or big_j % runs:
            raise ValueError(f"{big_j} systems do not split into {runs} runs")
        self.systems = list(systems)
        self.runs, self.n = runs, big_j // runs
        chutes = [s.parachute for s in self.systems]
        self.d0 = np.array([c.nominal_diameter for c in chutes], dtype=float)
        self.l0 = np.array([c.system_length for c in chutes], dtype=float)
        self.deployed = np.array([c.deployed_length for c in chutes], dtype=float)
        def by_run(a: np.ndarray) -> np.ndarray:
            return np.asarray(a.reshape(runs, self.n).max(axis=1), dtype=float)

        self.reach = safety_distance(by_run(self.d0), by_run(self.l0))
        self.open, self.closed, self.allowed = containers()
        if isinstance(search, str):
            if search not in ("all", "none"):
                raise ValueError(f"search: 'all', 'none' or a list of pairs, got {search!r}")
            self.search = 1 if search == "all" else 0
        else:
            self.search = 2
            pairs = np.asarray(list(search), dtype=np.int64).reshape(-1, 2)
            allow(self.allowed, pairs[:, 0].copy(), pairs[:, 1].copy(), big_j)
        rep = np.asarray(report, dtype=np.int64).reshape(-1, 2)
        self.rep_a, self.rep_b = rep[:, 0].copy(), rep[:, 1].copy()
        members = np.concatenate([self.rep_a, self.rep_b])
        order = np.argsort(members, kind="stable")
        self.rep_idx = (order % max(len(rep), 1)).astype(np.int64)
        self.rep_ptr = np.searchsorted(members[order], np.arange(big_j + 1)).astype(np.int64)
        # the stable sort puts a jumper's pairs as leader (rep_a) first: they end at rep_own
        self.rep_own = (self.rep_ptr[:-1] + np.bincount(self.rep_a, minlength=big_j)[:big_j]).astype(np.int64)
        p = len(rep)
        self.t2, self.crit, self.crit_cl = np.full(p, np.nan), np.full(p, np.nan), np.full(p, np.nan)
        self.crit_thr = np.asarray(safety_distance(self.d0[self.rep_a], self.l0[self.rep_b]), dtype=float)
        self.swapped = np.zeros(p, dtype=np.bool_)
        self.dmin, self.tmin = np.full(p, np.inf), np.full(p, np.nan)
        self.dsep, self.dsep_t = np.full(p, np.inf), np.full(p, np.nan)
        self.cl, self.cl_t = np.full(p, np.inf), np.full(p, np.nan)
        self.cl_range = np.full(p, np.inf) if clearance_range is None else np.asarray(clearance_range, dtype=float)
        self.exit_t = np.full(big_j, np.nan)
        self.lo, self.hi = np.zeros(runs, dtype=np.int64), np.zeros(runs, dtype=np.int64)
        self.prev_t = np.full(runs, np.nan)
        self.prev_pos, self.prev_vel = np.zeros((big_j, 3)), np.zeros((big_j, 3))
        self.prev_phase = np.zeros(big_j, dtype=np.int64)
        self.inside = np.zeros(runs, dtype=np.bool_)
        self.closest = np.full(runs, np.inf)
        self.asleep = np.zeros(big_j, dtype=np.bool_)  # the compiled flight's sleepers (cluster/sleepers.py)
        self.near = np.full(big_j, -1.0)
        self.stamp = 0.0
        self.state = LedgerState(**{name: getattr(self, name) for name in LedgerState._fields})
        self._take: Callable[..., None] | None = None

    def update(self, *, t: float, position: np.ndarray, velocity: np.ndarray, phase: np.ndarray,
               events: Sequence[Event], parts: SystemParts | None, due: np.ndarray | None = None) -> None:
        """Take the sample at t (s) of the runs `due` (default: all).

        position, velocity (J, 3) m and m/s over the ground; phase (J,); events: those runs'
        events since their previous sample; parts: Engine.parts() (None: no clearances).
        """
        self.stamp += 1.0
        due = np.ones(self.runs, dtype=np.bool_) if due is None else np.ascontiguousarray(due, dtype=np.bool_)
        k = len(events)
        ev_j = np.fromiter((e.jumper for e in events), np.int64, k)
        ev_ph = np.fromiter((int(e.phase) for e in events), np.int64, k)
        ev_t = np.fromiter((e.time for e in events), float, k)
        ev_pos = np.array([e.position for e in events], dtype=float).reshape(k, 3)
        ev_vel = np.array([e.velocity for e in events], dtype=float).reshape(k, 3)
        geo: tuple[np.ndarray, ...]
        if parts is None:
            z1, z3 = np.zeros(1), np.zeros((1, 3))
            geo = (z3, z1, z1, z1)
        else:
            geo = tuple(np.ascontiguousarray(g, dtype=float) for g in (parts.direction, parts.segment, parts.disc_at,
                                                                       parts.radius))
        args = (float(t), self.stamp, self.n, due, np.ascontiguousarray(position, dtype=float),
                np.ascontiguousarray(velocity, dtype=float), np.ascontiguousarray(phase, dtype=np.int64),
                parts is not None, *geo, ev_j, ev_ph, ev_t, ev_pos, ev_vel, self.state)
        if self._take is None:
            # every argument has one type for the ledger's life (normalised above), so the compiled
            # function is looked up once: numba's dispatcher would type the 30-field state again
            # at every call (1.4 ms a sample at 300 jumpers, more than the sample's arithmetic)
            self._take = entry_point(take_sample, args)
        else:
            self._take(*args)

    # -- results ------------------------------------------------------------------------------
    def minimum(self) -> tuple[np.ndarray, np.ndarray]:
        """(P,) each report pair's closest approach (m; the critical instant included) and its time (s)."""
        dmin = np.where(np.isfinite(self.dmin), self.dmin, np.nan)
        tmin = np.where(np.isfinite(self.dmin), self.tmin, np.nan)
        crit_closer = np.isfinite(self.crit) & ~(self.crit >= dmin)
        return np.where(crit_closer, self.crit, dmin), np.where(crit_closer, self.t2, tmin)

    def deployed_minimum(self) -> tuple[np.ndarray, np.ndarray]:
        """(P,) each report pair's closest approach from its critical instant on (m; NaN before it) and its time (s).

        The deployed separation (criteria.DEPLOYED_SEPARATION): the moments before the later
        system's line stretch, when its lines are not yet out, are left out.
        """
        ok = np.isfinite(self.dsep)
        return np.where(ok, self.dsep, np.nan), np.where(ok, self.dsep_t, np.nan)

    def clearance(self) -> np.ndarray:
        """(P,) nearest distance between each report pair's parts over the descent, m (NaN: never both up)."""
        return np.where(np.isfinite(self.cl), self.cl, np.nan)

    def any_breach(self) -> np.ndarray:
        """(R,) whether any pair of each run came closer than its Eq. 6 distance (a critical distance included)."""
        with np.errstate(invalid="ignore"):
            crit_in = (self.crit < self.crit_thr).reshape(self.runs, -1).any(axis=1) if self.crit.size else False
        return self.inside | crit_in

    def closest_approach(self) -> np.ndarray:
        """(R,) the closest any two systems of each run came, m (NaN: never two in the air).

        Exact wherever it is within the run's largest Eq. 6 distance (the search's reach), the
        report pairs' closest otherwise.
        """
        crit = np.where(np.isnan(self.crit), np.inf, self.crit).reshape(self.runs, -1)
        best = np.fmin(self.closest, crit.min(axis=1, initial=np.inf))
        return np.where(np.isfinite(best), best, np.nan)

    def spans(self) -> list[SpanRow]:
        """Every span closer than Eq. 6 so far (open ones end at their run's last sample), in time order."""
        rows = span_rows(self.open, self.closed, len(self.systems), self.n, self.prev_t)
        out = [SpanRow(int(a), int(b), float(s), float(e), float(d), float(thr)) for a, b, s, e, d, thr in rows]
        return sorted(out, key=lambda r: (r.start, r.leader, r.follower))
