"""The compiled kernel: air-relative state (Galilean invariance), step stability, non-finite states, cache."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from para_sim_ros.cluster.pairs import pair_reports
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.engine import Engine, NumericalError
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.run import simulate


def _stick():
    sc = Scenario.from_values({"stick.masses": [90.0, 145.0, 70.0], "aircraft.altitude": 300.0})
    return sc, build_stick(sc)


def test_a_uniform_wind_shifts_every_position_by_w_t_and_leaves_separations_alone():
    sc, stick = _stick()
    calm = simulate(stick, dt=sc.dt, dt_descent=sc.dt_descent)
    w = np.array([6.0, -2.5])  # m/s east, north: the same at every height
    windy = simulate(stick, dt=sc.dt, dt_descent=sc.dt_descent,
                     wind=(np.array([0.0, 5000.0]), np.full(2, w[0]), np.full(2, w[1])))
    a, b = calm.trajectory, windy.trajectory
    assert np.array_equal(a.t, b.t)
    # Landed jumpers stop; everyone else (aboard too: the aircraft flies in the moving air) drifts.
    t_stop = np.minimum(a.t[:, None], calm.summary.landing_time[None, :])
    assert np.allclose(b.x - a.x, w[0] * t_stop, atol=1e-6)
    assert np.allclose(b.y - a.y, w[1] * t_stop, atol=1e-6)
    assert np.allclose(b.z, a.z, atol=1e-6)
    assert np.allclose(windy.summary.landing_time, calm.summary.landing_time, atol=1e-9)
    assert np.allclose(windy.summary.landing_speed, calm.summary.landing_speed, rtol=1e-9)  # air-relative
    drift = windy.summary.landing_x - calm.summary.landing_x
    assert np.allclose(drift, w[0] * calm.summary.landing_time, atol=1e-6)  # wind × time aloft (from t = 0)
    for p, q in zip(pair_reports(calm), pair_reports(windy), strict=True):
        assert q.critical_distance == pytest.approx(p.critical_distance, abs=1e-6)
        assert q.min_distance == pytest.approx(p.min_distance, abs=1e-6)


def test_a_light_system_under_a_huge_canopy_is_stepped_stably():
    # Steady descent at ~0.6 m/s: the coarse step (0.5 s) would be unstable (rate g/v ≈ 16/s).
    sc = Scenario.from_values({"stick.masses": [20.0], "parachute.drag_area": 2000.0,
                               "parachute.nominal_diameter": 50.0, "parachute.fill_constant": 1.0,
                               "aircraft.altitude": 300.0,
                               "aircraft.speed": 60.0})
    e = Engine(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent)
    e.run()
    assert e.done and np.isfinite(e.summary.landing_time[0])
    total_ca = 2000.0 + sc.parachute.pilot_drag_area + sc.jumper_drag_area
    steady = np.sqrt(2 * 20.0 * 9.80665 / (1.225 * total_ca))
    assert e.summary.landing_speed[0] == pytest.approx(steady, rel=0.01)


def test_a_blown_up_step_stops_the_run_naming_the_jumper_time_and_phase():
    # The issue-12 case: a 0.1 s step through a 250 m/s snatch of a 6.75 kg system under 2,000 m²:
    # RK4 is unstable there; the speed leaves what drag allows long before it overflows.
    sc = Scenario.from_values({"physics.dt": 0.1, "physics.dt_descent": 1.0, "stick.masses": [6.75],
                               "parachute.drag_area": 2000.0, "aircraft.speed": 250.0})
    e = Engine(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent)
    with pytest.raises(NumericalError, match=r"j01: the speed grew beyond what drag allows .* near t = [0-9.]+ s while (deploying|inflating)"):
        e.run()


def test_the_compiled_kernel_is_cached_for_the_installed_package(tmp_path):
    # Two fresh interpreters outside the repo import the installed package: the second one
    # must load every kernel from numba's cache instead of compiling it.
    code = ("import json\nfrom para_sim_ros.cluster.schedule import build_stick\n"
            "from para_sim_ros.physics.engine import Engine\nfrom para_sim_ros.physics.parameters import Scenario\n"
            "from para_sim_ros.physics import stepping as d\nimport para_sim_ros\n"
            "for n in (1, 64):\n"
            "    sc = Scenario.from_values({'stick.masses': [95.0] * n, 'aircraft.altitude': 50.0})\n"
            "    Engine(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent).run()\n"
            "st = [d.advance_serial.stats, d.advance_parallel.stats]\n"
            "print(json.dumps({'file': para_sim_ros.__file__, 'hits': sum(sum(s.cache_hits.values()) for s in st),"
            " 'misses': sum(sum(s.cache_misses.values()) for s in st)}))\n")
    runs = [json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                                      cwd=tmp_path, env=os.environ.copy(), timeout=600).stdout.splitlines()[-1])
            for _ in range(2)]
    assert "site-packages" in runs[1]["file"]
    assert runs[1]["hits"] == 2 and runs[1]["misses"] == 0, runs


def test_hermite_is_exact_for_a_cubic_and_its_velocity_is_the_derivative():
    from para_sim_ros.physics.interpolation import hermite

    def p(t):
        return np.array([2.0 * t**3 - t + 1.0, -t**2, 0.5 * t**3])

    def v(t):
        return np.array([6.0 * t**2 - 1.0, -2.0 * t, 1.5 * t**2])

    for t in (0.3, 0.77, 1.2):
        pos, vel = hermite(t, 0.2, p(0.2), v(0.2), 1.5, p(1.5), v(1.5))
        assert np.allclose(pos, p(t), atol=1e-12) and np.allclose(vel, v(t), atol=1e-12)


def test_what_a_timer_sees_equals_the_offline_run_at_any_tick():
    # Ticks of 0.04 s never cut a jumper's own steps (20 ms inflating, 0.5 s descending):
    # the state at a tick is interpolated, so live and offline runs take the same steps.
    sc, stick = _stick()
    run = simulate(stick, dt=sc.dt, dt_descent=sc.dt_descent)
    e = Engine(stick, dt=sc.dt, dt_descent=sc.dt_descent)
    worst, k = 0.0, 0
    while not e.done:
        k += 1
        e.advance_to(0.04 * k)
        pos = e.position()
        for j in range(3):
            t = min(e.t, run.summary.landing_time[j])
            worst = max(worst, float(np.max(np.abs(pos[:, j] - run.trajectory.position_at(j, t)))))
    assert worst < 1e-6
    assert np.array_equal(e.summary.landing_time, run.summary.landing_time)


def test_an_exit_on_the_tick_is_seen_at_that_tick_and_the_canopy_stays_open_to_touchdown():
    sc = Scenario.from_values({"stick.masses": [90.0, 90.0], "stick.interval": 0.4, "aircraft.altitude": 100.0})
    e = Engine(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent)
    first = e.advance_to(0.0)
    assert [(ev.jumper, ev.phase.label, ev.time) for ev in first] == [(0, "deploying", 0.0)]
    assert e.phase_labels() == ["deploying", "aboard"]
    second = e.advance_to(0.4)
    assert (1, "deploying", 0.4) in [(ev.jumper, ev.phase.label, ev.time) for ev in second]
    assert e.phase_labels()[1] == "deploying"
    landing = None
    while not e.done:
        e.advance_to(e.t + 0.04)
        if e.phase_labels()[0] == "descending":
            assert e.canopy_drag_area[0] == pytest.approx(sc.parachute.drag_area)
        landing = e.summary.landing_time[0]
    assert np.isfinite(landing) and e.canopy_drag_area[0] == 0.0
