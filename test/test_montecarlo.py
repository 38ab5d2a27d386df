"""Monte Carlo: the deterministic run with zero dispersion, a computable P(breach), independence of
workers and batch size on Dask, Wilson intervals, ellipses, early stop and clear errors."""

from __future__ import annotations

import json
import socket
import sys

import numpy as np
import pytest
from conftest import run_cli, write_params

from para_sim_ros.cluster.dispersion import Dispersion, parse
from para_sim_ros.cluster.mc_output import ellipse
from para_sim_ros.cluster.montecarlo import (
    CHECK_EVERY,
    fly_batch,
    run_study,
    widest_halfwidth,
    wilson,
)
from para_sim_ros.cluster.pairs import fly_stick
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.parameters import Scenario

WINDY = {"stick.masses": [90.0, 120.0, 70.0, 145.0], "aircraft.altitude": 600.0, "wind.profile": "power",
         "wind.speed": 6.0, "wind.direction": 250.0}
SPREAD = {"exit_time": {"dist": "normal", "sigma": 0.05}, "mass": {"sigma": 4.0},
          "fill_constant": {"dist": "uniform", "half_width": 0.3}, "drag_area": {"sigma": 0.03},
          "wind": {"speed": {"sigma": 1.0}, "direction": {"dist": "uniform", "half_width": 15.0}},
          "turbulence": "light"}


def _same(a, b) -> bool:
    """Two batches hold identical numbers, run for run (NaN equal to NaN)."""
    names = ("crit", "crit_time", "dmin", "clearance", "breach", "any_breach", "closest", "landing_x", "landing_y",
             "landing_time", "exit_time", "mass", "failed")
    return all(np.array_equal(getattr(a, n), getattr(b, n), equal_nan=getattr(a, n).dtype.kind == "f") for n in names)


def test_zero_dispersion_gives_the_deterministic_run_in_every_run():
    sc = Scenario.from_values(WINDY)
    run, tracker = fly_stick(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent, wind=sc.wind)
    reps = tracker.reports()
    b = fly_batch(sc, Dispersion(), seed=5, start=0, stop=3)
    for r in range(3):
        assert b.crit[r] == pytest.approx([p.critical_distance for p in reps], abs=1e-9)
        assert b.dmin[r] == pytest.approx([p.min_distance for p in reps], abs=1e-9)
        assert b.clearance[r] == pytest.approx([p.clearance for p in reps], abs=1e-9)
        assert b.landing_x[r] == pytest.approx(run.summary.landing_x, abs=1e-9)
        assert b.landing_y[r] == pytest.approx(run.summary.landing_y, abs=1e-9)
        assert list(b.breach[r]) == [p.min_distance < p.safety_distance for p in reps]
        assert bool(b.any_breach[r]) == bool(tracker.breaches())
    assert not b.failed.any()


def _gap_threshold(scenario: dict) -> float:
    """The exit gap g* (s) below which the two-jumper stick comes within Eq. 6 (bisection on `jump`)."""
    def breach(g: float) -> bool:
        sc = Scenario.from_values({**scenario, "stick.exit_times": [0.0, g]})
        _, tr = fly_stick(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent)
        rep = tr.reports()[0]
        return rep.min_distance < rep.safety_distance

    lo, hi = 0.5, 0.9
    assert breach(lo) and not breach(hi)
    for _ in range(14):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if breach(mid) else (lo, mid)
    return 0.5 * (lo + hi)


def test_p_breach_of_a_uniform_exit_jitter_is_the_computable_fraction():
    # Two equal systems, one queue, calm air: the breach depends only on the exit gap
    # g = 0.7 s + e2 - e1 with e1, e2 uniform on ±0.1 s, so g is triangular on [0.5, 0.9] s
    # and P(breach) = P(g < g*) = (g* - 0.5)² / (2 · 0.2²) for g* below the mode 0.7 s.
    stick = {"stick.masses": [90.0, 90.0], "stick.queues": 1, "aircraft.altitude": 300.0}
    g_star = _gap_threshold(stick)
    p = (g_star - 0.5) ** 2 / 0.08 if g_star <= 0.7 else 1.0 - (0.9 - g_star) ** 2 / 0.08
    sc = Scenario.from_values({**stick, "stick.interval": 0.7})
    study = run_study(sc, parse({"exit_time": {"dist": "uniform", "half_width": 0.1}}), runs=1500, seed=2026,
                      batch=200, workers=0)
    k = int(study.runs.breach[:, 0].sum())
    lo, hi = wilson(k, 1500)
    assert 0.05 < p < 0.95  # the case is not trivial
    assert lo <= p <= hi, (k, p, g_star)


