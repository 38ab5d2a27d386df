"""The exceptions every layer shares: bad input (ConfigError), bad command-line usage (UsageError).

A leaf module (it imports nothing of the package), so the physics, the studies, the nodes and
the command line all raise and catch the same types without importing each other for them.
Every ConfigError is reported as one line naming the field, exit status 2.
"""

from __future__ import annotations

#: Exit status when a safety check failed or its result is not valid: the monitor's warnings
#: disagree with the offline recomputation, it left ticks unevaluated, or too many Monte Carlo
#: runs failed (0 ok, 1 internal failure, 2 bad input).
DISAGREE = 3
#: Longest error message, characters (a value's repr can be megabytes: the line stays one line).
MAX_MESSAGE = 400


class ConfigError(ValueError):
    """A parameter is missing, unknown, of the wrong type or outside its range."""

    def __init__(self, name: str, message: str) -> None:
        name, message = str(name)[:120], " ".join(str(message).split())
        if len(message) > MAX_MESSAGE:
            message = message[:MAX_MESSAGE] + "… (cut)"
        super().__init__(f"{name}: {message}")
        self.name = name


class UsageError(ConfigError):
    """Bad command-line usage (reported like any bad input: one line, exit 2)."""


class NumericalError(RuntimeError):
    """The state of a jumper stopped being finite: the inputs are outside what the model can fly.

    Each value may be in its range while together they are not flyable (a 6.8 kg system under a
    2,000 m² canopy): the command line reports it as bad input (exit 2).
    """
