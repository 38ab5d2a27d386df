"""Benchmarks of the pair ledger (issue 17), measured in one run; prints a table, writes bench/pairs.json.

- `para-sim jump` of a two-queue stick at 0.4 s (1,000 and 10,000 jumpers): the command's wall
  time as a user runs it (a fresh process: imports and cached kernels included), beside the
  engine alone flying the same stick (Engine.run, no sampling) in the same run;
- the monitor's per-tick evaluation at 1,000 jumpers in the air (its calls, without DDS):
  neighbours.evaluate_tick (Eq. 6 pairs by the compiled sweep, the parts from poses and phases,
  every warning's clearance).

Timings are never tests: `make bench` runs this, the suite does not.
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

from para_sim_ros.cluster.neighbours import evaluate_tick
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.dynamics import Phase
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.parameters import Scenario

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def stick_yaml(n: int, folder: Path, *, interval: float = 0.4) -> Path:
    """A params file of the two-queue stick of n 95 kg systems, `interval` s apart (config/two_queue_stick.yaml
    otherwise)."""
    text = (ROOT / "config" / "two_queue_stick.yaml").read_text()
    masses = ", ".join(["95.0"] * n)
    text = text.replace("masses: [90.0, 120.0, 70.0, 145.0, 90.0, 90.0]", f"masses: [{masses}]")
    if interval != 0.4:
        text = text.replace("interval: 0.4 ", f"interval: {interval!r} ")
        assert f"interval: {interval!r} " in text
    path = folder / f"stick_{n}_{interval:g}.yaml"
    path.write_text(text)
    return path


def jump_wall(config: Path) -> tuple[float, dict]:
    """Wall time (s) of `para-sim jump --json` on config, and its pair count and breach count."""
    exe = Path(sys.executable).parent / "para-sim"
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    t0 = time.perf_counter()
    out = subprocess.run([str(exe), "jump", "--config", str(config), "--json"], capture_output=True, text=True,
                         check=True, env=env, cwd=tempfile.gettempdir())
    wall = time.perf_counter() - t0
    result = json.loads(out.stdout)
    return wall, {"pairs": len(result["pairs"]), "breaches": len(result["breaches"])}


def engine_alone(n: int) -> float:
    """Seconds for Engine.run to fly the same stick to the ground (no samples, no pairs)."""
    sc = Scenario.load(str(ROOT / "config" / "two_queue_stick.yaml"), {"stick.masses": [95.0] * n})
    stick = build_stick(sc)
    Engine(stick[:100], dt=sc.dt, dt_descent=sc.dt_descent).run()  # kernels loaded
    t0 = time.perf_counter()
    Engine(stick, dt=sc.dt, dt_descent=sc.dt_descent).run()
    return time.perf_counter() - t0


def monitor_evaluation(n: int = 1000, ticks: int = 200) -> dict[str, float]:
    """p50/p95 (ms) of the monitor's evaluation of one tick with ~n jumpers in the air.

    1,000 jumpers at 0.1 s from 300 m (the issue's live case), taken at 50 Hz ticks once the
    last has left: neighbours.evaluate_tick, the monitor's own call (Monitor._evaluate), on the
    engine's positions and paths.
    """
    sc = Scenario.load(str(ROOT / "config" / "two_queue_stick.yaml"),
                       {"stick.masses": [95.0] * n, "stick.interval": 0.1, "aircraft.altitude": 300.0})
    stick = build_stick(sc)
    engine = Engine(stick, dt=sc.dt, dt_descent=sc.dt_descent)
    engine.advance_to(stick[-1].exit_time + 1.0)
    chutes = [s.parachute for s in stick]
    stretch = {ev.jumper: (ev.time, ev.speed) for ev in engine.events if ev.phase == Phase.INFLATING}
    times, airborne = [], []
    for _ in range(ticks):
        engine.advance_to(engine.t + 0.02)
        pos, direction, ph = engine.position().T, engine.path_direction().T, engine.phase
        t0 = time.perf_counter()
        air = np.flatnonzero((ph > Phase.ABOARD) & (ph < Phase.LANDED))
        evaluate_tick(position=pos[air], direction=direction[air], parachutes=[chutes[k] for k in air],
                      phase=ph[air], t=engine.t, stretch={q: stretch[k] for q, k in enumerate(air) if k in stretch})
        times.append(time.perf_counter() - t0)
        airborne.append(air.size)
    ms = 1e3 * np.array(times[5:])
    return {"p50_ms": float(np.percentile(ms, 50)), "p95_ms": float(np.percentile(ms, 95)),
            "airborne_mean": float(np.mean(airborne))}


def main() -> None:
    """Measure, print the table, write bench/pairs.json."""
    rows = []

    def row(name: str, value: float, unit: str, target: str = "") -> None:
        rows.append({"measure": name, "value": value, "unit": unit, "target": target})
        print(f"{name:<78} {value:10.3f} {unit:<6} {target}", flush=True)

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        jump_wall(stick_yaml(10, folder))  # kernels compiled and cached for the installed package
        for n, target in ((1000, "<= 2 s"), (10_000, "<= 30 s")):
            wall, info = jump_wall(stick_yaml(n, folder))
            row(f"para-sim jump, {n:,} jumpers at 0.4 s, two queues: wall ({info['breaches']:,} spans)", wall, "s",
                target)
            row(f"  Engine.run alone, the same {n:,} jumpers", engine_alone(n), "s")
        # 0.37 s is no multiple of the 20 ms sample: every exit falls between two samples
        wall, info = jump_wall(stick_yaml(1000, folder, interval=0.37))
        row(f"para-sim jump, 1,000 jumpers at 0.37 s (exits between samples): wall ({info['breaches']:,} spans)", wall,
            "s", "(the 2 s is for 0.4 s)")
    ev = monitor_evaluation()
    row(f"monitor evaluation per tick, ~{ev['airborne_mean']:.0f} jumpers in the air: p50", ev["p50_ms"], "ms")
    row(f"monitor evaluation per tick, ~{ev['airborne_mean']:.0f} jumpers in the air: p95", ev["p95_ms"], "ms",
        "<= 5 ms")
    out = {"machine": {"cores": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
                       "numba_threads": numba.config.NUMBA_NUM_THREADS},
           "versions": {"numpy": np.__version__, "numba": numba.__version__}, "rows": rows}
    (HERE / "pairs.json").write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {HERE / 'pairs.json'}")


if __name__ == "__main__":
    main()
