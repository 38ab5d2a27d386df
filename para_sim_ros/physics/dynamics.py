"""The compiled kernel: equations of motion of every phase, RK4, events, each jumper on its own step.

One jumper is integrated at a time on its own step schedule (fine while deploying,
medium while inflating and settling, coarse in steady descent); steps end on
multiples of their own length on the global fine-tick grid, so solo and stick runs
share a grid. The paper's equations are the plain functions of ``deployment``,
``inflation``, ``canopy`` and ``atmosphere``, compiled here by numba (pvlib's
``spa.py`` pattern: one source, run as numpy or compiled). The state is 3-D: the
jumper's position in the world frame and its velocity relative to the air, so drag
acts on the air-relative velocity and wind is a table lookup (calm: an empty table).

Layouts (column constants below): state (N, N_STATE), parameters (N, N_PARAM), summary
(N, N_SUMMARY), events (N, 4 slots, N_EVENT), current forces (N, N_CURRENT), the state at
the start of the last step with its time (N, N_STATE + 1).
"""

from __future__ import annotations

import math
from enum import IntEnum

import numba
import numpy as np

from para_sim_ros.physics import atmosphere, canopy, deployment, inflation
from para_sim_ros.physics.atmosphere import G0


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
#: bag speed along the path (m/s, air-relative), deployed length ℓ (m), path distance S (m).
X, Y, Z, UX, UY, UZ, VB, ELL, S = range(9)
N_STATE = 9
#: Parameter columns (per jumper; units as in SystemArrays).
(P_MASS, P_JUMPER_MASS, P_CANOPY_MASS, P_PILOT_MASS, P_CA_W, P_CA_YS, P_CA0, P_D0, P_LENGTH, P_F_LD,
 P_S1, P_SM, P_K1, P_BETA, P_KA, P_DP_RATIO, P_EXIT_TIME, P_X0, P_Y0, P_Z0, P_GX, P_GY, P_UX0, P_UY0,
 P_ELEVATION, P_INFLATE_AT_EXIT) = range(26)
N_PARAM = 26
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
#: Steady descent takes the coarse step only while coarse step × the jumper's fastest rate
#: (speed relaxation 2gM/((M+m_f)v), path turning g/v near the vertical) stays below this;
#: else the medium or fine step. RK4's stability limit on a decaying mode is 2.785; in
#: steady descent the modes are barely excited, and 2 is converged to 1e-5 m on landing
#: (test_engine, test_reference).
COARSE_STABILITY = 2.0
#: Status codes per jumper: fine; a state that stopped being finite; a speed that no drag
#: law allows (air-relative kinetic energy above twice the exit's plus the height fallen:
#: drag only removes energy, so only a step too long for the system gets there).
OK, NON_FINITE, IMPLAUSIBLE = 0, 1, 2

#: Root-finding tolerance on an event function (m), and the iteration cap.
EVENT_TOL = 1e-10
EVENT_ITERATIONS = 40
#: An exit within this time of a grid point happens at the grid point, s (so 3 × 0.4 s is the
#: 1.2 s tick, not 2e-16 s after it; ROS stamps carry whole nanoseconds).
EXIT_TOL = 1e-9

_jit = numba.njit(cache=True, error_model="numpy")
# The paper's equations, compiled from their plain sources (one source of each equation).
_density = _jit(atmosphere.density)
_filling_drag_area = _jit(canopy.filling_drag_area)
_filling_drag_area_slope = _jit(canopy.filling_drag_area_slope)
_added_mass = _jit(canopy.added_mass)
_added_mass_slope = _jit(canopy.added_mass_slope)
_deployed_mass = _jit(canopy.deployed_mass)
_linear_density = _jit(canopy.linear_density)
_snatch_force_eq2 = _jit(deployment.snatch_force_eq2)
_deployment_accelerations_eq1 = _jit(deployment.deployment_accelerations_eq1)
_merge_at_line_stretch = _jit(deployment.merge_at_line_stretch)
_inflation_acceleration_eq3 = _jit(inflation.inflation_acceleration_eq3)
_opening_force_eq4 = _jit(inflation.opening_force_eq4)


