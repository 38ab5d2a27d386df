"""Where the package's config files are: the source tree, or share/para_sim_ros once installed."""

from __future__ import annotations

import os
import sys
from pathlib import Path


def config_dir() -> Path:
    """The config/ folder: next to the package in a checkout, else the installed share/para_sim_ros/config."""
    candidates = [Path(__file__).resolve().parents[1] / "config",
                  Path(sys.prefix) / "share" / "para_sim_ros" / "config"]
    candidates += [Path(p) / "share" / "para_sim_ros" / "config"
                   for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for path in candidates:
        if (path / "paper_section3.yaml").is_file():
            return path
    raise FileNotFoundError("para_sim_ros config files not found (looked in " + ", ".join(map(str, candidates)) + ")")
