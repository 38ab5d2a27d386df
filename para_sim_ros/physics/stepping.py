"""The compiled kernel's stepping: each jumper on its own step schedule, its events and its checks.

One jumper is integrated at a time (they do not interact): fine steps while deploying,
medium while inflating and settling, coarse in steady descent, each step ending on a
multiple of its own length on the global fine-tick grid so solo and stick runs share a
grid; events are located inside the step (``dynamics.locate``) and applied here. The
layouts of the arrays it fills are the column constants of ``dynamics``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from para_sim_ros.physics.atmosphere import G0
from para_sim_ros.physics.dynamics import (
    ABOARD,
    C_CA,
    C_F1,
    C_F2,
    C_FK,
    C_FL,
    C_T1,
    C_T2,
    DEPLOYING,
    DESCENDING,
    E_PATH,
    E_PHASE,
    E_SPEED,
    E_TIME,
    E_VX,
    E_VY,
    E_VZ,
    E_X,
    E_Y,
    E_Z,
    ELL,
    EV_EXIT,
    EV_INFLATED,
    EV_LANDED,
    EV_STRETCH,
    INFLATING,
    LANDED,
    N_STATE,
    P_CA0,
    P_CANOPY_MASS,
    P_D0,
    P_DP_RATIO,
    P_ELEVATION,
    P_EXIT_TIME,
    P_GX,
    P_GY,
    P_INFLATE_AT_EXIT,
    P_JUMPER_MASS,
    P_KA,
    P_LENGTH,
    P_MASS,
    P_PILOT_MASS,
    P_SM,
    P_UX0,
    P_UY0,
    P_WIND,
    P_X0,
    P_Y0,
    P_Z0,
    S_EXIT,
    S_PEAK_FK,
    S_PEAK_FL,
    S_T2,
    S_TFI,
    S_TLAND,
    S_V2,
    S_VFI,
    S_VLAND,
    S_XLAND,
    S_YLAND,
    UX,
    UY,
    UZ,
    VB,
    S,
    State,
    X,
    Y,
    Z,
    added_mass,
    density,
    event_function,
    locate,
    merge_at_line_stretch,
    rhs,
    rk4,
    rk4_called,
    wind_at,
)
from para_sim_ros.physics.jit import compiled, runtime_bool

#: Every kernel here but the parallel driver allocates nothing: no reference counts (physics/jit.py).
_jit = compiled(refcounts=False)
#: One jumper's advance, compiled into the serial drivers rather than called: each call passed
#: fourteen arrays (seven words each) on the stack, once per jumper and sample (physics/jit.py).
_inlined = compiled(refcounts=False, inline=True)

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
#: An exit within this time of a grid point happens at the grid point, s (so 3 × 0.4 s is the
#: 1.2 s tick, not 2e-16 s after it; ROS stamps carry whole nanoseconds).
EXIT_TOL = 1e-9


@_jit
def _peaks(summary: np.ndarray, current: np.ndarray, j: int, forces: tuple[float, float, float], t: float,
           smooth: bool) -> None:
    """Keep the current forces and the peak F_L, F_k of jumper j (evaluated at time t, s).

    F_k is evaluated at the start of every step; where the middle of the last three such
    values is a local maximum, the peak is the vertex of the parabola through them (exact to
    third order in the step), so the reported peak does not depend on the step. Events
    (smooth=False) restart that history: F_k jumps where dm_f/dS does.
    """
    current[j, C_FL], current[j, C_FK], current[j, C_CA] = forces
    summary[j, S_PEAK_FL] = max(summary[j, S_PEAK_FL], forces[0])
    f = forces[1]
    summary[j, S_PEAK_FK] = max(summary[j, S_PEAK_FK], f)
    if not smooth:
        current[j, C_T1] = current[j, C_T2] = np.nan
        return
    t1, f1, t2, f2 = current[j, C_T1], current[j, C_F1], current[j, C_T2], current[j, C_F2]
    if math.isfinite(t2) and f1 >= f2 and f1 >= f and t > t1 > t2:
        d01 = (f1 - f2) / (t1 - t2)
        a = ((f - f1) / (t - t1) - d01) / (t - t2)
        if a < 0.0:
            ts = 0.5 * (t2 + t1) - d01 / (2.0 * a)
            if t2 <= ts <= t:
                summary[j, S_PEAK_FK] = max(summary[j, S_PEAK_FK], f2 + d01 * (ts - t2) + a * (ts - t2) * (ts - t1))
    current[j, C_T2], current[j, C_F2], current[j, C_T1], current[j, C_F1] = t1, f1, t, f


@_jit
def _record(events: np.ndarray, j: int, slot: int, phase: int, t: float, s: State,
            wz: np.ndarray, we: np.ndarray, wn: np.ndarray, wb: np.ndarray, r: int) -> None:
    """Store an event: time, phase entered, position and velocity (ground) just before the transition."""
    w_e, w_n, _, _ = wind_at(s[Z], wz, we, wn, wb, r)
    v = math.sqrt(s[UX] ** 2 + s[UY] ** 2 + s[UZ] ** 2)
    events[j, slot, E_TIME], events[j, slot, E_PHASE] = t, phase
    events[j, slot, E_X], events[j, slot, E_Y], events[j, slot, E_Z] = s[X], s[Y], s[Z]
    events[j, slot, E_VX], events[j, slot, E_VY], events[j, slot, E_VZ] = s[UX] + w_e, s[UY] + w_n, s[UZ]
    events[j, slot, E_SPEED] = v
    events[j, slot, E_PATH] = math.asin(max(-1.0, min(1.0, s[UZ] / v))) if v > 0.0 else 0.0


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
    k = medium if (phase == INFLATING or t < tfi + settle) else coarse
    if k * dt * 2.0 * G0 / v <= COARSE_STABILITY:  # the rate never exceeds 2g/v: nothing to refuse
        return k
    rho = density(s[Z] + p[P_ELEVATION])
    m_f = added_mass(p[P_CA0], rho, ca0=p[P_CA0], d0=p[P_D0], dp_ratio=p[P_DP_RATIO], k_a=p[P_KA])
    rate = max(2.0 * G0 * p[P_MASS] / ((p[P_MASS] + m_f) * v), G0 / v)
    while k > 1 and k * dt * rate > COARSE_STABILITY:
        k = medium if k > medium else 1
    return k


@_jit
def _transition(j: int, phase: int, landing: bool, t: float, s: State, p: np.ndarray, summary: np.ndarray,
                events: np.ndarray, wz: np.ndarray, we: np.ndarray, wn: np.ndarray,
                wb: np.ndarray) -> tuple[int, State]:
    """Apply the event just reached at time t (s) to jumper j; returns the new phase and state."""
    if landing:
        _record(events, j, EV_LANDED, LANDED, t, s, wz, we, wn, wb, int(p[P_WIND]))
        summary[j, S_TLAND] = t
        summary[j, S_VLAND] = events[j, EV_LANDED, E_SPEED]
        summary[j, S_XLAND], summary[j, S_YLAND] = s[X], s[Y]
        return LANDED, (s[X], s[Y], 0.0, s[UX], s[UY], s[UZ], s[VB], s[ELL], s[S])
    if phase == DEPLOYING:  # line stretch: the lines snap taut, momentum is conserved
        _record(events, j, EV_STRETCH, INFLATING, t, s, wz, we, wn, wb, int(p[P_WIND]))
        v = events[j, EV_STRETCH, E_SPEED]
        m_front = p[P_JUMPER_MASS] + p[P_CANOPY_MASS]
        v_new = merge_at_line_stretch(m_front=m_front, v_w=v, m_back=p[P_PILOT_MASS], v_ys=s[VB])
        f = v_new / v
        summary[j, S_T2], summary[j, S_V2] = t, v_new
        return INFLATING, (s[X], s[Y], s[Z], s[UX] * f, s[UY] * f, s[UZ] * f, v_new, p[P_LENGTH], 0.0)
    # full inflation at S = S_m: steady canopy from here on
    s = (s[X], s[Y], s[Z], s[UX], s[UY], s[UZ], s[VB], s[ELL], p[P_SM])
    _record(events, j, EV_INFLATED, DESCENDING, t, s, wz, we, wn, wb, int(p[P_WIND]))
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


def _advance_jumper(j: int, target: int, state: np.ndarray, phase: np.ndarray, ticks: np.ndarray,
                    params: np.ndarray, wz: np.ndarray, we: np.ndarray, wn: np.ndarray, wb: np.ndarray, dt: float,
                    medium: int, coarse: int, settle: float, summary: np.ndarray, events: np.ndarray,
                    current: np.ndarray, status: np.ndarray, prev: np.ndarray, w2: float) -> None:
    """Bring jumper j to the first point of its own step grid at or after fine tick `target`.

    Steps are never cut short for a caller: the jumper ends on its own grid, possibly past
    `target`, and prev[j] keeps the state (and, in its last column, the time) at the start of
    its last step, so the caller interpolates to `target` (``Engine``). A result therefore never
    depends on the ticks or samples at which it was looked at. Wind: heights wz (M,), east and
    north components (T, M), the jumper flying in row params[j, P_WIND]; w2: the tables' largest
    wind speed squared, m²/s² (for the plausibility check).
    """
    p = params[j]
    s = (state[j, 0], state[j, 1], state[j, 2], state[j, 3], state[j, 4], state[j, 5], state[j, 6], state[j, 7],
         state[j, 8])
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
            _record(events, j, EV_EXIT, ph, te, s, wz, we, wn, wb, int(p[P_WIND]))
            summary[j, S_EXIT] = te
            if ph == INFLATING:
                summary[j, S_T2], summary[j, S_V2] = te, events[j, EV_EXIT, E_SPEED]
            tick, t0, first = exit_tick, te, True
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
            x1, forces = rk4(s, ph, p, h, wz, we, wn, wb)
            _peaks(summary, current, j, forces, t0, t0 == tick * dt)
            g_ev = event_function(x1, ph, p)
            g_land = -x1[Z]
            if g_ev < 0.0 and g_land < 0.0:
                s = x1
                t0 = t1
            else:
                # not literals: one compiled locate for both (jit.runtime_bool)
                h_ev = locate(s, ph, p, h, g_ev, runtime_bool(False), wz, we, wn, wb) if g_ev >= 0.0 else np.inf
                h_land = locate(s, ph, p, h, g_land, runtime_bool(True), wz, we, wn, wb) if g_land >= 0.0 else np.inf
                landing = h_land <= h_ev
                h_star = h_land if landing else h_ev
                s = rk4_called(s, ph, p, h_star, wz, we, wn, wb)[0]
                _, f_l, f_k, ca = rhs(s, ph, p, wz, we, wn, wb)
                _peaks(summary, current, j, (f_l, f_k, ca), t0 + h_star, False)  # the forces at the event
                t0 = t0 + h_star
                ph, s = _transition(j, ph, landing, t0, s, p, summary, events, wz, we, wn, wb)
            status[j] = _check(s, p, w2)
            if ph == LANDED or status[j] != OK or t0 >= t1 - 1e-12:
                break
        tick = end
    if ph == ABOARD:  # still aboard at the target (the Engine places it with the aircraft)
        tick = target
    for i in range(N_STATE):
        state[j, i] = s[i]
    ticks[j] = tick
    phase[j] = ph


#: Jumper j to its target, compiled into ``advance_rows``, the one loop that steps jumpers.
_advance_jumper_inlined = _inlined(_advance_jumper)


@_jit
def largest_wind_squared(we: np.ndarray, wn: np.ndarray) -> float:
    """The largest wind speed squared of (T, M) tables, m²/s² (crossing a shear adds up to that much air speed)."""
    w2 = 0.0
    for r in range(we.shape[0]):
        for i in range(we.shape[1]):
            w2 = max(w2, we[r, i] ** 2 + wn[r, i] ** 2)
    return w2


@_jit
def advance_serial(target: int, state: np.ndarray, phase: np.ndarray, ticks: np.ndarray, params: np.ndarray,
                   wz: np.ndarray, we: np.ndarray, wn: np.ndarray, wb: np.ndarray, dt: float, medium: int, coarse: int,
                   settle: float, summary: np.ndarray, events: np.ndarray, current: np.ndarray,
                   status: np.ndarray, prev: np.ndarray, idx: np.ndarray) -> None:
    """Jumpers idx to fine tick `target`, one after another (few to step: no thread start-up)."""
    advance_rows(idx, idx.size, target, state, phase, ticks, params, wz, we, wn, wb, dt, medium, coarse, settle,
                 summary, events, current, status, prev, largest_wind_squared(we, wn))


@_jit
def advance_rows(rows: np.ndarray, count: int, target: int, state: np.ndarray, phase: np.ndarray, ticks: np.ndarray,
                 params: np.ndarray, wz: np.ndarray, we: np.ndarray, wn: np.ndarray, wb: np.ndarray, dt: float,
                 medium: int, coarse: int, settle: float, summary: np.ndarray, events: np.ndarray, current: np.ndarray,
                 status: np.ndarray, prev: np.ndarray, w2: float) -> None:
    """Jumpers rows[:count] to fine tick `target`, one after another (w2: ``largest_wind_squared``)."""
    for n in range(count):
        _advance_jumper_inlined(rows[n], target, state, phase, ticks, params, wz, we, wn, wb, dt, medium, coarse,
                                settle, summary, events, current, status, prev, w2)


@compiled(parallel=True, errors="python")
def advance_parallel(target: int, state: np.ndarray, phase: np.ndarray, ticks: np.ndarray, params: np.ndarray,
                     wz: np.ndarray, we: np.ndarray, wn: np.ndarray, wb: np.ndarray, dt: float, medium: int,
                     coarse: int, settle: float, summary: np.ndarray, events: np.ndarray, current: np.ndarray,
                     status: np.ndarray, prev: np.ndarray, idx: np.ndarray) -> None:
    """Jumpers idx to fine tick `target`, spread over the cores (jumpers are independent).

    idx is cut into SHARES contiguous shares, spread over the threads, each stepped by
    ``advance_rows`` (a separate kernel, whose error model is numpy's as the kernel's everywhere:
    an inlined function would take this driver's Python one).
    """
    w2 = largest_wind_squared(we, wn)
    shares = min(SHARES, idx.size)
    for c in numba.prange(shares):
        lo, hi = idx.size * c // shares, idx.size * (c + 1) // shares
        advance_rows(idx[lo:hi], hi - lo, target, state, phase, ticks, params, wz, we, wn, wb, dt, medium, coarse,
                     settle, summary, events, current, status, prev, w2)


#: At least this many jumpers to step in one call use the parallel driver.
PARALLEL_FROM = 64
#: The parallel driver's shares of the jumpers (numba spreads them over its threads).
SHARES = 64