def test_results_do_not_depend_on_workers_or_batch_size():
    sc = Scenario.from_values(WINDY)
    d = parse(SPREAD)
    here = run_study(sc, d, runs=64, seed=3, batch=64, workers=0).runs
    one = run_study(sc, d, runs=64, seed=3, batch=1, workers=1).runs
    four = run_study(sc, d, runs=64, seed=3, batch=64, workers=4).runs
    assert _same(here, one) and _same(here, four)
    assert here.failed.sum() == 0
    assert 0.0 < here.breach.mean() < 1.0 or here.any_breach.any()  # the draws do move the results
    assert np.std(here.landing_x[:, 0]) > 1.0


def test_dask_workers_never_import_rclpy():
    from para_sim_ros.cluster.dask_batches import dask_client

    client = dask_client(workers=1, scheduler=None)
    try:
        sc = Scenario.from_values(WINDY)
        b = client.submit(fly_batch, sc, parse(SPREAD), seed=1, start=0, stop=2).result()
        assert b.size == 2
        assert set(client.run(lambda: "rclpy" in sys.modules).values()) == {False}
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()


def test_streams_are_per_quantity():
    sc = Scenario.from_values(WINDY)
    a = fly_batch(sc, parse({"exit_time": {"sigma": 0.05}}), seed=9, start=4, stop=5)
    b = fly_batch(sc, parse({"exit_time": {"sigma": 0.05}, "mass": {"sigma": 4.0}}), seed=9, start=4, stop=5)
    assert np.array_equal(a.exit_time, b.exit_time)  # switching mass dispersion on left the exits alone
    assert not np.array_equal(a.mass, b.mass)


def test_each_stream_is_the_seed_sequences_own_child_and_only_streams_are_keys():
    """dispersion.Streams makes stream k when first asked: child k of SeedSequence([seed, index]), as spawn() gave."""
    from para_sim_ros.cluster.dispersion import STREAMS, streams

    for seed, index in ((0, 0), (9, 4), (2026, 99_999)):
        spawned = np.random.SeedSequence([seed, index]).spawn(len(STREAMS))
        rng = streams(seed, index)
        for name in reversed(STREAMS):  # the order asked in changes nothing
            want = np.random.default_rng(spawned[STREAMS.index(name)]).standard_normal(4)
            assert np.array_equal(rng[name].standard_normal(4), want)
        assert list(rng) == list(STREAMS) and "mass" in rng and "nope" not in rng and rng.get("nope") is None


def test_a_drawn_system_is_what_dataclasses_replace_would_build():
    """The draw copies frozen systems field by field (dispersion._replaced): equal to replace()'s, and refusing a field that is not one."""
    from dataclasses import fields, replace

    from para_sim_ros.cluster.dispersion import _replaced

    s = build_stick(Scenario.from_values(WINDY))[1]
    for obj, change in ((s, {"mass": 101.5, "exit_time": 0.75, "release": (3.0, -1.0)}),
                        (s.parachute, {"fill_constant": 7.5, "drag_area": 81.0})):
        got, want = _replaced(obj, **change), replace(obj, **change)
        assert got == want and type(got) is type(want)
        assert sorted(vars(got)) == sorted(f.name for f in fields(want))  # plain fields only: nothing else copied
    with pytest.raises(TypeError, match="no field 'nope'"):
        _replaced(s, nope=1)


def test_a_negative_jitter_of_the_first_exit_keeps_every_door_where_it_was():
    sc = Scenario.from_values({**WINDY, "wind.profile": "constant"})
    d = parse({"exit_time": {"sigma": 0.2}})
    from para_sim_ros.cluster.dispersion import draw

    i = next(i for i in range(50) if draw(sc, d, seed=2, index=i).time_shift > 0.0)
    dr = draw(sc, d, seed=2, index=i)
    times = [s.exit_time - dr.time_shift for s in dr.systems]  # exits on the nominal clock, the first < 0
    t0 = min(times)
    # The reference's first exit is at its own release point: the nominal one moved back by t0 of flight.
    ground = sc.speed * np.array([1.0, 0.0]) + np.array([sc.wind[1][0], sc.wind[2][0]])
    ref = Scenario.from_values({**WINDY, "wind.profile": "constant", "stick.exit_times": [t - t0 for t in times],
                                "aircraft.release": list(ground * t0)})
    run, _ = fly_stick(build_stick(ref), dt=ref.dt, dt_descent=ref.dt_descent, wind=ref.wind)
    b = fly_batch(sc, d, seed=2, start=i, stop=i + 1)
    assert b.landing_x[0] == pytest.approx(run.summary.landing_x, abs=1e-6)
    assert b.landing_y[0] == pytest.approx(run.summary.landing_y, abs=1e-6)


