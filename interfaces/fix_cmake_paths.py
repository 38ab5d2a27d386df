"""Point the ROS wheels' CMake export files at this venv's Python and numpy headers.

The ros-jazzy-* wheels were built in a manylinux container, and their share/**/*.cmake export
files name its interpreter's include paths (/opt/python/cp311-cp311/...); CMake refuses an
imported target whose include directory does not exist. Rewritten in place to this
interpreter's sysconfig include path and numpy.get_include(); idempotent (run again after
any reinstall of those wheels). Prints how many files it changed.
"""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

import numpy as np

BUILT_PYTHON = "/opt/python/cp311-cp311"
REWRITES = {
    f"{BUILT_PYTHON}/include/python3.11": sysconfig.get_paths()["include"],
    f"{BUILT_PYTHON}/lib/python3.11/site-packages/numpy/_core/include": np.get_include(),
}


def main() -> int:
    """Rewrite every .cmake file under <prefix>/share that names the build container's paths."""
    changed = 0
    for path in (Path(sys.prefix) / "share").rglob("*.cmake"):
        text = path.read_text(encoding="utf-8", errors="surrogateescape")
        if BUILT_PYTHON not in text:
            continue
        new = text
        for old, here in REWRITES.items():
            new = new.replace(old, here)
        if new != text:
            path.write_text(new, encoding="utf-8", errors="surrogateescape")
            changed += 1
    print(f"fix_cmake_paths: {changed} CMake export file(s) pointed at {sys.prefix}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
