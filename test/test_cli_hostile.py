"""Hostile command lines and config files: exit 2, one line, bounded memory and time (issue 12)."""

from __future__ import annotations

import os
import resource
import stat
import subprocess
import sys

import pytest
import yaml
from conftest import ROOT, write_params

from para_sim_ros.physics.parameters import Scenario, load_yaml

LIMIT = 3 << 30  # address space of each CLI run, bytes


def _limited() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (LIMIT, LIMIT))


def run(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "para_sim_ros", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=timeout, env=os.environ.copy(), preexec_fn=_limited)


ALIAS_BOMB = "a: &a [" + ",".join(["x"] * 9) + "]\n" + "".join(
    f"{c}: &{c} [" + ",".join([f"*{p}"] * 9) + "]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True))


def _one_line_exit_2(r: subprocess.CompletedProcess[str], needle: str) -> None:
    assert r.returncode == 2, (r.returncode, r.stderr[-500:])
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr and len(lines[0]) < 700, r.stderr[-800:]
    assert needle in lines[0], lines[0]


def test_config_bombs_and_non_files(tmp_path):
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text("/**:\n  ros__parameters:\n    stick:\n      interval: 0.4\n" + "".join(
        "    " + line + "\n" for line in ALIAS_BOMB.splitlines()))
    _one_line_exit_2(run("jump", "--config", str(bomb)), "alias")
    _one_line_exit_2(run("jump", "--set", "stick.masses=" + ALIAS_BOMB.replace("\n", " ").split(": ", 1)[1]), "")
    _one_line_exit_2(run("jump", "--config", "/dev/zero"), "not a regular file")
    big = tmp_path / "big.yaml"
    big.write_text("# " + "x" * (2 << 20))
    _one_line_exit_2(run("jump", "--config", str(big)), "larger than")
    latin = tmp_path / "latin.yaml"
    latin.write_bytes("/**:\n  ros__parameters:\n    # caf\xe9\n".encode("latin-1"))
    _one_line_exit_2(run("jump", "--config", str(latin)), "UTF-8")
    deep = tmp_path / "deep.yaml"
    deep.write_text("/**:\n  ros__parameters:\n    x: " + "[" * 5000 + "]" * 5000 + "\n")
    _one_line_exit_2(run("jump", "--config", str(deep)), "nested deeper")
    node = tmp_path / "intnode.yaml"
    node.write_text("1:\n  ros__parameters:\n    stick:\n      interval: 0.4\n")
    _one_line_exit_2(run("jump", "--config", str(node)), "not a string")


def test_a_stick_beyond_the_stated_limit_is_refused_before_any_work(tmp_path):
    cfg = write_params(tmp_path / "many.yaml", **{"stick.masses": [90.0] * 20_000})
    _one_line_exit_2(run("jump", "--config", str(cfg)), "at most 10000")
    cfg = write_params(tmp_path / "more.yaml", **{"stick.masses": [90.0] * 100_000})  # past the file-size cap too
    _one_line_exit_2(run("jump", "--config", str(cfg)), "larger than")


def test_alias_bomb_in_set_is_refused_fast(tmp_path):
    r = run("jump", "--set", "stick.masses=[&a 90, *a]")
    _one_line_exit_2(r, "alias")


@pytest.mark.parametrize(("args", "needle"), [
    (["jump", "--set", "aircraft.speed=" + "9" * 400], "aircraft.speed"),
    (["jump", "--set", "aircraft.speed=" + "9" * 5000], "aircraft.speed"),
    (["jump", "--plot-seconds", "nan"], "--plot-seconds"),
    (["jump", "--plot-seconds", "-5"], "--plot-seconds"),
    (["plan", "--masses", "90,120", "--min-interval", "1e6"], "--min-interval"),
    (["plan", "--masses", ",".join(["90"] * 15)], "at most 14"),
    # each in range, together not flyable (issue 33 item 14): bad input, not a failure
    (["jump", "--set", "parachute.nominal_diameter=60", "--set", "parachute.drag_area=2000", "--set",
      "stick.masses=[6.8, 6.8]"], "cannot be flown"),
])
def test_bad_flags_exit_2_naming_them(args, needle):
    _one_line_exit_2(run(*args, timeout=30), needle)


def test_plot_to_a_directory_is_refused_before_the_run(tmp_path):
    r = run("jump", "--plot", str(tmp_path))
    _one_line_exit_2(r, "directory")


def test_outputs_follow_the_umask(tmp_path):
    out = tmp_path / "f.png"
    r = run("jump", "--plot", str(out))
    assert r.returncode == 0, r.stderr
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~_umask()


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def test_the_cli_reads_numbers_as_the_nodes_do(tmp_path):
    # rcl reads `1e-3` as a double; YAML 1.1 (PyYAML's default) as a string.
    cfg = tmp_path / "c.yaml"
    cfg.write_text("/**:\n  ros__parameters:\n    physics:\n      dt: 1e-3\n      dt_descent: 5e-1\n")
    assert load_yaml(cfg) == {"physics.dt": 0.001, "physics.dt_descent": 0.5}
    assert Scenario.load(cfg).dt == 0.001
    r = run("jump", "--config", str(cfg), "--set", "aircraft.altitude=3e2", "--json")
    assert r.returncode == 0, r.stderr


def test_a_config_the_nodes_refuse_is_refused_before_live_starts_anything(tmp_path):
    cfg = tmp_path / "alias.yaml"
    cfg.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"stick": {"interval": 0.4}}}}) + "x: &a 1\ny: *a\n")
    r = run("live", "--config", str(cfg), "--out", str(tmp_path / "out"))
    _one_line_exit_2(r, "alias")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("args", "needle"), [
    (["jump", "--plot", "/proc/para_sim_x.png"], "--plot"),
    (["montecarlo", "--config", str(ROOT / "config" / "montecarlo_stick.yaml"), "--runs", "50", "--workers", "0",
      "--out", "/proc/para_sim_x"], "--out"),
    (["reproduce", "--out", "/proc/para_sim_x"], "--out"),
    (["jump", "--config", "/proc/self/environ"], "--config"),
])
def test_an_output_where_nothing_can_be_created_is_refused_before_the_work(args, needle):
    # root may "access" /proc, but no file can be made there: tried, not inferred (issue 33 item 14)
    r = run(*args, timeout=120)
    _one_line_exit_2(r, needle)
    assert "Traceback" not in r.stderr


def test_a_foreign_file_given_as_config_is_never_quoted(tmp_path):
    secret = tmp_path / "shadow"
    secret.write_text("root:$6$saltsalt$hashhashhash:19000:0:99999:7:::\nbin:*:19000:0:99999:7:::\n")
    r = run("jump", "--config", str(secret), timeout=30)
    _one_line_exit_2(r, "--config")
    assert "root" not in r.stderr.replace(str(secret), "") and "hash" not in r.stderr
