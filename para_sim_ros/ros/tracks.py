"""What the monitor knows of each jumper and each tick: phase events in time order, received poses.

Plain bookkeeping (no DDS, no physics): a Track answers "which phase was this jumper in at
sim time t?" from the simulator's exact events only, a Tick is one received pose array.
"""

from __future__ import annotations

import bisect
import heapq
from dataclasses import dataclass, field

import numpy as np

from para_sim_ros.physics.dynamics import Phase
from para_sim_ros.physics.parameters import Parachute

AIRBORNE = ("deploying", "inflating", "descending")
PHASE_CODES = {p.label: int(p) for p in Phase}


@dataclass
class Track:
    """One jumper: parachute and phase events (time s, phase), line stretch (time s, speed m/s)."""

    parachute: Parachute
    times: list[float] = field(default_factory=list)
    phases: list[str] = field(default_factory=list)
    stretch: tuple[float, float] | None = None
    joined: tuple[float, str] | None = None  # (stamp s, phase) of the stick's phases when the monitor joined

    def phase_at(self, t: float) -> str:
        """The phase at sim time t from the simulator's exact phase events; before any, aboard.

        Never a later phase message: a lagging monitor evaluating an old tick would otherwise
        see a jumper that exits after it as already deploying (false warnings at 100 jumpers).
        The one exception is a monitor that joined after the events' history: from the stamp of
        the phases it found latched on joining, a jumper without events has that phase.
        """
        k = bisect.bisect_right(self.times, t + 1e-9)
        if k:
            return self.phases[k - 1]
        return self.joined[1] if self.joined is not None and t >= self.joined[0] - 1e-9 else "aboard"

    def add(self, t: float, phase: str, speed: float | None) -> None:
        """One phase event, kept in time order."""
        k = bisect.bisect_right(self.times, t)
        self.times.insert(k, t)
        self.phases.insert(k, phase)
        if phase == "inflating" and speed is not None:
            self.stretch = (t, speed)


@dataclass
class Tick:
    """One received pose array: sim time s, positions and path directions (n × 3), send time (wall s), drop."""

    t: float
    position: np.ndarray
    direction: np.ndarray
    sent: float
    drop: int  # how many times the pose stream had gone back in time when it came (its drop's index)


class StickPhases:
    """Every jumper's phase code at the ticks a monitor evaluates, in time order: Track.phase_at for a whole stick.

    Each event is applied once, when the first tick at or after it is asked for (a heap of the
    events not yet due), so a tick of 1,000 jumpers costs its few new events, not 1,000 lookups
    (a tenth of the monitor's time at 1,000 jumpers, 50 Hz). Phases only advance in a drop, so the
    latest event up to t is the highest phase. A jumper without an event by then has the phase
    the monitor joined with, from the joined stamp on, else aboard.
    """

    def __init__(self, n: int) -> None:
        self.codes = np.zeros(n, dtype=np.int64)  # from events
        self.seen = np.zeros(n, dtype=np.bool_)
        self.due: list[tuple[float, int, int]] = []
        self.joined_at = np.inf
        self.joined = np.zeros(n, dtype=np.int64)

    def add(self, k: int, t: float, phase: str) -> None:
        """Jumper k's event at sim time t (s): phase from then on."""
        heapq.heappush(self.due, (t, k, PHASE_CODES[phase]))

    def join(self, stamp: float, phases: list[str | None]) -> None:
        """The phases latched when the monitor joined (None: unknown, aboard)."""
        self.joined_at = stamp
        self.joined = np.array([PHASE_CODES.get(p, 0) if p is not None else 0 for p in phases], dtype=np.int64)

    def at(self, t: float) -> np.ndarray:
        """(n,) phase codes at sim time t, s (not earlier than any time asked before)."""
        while self.due and self.due[0][0] <= t + 1e-9:
            _, k, code = heapq.heappop(self.due)
            self.codes[k] = max(self.codes[k], code)
            self.seen[k] = True
        rest = self.joined if t >= self.joined_at - 1e-9 else np.zeros_like(self.codes)
        return np.where(self.seen, self.codes, rest)
