"""The schedule planner: safe when re-simulated from scratch, never longer than a safe fixed interval."""

import itertools
import json

import numpy as np
import pytest
from conftest import run_cli

from para_sim_ros.cluster.pairs import pair_reports
from para_sim_ros.cluster.planner import Schedule, best_order, plan, stick_for
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.run import simulate


def _resimulate(sc, schedule):
    run = simulate(stick_for(sc, schedule), dt=sc.dt, dt_descent=sc.dt_descent, t_max=schedule.last_exit_time + 3.0)
    return pair_reports(run)


@pytest.mark.parametrize("masses", [[90.0, 120.0, 70.0, 145.0], [145.0, 120.0, 90.0, 70.0], [70.0, 145.0, 70.0, 145.0]])
def test_planned_schedule_is_safe_when_resimulated(masses):
    sc = Scenario.from_values({"stick.masses": masses, "aircraft.altitude": 1000.0})
    margin = 1.1
    planned, baselines = plan(sc, masses, margin=margin, min_interval=0.4)
    assert sorted(planned.order) == sorted(masses)
    for r in _resimulate(sc, planned):
        assert r.critical_distance >= margin * r.safety_distance - 1e-3, r
    best_fixed = baselines[-1]
    assert planned.last_exit_time <= best_fixed.last_exit_time + 1e-9
    for r in _resimulate(sc, best_fixed):
        assert r.critical_distance >= margin * r.safety_distance - 1e-3, r
    gaps = np.diff(planned.exit_times)
    assert np.all(gaps >= 0.4 - 1e-9)


def test_clearance_objective_keeps_every_pairs_nearest_parts_apart_when_resimulated():
    from para_sim_ros.cluster.pairs import fly_stick

    masses = [90.0, 120.0, 70.0, 145.0]
    sc = Scenario.from_values({"stick.masses": masses, "aircraft.altitude": 1000.0})
    planned, baselines = plan(sc, masses, margin=1.0, min_interval=0.4, objective="clearance", min_clearance=3.5)
    _, tracker = fly_stick(stick_for(sc, planned), dt=sc.dt, dt_descent=sc.dt_descent)
    for r in tracker.reports():  # the streaming tracker has the systems' parts (the trajectory has not)
        assert r.critical_clearance >= 3.5 - 0.02, r
    _, fixed = fly_stick(stick_for(sc, baselines[0]), dt=sc.dt, dt_descent=sc.dt_descent)
    assert min(r.critical_clearance for r in fixed.reports()) < 3.5  # the 0.4 s stick does not keep it


def test_held_karp_matches_brute_force():
    rng = np.random.default_rng(3)
    cost = rng.uniform(0.4, 1.2, (5, 5))
    labels = list(range(5))
    order = best_order(cost, labels)
    total = sum(cost[a, b] for a, b in itertools.pairwise(order))
    brute = min(sum(cost[a, b] for a, b in itertools.pairwise(p)) for p in itertools.permutations(labels))
    assert total == pytest.approx(brute)


def test_schedule_last_exit():
    assert Schedule("x", (90.0, 90.0), (0.0, 0.7)).last_exit_time == 0.7


def test_plan_cli_json_and_table():
    r = run_cli("plan", "--masses", "90,120,70", "--json", "--altitude", "600")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert set(out) >= {"order", "exit_times", "pairs", "last_exit_time", "baselines"}
    assert len(out["pairs"]) == 2 and len(out["baselines"]) == 3
    fixed = out["baselines"][0]
    assert fixed["exit_times"] == pytest.approx([0.0, 0.4, 0.8])
    r = run_cli("plan", "--masses", "90,120", "--altitude", "600")
    assert r.returncode == 0 and "planned" in r.stdout and "fixed 0.4 s" in r.stdout


@pytest.mark.parametrize("args", [["--masses", ""], ["--masses", "90,-3"], ["--masses", "90,abc"],
                                  ["--masses", "90", "--margin", "0"], ["--masses", "90", "--margin", "-1"],
                                  ["--masses", "90", "--bogus"], ["--masses", "90", "--queues", "3"]])
def test_plan_bad_input_exits_2_with_one_line(args):
    r = run_cli("plan", *args)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


def test_the_planners_pair_systems_start_in_the_scenarios_phase():
    """The planner's systems leave as `jump`'s would (cluster.schedule.build_stick): physics.start_phase included."""
    from para_sim_ros.cluster.planner import pair_system
    from para_sim_ros.cluster.schedule import build_stick

    for phase in ("deploying", "inflating"):
        sc = Scenario.from_values({"stick.masses": [95.0], "physics.start_phase": phase})
        solo = simulate([pair_system(sc, 95.0)], dt=sc.dt, dt_descent=sc.dt_descent, t_max=20.0).summary
        same = simulate(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent, t_max=20.0).summary
        assert solo.line_stretch_time[0] == same.line_stretch_time[0]
        assert solo.full_inflation_time[0] == same.full_inflation_time[0]
        assert (solo.line_stretch_time[0] == 0.0) == (phase == "inflating")


