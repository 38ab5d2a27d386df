"""Exit schedules: who leaves when, and from which side of the exit (paper §4.1-4.2)."""

from __future__ import annotations

from collections.abc import Sequence

from para_sim_ros.errors import ConfigError
from para_sim_ros.physics.parameters import Parachute, Scenario
from para_sim_ros.physics.systems import System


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
    """The stick of a scenario as Systems, optionally with other masses, times or canopies."""
    masses = list(scenario.masses if masses is None else masses)
    times, offsets = exit_schedule(
        len(masses), queues=scenario.queues, interval=scenario.interval,
        exit_width=scenario.exit_width, exit_times=scenario.exit_times if exit_times is None else exit_times)
    if parachutes is not None:
        chutes = list(parachutes)
    elif len(scenario.parachutes) == len(masses):
        chutes = list(scenario.parachutes)
    else:
        chutes = [scenario.parachute] * len(masses)
    return [
        System(id=jumper_id(k), mass=m, parachute=chutes[k], jumper_drag_area=scenario.jumper_drag_area,
               exit_time=times[k], lateral_offset=offsets[k], speed=scenario.speed,
               altitude=scenario.altitude, elevation=scenario.elevation, start_phase=scenario.start_phase,
               heading=scenario.heading, release=scenario.release)
        for k, m in enumerate(masses)
    ]
