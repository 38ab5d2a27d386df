"""Canopy geometry laws: Eq. 5 drag area, added mass, and the deploying system's mass.

Plain arithmetic (numpy or compiled by ``dynamics``); call with keywords (see ``deployment``).

All functions are vectorised over jumpers: every argument may be a numpy array.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the type only: these equations import no numba
    from para_sim_ros.physics.jit import Real



def filling_drag_area(s: Real, k1: Real, s1: Real, beta: Real) -> Real:
    """The filling branches of Eq. 5, m²: k1·S, plus beta·(S-S1)^4 past S1.

    The integrator uses this smooth law while a canopy inflates (the S_m event ends the
    phase), so no RK4 stage sees the kink at S_m.
    """
    s = np.maximum(s, 0.0)
    out: Real = k1 * s + beta * np.maximum(s - s1, 0.0) ** 4
    return out


def filling_drag_area_slope(s: Real, k1: Real, s1: Real, beta: Real) -> Real:
    """d(CA)s/dS, m²/m, of the filling branches of Eq. 5."""
    out: Real = k1 + 4.0 * beta * np.maximum(s - s1, 0.0) ** 3
    return out


def drag_area_eq5(s: np.ndarray, k1: np.ndarray, s1: np.ndarray, sm: np.ndarray,
                  beta: np.ndarray, ca0: np.ndarray) -> np.ndarray:
    """(CA)s(S), m², of Eq. 5: k1·S up to S1, + beta·(S-S1)^4 up to S_m, then (CA)0.

    S (m) is the path distance since line stretch; beta comes from continuity at S_m
    (Parachute.beta), so the law is continuous at S1 and S_m.
    """
    return np.where(s >= sm, ca0, filling_drag_area(s, k1=k1, s1=s1, beta=beta))


def added_mass(ca: Real, rho: Real, ca0: Real, d0: Real,
               dp_ratio: Real, k_a: Real) -> Real:
    """Added (apparent) mass m_f, kg, of the canopy at drag area ca (m²) in air of density rho.

    m_f = k_a·rho·(2/3)·pi·R³, the hemisphere of the current projected radius
    R = (Dp/D0)·(D0/2)·sqrt(ca/(CA)0) (RocketPy's form with H = R; REFERENCES.md).
    """
    r = 0.5 * dp_ratio * d0 * np.sqrt(np.maximum(ca, 0.0) / ca0)
    out: Real = k_a * rho * (2.0 / 3.0) * np.pi * r**3
    return out


def added_mass_slope(ca: Real, rho: Real, ca0: Real, d0: Real,
                     dp_ratio: Real, k_a: Real) -> Real:
    """dm_f/d(CA), kg/m², the derivative of ``added_mass`` (m_f ∝ ca^1.5)."""
    r0 = 0.5 * dp_ratio * d0
    out: Real = 1.5 * k_a * rho * (2.0 / 3.0) * np.pi * r0**3 * np.sqrt(np.maximum(ca, 0.0)) / (ca0 * np.sqrt(ca0))
    return out


def deployed_mass(ell: Real, canopy_mass: Real, length: Real) -> Real:
    """m_s,e, kg: canopy and line mass already out of the bag at deployed length ell (m).

    The linear density m' grows linearly along the system to its maximum at the
    canopy (the paper: "at its maximum at the nominal diameter"), m'(l) = 2·m_s·l/L0²,
    so the deployed mass is m_s·(l/L0)² and all of m_s is out at line stretch.
    """
    out: Real = canopy_mass * (ell / length) ** 2
    return out


def linear_density(ell: Real, canopy_mass: Real, length: Real) -> Real:
    """m'(l), kg/m: the linear density leaving the bag at deployed length ell (m)."""
    out: Real = 2.0 * canopy_mass * ell / length**2
    return out


def trailing_parts(*, opened: Real, paid_out: Real, lines: Real, deployed: Real,
                   projected_radius: Real) -> tuple[Real, Real, Real]:
    """(segment, disc distance, disc radius), m: a system's parts behind its jumper along the path.

    opened: sqrt((CA)s/(CA)0), NaN before line stretch; paid_out: the deployed length so far
    (deploying). Before line stretch the segment is what has paid out; after it the lines L0
    end in the canopy disc of projected radius opened·Dp/2, the canopy's unopened part
    trailing beyond it (lines + canopy·(1 − opened)). Used by the engine, the monitor and the
    planner for the clearance (cluster.clearance).
    """
    return parts_behind(opened, paid_out, lines, deployed, projected_radius)


def parts_behind(opened: Real, paid_out: Real, lines: Real, deployed: Real,
                 projected_radius: Real) -> tuple[Real, Real, Real]:
    """trailing_parts with positional arguments, in arithmetic that numpy and numba both run (scalars too)."""
    k = np.fmax(opened, 0.0)  # NaN (before line stretch) -> 0
    f = 1.0 * np.isfinite(opened)
    segment = f * (lines + (deployed - lines) * (1.0 - k)) + (1.0 - f) * paid_out
    return segment, f * lines, projected_radius * k


def opened_by_time_law(elapsed: Real, v_s: Real, k1: Real, s1: Real, beta: Real,
                       ca0: Real) -> Real:
    """sqrt((CA)s/(CA)0) of a canopy `elapsed` s after line stretch at v_s m/s under the time law.

    Eq. 5 at S = v_s·elapsed (inflation_law "time"); what a monitor or a playback recovers from
    the line-stretch event alone.
    """
    ca = filling_drag_area(v_s * np.maximum(elapsed, 0.0), k1=k1, s1=s1, beta=beta)
    out: Real = np.sqrt(np.clip(ca / ca0, 0.0, 1.0))
    return out
