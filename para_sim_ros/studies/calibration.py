"""Calibration of the fill constant n (S_m = n·D0) on the Table 1 C-9 case (paper Fig. 4)."""

from __future__ import annotations

from dataclasses import replace

from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.dynamics import Phase
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.parameters import Scenario

#: Experiment's speed at full inflation of the C-9 case, m/s (paper §2.3, from Heinrich & Saari [23]).
C9_EXPERIMENT_SPEED = 22.9
#: The paper's own model at the same instant, m/s (paper §2.3: 24.7 m/s, 7.8 % off).
C9_PAPER_MODEL_SPEED = 24.7


def full_inflation_speed(scenario: Scenario, *, fill_constant: float | None = None) -> tuple[float, float]:
    """(speed m/s, time s) of the first system at full inflation; optionally another n."""
    chute = scenario.parachute if fill_constant is None else replace(scenario.parachute, fill_constant=fill_constant)
    engine = Engine(build_stick(scenario, parachutes=[chute] * len(scenario.masses)),
                    dt=scenario.dt, dt_descent=scenario.dt_descent)
    while engine.phase[0] < Phase.DESCENDING:
        engine.advance_to(engine.t + 1.0)
    return float(engine.summary.full_inflation_speed[0]), float(engine.summary.full_inflation_time[0])


def calibrate_fill_constant(scenario: Scenario, *, target: float = C9_EXPERIMENT_SPEED,
                            low: float = 2.0, high: float = 20.0, tol: float = 1e-4) -> float:
    """The n for which the case reaches full inflation at ``target`` m/s (bisection: v falls with n)."""
    for _ in range(60):
        mid = 0.5 * (low + high)
        if full_inflation_speed(scenario, fill_constant=mid)[0] > target:
            low = mid
        else:
            high = mid
        if high - low < tol:
            break
    return 0.5 * (low + high)