#: The ISA density tabulated once from atmosphere.density every DENSITY_STEP m over the model's
#: range: linear interpolation is within 2e-9 (relative) of the closed form (test_atmosphere)
#: and saves its power function (a quarter of an RHS evaluation).
DENSITY_STEP = 1.0
_DENSITY_TABLE = atmosphere.density(atmosphere.MIN_ALTITUDE + DENSITY_STEP * np.arange(
    int((atmosphere.MAX_ALTITUDE - atmosphere.MIN_ALTITUDE) / DENSITY_STEP) + 2))


@_jit
def _density(altitude_msl: float) -> float:
    """ISA density, kg/m³, at an altitude above MSL (m): the tabulated closed form, linearly interpolated."""
    x = (altitude_msl - atmosphere.MIN_ALTITUDE) / DENSITY_STEP
    i = min(max(int(x), 0), _DENSITY_TABLE.size - 2)
    f = x - i
    return _DENSITY_TABLE[i] + f * (_DENSITY_TABLE[i + 1] - _DENSITY_TABLE[i])


@_jit
def wind_at(z: float, wz: np.ndarray, we: np.ndarray, wn: np.ndarray) -> tuple[float, float, float, float]:
    """Wind (east, north, m/s) and its height gradient (1/s) at height z (m): linear in a table.

    The table (heights wz ascending, m; components we, wn, m/s) is held constant beyond its
    ends; an empty table is calm air.
    """
    k = wz.size
    if k == 0:
        return 0.0, 0.0, 0.0, 0.0
    if z <= wz[0]:
        return we[0], wn[0], 0.0, 0.0
    if z >= wz[k - 1]:
        return we[k - 1], wn[k - 1], 0.0, 0.0
    i = np.searchsorted(wz, z) - 1
    h = wz[i + 1] - wz[i]
    f = (z - wz[i]) / h
    de, dn = (we[i + 1] - we[i]) / h, (wn[i + 1] - wn[i]) / h
    return we[i] + f * (we[i + 1] - we[i]), wn[i] + f * (wn[i + 1] - wn[i]), de, dn


#: A jumper's state as the kernel carries it: a tuple of N_STATE floats (in registers, not memory).
State = tuple


@_jit
def _axpy(s: State, h: float, k: State) -> State:
    """The 9-tuple s + h·k."""
    return (s[0] + h * k[0], s[1] + h * k[1], s[2] + h * k[2], s[3] + h * k[3], s[4] + h * k[4],
            s[5] + h * k[5], s[6] + h * k[6], s[7] + h * k[7], s[8] + h * k[8])


