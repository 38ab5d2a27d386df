"""The Monte Carlo `dispersion:` block (DESIGN §8) and the draws of one run from it.

Run i draws from ``numpy.random.SeedSequence([seed, i])``, spawned into one stream per
dispersed quantity (OpenRocket's practice of a stream per parameter; see REFERENCES), so a
run depends only on (seed, i) and switching one quantity's dispersion on or off leaves the
draws of the others as they were.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.errors import ConfigError
from para_sim_ros.physics import wind as air
from para_sim_ros.physics.config_text import parse_yaml, read_config_text
from para_sim_ros.physics.parameters import SPECS, Scenario, check_value
from para_sim_ros.physics.systems import System, track_axes
from para_sim_ros.physics.turbulence import LEVELS

#: Dispersed quantities: the largest spread accepted (σ or half-width) and its unit.
QUANTITIES: dict[str, tuple[float, str]] = {
    "exit_time": (5.0, "s"),           # per jumper, added to the schedule's exit time
    "mass": (100.0, "kg"),             # per jumper, added to the airborne mass
    "fill_constant": (5.0, ""),        # per jumper, added to n of S_m = n·D0
    "drag_area": (0.5, ""),            # per jumper, relative: (CA)0 × (1 + ε)
    "wind.speed": (30.0, "m/s"),       # per run, added to wind.speed (or every row of a table)
    "wind.direction": (180.0, "deg"),  # per run, added to wind.direction (or every row)
    "release.along": (1000.0, "m"),    # per aircraft, its navigation error along the track (+ ahead)
    "release.across": (1000.0, "m"),   # per aircraft, across the track (+ left)
    "release.time": (10.0, "s"),       # per aircraft, added to its green light (every exit of its stick)
}
#: The order of the random streams spawned from SeedSequence([seed, i]); never reorder.
STREAMS = ("exit_time", "mass", "fill_constant", "drag_area", "wind.speed", "wind.direction", "wind_ensemble",
           "turbulence", "release.along", "release.across", "release.time")
#: Smallest values a draw may take (a normal draw is clipped there, and says so in the docs):
#: a mass 1 kg above the rig's, a fill constant of 0.5, 10 % of the drag area, calm air.
MIN_FILL_CONSTANT = 0.5
MIN_DRAG_FACTOR = 0.1
MIN_MASS_ABOVE_RIG = 1.0


@dataclass(frozen=True)
class Spread:
    """One dispersed quantity: normal with standard deviation `size`, or uniform ±`size`."""

    dist: str
    size: float

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """N deviations from the nominal value."""
        if self.dist == "normal":
            return self.size * rng.standard_normal(n)
        return self.size * (2.0 * rng.random(n) - 1.0)


@dataclass(frozen=True)
class Dispersion:
    """What varies from run to run; an empty Dispersion makes every run the deterministic one."""

    spreads: dict[str, Spread] = field(default_factory=dict)
    turbulence: str = "none"
    ensemble: tuple[dict[str, Any], ...] = ()

    @property
    def empty(self) -> bool:
        """True when every run is the deterministic run."""
        return (not any(s.size for s in self.spreads.values()) and self.turbulence == "none"
                and not self.ensemble)


def _spread(name: str, entry: Any) -> Spread:
    """Validate one `{dist: normal|uniform, sigma|half_width: x}` entry."""
    field_ = f"dispersion.{name}"
    if not isinstance(entry, Mapping):
        raise ConfigError(field_, "expected {dist: normal, sigma: x} or {dist: uniform, half_width: x}, "
                          f"got {entry!r:.80}")
    dist = entry.get("dist", "normal")
    if dist not in ("normal", "uniform"):
        raise ConfigError(f"{field_}.dist", f"must be normal or uniform, got {dist!r:.40}")
    key = "sigma" if dist == "normal" else "half_width"
    unknown = set(entry) - {"dist", key}
    if unknown:
        raise ConfigError(field_, f"unknown key {sorted(unknown)[0]!r:.40} (a {dist} spread takes {key})")
    size = entry.get(key)
    high, unit = QUANTITIES[name]
    if isinstance(size, bool) or not isinstance(size, (int, float)) or not math.isfinite(size) \
            or not 0.0 <= size <= high:
        raise ConfigError(f"{field_}.{key}", f"expected a number in [0, {high:g}] {unit}".rstrip()
                          + f", got {size!r:.40}")
    return Spread(dist, float(size))


def _wind_member(k: int, entry: Any) -> dict[str, Any]:
    """One wind profile of the ensemble, as validated wind.* parameter values."""
    if not isinstance(entry, Mapping):
        raise ConfigError(f"dispersion.wind_ensemble[{k}]", "expected a mapping of wind parameters (profile, ...)")
    out = {}
    for key, value in entry.items():
        name = f"wind.{key}"
        if name not in SPECS or key in ("turbulence", "seed"):
            raise ConfigError(f"dispersion.wind_ensemble[{k}].{key}", "not a wind profile parameter")
        out[name] = check_value(name, value)
    return out


def parse(block: Any) -> Dispersion:
    """A validated Dispersion from the YAML `dispersion:` mapping (None or {} is no dispersion)."""
    if block is None:
        return Dispersion()
    if not isinstance(block, Mapping):
        raise ConfigError("dispersion", "expected a mapping of quantities to spreads")
    flat: dict[str, Any] = {}
    for key, value in block.items():
        if key in ("wind", "release") and isinstance(value, Mapping):
            flat.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            flat[str(key)] = value
    spreads: dict[str, Spread] = {}
    turbulence = "none"
    ensemble: tuple[dict[str, Any], ...] = ()
    for key, value in flat.items():
        if key in QUANTITIES:
            spreads[key] = _spread(key, value)
        elif key == "turbulence":
            if value not in LEVELS:
                raise ConfigError("dispersion.turbulence", f"must be one of {', '.join(LEVELS)}, got {value!r:.40}")
            turbulence = value
        elif key == "wind_ensemble":
            if not isinstance(value, Sequence) or isinstance(value, str) or not value:
                raise ConfigError("dispersion.wind_ensemble", "expected a non-empty list of wind profiles")
            ensemble = tuple(_wind_member(k, v) for k, v in enumerate(value))
        else:
            raise ConfigError(f"dispersion.{key}", "unknown quantity; one of " + ", ".join(
                [*QUANTITIES, "turbulence", "wind_ensemble"]))
    return Dispersion(spreads, turbulence, ensemble)


def load(path: str | Path, *, field_: str = "--dispersion") -> Dispersion:
    """The `dispersion:` block of a YAML file: at its top level, or among a node section's ros__parameters.

    Inside ros__parameters the file stays a valid ROS 2 parameter file (rcl parses the block as
    parameters the nodes never declare); a `wind_ensemble` (a list of mappings) needs the top level.
    """
    doc = parse_yaml(read_config_text(path, field=field_), field=f"{field_} {path}")
    if isinstance(doc, Mapping) and "dispersion" in doc:
        return parse(doc["dispersion"])
    for section in (doc.values() if isinstance(doc, Mapping) else ()):
        params = section.get("ros__parameters") if isinstance(section, Mapping) else None
        if isinstance(params, Mapping) and "dispersion" in params:
            return parse(params["dispersion"])
    raise ConfigError(field_, f"{path} has no dispersion: block (top level, or among ros__parameters' keys)")


@dataclass(frozen=True)
class Draw:
    """The inputs of one Monte Carlo run: its stick and its wind (a table or calm)."""

    index: int
    systems: tuple[System, ...]
    wind: air.WindTable | None
    time_shift: float  # s added to every exit so the earliest is at t >= 0


class Streams(Mapping[str, np.random.Generator]):
    """One generator per dispersed quantity for run `index` of a study seeded `seed`, made when first asked for.

    Stream k is child k of SeedSequence([seed, index]) (what its spawn(len(STREAMS)) hands out:
    the same entropy, spawn key (k,)), so a run draws what it always drew; a study that
    disperses 6 of the 11 quantities makes 6 generators (each 5 µs, a tenth of a drop's draw).
    """

    def __init__(self, seed: int, index: int) -> None:
        self._entropy = [seed, index]
        self._made: dict[str, np.random.Generator] = {}

    def __getitem__(self, name: str) -> np.random.Generator:
        if name not in self._made:
            if name not in STREAMS:
                raise KeyError(name)
            k = STREAMS.index(name)
            self._made[name] = np.random.default_rng(np.random.SeedSequence(self._entropy, spawn_key=(k,)))
        return self._made[name]

    def __iter__(self) -> Iterator[str]:
        return iter(STREAMS)

    def __len__(self) -> int:
        return len(STREAMS)


def streams(seed: int, index: int) -> Streams:
    """One generator per dispersed quantity for run `index` of a study seeded `seed` (``Streams``)."""
    return Streams(seed, index)


def wind_values(scenario: Scenario, dispersion: Dispersion, rng: Mapping[str, np.random.Generator]) -> dict[str, Any]:
    """The run's wind.* parameter values: the ensemble member drawn, then speed and direction spreads."""
    v = {k: val for k, val in scenario.values.items() if k.startswith("wind.")}
    if dispersion.ensemble:
        v.update(dispersion.ensemble[int(rng["wind_ensemble"].integers(len(dispersion.ensemble)))])
    ds = dispersion.spreads.get("wind.speed")
    dd = dispersion.spreads.get("wind.direction")
    e_s = float(ds.draw(rng["wind.speed"], 1)[0]) if ds else 0.0
    e_d = float(dd.draw(rng["wind.direction"], 1)[0]) if dd else 0.0
    if e_s or e_d:
        if v["wind.profile"] == "table":
            rows = (air.check_rows(v["wind.table"], field="wind.table") if v["wind.table"]
                    else air.read_csv(v["wind.table_file"])).copy()
            rows[:, 1] = np.maximum(rows[:, 1] + e_s, 0.0)
            rows[:, 2] = np.mod(rows[:, 2] + e_d, 360.0)
            v["wind.table"] = rows.ravel().tolist()
        else:
            v["wind.speed"] = max(v["wind.speed"] + e_s, 0.0)
            v["wind.direction"] = float(np.mod(v["wind.direction"] + e_d, 360.0))
    return v


def heights(scenario: Scenario, dispersion: Dispersion) -> np.ndarray:
    """Heights (m) on which every run's wind can be tabulated exactly: fixed by the inputs alone.

    The union of the base profile's heights, every ensemble member's and the gust grid's, so
    a run's wind (and so its result) never depends on which other runs share its batch.
    """
    base = {k: v for k, v in scenario.values.items() if k.startswith("wind.")}
    members = [base] + [{**base, **m} for m in dispersion.ensemble]
    tables = [air.mean_table({**v, "wind.speed": max(v["wind.speed"], 1.0)}, top=scenario.top)
              for v in members]  # the heights a law is tabulated on do not depend on its speed
    return air.grid(tables, top=scenario.top, turbulence=dispersion.turbulence != "none")


T = TypeVar("T")


def _replaced(obj: T, **changes: Any) -> T:
    """``dataclasses.replace`` for a frozen dataclass that checks nothing on construction (no __post_init__).

    Its fields copied, the changes written over them: what replace() builds, without its
    per-field introspection (20 calls a 10-jumper drop were a fifth of its draw). For System and
    Parachute as they are (plain fields in __dict__: test_montecarlo checks it equals replace());
    a class with a __post_init__ goes through replace().
    """
    if hasattr(obj, "__post_init__"):
        return replace(obj, **changes)  # type: ignore[type-var]  # a dataclass, as every caller's
    if not changes.keys() <= obj.__dict__.keys():
        raise TypeError(f"{type(obj).__name__} has no field {sorted(changes.keys() - obj.__dict__.keys())[0]!r}")
    new: T = object.__new__(type(obj))
    new.__dict__.update(obj.__dict__)
    new.__dict__.update(changes)
    return new


def draw(scenario: Scenario, dispersion: Dispersion, *, seed: int, index: int,
         base: Sequence[System] | None = None) -> Draw:
    """Run `index`'s stick and wind: the scenario with this run's deviations applied.

    base: the scenario's own stick (``build_stick(scenario)``), given by a caller that draws
    many runs of it.
    """
    rng = streams(seed, index)
    base = build_stick(scenario) if base is None else base
    n = len(base)
    sp = dispersion.spreads

    def dev(name: str) -> np.ndarray:
        return sp[name].draw(rng[name], n) if name in sp else np.zeros(n)

    top = scenario.top
    mean = air.mean_table(wind_values(scenario, dispersion, rng), top=top)
    level = dispersion.turbulence
    if level != "none":
        mean = air.with_gusts(air.resample(mean, air.grid([mean], top=top, turbulence=True)), level=level,
                              rng=rng["turbulence"])
    # per aircraft (one for a single stick): its navigation error and its green light's timing error
    planes = {a: q for q, a in enumerate(dict.fromkeys(s.aircraft for s in base))}
    which = np.array([planes[s.aircraft] for s in base])

    def per_aircraft(name: str) -> np.ndarray:
        return sp[name].draw(rng[name], len(planes))[which] if name in sp else np.zeros(n)

    nav_along, nav_across = per_aircraft("release.along"), per_aircraft("release.across")
    exits = np.array([s.exit_time for s in base]) + dev("exit_time") + per_aircraft("release.time")
    shift = max(0.0, -float(exits.min()))
    along, left = track_axes(scenario.heading)
    masses, fills, drags = dev("mass"), dev("fill_constant"), dev("drag_area")
    systems = []
    shifted: dict[tuple[float, float], np.ndarray] = {}  # (speed, altitude): the aircraft's ground velocity
    for k, s in enumerate(base):
        chute = s.parachute
        rig = chute.canopy_mass + chute.pilot_mass
        if fills[k] or drags[k]:
            chute = _replaced(chute, fill_constant=max(chute.fill_constant + fills[k], MIN_FILL_CONSTANT),
                            drag_area=chute.drag_area * max(1.0 + drags[k], MIN_DRAG_FACTOR))
        release = s.release
        if nav_along[k] or nav_across[k]:
            off = nav_along[k] * along + nav_across[k] * left
            release = (release[0] + float(off[0]), release[1] + float(off[1]))
        if shift:  # every exit `shift` s later, the aircraft starting that much earlier: the same doors, same places
            key = (s.speed, s.altitude)
            if key not in shifted:
                shifted[key] = air.ground_velocity(mean, speed=s.speed, along=along, z=s.altitude)
            ground = shifted[key]
            release = (release[0] - ground[0] * shift, release[1] - ground[1] * shift)
        systems.append(_replaced(s, mass=max(s.mass + masses[k], rig + MIN_MASS_ABOVE_RIG), parachute=chute,
                               exit_time=float(exits[k] + shift), release=release))
    return Draw(index, tuple(systems), mean, shift)
