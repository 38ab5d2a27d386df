"""`colcon build` of the repo gives the ROS install layout, and the built executable runs."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

from conftest import ROOT

SKIP = shutil.ignore_patterns(".venv", ".git", "build", "install", "log", "__pycache__", "*.egg-info",
                              ".pytest_cache", ".ruff_cache", "demo_out", "reproduce_out")


def test_colcon_build_installs_executables_and_the_ament_marker(tmp_path):
    src = tmp_path / "ws" / "src" / "para_sim_ros"
    shutil.copytree(ROOT, src, ignore=SKIP)
    ws = tmp_path / "ws"
    colcon = Path(sys.executable).parent / "colcon"
    # --packages-select: colcon's package-selection extension is installed (requirements.txt)
    r = subprocess.run([str(colcon), "build", "--base-paths", "src", "--packages-select", "para_sim_ros"], cwd=ws,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    prefix = ws / "install" / "para_sim_ros"
    for exe in ("simulator", "monitor"):
        path = prefix / "lib" / "para_sim_ros" / exe
        assert path.is_file() and os.access(path, os.X_OK), path
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / "para_sim_ros").is_file()
    assert (prefix / "share" / "para_sim_ros" / "package.xml").is_file()
    assert (prefix / "share" / "para_sim_ros" / "config" / "paper_section3.yaml").is_file()
    assert (prefix / "share" / "para_sim_ros" / "config" / "foxglove_layout.json").is_file()  # `live` prints it
    # Run the built executable once, importing the built package (as `ros2 run` would after sourcing).
    site = next((prefix / "lib").glob("python3*/site-packages"))
    env = {**os.environ, "PYTHONPATH": str(site), "AMENT_PREFIX_PATH": str(prefix)}
    probe = subprocess.run([sys.executable, "-c", "import para_sim_ros.ros.simulator as m; print(m.__file__)"],
                           env=env, capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert str(site) in probe.stdout, probe.stdout + probe.stderr
    run = subprocess.run([str(prefix / "lib" / "para_sim_ros" / "simulator"), "--ros-args", "-p",
                          "stick.masses:=[-1.0]"], env=env, capture_output=True, text=True, timeout=60,
                         cwd=tmp_path)
    assert run.returncode == 2 and "stick.masses[0]" in run.stderr, run.stderr