@pytest.mark.parametrize("values", [
    {"stick.queues": 1},
    {"stick.queues": 2, "wind.profile": "power", "wind.speed": 8.0, "wind.direction": 300.0},
])
def test_the_planners_priced_critical_distance_is_the_ledgers_on_the_planned_stick(values):
    # The planner prices a gap by flying the pair with the ledger (planner.measure): on the planned
    # stick, flown whole by `jump`'s path, every adjacent pair's critical distance is the priced one
    # (the stick's own sample grid differs from the pricing flight's: the leader's Hermite knots).
    # With wind and two doors the planner flies both sides and keeps the worse.
    from para_sim_ros.cluster.pairs import fly_stick
    from para_sim_ros.cluster.planner import measure, nominal_pairs

    masses = [90.0, 120.0, 70.0, 145.0]
    sc = Scenario.from_values({"stick.masses": masses, "aircraft.altitude": 1000.0, **values})
    planned, _ = plan(sc, masses, margin=1.1, min_interval=0.4)
    distinct = sorted(masses)
    flights = nominal_pairs(sc, distinct)
    _, tracker = fly_stick(stick_for(sc, planned), dt=sc.dt, dt_descent=sc.dt_descent, wind=sc.wind)
    reports = tracker.reports()
    assert len(reports) == 3
    for k, r in enumerate(reports):
        lead, fol = (distinct.index(m) for m in planned.order[k:k + 2])
        gap = planned.exit_times[k + 1] - planned.exit_times[k]
        priced = float(measure(flights, np.array([[lead, fol]]), np.array([[gap]]), criterion="critical_distance")[0, 0])
        if sc.queues == 1:
            assert priced == pytest.approx(r.critical_distance, abs=1e-3), (k, priced, r)
        else:  # the stick's pair is from one side, the price the worse side
            assert priced <= r.critical_distance + 1e-3, (k, priced, r)
        assert r.critical_distance >= 1.1 * r.safety_distance - 1e-3


def test_a_pair_is_priced_from_both_doors_in_a_crosswind():
    # Two queues alternate doors: j01-j02 leaves left then right, j02-j03 right then left. In a
    # sheared crosswind the two differ (a uniform wind moves the pair as one: no difference); the
    # price is the worse, and in calm air they are mirror images.
    from dataclasses import replace

    from para_sim_ros.cluster.planner import measure, nominal_pairs

    def priced(values, sides=None):
        sc = Scenario.from_values({"stick.masses": [90.0], "stick.queues": 2, **values})
        f = nominal_pairs(sc, [90.0])
        f = f if sides is None else replace(f, sides=sides)
        return float(measure(f, np.array([[0, 0]]), np.array([[0.5]]), criterion="critical_distance")[0, 0])

    cross = {"wind.profile": "power", "wind.speed": 10.0, "wind.direction": 0.0}  # from the north, heading east
    left, right = priced(cross, (1.0,)), priced(cross, (-1.0,))
    assert 1e-5 < abs(left - right) < 0.01  # 0.1 mm at 1,000 m: the shear across the pair's few metres
    assert priced(cross) == pytest.approx(min(left, right), abs=1e-9)
    assert priced({}, (1.0,)) == pytest.approx(priced({}, (-1.0,)), abs=1e-9)


@pytest.mark.parametrize("resolution", [0.1, 0.25])
def test_the_plans_gaps_are_multiples_of_its_resolution_and_the_rounded_stick_meets_its_objective(resolution):
    # A jumpmaster calls tenths of a second: each gap rounded up (never down) from the smallest that
    # meets the objective, the order chosen on the rounded gaps, the stick re-flown by `jump`'s path.
    masses = [90.0, 120.0, 70.0, 145.0]
    r = run_cli("plan", "--masses", ",".join(f"{m:g}" for m in masses), "--margin", "1.1", "--resolution",
                str(resolution), "--altitude", "600", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    gaps = np.diff(out["exit_times"])
    assert np.allclose(gaps / resolution, np.round(gaps / resolution), atol=1e-9), gaps
    assert out["meets_objective"] is True and out["short_of_objective_m"] == 0.0
    assert all(p["critical_distance"] >= 1.1 * p["safety_distance"] - 1e-3 for p in out["pairs"])
    fine = run_cli("plan", "--masses", ",".join(f"{m:g}" for m in masses), "--margin", "1.1", "--resolution",
                   "0.001", "--altitude", "600", "--json")
    assert fine.returncode == 0, fine.stderr
    # rounding costs at most one step a gap; never saves time
    loss = out["last_exit_time"] - json.loads(fine.stdout)["last_exit_time"]
    assert -1e-9 <= loss <= resolution * (len(masses) - 1) + 1e-9


def test_a_rounded_plan_that_misses_its_objective_says_by_how_much():
    # The fixed-interval baseline at 0.4 s misses margin 1.1 (the §4 stick's 9 m pairs): the same
    # re-check that passes the plan names the pair and the metres it lacks.
    r = run_cli("plan", "--masses", "90,120,70,145", "--margin", "1.1", "--altitude", "600", "--json")
    assert r.returncode == 0, r.stderr
    fixed = json.loads(r.stdout)["baselines"][0]
    assert fixed["meets_objective"] is False and fixed["short_of_objective_m"] > 1.0
    w = fixed["worst_pair"]
    assert fixed["short_of_objective_m"] == pytest.approx(1.1 * w["safety_distance"] - w["critical_distance"])
    bad = run_cli("plan", "--masses", "90,90", "--resolution", "0")
    assert bad.returncode == 2 and "--resolution" in bad.stderr and "Traceback" not in bad.stderr
