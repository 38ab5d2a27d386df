"""Scenario parameters as typed dataclasses (Parachute, Scenario) and the scenario's document.

Values are validated by the registry (``physics.registry``: names, units, ranges, sources),
whose names are also importable from here; a Scenario is built from validated values only.
The same ROS 2 parameter YAML feeds the offline CLI and the nodes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from para_sim_ros.errors import ConfigError
from para_sim_ros.physics.atmosphere import MAX_ALTITUDE, MIN_ALTITUDE
from para_sim_ros.physics.config_text import MAX_CONFIG_BYTES, parse_yaml
from para_sim_ros.physics.formation import Aircraft, formation_from_values, total_systems
from para_sim_ros.physics.profiles import PROFILE_KEYS, PROFILES
from para_sim_ros.physics.registry import (  # the registry's names, as every importer has them
    DISPERSION_KEY as DISPERSION_KEY,
)
from para_sim_ros.physics.registry import MIN_DIAGNOSTICS_RATE_HZ as MIN_DIAGNOSTICS_RATE_HZ
from para_sim_ros.physics.registry import PER_JUMPER_LIMIT as PER_JUMPER_LIMIT
from para_sim_ros.physics.registry import SPECS as SPECS
from para_sim_ros.physics.registry import Spec as Spec
from para_sim_ros.physics.registry import check_value as check_value
from para_sim_ros.physics.registry import conversions as conversions
from para_sim_ros.physics.registry import flatten as flatten
from para_sim_ros.physics.registry import load_yaml as load_yaml
from para_sim_ros.physics.registry import node_parameters as node_parameters
from para_sim_ros.physics.registry import parse_override as parse_override


@dataclass(frozen=True, kw_only=True)
class Parachute:
    """Main canopy, lines and pilot chute of one system (paper Table 1, §3.1 and Eq. 1-5).

    nominal_diameter D0 (m); drag_area (CA)0 (m²); system_length L0 (m), the lines (Eq. 6);
    canopy_length (m), the stretched canopy paid out after them (deployed length L0 + this);
    inflation_law: Eq. 5's argument, path distance since line stretch ("distance") or
    line-stretch speed × time since ("time");
    pilot_drag_area (CA)ys (m²); canopy_mass m_s of canopy and lines (kg);
    pilot_mass of pilot chute and bag (kg); deployment_force F_LD (N);
    fill_constant n = S_m/D0 (-); initial_fill_fraction S1/S_m (-);
    initial_drag_fraction k1·S1/(CA)0 (-); added_mass_coefficient k_a (-);
    projected_diameter_ratio Dp/D0 of the inflated canopy (-).
    """

    nominal_diameter: float
    drag_area: float
    system_length: float
    canopy_length: float
    inflation_law: str
    pilot_drag_area: float
    canopy_mass: float
    pilot_mass: float
    deployment_force: float
    fill_constant: float
    initial_fill_fraction: float
    initial_drag_fraction: float
    added_mass_coefficient: float
    projected_diameter_ratio: float

    @property
    def deployed_length(self) -> float:
        """m: lines and canopy, the length the bag pays out before line (canopy) stretch."""
        return self.system_length + self.canopy_length

    @property
    def fill_distance(self) -> float:
        """S_m, m: inflation distance to full inflation, French's constant n·D0."""
        return self.fill_constant * self.nominal_diameter

    @property
    def initial_fill_distance(self) -> float:
        """S1, m: end of the linear initial stage of Eq. 5."""
        return self.initial_fill_fraction * self.fill_distance

    @property
    def k1(self) -> float:
        """k1, m²/m: slope of the initial linear stage of Eq. 5."""
        return self.initial_drag_fraction * self.drag_area / self.initial_fill_distance

    @property
    def beta(self) -> float:
        """beta, m²/m⁴: Eq. 5 quartic coefficient from continuity at S_m."""
        s1, sm = self.initial_fill_distance, self.fill_distance
        return (self.drag_area - self.k1 * sm) / (sm - s1) ** 4

    @property
    def safety_radius(self) -> float:
        """D0/2, m: the inflated leader's share of the Eq. 6 safety distance."""
        return self.nominal_diameter / 2.0


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A validated stick scenario: aircraft, drop zone, systems, schedule and numerics."""

    speed: float
    altitude: float
    elevation: float
    masses: tuple[float, ...]
    queues: int
    interval: float
    exit_width: float
    exit_times: tuple[float, ...]
    parachute: Parachute
    parachutes: tuple[Parachute, ...]
    jumper_drag_area: float
    dt: float
    dt_descent: float
    start_phase: str
    heading: float = 90.0
    release: tuple[float, float] = (0.0, 0.0)
    formation: tuple[Aircraft, ...] = ()  # empty: one aircraft (physics.formation)
    wind: Any = field(default=None, repr=False, compare=False)  # physics.wind.WindTable or None (calm)
    values: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> Scenario:
        """Validate a flat dict of parameter values (the model profile's and the defaults fill the rest).

        The profile named by ``model`` sets every constant of PROFILE_KEYS; a value given for one
        of them (not None: a node's parameter left unset arrives as None) is the caller's and wins.
        """
        v = {name: spec.default for name, spec in SPECS.items()}
        v["model"] = check_value("model", values.get("model", v["model"]))
        v.update(PROFILES[v["model"]])
        for name, value in values.items():
            if value is None and name in PROFILE_KEYS:
                continue
            v[name] = check_value(name, value)
        v = read_files(v)
        _check_consistency(v)
        formation = _checked_formation(v)
        from para_sim_ros.physics.wind import wind_table

        chute = Parachute(**{k.split(".", 1)[1]: v[k] for k in SPECS if k.startswith("parachute.")})
        return cls(
            speed=v["aircraft.speed"],
            altitude=v["aircraft.altitude"],
            elevation=v["drop_zone.elevation"],
            masses=tuple(v["stick.masses"]),
            queues=v["stick.queues"],
            interval=v["stick.interval"],
            exit_width=v["stick.exit_width"],
            exit_times=tuple(v["stick.exit_times"]),
            parachute=chute,
            parachutes=_per_system_parachutes(chute, v),
            jumper_drag_area=v["jumper.drag_area"],
            dt=v["physics.dt"],
            dt_descent=v["physics.dt_descent"],
            start_phase=v["physics.start_phase"],
            heading=v["aircraft.heading"],
            release=(v["aircraft.release"][0], v["aircraft.release"][1]),
            formation=formation,
            wind=wind_table(v, top=_top(v["aircraft.altitude"], formation)),
            values=v,
        )

    @property
    def top(self) -> float:
        """The highest exit, m above the drop zone (the wind is tabulated up to it)."""
        return _top(self.altitude, self.formation)

    @property
    def systems(self) -> int:
        """How many systems fly: the stick, or every aircraft's stick of the formation."""
        return total_systems(self.formation, len(self.masses))

    @classmethod
    def load(cls, path: str | Path | None = None, overrides: Mapping[str, Any] | None = None) -> Scenario:
        """Load a parameter YAML (or the defaults), apply ``--set`` overrides, validate."""
        values = load_yaml(path) if path is not None else {}
        values.update(overrides or {})
        return cls.from_values(values)


#: Per-system override lists and the Parachute field each replaces.
OVERRIDES = {"stick.drag_areas": "drag_area", "stick.nominal_diameters": "nominal_diameter",
             "stick.system_lengths": "system_length"}


def _per_system_parachutes(chute: Parachute, v: Mapping[str, Any]) -> tuple[Parachute, ...]:
    """One Parachute per system: the common one with any per-system overrides applied."""
    out = []
    for k in range(len(v["stick.masses"])):
        changes = {f: v[key][k] for key, f in OVERRIDES.items() if v[key]}
        out.append(replace(chute, **changes) if changes else chute)
    return tuple(out)


#: Largest stick, systems: the engine flies 10,000 in 226 MB and ~1 s (bench/results.json); a
#: live graph or a pair analysis of more is not something this product has been measured at.
MAX_SYSTEMS = 10_000


def _top(altitude: float, formation: tuple[Aircraft, ...]) -> float:
    """The highest exit of a stick or formation, m above the drop zone."""
    return altitude + max((a.up for a in formation), default=0.0)


def _checked_formation(v: Mapping[str, Any]) -> tuple[Aircraft, ...]:
    """The formation of `v` (empty: one aircraft), every aircraft's exit height inside the atmosphere."""
    formation = formation_from_values(v)
    n = total_systems(formation, len(v["stick.masses"]))
    if n > MAX_SYSTEMS:
        raise ConfigError("formation", f"{n} systems in all: at most {MAX_SYSTEMS} (every aircraft's stick together)")
    for k, a in enumerate(formation):
        h = v["aircraft.altitude"] + a.up
        if h <= 0.0 or h + v["drop_zone.elevation"] > MAX_ALTITUDE:
            raise ConfigError(f"formation: aircraft a{k + 1}", f"exits {h:g} m above the drop zone: it must be above "
                              f"the ground and below {MAX_ALTITUDE:.0f} m above MSL (the ISA troposphere model)")
    return formation


def _check_consistency(v: Mapping[str, Any]) -> None:
    """Cross-field rules that single ranges cannot express."""
    origin = v["drop_zone.origin"]
    if origin and len(origin) != 2:
        raise ConfigError("drop_zone.origin", f"expected [latitude, longitude] (WGS-84, degrees) or [] for none, "
                                              f"got {len(origin)} numbers")
    if origin and not -90.0 <= origin[0] <= 90.0:
        raise ConfigError("drop_zone.origin[0]", f"latitude {origin[0]:g} is outside [-90, 90] degrees")
    if origin and not -180.0 <= origin[1] < 180.0:
        raise ConfigError("drop_zone.origin[1]", f"longitude {origin[1]:g} is outside [-180, 180) degrees")
    masses = v["stick.masses"]
    if not masses:
        raise ConfigError("stick.masses", "must list at least one system mass (kg)")
    if len(masses) > MAX_SYSTEMS:
        raise ConfigError("stick.masses", f"{len(masses)} systems: at most {MAX_SYSTEMS} in one stick")
    rig = v["parachute.canopy_mass"] + v["parachute.pilot_mass"]
    for i, m in enumerate(masses):
        if m <= rig:
            raise ConfigError(
                f"stick.masses[{i}]",
                f"{m:g} kg must exceed the parachute's canopy + pilot mass {rig:g} kg",
            )
    for key in OVERRIDES:
        if v[key] and len(v[key]) != len(masses):
            raise ConfigError(key, f"has {len(v[key])} entries, stick.masses has {len(masses)} (or leave it empty)")
    times = v["stick.exit_times"]
    if times:
        if len(times) != len(masses):
            raise ConfigError("stick.exit_times", f"has {len(times)} entries, stick.masses has {len(masses)}")
        if any(b < a for a, b in zip(times, times[1:], strict=False)):
            raise ConfigError("stick.exit_times", "must be non-decreasing (s from the first exit)")
    top = v["aircraft.altitude"] + v["drop_zone.elevation"]
    if top > MAX_ALTITUDE or v["drop_zone.elevation"] < MIN_ALTITUDE:
        raise ConfigError(
            "aircraft.altitude",
            f"exit at {top:g} m above MSL is above the ISA troposphere model ({MAX_ALTITUDE:.0f} m); "
            "lower aircraft.altitude or drop_zone.elevation",
        )
    ratio = v["physics.dt_descent"] / v["physics.dt"]
    if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
        raise ConfigError("physics.dt_descent", f"must be a whole multiple of physics.dt ({v['physics.dt']:g} s)")
    if len(v["aircraft.release"]) != 2:
        raise ConfigError("aircraft.release", f"expected [east, north] in m, got {len(v['aircraft.release'])} numbers")
    frac = v["parachute.initial_drag_fraction"] / v["parachute.initial_fill_fraction"]
    if frac >= 1.0:
        raise ConfigError(
            "parachute.initial_drag_fraction",
            "must be below parachute.initial_fill_fraction, or Eq. 5 overshoots (CA)0 before S_m",
        )


def scenario_from_text(text: object, *, field: str) -> Scenario:
    """The scenario a simulator latches on airdrop/scenario (a `/**: ros__parameters:` document), validated."""
    if not isinstance(text, str) or len(text) > MAX_CONFIG_BYTES:
        raise ConfigError(field, f"not a parameter document of at most {MAX_CONFIG_BYTES} bytes")
    doc = parse_yaml(text, field=field)
    if not isinstance(doc, dict) or not isinstance(doc.get("/**"), dict) \
            or not isinstance(doc["/**"].get("ros__parameters"), dict):
        raise ConfigError(field, "not a /**: ros__parameters: document")
    values = flatten(doc["/**"]["ros__parameters"])
    if values.get("wind.table_file"):  # a reader of what it hears opens no path it is handed
        raise ConfigError(f"{field}: wind.table_file", "a scenario carries its sounding's rows (wind.table), "
                          "never a file path")
    return Scenario.from_values(values)


def read_files(values: Mapping[str, Any]) -> dict[str, Any]:
    """The values with wind.table_file's sounding read into wind.table and the path cleared.

    A file named by a parameter is read once, when the values are first validated; what is
    kept, latched, re-flown and re-read after a reset is its data, never its path (a changed
    or vanished file after the fact killed ~/reset, and a reader of the scenario re-opened it).
    """
    v = dict(values)
    path = v.get("wind.table_file") or ""
    if path:
        if v.get("wind.profile") == "table" and not v.get("wind.table"):
            from para_sim_ros.physics.wind import read_csv

            v["wind.table"] = read_csv(path).ravel().tolist()
        v["wind.table_file"] = ""
    return v


def scenario_text(values: Mapping[str, Any]) -> str:
    """The scenario document a simulator latches on airdrop/scenario: its validated values as ROS parameter YAML."""
    import yaml

    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml's emitter: a 1 MiB sounding in 1 s, not 30
    return yaml.dump({"/**": {"ros__parameters": dict(values)}}, Dumper=dumper, sort_keys=True)


#: Fewest bytes a number of a list takes in the scenario document ("- 0" and a newline, indented).
_MIN_NUMBER_BYTES = 6


def checked_scenario(values: Mapping[str, Any], *, field: str = "airdrop/scenario") -> tuple[Scenario, str]:
    """The scenario of `values` and its document, which every reader of it accepts (or ConfigError).

    A simulator takes only values whose document ``scenario_from_text`` reads back: the monitor
    and `analyze` read the latched document with it (the same Scenario.from_values), so a
    scenario the simulator accepts is one they can: one validator, one size limit (a
    100,000-row wind table went past the limit).
    """
    numbers = sum(len(v) * (len(v[0]) if v and isinstance(v[0], (list, tuple)) else 1)
                  for v in values.values() if isinstance(v, (list, tuple)))
    if numbers * _MIN_NUMBER_BYTES > MAX_CONFIG_BYTES:  # too big whatever its digits: no need to write it out
        raise ConfigError(field, f"the scenario document would be over {numbers * _MIN_NUMBER_BYTES:,} bytes, above "
                          f"the {MAX_CONFIG_BYTES:,} bytes its readers (the monitor, analyze) accept: a smaller wind "
                          "table or stick")
    scenario = Scenario.from_values(values)
    # The given names with the values flown (a profile's constants written out: no reader needs the table).
    text = scenario_text({name: scenario.values[name] for name in values})
    if len(text) > MAX_CONFIG_BYTES:
        raise ConfigError(field, f"the scenario document would be {len(text):,} bytes, above the {MAX_CONFIG_BYTES:,} "
                          "bytes its readers (the monitor, analyze) accept: a smaller wind table or stick")
    # Within the limit, scenario_from_text reads back exactly these validated values (YAML keeps
    # floats, strings, booleans and lists as they are; tested), so the document is not re-parsed
    # here: a runtime change of any parameter would cost a parse of a 1 MiB sounding (5 s).
    return scenario, text
