"""Per-jumper physical constants packed as numpy arrays for the vectorised integrator."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from para_sim_ros.physics.parameters import Parachute


@dataclass(frozen=True, kw_only=True)
class System:
    """One parachute system of a stick.

    id: name (``j01``...); mass: airborne mass, kg (jumper, equipment, parachute);
    parachute: its Parachute; jumper_drag_area (CA)w, m²; exit_time t_k, s from the
    first exit; lateral_offset y_k, m (REP 103: +y left of track); speed V, m/s;
    altitude h, m above the drop zone; elevation of the drop zone, m above MSL;
    start_phase ``deploying`` (exit at the aircraft) or ``inflating`` (at line stretch).
    """

    id: str
    mass: float
    parachute: Parachute
    jumper_drag_area: float
    exit_time: float
    lateral_offset: float
    speed: float
    altitude: float
    elevation: float = 0.0
    start_phase: str = "deploying"


@dataclass(frozen=True)
class SystemArrays:
    """Struct of arrays over N systems: the constants the equations of motion read."""

    mass: np.ndarray          # M, kg: whole system
    jumper_mass: np.ndarray   # m_w, kg: M less canopy, lines, pilot chute and bag
    canopy_mass: np.ndarray   # m_s, kg: canopy and lines
    pilot_mass: np.ndarray    # m_ys, kg: pilot chute and bag
    ca_w: np.ndarray          # (CA)w, m²
    ca_ys: np.ndarray         # (CA)ys, m²
    ca0: np.ndarray           # (CA)0, m²
    d0: np.ndarray            # D0, m
    length: np.ndarray        # L0, m
    f_ld: np.ndarray          # F_LD, N
    s1: np.ndarray            # S1, m
    sm: np.ndarray            # S_m, m
    k1: np.ndarray            # k1, m²/m
    beta: np.ndarray          # beta, m²/m⁴
    k_a: np.ndarray           # added-mass coefficient, -
    dp_ratio: np.ndarray      # Dp/D0, -
    exit_time: np.ndarray     # s
    y0: np.ndarray            # m
    speed: np.ndarray         # m/s
    altitude: np.ndarray      # m above the drop zone
    elevation: np.ndarray     # m above MSL
    inflate_at_exit: np.ndarray  # bool: start at line stretch

    @classmethod
    def from_systems(cls, systems: Sequence[System]) -> SystemArrays:
        """Pack a list of System into arrays (one element per jumper)."""
        def col(f):  # noqa: ANN001, ANN202 - local helper over a list comprehension
            return np.array([f(s) for s in systems], dtype=float)

        chute = [s.parachute for s in systems]
        mass = col(lambda s: s.mass)
        m_s = np.array([c.canopy_mass for c in chute])
        m_ys = np.array([c.pilot_mass for c in chute])
        return cls(
            mass=mass,
            jumper_mass=mass - m_s - m_ys,
            canopy_mass=m_s,
            pilot_mass=m_ys,
            ca_w=col(lambda s: s.jumper_drag_area),
            ca_ys=np.array([c.pilot_drag_area for c in chute]),
            ca0=np.array([c.drag_area for c in chute]),
            d0=np.array([c.nominal_diameter for c in chute]),
            length=np.array([c.system_length for c in chute]),
            f_ld=np.array([c.deployment_force for c in chute]),
            s1=np.array([c.initial_fill_distance for c in chute]),
            sm=np.array([c.fill_distance for c in chute]),
            k1=np.array([c.k1 for c in chute]),
            beta=np.array([c.beta for c in chute]),
            k_a=np.array([c.added_mass_coefficient for c in chute]),
            dp_ratio=np.array([c.projected_diameter_ratio for c in chute]),
            exit_time=col(lambda s: s.exit_time),
            y0=col(lambda s: s.lateral_offset),
            speed=col(lambda s: s.speed),
            altitude=col(lambda s: s.altitude),
            elevation=col(lambda s: s.elevation),
            inflate_at_exit=np.array([s.start_phase == "inflating" for s in systems], dtype=bool),
        )

    def take(self, idx: np.ndarray) -> SystemArrays:
        """The same constants for a subset of jumpers."""
        return SystemArrays(*(getattr(self, f.name)[idx] for f in fields(self)))
