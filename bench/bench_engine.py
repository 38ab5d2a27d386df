"""Benchmark: engine cost per jumper-step for 1 to 10,000 jumpers, as ratios in one run.

Prints wall time per step and per jumper-step; the ratio column is each size's
per-jumper-step cost relative to one jumper (vectorisation makes it fall with N).
"""

from __future__ import annotations

import time

from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.parameters import Scenario


def per_step(n: int, steps: int = 300) -> float:
    """Seconds per fine RK4 step with n jumpers deploying and inflating."""
    sc = Scenario.from_values({"stick.masses": [90.0] * n, "stick.interval": 0.0})
    e = Engine(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent)
    e.step()
    t0 = time.perf_counter()
    for _ in range(steps):
        e.step()
    return (time.perf_counter() - t0) / steps


def main() -> None:
    """Print the table."""
    base = None
    print(f"{'jumpers':>8} {'ms/step':>9} {'us/jumper-step':>15} {'ratio':>7}")
    for n in (1, 10, 100, 1000, 10_000):
        s = per_step(n, steps=300 if n < 1000 else 60)
        per = s / n
        base = base or per
        print(f"{n:8d} {1e3 * s:9.3f} {1e6 * per:15.3f} {per / base:7.4f}")


if __name__ == "__main__":
    main()
