"""Exit schedules: who leaves when, and from which side of the exit (paper §4.1-4.2)."""

from __future__ import annotations

from collections.abc import Sequence

from para_sim_ros.errors import ConfigError
from para_sim_ros.physics.formation import Aircraft, green_lights
from para_sim_ros.physics.parameters import Parachute, Scenario
from para_sim_ros.physics.systems import System, track_axes


def jumper_id(k: int) -> str:
    """Name of the k-th system in exit order (0-based): j01, j02, ..."""
    return f"j{k + 1:02d}"


def exit_schedule(n: int, *, queues: int, interval: float, exit_width: float,
                  exit_times: Sequence[float] = ()) -> tuple[list[float], list[float]]:
    """Exit times (s from the first exit) and lateral offsets (m, +y left) of n systems.

    One queue exits on the centre line; two queues alternate sides of the exit at
    ±exit_width/2, the first from the left. Explicit exit_times override interval.
    """
    if exit_times:
        if len(exit_times) != n:
            raise ConfigError("stick.exit_times", f"has {len(exit_times)} entries for {n} systems")
        t0 = float(exit_times[0])
        times = [float(t) - t0 for t in exit_times]
    else:
        times = [k * interval for k in range(n)]
    if queues == 1:
        offsets = [0.0] * n
    else:
        offsets = [exit_width / 2.0 if k % 2 == 0 else -exit_width / 2.0 for k in range(n)]
    return times, offsets


def build_stick(scenario: Scenario, *, masses: Sequence[float] | None = None,
                exit_times: Sequence[float] | None = None,
                parachutes: Sequence[Parachute] | None = None) -> list[System]:
    """The stick of a scenario as Systems, optionally with other masses, times or canopies.

    With a formation, every aircraft's stick, the lead's first (``build_formation``); masses,
    times and canopies then list every system of it in that order.
    """
    masses = list(scenario.masses if masses is None else masses)
    if parachutes is not None:
        chutes = list(parachutes)
    elif len(scenario.parachutes) == len(masses):
        chutes = list(scenario.parachutes)
    else:
        chutes = [scenario.parachute] * len(masses)
    times = scenario.exit_times if exit_times is None else exit_times
    if scenario.formation:
        return build_formation(scenario, masses=masses, exit_times=times, parachutes=chutes)
    return _stick(scenario, masses=masses, exit_times=times, parachutes=chutes)


def _stick(scenario: Scenario, *, masses: Sequence[float], exit_times: Sequence[float],
           parachutes: Sequence[Parachute], plane: Aircraft | None = None, start: float = 0.0,
           release: tuple[float, float] | None = None, altitude: float | None = None) -> list[System]:
    """One aircraft's stick (`plane` of a formation, or the scenario's one): its doors and exits from `start` s."""
    aircraft = plane.id if plane else ""
    queues, interval, width, speed = ((plane.queues, plane.interval, plane.exit_width, plane.speed) if plane else
                                      (scenario.queues, scenario.interval, scenario.exit_width, scenario.speed))
    times, offsets = exit_schedule(len(masses), queues=queues, interval=interval, exit_width=width,
                                   exit_times=exit_times)
    return [
        System(id=f"{aircraft}{jumper_id(k)}", mass=m, parachute=parachutes[k],
               jumper_drag_area=scenario.jumper_drag_area, exit_time=start + times[k], lateral_offset=offsets[k],
               speed=speed, altitude=scenario.altitude if altitude is None else altitude,
               elevation=scenario.elevation, start_phase=scenario.start_phase, heading=scenario.heading,
               release=scenario.release if release is None else release, aircraft=aircraft)
        for k, m in enumerate(masses)
    ]


def aircraft_release(scenario: Scenario, aircraft: Aircraft, *, start: float) -> tuple[float, float]:
    """(east, north) m: where `aircraft` is over the ground at the formation's t = 0.

    It reaches the lead's release point's along-track position `start - delay` s later
    (physics.formation's timing rule), so at t = 0 it is that far behind it, across-offset.
    """
    along, left = track_axes(scenario.heading)
    back = aircraft.speed * (start - aircraft.delay)
    e = scenario.release[0] - back * along[0] + aircraft.across * left[0]
    n = scenario.release[1] - back * along[1] + aircraft.across * left[1]
    return float(e), float(n)


def build_formation(scenario: Scenario, *, masses: Sequence[float], exit_times: Sequence[float],
                    parachutes: Sequence[Parachute]) -> list[System]:
    """Every aircraft's stick (ids a1j01, ...), each aircraft at its offset and green light, in exit order.

    Exit order (ties: the aircraft's order) is every stick's invariant: the earlier index is the
    leader of a pair wherever a pair is named by indices (the monitor's sweep, the ledger).
    """
    starts = green_lights(scenario.formation)
    out: list[System] = []
    for a, start in zip(scenario.formation, starts, strict=True):
        part = slice(a.first, a.first + a.count)
        out += _stick(scenario, masses=masses[part], exit_times=list(exit_times[part]) if exit_times else [],
                      parachutes=parachutes[part], plane=a, start=start,
                      release=aircraft_release(scenario, a, start=start), altitude=scenario.altitude + a.up)
    return sorted(out, key=lambda s: s.exit_time)  # stable: simultaneous exits keep the aircraft's order
