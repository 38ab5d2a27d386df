"""Equations of motion of every phase, one vectorised RK4 step, and event location inside a step.

The state of N jumpers is an (8, N) array (rows X..S below) and their phases an (N,) array;
each phase's equations are selected by mask, so one code path serves 1 and 10,000 jumpers.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from para_sim_ros.physics import canopy, deployment, inflation
from para_sim_ros.physics.atmosphere import density
from para_sim_ros.physics.systems import SystemArrays


class Phase(IntEnum):
    """Phase of one system; the integer values are stored in the phase array."""

    ABOARD = 0
    DEPLOYING = 1
    INFLATING = 2
    DESCENDING = 3
    LANDED = 4

    @property
    def label(self) -> str:
        """The lower-case name published on ``/airdrop/<id>/phase``."""
        return self.name.lower()


#: Published phase names, indexed by phase code.
PHASE_LABELS = tuple(p.label for p in Phase)
# Phase codes as plain ints for the loop (enum attribute access costs microseconds).
ABOARD, DEPLOYING, INFLATING, DESCENDING, LANDED = (int(p) for p in Phase)
# Rows of the state array.
X, Y, Z, V, VB, TH, ELL, S = range(8)
N_STATE = 8
#: Root-finding tolerance on an event function (m), and its iteration cap.
EVENT_TOL = 1e-10
EVENT_ITERATIONS = 40



@dataclass(frozen=True)
class Rates:
    """Time derivatives of the state and the forces reported alongside."""

    d: np.ndarray            # (8, n) dX/dt
    snatch_force: np.ndarray  # F_L, N (deploying; 0 otherwise)
    opening_force: np.ndarray  # F_k, N (inflating and descending; 0 otherwise)
    canopy_drag_area: np.ndarray  # (CA)s, m²


def rates(x: np.ndarray, phase: np.ndarray, p: SystemArrays) -> Rates:
    """Right-hand side of the equations of motion for every phase, selected by mask."""
    z, v, th = x[Z], x[V], x[TH]
    rho_half = 0.5 * density(z + p.elevation)
    sin_t, cos_t = np.sin(th), np.cos(th)
    dep = phase == DEPLOYING
    fly = (phase == INFLATING) | (phase == DESCENDING)
    d = np.zeros_like(x)
    zero = np.zeros_like(v)
    f_l = f_k = ca_s = zero
    if dep.any():
        # Deployment, Eq. 1-2.
        vb, ell = x[VB], x[ELL]
        m_se = canopy.deployed_mass(ell, canopy_mass=p.canopy_mass, length=p.length)
        m_front = p.jumper_mass + m_se
        m_back = p.pilot_mass + p.canopy_mass - m_se
        v_rel = v - vb
        f_l = deployment.snatch_force_eq2(
            linear_density=canopy.linear_density(ell, canopy_mass=p.canopy_mass, length=p.length),
            v_rel=v_rel, deployment_force=p.f_ld)
        a_w, a_b = deployment.deployment_accelerations_eq1(
            sin_theta=sin_t, q_w=rho_half * v * v * p.ca_w, q_ys=rho_half * vb * vb * p.ca_ys,
            f_l=f_l, f_ld=p.f_ld, m_front=m_front, m_back=m_back, v_rel=v_rel)
        th_dep = deployment.path_angle_rate(cos_theta=cos_t, momentum_per_mass=(m_front * v + m_back * vb) / p.mass)
        d[V], d[VB], d[TH], d[ELL] = a_w, a_b, th_dep, v_rel
        f_l = np.where(dep, f_l, 0.0)
    if fly.any():
        # Inflation and descent, Eq. 3-5.
        rho = 2.0 * rho_half
        if np.any(phase == INFLATING):
            s = x[S]
            # Eq. 5: the filling law while inflating (the S_m event ends it), (CA)0 after.
            full = phase == DESCENDING
            ca_s = np.where(full, p.ca0, canopy.filling_drag_area(s, k1=p.k1, s1=p.s1, beta=p.beta))
            slope = np.where(full, 0.0, canopy.filling_drag_area_slope(s, k1=p.k1, s1=p.s1, beta=p.beta))
            m_f = canopy.added_mass(ca_s, rho, ca0=p.ca0, d0=p.d0, dp_ratio=p.dp_ratio, k_a=p.k_a)
            dmf_ds = canopy.added_mass_slope(ca_s, rho, ca0=p.ca0, d0=p.d0, dp_ratio=p.dp_ratio, k_a=p.k_a) * slope
        else:  # all fully inflated: Eq. 5 is (CA)0 and the added mass no longer grows
            ca_s, dmf_ds = p.ca0, 0.0
            m_f = canopy.added_mass(ca_s, rho, ca0=p.ca0, d0=p.d0, dp_ratio=p.dp_ratio, k_a=p.k_a)
        q = rho_half * v * v
        q_s = q * (ca_s + p.ca_ys)
        a_fl = inflation.inflation_acceleration_eq3(
            sin_theta=sin_t, v=v, mass=p.mass, m_f=m_f, dmf_ds=dmf_ds, q_w=q * p.ca_w, q_s=q_s)
        f_k = inflation.opening_force_eq4(
            sin_theta=sin_t, v=v, dv_dt=a_fl, canopy_mass=p.canopy_mass + p.pilot_mass,
            m_f=m_f, dmf_ds=dmf_ds, q_s=q_s)
        th_fl = deployment.path_angle_rate(cos_theta=cos_t, momentum_per_mass=v)
        if dep.any():
            d[V], d[VB], d[TH] = np.where(fly, a_fl, d[V]), np.where(fly, a_fl, d[VB]), np.where(fly, th_fl, d[TH])
            d[ELL] = np.where(fly, 0.0, d[ELL])
        else:
            d[V] = d[VB] = a_fl
            d[TH] = th_fl
        d[S] = v
        f_k, ca_s = np.where(fly, f_k, 0.0), np.where(fly, ca_s, 0.0)
    air = dep | fly
    if air.all():
        d[X], d[Z] = v * cos_t, v * sin_t
    else:
        d[X] = np.where(air, v * cos_t, np.where(phase == ABOARD, p.speed, 0.0))
        d[Z] = np.where(air, v * sin_t, 0.0)
        d[V:] = np.where(air, d[V:], 0.0)
        d[S] = np.where(fly, d[S], 0.0)
    return Rates(d, f_l, f_k, ca_s)


def rk4(x: np.ndarray, phase: np.ndarray, p: SystemArrays, h: np.ndarray) -> tuple[np.ndarray, Rates]:
    """One classical RK4 step of length h (s, per jumper); also returns the stage-1 rates."""
    r1 = rates(x, phase, p)
    k1 = r1.d
    k2 = rates(x + 0.5 * h * k1, phase, p).d
    k3 = rates(x + 0.5 * h * k2, phase, p).d
    k4 = rates(x + h * k3, phase, p).d
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4), r1


def event_function(x: np.ndarray, phase: np.ndarray, p: SystemArrays) -> np.ndarray:
    """Phase-end function, negative before the event: l - L0 deploying, S - S_m inflating."""
    return np.where(phase == DEPLOYING, x[ELL] - p.length,
                    np.where(phase == INFLATING, x[S] - p.sm, -np.inf))


def landing_function(x: np.ndarray, phase: np.ndarray, p: SystemArrays) -> np.ndarray:
    """Landing function, negative while above the drop zone: -z."""
    return -x[Z]


def locate(x0: np.ndarray, phase: np.ndarray, p: SystemArrays, h: np.ndarray,
            g1: np.ndarray, fn: Callable[[np.ndarray, np.ndarray, SystemArrays], np.ndarray]) -> np.ndarray:
    """Step length in (0, h] where fn(rk4(x0, h*)) = 0, by the Illinois method (vectorised).

    Returns the bracket end whose true |fn| is smaller, so a root approached from one
    side only is still found.
    """
    lo, hi = np.zeros_like(h), h.copy()
    g_lo, g_hi = fn(x0, phase, p), g1.copy()
    true_lo, true_hi = g_lo.copy(), g_hi.copy()
    side = np.zeros(h.shape, dtype=int)
    for _ in range(EVENT_ITERATIONS):
        mid = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
        mid = np.where(np.isfinite(mid) & (mid > lo) & (mid < hi), mid, 0.5 * (lo + hi))
        g_mid = fn(rk4(x0, phase, p, mid)[0], phase, p)
        after = g_mid >= 0.0
        hi, g_hi, true_hi = (np.where(after, mid, hi), np.where(after, g_mid, g_hi),
                             np.where(after, g_mid, true_hi))
        lo, g_lo, true_lo = (np.where(after, lo, mid), np.where(after, g_lo, g_mid),
                             np.where(after, true_lo, g_mid))
        g_lo = np.where(after & (side == 1), 0.5 * g_lo, g_lo)
        g_hi = np.where(~after & (side == -1), 0.5 * g_hi, g_hi)
        side = np.where(after, 1, -1)
        if np.all((np.abs(g_mid) < EVENT_TOL) | (hi - lo < 1e-13)):
            break
    return np.where(np.abs(true_lo) < np.abs(true_hi), lo, hi)