@_jit
def rhs(s: State, phase: int, p: np.ndarray, wz: np.ndarray, we: np.ndarray,
        wn: np.ndarray) -> tuple[State, float, float, float]:
    """Time derivatives of one airborne jumper's state, and (F_L, F_k, (CA)s) (N, N, m²).

    Along the air-relative path ê = u/|u| the speed obeys Eq. 1 (deploying) or Eq. 3 with
    Eq. 4 substituted (inflating, descending); across it gravity turns the path,
    dê/dt = g_⊥/v (the paper's dθ/dt = -g·cosθ/v), with v the mass-weighted speed of both
    bodies while deploying. Position moves with u + w(z); in a shear the air-relative
    velocity also changes by -dw/dz·u_z.
    """
    ux, uy, uz = s[UX], s[UY], s[UZ]
    v = math.sqrt(ux * ux + uy * uy + uz * uz)
    ex, ey, ez = ux / v, uy / v, uz / v
    sin_t = ez
    rho = _density(s[Z] + p[P_ELEVATION])
    w_e, w_n, dwe, dwn = wind_at(s[Z], wz, we, wn)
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
        if phase == INFLATING:
            sd = s[S]
            ca_s = _filling_drag_area(sd, k1=p[P_K1], s1=p[P_S1], beta=p[P_BETA])
            slope = _filling_drag_area_slope(sd, k1=p[P_K1], s1=p[P_S1], beta=p[P_BETA])
            m_f = _added_mass(ca_s, rho, ca0=p[P_CA0], d0=p[P_D0], dp_ratio=p[P_DP_RATIO], k_a=p[P_KA])
            dmf_ds = _added_mass_slope(ca_s, rho, ca0=p[P_CA0], d0=p[P_D0], dp_ratio=p[P_DP_RATIO],
                                       k_a=p[P_KA]) * slope
        else:  # descending: Eq. 5 is (CA)0 and the added mass no longer grows
            ca_s = p[P_CA0]
            m_f = _added_mass(ca_s, rho, ca0=p[P_CA0], d0=p[P_D0], dp_ratio=p[P_DP_RATIO], k_a=p[P_KA])
            dmf_ds = 0.0
        q = 0.5 * rho * v * v
        q_s = q * (ca_s + p[P_CA_YS])
        tangential = _inflation_acceleration_eq3(
            sin_theta=sin_t, v=v, mass=p[P_MASS], m_f=m_f, dmf_ds=dmf_ds, q_w=q * p[P_CA_W], q_s=q_s)
        f_k = _opening_force_eq4(sin_theta=sin_t, v=v, dv_dt=tangential,
                                 canopy_mass=p[P_CANOPY_MASS] + p[P_PILOT_MASS], m_f=m_f, dmf_ds=dmf_ds, q_s=q_s)
        turn = 1.0
        d_vb, d_ell, d_s = tangential, 0.0, v
    g_t = G0 * ez  # g_⊥ = (0, 0, -g) + g·sinθ·ê
    d = (ux + w_e, uy + w_n, uz,
         tangential * ex + turn * g_t * ex - dwe * uz,
         tangential * ey + turn * g_t * ey - dwn * uz,
         tangential * ez + turn * (g_t * ez - G0),
         d_vb - (ex * dwe + ey * dwn) * uz, d_ell, d_s)
    return d, f_l, f_k, ca_s


@_jit
def rk4(s: State, phase: int, p: np.ndarray, h: float, wz: np.ndarray, we: np.ndarray,
        wn: np.ndarray) -> tuple[State, tuple[float, float, float]]:
    """One classical RK4 step of length h (s) from s; returns the new state and the stage-1 forces."""
    k1, f_l, f_k, ca = rhs(s, phase, p, wz, we, wn)
    k2 = rhs(_axpy(s, 0.5 * h, k1), phase, p, wz, we, wn)[0]
    k3 = rhs(_axpy(s, 0.5 * h, k2), phase, p, wz, we, wn)[0]
    k4 = rhs(_axpy(s, h, k3), phase, p, wz, we, wn)[0]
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


@_jit
def event_function(s: State, phase: int, p: np.ndarray) -> float:
    """Phase-end function, negative before the event: ℓ - L0 deploying, S - S_m inflating."""
    if phase == DEPLOYING:
        return s[ELL] - p[P_LENGTH]
    if phase == INFLATING:
        return s[S] - p[P_SM]
    return -np.inf


@_jit
def _event_value(s: State, phase: int, p: np.ndarray, landing: bool) -> float:
    """The phase-end function, or the landing function -z."""
    return -s[Z] if landing else event_function(s, phase, p)


@_jit
def locate(s0: State, phase: int, p: np.ndarray, h: float, g1: float, landing: bool,
           wz: np.ndarray, we: np.ndarray, wn: np.ndarray) -> float:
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
        g_mid = _event_value(rk4(s0, phase, p, mid, wz, we, wn)[0], phase, p, landing)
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


