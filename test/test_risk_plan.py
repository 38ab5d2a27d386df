"""Planning under uncertainty: each run's gap from solo flights, the quantile rule, CLI errors."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from conftest import run_cli

from para_sim_ros.cluster.dispersion import Dispersion, parse
from para_sim_ros.cluster.montecarlo import wilson
from para_sim_ros.cluster.pairs import fly_stick
from para_sim_ros.cluster.planner import PlanError
from para_sim_ros.cluster.risk_plan import breaches_allowed, drawn_pairs, gap_needed, risk_plan
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.parameters import Scenario

PAIR = {"stick.masses": [90.0, 90.0], "stick.queues": 1, "aircraft.altitude": 300.0}


def _deterministic_gap() -> float:
    """Bisection with `jump`: the gap at which the pair's closest approach is the Eq. 6 distance."""
    def closest(g: float) -> tuple[float, float]:
        sc = Scenario.from_values({**PAIR, "stick.exit_times": [0.0, g]})
        _, tr = fly_stick(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent)
        r = tr.reports()[0]
        return r.min_distance, r.safety_distance

    lo, hi = 0.4, 1.0
    for _ in range(16):
        mid = 0.5 * (lo + hi)
        d, s = closest(mid)
        lo, hi = (lo, mid) if d >= s else (mid, hi)
    return hi


def test_without_dispersion_every_run_needs_the_deterministic_gap():
    sc = Scenario.from_values(PAIR)
    flights = drawn_pairs(sc, Dispersion(), [90.0], seed=0, runs=range(3))
    g = gap_needed(flights, np.array([[0, 0]]), need=13.85, floor=0.0)
    assert g.shape == (3, 1) and np.ptp(g) == 0.0
    assert g[0, 0] == pytest.approx(_deterministic_gap(), abs=2e-3)


def test_without_dispersion_the_critical_distance_plan_is_the_deterministic_planners():
    # Both planners price by the ledger: with nothing drawn, the gap keeping P(critical distance
    # below Eq. 6) at 0 is the deterministic planner's gap, for every ordered pair of masses.
    from para_sim_ros.cluster.planner import plan

    masses = [70.0, 120.0]
    sc = Scenario.from_values({**PAIR, "stick.masses": masses, "aircraft.altitude": 1000.0})
    _, cost = risk_plan(sc, masses, Dispersion(), probability=0.5, margin=1.0, min_interval=0.0, runs=4, seed=0,
                        criterion="critical_distance", resolution=1e-3)
    planned, _ = plan(sc, masses, margin=1.0, min_interval=0.0, resolution=1e-3)
    gaps = dict(zip(itertools.pairwise(planned.order), np.diff(planned.exit_times), strict=True))
    (a, b), g = next(iter(gaps.items()))
    assert cost[sorted(masses).index(a), sorted(masses).index(b)] == pytest.approx(g, abs=2e-3)
    assert cost[0, 1] != pytest.approx(cost[1, 0], abs=0.01)  # the order matters: the pairs are apart


def test_the_planned_gap_is_the_jitter_quantile_above_the_deterministic_gap():
    # e_a, e_b uniform ±h: the follower leaves gap + (e_b - e_a) after the leader, a triangular
    # variable on [-2h, 2h]; the pair breaches when that is below g*, so at a fraction q of
    # breaching runs gap = g* + 2h - 2h·sqrt(2q).
    h, runs, p = 0.1, 400, 0.1
    sc = Scenario.from_values(PAIR)
    schedule, cost = risk_plan(sc, [90.0, 90.0], parse({"exit_time": {"dist": "uniform", "half_width": h}}),
                               probability=p, margin=1.0, min_interval=0.0, runs=runs, seed=3, resolution=1e-3)
    q = (breaches_allowed(runs, p) + 0.5) / runs
    assert wilson(breaches_allowed(runs, p), runs)[1] <= p < wilson(breaches_allowed(runs, p) + 1, runs)[1]
    expected = _deterministic_gap() + 2 * h - 2 * h * np.sqrt(2 * q)
    assert cost[0, 0] == pytest.approx(expected, abs=0.02)
    assert schedule.exit_times == (0.0, pytest.approx(cost[0, 0]))


def test_too_few_runs_for_the_target_is_refused_with_the_number_needed():
    with pytest.raises(PlanError, match="at least 381"):
        breaches_allowed(100, 0.01)


def test_cli_plans_to_a_probability_and_checks_it(tmp_path):
    d = tmp_path / "d.yaml"
    d.write_text("dispersion:\n  exit_time: {dist: normal, sigma: 0.05}\n")
    r = run_cli("plan", "--masses", "90,90", "--queues", "1", "--altitude", "300", "--dispersion", str(d),
                "--probability", "0.1", "--runs", "200", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    planned = out["planned"]
    assert planned["check_runs"] == 200 and planned["check_seed"] == 1
    lo, hi = planned["pairs"][0]["p_breach_ci95"]
    assert lo <= 0.1  # the independent check does not contradict the target
    assert out["deterministic"]["last_exit_time"] < planned["last_exit_time"]


@pytest.mark.parametrize(("args", "field"), [
    (["--probability", "0.05"], "--probability"),
    (["--probability", "0.01", "--runs", "100"], "--runs"),
    (["--probability", "1.5"], "--probability"),
])
def test_bad_uncertain_plan_inputs_exit_2(tmp_path, args, field):
    d = tmp_path / "d.yaml"
    d.write_text("dispersion:\n  exit_time: {dist: normal, sigma: 0.05}\n")
    extra = [] if args[:2] == ["--probability", "0.05"] else ["--dispersion", str(d)]
    r = run_cli("plan", "--masses", "90,90", *extra, *args)
    assert r.returncode == 2 and field in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_the_plans_check_counts_breaches_against_the_margin_it_was_asked_for(tmp_path):
    # margin 2: the check Monte Carlo must count runs closer than 2 × Eq. 6 (27.7 m), not 1 ×.
    from para_sim_ros.cluster.mc_output import summarize
    from para_sim_ros.cluster.montecarlo import run_study

    sc = Scenario.from_values({**PAIR, "stick.exit_times": [0.0, 0.9]})
    study = run_study(sc, parse({"exit_time": {"dist": "normal", "sigma": 0.05}}), runs=40, seed=3, workers=0)
    one = summarize(study, ids=["j01", "j02"], safety=[13.85])
    two = summarize(study, ids=["j01", "j02"], safety=[27.7], margin=2.0)
    dmin = study.runs.dmin[:, 0]
    assert one["pairs"][0]["p_breach"] == float(np.mean(dmin < 13.85))
    assert two["pairs"][0]["p_breach"] == float(np.mean(dmin < 27.7)) > one["pairs"][0]["p_breach"]
    d = tmp_path / "d.yaml"
    d.write_text("dispersion:\n  exit_time: {dist: normal, sigma: 0.05}\n")
    r = run_cli("plan", "--masses", "90,90", "--queues", "1", "--altitude", "300", "--dispersion", str(d),
                "--probability", "0.1", "--runs", "200", "--margin", "2", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["planned"]["meets_target"] == (out["planned"]["pairs"][0]["p_breach"] <= 0.1)
    assert out["deterministic"]["meets_target"] is False  # the deterministic gaps carry no margin for jitter
