"""Benchmarks of the engine and its baselines, measured in one run; prints a table, writes results.json.

`make bench` runs this. Figures are medians of repeats on this machine, with the machine's
cores and the library versions recorded beside them; the ratios (engine vs baselines) are
what carries from machine to machine. Never run by the test suite (timings are not tests).
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np
import scipy

from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.reference import reference_jump
from para_sim_ros.physics.systems import SystemArrays

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from numpy_rk4 import run_batch  # noqa: E402 - bench-local baseline

SECTION3 = ROOT / "config" / "paper_section3.yaml"


def median_time(fn: Callable[[], object], *, repeat: int) -> float:
    """Median wall time of fn over `repeat` calls, s (after one warm-up call)."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def scenario(n: int = 1, **values: object) -> Scenario:
    """The Section 3 system (95 kg, 100 m/s, 1,000 m), n of them, with overrides."""
    return Scenario.load(SECTION3, {"stick.masses": [95.0] * n, **values})


def engine_jump(sc: Scenario) -> Engine:
    """Build the stick and fly it to the ground."""
    e = Engine(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent)
    e.run()
    return e


def child(code: str, env: dict[str, str] | None = None) -> dict:
    """Run code in a fresh interpreter; it prints one JSON object."""
    # Run outside the repo, so the child imports the installed package (and its kernel cache).
    code = code.replace('"config/', f'"{ROOT}/config/')
    with tempfile.TemporaryDirectory() as cwd:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                             env={**os.environ, **(env or {})}, cwd=cwd)
    return json.loads(out.stdout.strip().splitlines()[-1])


COLD = """
import json, time
t0 = time.perf_counter()
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics import stepping
t1 = time.perf_counter()
sc = Scenario.load("config/paper_section3.yaml")
e = Engine(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent); e.run()
t2 = time.perf_counter()
sc = Scenario.load("config/paper_section3.yaml", {"stick.masses": [95.0] * 64, "stick.interval": 0.0})
e = Engine(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent); e.run()
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "serial_first_call_s": t2 - t1, "parallel_first_call_s": t3 - t2,
                  "cache_hits": sum(stepping.advance_serial.stats.cache_hits.values())
                  + sum(stepping.advance_parallel.stats.cache_hits.values())}))
"""

