"""Units a planner types and reads: knots, feet, pounds beside SI, through one table.

Every value of the parameter registry is SI (physics/registry.py: its unit column). A length,
speed or mass may also be typed with a unit (``130kt``, ``1250ft``, ``250lb``, ``15mph``), in a
parameter file, a ``--set`` or a node's parameter alike; ``to_si`` converts it by the table
below, and ``Display`` writes SI values back in a system of units for reading (``--units
aviation``: kt, ft, lb). The factors are exact by definition:

- foot 0.3048 m, pound 0.45359237 kg, statute mile 1609.344 m (the international yard and
  pound agreement of 1959); nautical mile 1852 m (International Hydrographic Conference, 1929),
  so a knot is 1852/3600 m/s.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from para_sim_ros.errors import ConfigError

#: Foot, m (exact).
FOOT = 0.3048
#: Pound, kg (exact).
POUND = 0.45359237
#: Nautical mile, m (exact).
NAUTICAL_MILE = 1852.0
#: Statute mile, m (exact).
MILE = 1609.344
#: Knot, m/s: a nautical mile an hour.
KNOT = NAUTICAL_MILE / 3600.0

#: Per SI unit of the registry: every unit a value may be typed in, and its factor to that SI unit.
TYPED: dict[str, dict[str, float]] = {
    "m": {"m": 1.0, "km": 1000.0, "ft": FOOT, "nmi": NAUTICAL_MILE},
    "m/s": {"m/s": 1.0, "km/h": 1000.0 / 3600.0, "kt": KNOT, "kn": KNOT, "mph": MILE / 3600.0, "ft/s": FOOT},
    "kg": {"kg": 1.0, "lb": POUND},
}

#: A number and a unit: "130kt", "1250 ft", "-2.5e1 m/s".
_QUANTITY = re.compile(r"\s*([-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-z/]+)\s*")


def to_si(name: str, text: str, *, si: str) -> float:
    """The SI value (in `si`, the registry's unit of `name`) of a number typed with a unit; ConfigError if not one.

    The error names the field and the units it takes, and never repeats more of the text than a
    short prefix (a value may come from a foreign file).
    """
    units = TYPED.get(si)
    if units is None:
        raise ConfigError(name, f"expected a number in {si or 'its unit'}, got the text {text[:20]!r}"
                                if si else f"expected a number, got the text {text[:20]!r}")
    match = _QUANTITY.fullmatch(text)
    if match is None or match.group(2) not in units:
        raise ConfigError(name, f"expected a number in {si}, or one with a unit of {', '.join(units)} "
                                f"(for example 130kt), got {text[:20]!r}")
    return float(match.group(1)) * units[match.group(2)]


def echo(name: str, text: str, *, si: str, value: float) -> str:
    """The line a converted value is echoed with, once: both units."""
    return f"{name} = {text.strip()} = {value:.6g} {si}"


@dataclass(frozen=True)
class Display:
    """A system of units for reading: the name and factor each SI unit is written in."""

    name: str
    units: dict[str, tuple[str, float]]  # SI unit -> (shown unit, its size in SI)

    def value(self, x: float | None, si: str) -> float | None:
        """The value x (in SI unit `si`) in this system's unit for it (None stays None)."""
        if x is None:
            return None
        return x / self.units.get(si, (si, 1.0))[1]

    def unit(self, si: str) -> str:
        """The unit this system writes an SI unit in."""
        return self.units.get(si, (si, 1.0))[0]


SI = Display("si", {})
AVIATION = Display("aviation", {"m": ("ft", FOOT), "m/s": ("kt", KNOT), "kg": ("lb", POUND)})
#: The systems `--units` takes.
DISPLAYS = {d.name: d for d in (SI, AVIATION)}
