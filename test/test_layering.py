"""Dependency direction: physics, cluster, studies and the recording reader never import rclpy."""

import subprocess
import sys

from conftest import ROOT

MODULES = ["para_sim_ros.physics.engine", "para_sim_ros.physics.run", "para_sim_ros.cluster.pairs",
           "para_sim_ros.cluster.planner", "para_sim_ros.studies.reproduce", "para_sim_ros.recording.reader",
           "para_sim_ros.recording.writer", "para_sim_ros.analysis.report", "para_sim_ros.cli"]


def test_offline_modules_import_no_ros():
    code = "import importlib, sys\n" + "".join(f"importlib.import_module({m!r})\n" for m in MODULES) + (
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in {'rclpy', 'rosgraph_msgs'})\n"
        "assert not bad, bad\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