@_jit
def _peaks(summary: np.ndarray, current: np.ndarray, j: int, forces: tuple[float, float, float], t: float,
           smooth: bool) -> None:
    """Keep the current forces and the peak F_L, F_k of jumper j (evaluated at time t, s).

    F_k is evaluated at the start of every step; where the middle of the last three such
    values is a local maximum, the peak is the vertex of the parabola through them (exact to
    third order in the step), so the reported peak does not depend on the step. Events
    (smooth=False) restart that history: F_k jumps where dm_f/dS does.
    """
    c = current[j]
    c[C_FL], c[C_FK], c[C_CA] = forces
    summary[j, S_PEAK_FL] = max(summary[j, S_PEAK_FL], forces[0])
    f = forces[1]
    summary[j, S_PEAK_FK] = max(summary[j, S_PEAK_FK], f)
    if not smooth:
        c[C_T1] = c[C_T2] = np.nan
        return
    t1, f1, t2, f2 = c[C_T1], c[C_F1], c[C_T2], c[C_F2]
    if math.isfinite(t2) and f1 >= f2 and f1 >= f and t > t1 > t2:
        d01 = (f1 - f2) / (t1 - t2)
        a = ((f - f1) / (t - t1) - d01) / (t - t2)
        if a < 0.0:
            ts = 0.5 * (t2 + t1) - d01 / (2.0 * a)
            if t2 <= ts <= t:
                summary[j, S_PEAK_FK] = max(summary[j, S_PEAK_FK], f2 + d01 * (ts - t2) + a * (ts - t2) * (ts - t1))
    c[C_T2], c[C_F2], c[C_T1], c[C_F1] = t1, f1, t, f


@_jit
def _record(events: np.ndarray, j: int, slot: int, phase: int, t: float, s: State,
            wz: np.ndarray, we: np.ndarray, wn: np.ndarray) -> None:
    """Store an event: time, phase entered, position and velocity (ground) just before the transition."""
    w_e, w_n, _, _ = wind_at(s[Z], wz, we, wn)
    v = math.sqrt(s[UX] ** 2 + s[UY] ** 2 + s[UZ] ** 2)
    e = events[j, slot]
    e[E_TIME], e[E_PHASE] = t, phase
    e[E_X], e[E_Y], e[E_Z] = s[X], s[Y], s[Z]
    e[E_VX], e[E_VY], e[E_VZ] = s[UX] + w_e, s[UY] + w_n, s[UZ]
    e[E_SPEED], e[E_PATH] = v, math.asin(max(-1.0, min(1.0, s[UZ] / v))) if v > 0.0 else 0.0


@_jit
def place_at_exit(p: np.ndarray, t: float) -> State:
    """State of a jumper leaving the aircraft at time t: at its door, at the aircraft's airspeed."""
    return (p[P_X0] + p[P_GX] * t, p[P_Y0] + p[P_GY] * t, p[P_Z0], p[P_UX0], p[P_UY0], 0.0,
            math.sqrt(p[P_UX0] ** 2 + p[P_UY0] ** 2), 0.0, 0.0)


@_jit
def _step_ticks(phase: int, t: float, tfi: float, medium: int, coarse: int, settle: float, s: State,
                p: np.ndarray, dt: float) -> int:
    """Step length in fine ticks: deploying 1, inflating or settling `medium`, steady descent `coarse`.

    The coarse (then medium) step is refused where it would exceed COARSE_STABILITY times the
    jumper's relaxation rate (a light system under a large canopy relaxes in milliseconds).
    """
    if phase == DEPLOYING:
        return 1
    v = math.sqrt(s[UX] ** 2 + s[UY] ** 2 + s[UZ] ** 2)
    rho = _density(s[Z] + p[P_ELEVATION])
    m_f = _added_mass(p[P_CA0], rho, ca0=p[P_CA0], d0=p[P_D0], dp_ratio=p[P_DP_RATIO], k_a=p[P_KA])
    rate = max(2.0 * G0 * p[P_MASS] / ((p[P_MASS] + m_f) * v), G0 / v)
    k = medium if (phase == INFLATING or t < tfi + settle) else coarse
    while k > 1 and k * dt * rate > COARSE_STABILITY:
        k = medium if k > medium else 1
    return k


