"""Per-jumper physical constants packed as numpy arrays for the vectorised integrator."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields

import numpy as np

from para_sim_ros.physics.parameters import Parachute


def track_axes(heading_deg: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors (E, N) along a track of `heading_deg` degrees true and to its left, ((2,) or (2, N))."""
    psi = np.radians(heading_deg)
    along = np.array([np.sin(psi), np.cos(psi)])
    along[np.abs(along) < 1e-12] = 0.0  # 90° is exactly east, not 6e-17 north
    return along, np.array([-along[1], along[0]])


def aircraft_position(*, t: float, speed: float, heading_deg: float, release: tuple[float, float],
                      altitude: float) -> np.ndarray:
    """(3,) map-frame position of the aircraft t s after the first exit, m.

    Over the release point at t = 0, flying its track at `speed` at `altitude` (the doors'
    lateral offsets are the jumpers', not the aircraft's).
    """
    along, _ = track_axes(heading_deg)
    return np.array([release[0] + speed * t * along[0], release[1] + speed * t * along[1], altitude])


def x_axis(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """The unit x axis of the rotation quaternion (x, y, z, w): a pose's flight-path direction."""
    return 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z), 2.0 * (x * z - w * y)


@dataclass(frozen=True, kw_only=True)
class System:
    """One parachute system of a stick.

    id: name (``j01``...); mass: airborne mass, kg (jumper, equipment, parachute);
    parachute: its Parachute; jumper_drag_area (CA)w, m²; exit_time t_k, s from the
    first exit; lateral_offset y_k, m (REP 103: +y left of track); speed V, m/s;
    altitude h, m above the drop zone; elevation of the drop zone, m above MSL;
    start_phase ``deploying`` (exit at the aircraft) or ``inflating`` (at line stretch);
    heading: the aircraft's track, degrees true (90 = east = +x of the REP 103 ENU frame);
    release: (east, north) m, the aircraft's ground point at t = 0 (the first exit) from the
    drop-zone target; aircraft: the formation aircraft's id ("" when there is one aircraft).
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
    heading: float = 90.0
    release: tuple[float, float] = (0.0, 0.0)
    aircraft: str = ""  # the aircraft of a formation it jumps from (a1, ...); "" for one aircraft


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
    length: np.ndarray        # deployed length (lines L0 + canopy), m
    lines: np.ndarray         # line length L0, m (Eq. 6; the canopy disc sits there once open)
    time_law: np.ndarray      # 1: Eq. 5 in v_s·(t - t2) (fill time), 0: in the path distance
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
    heading: np.ndarray       # track, rad from north, clockwise
    release_e: np.ndarray     # first exit's ground point, east, m
    release_n: np.ndarray     # first exit's ground point, north, m

    @classmethod
    def from_systems(cls, systems: Sequence[System]) -> SystemArrays:
        """Pack a list of System into arrays (one element per jumper)."""
        def col(f: Callable[[System], float]) -> np.ndarray:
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
            length=np.array([c.deployed_length for c in chute]),
            lines=np.array([c.system_length for c in chute]),
            time_law=np.array([c.inflation_law == "time" for c in chute], dtype=float),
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
            heading=np.radians(col(lambda s: s.heading)),
            release_e=col(lambda s: s.release[0]),
            release_n=col(lambda s: s.release[1]),
        )

    def track(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors (E, N components, each (2, N)) along the track and to its left."""
        return track_axes(np.degrees(self.heading))

    def matrix(self) -> np.ndarray:
        """The (N, N_PARAM) parameter rows the compiled kernel reads (columns: dynamics.P_*)."""
        from para_sim_ros.physics import dynamics as d

        along, left = self.track()
        m = np.zeros((self.mass.size, d.N_PARAM))
        cols = {d.P_MASS: self.mass, d.P_JUMPER_MASS: self.jumper_mass, d.P_CANOPY_MASS: self.canopy_mass,
                d.P_PILOT_MASS: self.pilot_mass, d.P_CA_W: self.ca_w, d.P_CA_YS: self.ca_ys, d.P_CA0: self.ca0,
                d.P_D0: self.d0, d.P_LENGTH: self.length, d.P_F_LD: self.f_ld, d.P_S1: self.s1, d.P_SM: self.sm,
                d.P_K1: self.k1, d.P_BETA: self.beta, d.P_KA: self.k_a, d.P_DP_RATIO: self.dp_ratio,
                d.P_EXIT_TIME: self.exit_time, d.P_X0: self.release_e + self.y0 * left[0],
                d.P_Y0: self.release_n + self.y0 * left[1],
                d.P_Z0: self.altitude, d.P_GX: self.speed * along[0], d.P_GY: self.speed * along[1],
                d.P_UX0: self.speed * along[0], d.P_UY0: self.speed * along[1], d.P_ELEVATION: self.elevation,
                d.P_INFLATE_AT_EXIT: self.inflate_at_exit.astype(float), d.P_TIME_LAW: self.time_law}
        for c, v in cols.items():
            m[:, c] = v
        return m

    def take(self, idx: np.ndarray) -> SystemArrays:
        """The same constants for a subset of jumpers."""
        return SystemArrays(*(getattr(self, f.name)[idx] for f in fields(self)))