MEMORY = """
import json, resource
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.parameters import Scenario
sc = Scenario.load("config/paper_section3.yaml", {"stick.masses": [95.0] * 10000, "stick.interval": 0.0})
e = Engine(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent); e.run()
assert e.done
print(json.dumps({"peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""

JUMP_10K = """
import json, resource, time
from para_sim_ros.cli import jump_result
from para_sim_ros.physics.parameters import Scenario
t0 = time.perf_counter()
result, _ = jump_result(Scenario.load("config/two_queue_stick.yaml", {"stick.masses": [95.0] * 10000}))
print(json.dumps({"wall_s": time.perf_counter() - t0, "pairs": len(result["pairs"]),
                  "breaches": len(result["breaches"]),
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def simulator_cpu(n: int, *, ticks: int = 150) -> dict[str, float]:
    """CPU per tick of the real simulator node (50 Hz, 10× real time, no subscribers), ms.

    The first `ticks` ticks of the drop after a warm-up tick: the exits, deployments and
    inflations of the first jumpers, the busiest part of a drop for the engine.
    """
    import rclpy

    from para_sim_ros.ros.simulator import Simulator

    with tempfile.TemporaryDirectory() as tmp:
        params = Path(tmp) / "p.yaml"
        masses = ", ".join(["95.0"] * n)
        params.write_text(f"/**:\n  ros__parameters:\n    stick: {{masses: [{masses}], interval: 0.4, queues: 2}}\n"
                          "    publish_rate_hz: 50.0\n    real_time_factor: 10.0\n")
        rclpy.init(args=["--ros-args", "--params-file", str(params)])
        try:
            node = Simulator()
            engine_cpu = 0.0
            advance = node.engine.advance_to

            def timed_advance(t: float):  # noqa: ANN202 - wraps Engine.advance_to
                nonlocal engine_cpu
                c0 = time.process_time()
                out = advance(t)
                engine_cpu += time.process_time() - c0
                return out

            node._tick()  # warm-up: the t = 0 tick, then one that loads the compiled kernel
            node._tick()
            node.engine.advance_to = timed_advance
            per = []
            for _ in range(ticks):
                c0 = time.process_time()
                node._tick()
                per.append(time.process_time() - c0)
                if node.engine.done:
                    break
            node.destroy_node()
        finally:
            rclpy.try_shutdown()
    return {"mean_ms": 1e3 * float(np.mean(per)), "max_ms": 1e3 * float(np.max(per)),
            "engine_ms": 1e3 * engine_cpu / len(per), "ticks": len(per)}


def rocketpy_flight() -> tuple[float | None, str]:
    """RocketPy's Flight for the nearest case it models (95 kg point mass, 90 m² canopy), s; or why not.

    Runs in this interpreter if rocketpy imports, else in $ROCKETPY_PYTHON (a venv with rocketpy) if set.
    """
    try:
        from rocketpy_baseline import rocketpy_flight_time

        seconds, info = rocketpy_flight_time()
        return seconds, info["note"]
    except ImportError:
        other = os.environ.get("ROCKETPY_PYTHON")
        if not other:
            return None, ("RocketPy is not installed (optional: pip install rocketpy==1.13.0, or set "
                          "ROCKETPY_PYTHON to a venv's python that has it); not measured")
        out = subprocess.run([other, str(HERE / "rocketpy_baseline.py")], capture_output=True, text=True, check=True)
        info = json.loads(out.stdout.strip().splitlines()[-1])
        return info["seconds"], f"{info['note']} (RocketPy {info['rocketpy_version']}, in {other})"


def main() -> None:
    """Measure everything, print the table, write bench/results.json."""
    rows: list[tuple[str, float, str, str]] = []

    def row(name: str, value: float, unit: str, target: str = "") -> None:
        rows.append((name, value, unit, target))
        print(f"{name:<58} {value:12.3f} {unit:<10} {target}", flush=True)

    print(f"{'measure':<58} {'value':>12} {'unit':<10} target")
    cold_dir = tempfile.mkdtemp(prefix="numba-cold-")
    cold = child(COLD, {"NUMBA_CACHE_DIR": cold_dir})
    warm = child(COLD, {"NUMBA_CACHE_DIR": cold_dir})
    row("first call, cold cache: serial kernel compile + 1 jump", cold["serial_first_call_s"], "s")
    row("first call, cold cache: parallel kernel compile + 64 jumps", cold["parallel_first_call_s"], "s")
    row("first call, warm cache: serial kernel load + 1 jump", warm["serial_first_call_s"], "s")
    row("first call, warm cache: parallel kernel load + 64 jumps", warm["parallel_first_call_s"], "s")

    solo = scenario()
    one = median_time(lambda: engine_jump(solo), repeat=30)
    row("one complete jump (Section 3, Engine.run)", 1e3 * one, "ms", "<= 5 ms")
    rates = {}
    for n in (1, 100, 10_000):
        sc = scenario(n, **{"stick.interval": 0.0})
        t = median_time(lambda sc=sc: engine_jump(sc), repeat=5 if n < 10_000 else 3)
        rates[n] = n / t
        row(f"complete jumps/s, batch of {n:,} (interval 0)", rates[n], "jumps/s",
            ">= 5,000" if n == 10_000 else "")
    stick = scenario(100, **{"stick.interval": 0.4, "stick.queues": 2})
    row("100-jumper stick at 0.4 s to the ground (Engine.run)", median_time(lambda: engine_jump(stick), repeat=5),
        "s", "<= 1 s")

    from para_sim_ros.cli import jump_result

    row("100-jumper stick at 0.4 s: para-sim jump (pairs, breaches)",
        median_time(lambda: jump_result(stick), repeat=3), "s")
    mem = child(MEMORY)
    row("peak memory of the 10,000 batch (whole process)", mem["peak_rss_mb"], "MB", "< 500 MB")
    big = child(JUMP_10K)
    row("para-sim jump, 10,000 jumpers at 0.4 s: wall time", big["wall_s"], "s")
    row("para-sim jump, 10,000 jumpers at 0.4 s: peak memory", big["peak_rss_mb"], "MB")

    # Baselines a user would otherwise pick, in the same run.
    p1 = SystemArrays.from_systems(build_stick(scenario()))
    np1 = median_time(lambda: run_batch(p1), repeat=3)
    row("baseline: plain numpy RK4, 1 jump", 1e3 * np1, "ms")
    p10k = SystemArrays.from_systems(build_stick(scenario(10_000, **{"stick.interval": 0.0})))
    np10k = median_time(lambda: run_batch(p10k), repeat=1)
    row("baseline: plain numpy RK4, jumps/s in a batch of 10,000", 10_000 / np10k, "jumps/s")
    system = build_stick(scenario())[0]
    ivp = median_time(lambda: reference_jump(system), repeat=3)
    row("baseline: scipy solve_ivp DOP853 (rtol 1e-10) with events, 1 jump", 1e3 * ivp, "ms")
    rp, rp_note = rocketpy_flight()
    if rp is None:
        print(f"baseline: RocketPy Flight: {rp_note}")
    else:
        row("baseline: RocketPy Flight, nearest case (1 descent)", 1e3 * rp, "ms")
        row("ratio: RocketPy Flight / engine jump (time)", rp / one, "x")
    row("ratio: engine / numpy batch throughput at 10,000", rates[10_000] / (10_000 / np10k), "x", ">= 5 x")
    row("ratio: solve_ivp jump / engine jump (time)", ivp / one, "x")

    cpu = {}
    for n in (6, 100, 1000):
        cpu[n] = simulator_cpu(n)
        row(f"simulator CPU per tick, {n} jumpers (engine {cpu[n]['engine_ms']:.2f} ms of it)", cpu[n]["mean_ms"],
            "ms", "<= 2 ms" if n == 100 else "")

    with tempfile.TemporaryDirectory() as tmp:
        from para_sim_ros.studies.reproduce import reproduce

        t0 = time.perf_counter()
        reproduce(Path(tmp))
        row("para-sim reproduce (all 74 systems, figures, claims)", time.perf_counter() - t0, "s", "<= 10 s")

    results = {
        "machine": {"cores": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
                    "numba_threads": numba.config.NUMBA_NUM_THREADS},
        "versions": {"numpy": np.__version__, "numba": numba.__version__, "scipy": scipy.__version__},
        "rows": [{"measure": n, "value": v, "unit": u, "target": t} for n, v, u, t in rows],
        "rocketpy": rp_note,
        "simulator_cpu_per_tick": cpu,
        "compile": {"cold": cold, "warm": warm},
    }
    (HERE / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {HERE / 'results.json'}")


if __name__ == "__main__":
    main()
