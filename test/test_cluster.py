"""Sticks: schedules, Eq. 6, critical and minimum distances, breach spans, overrides."""

import numpy as np
import pytest

from para_sim_ros.cluster.pairs import (
    all_pairs,
    breach_spans,
    pair_reports,
    safety_distance_eq6,
    separations,
)
from para_sim_ros.cluster.schedule import build_stick, exit_schedule
from para_sim_ros.physics.parameters import ConfigError, Scenario
from para_sim_ros.physics.run import simulate


def test_c1_safety_distance_is_13_85_m():
    chute = Scenario.load().parachute
    assert safety_distance_eq6(leader=chute, follower=chute) == pytest.approx(13.85, abs=1e-12)


def test_two_queues_alternate_sides_and_explicit_times_override():
    times, ys = exit_schedule(4, queues=2, interval=0.4, exit_width=2.5)
    assert times == pytest.approx([0.0, 0.4, 0.8, 1.2]) and ys == [1.25, -1.25, 1.25, -1.25]
    times, ys = exit_schedule(3, queues=1, interval=0.4, exit_width=2.5, exit_times=[1.0, 1.5, 3.0])
    assert times == [0.0, 0.5, 2.0] and ys == [0.0, 0.0, 0.0]


def test_per_system_parachute_overrides_change_eq6():
    sc = Scenario.from_values({"stick.masses": [90.0, 90.0, 90.0], "stick.nominal_diameters": [11.7, 8.5, 11.7],
                               "stick.system_lengths": [8.0, 8.0, 6.0]})
    stick = build_stick(sc)
    assert safety_distance_eq6(leader=stick[1].parachute, follower=stick[2].parachute) == pytest.approx(8.5 / 2 + 6.0)
    with pytest.raises(ConfigError, match="stick.drag_areas"):
        Scenario.from_values({"stick.masses": [90.0, 90.0], "stick.drag_areas": [90.0]})


@pytest.fixture(scope="module")
def stick_run():
    sc = Scenario.from_values({"stick.masses": [90.0, 120.0, 70.0, 145.0], "aircraft.altitude": 400.0})
    return sc, simulate(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent)


def test_critical_distance_is_the_distance_at_the_followers_line_stretch(stick_run):
    sc, run = stick_run
    rep = pair_reports(run)[0]
    t2, d = rep.critical_time, rep.critical_distance
    assert t2 == run.summary.line_stretch_time[1]
    # Hermite interpolation agrees with the nearest sample carried to t2 at its relative velocity
    # (error a·δt² ≈ 30 m/s² × (10 ms)² = 3 mm).
    tr = run.trajectory
    k = int(np.argmin(np.abs(tr.t - t2)))
    rel_p = np.array([tr.x[k, 0] - tr.x[k, 1], tr.y[k, 0] - tr.y[k, 1], tr.z[k, 0] - tr.z[k, 1]])
    rel_v = np.array([tr.vx[k, 0] - tr.vx[k, 1], tr.vy[k, 0] - tr.vy[k, 1], tr.vz[k, 0] - tr.vz[k, 1]])
    assert d == pytest.approx(np.linalg.norm(rel_p + rel_v * (t2 - tr.t[k])), abs=0.01)
    follower_at = run.trajectory.position_at(1, t2)
    assert follower_at[1] == pytest.approx(-1.25)


def test_pair_reports_cover_adjacent_pairs_and_flag_unsafe_ones(stick_run):
    _, run = stick_run
    reports = pair_reports(run)
    assert [(r.leader, r.follower) for r in reports] == [("j01", "j02"), ("j02", "j03"), ("j03", "j04")]
    for r in reports:
        assert r.safe == (r.critical_distance >= r.safety_distance)
        assert r.min_distance <= r.critical_distance
    # A heavy leader closes the gap (paper §4.4): 120 kg before 70 kg is the worst pair.
    assert min(reports, key=lambda r: r.critical_distance).leader == "j02"


def test_breach_spans_check_all_pairs_and_match_the_separation(stick_run):
    _, run = stick_run
    spans = breach_spans(run)
    assert spans, "a 0.4 s stick at 100 m/s has breaches"
    seen = {(b.leader, b.follower) for b in spans}
    assert seen <= {(run.systems[a].id, run.systems[b].id) for a, b in all_pairs(4)}
    sep = separations(run, np.array(all_pairs(4)))
    for b in spans:
        col = all_pairs(4).index((int(b.leader[1:]) - 1, int(b.follower[1:]) - 1))
        inside = (run.trajectory.t > b.start + 1e-9) & (run.trajectory.t < b.end - 1e-9)
        assert np.all(sep[inside, col] < b.threshold)
        assert b.min_distance == pytest.approx(np.nanmin(sep[inside | (run.trajectory.t == b.start), col]), abs=1e-9)


def test_breach_spans_find_non_adjacent_pairs():
    # At 60 m/s the stick stays bunched: systems two apart come within Eq. 6 too (as the live run shows).
    sc = Scenario.from_values({"aircraft.speed": 60.0, "aircraft.altitude": 80.0,
                               "stick.masses": [90.0, 120.0, 70.0, 145.0]})
    run = simulate(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent)
    seen = {(b.leader, b.follower) for b in breach_spans(run)}
    assert {("j01", "j03"), ("j02", "j04")} <= seen
    adjacent_only = {(b.leader, b.follower) for b in breach_spans(run, pairs=[(0, 1), (1, 2), (2, 3)])}
    assert adjacent_only < seen


def test_the_separation_plot_shows_the_stick_from_its_first_exit_to_just_after_its_last_line_stretch():
    # The demo's six-jumper stick: the pairs' critical instants come within ~2.5 s of the first exit; a
    # 14 s axis squeezed them into its first sixth. The window ends 4 s after the last one.
    from conftest import ROOT

    from para_sim_ros.analysis.report import AFTER_LAST_CRITICAL, separation_window

    sc = Scenario.load(ROOT / "config" / "two_queue_stick.yaml")
    run = simulate(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent)
    reports = pair_reports(run)
    t0, t1 = separation_window(run, reports, end=2.0 + 12.0)
    assert t0 == 0.0
    assert t1 == pytest.approx(max(r.critical_time for r in reports) + AFTER_LAST_CRITICAL)
    assert t1 < 8.0
    assert separation_window(run, reports, end=3.0)[1] == 3.0  # never beyond the side view's window
