"""package.xml declares what the code imports, by rosdep keys that exist (rosdistro's, or this repo's rosdep.yaml)."""

from __future__ import annotations

import ast
import importlib.metadata
import sys
import xml.etree.ElementTree as ET

import yaml
from conftest import ROOT

#: rosdep keys of ros/rosdistro's rosdep/python.yaml (snapshot of 2026-08-22) for the Python distributions the
#: package imports; those it has no key for are this repo's rosdep.yaml's (pip).
ROSDISTRO_KEYS = {"numpy": "python3-numpy", "PyYAML": "python3-yaml", "scipy": "python3-scipy",
                  "matplotlib": "python3-matplotlib", "numba": "python3-numba", "pymap3d": "python3-pymap3d",
                  "mcap-ros2-support": "mcap-ros2-support"}
OWN_KEYS = {"mcap": "python3-mcap-pip", "distributed": "python3-distributed-pip", "pyarrow": "python3-pyarrow-pip",
            "foxglove-sdk": "python3-foxglove-sdk-pip", "lz4": "python3-lz4-pip",
            "zstandard": "python3-zstandard-pip"}


def _imported_modules() -> set[str]:
    """Top-level modules the package imports (outside the standard library and itself)."""
    names: set[str] = set()
    for path in (ROOT / "para_sim_ros").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names) - {"para_sim_ros"}


def _declared() -> set[str]:
    root = ET.parse(ROOT / "package.xml").getroot()
    return {e.text.strip() for tag in ("depend", "exec_depend") for e in root.iter(tag) if e.text}


def test_package_xml_declares_every_imported_distribution_by_a_rosdep_key():
    declared = _declared()
    distributions = importlib.metadata.packages_distributions()
    wanted = {}
    for module in sorted(_imported_modules()):
        dists = distributions.get(module, [])
        if module == "rclpy" or module.endswith(("_msgs", "_srvs", "_interfaces")):
            wanted[module] = module  # a ROS package is its own key
            continue
        dist = next((d for d in dists if d in ROSDISTRO_KEYS or d in OWN_KEYS), None)
        assert dist is not None, f"import {module} ({dists}): give its distribution a rosdep key"
        wanted[module] = ROSDISTRO_KEYS.get(dist) or OWN_KEYS[dist]
    missing = {m: k for m, k in wanted.items() if k not in declared}
    assert missing == {}, missing
    assert {"sensor_msgs", "tf2_msgs", "python3-numba", "python3-distributed-pip"} <= declared


def test_every_key_package_xml_declares_has_a_definition_or_is_a_ros_package():
    own = yaml.safe_load((ROOT / "rosdep.yaml").read_text())
    assert set(OWN_KEYS.values()) <= set(own)
    for key, rules in own.items():  # each a pip install at requirements.txt's pin, for Debian and Ubuntu
        assert set(rules) >= {"debian", "ubuntu"} and all(r["pip"]["packages"] for r in rules.values()), key
    pins = {line.split("==")[0].split("[")[0].strip(): line.split("==")[1].split()[0]
            for line in (ROOT / "requirements.txt").read_text().splitlines() if "==" in line and not line.startswith("#")}
    for key, rules in own.items():
        for spec in rules["ubuntu"]["pip"]["packages"]:
            name, version = spec.split("==")
            assert pins.get(name.split("[")[0]) == version, (key, spec)
    known = set(ROSDISTRO_KEYS.values()) | set(own)
    unknown = {k for k in _declared() if k.startswith("python3-") or k.endswith("-pip")} - known
    assert unknown == set(), unknown

