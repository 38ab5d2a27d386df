"""Compile every kernel the suite uses once, in one process, before the parallel suite starts.

numba caches each compiled function beside its source (the installed package's __pycache__),
but a fresh install starts cold, and four test workers starting together would each compile
the same kernels at once (about a minute of CPU each on a 2-core machine) while rewriting each
other's cache index. `make test` runs this right after installing the package: tiny cases
through every compiled path (the engine serial and parallel, the flight with the ledger, the
sampled ledger and its replay, a Monte Carlo batch, the monitor's tick, the clearance).
"""

from __future__ import annotations

import time

import numpy as np

from para_sim_ros.cluster.dispersion import parse
from para_sim_ros.cluster.montecarlo import fly_batch
from para_sim_ros.cluster.neighbours import evaluate_tick, near_contacts
from para_sim_ros.cluster.pairs import fly_stick, track
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.parameters import Scenario


def main() -> None:
    t0 = time.perf_counter()
    for n in (1, 64):  # the serial and the parallel stepping drivers
        sc = Scenario.from_values({"stick.masses": [95.0] * n, "aircraft.altitude": 50.0})
        Engine(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent).run()
    windy = {"stick.masses": [90.0, 120.0, 70.0, 145.0], "aircraft.altitude": 150.0, "wind.profile": "power",
             "wind.speed": 6.0, "wind.direction": 250.0, "wind.turbulence": "light",
             "stick.nominal_diameters": [11.7, 8.5] * 2}
    sc = Scenario.from_values(windy)
    for trajectory in (False, True):  # the compiled flight, and the sampled ledger with its replay
        run, tracker = fly_stick(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent, wind=sc.wind,
                                 trajectory=trajectory)
        tracker.reports(), tracker.breaches()
        if trajectory:
            track(run).breaches()
    spread = parse({"exit_time": {"sigma": 0.3}, "mass": {"sigma": 3.0}, "turbulence": "light",
                    "wind": {"speed": {"sigma": 1.0}}})
    fly_batch(sc, spread, seed=1, start=0, stop=3)
    stick = build_stick(sc)
    engine = Engine(stick, dt=sc.dt, dt_descent=sc.dt_descent, wind=sc.wind)
    stretch = {}
    for ev in engine.advance_to(6.0):
        if int(ev.phase) == 2:
            stretch[ev.jumper] = (ev.time, ev.speed)
    air = np.flatnonzero((engine.phase > 0) & (engine.phase < 4))
    evaluate_tick(position=engine.position().T[air], direction=engine.path_direction().T[air],
                  parachutes=[stick[k].parachute for k in air], phase=engine.phase[air], t=engine.t,
                  stretch={q: stretch[k] for q, k in enumerate(air) if k in stretch})
    pt = engine.parts()
    near_contacts(position=pt.position[air], direction=pt.direction[air], segment=pt.segment[air],
                  disc_at=pt.disc_at[air], radius=pt.radius[air], limit=1.0)
    print(f"kernels compiled or loaded in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