@_jit
def _transition(j: int, phase: int, landing: bool, t: float, s: State, p: np.ndarray, summary: np.ndarray,
                events: np.ndarray, wz: np.ndarray, we: np.ndarray, wn: np.ndarray) -> tuple[int, State]:
    """Apply the event just reached at time t (s) to jumper j; returns the new phase and state."""
    if landing:
        _record(events, j, EV_LANDED, LANDED, t, s, wz, we, wn)
        summary[j, S_TLAND] = t
        summary[j, S_VLAND] = events[j, EV_LANDED, E_SPEED]
        summary[j, S_XLAND], summary[j, S_YLAND] = s[X], s[Y]
        return LANDED, (s[X], s[Y], 0.0, s[UX], s[UY], s[UZ], s[VB], s[ELL], s[S])
    if phase == DEPLOYING:  # line stretch: the lines snap taut, momentum is conserved
        _record(events, j, EV_STRETCH, INFLATING, t, s, wz, we, wn)
        v = events[j, EV_STRETCH, E_SPEED]
        m_front = p[P_JUMPER_MASS] + p[P_CANOPY_MASS]
        v_new = _merge_at_line_stretch(m_front=m_front, v_w=v, m_back=p[P_PILOT_MASS], v_ys=s[VB])
        f = v_new / v
        summary[j, S_T2], summary[j, S_V2] = t, v_new
        return INFLATING, (s[X], s[Y], s[Z], s[UX] * f, s[UY] * f, s[UZ] * f, v_new, p[P_LENGTH], 0.0)
    # full inflation at S = S_m: steady canopy from here on
    s = (s[X], s[Y], s[Z], s[UX], s[UY], s[UZ], s[VB], s[ELL], p[P_SM])
    _record(events, j, EV_INFLATED, DESCENDING, t, s, wz, we, wn)
    summary[j, S_TFI], summary[j, S_VFI] = t, events[j, EV_INFLATED, E_SPEED]
    return DESCENDING, s


@_jit
def _check(s: State, p: np.ndarray, w2: float) -> int:
    """OK, NON_FINITE or IMPLAUSIBLE (see the status codes) for a state just computed.

    w2: the largest wind speed squared, m²/s² (crossing a shear adds up to 2|w| of air speed).
    """
    for i in range(N_STATE):
        if not math.isfinite(s[i]):
            return NON_FINITE
    v2 = s[UX] ** 2 + s[UY] ** 2 + s[UZ] ** 2
    budget = p[P_UX0] ** 2 + p[P_UY0] ** 2 + 2.0 * G0 * max(p[P_Z0] - s[Z], 0.0) + 4.0 * w2
    return IMPLAUSIBLE if v2 > 2.0 * budget + 100.0 else OK


