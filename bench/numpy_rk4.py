"""Baseline: the plain numpy RK4 a user would write for the same equations (bench only).

All jumpers share one step (fine while anyone deploys, medium while anyone inflates or
settles, coarse otherwise), phases switch at the end of the step in which their event
function crosses zero (no root location), arrays are masked per phase. It calls the
same plain equation functions the compiled kernel compiles (physics/canopy, deployment,
inflation, atmosphere), run here as numpy over arrays.
"""

from __future__ import annotations

import numpy as np

from para_sim_ros.physics import canopy, deployment, inflation
from para_sim_ros.physics.atmosphere import G0, density
from para_sim_ros.physics.systems import SystemArrays

X, Z, V, VB, TH, ELL, S = range(7)
DEP, INF, DES, LAND = 1, 2, 3, 4


def _rates(x: np.ndarray, ph: np.ndarray, p: SystemArrays) -> np.ndarray:
    z, v, vb, th, ell, sd = x[Z], x[V], x[VB], x[TH], x[ELL], x[S]
    rho = density(z + p.elevation)
    sin_t, cos_t = np.sin(th), np.cos(th)
    d = np.zeros_like(x)
    dep = ph == DEP
    m_se = canopy.deployed_mass(ell, canopy_mass=p.canopy_mass, length=p.length)
    front, back = p.jumper_mass + m_se, p.pilot_mass + p.canopy_mass - m_se
    f_l = deployment.snatch_force_eq2(linear_density=canopy.linear_density(ell, canopy_mass=p.canopy_mass,
                                                                           length=p.length),
                                      v_rel=v - vb, deployment_force=p.f_ld)
    a_w, a_b = deployment.deployment_accelerations_eq1(
        sin_theta=sin_t, q_w=0.5 * rho * v * v * p.ca_w, q_ys=0.5 * rho * vb * vb * p.ca_ys, f_l=f_l,
        f_ld=p.f_ld, m_front=front, m_back=back, v_rel=v - vb)
    full = ph >= DES
    ca = np.where(full, p.ca0, canopy.filling_drag_area(sd, k1=p.k1, s1=p.s1, beta=p.beta))
    slope = np.where(full, 0.0, canopy.filling_drag_area_slope(sd, k1=p.k1, s1=p.s1, beta=p.beta))
    m_f = canopy.added_mass(ca, rho, ca0=p.ca0, d0=p.d0, dp_ratio=p.dp_ratio, k_a=p.k_a)
    dmf = canopy.added_mass_slope(ca, rho, ca0=p.ca0, d0=p.d0, dp_ratio=p.dp_ratio, k_a=p.k_a) * slope
    q = 0.5 * rho * v * v
    a_f = inflation.inflation_acceleration_eq3(sin_theta=sin_t, v=v, mass=p.mass, m_f=m_f, dmf_ds=dmf,
                                               q_w=q * p.ca_w, q_s=q * (ca + p.ca_ys))
    vcm = np.where(dep, (front * v + back * vb) / p.mass, v)
    d[X], d[Z] = v * cos_t, v * sin_t
    d[V] = np.where(dep, a_w, a_f)
    d[VB] = np.where(dep, a_b, a_f)
    d[TH] = -G0 * cos_t / vcm
    d[ELL] = np.where(dep, v - vb, 0.0)
    d[S] = np.where(dep, 0.0, v)
    return np.where(ph == LAND, 0.0, d)


def run_batch(p: SystemArrays, *, dt: float = 0.001, dt_descent: float = 0.1, medium: int = 5,
              settle: float = 2.0) -> np.ndarray:
    """Fly every system (all exit at t = 0) to the ground; returns the landing times, s."""
    n = p.mass.size
    x = np.zeros((7, n))
    x[Z], x[V], x[VB] = p.altitude, p.speed, p.speed
    ph = np.full(n, DEP)
    t, t_fi = 0.0, np.full(n, np.inf)
    landing = np.full(n, np.nan)
    coarse = round(dt_descent / dt)
    while np.any(ph != LAND):
        busy = np.any(ph <= INF) or np.any((ph == DES) & (t < t_fi + settle))
        h = dt if np.any(ph == DEP) else (medium * dt if busy else coarse * dt)
        k1 = _rates(x, ph, p)
        k2 = _rates(x + 0.5 * h * k1, ph, p)
        k3 = _rates(x + 0.5 * h * k2, ph, p)
        k4 = _rates(x + h * k3, ph, p)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
        stretch = (ph == DEP) & (x[ELL] >= p.length)
        if stretch.any():
            v = deployment.merge_at_line_stretch(m_front=p.jumper_mass + p.canopy_mass, v_w=x[V], m_back=p.pilot_mass,
                                                 v_ys=x[VB])
            x[V] = np.where(stretch, v, x[V])
            x[VB] = np.where(stretch, v, x[VB])
            ph = np.where(stretch, INF, ph)
        opened = (ph == INF) & (x[S] >= p.sm)
        t_fi = np.where(opened, t, t_fi)
        ph = np.where(opened, DES, ph)
        down = (ph != LAND) & (x[Z] <= 0.0)
        landing = np.where(down, t, landing)
        ph = np.where(down, LAND, ph)
    return landing
