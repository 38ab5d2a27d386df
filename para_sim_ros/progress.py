"""A small progress bar on stderr for long runs."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """Progress bar: redrawn in place on a terminal, one line per 10 % otherwise."""

    def __init__(self, label: str, *, stream: TextIO | None = None, width: int = 30) -> None:
        self.label, self.width = label, width
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self.start = time.monotonic()
        self.last_decile = -1

    def __call__(self, fraction: float, note: str = "") -> None:
        """Show progress in [0, 1]."""
        fraction = min(max(fraction, 0.0), 1.0)
        filled = int(round(fraction * self.width))
        bar = "#" * filled + "." * (self.width - filled)
        text = f"{self.label} [{bar}] {100 * fraction:5.1f} % {time.monotonic() - self.start:6.1f} s {note}"
        if self.tty:
            self.stream.write("\r" + text + ("\n" if fraction >= 1.0 else ""))
        elif int(fraction * 10) > self.last_decile:
            self.last_decile = int(fraction * 10)
            self.stream.write(text + "\n")
        self.stream.flush()
