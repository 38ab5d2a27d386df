"""An independent high-order reference of one jump: the same equations, scipy DOP853, its own code.

Written apart from the engine on purpose (path coordinates v, θ instead of the kernel's
air-relative vector, its own transcription of Eq. 1-5, scipy's event location), so the
tests and ``bench/`` can check the compiled kernel against it: calm air, one system. It shares
only the ISA density (itself tested against ambiance to 2.4e-7).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from para_sim_ros.physics.atmosphere import G0, density
from para_sim_ros.physics.systems import System

#: Relative and absolute tolerances of the reference integration.
RTOL, ATOL = 1e-10, 1e-10


@dataclass(frozen=True)
class ReferenceJump:
    """Results of the reference: times s from exit, speeds m/s, forces N, lengths m."""

    line_stretch_time: float
    line_stretch_speed: float
    full_inflation_time: float
    full_inflation_speed: float
    peak_snatch_force: float
    peak_opening_force: float
    landing_time: float
    landing_x: float
    landing_speed: float


class _Model:
    """Eq. 1-5 for one system in path coordinates."""

    def __init__(self, s: System) -> None:
        c = s.parachute
        self.M, self.ms, self.mys = s.mass, c.canopy_mass, c.pilot_mass
        self.mw = s.mass - c.canopy_mass - c.pilot_mass
        self.caw, self.cays, self.ca0 = s.jumper_drag_area, c.pilot_drag_area, c.drag_area
        self.L0, self.fld, self.elev = c.deployed_length, c.deployment_force, s.elevation
        self.time_law = c.inflation_law == "time"
        self.v2 = s.speed  # the line-stretch speed, set when deployment ends
        self.sm = c.fill_constant * c.nominal_diameter
        self.s1 = c.initial_fill_fraction * self.sm
        self.k1 = c.initial_drag_fraction * c.drag_area / self.s1
        self.beta = (c.drag_area - self.k1 * self.sm) / (self.sm - self.s1) ** 4
        self.r0 = 0.5 * c.projected_diameter_ratio * c.nominal_diameter
        self.ka = c.added_mass_coefficient

    # deployment: y = [x, z, v_w, v_b, θ, ℓ]
    def deploy(self, _t: float, y: np.ndarray) -> np.ndarray:
        x, z, vw, vb, th, ell = y
        rho = density(z + self.elev)
        out = self.ms * (ell / self.L0) ** 2
        front, back = self.mw + out, self.mys + self.ms - out
        f_l = 2.0 * self.ms * ell / self.L0**2 * (vw - vb) ** 2 + self.fld
        qw, qb = 0.5 * rho * vw**2 * self.caw, 0.5 * rho * vb**2 * self.cays
        aw = -G0 * math.sin(th) - (qw + f_l) / front
        ab = -G0 * math.sin(th) - (qb - self.fld) / back
        if vw - vb <= 0.0 and aw <= ab:
            aw = ab = -G0 * math.sin(th) - (qw + qb) / self.M
        vcm = (front * vw + back * vb) / self.M
        return np.array([vw * math.cos(th), vw * math.sin(th), aw, ab, -G0 * math.cos(th) / vcm, vw - vb])

    def snatch(self, y: np.ndarray) -> float:
        ell, vr = float(y[5]), float(y[2] - y[3])
        return 2.0 * self.ms * ell / self.L0**2 * vr**2 + self.fld

    # inflation and descent: y = [x, z, v, θ, S]
    def canopy(self, sd: float, full: bool) -> tuple[float, float]:
        if full:
            return self.ca0, 0.0
        extra = max(sd - self.s1, 0.0)
        return self.k1 * sd + self.beta * extra**4, self.k1 + 4.0 * self.beta * extra**3

    def fly_terms(self, y: np.ndarray, full: bool) -> tuple[float, float]:
        x, z, v, th, sd = y
        rho = density(z + self.elev)
        ca, slope = self.canopy(sd, full)
        mf_per = self.ka * rho * (2.0 / 3.0) * math.pi * self.r0**3 / self.ca0**1.5
        mf = mf_per * ca**1.5
        rate = self.v2 if self.time_law else v  # dS/dt of Eq. 5's argument
        dmf_ds = 1.5 * mf_per * math.sqrt(ca) * slope * rate / v  # as v·dm_f/dS_path = dm_f/dt
        q = 0.5 * rho * v * v
        qs = q * (ca + self.cays)
        dv = (-self.M * G0 * math.sin(th) - q * self.caw - qs - v * v * dmf_ds) / (self.M + mf)
        above = self.ms + self.mys
        f_k = (above + mf) * dv + qs + v * v * dmf_ds + above * G0 * math.sin(th)
        return dv, f_k

    def fly(self, full: bool) -> Callable[[float, np.ndarray], np.ndarray]:
        """The solve_ivp right-hand side of inflation (full=False) or descent (full=True)."""
        def f(_t: float, y: np.ndarray) -> np.ndarray:
            dv, _ = self.fly_terms(y, full)
            v, th = y[2], y[3]
            rate = self.v2 if self.time_law else v
            return np.array([v * math.cos(th), v * math.sin(th), dv, -G0 * math.cos(th) / v, rate])
        return f


class _Event:
    """A terminal solve_ivp event: y[index] reaches level."""

    terminal = True

    def __init__(self, index: int, level: float) -> None:
        self.index, self.level = index, level

    def __call__(self, _t: float, y: np.ndarray) -> float:
        return float(y[self.index]) - self.level


def _event(index: int, level: float) -> _Event:
    return _Event(index, level)


def _peak(sol: Any, t0: float, t1: float, fn: Callable[[np.ndarray], float]) -> float:  # sol: solve_ivp's dense result
    """Maximum of fn(y(t)) over [t0, t1]: a fine grid, then bounded refinement around the best."""
    grid = np.linspace(t0, t1, 4001)
    vals = np.array([fn(sol.sol(t)) for t in grid])
    k = int(np.argmax(vals))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    if hi <= lo:
        return float(vals[k])
    res = minimize_scalar(lambda t: -fn(sol.sol(t)), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-9})
    return float(max(vals[k], -res.fun))


def reference_jump(system: System, *, start: str = "deploying") -> ReferenceJump:
    """Fly one system from its exit (or from line stretch) to the ground with DOP853, rtol 1e-10."""
    m = _Model(system)
    t, x, z, v, th = 0.0, 0.0, system.altitude, system.speed, 0.0
    t2, v2, peak_fl = 0.0, system.speed, 0.0
    opts = {"method": "DOP853", "rtol": RTOL, "atol": ATOL, "dense_output": True}
    if start == "deploying":
        ground = _event(1, 0.0)
        sol = solve_ivp(m.deploy, (0.0, 60.0), [0.0, z, v, v, 0.0, 0.0], events=[_event(5, m.L0), ground], **opts)
        y = sol.y_events[0][0]
        t2 = float(sol.t_events[0][0])
        peak_fl = max(_peak(sol, 0.0, t2, m.snatch), m.snatch(y))
        out_front = m.mw + m.ms
        v2 = (out_front * y[2] + m.mys * y[3]) / m.M
        t, x, z, th = t2, y[0], y[1], y[4]
        v = v2
    m.v2 = v2
    down = _event(1, 0.0)
    sol = solve_ivp(m.fly(False), (t, t + 600.0), [x, z, v, th, 0.0], events=[_event(4, m.sm), down], **opts)
    y = sol.y_events[0][0]
    tfi = float(sol.t_events[0][0])
    peak_fk = _peak(sol, t, tfi, lambda yy: m.fly_terms(yy, False)[1])
    sol2 = solve_ivp(m.fly(True), (tfi, tfi + 36_000.0), y, events=[down], **opts)
    yl = sol2.y_events[0][0]
    peak_fk = max(peak_fk, _peak(sol2, tfi, min(tfi + 5.0, float(sol2.t_events[0][0])),
                                 lambda yy: m.fly_terms(yy, True)[1]))
    return ReferenceJump(line_stretch_time=t2, line_stretch_speed=v2, full_inflation_time=tfi,
                         full_inflation_speed=float(y[2]), peak_snatch_force=peak_fl, peak_opening_force=peak_fk,
                         landing_time=float(sol2.t_events[0][0]), landing_x=float(yl[0]),
                         landing_speed=float(yl[2]))
