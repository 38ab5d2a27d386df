"""The paper profile's one fitted constant, n of S_m = n·D0, on V2 alone; what each profile consumed.

Objective (CLAIMS.md: "calibrated only on V2"): the C-9 of Table 1, from line stretch at 77 m/s,
reaches full inflation at the experiment's 22.9 m/s (paper §2.3, Fig. 4, from Heinrich and
Saari [23]). One target and one unknown, so the fit is a root, not a weighted sum: n with
v(S_m; n) = 22.9, the other constants at the profile's sourced values (physics/profiles.py).
The term is not inert: a longer inflation distance decelerates the C-9 further before S_m, so
the speed at full inflation falls monotonically with n (about −3 m/s per unit n at the root,
recorded as ``sensitivity``), and the root in [4, 12] is unique. With S1/S_m = 0.5 and
f_CA = 0.05 it is n = 7.112 (profiles.PAPER_FILL_CONSTANT; test_validation re-derives it).
The fill_time profile is fitted to nothing: its n is Knacke's table value.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any

from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.dynamics import Phase
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.profiles import CALIBRATED_CLAIMS, PROFILE_KEYS, PROFILES

#: Experiment's speed at full inflation of the C-9 case, m/s (paper §2.3, from Heinrich & Saari [23]).
C9_EXPERIMENT_SPEED = 22.9
#: The paper's own model at the same instant, m/s (paper §2.3: 24.7 m/s, 7.8 % off).
C9_PAPER_MODEL_SPEED = 24.7
#: Bracket of the root search for n, -: Knacke's table spans 7 (ringsail) to 14 (ribbon).
FIT_BRACKET = (4.0, 12.0)
#: Step of the finite difference that measures dV2/dn, -.
SENSITIVITY_STEP = 0.01


@dataclass(frozen=True)
class Calibration:
    """What a profile's constants were fitted to (calibration.json): the claims consumed and the fit."""

    profile: str
    consumed_claims: tuple[str, ...]
    objective: str
    fitted: dict[str, float]
    target: dict[str, float]
    model: dict[str, float]
    residual: dict[str, float]
    sensitivity: dict[str, float] = field(default_factory=dict)

    def as_json(self) -> dict[str, Any]:
        """The record as calibration.json holds it."""
        return asdict(self)


def full_inflation_speed(scenario: Scenario, *, fill_constant: float | None = None) -> tuple[float, float]:
    """(speed m/s, time s) of the first system at full inflation; optionally another n."""
    chute = scenario.parachute if fill_constant is None else replace(scenario.parachute, fill_constant=fill_constant)
    engine = Engine(build_stick(scenario, parachutes=[chute] * len(scenario.masses)),
                    dt=scenario.dt, dt_descent=scenario.dt_descent)
    while engine.phase[0] < Phase.DESCENDING:
        engine.advance_to(engine.t + 1.0)
    return float(engine.summary.full_inflation_speed[0]), float(engine.summary.full_inflation_time[0])


def fit_v2(c9: Scenario) -> float:
    """N at which the C-9 case (V2) reaches full inflation at 22.9 m/s, every other constant as given."""
    from scipy.optimize import brentq

    def miss(n: float) -> float:
        return full_inflation_speed(c9, fill_constant=n)[0] - C9_EXPERIMENT_SPEED

    return float(brentq(miss, *FIT_BRACKET, xtol=1e-5))


def calibration_record(c9: Scenario, *, v2: float | None = None) -> Calibration:
    """The calibration of the profile c9 flies: V2 at its n, the claims its constants consumed.

    v2: the C-9's speed at full inflation if already flown (reproduce's one run), m/s.
    """
    profile = str(c9.values["model"])
    n = c9.parachute.fill_constant
    v2 = full_inflation_speed(c9)[0] if v2 is None else v2
    # The profile's fit is consumed only if its fitted constant is what flies (a value given
    # explicitly wins over the profile, and was fitted to nothing here).
    fitted = all(c9.values[k] == PROFILES[profile][k] for k in PROFILE_KEYS)
    consumed = CALIBRATED_CLAIMS[profile] if fitted else ()
    if not consumed:
        why = ("none: every constant is a table or literature value (physics/profiles.py)" if fitted else
               "none: the profile's constants were overridden, so nothing flown was fitted to a claim")
        return Calibration(profile, (), why,
                           {}, {"V2": C9_EXPERIMENT_SPEED}, {"V2": v2}, {"V2": v2 - C9_EXPERIMENT_SPEED})
    slope = (full_inflation_speed(c9, fill_constant=n + SENSITIVITY_STEP)[0] - v2) / SENSITIVITY_STEP
    return Calibration(profile, consumed,
                       "root of v_full(n) - 22.9 m/s: the C-9 of Table 1 from line stretch at 77 m/s (V2) alone",
                       {"parachute.fill_constant": n}, {"V2": C9_EXPERIMENT_SPEED}, {"V2": v2},
                       {"V2": v2 - C9_EXPERIMENT_SPEED}, {"dV2/dn (m/s per unit n)": slope})
