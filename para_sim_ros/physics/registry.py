"""The parameter registry: every public name with its unit, range and source, and its checks.

One table (SPECS) for the offline CLI and the nodes alike; every value is validated by
``check_value``, so a bad value gets one message naming the field and its allowed range
wherever it enters. A length, speed or mass may be typed with a unit (``130kt``, ``1250ft``,
``250lb``), converted to the spec's SI unit by physics/units.py. ROS 2 parameter YAML (node-keyed ``ros__parameters``, nested keys
flattened with dots) is read here too. ``parameters`` builds the typed Parachute and
Scenario from validated values.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from para_sim_ros.errors import ConfigError
from para_sim_ros.physics import units
from para_sim_ros.physics.config_text import MAX_CONFIG_BYTES, parse_yaml, read_config_text
from para_sim_ros.physics.profiles import DEFAULT_PROFILE, PROFILES


@dataclass(frozen=True)
class Spec:
    """One public parameter: its default, unit, allowed range and where the value comes from."""

    default: Any
    unit: str
    doc: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] | None = None
    row: int = 1  # a list given in rows of this many numbers (nested in YAML, flat for ROS)

    @property
    def kind(self) -> type:
        """Python type of the value (list means a list of floats)."""
        return type(self.default)

    def range_text(self) -> str:
        """The allowed range as a reader would write it, with the unit."""
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.kind is bool:
            return "true or false"
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        text = f"{'(' if self.low_open else '['}{lo}, {hi}{')' if self.high_open else ']'}"
        return f"{text} {self.unit}".rstrip()


#: Slowest diagnostics rate a node accepts, Hz (one summary per 100 s). A health signal rarer than
#: that is none, and rcl keeps a timer's period in int64 nanoseconds: 1e-10 Hz overflowed it and
#: killed the node (issue 22, item 2), so every declared rate is one its timer can run.
MIN_DIAGNOSTICS_RATE_HZ = 0.01

#: Every public parameter (DESIGN §5 names). Values for the canopy constants the paper
#: leaves out are starting points; the configs override them with cited/calibrated values.
_PAPER = PROFILES[DEFAULT_PROFILE]
SPECS: dict[str, Spec] = {
    "model": Spec(DEFAULT_PROFILE, "", "model profile, which sets every parachute.* inflation constant (physics/profiles.py): paper (Eq. 5 in the path since line stretch, French's constant inflation distance, n fitted on V2 alone) or fill_time (Knacke's t_f = n·D0/v_s, his n for flat circular canopies)", choices=tuple(PROFILES)),
    "aircraft.speed": Spec(100.0, "m/s", "deplaning velocity V (paper Table 2)", 0.0, 250.0, low_open=True),
    "aircraft.altitude": Spec(1000.0, "m", "exit height above the drop zone h (paper Table 2)", 0.0, 11000.0, low_open=True),
    "aircraft.heading": Spec(90.0, "deg", "track over the ground, degrees true (90 = east: the map frame's +x)", 0.0, 360.0, high_open=True),
    "aircraft.release": Spec([0.0, 0.0], "m", "[east, north] ground point of the first exit, from the drop-zone target", -1e6, 1e6),
    "wind.profile": Spec("constant", "", "wind profile: constant, power law, log law, or a table", choices=("constant", "power", "log", "table")),
    "wind.speed": Spec(0.0, "m/s", "wind speed at wind.reference_height (constant, power, log)", 0.0, 100.0),
    "wind.direction": Spec(270.0, "deg", "direction the wind blows FROM, degrees true (meteorological)", 0.0, 360.0, high_open=True),
    "wind.reference_height": Spec(10.0, "m", "height of wind.speed above the drop zone (power, log)", 0.0, 11000.0, low_open=True),
    "wind.exponent": Spec(0.143, "", "power-law exponent alpha in u = u_ref·(z/z_ref)^alpha (1/7: open terrain)", 0.0, 1.0),
    "wind.roughness": Spec(0.03, "m", "log-law roughness length z0 in u = u_ref·ln(z/z0)/ln(z_ref/z0)", 0.0, 10.0, low_open=True),
    "wind.table": Spec([], "m, m/s, deg", "sounding rows [height above the drop zone, speed, from-direction], heights increasing", row=3),
    "wind.turbulence": Spec("none", "", "Dryden gusts added to the mean wind (MIL-F-8785C low altitude, W20 = 15/30/45 kt)", choices=("none", "light", "moderate", "severe")),
    "wind.seed": Spec(0, "", "seed of the gust realisation (jump, live; Monte Carlo seeds each run itself)", 0, 2**63 - 1),
    "wind.table_file": Spec("", "", "CSV sounding (height_m, speed_m_s, from_deg per row); used when wind.profile is table and wind.table is empty"),
    "drop_zone.elevation": Spec(0.0, "m", "drop-zone elevation above MSL (air density at z + elevation)", -500.0, 5000.0),
    "drop_zone.origin": Spec([], "deg", "[latitude, longitude] of the drop-zone target, WGS-84 (empty: no map; given: carp --geojson/--kml lay the drop on it)", -180.0, 180.0),
    "stick.masses": Spec([90.0, 90.0], "kg", "airborne mass per system in exit order (paper Table 3)", 0.0, 1000.0, low_open=True),
    "stick.queues": Spec(2, "", "exit queues: 1, or 2 alternating sides of the exit (paper §4.1)", 1, 2),
    "stick.interval": Spec(0.4, "s", "time between consecutive exits (paper §4.2: 0.4 s)", 0.0, 600.0),
    "stick.exit_width": Spec(2.5, "m", "width of the rear exit; two queues at ±width/2 (paper §4.2)", 0.0, 20.0),
    "stick.exit_times": Spec([], "s", "explicit exit times from the first exit; overrides interval", 0.0, 3600.0),
    "stick.drag_areas": Spec([], "m²", "per-system (CA)0 overrides in exit order; empty: parachute.drag_area", 0.0, 2000.0, low_open=True),
    "stick.nominal_diameters": Spec([], "m", "per-system D0 overrides in exit order; empty: parachute.nominal_diameter", 0.0, 60.0, low_open=True),
    "stick.system_lengths": Spec([], "m", "per-system L0 overrides in exit order; empty: parachute.system_length", 0.0, 100.0, low_open=True),
    "formation.offsets": Spec([], "m", "[along, across, up] of each aircraft from the lead (the first row, [0, 0, 0]): + ahead, + left of track, + above; empty: one aircraft (physics/formation.py)", -1e5, 1e5, row=3),
    "formation.delays": Spec([], "s", "per aircraft: added to its green light, which comes as it reaches the lead's release point (empty: none)", -600.0, 600.0),
    "formation.sticks": Spec([], "", "per aircraft: how many of stick.masses it carries, in order, the lead's first (empty: each aircraft carries all of stick.masses)", 1.0, 10000.0),
    "formation.speeds": Spec([], "m/s", "per aircraft: its airspeed (empty: aircraft.speed for each)", 0.0, 250.0, low_open=True),
    "formation.queues": Spec([], "", "per aircraft: its exit queues, 1 or 2 (empty: stick.queues)", 1.0, 2.0),
    "formation.intervals": Spec([], "s", "per aircraft: time between its exits (empty: stick.interval)", 0.0, 600.0),
    "formation.exit_widths": Spec([], "m", "per aircraft: its exit width (empty: stick.exit_width)", 0.0, 20.0),
    "formation.pattern.elements": Spec(0, "", "pattern: elements in trail (0: no pattern)", 0, 100),
    "formation.pattern.ships": Spec(3, "", "pattern: aircraft per element, the element lead then wingmen right and left (a V of three; the two-ship element is AFI 11-2C-130V3's block)", 1, 9),
    "formation.pattern.in_trail": Spec(305.0, "m", "pattern: between element leads along track (estimate: about 1,000 ft between nine-ship Vs, REFERENCES.md, unverified)", 0.0, 1e5),
    "formation.pattern.lateral": Spec(30.0, "m", "pattern: between neighbours of an element across track (estimate: 25-100 ft between aircraft, REFERENCES.md, unverified)", 0.0, 1e4),
    "formation.pattern.stagger": Spec(30.0, "m", "pattern: each wingman rank behind its element lead (a V; 0: line abreast; estimate)", 0.0, 1e4),
    "formation.pattern.step_up": Spec(0.0, "m", "pattern: each element above the one ahead", -1000.0, 1000.0),
    "parachute.nominal_diameter": Spec(11.7, "m", "main canopy nominal diameter D0 (paper §3.1)", 0.0, 60.0, low_open=True),
    "parachute.drag_area": Spec(90.0, "m²", "main canopy nominal drag area (CA)0 (paper §3.1, typo fixed)", 0.0, 2000.0, low_open=True),
    "parachute.system_length": Spec(8.0, "m", "line length L0 of Eq. 6 (paper §3.1: 8.0 m lines)", 0.0, 100.0, low_open=True),
    "parachute.canopy_length": Spec(5.85, "m", "stretched canopy, skirt to vent, paid out after the lines (flat circular: D0/2); deployed length = L0 + this", 0.0, 60.0),
    "parachute.inflation_law": Spec(_PAPER["parachute.inflation_law"], "", "Eq. 5 in the path distance since line stretch (distance: French's constant inflation distance, the paper's) or in v_s·(t - t_2) (time: Knacke's fill time n·D0/v_s); set by model", choices=("distance", "time")),
    "parachute.pilot_drag_area": Spec(0.95, "m²", "pilot chute drag area (CA)ys (paper §3.1, typo fixed)", 0.0, 50.0, low_open=True),
    "parachute.canopy_mass": Spec(5.7, "kg", "main canopy and lines m_s (estimate, see config)", 0.0, 200.0, low_open=True),
    "parachute.pilot_mass": Spec(1.0, "kg", "pilot chute and deployment bag m_ys (estimate, see config)", 0.0, 50.0, low_open=True),
    "parachute.deployment_force": Spec(50.0, "N", "bag-strip force F_LD while lines pay out (Eq. 2; estimate)", 0.0, 20000.0),
    "parachute.fill_constant": Spec(_PAPER["parachute.fill_constant"], "", "n in S_m = n·D0 (time law: full inflation n·D0/v_s after line stretch); set by model (paper: fitted on V2 alone; fill_time: Knacke's 8)", 0.0, 100.0, low_open=True),
    "parachute.initial_fill_fraction": Spec(_PAPER["parachute.initial_fill_fraction"], "", "S1/S_m of Eq. 5 (estimate; set by model)", 0.0, 1.0, low_open=True, high_open=True),
    "parachute.initial_drag_fraction": Spec(_PAPER["parachute.initial_drag_fraction"], "", "(CA)s(S1)/(CA)0 = k1·S1/(CA)0 of Eq. 5 (estimate; set by model)", 0.0, 1.0, low_open=True, high_open=True),
    "parachute.added_mass_coefficient": Spec(_PAPER["parachute.added_mass_coefficient"], "", "k_a in m_f = k_a·rho·(2/3)·pi·R_p³ (RocketPy form; set by model)", 0.0, 10.0),
    "parachute.projected_diameter_ratio": Spec(_PAPER["parachute.projected_diameter_ratio"], "", "inflated projected / nominal diameter Dp/D0 (Knacke, unverified; set by model)", 0.0, 1.0, low_open=True),
    "jumper.drag_area": Spec(0.5, "m²", "jumper and equipment drag area (CA)w (see config)", 0.0, 10.0, low_open=True),
    "physics.dt": Spec(0.001, "s", "RK4 step while deploying (20 × while inflating and settling); below 1e-5 s a jump costs minutes", 1e-5, 0.1),
    "physics.dt_descent": Spec(0.5, "s", "RK4 step in steady descent (a whole multiple of physics.dt; shortened per jumper where its relaxation time needs it)", 0.0, 1.0, low_open=True),
    "physics.start_phase": Spec("deploying", "", "deploying: exit at the aircraft; inflating: start at line stretch (Table 1 C-9 case)", choices=("deploying", "inflating")),
    "wait_for_subscribers": Spec(0, "", "simulator: hold sim time 0 until airdrop/poses and airdrop/events have this many subscribers", 0, 1000),
    "wait_for_every_topic": Spec(False, "", "simulator: also hold sim time 0 until every topic it publishes has a subscriber (a recorder's: `live` sets it)"),
    "wait_timeout": Spec(10.0, "s", "simulator: start anyway after this wall time waiting for subscribers", 0.0, 3600.0),
    "exit_when_landed": Spec(False, "", "simulator: exit with status 0 once every system has landed"),
    "monitor.clearance_threshold": Spec(0.0, "m", "monitor: WARN when the nearest parts of two systems (jumper, lines, canopy disc; drawn at their largest, so never nearer than they are) come this close (0: contact)", 0.0, 1000.0),
    "monitor.stale_after_s": Spec(5.0, "s", "monitor: a tick evaluated this long (wall) after its pose array arrived counts as late; a backlog of this much sim time is a WARN", 0.0, 3600.0, low_open=True),
    "monitor.diagnostics_rate_hz": Spec(1.0, "Hz", "monitor: rate of the diagnostics health summary", MIN_DIAGNOSTICS_RATE_HZ, 100.0),
    "per_jumper_topics": Spec(-1, "", "simulator: also publish airdrop/<id>/pose, twist, phase (1 on, 0 off, -1 on up to PER_JUMPER_LIMIT systems)", -1, 1),
    "simulator.diagnostics_rate_hz": Spec(1.0, "Hz", "simulator: rate of its diagnostics (achieved tick rate, lag behind the wall clock)", MIN_DIAGNOSTICS_RATE_HZ, 100.0),
    "tf_rate_hz": Spec(10.0, "Hz", "simulator: rate of tf (map → aircraft, map → each jumper, along its path), at most the tick rate", 0.1, 1000.0),
    "publish_rate_hz": Spec(50.0, "Hz", "simulator timer rate (below 0.1 Hz a live view stops being one)", 0.1, 1000.0),
    "real_time_factor": Spec(1.0, "", "sim seconds per wall second; 0 = as fast as possible", 0.0, 1000.0),
}

#: Per-jumper topics are published by default up to this many systems (3 topics each: at 1,000
#: jumpers 3,000 topics took the recorder 42 s to subscribe); the stick topics carry every tick.
PER_JUMPER_LIMIT = 20


def node_parameters(node: str) -> list[str]:
    """The registry names a node declares: the monitor its own (monitor.*), the simulator the rest."""
    mine = [n for n in SPECS if n.startswith("monitor.")]
    return mine if node == "monitor" else [n for n in SPECS if n not in mine]


def _number(name: str, value: Any, spec: Spec) -> float:
    """Check one number against its spec: a number (ints where floats are meant), or text with a unit.

    Text with a unit (``130kt``: physics/units.py) is taken where the spec's unit is a length, a
    speed or a mass, and converted to it.
    """
    typed = ""
    if isinstance(value, str) and spec.unit in units.TYPED:
        typed, value = f"{value.strip()[:20]} = ", units.to_si(name, value, si=spec.unit)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(name, f"expected a number in {spec.range_text()}, got {str(value)[:20]!r}")
    try:
        x = float(value)
    except OverflowError:  # a 400-digit integer
        raise ConfigError(name, f"{str(value)[:20]}… is outside the allowed range {spec.range_text()}") from None
    if not math.isfinite(x):
        raise ConfigError(name, f"{value!r} is not finite; allowed {spec.range_text()}")
    bad_low = spec.low is not None and (x <= spec.low if spec.low_open else x < spec.low)
    bad_high = spec.high is not None and (x >= spec.high if spec.high_open else x > spec.high)
    if bad_low or bad_high:
        raise ConfigError(name, f"{typed}{x:g} is outside the allowed range {spec.range_text()}")
    return x


def _rows(name: str, value: list[Any] | tuple[Any, ...], spec: Spec) -> list[float]:
    """A table given as rows of spec.row numbers, nested or flat; returned flat (ROS-friendly)."""
    if all(isinstance(r, (list, tuple)) for r in value):
        for i, r in enumerate(value):
            if len(r) != spec.row:
                raise ConfigError(f"{name}[{i}]", f"expected {spec.row} numbers ({spec.unit}), got {len(r)}")
        value = [x for r in value for x in r]
    if len(value) % spec.row:
        raise ConfigError(name, f"expected rows of {spec.row} numbers ({spec.unit}), got {len(value)} numbers")
    return [_number(f"{name}[{i // spec.row}][{i % spec.row}]", v, spec) for i, v in enumerate(value)]


def check_value(name: str, value: Any) -> Any:
    """Validate and normalise one parameter value; raise ConfigError naming the field."""
    spec = SPECS.get(name)
    if spec is None:
        close = difflib.get_close_matches(name, SPECS, n=1)
        hint = f" (did you mean {close[0]}?)" if close else ""
        raise ConfigError(name, f"unknown parameter{hint}")
    if spec.choices:
        if value not in spec.choices:
            raise ConfigError(name, f"{value!r} is not {spec.range_text()}")
        return value
    if spec.kind is str:
        if not isinstance(value, str):
            raise ConfigError(name, f"expected a string, got {value!r}")
        return value
    if spec.kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(name, f"expected true or false, got {value!r}")
        return value
    if spec.kind is list:
        if value is None:  # a ROS parameter file's empty list arrives unset
            return []
        if not isinstance(value, (list, tuple)):
            raise ConfigError(name, f"expected a list of numbers in {spec.range_text()}, got {value!r}")
        if 0 < sum(isinstance(v, str) for v in value) < len(value):  # a ROS parameter list holds one type
            raise ConfigError(name, "give every entry a unit (as in [200lb, 198lb]) or none: rcl refuses a list "
                                    "of numbers and text")
        if spec.row > 1:
            return _rows(name, value, spec)
        return [_number(f"{name}[{i}]", v, spec) for i, v in enumerate(value)]
    if spec.kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(name, f"expected a whole number in {spec.range_text()}, got {value!r}")
        # compared as integers: 2**63 - 1 as a float is 2**63, and the documented maximum was refused
        if (spec.low is not None and value < spec.low) or (spec.high is not None and value > spec.high):
            raise ConfigError(name, f"{str(value)[:24]} is outside the allowed whole numbers [{spec.low}, {spec.high}]")
        return int(value)
    return _number(name, value, spec)


def conversions(values: Mapping[str, Any]) -> list[str]:
    """The echo of every value typed with a unit (``130kt``) among raw parameter values: both units, once each.

    Values are checked first (``check_value``): an unknown name or a bad unit raises as it does.
    """
    lines = []
    for name, value in values.items():
        spec = SPECS.get(name)
        if spec is None or spec.unit not in units.TYPED:
            continue
        items = list(value) if isinstance(value, (list, tuple)) else [value]
        typed = [(k, v) for k, v in enumerate(items) if isinstance(v, str)]
        if not typed:
            continue
        checked = check_value(name, value)
        for k, text in typed:
            si = checked[k] if isinstance(checked, list) else checked
            lines.append(units.echo(f"{name}[{k}]" if isinstance(value, (list, tuple)) else name, text,
                                    si=spec.unit, value=float(si)))
    return lines


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Flatten nested parameter dicts into ROS 2 dotted names."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, prefix=f"{name}."))
        else:
            flat[name] = value
    return flat


#: The key of a Monte Carlo config's dispersion block (top level, or among ros__parameters'
#: keys, where the nodes ignore it as undeclared), skipped by load_yaml.
DISPERSION_KEY = "dispersion"


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a ROS 2 parameter file; merge every node section (wildcard first) into one flat dict."""
    doc = parse_yaml(read_config_text(path, field="--config"), field=f"--config {path}")
    if not isinstance(doc, Mapping) or not doc:
        raise ConfigError("--config", f"{path} must map node names to {{ros__parameters: ...}}")
    for k, node in enumerate(doc):
        if not isinstance(node, str):
            raise ConfigError("--config", f"{path}: the name of section {k + 1} is not a string (rcl refuses it)")
    flat: dict[str, Any] = {}
    # A Monte Carlo config carries its `dispersion:` block beside the node sections (DESIGN §8).
    for node in sorted((k for k in doc if k != DISPERSION_KEY), key=lambda k: k != "/**"):
        section = doc[node]
        if not isinstance(section, Mapping) or not isinstance(section.get("ros__parameters"), Mapping):
            raise ConfigError("--config", f"{path}: section {_section_name(node, list(doc))} has no "
                                          "ros__parameters mapping (not a ROS 2 parameter file?)")
        flat.update(flatten({k: v for k, v in section["ros__parameters"].items() if k != DISPERSION_KEY}))
    return flat


#: A ROS node name or wildcard as a parameter file's section names it (`/**`, `/team2/monitor`).
_NODE_NAME = re.compile(r"[/*~A-Za-z0-9_]{1,100}")


def _section_name(node: str, names: list[Any]) -> str:
    """How an error names a section: its name if it is a node's, else its place (a foreign file is never quoted)."""
    return repr(node) if _NODE_NAME.fullmatch(node) else f"{names.index(node) + 1} of {len(names)}"


def parse_override(text: str) -> tuple[str, Any]:
    """Split a ``--set key=value`` override; the value is parsed as YAML."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError("--set", f"expected key=value, got {text!r}")
    if len(raw) > MAX_CONFIG_BYTES:
        raise ConfigError(key.strip(), f"value longer than {MAX_CONFIG_BYTES} bytes")
    return key.strip(), parse_yaml(raw, field=key.strip())
