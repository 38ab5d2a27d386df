"""The compiled kernel's physics: equations of motion of every phase, RK4 and event location.

``stepping`` drives it, one jumper at a time on its own step schedule. The paper's
equations are the plain functions of ``deployment``, ``inflation``, ``canopy`` and
``atmosphere``, compiled here by numba (pvlib's ``spa.py`` pattern: one source, run as
numpy or compiled). The state is 3-D: the
jumper's position in the world frame and its velocity relative to the air, so drag
acts on the air-relative velocity and wind is a table lookup (calm: an empty table).

Layouts (column constants below): state (N, N_STATE), parameters (N, N_PARAM), summary
(N, N_SUMMARY), events (N, 4 slots, N_EVENT), current forces (N, N_CURRENT), the state at
the start of the last step with its time (N, N_STATE + 1).
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np

from para_sim_ros.physics import atmosphere, canopy, deployment, inflation
from para_sim_ros.physics.atmosphere import G0
from para_sim_ros.physics.jit import compiled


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
ABOARD, DEPLOYING, INFLATING, DESCENDING, LANDED = (int(p) for p in Phase)

#: State columns: position (m, world frame), air-relative velocity of the jumper (m/s),
#: bag speed along the path (m/s, air-relative; after line stretch it keeps the line-stretch
#: speed v_s, the fill-time law's reference), deployed length ℓ (m), and S (m): Eq. 5's
#: argument, the path distance since line stretch (distance law) or v_s·(t - t2) (time law).
X, Y, Z, UX, UY, UZ, VB, ELL, S = range(9)
N_STATE = 9
#: Parameter columns (per jumper; units as in SystemArrays; P_WIND: the row of the wind tables
#: the jumper flies in, so the runs of a Monte Carlo batch each have their own wind).
(P_MASS, P_JUMPER_MASS, P_CANOPY_MASS, P_PILOT_MASS, P_CA_W, P_CA_YS, P_CA0, P_D0, P_LENGTH, P_F_LD,
 P_S1, P_SM, P_K1, P_BETA, P_KA, P_DP_RATIO, P_EXIT_TIME, P_X0, P_Y0, P_Z0, P_GX, P_GY, P_UX0, P_UY0,
 P_ELEVATION, P_INFLATE_AT_EXIT, P_WIND, P_TIME_LAW) = range(28)
N_PARAM = 28
#: Summary columns (NaN until the event has happened).
(S_EXIT, S_T2, S_V2, S_TFI, S_VFI, S_PEAK_FL, S_PEAK_FK, S_TLAND, S_VLAND, S_XLAND, S_YLAND) = range(11)
N_SUMMARY = 11
#: Event slots (one per transition) and the fields of each.
EV_EXIT, EV_STRETCH, EV_INFLATED, EV_LANDED = range(4)
E_TIME, E_PHASE, E_X, E_Y, E_Z, E_VX, E_VY, E_VZ, E_SPEED, E_PATH = range(10)
N_EVENT = 10
#: Columns of the current-force array: F_L (N), F_k (N), (CA)s (m²), then the last two
#: step-start (time s, F_k N) pairs for the peak refinement.
C_FL, C_FK, C_CA, C_T1, C_F1, C_T2, C_F2 = range(7)
N_CURRENT = 7

#: Root-finding tolerance on an event function (m), and the iteration cap.
EVENT_TOL = 1e-10
EVENT_ITERATIONS = 40

#: Every kernel here allocates nothing: compiled without reference counts (physics/jit.py).
_jit = compiled(refcounts=False)
#: The right-hand side, RK4 and their lookups, compiled into their callers rather than called (physics/jit.py).
_inlined = compiled(refcounts=False, inline=True)
# The paper's equations, compiled from their plain sources (one source of each equation); the
# public names (added_mass, merge_at_line_stretch, density) are the stepping kernel's too.
_filling_drag_area = _jit(canopy.filling_drag_area)
_filling_drag_area_slope = _jit(canopy.filling_drag_area_slope)
added_mass = _jit(canopy.added_mass)
_added_mass_slope = _jit(canopy.added_mass_slope)
_deployed_mass = _jit(canopy.deployed_mass)
_linear_density = _jit(canopy.linear_density)
_snatch_force_eq2 = _jit(deployment.snatch_force_eq2)
_deployment_accelerations_eq1 = _jit(deployment.deployment_accelerations_eq1)
merge_at_line_stretch = _jit(deployment.merge_at_line_stretch)
_inflation_acceleration_eq3 = _jit(inflation.inflation_acceleration_eq3)
_opening_force_eq4 = _jit(inflation.opening_force_eq4)


#: The ISA density tabulated once from atmosphere.density every DENSITY_STEP m over the model's
#: range: linear interpolation is within 2e-9 (relative) of the closed form (test_atmosphere)
#: and saves its power function (0.52 → 0.30 ms per jump, measured).
DENSITY_STEP = 1.0
_DENSITY_TABLE: np.ndarray = np.asarray(atmosphere.density(atmosphere.MIN_ALTITUDE + DENSITY_STEP * np.arange(
    int((atmosphere.MAX_ALTITUDE - atmosphere.MIN_ALTITUDE) / DENSITY_STEP) + 2)), dtype=float)


@_inlined
def density(altitude_msl: float) -> float:
    """ISA density, kg/m³, at an altitude above MSL (m): atmosphere.density tabulated, linearly interpolated.

    The kernel's one density (the closed form's power function, compiled, cost 0.52 against
    0.30 ms per jump).
    """
    x = (altitude_msl - atmosphere.MIN_ALTITUDE) / DENSITY_STEP
    i = min(max(int(x), 0), _DENSITY_TABLE.size - 2)
    f = x - i
    out: float = _DENSITY_TABLE[i] + f * (_DENSITY_TABLE[i + 1] - _DENSITY_TABLE[i])
    return out


@_inlined
def wind_at(z: float, wz: np.ndarray, we: np.ndarray, wn: np.ndarray, wb: np.ndarray,
            r: int) -> tuple[float, float, float, float]:
    """Wind (east, north, m/s) and its height gradient (1/s) at height z (m) in row r of the tables: linear.

    The tables (heights wz ascending, m; components we, wn (T, M), m/s, one row per wind
    table; wb: ``wind.buckets(wz)``, where to start looking) are held constant beyond their
    ends; an empty table is calm air. The interval is np.searchsorted's (wz[i] < z <= wz[i+1]),
    found from its bucket in a step or two instead of a binary search over the turbulence's
    250 heights (a sixth of a step). The row is an index, not a slice: a compiled caller makes
    no array view (each one costs two atomic reference counts).
    """
    k = wz.size
    if k == 0:
        return 0.0, 0.0, 0.0, 0.0
    if not z > wz[0]:  # NaN too: a state gone bad is caught by the step's check
        return we[r, 0], wn[r, 0], 0.0, 0.0
    if z >= wz[k - 1]:
        return we[r, k - 1], wn[r, k - 1], 0.0, 0.0
    nb = wb.size
    i = wb[min(int((z - wz[0]) / (wz[k - 1] - wz[0]) * nb), nb - 1)]
    while wz[i + 1] < z:
        i += 1
    while wz[i] >= z:
        i -= 1
    h = wz[i + 1] - wz[i]
    f = (z - wz[i]) / h
    de, dn = (we[r, i + 1] - we[r, i]) / h, (wn[r, i + 1] - wn[r, i]) / h
    return we[r, i] + f * (we[r, i + 1] - we[r, i]), wn[r, i] + f * (wn[r, i + 1] - wn[r, i]), de, dn


#: A jumper's state as the kernel carries it: N_STATE = 9 floats in a tuple (in registers, not memory).
State = tuple[float, float, float, float, float, float, float, float, float]


@_jit
def _axpy(s: State, h: float, k: State) -> State:
    """The 9-tuple s + h·k."""
    return (s[0] + h * k[0], s[1] + h * k[1], s[2] + h * k[2], s[3] + h * k[3], s[4] + h * k[4],
            s[5] + h * k[5], s[6] + h * k[6], s[7] + h * k[7], s[8] + h * k[8])


@_inlined
def rhs(s: State, phase: int, p: np.ndarray, wz: np.ndarray, we: np.ndarray,
        wn: np.ndarray, wb: np.ndarray) -> tuple[State, float, float, float]:
    """Time derivatives of one airborne jumper's state, and (F_L, F_k, (CA)s) (N, N, m²).

    Along the air-relative path ê = u/|u| the speed obeys Eq. 1 (deploying) or Eq. 3 with
    Eq. 4 substituted (inflating, descending); across it gravity turns the path,
    dê/dt = g_⊥/v (the paper's dθ/dt = -g·cosθ/v), with v the mass-weighted speed of both
    bodies while deploying. Position moves with u + w(z); in a shear the air-relative
    velocity also changes by -dw/dz·u_z. Wind: heights wz (M,), tables we, wn (T, M), the
    jumper flying in row p[P_WIND].
    """
    ux, uy, uz = s[UX], s[UY], s[UZ]
    v = math.sqrt(ux * ux + uy * uy + uz * uz)
    ex, ey, ez = ux / v, uy / v, uz / v
    sin_t = ez
    rho = density(s[Z] + p[P_ELEVATION])
    w_e, w_n, dwe, dwn = wind_at(s[Z], wz, we, wn, wb, int(p[P_WIND]))
    f_l = 0.0
    f_k = 0.0
    ca_s = 0.0
    if phase == DEPLOYING:
        vb, ell = s[VB], s[ELL]
        m_se = _deployed_mass(ell, canopy_mass=p[P_CANOPY_MASS], length=p[P_LENGTH])
        m_front = p[P_JUMPER_MASS] + m_se
        m_back = p[P_PILOT_MASS] + p[P_CANOPY_MASS] - m_se
        v_rel = v - vb
        f_l = _snatch_force_eq2(
            linear_density=_linear_density(ell, canopy_mass=p[P_CANOPY_MASS], length=p[P_LENGTH]),
            v_rel=v_rel, deployment_force=p[P_F_LD])
        a_w, a_b = _deployment_accelerations_eq1(
            sin_theta=sin_t, q_w=0.5 * rho * v * v * p[P_CA_W], q_ys=0.5 * rho * vb * vb * p[P_CA_YS],
            f_l=f_l, f_ld=p[P_F_LD], m_front=m_front, m_back=m_back, v_rel=v_rel)
        turn = v * p[P_MASS] / (m_front * v + m_back * vb)  # v / (Σm·v/Σm)
        tangential = a_w
        d_vb, d_ell, d_s = a_b, v_rel, 0.0
    else:
        # Eq. 5's argument grows with the path (distance law) or with the line-stretch speed
        # (time law: full inflation n·D0/v_s after line stretch, however much the system slows).
        rate = s[VB] if p[P_TIME_LAW] > 0.5 else v
        if phase == INFLATING:
            sd = s[S]
            ca_s = _filling_drag_area(sd, k1=p[P_K1], s1=p[P_S1], beta=p[P_BETA])
            slope = _filling_drag_area_slope(sd, k1=p[P_K1], s1=p[P_S1], beta=p[P_BETA])
            m_f = added_mass(ca_s, rho, ca0=p[P_CA0], d0=p[P_D0], dp_ratio=p[P_DP_RATIO], k_a=p[P_KA])
            # dm_f/dt = rate·dm_f/dS; Eq. 3-4 take it as v·dm_f/dS_path, so scale by rate/v.
            dmf_ds = _added_mass_slope(ca_s, rho, ca0=p[P_CA0], d0=p[P_D0], dp_ratio=p[P_DP_RATIO],
                                       k_a=p[P_KA]) * slope * (rate / v)
        else:  # descending: Eq. 5 is (CA)0 and the added mass no longer grows
            ca_s = p[P_CA0]
            m_f = added_mass(ca_s, rho, ca0=p[P_CA0], d0=p[P_D0], dp_ratio=p[P_DP_RATIO], k_a=p[P_KA])
            dmf_ds = 0.0
        q = 0.5 * rho * v * v
        q_s = q * (ca_s + p[P_CA_YS])
        tangential = _inflation_acceleration_eq3(
            sin_theta=sin_t, v=v, mass=p[P_MASS], m_f=m_f, dmf_ds=dmf_ds, q_w=q * p[P_CA_W], q_s=q_s)
        f_k = _opening_force_eq4(sin_theta=sin_t, v=v, dv_dt=tangential,
                                 canopy_mass=p[P_CANOPY_MASS] + p[P_PILOT_MASS], m_f=m_f, dmf_ds=dmf_ds, q_s=q_s)
        turn = 1.0
        d_vb, d_ell, d_s = 0.0, 0.0, rate
    g_t = G0 * ez  # g_⊥ = (0, 0, -g) + g·sinθ·ê
    d = (ux + w_e, uy + w_n, uz,
         tangential * ex + turn * g_t * ex - dwe * uz,
         tangential * ey + turn * g_t * ey - dwn * uz,
         tangential * ez + turn * (g_t * ez - G0),
         d_vb - (ex * dwe + ey * dwn) * uz if phase == DEPLOYING else 0.0, d_ell, d_s)
    return d, f_l, f_k, ca_s


def _rk4(s: State, phase: int, p: np.ndarray, h: float, wz: np.ndarray, we: np.ndarray,
        wn: np.ndarray, wb: np.ndarray) -> tuple[State, tuple[float, float, float]]:
    """One classical RK4 step of length h (s) from s; returns the new state and the stage-1 forces."""
    k1, f_l, f_k, ca = rhs(s, phase, p, wz, we, wn, wb)
    k2 = rhs(_axpy(s, 0.5 * h, k1), phase, p, wz, we, wn, wb)[0]
    k3 = rhs(_axpy(s, 0.5 * h, k2), phase, p, wz, we, wn, wb)[0]
    k4 = rhs(_axpy(s, h, k3), phase, p, wz, we, wn, wb)[0]
    c = h / 6.0
    out = (s[0] + c * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
           s[1] + c * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
           s[2] + c * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
           s[3] + c * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
           s[4] + c * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
           s[5] + c * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]),
           s[6] + c * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6]),
           s[7] + c * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7]),
           s[8] + c * (k1[8] + 2.0 * k2[8] + 2.0 * k3[8] + k4[8]))
    return out, (f_l, f_k, ca)


#: One RK4 step: compiled into the stepping loop (``rk4``, once a step), called where it is rare
#: (``rk4_called``: event location and the step to an event), so the loop holds one copy of it.
rk4 = _inlined(_rk4)
rk4_called = _jit(_rk4)


@_jit
def event_function(s: State, phase: int, p: np.ndarray) -> float:
    """Phase-end function, negative before the event: ℓ - (deployed length) deploying, S - S_m inflating."""
    g: float = -np.inf
    if phase == DEPLOYING:
        g = s[ELL] - p[P_LENGTH]
    elif phase == INFLATING:
        g = s[S] - p[P_SM]
    return g


@_jit
def _event_value(s: State, phase: int, p: np.ndarray, landing: bool) -> float:
    """The phase-end function, or the landing function -z."""
    return -s[Z] if landing else event_function(s, phase, p)


@_jit
def locate(s0: State, phase: int, p: np.ndarray, h: float, g1: float, landing: bool,
           wz: np.ndarray, we: np.ndarray, wn: np.ndarray, wb: np.ndarray) -> float:
    """Step length in (0, h] at which the event function of rk4(s0, h*) is zero (Illinois method).

    Returns the bracket end whose true |g| is smaller, so a root approached from one side
    only is still found.
    """
    lo, hi = 0.0, h
    g_lo, g_hi = _event_value(s0, phase, p, landing), g1
    true_lo, true_hi = g_lo, g_hi
    side = 0
    for _ in range(EVENT_ITERATIONS):
        mid = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
        if not (math.isfinite(mid) and lo < mid < hi):
            mid = 0.5 * (lo + hi)
        g_mid = _event_value(rk4_called(s0, phase, p, mid, wz, we, wn, wb)[0], phase, p, landing)
        if g_mid >= 0.0:
            hi, g_hi, true_hi = mid, g_mid, g_mid
            if side == 1:
                g_lo *= 0.5
            side = 1
        else:
            lo, g_lo, true_lo = mid, g_mid, g_mid
            if side == -1:
                g_hi *= 0.5
            side = -1
        if abs(g_mid) < EVENT_TOL or hi - lo < 1e-13:
            break
    return lo if abs(true_lo) < abs(true_hi) else hi
