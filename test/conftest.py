"""Test session setup: DDS on loopback only, a domain id of this session's own."""

from __future__ import annotations

import os
import sys
from pathlib import Path

# Before anything can import rclpy: Fast DDS must not multicast onto the network, and
# concurrent test sessions on this machine must not see each other.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = str(100 + os.getpid() % 100)
os.environ.setdefault("MPLBACKEND", "Agg")

import pytest  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config"


@pytest.fixture(scope="session")
def config_dir() -> Path:
    """The repo's config/ folder."""
    return CONFIG


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:  # noqa: F821
    """Run `python -m para_sim_ros ...` as a user would; capture its output."""
    import subprocess

    return subprocess.run([sys.executable, "-m", "para_sim_ros", *args], capture_output=True, text=True,
                          cwd=cwd or ROOT, timeout=600, env=os.environ.copy())
