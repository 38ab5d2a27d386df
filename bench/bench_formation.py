"""The nine-ship formation (issue 19) through every command, measured in one run; writes bench/formation.json.

config/formation_nine_ship.yaml (three Vs of three aircraft, 18 jumpers each: 162): the wall
time of each command as a user runs it (a fresh process: imports and cached kernels included)
and what it answered. `live` runs at 10 Hz in real time (the config's rate): its wall time is
the drop's, and the row says whether it was lossless and the monitor agreed with its recording.

Timings are never tests: `make bench-formation` runs this, the suite does not.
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

HERE = Path(__file__).resolve().parent
CONFIG = HERE.parent / "config" / "formation_nine_ship.yaml"


def timed(*args: str) -> tuple[float, subprocess.CompletedProcess[str]]:
    """Wall time (s) of `para-sim ARGS` and its result (DDS on loopback, a domain of its own)."""
    exe = Path(sys.executable).parent / "para-sim"
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": str(150 + os.getpid() % 50)}
    t0 = time.perf_counter()
    out = subprocess.run([str(exe), *args], capture_output=True, text=True, env=env, cwd=tempfile.gettempdir(),
                         check=False)
    return time.perf_counter() - t0, out


def main() -> None:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        wall, r = timed("jump", "--config", str(CONFIG), "--json")
        res = json.loads(r.stdout)
        ap = res["formation"]["aircraft_pairs"]
        rows.append({"case": "jump", "wall_s": wall, "jumpers": len(res["jumpers"]),
                     "cross_pairs": sum(p["pairs"] for p in ap), "breach_spans": len(res["breaches"]),
                     "closest_cross_m": min(p["closest"]["distance"] for p in ap)})
        wall, r = timed("carp", "--config", str(CONFIG), "--set", "wind.speed=5", "--dz-length", "2000", "--json")
        c = json.loads(r.stdout)
        rows.append({"case": "carp (5 m/s wind)", "wall_s": wall, "release": c["release"],
                     "footprint_m": [c["footprint"]["length"], c["footprint"]["width"]]})
        wall, r = timed("montecarlo", "--config", str(CONFIG), "--runs", "1000", "--workers", "2", "--out",
                        f"{tmp}/mc", "--json")
        m = json.loads(r.stdout)
        rows.append({"case": "montecarlo 1,000 drops, 2 workers", "wall_s": wall,
                     "jumper_jumps_per_s": 1000 * 162 / wall,
                     "p_any_breach": m["p_any_breach"],
                     "p_breach_worst_aircraft_pair": max(q["p_breach"] for q in m["aircraft_pairs"])})
        wall, r = timed("plan", "--config", str(CONFIG), "--formation", "lateral", "--max", "60", "--margin", "1.5",
                        "--json")
        rows.append({"case": "plan --formation lateral --max 60 --margin 1.5", "wall_s": wall,
                     "value_m": json.loads(r.stdout)["value"]})
        wall, r = timed("live", "--config", str(CONFIG), "--out", f"{tmp}/live")
        summary = (Path(tmp) / "live" / "summary.md").read_text()
        rows.append({"case": "live 10 Hz real time", "wall_s": wall, "exit": r.returncode,
                     "lossless": "every published message recorded" in r.stdout,
                     "not_evaluated_0": "**not evaluated: 0**" in summary,
                     "monitor_agrees": "agree tick by tick" in summary})
    out = {"machine": f"{platform.machine()}, {os.cpu_count()} cores", "python": platform.python_version(),
           "config": "config/formation_nine_ship.yaml", "rows": rows}
    (HERE / "formation.json").write_text(json.dumps(out, indent=2) + "\n")
    for row in rows:
        print(f"{row['case']:<50} {row['wall_s']:8.1f} s  " + ", ".join(f"{k}={v}" for k, v in row.items()
                                                                     if k not in ("case", "wall_s")))


if __name__ == "__main__":
    main()
