"""The vectorised RK4: order of accuracy, analytic limits, events and vectorisation."""

from dataclasses import replace

import numpy as np
import pytest

from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.atmosphere import G0, density
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.run import simulate


def _landing(sc, dt):
    e = Engine(build_stick(sc), dt=dt, dt_descent=10 * dt)
    e.run()
    s = e.summary
    return np.array([s.landing_x[0], s.landing_time[0], s.line_stretch_speed[0], s.full_inflation_speed[0]])


@pytest.mark.parametrize("law", ["time", "distance"])
def test_rk4_converges_at_order_four_on_a_smooth_case(law):
    # Smooth case: no added mass (m_f ∝ (CA)^1.5 with CA = k1·S has a √S kink at line
    # stretch, see docs/model.md); every step size halves together. Steps from 16 ms: at
    # 1 ms the line-stretch speed is converged to 1e-11 and the ratios are rounding noise.
    # Eq. 5's shape pinned to version 2's (a nearly drag-free linear stage): with the profiles'
    # (CA)s(S1)/(CA)0 = 0.05 the ratios at these steps are 15-36, pre-asymptotic, not order 4.
    sc = Scenario.from_values({"aircraft.altitude": 150.0, "stick.masses": [95.0],
                               "parachute.added_mass_coefficient": 0.0, "parachute.inflation_law": law,
                               "parachute.fill_constant": 14.85, "parachute.initial_fill_fraction": 0.461,
                               "parachute.initial_drag_fraction": 0.005})
    a, b, c = (_landing(sc, dt) for dt in (0.016, 0.008, 0.004))
    ratio = (a - b) / (b - c)
    # landing x, landing time, line-stretch speed, full-inflation speed
    assert np.all((ratio > 11.0) & (ratio < 21.0)), ratio


def test_added_mass_case_is_converged_at_the_default_step():
    sc = Scenario.from_values({"aircraft.altitude": 150.0, "stick.masses": [95.0]})
    coarse = _landing(sc, 0.002)
    fine = _landing(sc, 0.001)
    assert np.allclose(coarse, fine, rtol=1e-5)


def test_without_drag_the_trajectory_is_the_exact_projectile():
    sc = Scenario.from_values({"aircraft.altitude": 500.0, "aircraft.speed": 80.0, "stick.masses": [95.0],
                               "parachute.deployment_force": 0.0})
    stick = build_stick(sc)
    chute = replace(stick[0].parachute, pilot_drag_area=0.0)
    s = replace(stick[0], parachute=chute, jumper_drag_area=0.0)
    run = simulate([s], dt=0.001, dt_descent=0.1)
    tr = run.trajectory
    air = (tr.t > 0) & (tr.z[:, 0] > 0)
    t = tr.t[air]
    assert np.allclose(tr.x[air, 0], 80.0 * t, rtol=1e-9, atol=1e-7)
    assert np.allclose(tr.z[air, 0], 500.0 - 0.5 * G0 * t**2, rtol=1e-9, atol=1e-7)
    assert run.summary.landing_time[0] == pytest.approx(np.sqrt(2 * 500.0 / G0), rel=1e-9)
    assert run.summary.landing_x[0] == pytest.approx(80.0 * np.sqrt(2 * 500.0 / G0), rel=1e-9)
    assert np.isnan(run.summary.line_stretch_time[0])  # nothing pulls the lines out


@pytest.mark.parametrize(("mass", "altitude"), [(70.0, 600.0), (95.0, 1500.0), (145.0, 3000.0)])
def test_steady_descent_speed_is_the_drag_balance(mass, altitude):
    sc = Scenario.from_values({"aircraft.altitude": altitude, "stick.masses": [mass]})
    run = simulate(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent)
    tr, c = run.trajectory, sc.parachute
    total_ca = c.drag_area + c.pilot_drag_area + sc.jumper_drag_area
    settled = tr.t > run.summary.full_inflation_time[0] + 20.0
    for k in np.flatnonzero(settled & (tr.z[:, 0] > 1.0))[::50]:
        expected = np.sqrt(2 * mass * G0 / (density(tr.z[k, 0]) * total_ca))
        assert tr.speed[k, 0] == pytest.approx(expected, rel=0.005)
    assert run.summary.landing_speed[0] == pytest.approx(np.sqrt(2 * mass * G0 / (density(0.0) * total_ca)), rel=0.005)


def test_event_times_do_not_jitter_with_the_step():
    sc = Scenario.load()
    times = []
    for dt in (0.001, 0.0005):
        e = Engine(build_stick(sc), dt=dt, dt_descent=0.1)
        e.advance_to(8.0)
        times.append((e.summary.line_stretch_time[0], e.summary.full_inflation_time[0]))
    # Located events, not snapped to the step grid (that would be 1e-3 s): the paper profile's fill
    # ends slowly (at descent speed, S_m crossed at a few m/s), so its time is the softer, 2e-6 s.
    assert times[0] == pytest.approx(times[1], abs=1e-5)


def test_landing_is_located_inside_the_step():
    sc = Scenario.from_values({"aircraft.altitude": 200.0, "stick.masses": [95.0]})
    run = simulate(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent)
    assert run.trajectory.z[-1, 0] == 0.0
    assert run.summary.landing_time[0] % sc.dt_descent > 1e-6  # not snapped to the grid


def test_one_code_path_for_one_and_many_jumpers():
    sc = Scenario.from_values({"aircraft.altitude": 300.0, "stick.masses": [95.0], "stick.interval": 0.4})
    solo = simulate(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent).summary
    many = Scenario.from_values({"aircraft.altitude": 300.0, "stick.masses": [95.0] * 50, "stick.interval": 0.4})
    big = simulate(build_stick(many), dt=sc.dt, dt_descent=sc.dt_descent).summary
    for k in (0, 17, 49):
        assert big.line_stretch_speed[k] == pytest.approx(solo.line_stretch_speed[0], rel=1e-9)
        assert big.landing_time[k] - big.exit_time[k] == pytest.approx(solo.landing_time[0], abs=1e-6)
        assert big.landing_x[k] - 100.0 * big.exit_time[k] == pytest.approx(solo.landing_x[0], abs=1e-6)
