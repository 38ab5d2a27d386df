"""Monte Carlo benchmarks, measured in one run: engine alone, in-process batches, 100,000 drops on Dask.

`make bench` runs this after bench_engine.py; it writes bench/montecarlo.json with the machine
and versions beside the figures. The stick is ten systems of the paper's Table 3 masses at
0.4 s, one queue, 1,000 m, in a power-law wind, with exit-time, mass, fill-constant and wind
dispersion and light Dryden turbulence. Never run by the test suite (timings are not tests).
"""

from __future__ import annotations

import json
import os
import platform
import resource
import sys
import time
from pathlib import Path

import dask
import distributed
import numba
import numpy as np

from para_sim_ros.cluster.dispersion import draw, parse
from para_sim_ros.cluster.montecarlo import fly_batch, run_study
from para_sim_ros.physics import wind as air
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.parameters import Scenario

HERE = Path(__file__).resolve().parent
STICK = {"stick.masses": [90.0, 120.0, 70.0, 145.0, 90.0, 90.0, 120.0, 70.0, 145.0, 90.0], "stick.queues": 1,
         "stick.interval": 0.4, "aircraft.altitude": 1000.0, "wind.profile": "power", "wind.speed": 5.0,
         "wind.direction": 250.0}
SPREAD = {"exit_time": {"sigma": 0.05}, "mass": {"sigma": 3.0}, "fill_constant": {"sigma": 0.3},
          "wind": {"speed": {"sigma": 1.0}, "direction": {"dist": "uniform", "half_width": 15.0}},
          "turbulence": "light"}
#: A stick whose pairs are neither always nor never closer than Eq. 6: ten 90 kg systems, one
#: queue, 0.65 s apart at 300 m with 0.1 s exit jitter (the exit gap straddles the breaching gap
#: of test_montecarlo's computable case, 0.5-0.9 s).
EDGE = {"stick.masses": [90.0] * 10, "stick.queues": 1, "stick.interval": 0.65, "aircraft.altitude": 300.0}
EDGE_SPREAD = {"exit_time": {"sigma": 0.1}}
DROPS = int(os.environ.get("MC_DROPS", "100000"))
SCALING_DROPS = int(os.environ.get("MC_SCALING_DROPS", "4096"))


def engine_only(sc: Scenario, d: object, runs: int) -> float:
    """Seconds to fly `runs` drawn sticks to the ground in one Engine, no pair analysis."""
    from para_sim_ros.cluster.dispersion import heights

    draws = [draw(sc, d, seed=1, index=i) for i in range(runs)]
    wind = air.stack([x.wind for x in draws], heights(sc, d))
    n = len(draws[0].systems)
    t0 = time.perf_counter()
    e = Engine([s for x in draws for s in x.systems], dt=sc.dt, dt_descent=sc.dt_descent, wind=wind,
               wind_index=np.repeat(np.arange(runs), n), strict=False)
    e.run()
    return time.perf_counter() - t0


def main() -> None:
    """Measure, print a table, write bench/montecarlo.json."""
    sc = Scenario.from_values(STICK)
    d = parse(SPREAD)
    n = len(sc.masses)
    fly_batch(sc, d, seed=0, start=0, stop=2)  # kernels loaded
    rows = []

    def row(measure: str, value: float, unit: str) -> None:
        rows.append({"measure": measure, "value": value, "unit": unit})
        print(f"{measure:<72} {value:12.2f} {unit}", flush=True)

    runs = 1024
    s = engine_only(sc, d, runs)
    row(f"engine alone: {runs} drawn sticks of {n} in one Engine.run (no pairs)", runs * n / s, "jumper-jumps/s")
    for batch in (64, 256, 1024):
        t0 = time.perf_counter()
        for start in range(0, runs, batch):
            fly_batch(sc, d, seed=1, start=start, stop=start + batch)
        s = time.perf_counter() - t0
        row(f"Monte Carlo in this process, batch {batch}: {runs} drops", runs / s, "drops/s")
        row(f"Monte Carlo in this process, batch {batch}: jumper-jumps", runs * n / s, "jumper-jumps/s")
    workers = os.cpu_count() or 1
    walls = {}
    for k in sorted({1, workers}):
        t0 = time.perf_counter()
        run_study(sc, d, runs=SCALING_DROPS, seed=7, batch=256, workers=k)
        walls[k] = time.perf_counter() - t0
        row(f"{SCALING_DROPS} drops on a {k}-worker LocalCluster: throughput", SCALING_DROPS * n / walls[k],
            "jumper-jumps/s")
    row(f"speed-up of {workers} workers over 1", walls[1] / walls[workers], "x")
    edge, edge_d = Scenario.from_values(EDGE), parse(EDGE_SPREAD)
    t0 = time.perf_counter()
    es = run_study(edge, edge_d, runs=SCALING_DROPS, seed=11, batch=256, workers=workers)
    s = time.perf_counter() - t0
    ok = ~es.runs.failed
    row(f"edge stick (P(breach) inside (0, 1)): {SCALING_DROPS} drops on Dask: throughput",
        SCALING_DROPS * len(edge.masses) / s, "jumper-jumps/s")
    p_pair = es.runs.breach[ok].mean(axis=0)
    row("edge stick: P(breach), smallest adjacent pair", float(p_pair.min()), "")
    row("edge stick: P(breach), largest adjacent pair", float(p_pair.max()), "")
    row("edge stick: P(any breach)", float(es.runs.any_breach[ok].mean()), "")
    t0 = time.perf_counter()
    study = run_study(sc, d, runs=DROPS, seed=2026, batch=256, workers=workers)
    s = time.perf_counter() - t0
    row(f"{DROPS} drops of a {n}-jumper stick on a {workers}-worker LocalCluster: wall time", s, "s")
    row(f"{DROPS} drops on Dask: throughput", DROPS * n / s, "jumper-jumps/s")
    row(f"{DROPS} drops on Dask: failed runs", float(study.runs.failed.sum()), "runs")
    row(f"{DROPS} drops on Dask: P(any breach)", float(study.runs.any_breach[~study.runs.failed].mean()), "")
    row("peak memory of the driver process", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, "MB")
    out = {"machine": {"cores": os.cpu_count(), "platform": platform.platform(), "python": sys.version.split()[0],
                       "numba_threads": numba.config.NUMBA_NUM_THREADS},
           "versions": {"numpy": np.__version__, "numba": numba.__version__, "dask": dask.__version__,
                        "distributed": distributed.__version__},
           "stick": STICK, "dispersion": SPREAD, "edge_stick": EDGE, "edge_dispersion": EDGE_SPREAD, "rows": rows}
    (HERE / "montecarlo.json").write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {HERE / 'montecarlo.json'}")


if __name__ == "__main__":
    main()
