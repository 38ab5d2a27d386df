"""Multi-target calibration of the Eq. 5 parameters (n, S1/S_m, (CA)s(S1)/(CA)0) (issue 9).

One parameter set for every case. The objective is a weighted sum of squared residuals, each
residual divided by the scale at which a miss is as bad as any other's:

| target | value | scale | source |
|---|---|---|---|
| V2: C-9 speed at full inflation | 22.9 m/s | 0.3 m/s | experiment quoted by the paper (§2.3) |
| S4: inflation time 60 → 120 m/s | −42.7 % | 5 points | paper Table 2 / §3.2 |
| S5: order of speeds reverses | 1.0 s after exit | 0.15 s | paper §3.2 |
| fill constant n of solid flat circular canopies | 8 | 1.5 | Knacke (REFERENCES.md, unverified) |

and a constraint: full inflation while the system is still at least 1 % faster than its steady
descent speed, each case short of that adding ((1 % - margin)/0.2 %)² to the objective (every
Table 2 case; the lightest, 70 kg at 100 m/s, and the slowest, 95 kg at 60 m/s, are binding).
S1 (deployment time) does not depend on Eq. 5 and is not a target. `calibrate` from (8, 0.5,
0.05) finds n = 14.85, S1/S_m = 0.461, f_CA = 0.005 (its lower bound): V2 24.40 m/s (6.5 %),
S4 -50.0 %, S5 1.50 s, no late case (the configs hold these values; test_validation checks
they are the optimum).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.atmosphere import G0, density
from para_sim_ros.physics.dynamics import Phase
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.parameters import Parachute, Scenario
from para_sim_ros.physics.run import simulate
from para_sim_ros.physics.systems import System

#: Experiment's speed at full inflation of the C-9 case, m/s (paper §2.3, from Heinrich & Saari [23]).
C9_EXPERIMENT_SPEED = 22.9
#: The paper's own model at the same instant, m/s (paper §2.3: 24.7 m/s, 7.8 % off).
C9_PAPER_MODEL_SPEED = 24.7
#: Knacke's fill constant of solid flat circular canopies, t_f = n·D0/v_s (REFERENCES.md, unverified).
KNACKE_FILL_CONSTANT = 8.0
#: (target, scale) of each residual; see the module docstring for the sources.
TARGETS = {"V2": (C9_EXPERIMENT_SPEED, 0.3), "S4": (-42.7, 5.0), "S5": (1.0, 0.15), "n": (KNACKE_FILL_CONSTANT, 1.5)}
#: Full inflation must come while the system is at least this much faster than its steady
#: descent speed (a fraction); each case below it adds ((margin - this)/LATE_SCALE)².
LATE_MARGIN = 0.01
LATE_SCALE = 0.002


@dataclass(frozen=True)
class Fit:
    """Eq. 5 parameters and what they give: residuals per target, the objective, late cases."""

    fill_constant: float
    initial_fill_fraction: float
    initial_drag_fraction: float
    model: dict[str, float]
    residuals: dict[str, float]
    objective: float
    late_cases: int


def _with(chute: Parachute, x: Sequence[float]) -> Parachute:
    n, f1, fca = x
    return replace(chute, fill_constant=float(n), initial_fill_fraction=float(f1), initial_drag_fraction=float(fca))


def _steady_speed(s: System, altitude: float) -> float:
    """The steady descent speed at an altitude, m/s: sqrt(2Mg/(ρ·ΣCA))."""
    c = s.parachute
    return math.sqrt(2 * s.mass * G0 / (density(altitude + s.elevation) * (c.drag_area + c.pilot_drag_area
                                                                          + s.jumper_drag_area)))


def evaluate(base: Scenario, c9: Scenario, x: Sequence[float]) -> Fit:
    """Fly the calibration cases with Eq. 5 parameters x = (n, S1/S_m, (CA)s(S1)/(CA)0)."""
    chute, c9_chute = _with(base.parachute, x), _with(c9.parachute, x)
    one = build_stick(base)[0]
    cases = [replace(one, mass=95.0, speed=v, altitude=1000.0, parachute=chute, exit_time=0.0)
             for v in (60.0, 120.0)]
    # The Table 2 cases most likely to fill late: the lightest (70 kg at 100 m/s) and, above,
    # the slowest (95 kg at 60 m/s); the rest fill earlier (checked by reproduce, S8).
    cases += [replace(one, mass=70.0, speed=100.0, altitude=1000.0, parachute=chute, exit_time=0.0)]
    v2_system = replace(build_stick(c9)[0], parachute=c9_chute, exit_time=0.0)
    run = simulate(cases, dt=base.dt, dt_descent=base.dt_descent, t_max=8.0)
    e = Engine([v2_system], dt=c9.dt, dt_descent=c9.dt_descent)
    while e.phase[0] < Phase.DESCENDING:
        e.advance_to(e.t + 1.0)
    s = run.summary
    inf = s.full_inflation_time - s.line_stretch_time
    s4 = 100.0 * (inf[1] - inf[0]) / inf[0]
    tr = run.trajectory
    k = np.flatnonzero((tr.t > 0.0) & (tr.speed[:, 1] < tr.speed[:, 0]))
    s5 = float(tr.t[k[0]]) if k.size else float("inf")
    late, penalty = 0, 0.0
    for j, sys_ in enumerate(cases):
        if not np.isfinite(s.full_inflation_time[j]):
            late, penalty = late + 1, penalty + 1e6
            continue
        z = float(np.interp(s.full_inflation_time[j], tr.t, tr.z[:, j]))
        margin = s.full_inflation_speed[j] / _steady_speed(sys_, z) - 1.0
        late += int(margin <= 0.0)
        penalty += (max(0.0, LATE_MARGIN - margin) / LATE_SCALE) ** 2
    model = {"V2": float(e.summary.full_inflation_speed[0]), "S4": float(s4), "S5": s5, "n": float(x[0])}
    res = {k: (model[k] - t) / scale for k, (t, scale) in TARGETS.items()}
    obj = float(sum(r * r for r in res.values()) + penalty)
    return Fit(float(x[0]), float(x[1]), float(x[2]), model, res, obj if np.isfinite(obj) else 1e9, late)


def calibrate(base: Scenario, c9: Scenario, *, start: Sequence[float] = (8.0, 0.5, 0.05)) -> Fit:
    """Nelder-Mead on the objective within n ∈ [2, 20], 0.05 ≤ S1/S_m ≤ 0.95, 0.005 ≤ f_CA < S1/S_m."""
    from scipy.optimize import minimize

    def clip(x: np.ndarray) -> np.ndarray:
        n, f1, fca = x
        f1 = min(max(f1, 0.05), 0.95)
        return np.array([min(max(n, 2.0), 20.0), f1, min(max(fca, 0.005), 0.95 * f1)])

    res = minimize(lambda x: evaluate(base, c9, clip(x)).objective, np.array(start), method="Nelder-Mead",
                   options={"xatol": 1e-3, "fatol": 1e-4, "maxiter": 300})
    return evaluate(base, c9, clip(res.x))


def full_inflation_speed(scenario: Scenario, *, fill_constant: float | None = None) -> tuple[float, float]:
    """(speed m/s, time s) of the first system at full inflation; optionally another n."""
    chute = scenario.parachute if fill_constant is None else replace(scenario.parachute, fill_constant=fill_constant)
    engine = Engine(build_stick(scenario, parachutes=[chute] * len(scenario.masses)),
                    dt=scenario.dt, dt_descent=scenario.dt_descent)
    while engine.phase[0] < Phase.DESCENDING:
        engine.advance_to(engine.t + 1.0)
    return float(engine.summary.full_inflation_speed[0]), float(engine.summary.full_inflation_time[0])
