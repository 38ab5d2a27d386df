"""The code stays ruff clean (ruff.toml) and inside the type gate (mypy.ini)."""

import subprocess
import sys

from conftest import ROOT


def test_ruff_is_clean():
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "para_sim_ros", "test", "bench"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


#: The packages the type gate holds strictly (mypy.ini), every module of them.
STRICT = ("para_sim_ros/recording", "para_sim_ros/cluster", "para_sim_ros/physics")
TYPED = [*(str(p.relative_to(ROOT)) for d in STRICT for p in sorted((ROOT / d).glob("*.py"))),
         "para_sim_ros/errors.py", "para_sim_ros/fileio.py", "para_sim_ros/studies/calibration.py"]


def test_the_type_gate_holds():
    r = subprocess.run([sys.executable, "-m", "mypy", "--config-file", "mypy.ini", *TYPED],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-1000:]
