"""The computed air release point (CARP): where the first jumper must leave so the stick lands on the target.

Every system's flight is translation-invariant over the ground (the wind depends on height
only), so the release that puts the centre of the stick's landing footprint on the
drop-zone target (the map origin) is minus that centre as flown from a release at the
origin. Forward throw is the calm-air travel along the track, drift the displacement the
wind adds. Doctrinal anchors, for comparison only:

* drift D = K·A·V (m; K = 3.0 for personnel, A = altitude in hundreds of feet, V = wind in
  knots), seen in jumpmaster manuals (REFERENCES.md: quoted second-hand);
* jumpers per pass T = (DZ length − 200 m)/(ground speed kt × 0.51), jumpers = ⌊T⌋ + 1
  (US Army TC 3-21.220).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, TypedDict

import numpy as np

from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.errors import ConfigError
from para_sim_ros.physics import wind as air
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.run import simulate
from para_sim_ros.physics.systems import System, track_axes
from para_sim_ros.physics.units import FOOT as FOOT  # the doctrine's units, as physics/units.py defines them
from para_sim_ros.physics.units import KNOT as KNOT

#: Slowest ground speed a release point is computed for, m/s.
MIN_GROUND_SPEED = 1.0
#: Personnel drift constant K of D = K·A·V (m per 100 ft per kt; jumpmaster manuals, second-hand).
K_PERSONNEL = 3.0
#: The DZ length the jumpers-per-pass rule keeps clear, m (TC 3-21.220).
DZ_MARGIN = 200.0


def aircraft_axes(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The aircraft's ground velocity, and unit vectors along and to the left of its heading (map frame, (3,)).

    The ground velocity (m/s) is the airspeed along the heading plus the wind at its height.
    """
    along, left = track_axes(scenario.heading)
    ground = air.ground_velocity(scenario.wind, speed=scenario.speed, along=along, z=scenario.altitude)
    return np.append(ground, 0.0), np.append(along, 0.0), np.append(left, 0.0)


def doctrinal_drift(*, altitude_ft: float, wind_kt: float, k: float = K_PERSONNEL) -> float:
    """Drift D = K·A·V, m, with A the drop altitude in hundreds of feet and V the wind in knots."""
    return k * (altitude_ft / 100.0) * wind_kt


def jumpers_per_pass(*, dz_length: float, ground_speed: float) -> int:
    """⌊(DZ length − 200 m)/(ground speed kt × 0.51)⌋ + 1 (TC 3-21.220); 0 if the DZ is too short."""
    if dz_length <= DZ_MARGIN:
        return 0
    return int(math.floor((dz_length - DZ_MARGIN) / (ground_speed / KNOT * 0.51))) + 1


class AircraftCarp(TypedDict):
    """One aircraft of a formation's CARP (m east/north of the target, s from the formation's first exit)."""

    id: str
    release: list[float]
    green_light: float
    green_light_window: list[float] | None
    footprint: dict[str, Any]
    own_point: list[float]
    own_point_delay: float
    own_point_miss: float


@dataclass(frozen=True)
class Carp:
    """The release point and what it rests on; lengths m (map frame, ENU), times s."""

    release: tuple[float, float]
    forward_throw: float
    drift: tuple[float, float]
    center: tuple[float, float]
    length: float
    width: float
    landings: tuple[tuple[str, float, float], ...]  # (id, east, north): by aircraft (the lead's first), then exit
    time_aloft: float
    ground_speed: float
    green_light: tuple[float, float] | None
    jumpers_per_pass: int | None
    note: str
    aircraft: tuple[AircraftCarp, ...] = ()  # a formation's: each one's release point, green light, footprint

    def csv_text(self) -> str:
        """The landing points as CSV (id, east_m, north_m; by aircraft, then exit), for a planner's spreadsheet."""
        rows = ["id,east_m,north_m"] + [f"{i},{e:.2f},{n:.2f}" for i, e, n in self.landings]
        return "\n".join(rows) + "\n"

    def as_dict(self) -> dict[str, object]:
        """DESIGN §8's JSON object of `para-sim carp`."""
        return {"release": list(self.release), "forward_throw": self.forward_throw, "drift": list(self.drift),
                "footprint": {"center": list(self.center), "length": self.length, "width": self.width,
                              "landings": [{"id": i, "east": e, "north": n} for i, e, n in self.landings]},
                "time_aloft": self.time_aloft, "ground_speed": self.ground_speed,
                "green_light": list(self.green_light) if self.green_light else None,
                "jumpers_per_pass": self.jumpers_per_pass, "note": self.note,
                **({"aircraft": list(self.aircraft)} if self.aircraft else {})}


def _landings(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, list[System]]:
    """(N, 2) landing points, (N,) landing times, and the stick, for a scenario."""
    stick = build_stick(scenario)
    run = simulate(stick, dt=scenario.dt, dt_descent=scenario.dt_descent, trajectory=False, wind=scenario.wind)
    s = run.summary
    if not np.all(np.isfinite(s.landing_time)):
        raise ConfigError("aircraft.altitude", "a system did not land within the simulated time")
    return np.column_stack([s.landing_x, s.landing_y]), s.landing_time - s.exit_time, stick


