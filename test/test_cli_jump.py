"""`para-sim jump` as a user runs it: table, JSON fields, figure, and bad input."""

import json

import pytest
from conftest import run_cli

JUMPER_KEYS = {"id", "mass", "exit_time", "line_stretch_time", "line_stretch_speed", "full_inflation_time",
               "full_inflation_speed", "peak_snatch_force", "peak_opening_force", "landing_time",
               "landing_speed", "landing_x", "landing_y"}
PAIR_KEYS = {"leader", "follower", "critical_time", "critical_distance", "safety_distance", "safe",
             "min_distance", "min_distance_time", "clearance", "clearance_time", "critical_clearance",  # DESIGN §8
             "deployed_min_distance", "deployed_min_time", "fails"}  # the criteria (cluster/criteria.py)


def test_jump_json_has_the_design_fields(config_dir):
    r = run_cli("jump", "--config", str(config_dir / "paper_section3.yaml"), "--json",
                "--set", "stick.masses=[90, 90]", "--set", "stick.queues=2", "--set", "aircraft.altitude=400")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert [set(j) for j in out["jumpers"]] == [JUMPER_KEYS] * 2
    assert [set(p) for p in out["pairs"]] == [PAIR_KEYS]
    assert list(out)[:2] == ["verdict", "criteria"] and out["verdict"] == out["criteria"]["critical_distance"]
    assert set(out["pairs"][0]["fails"]) == set(out["criteria"])
    j1, j2 = out["jumpers"]
    assert j2["exit_time"] == pytest.approx(0.4)
    assert j1["landing_y"] == pytest.approx(1.25) and j2["landing_y"] == pytest.approx(-1.25)
    assert out["pairs"][0]["safety_distance"] == pytest.approx(13.85)
    assert j1["peak_opening_force"] > j1["peak_snatch_force"] > 0
    assert out["breaches"] and {b["leader"] for b in out["breaches"]} == {"j01"}
    assert all(b["min_distance"] < b["threshold"] and b["start"] < b["end"] for b in out["breaches"])
    # a record a line (cli.common.json_text): each jumper's line parses alone to that jumper
    lines = [ln.strip().rstrip(",") for ln in r.stdout.splitlines() if ln.strip().startswith('{"id": ')]
    assert [json.loads(ln) for ln in lines] == out["jumpers"]


def test_jump_table_and_plot(tmp_path, config_dir):
    png = tmp_path / "fig.png"
    r = run_cli("jump", "--config", str(config_dir / "paper_section3.yaml"), "--set", "aircraft.altitude=300",
                "--plot", str(png))
    assert r.returncode == 0, r.stderr
    assert "j01" in r.stdout and "F_k kN" in r.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*"))  # no temporary left behind


@pytest.mark.parametrize(("sets", "field"), [
    (["stick.masses=[90, -5]"], "stick.masses[1]"),
    (["stick.masses=[0]"], "stick.masses[0]"),
    (["parachute.drag_area=0"], "parachute.drag_area"),
    (["parachute.nominal_diameter=-1"], "parachute.nominal_diameter"),
    (["parachute.system_length=0"], "parachute.system_length"),
    (["aircraft.speed=-100"], "aircraft.speed"),
    (["stick.interval=-0.4"], "stick.interval"),
    ([".nan"], "--set"),
    (["aircraft.speed=.nan"], "aircraft.speed"),
    (["aircraft.altitude=.inf"], "aircraft.altitude"),
    (["aircraft.altitude=20000"], "aircraft.altitude"),
    (["aircraft.sped=100"], "aircraft.sped"),
    (["aircraft.speed=[1, 2"], "aircraft.speed"),
])
def test_bad_input_exits_2_with_one_line_and_no_file(tmp_path, sets, field):
    png = tmp_path / "fig.png"
    args = ["jump", "--plot", str(png)]
    for s in sets:
        args += ["--set", s]
    r = run_cli(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], r.stderr
    assert "Traceback" not in r.stderr
    assert not png.exists() and r.stdout == ""


def test_malformed_yaml_and_missing_config(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters: {aircraft: {speed: 1\n")
    for path in (bad, tmp_path / "missing.yaml"):
        r = run_cli("jump", "--config", str(path))
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert "--config" in r.stderr


def test_unknown_option_is_one_line_exit_2():
    r = run_cli("jump", "--bogus")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_zero_interval_is_accepted():
    r = run_cli("jump", "--set", "stick.interval=0", "--set", "stick.masses=[90, 90]",
                "--set", "aircraft.altitude=200", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["jumpers"][1]["exit_time"] == 0.0


def test_a_config_that_leaves_out_a_block_a_run_needs_says_which_defaults_it_flew(tmp_path):
    # Only aircraft.speed given: the default stick and canopy are flown, and said once; a config with
    # every block says nothing.
    only = tmp_path / "only_speed.yaml"
    only.write_text("/**:\n  ros__parameters:\n    aircraft:\n      speed: 80.0\n")
    r = run_cli("jump", "--config", str(only), "--json")
    assert r.returncode == 0, r.stderr
    said = [line for line in r.stderr.splitlines() if "not given" in line]
    assert len(said) == 1 and "stick.* (2 systems of [90, 90] kg" in said[0] and "parachute.*" in said[0], r.stderr
    assert "aircraft.*" not in said[0]
    full = run_cli("jump", "--config", "config/two_queue_stick.yaml", "--json")
    assert full.returncode == 0 and "not given" not in full.stderr, full.stderr
