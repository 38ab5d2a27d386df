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


def test_v2_c9_full_inflation_within_the_papers_own_error(config_dir):
    sc = Scenario.load(config_dir / "validation_c9.yaml")
    v, t = full_inflation_speed(sc)
    paper_error = abs(C9_PAPER_MODEL_SPEED - C9_EXPERIMENT_SPEED) / C9_EXPERIMENT_SPEED
    assert paper_error == pytest.approx(0.078, abs=0.002)
    assert abs(v - C9_EXPERIMENT_SPEED) / C9_EXPERIMENT_SPEED < paper_error
    assert 0.5 < t < 3.0  # a C-9 fills in a second or two


def test_table1_masses_are_read_as_the_jumper_and_the_configs_hold_the_system(config_dir):
    # Table 1 gives m_w (the jumper); stick.masses is the whole system M = m_w + m_s + m_ys.
    for name, m_w in (("validation_c9.yaml", 200.0), ("validation_deployment.yaml", 102.25)):
        sc = Scenario.load(config_dir / name)
        c = sc.parachute
        assert sc.masses[0] == pytest.approx(m_w + c.canopy_mass + c.pilot_mass), name


def test_the_paper_profiles_n_is_the_v2_root_and_the_fit_moves_v2(config_dir):
    # The paper profile fits n on V2 alone: the configured n is the root of v_full(n) = 22.9 m/s,
    # and V2 moves with n (about -3 m/s per unit n), so the target is not inert.
    from para_sim_ros.physics.profiles import PAPER_FILL_CONSTANT
    from para_sim_ros.studies.calibration import calibration_record, fit_v2

    c9 = Scenario.load(config_dir / "validation_c9.yaml")
    assert c9.parachute.inflation_law == "distance" and c9.parachute.fill_constant == PAPER_FILL_CONSTANT
    assert fit_v2(c9) == pytest.approx(PAPER_FILL_CONSTANT, abs=1e-3)
    cal = calibration_record(c9)
    assert cal.consumed_claims == ("V2",) and cal.fitted == {"parachute.fill_constant": PAPER_FILL_CONSTANT}
    assert abs(cal.residual["V2"]) < 0.01
    assert -4.0 < cal.sensitivity["dV2/dn (m/s per unit n)"] < -2.0
    # Knacke's n = 8 under the same law: 20.4 m/s, 10.9 % below the experiment (the fit is 11 % below 8).
    v8, _ = full_inflation_speed(c9, fill_constant=8.0)
    assert v8 == pytest.approx(20.43, abs=0.05) and abs(v8 / C9_EXPERIMENT_SPEED - 1) == pytest.approx(0.108, abs=0.003)


def test_an_overridden_fit_is_not_called_calibrated(config_dir):
    from para_sim_ros.studies.calibration import calibration_record

    cal = calibration_record(Scenario.load(config_dir / "validation_c9.yaml", {"parachute.fill_constant": 9.0}))
    assert cal.consumed_claims == () and cal.fitted == {} and "overridden" in cal.objective


def test_the_fill_time_profile_fits_nothing(config_dir):
    from para_sim_ros.studies.calibration import calibration_record

    c9 = Scenario.load(config_dir / "validation_c9.yaml", {"model": "fill_time"})
    assert c9.parachute.inflation_law == "time" and c9.parachute.fill_constant == 8.0
    cal = calibration_record(c9)
    assert cal.consumed_claims == () and cal.fitted == {}
    # Knacke's infinite-mass n fills the C-9 0.88 s after line stretch: faster than the experiment.
    v, t = full_inflation_speed(c9)
    assert t == pytest.approx(8.0 * 8.5 / 77.0, rel=1e-3) and v > C9_EXPERIMENT_SPEED


def test_the_deployed_length_sets_line_stretch_and_eq6_keeps_the_lines(config_dir):
    # The bag pays out the lines and then the canopy (D0/2): 13.85 m, stretch at ≈ 0.31 s; the
    # same system with the canopy's length set to 0 stretches at the old 0.21 s.
    sc = Scenario.load(config_dir / "paper_section3.yaml")
    assert sc.parachute.deployed_length == pytest.approx(8.0 + 11.7 / 2)
    t_full, _ = _line_stretch(sc)
    t_lines, _ = _line_stretch(Scenario.load(config_dir / "paper_section3.yaml", {"parachute.canopy_length": 0.0}))
    assert t_full == pytest.approx(0.309, abs=0.005) and t_lines == pytest.approx(0.21, abs=0.005)
    from para_sim_ros.cluster.pairs import safety_distance_eq6

    assert safety_distance_eq6(leader=sc.parachute, follower=sc.parachute) == pytest.approx(13.85)


@pytest.mark.parametrize("altitude", [1000.0, 2000.0, 3000.0, 4000.0])
def test_s1_full_deployment_at_about_0_3_s(config_dir, altitude):
    t2, _ = _line_stretch(Scenario.load(config_dir / "paper_section3.yaml", {"aircraft.altitude": altitude}))
    assert t2 == pytest.approx(0.3, abs=0.05)
