"""The cold start, measured in one run (issue 34); prints a table, writes bench/cold.json.

Every row is a fresh process with its own, empty numba cache (NUMBA_CACHE_DIR in a temporary
folder), so nothing compiled by an earlier row or an earlier run is loaded:

- the first `para-sim jump --json` of a 1,000-jumper two-queue stick after an install: it
  compiles what a jump needs (the engine, the pair ledger, the compiled flight);
- the same command again, the cache now filled by the first: the warm run a user sees next;
- test/warm_kernels.py: every kernel of the package, as `make test` compiles them before the suite.

Per-kernel compile times (numba's compile events, top-level calls) are printed for the
warm-up, the largest first. Timings are never tests: `make bench` runs this, the suite does not.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from bench_pairs import stick_yaml  # noqa: E402  (bench/ is no package)

#: Prints each top-level compile of the package's kernels as "seconds name", from numba's events.
PROFILE = """
import runpy, sys, time
from numba.core import event
rows, stack = [], []
class Timer(event.Listener):
    def on_start(self, ev):
        stack.append(time.perf_counter())
    def on_end(self, ev):
        t0 = stack.pop()
        if not stack:
            f = ev.data["dispatcher"].py_func
            rows.append((time.perf_counter() - t0, f.__module__ + "." + f.__qualname__))
event.register("numba:compile", Timer())
sys.argv = [sys.argv[1]]
runpy.run_path(sys.argv[0], run_name="__main__")
for seconds, name in sorted(rows, reverse=True):
    print(f"{seconds:.2f} {name}")
"""


def timed(cmd: list[str], cache: Path) -> tuple[float, str, str]:
    """Wall time (s), stdout and stderr of cmd in a fresh process whose numba cache is `cache`."""
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "NUMBA_CACHE_DIR": str(cache)}
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, check=True, env=env, cwd=tempfile.gettempdir())
    return time.perf_counter() - t0, out.stdout, out.stderr


def main() -> None:
    """Measure, print the table, write bench/cold.json."""
    rows = []

    def row(name: str, value: float, unit: str, target: str = "") -> None:
        rows.append({"measure": name, "value": value, "unit": unit, "target": target})
        print(f"{name:<78} {value:10.3f} {unit:<6} {target}", flush=True)

    exe = str(Path(sys.executable).parent / "para-sim")
    kernels: list[dict[str, object]] = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        config = stick_yaml(1000, folder)
        jump = [exe, "jump", "--config", str(config), "--json"]
        first, _, said = timed(jump, folder / "jump-cache")
        row("first para-sim jump after an install, 1,000 jumpers (empty kernel cache): wall", first, "s",
            "<= 20 s (goal 10 s)")
        warm, _, _ = timed(jump, folder / "jump-cache")
        row("  the same jump again (its kernels now cached): wall", warm, "s")
        announced = "compiling the simulation kernels" in said
        row("  the first run says it is compiling (1 = yes)", float(announced), "", "1")
        script = folder / "profile.py"
        script.write_text(PROFILE)
        every, out, _ = timed([sys.executable, str(script), str(ROOT / "test" / "warm_kernels.py")],
                              folder / "warm-cache")
        row("every kernel (test/warm_kernels.py, empty kernel cache): wall", every, "s", "<= 30 s")
        for line in out.splitlines():
            seconds, _, name = line.partition(" ")
            try:
                kernels.append({"kernel": name, "seconds": float(seconds)})
            except ValueError:
                continue  # warm_kernels' own line
    for k in kernels[:8]:
        print(f"    {k['seconds']:7.2f} s  {k['kernel']}")
    out_doc = {"machine": {"cores": os.cpu_count(), "platform": platform.platform(),
                           "python": platform.python_version(), "numba_threads": numba.config.NUMBA_NUM_THREADS},
               "versions": {"numpy": np.__version__, "numba": numba.__version__}, "rows": rows,
               "kernels": kernels}
    (HERE / "cold.json").write_text(json.dumps(out_doc, indent=2) + "\n")
    print(f"wrote {HERE / 'cold.json'}")


if __name__ == "__main__":
    main()
