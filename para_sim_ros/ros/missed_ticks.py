"""Which ticks the simulator announced were evaluated: the monitor's coverage, the missed ones as spans.

A tick the simulator announced (its phase events' stamp) and the monitor never evaluated is
missed: never an all-clear. Consecutive misses make one span [first, last] in sim s. Plain
Python (no ROS): the monitor node keeps one (ros/monitor.py).
"""

from __future__ import annotations

from collections import deque

#: Two stamps closer than this are the same tick, s.
SAME_TICK = 1e-9


class MissedTicks:
    """Announced ticks not yet accounted for, and the spans of those never evaluated."""

    def __init__(self) -> None:
        self.announced: deque[float] = deque()  # ticks the simulator announced, not yet accounted for
        self.missed_spans: list[list[float]] = []  # [first, last] sim s of ticks never evaluated
        self._missing = False  # the last tick accounted for was missed (consecutive misses make one span)

    def announce(self, stamp: float) -> None:
        """The simulator announced a tick at `stamp` (later than every one before)."""
        self.announced.append(stamp)

    def account(self, t: float | None) -> int:
        """Tick t is evaluated: the announced ones before it (all, if None) were not. Returns how many missed."""
        missed = 0
        while self.announced and (t is None or self.announced[0] < t - SAME_TICK):
            tick = self.announced.popleft()
            missed += 1
            if self._missing:
                self.missed_spans[-1][1] = tick
            else:
                self.missed_spans.append([tick, tick])
            self._missing = True
        if t is not None:
            if self.announced and abs(self.announced[0] - t) <= SAME_TICK:
                self.announced.popleft()
            self._missing = False
        return missed

    def spans(self) -> list[str]:
        """The missed ticks as 't0-t1' spans in sim s."""
        return [f"{a:.3f}-{b:.3f}" for a, b in self.missed_spans]

    def spans_text(self) -> str:
        """The missed spans comma-separated ('' if none)."""
        return ",".join(self.spans())
