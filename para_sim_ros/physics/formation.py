"""A formation of aircraft: where each flies relative to the lead, when its stick goes, and how many it carries.

Parameters (flat, as ROS parameters must be; DESIGN §9 "Formation"):

- ``formation.offsets``: rows [along, across, up] m of each aircraft from the lead (the first
  row, [0, 0, 0]); along is + ahead on the track, across + left of it (REP 103), up + above.
- or ``formation.pattern.*``: elements of ``ships`` aircraft in trail, ``in_trail`` m between
  element leads, ``lateral`` m between neighbours across, ``stagger`` m each wingman rank
  behind its element lead (a V; 0: line abreast), ``step_up`` m each element above the one ahead.
- ``formation.delays``: s per aircraft added to its green light (a timing error, or a release
  on the lead's signal: delay = along / speed).
- ``formation.sticks``: how many of ``stick.masses`` each aircraft carries, in order (empty:
  every aircraft carries the whole of ``stick.masses``).
- ``formation.speeds``, ``formation.queues``, ``formation.intervals``, ``formation.exit_widths``:
  each aircraft's own airspeed and exit (empty: ``aircraft.speed`` and the ``stick.*`` values).

The timing rule: every aircraft flies the lead's track and heading at its own airspeed (the
same speed for all keeps the formation rigid in the air mass) and gives its green light when
it reaches the lead's release point's along-track position, after ``-along / speed`` s, plus
its delay. The offsets hold at the lead's green light; the formation's clock starts at its
first exit.

Numbers a pattern is given (REFERENCES.md "Formations", a unit history quoted by a public
article, *unverified*, so estimates): 25–100 ft (7.6–30.5 m) between aircraft of a V, about
1,000 ft (305 m) from one nine-ship V to the next; the standard building block is the two-ship
element (AFI 11-2C-130V3 ch. 18).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from para_sim_ros.errors import ConfigError

#: Two aircraft given closer than this, m, are one aircraft given twice (refused). Real
#: formations keep 7.6 m or more (REFERENCES.md); the floor only catches a duplicated row.
MIN_AIRCRAFT_SPACING = 1.0
#: The per-aircraft lists (empty: the common value for every aircraft).
PER_AIRCRAFT = ("formation.delays", "formation.sticks", "formation.speeds", "formation.queues", "formation.intervals",
                "formation.exit_widths")
#: Latest green light of a formation, s after its first exit (stick.exit_times' own bound is 3,600 s;
#: a serial of 45 aircraft a mile long passes in under 30 s at 67 m/s).
MAX_GREEN_LIGHT = 600.0
#: Largest formation, aircraft (a 45-plane serial is the largest REFERENCES.md cites).
MAX_AIRCRAFT = 100


@dataclass(frozen=True, kw_only=True)
class Aircraft:
    """One aircraft of a formation.

    id ``a1``...; offset (along, across, up) m from the lead; delay s added to its green light;
    first, count: its slice of stick.masses (exit order); speed m/s, queues, interval s and
    exit_width m of its own stick (the stick's by default).
    """

    id: str
    along: float
    across: float
    up: float
    delay: float
    first: int
    count: int
    speed: float
    queues: int
    interval: float
    exit_width: float


def pattern_offsets(*, elements: int, ships: int, in_trail: float, lateral: float, stagger: float,
                    step_up: float) -> list[tuple[float, float, float]]:
    """[along, across, up] of each aircraft of `elements` elements of `ships` in trail, lead first.

    In an element, ship 0 leads; ships 1, 2, ... alternate right and left of it, rank r = (s + 1) // 2
    out at r·lateral and r·stagger behind; element e flies e·in_trail behind the first and e·step_up above.
    """
    out = []
    for e in range(elements):
        for s in range(ships):
            rank = (s + 1) // 2
            side = -1.0 if s % 2 else 1.0  # odd ships right (-y), even ones left
            out.append((-e * in_trail - rank * stagger, side * rank * lateral if s else 0.0, e * step_up))
    return out


def formation_from_values(v: Mapping[str, Any]) -> tuple[Aircraft, ...]:
    """The validated formation of a flat value dict (empty: one aircraft, no formation)."""
    offsets = v["formation.offsets"]
    elements = v["formation.pattern.elements"]
    if offsets and elements:
        raise ConfigError("formation.pattern.elements", "give the aircraft as formation.offsets or as a pattern, "
                          "not both")
    if elements:
        rows = pattern_offsets(elements=elements, ships=v["formation.pattern.ships"],
                               in_trail=v["formation.pattern.in_trail"], lateral=v["formation.pattern.lateral"],
                               stagger=v["formation.pattern.stagger"], step_up=v["formation.pattern.step_up"])
        field = "formation.pattern"
    else:
        rows = [tuple(offsets[i:i + 3]) for i in range(0, len(offsets), 3)]
        field = "formation.offsets"
    n_stick = len(v["stick.masses"])
    for name in PER_AIRCRAFT:
        if v[name] and not rows:
            raise ConfigError(name, "is per aircraft: give formation.offsets or formation.pattern.elements")
    if not rows:
        return ()
    if len(rows) > MAX_AIRCRAFT:
        raise ConfigError(field, f"{len(rows)} aircraft: at most {MAX_AIRCRAFT}")
    if any(x != 0.0 for x in rows[0]):
        raise ConfigError("formation.offsets[0]", "the first aircraft is the lead: its offset is [0, 0, 0]")
    for i, a in enumerate(rows):
        for j in range(i):
            if math.dist(a, rows[j]) < MIN_AIRCRAFT_SPACING:
                raise ConfigError(f"{field}[{i}]", f"aircraft {i + 1} overlaps aircraft {j + 1} (closer than "
                                  f"{MIN_AIRCRAFT_SPACING:g} m): every aircraft needs its own place")
    per = {name: _per_aircraft(v, name, len(rows), default) for name, default in (
        ("formation.delays", 0.0), ("formation.speeds", v["aircraft.speed"]), ("formation.queues", v["stick.queues"]),
        ("formation.intervals", v["stick.interval"]), ("formation.exit_widths", v["stick.exit_width"]))}
    for i, q in enumerate(per["formation.queues"]):
        if q not in (1.0, 2.0):
            raise ConfigError(f"formation.queues[{i}]", f"expected 1 or 2 exit queues, got {q:g}")
    sticks = _sticks(v["formation.sticks"], aircraft=len(rows), stick=n_stick)
    out, first = [], 0
    for k, (row, count) in enumerate(zip(rows, sticks, strict=True)):
        out.append(Aircraft(id=f"a{k + 1}", along=float(row[0]), across=float(row[1]), up=float(row[2]),
                            delay=per["formation.delays"][k], first=first if v["formation.sticks"] else 0, count=count,
                            speed=per["formation.speeds"][k], queues=int(per["formation.queues"][k]),
                            interval=per["formation.intervals"][k], exit_width=per["formation.exit_widths"][k]))
        first += count
    lights = green_lights(out)
    k = max(range(len(out)), key=lambda i: lights[i])
    if lights[k] > MAX_GREEN_LIGHT:
        cause = f"formation.delays[{k}]" if out[k].delay else field  # the along offsets' spread
        raise ConfigError(cause, f"aircraft a{k + 1}'s green light comes {lights[k]:.0f} s after the formation's "
                          f"first exit: at most {MAX_GREEN_LIGHT:g} s (one drop, not a stream)")
    return tuple(out)


def _per_aircraft(v: Mapping[str, Any], name: str, aircraft: int, default: float) -> list[float]:
    """A per-aircraft list, one entry an aircraft (empty: `default` for each)."""
    given = v[name]
    if not given:
        return [float(default)] * aircraft
    if len(given) != aircraft:
        raise ConfigError(name, f"has {len(given)} entries for {aircraft} aircraft (or leave it empty)")
    return [float(x) for x in given]


def _sticks(sticks: Sequence[float], *, aircraft: int, stick: int) -> list[int]:
    """Each aircraft's number of systems: formation.sticks partitions stick.masses; empty, each carries all."""
    if not sticks:
        return [stick] * aircraft
    if len(sticks) != aircraft:
        raise ConfigError("formation.sticks", f"has {len(sticks)} entries for {aircraft} aircraft (or leave it empty)")
    counts = []
    for i, c in enumerate(sticks):
        if c != int(c) or c < 1:
            raise ConfigError(f"formation.sticks[{i}]", f"expected a whole number of systems >= 1, got {c:g}")
        counts.append(int(c))
    if sum(counts) != stick:
        raise ConfigError("formation.sticks", f"adds up to {sum(counts)} systems, stick.masses lists {stick} "
                          "(every aircraft's stick in order, the lead's first)")
    return counts


def total_systems(formation: Sequence[Aircraft], stick: int) -> int:
    """Systems the formation flies (one aircraft: the stick)."""
    return sum(a.count for a in formation) if formation else stick


def green_lights(formation: Sequence[Aircraft]) -> list[float]:
    """Each aircraft's first exit, s from the formation's first (the timing rule of this module)."""
    raw = [-a.along / a.speed + a.delay for a in formation]
    t0 = min(raw)
    return [t - t0 for t in raw]