def test_wilson_interval_matches_published_values():
    # Newcombe (1998), Stat. Med. 17:857, Table I: 0/10 -> 0.0000-0.2775, 15/148 -> 0.0624-0.1605.
    assert wilson(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson(15, 148) == pytest.approx((0.0624, 0.1605), abs=1e-4)
    assert wilson(10, 10)[1] == 1.0


def test_ellipse_axes_and_coverage():
    e = ellipse(np.diag([4.0, 1.0]), 0.95)
    assert e["semi_major"] == pytest.approx(2.0 * np.sqrt(5.991465), rel=1e-6)
    assert e["semi_minor"] == pytest.approx(np.sqrt(5.991465), rel=1e-6)
    assert e["orientation_deg"] == pytest.approx(0.0, abs=1e-9)
    rng = np.random.default_rng(0)
    cov = np.array([[9.0, 4.0], [4.0, 4.0]])
    xy = rng.multivariate_normal([0.0, 0.0], cov, 20000)
    m2 = np.einsum("ij,jk,ik->i", xy, np.linalg.inv(cov), xy)
    el = ellipse(cov, 0.5)
    assert np.mean(m2 <= (el["semi_major"] ** 2 / np.linalg.eigvalsh(cov)[1])) == pytest.approx(0.5, abs=0.01)


def test_early_stop_is_on_a_fixed_grid_of_runs_and_a_prefix_of_the_full_study():
    sc = Scenario.from_values({"stick.masses": [90.0, 90.0, 90.0], "stick.interval": 2.0, "aircraft.altitude": 300.0})
    d = parse({"exit_time": {"sigma": 0.05}})
    early = run_study(sc, d, runs=5000, seed=4, batch=128, workers=0, until_halfwidth=0.01)
    assert early.stopped_early and early.runs.size % CHECK_EVERY == 0 and early.runs.size < 5000
    assert widest_halfwidth(early.runs) <= 0.01
    full = run_study(sc, d, runs=early.runs.size, seed=4, batch=77, workers=0)
    assert _same(early.runs, full.runs)


def _mc_config(tmp_path, **extra):
    import yaml

    path = write_params(tmp_path / "mc.yaml", **{"stick.masses": [90.0, 120.0, 70.0], "aircraft.altitude": 300.0})
    doc = yaml.safe_load(path.read_text())
    doc["dispersion"] = {"exit_time": {"sigma": 0.05}, **extra}
    path.write_text(yaml.safe_dump(doc))
    return path


def test_cli_writes_json_table_and_figures(tmp_path):
    import pyarrow.parquet as pq

    cfg = _mc_config(tmp_path)
    out = tmp_path / "out"
    r = run_cli("montecarlo", "--config", str(cfg), "--runs", "40", "--seed", "1", "--workers", "0", "--out",
                str(out), "--dz-length", "800", "--dz-width", "400", "--json")
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout)
    assert result == json.loads((out / "montecarlo.json").read_text())
    assert result["runs"] == 40 and len(result["pairs"]) == 2 and len(result["landing"]) == 3
    rows = pq.read_table(out / "runs.parquet").to_pydict()
    assert rows["run"] == list(range(40))
    k = sum(rows["breach_j01_j02"])
    assert result["pairs"][0]["p_breach"] == pytest.approx(k / 40)
    assert list(result["pairs"][0]["p_breach_ci95"]) == pytest.approx(list(wilson(k, 40)))
    for f in ("critical_distance.png", "p_breach.png", "footprint.png"):
        assert (out / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for key in ("p_critical_below_eq6", "p_deployed_below_eq6", "p_breach", "p_contact"):
        p = result["pairs"][0]
        assert 0.0 <= p[key] <= 1.0 and p[f"{key}_ci95"][0] <= p[key] <= p[f"{key}_ci95"][1], key
    r = run_cli("montecarlo", "--config", str(cfg), "--runs", "5", "--workers", "0", "--out", str(tmp_path / "csv"),
                "--table", "csv")
    assert r.returncode == 0, r.stderr
    assert len((tmp_path / "csv" / "runs.csv").read_text().splitlines()) == 6


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize(("args", "field"), [
    (["--runs", "0"], "--runs"),
    (["--runs", "5", "--batch", "0"], "--batch"),
    (["--runs", "5", "--until-halfwidth", "0.7"], "--until-halfwidth"),
    (["--runs", "5", "--scheduler", "localhost"], "--scheduler"),
    (["--runs", "5", "--seed", "-1"], "--seed"),
])
def test_bad_study_inputs_exit_2_naming_the_flag(tmp_path, args, field):
    r = run_cli("montecarlo", "--config", str(_mc_config(tmp_path)), "--workers", "0", "--out", str(tmp_path / "o"),
                *args)
    assert r.returncode == 2 and field in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(("extra", "field"), [
    ({"mass": {"dist": "normal", "sigma": 1000.0}}, "dispersion.mass.sigma"),
    ({"mass": {"dist": "gauss", "sigma": 1.0}}, "dispersion.mass.dist"),
    ({"masses": {"sigma": 1.0}}, "dispersion.masses"),
    ({"turbulence": "storm"}, "dispersion.turbulence"),
    ({"wind_ensemble": [{"speed": -3.0}]}, "wind.speed"),
])
def test_bad_dispersion_exits_2_naming_the_field(tmp_path, extra, field):
    r = run_cli("montecarlo", "--config", str(_mc_config(tmp_path, **extra)), "--runs", "5", "--workers", "0",
                "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and field in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_the_shipped_config_is_a_params_file_the_nodes_take(ros_context, config_dir):
    from rclpy.node import Node

    from para_sim_ros.cluster.dispersion import load
    from para_sim_ros.ros.params import load_scenario, unknown_overrides

    path = config_dir / "montecarlo_stick.yaml"
    node = Node("simulator", cli_args=["--ros-args", "--params-file", str(path)])
    try:
        assert unknown_overrides(node) == []  # the dispersion block is left to the Monte Carlo
        scenario, _ = load_scenario(node)
        assert scenario == Scenario.load(path)
    finally:
        node.destroy_node()
    d = load(path)
    assert d.spreads["exit_time"].size == 0.05 and d.turbulence == "light"


def test_a_wind_ensemble_gives_each_run_one_member():
    from para_sim_ros.cluster.dispersion import draw
    from para_sim_ros.physics.wind import at

    sc = Scenario.from_values({"stick.masses": [90.0, 90.0], "aircraft.altitude": 300.0})
    d = parse({"wind_ensemble": [{"profile": "constant", "speed": 4.0, "direction": 270.0},
                                 {"profile": "constant", "speed": 8.0, "direction": 0.0}]})
    winds = {tuple(np.round(at(draw(sc, d, seed=5, index=i).wind, 100.0), 9)) for i in range(40)}
    assert winds == {(4.0, 0.0), (0.0, -8.0)}  # from the west: east-going; from the north: south-going


def test_a_study_with_more_than_a_few_failed_runs_is_not_valid():
    # Issue 22 item 9: failed runs are left out of every probability, so beyond MAX_FAILED_FRACTION
    # the study says it is not valid (the command exits 3) instead of printing them as results.
    from dataclasses import replace

    from para_sim_ros.cluster.mc_output import MAX_FAILED_FRACTION, summarize

    sc = Scenario.from_values(WINDY)
    study = run_study(sc, parse(SPREAD), runs=200, seed=5, batch=200, workers=0)
    ids = [s.id for s in build_stick(sc)]
    safety = [13.85] * (len(ids) - 1)
    assert summarize(study, ids=ids, safety=safety)["valid"]
    for k, valid in ((int(MAX_FAILED_FRACTION * 200), True), (int(MAX_FAILED_FRACTION * 200) + 1, False)):
        failed = np.zeros(200, dtype=bool)
        failed[:k] = True
        result = summarize(replace(study, runs=replace(study.runs, failed=failed)), ids=ids, safety=safety)
        assert result["failed_runs"] == k and result["valid"] is valid


def test_a_wind_law_beyond_any_wind_is_refused_before_a_run():
    # Issue 22 item 9: a power law from 1e-9 m gave 10^5 m/s and a landing 2e11 m away.
    import warnings

    from para_sim_ros.errors import ConfigError

    with pytest.raises(ConfigError, match=r"^wind.profile: the power law gives .* m/s at .* above the 100 m/s"):
        Scenario.from_values({"wind.profile": "power", "wind.speed": 5.0, "wind.exponent": 1.0,
                              "wind.reference_height": 1e-9})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy warning on the way to the refusal
        with pytest.raises(ConfigError, match=r"^wind.reference_height: must be at least"):
            Scenario.from_values({"wind.profile": "log", "wind.speed": 5.0, "wind.roughness": 1.0,
                                  "wind.reference_height": 1.000001})
    Scenario.from_values({"wind.profile": "power", "wind.speed": 9.0, "wind.exponent": 0.3})  # a strong shear: fine


@pytest.mark.parametrize("given", ["--dz-length", "--dz-width"])
def test_one_drop_zone_side_alone_is_refused_not_ignored(tmp_path, given):
    # Issue 22 item 12: --dz-length without --dz-width was silently ignored.
    r = run_cli("montecarlo", "--config", str(_mc_config(tmp_path)), "--runs", "5", "--workers", "0",
                "--out", str(tmp_path / "o"), given, "500")
    assert r.returncode == 2 and "together" in r.stderr and r.stderr.count("\n") == 1, r.stderr


def test_the_output_directory_is_made_only_for_a_study_and_keeps_only_its_files(tmp_path):
    # Issue 22 item 12: refused input left an empty --out; a second study in csv left the first's
    # runs.parquet; a montecarlo.json that is a directory lost the files moved before it.
    cfg = str(_mc_config(tmp_path))
    r = run_cli("montecarlo", "--config", cfg, "--runs", "0", "--workers", "0", "--out", str(tmp_path / "refused"))
    assert r.returncode == 2 and not (tmp_path / "refused").exists(), r.stderr
    out = tmp_path / "o"
    r = run_cli("montecarlo", "--config", cfg, "--runs", "5", "--workers", "0", "--out", str(out))
    assert r.returncode == 0 and (out / "runs.parquet").is_file(), r.stderr
    r = run_cli("montecarlo", "--config", cfg, "--runs", "5", "--workers", "0", "--out", str(out), "--table", "csv")
    assert r.returncode == 0 and (out / "runs.csv").is_file() and not (out / "runs.parquet").exists(), r.stderr
    (out / "montecarlo.json").unlink()
    (out / "montecarlo.json").mkdir()
    before = sorted(p.name for p in out.iterdir())
    r = run_cli("montecarlo", "--config", cfg, "--runs", "5", "--workers", "0", "--out", str(out))
    assert r.returncode == 2 and "montecarlo.json exists and is not a file" in r.stderr, r.stderr
    assert sorted(p.name for p in out.iterdir()) == before  # nothing moved, nothing lost


def test_the_largest_stick_with_the_largest_batch_is_cut_to_fit_and_changes_nothing(tmp_path):
    # Issue 22 item 10: 200 jumpers × --batch 4096 raised MemoryError (exit 1). The batch is now
    # cut to what one engine holds; runs are seeded by index, so the numbers are those of any batch.
    import yaml

    from para_sim_ros.cluster.montecarlo import MAX_BATCH_SYSTEMS, MAX_JUMPERS, batch_that_fits

    assert batch_that_fits(4096, MAX_JUMPERS) == MAX_BATCH_SYSTEMS // MAX_JUMPERS == 250
    assert batch_that_fits(256, 10) == 256 and batch_that_fits(7, 10**6) == 1
    cfg = _mc_config(tmp_path)
    doc = yaml.safe_load(cfg.read_text())
    # 13 jumpers × 4,096 runs is over the budget too (53,248 systems): cut to 3,846, and quick to fly
    doc["/**"]["ros__parameters"]["stick.masses"] = [90.0, 120.0, 70.0, 145.0] * 3 + [90.0]
    cfg.write_text(yaml.safe_dump(doc))
    assert batch_that_fits(4096, 13) == 3846
    big = run_cli("montecarlo", "--config", str(cfg), "--runs", "2", "--batch", "4096", "--workers", "0",
                  "--out", str(tmp_path / "a"))
    small = run_cli("montecarlo", "--config", str(cfg), "--runs", "2", "--batch", "1", "--workers", "0",
                    "--out", str(tmp_path / "b"), "--json")
    assert big.returncode == 0 and small.returncode == 0, big.stderr + small.stderr
    assert "batches of 3846 runs: --batch 4096" in big.stdout
    a = json.loads((tmp_path / "a" / "montecarlo.json").read_text())
    b = json.loads(small.stdout)
    assert a["batch"] == 3846 and b["batch"] == 1
    for k in ("seconds", "batch"):
        a.pop(k), b.pop(k)
    assert a == b


def test_the_shipped_study_reports_every_criterions_probability_and_judges_by_the_papers(tmp_path, config_dir):
    import pyarrow.parquet as pq

    out = tmp_path / "mc"
    r = run_cli("montecarlo", "--config", str(config_dir / "montecarlo_stick.yaml"), "--runs", "60", "--seed", "3",
                "--workers", "0", "--out", str(out))
    assert r.returncode == 0, r.stderr
    result = json.loads((out / "montecarlo.json").read_text())
    rows = pq.read_table(out / "runs.parquet").to_pydict()
    first = r.stdout.splitlines()[1]
    assert first.startswith("by critical_distance (the paper's criterion): worst pair"), r.stdout
    v = result["verdict"]
    assert v["criterion"] == "critical_distance"
    crit = {p["leader"] + "-" + p["follower"]: p["p_critical_below_eq6"] for p in result["pairs"]}
    assert v["p_worst"] == max(crit.values()) and "-".join(v["worst_pair"]) in crit
    for p in result["pairs"]:
        tag = f"{p['leader']}_{p['follower']}"
        below = [c < p["safety_distance"] for c in rows[f"crit_{tag}"]]
        assert p["p_critical_below_eq6"] == pytest.approx(sum(below) / 60)
        # the raw criterion: every run of this 0.4 s stick is inside Eq. 6 at the door
        assert p["p_breach"] == 1.0
        # the deployed separation contains the critical instant, the raw one contains both
        assert p["p_critical_below_eq6"] <= p["p_deployed_below_eq6"] <= p["p_breach"]
        assert f"{p['leader']}-{p['follower']}" in r.stdout
    # the table's columns: P(crit<S), its interval, P(dep<S), P(any<S), P(contact)
    header = r.stdout.splitlines()[2].split()
    assert header[:3] == ["pair", "Eq.6", "m"] and "P(crit<S)" in header and "P(contact)" in header
    assert (out / "p_breach.png").read_bytes()[:4] == b"\x89PNG"


def test_the_study_drops_from_the_computed_release_point_when_asked_and_says_where_it_dropped_from(tmp_path):
    # In a 6 m/s wind from the config's release (the target) the footprint lands a drift away; from carp's
    # release point the mean landing is on the target (within the dispersion's scatter of the mean).
    cfg = _mc_config(tmp_path)
    windy = ["--set", "wind.speed=6", "--set", "wind.direction=0"]
    given = run_cli("montecarlo", "--config", str(cfg), *windy, "--runs", "30", "--workers", "0", "--out",
                    str(tmp_path / "given"), "--json")
    carp = run_cli("montecarlo", "--config", str(cfg), *windy, "--runs", "30", "--workers", "0", "--out",
                   str(tmp_path / "carp"), "--release-from", "carp", "--json")
    assert given.returncode == 0 and carp.returncode == 0, given.stderr + carp.stderr
    g, c = json.loads(given.stdout), json.loads(carp.stdout)
    assert g["release"]["from"] == "config" and g["release"]["point"] == [0.0, 0.0]
    assert c["release"]["from"] == "carp" and c["release"]["point"] == pytest.approx(g["release"]["computed"])

    def centre(doc):
        return np.mean([j["mean"] for j in doc["landing"]], axis=0)

    assert np.hypot(*centre(g)) > 100.0  # a drift of 6 m/s × ~60 s aloft
    assert np.hypot(*centre(c)) < 5.0
    table = run_cli("montecarlo", "--config", str(cfg), "--runs", "5", "--workers", "0", "--out",
                    str(tmp_path / "t"))
    assert table.returncode == 0 and "dropped from aircraft.release E 0.0 m, N 0.0 m" in table.stdout