@_jit
def advance_jumper(j: int, target: int, state: np.ndarray, phase: np.ndarray, ticks: np.ndarray,
                   params: np.ndarray, wz: np.ndarray, we: np.ndarray, wn: np.ndarray, dt: float,
                   medium: int, coarse: int, settle: float, summary: np.ndarray, events: np.ndarray,
                   current: np.ndarray, status: np.ndarray, prev: np.ndarray) -> None:
    """Bring jumper j to the first point of its own step grid at or after fine tick `target`.

    Steps are never cut short for a caller: the jumper ends on its own grid, possibly past
    `target`, and prev[j] keeps the state (and, in its last column, the time) at the start of
    its last step, so the caller interpolates to `target` (``Engine``). A result therefore never
    depends on the ticks or samples at which it was looked at.
    """
    p, row = params[j], state[j]
    s = (row[0], row[1], row[2], row[3], row[4], row[5], row[6], row[7], row[8])
    tick = ticks[j]
    ph = phase[j]
    t0 = tick * dt
    first = False  # an exit at or before the target always takes its first step
    if ph == ABOARD:
        te = p[P_EXIT_TIME]
        exit_tick = int(math.floor((te + EXIT_TOL) / dt))
        if exit_tick <= target:
            if te - exit_tick * dt <= EXIT_TOL:
                te = exit_tick * dt
            s = place_at_exit(p, te)
            ph = INFLATING if p[P_INFLATE_AT_EXIT] > 0.5 else DEPLOYING
            _record(events, j, EV_EXIT, ph, te, s, wz, we, wn)
            summary[j, S_EXIT] = te
            if ph == INFLATING:
                summary[j, S_T2], summary[j, S_V2] = te, events[j, EV_EXIT, E_SPEED]
            tick, t0, first = exit_tick, te, True
    w2 = 0.0  # the largest wind speed squared: shear can add that much air-relative energy
    for i in range(we.size):
        w2 = max(w2, we[i] ** 2 + wn[i] ** 2)
    while (tick < target or first) and ph != ABOARD and ph != LANDED and status[j] == OK:
        if not first:
            t0 = tick * dt
        first = False
        k = _step_ticks(ph, t0, summary[j, S_TFI], medium, coarse, settle, s, p, dt)
        end = (tick // k + 1) * k
        t1 = end * dt
        for i in range(N_STATE):
            prev[j, i] = s[i]
        prev[j, N_STATE] = t0
        for _ in range(8):  # at most stretch, inflation, landing in one step
            h = t1 - t0
            x1, forces = rk4(s, ph, p, h, wz, we, wn)
            _peaks(summary, current, j, forces, t0, t0 == tick * dt)
            g_ev = event_function(x1, ph, p)
            g_land = -x1[Z]
            if g_ev < 0.0 and g_land < 0.0:
                s = x1
                t0 = t1
            else:
                h_ev = locate(s, ph, p, h, g_ev, False, wz, we, wn) if g_ev >= 0.0 else np.inf
                h_land = locate(s, ph, p, h, g_land, True, wz, we, wn) if g_land >= 0.0 else np.inf
                landing = h_land <= h_ev
                h_star = h_land if landing else h_ev
                s = rk4(s, ph, p, h_star, wz, we, wn)[0]
                _, f_l, f_k, ca = rhs(s, ph, p, wz, we, wn)
                _peaks(summary, current, j, (f_l, f_k, ca), t0 + h_star, False)  # the forces at the event
                t0 = t0 + h_star
                ph, s = _transition(j, ph, landing, t0, s, p, summary, events, wz, we, wn)
            status[j] = _check(s, p, w2)
            if ph == LANDED or status[j] != OK or t0 >= t1 - 1e-12:
                break
        tick = end
    if ph == ABOARD:
        tick = target
        s = (p[P_X0] + p[P_GX] * tick * dt, p[P_Y0] + p[P_GY] * tick * dt, p[P_Z0], s[3], s[4], s[5], s[6],
             s[7], s[8])
    for i in range(N_STATE):
        row[i] = s[i]
    ticks[j] = tick
    phase[j] = ph


@_jit
def advance_serial(target: int, state: np.ndarray, phase: np.ndarray, ticks: np.ndarray, params: np.ndarray,
                   wz: np.ndarray, we: np.ndarray, wn: np.ndarray, dt: float, medium: int, coarse: int,
                   settle: float, summary: np.ndarray, events: np.ndarray, current: np.ndarray,
                   status: np.ndarray, prev: np.ndarray, idx: np.ndarray) -> None:
    """Jumpers idx to fine tick `target`, one after another (few to step: no thread start-up)."""
    for n in range(idx.size):
        j = idx[n]
        advance_jumper(j, target, state, phase, ticks, params, wz, we, wn, dt, medium, coarse, settle,
                       summary, events, current, status, prev)


@numba.njit(cache=True, parallel=True)
def advance_parallel(target: int, state: np.ndarray, phase: np.ndarray, ticks: np.ndarray, params: np.ndarray,
                     wz: np.ndarray, we: np.ndarray, wn: np.ndarray, dt: float, medium: int, coarse: int,
                     settle: float, summary: np.ndarray, events: np.ndarray, current: np.ndarray,
                     status: np.ndarray, prev: np.ndarray, idx: np.ndarray) -> None:
    """Jumpers idx to fine tick `target`, spread over the cores (jumpers are independent)."""
    for n in numba.prange(idx.size):
        j = idx[n]
        advance_jumper(j, target, state, phase, ticks, params, wz, we, wn, dt, medium, coarse, settle,
                       summary, events, current, status, prev)


#: At least this many jumpers to step in one call use the parallel driver.
PARALLEL_FROM = 64
