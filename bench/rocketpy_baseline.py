"""RocketPy baseline: wall time of one RocketPy ``Flight`` for the nearest case it can model of the §3.1 jump.

The case: a 95 kg point mass released 1,000 m above the ground at 100 m/s horizontally, under a round
canopy of drag area 90 m² open from the start, descending through RocketPy's standard atmosphere with
no wind until it hits the ground. RocketPy (``Flight`` with an ``initial_solution``, a ``PointMassRocket``
with its default ``EmptyMotor``, and one ``Parachute`` triggered at once with lag 0) has no line-first
deployment and no inflation stage: the drag area jumps from 0 to the full 90 m² 1e-7 s after release and
the canopy's added mass is on from then on. So this is only the nearest comparable case, not the
project's model: what it measures is what a RocketPy user pays per descent of this kind.

Imports only rocketpy, numpy and the standard library; rocketpy is imported inside the function, so
this module imports without it and ``rocketpy_flight_time`` raises ImportError if it is missing.
Nothing here touches the network (standard atmosphere, constant gravity).
"""

from __future__ import annotations

import logging
import math
import statistics
import time
from importlib.metadata import version

MASS_KG = 95.0  # airborne mass (paper Table 2)
ALTITUDE_M = 1000.0  # release height above the ground (elevation 0 m MSL)
SPEED_M_S = 100.0  # horizontal release speed
CD_S_M2 = 90.0  # main canopy drag area (CA)0
CANOPY_RADIUS_M = 0.5 * 0.7 * 11.7  # the project's projected radius R_p = (Dp/D0)·D0/2, so the added mass matches
G0 = 9.80665  # constant gravity, as the project's ISA
MAX_TIME_S = 1000.0  # well past the ~240 s descent
NOTE = ("no deployment or inflation stage and no jumper (0.5 m²) or pilot-chute (0.95 m²) drag: RocketPy's drag "
        "area jumps from 0 to the full 90 m² at t = 1e-7 s, with the full canopy's added mass (k_a = 1, "
        "R = 4.095 m) from then on")

_PHASE_WARNING = "Trying to add flight phase starting"  # RocketPy logs this when lag 0 meets t0; it shifts by 1e-7 s


class _DropPhaseWarning(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return not record.getMessage().startswith(_PHASE_WARNING)


def rocketpy_flight_time(*, repeat: int = 5) -> tuple[float, dict]:
    """Median wall seconds of one ``Flight(...)`` (construction + solve) over `repeat` runs after one warm-up.

    Returns (median seconds, what was modelled). Environment and rocket are built once and reused; a
    fresh Parachute is attached before every run outside the timer (it logs its trigger signals, so one
    cannot be reused without RocketPy warning about repeated sample times).
    """
    if repeat < 1:
        raise ValueError(f"repeat: {repeat} must be at least 1")
    try:
        from rocketpy import Environment, Flight
        from rocketpy.rocket.point_mass_rocket import PointMassRocket
    except ImportError as exc:
        raise ImportError("rocketpy is not installed (pip install rocketpy==1.13.0)") from exc

    env = Environment(gravity=G0, latitude=0.0, longitude=0.0, elevation=0.0)  # standard atmosphere, calm
    env.earth_rotation_vector = [0.0, 0.0, 0.0]  # flat, non-rotating ground like the project (no Coriolis)
    rocket = PointMassRocket(radius=0.25, mass=MASS_KG, center_of_mass_without_motor=0.0,
                             power_off_drag=0.0, power_on_drag=0.0)  # default motor: EmptyMotor (no thrust/mass)
    # [t, x, y, z, vx, vy, vz, e0, e1, e2, e3, w1, w2, w3]: skips the launch rail
    initial = [0.0, 0.0, 0.0, ALTITUDE_M, SPEED_M_S, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

    def fresh_parachute() -> None:
        rocket.parachutes.clear()
        rocket.add_parachute("main", cd_s=CD_S_M2, trigger=lambda p, h, y: True, sampling_rate=100, lag=0,
                             radius=CANOPY_RADIUS_M)

    def fly() -> object:
        return Flight(rocket=rocket, environment=env, rail_length=1.0, initial_solution=initial,
                      max_time=MAX_TIME_S, simulation_mode="3 DOF")

    flight_logger = logging.getLogger("rocketpy.simulation.flight")
    drop = _DropPhaseWarning()
    flight_logger.addFilter(drop)
    try:
        times = []
        flight = None
        for i in range(repeat + 1):
            fresh_parachute()
            t0 = time.perf_counter()
            flight = fly()
            if i:
                times.append(time.perf_counter() - t0)
    finally:
        flight_logger.removeFilter(drop)

    if flight.impact_state.size == 1:  # still the "no impact" placeholder
        raise RuntimeError(f"RocketPy flight did not reach the ground within {MAX_TIME_S:g} s")
    canopy_phase = next(p for p in flight.flight_phases if p.derivative == flight.u_dot_parachute)
    return statistics.median(times), {
        "landing_time_s": float(flight.t_final - initial[0]),
        "horizontal_distance_m": float(math.hypot(flight.x_impact, flight.y_impact)),
        "final_descent_speed_m_s": float(-flight.impact_velocity),
        "canopy_full_at_s": float(canopy_phase.t),
        "solver_steps": len(flight.solution) - 1,
        "rocketpy_version": version("rocketpy"),
        "timed": "Flight(...) construction + LSODA solve only; Environment and PointMassRocket built once, "
                 "a fresh Parachute attached before each run outside the timer",
        "repeat": repeat,
        "note": NOTE,
    }


if __name__ == "__main__":
    import json

    seconds, info = rocketpy_flight_time()
    print(json.dumps({"seconds": seconds, **info}))
