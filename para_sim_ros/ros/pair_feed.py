"""The monitor's pair ledger: each evaluated tick handed to the ledger `jump` and `analyze` use, once it is whole.

Plain bookkeeping (no DDS): a tick's poses, its phases and the phase events up to it come
through the monitor's evaluation; its twists (velocities) and its deployment (trailing length,
canopy radius) on topics of their own. A tick is fed to cluster.pairs.PairTracker — the one
ledger — in time order once all three are in, as `analyze`'s replay of the recording feeds it
(the same samples, the same events as analysis.playback builds them, the same parts), so the
live critical distance, closest approaches and clearances are `analyze`'s by construction.
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np

from para_sim_ros.analysis.playback import recorded_parts
from para_sim_ros.cluster import criteria
from para_sim_ros.cluster.pairs import PairTracker, stick_pairs
from para_sim_ros.physics.engine import Event
from para_sim_ros.physics.run import Sample
from para_sim_ros.physics.systems import System

#: Evaluated ticks kept waiting for their twists and deployment; past it the oldest is dropped, never
#: fed half (counted: a simulator that stopped publishing them).
MOST_WAITING = 2000


class PairFeed:
    """The adjacent pairs of one drop's stick, judged by the ledger as the ticks come."""

    def __init__(self, systems: Sequence[System]) -> None:
        self.systems = list(systems)
        self.ids = [s.id for s in self.systems]
        self.tracker = PairTracker(self.systems, report_pairs=stick_pairs(self.systems), breach_pairs=[])
        self.lines = np.array([s.parachute.system_length for s in self.systems], dtype=float)
        self.waiting: deque[tuple[float, np.ndarray, np.ndarray, np.ndarray, bool]] = deque()
        self.twists: dict[float, np.ndarray] = {}
        self.parts: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self.events: list[Event] = []  # not yet fed
        self.gaps: list[tuple[float, float]] = []  # (previous fed tick, tick) with announced ticks missed between
        self.fed = self.dropped = 0
        self.last_fed = -np.inf
        self.gap_open = False  # a tick was dropped since the last one fed
        self.last_dropped = -np.inf

    def add_events(self, events: Sequence[Event]) -> None:
        """Phase events as they arrive (message order)."""
        self.events.extend(events)

    def add_tick(self, t: float, position: np.ndarray, direction: np.ndarray, phase: np.ndarray, *,
                 after_gap: bool = False) -> None:
        """An evaluated tick: positions and path directions (n, 3), phase codes (n,) at it.

        after_gap: announced ticks before it were never evaluated (missed): what happened between
        the previous sample and this one is not known, and a critical instant there is not judged.
        """
        self.waiting.append((t, position, direction, np.asarray(phase, dtype=np.int64), after_gap))

    def add_twists(self, t: float, velocity: np.ndarray) -> None:
        """A tick's velocities over the ground (n, 3), m/s."""
        if len(velocity) == len(self.ids):
            self.twists[round(t, 9)] = velocity

    def add_deployment(self, t: float, segment: np.ndarray, radius: np.ndarray) -> None:
        """A tick's trailing lengths and canopy radii (n,), m."""
        if len(segment) == len(self.ids) == len(radius):
            self.parts[round(t, 9)] = (segment, radius)

    def feed(self) -> tuple[list[int], list[tuple[float, Sample]]]:
        """Feed every whole tick in order: (the report pairs whose critical distance is now known, the samples fed)."""
        lg = self.tracker.ledger
        before = np.isfinite(lg.t2)
        fed: list[tuple[float, Sample]] = []
        while self.waiting:
            t, pos, direction, phase, after_gap = self.waiting[0]
            key = round(t, 9)
            if key not in self.twists or key not in self.parts:
                # each topic is reliable and in order: once a later tick is whole, this one's lost
                # message will not come; nor, past MOST_WAITING, from a simulator that stopped sending it
                if len(self.waiting) <= MOST_WAITING and not self._later_whole():
                    break
                self.waiting.popleft()
                self.dropped += 1
                self.gap_open = True
                self.last_dropped = key
                continue
            self.waiting.popleft()
            if after_gap or self.gap_open or self.fed == 0 and t > 0.0:  # (a drop joined late: its start unseen)
                self.gaps.append((self.last_fed, t))
                self.gap_open = False
            vel, (segment, radius) = self.twists.pop(key), self.parts.pop(key)
            t = key  # the tick's time as the recording's replay takes it (analysis.playback: to the ns)
            due = [e for e in self.events if e.time <= t]
            self.events = [e for e in self.events if e.time > t]
            due.sort(key=lambda e: e.time)  # as the replay orders them (stable)
            parts = recorded_parts(self.lines, pos, direction, phase, segment, radius)
            sample = Sample(t, pos, vel, phase, tuple(due), parts)
            self.tracker.update(sample)
            fed.append((t, sample))
            self.fed += 1
            self.last_fed = key
        done = max(self.last_fed, self.last_dropped)
        for kept in (self.twists, self.parts):  # of ticks never evaluated (missed) or dropped: never fed
            for old in [k for k in kept if k <= done]:
                kept.pop(old)
        if not self.waiting:  # nothing evaluated waits for them: what came ahead of its tick's poses
            for kept in (self.twists, self.parts):
                while len(kept) > MOST_WAITING:
                    kept.pop(next(iter(kept)))
        return np.flatnonzero(np.isfinite(lg.t2) & ~before).tolist(), fed

    def _later_whole(self) -> bool:
        """Whether a tick after the first waiting one has its poses, twists and deployment in."""
        return any(round(w[0], 9) in self.twists and round(w[0], 9) in self.parts
                   for w in itertools.islice(self.waiting, 1, None))

    def critical(self, c: int) -> dict[str, Any]:
        """Report pair c at its critical instant: leader, follower, time s, distance m, Eq. 6 m, clearance m."""
        lg = self.tracker.ledger
        row = {"leader": self.ids[int(lg.rep_a[c])], "follower": self.ids[int(lg.rep_b[c])],
               "critical_time": float(lg.t2[c]), "critical_distance": float(lg.crit[c]),
               "safety_distance": float(lg.crit_thr[c]), "critical_clearance": float(lg.crit_cl[c]),
               "unjudged": self._in_gap(float(lg.t2[c]))}
        return {**row, "unsafe": criteria.judge(row, criteria.CRITICAL_DISTANCE) is True}

    def _in_gap(self, t: float) -> bool:
        """Whether sim time t falls where ticks were missed (its samples around it are not consecutive)."""
        return any(a - 1e-9 <= t <= b + 1e-9 for a, b in self.gaps)

    def pairs(self) -> list[dict[str, Any]]:
        """Every adjacent pair as `jump` and `analyze` report it, with the criteria each fails.

        Where ticks were missed the ledger measured across them: a critical instant among them is
        not judged (its distance, and the closest from it on), and no pair passes the criteria
        that look at every moment (the closest approach, the clearance) for moments unseen.
        """
        rows = [p.as_dict() for p in self.tracker.reports()]
        if self.gaps:
            for row in rows:
                t2 = row["critical_time"]
                if isinstance(t2, float) and self._in_gap(t2):
                    row.update(critical_distance=None, critical_clearance=None, deployed_min_distance=None)
                row[criteria.UNSEEN] = True
        return criteria.with_criteria(rows)
