"""The code stays ruff clean (ruff.toml) and inside the type gate (mypy.ini)."""

import configparser
import subprocess
import sys

from conftest import ROOT


def test_ruff_is_clean():
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "para_sim_ros", "test", "bench"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


#: The packages the type gate holds strictly (mypy.ini), every module of them; the rest of the
#: package is checked in mypy's default mode.
STRICT = ("para_sim_ros.recording.*", "para_sim_ros.cluster.*", "para_sim_ros.physics.*", "para_sim_ros.errors",
          "para_sim_ros.fileio", "para_sim_ros.studies.calibration")
#: What --strict turns on that a module's section can set (mypy 2.4: `mypy --help`, --strict).
STRICT_FLAGS = {"disallow_any_generics", "disallow_subclassing_any", "disallow_untyped_calls", "disallow_untyped_defs",
                "disallow_incomplete_defs", "check_untyped_defs", "disallow_untyped_decorators", "warn_unused_ignores",
                "warn_return_any", "strict_equality", "extra_checks"}


def _sections() -> configparser.ConfigParser:
    config = configparser.ConfigParser()
    config.read(ROOT / "mypy.ini")
    return config


def test_the_strict_section_names_the_strict_packages_and_sets_each_flag():
    # `strict = True` in a module's section turns strict on for every module checked (mypy
    # 2.4.1), so the flags are spelled out: the strict packages get all of them, nothing else any.
    config = _sections()
    strict = [name for name in config.sections() if STRICT_FLAGS <= set(config[name])]
    assert len(strict) == 1 and set(strict[0].removeprefix("mypy-").split(",")) == set(STRICT), strict
    assert all(config[strict[0]][flag] == "True" for flag in STRICT_FLAGS)
    assert config[strict[0]]["implicit_reexport"] == "False"
    assert not any("strict" in config[name] for name in config.sections())


def test_the_type_gate_holds():
    r = subprocess.run([sys.executable, "-m", "mypy", "--config-file", "mypy.ini", "para_sim_ros"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and "Success" in r.stdout, r.stdout[-3000:] + r.stderr[-1000:]
