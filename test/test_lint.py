"""The code stays ruff clean (ruff.toml) and inside the type gate (mypy.ini)."""

import subprocess
import sys

from conftest import ROOT


def test_ruff_is_clean():
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "para_sim_ros", "test", "bench"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


#: What the type gate holds strictly so far (mypy.ini); the rest of the package is next.
TYPED = ["para_sim_ros/recording", "para_sim_ros/errors.py", "para_sim_ros/fileio.py", "para_sim_ros/physics/profiles.py",
         "para_sim_ros/studies/calibration.py", "para_sim_ros/physics/formation.py", "para_sim_ros/physics/systems.py",
         "para_sim_ros/cluster/schedule.py", "para_sim_ros/cluster/crossings.py",
         "para_sim_ros/cluster/formation_plan.py", "para_sim_ros/cluster/jump.py", "para_sim_ros/cluster/neighbours.py",
         "para_sim_ros/cluster/pairs.py", "para_sim_ros/cluster/carp.py", "para_sim_ros/cluster/dispersion.py",
         *(f"para_sim_ros/physics/{m}.py" for m in ("atmosphere", "config_text", "kernel_cache", "parameters",
                                                     "registry", "run", "turbulence", "wind"))]


def test_the_type_gate_holds():
    r = subprocess.run([sys.executable, "-m", "mypy", "--config-file", "mypy.ini", *TYPED],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-1000:]
