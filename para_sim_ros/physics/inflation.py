"""Inflation and descent stages, paper Eq. 3-4: one body decelerated by the filling canopy.

Plain arithmetic (numpy or compiled by ``dynamics``); call with keywords (see ``deployment``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from para_sim_ros.physics.atmosphere import G0

if TYPE_CHECKING:  # the type only: these equations import no numba
    from para_sim_ros.physics.jit import Real


def inflation_acceleration_eq3(sin_theta: Real, v: Real, mass: Real,
                               m_f: Real, dmf_ds: Real, q_w: Real,
                               q_s: Real) -> Real:
    """dv/dt = v·dv/dS, m/s², from Eq. 3 with Eq. 4 substituted.

    (M + m_f)·dv/dt = -M·g·sinθ - Q_w - Q_s - v·dm_f/dt, with dm_f/dt = v·dm_f/dS.
    M (kg) is the whole system (jumper, canopy, pilot chute and bag), m_f (kg) the
    added mass, Q_w and Q_s (N) the jumper's and the canopy's (with pilot chute) drag.
    """
    out: Real = (-mass * G0 * sin_theta - q_w - q_s - v**2 * dmf_ds) / (mass + m_f)
    return out


def opening_force_eq4(sin_theta: Real, v: Real, dv_dt: Real,
                      canopy_mass: Real, m_f: Real, dmf_ds: Real,
                      q_s: Real) -> Real:
    """Dynamic load F_k, N, of Eq. 4: the riser force between canopy and jumper.

    F_k = (m_s + m_f)·v·dv/dS + Q_s + v·dm_f/dt + m_s·g·sinθ, with v·dv/dS = dv/dt;
    canopy_mass is everything above the risers (canopy, lines, pilot chute, bag).
    """
    out: Real = (canopy_mass + m_f) * dv_dt + q_s + v**2 * dmf_ds + canopy_mass * G0 * sin_theta
    return out