def compute_carp(scenario: Scenario, *, dz_length: float | None = None, dz_width: float | None = None) -> Carp:
    """The release point for the scenario's stick, wind, heading, speed and altitude."""
    for name, value in (("--dz-length", dz_length), ("--dz-width", dz_width)):
        if value is not None and not (math.isfinite(value) and 0.0 < value <= 100_000.0):
            raise ConfigError(name, f"{value:g} is outside (0, 100000] m")
    origin = replace(scenario, release=(0.0, 0.0))
    windy, aloft, stick = _landings(origin)
    calm, _, _ = _landings(replace(origin, wind=None))
    ground, heading, left = aircraft_axes(origin)
    track = heading[:2]
    forward = float(np.dot(ground[:2], track))  # a headwind above the airspeed flies it backwards
    if forward < MIN_GROUND_SPEED:
        raise ConfigError("wind.speed", f"the aircraft's ground speed along its heading is {forward:.2g} m/s "
                          f"(airspeed into the headwind): below {MIN_GROUND_SPEED:g} m/s there is no run-in track")
    along = ground[:2] / np.linalg.norm(ground[:2])
    throw = float(np.dot(calm[0] - np.array([stick[0].lateral_offset * left[0], stick[0].lateral_offset * left[1]]),
                         track))
    # The wind's share of each landing: the aircraft's own wind drift up to each exit is not
    # the jumper's drift (it is in the release offset all the same).
    w_exit = ground[:2] - origin.speed * track
    drift = windy - calm - np.outer([s.exit_time for s in stick], w_exit)
    center = windy.mean(axis=0)
    release = -center
    landed = windy + release
    foot = _footprint(landed, along)
    length, width = foot["length"], foot["width"]
    gs = float(np.linalg.norm(ground[:2]))
    green = None
    per_pass = None
    note = ""
    if dz_length is not None:
        per_pass = jumpers_per_pass(dz_length=dz_length, ground_speed=gs)
        slack = dz_length - length
        if slack >= 0.0:
            green = (-0.5 * slack / gs, 0.5 * slack / gs)
        else:
            note = f"the footprint ({length:.0f} m) is longer than the drop zone ({dz_length:g} m): no green light"
    if dz_width is not None and width > dz_width:
        note = (note + "; " if note else "") + f"the footprint ({width:.0f} m) is wider than the drop zone"
    planes = _per_aircraft(origin, stick, landed, release=release, along=along, green=green) \
        if scenario.formation else ()
    # by aircraft (the lead's first), then exit: a formation's table reads a stick at a time
    rank = {a.id: k for k, a in enumerate(scenario.formation)}
    order = sorted(range(len(stick)), key=lambda k: (rank.get(stick[k].aircraft, 0), stick[k].exit_time, k))
    return Carp(release=(float(release[0]), float(release[1])), forward_throw=throw,
                drift=(float(drift.mean(axis=0)[0]), float(drift.mean(axis=0)[1])), center=(0.0, 0.0), length=length,
                width=width, landings=tuple((stick[k].id, float(landed[k, 0]), float(landed[k, 1])) for k in order),
                time_aloft=float(np.mean(aloft)), ground_speed=gs, green_light=green, jumpers_per_pass=per_pass,
                note=note, aircraft=planes)


def _footprint(points: np.ndarray, along: np.ndarray) -> dict[str, Any]:
    """Centre (east, north), length along the run-in and width across it of landing points, m."""
    rel = points - points.mean(axis=0)
    return {"center": [float(x) for x in points.mean(axis=0)], "length": float(np.ptp(rel @ along)),
            "width": float(np.ptp(rel @ np.array([-along[1], along[0]])))}


def _per_aircraft(scenario: Scenario, stick: list[System], landed: np.ndarray, *, release: np.ndarray,
                  along: np.ndarray, green: tuple[float, float] | None) -> tuple[AircraftCarp, ...]:
    """A formation's aircraft: each one's release point (its first exit's ground point), green light and footprint.

    The release and green light follow from the lead's (the formation's `release`): an
    aircraft's first exit comes `start` s after the lead's, from where it then is (its ground
    velocity: the airspeed along the heading plus the wind at its own height, as the engine flies it).

    own_point_delay: the formation.delays entry that lands the aircraft's stick centred on its
    own point of the drop zone instead, the target moved across the track by its across offset.
    An exit Δt later starts the same flight Δt later from ground·Δt further on (the wind depends
    on height only), so the delay is the least-squares Δt along its ground velocity; what it
    cannot move (across its ground track) is `own_point_miss`.
    """
    heading, left = track_axes(scenario.heading)
    by_id = {a.id: a for a in scenario.formation}
    rows: list[AircraftCarp] = []
    for a in dict.fromkeys(s.aircraft for s in stick):
        k = np.flatnonzero(np.array([s.aircraft == a for s in stick]))
        first = stick[k[0]]
        ground = air.ground_velocity(scenario.wind, speed=first.speed, along=heading, z=first.altitude)
        point = np.array(first.release) + release + ground * first.exit_time
        foot = _footprint(landed[k], along)
        error = np.array(foot["center"]) - by_id[a].across * left  # from its own point
        dt = -float(error @ ground) / float(ground @ ground)
        miss = error + ground * dt
        rows.append({"id": a, "release": [float(x) for x in point], "green_light": first.exit_time,
                     "green_light_window": None if green is None else [first.exit_time + g for g in green],
                     "footprint": foot, "own_point": [float(x) for x in by_id[a].across * left],
                     "own_point_delay": by_id[a].delay + dt, "own_point_miss": float(np.hypot(*miss))})
    return tuple(rows)
