"""The paper's cases (Table 1 validation, Tables 2 and 3) as one batch of systems to fly together."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.systems import System

ALTITUDES = (1000.0, 2000.0, 3000.0, 4000.0)    # m, Tables 2 and 3
SPEEDS = (60.0, 80.0, 100.0, 120.0)             # m/s, Tables 2 and 3
MASSES_T2 = (70.0, 95.0, 110.0, 130.0)          # kg, Table 2
MASSES_T3 = (70.0, 90.0, 120.0, 145.0)          # kg, Table 3
V1_SPEEDS = tuple(float(v) for v in range(40, 121, 10))  # m/s, Fig. 3 sweep (our range)
INTERVAL = 0.4                                   # s, paper §4.2
LONGER_INTERVAL = 0.5                            # s, C5's "longer interval after a heavy system"


@dataclass
class Batch:
    """All systems of every case, flown together; cases keep indices into the one run."""

    systems: list[System] = field(default_factory=list)

    def add(self, system: System) -> int:
        """Add a system with a unique id; return its index."""
        self.systems.append(replace(system, id=f"s{len(self.systems):03d}"))
        return len(self.systems) - 1


def _system(sc: Scenario, *, mass: float, speed: float, altitude: float, exit_time: float = 0.0,
            y: float = 0.0, start_phase: str = "deploying") -> System:
    """A system with the scenario's canopy at the given conditions."""
    return System(id="", mass=mass, parachute=sc.parachute, jumper_drag_area=sc.jumper_drag_area,
                  exit_time=exit_time, lateral_offset=y, speed=speed, altitude=altitude,
                  elevation=sc.elevation, start_phase=start_phase)


@dataclass
class Plan:
    """Indices of every case in the batch."""

    v1: dict[float, int] = field(default_factory=dict)
    v2: int = -1
    alt: dict[float, int] = field(default_factory=dict)
    speed: dict[float, int] = field(default_factory=dict)
    mass: dict[float, int] = field(default_factory=dict)
    pair_alt: dict[float, tuple[int, int]] = field(default_factory=dict)
    pair_speed: dict[float, tuple[int, int]] = field(default_factory=dict)
    pair_mass: dict[tuple[float, float], tuple[int, int]] = field(default_factory=dict)
    pair_long: dict[tuple[float, float], tuple[int, int]] = field(default_factory=dict)


def build_batch(base: Scenario, v1: Scenario, v2: Scenario, *, batch: Batch | None = None) -> tuple[Batch, Plan]:
    """Every case of Table 1, Table 2 and Table 3 as one list of systems (appended to batch if given)."""
    b, p = batch if batch is not None else Batch(), Plan()
    v1_chute = v1.parachute
    for v in V1_SPEEDS:
        s = _system(v1, mass=v1.masses[0], speed=v, altitude=v1.altitude)
        p.v1[v] = b.add(replace(s, parachute=v1_chute))
    p.v2 = b.add(replace(_system(v2, mass=v2.masses[0], speed=v2.speed, altitude=v2.altitude,
                                 start_phase="inflating"), parachute=v2.parachute))
    for h in ALTITUDES:
        p.alt[h] = b.add(_system(base, mass=95.0, speed=100.0, altitude=h))
    for v in SPEEDS:
        p.speed[v] = b.add(_system(base, mass=95.0, speed=v, altitude=1000.0))
    for m in MASSES_T2:
        p.mass[m] = b.add(_system(base, mass=m, speed=100.0, altitude=1000.0))
    half = base.exit_width / 2.0

    def pair(m1: float, m2: float, v: float, h: float, gap: float) -> tuple[int, int]:
        a = b.add(_system(base, mass=m1, speed=v, altitude=h, y=half))
        f = b.add(_system(base, mass=m2, speed=v, altitude=h, exit_time=gap, y=-half))
        return a, f

    for h in ALTITUDES:
        p.pair_alt[h] = pair(90.0, 90.0, 100.0, h, INTERVAL)
    for v in SPEEDS:
        p.pair_speed[v] = pair(90.0, 90.0, v, 1000.0, INTERVAL)
    for m1 in MASSES_T3:
        for m2 in MASSES_T3:
            p.pair_mass[(m1, m2)] = pair(m1, m2, 100.0, 1000.0, INTERVAL)
    for m2 in (70.0, 90.0):
        p.pair_long[(145.0, m2)] = pair(145.0, m2, 100.0, 1000.0, LONGER_INTERVAL)
    return b, p
