"""The paper's validation (Table 1, V1 and V2) and the Section 3 deployment time (S1)."""

import numpy as np
import pytest

from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.dynamics import DEPLOYING
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.studies.calibration import (
    C9_EXPERIMENT_SPEED,
    C9_PAPER_MODEL_SPEED,
    calibrate_fill_constant,
    full_inflation_speed,
)


def _line_stretch(sc):
    e = Engine(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent)
    while e.phase[0] <= DEPLOYING:
        e.advance_to(e.t + 0.01)
    return float(e.summary.line_stretch_time[0]), float(e.summary.line_stretch_speed[0])


def test_v1_line_stretch_speed_rises_linearly_with_deplaning_speed(config_dir):
    # Range 40-120 m/s: the span of personnel and cargo deplaning speeds (paper Table 2: 60-120).
    speeds = np.arange(40.0, 121.0, 10.0)
    out = np.array([_line_stretch(Scenario.load(config_dir / "validation_deployment.yaml",
                                                {"aircraft.speed": float(v)}))[1] for v in speeds])
    slope, icpt = np.polyfit(speeds, out, 1)
    r2 = 1.0 - np.sum((out - (slope * speeds + icpt)) ** 2) / np.sum((out - out.mean()) ** 2)
    assert r2 >= 0.99
    assert 0.5 < slope < 1.0  # deployed speed rises with, and stays below, the deplaning speed
    assert np.all(out < speeds)


def test_v2_c9_full_inflation_closer_to_experiment_than_the_paper(config_dir):
    sc = Scenario.load(config_dir / "validation_c9.yaml")
    v, t = full_inflation_speed(sc)
    paper_error = abs(C9_PAPER_MODEL_SPEED - C9_EXPERIMENT_SPEED) / C9_EXPERIMENT_SPEED
    assert paper_error == pytest.approx(0.078, abs=0.002)
    assert abs(v - C9_EXPERIMENT_SPEED) / C9_EXPERIMENT_SPEED < paper_error
    assert abs(v - C9_EXPERIMENT_SPEED) < 0.1  # calibrated on this case
    assert 0.5 < t < 2.0  # a C-9 fills in about a second


def test_v2_calibration_reproduces_the_configured_fill_constant(config_dir):
    sc = Scenario.load(config_dir / "validation_c9.yaml")
    n = calibrate_fill_constant(sc, tol=1e-3)
    assert n == pytest.approx(sc.parachute.fill_constant, abs=0.02)
    assert 5.0 < n < 9.0  # near Knacke's n ≈ 8 for solid flat circular canopies


@pytest.mark.parametrize("altitude", [1000.0, 2000.0, 3000.0, 4000.0])
def test_s1_full_deployment_at_about_0_3_s(config_dir, altitude):
    t2, _ = _line_stretch(Scenario.load(config_dir / "paper_section3.yaml", {"aircraft.altitude": altitude}))
    assert t2 == pytest.approx(0.3, abs=0.1)
