"""The compiled view: every jumper's state at the engine's time, as samplers and nodes read it.

Each jumper steps on its own grid, so the state at a tick t lies inside its last step: it is
the cubic Hermite between the step's two ends (position and ground velocity), the step's
events as exact knots (at line stretch the merge changes the speed, not the direction). The
same pass gives the phase at t, the path direction, the parts the clearance draws
(``canopy.trailing_parts``), whether each jumper is busy (exits, deploys, inflates or settles
within a horizon) and the events not yet handed out. One call per sample, O(N) in compiled
code (the numpy form it replaced cost 0.4 ms a sample at 1,000 jumpers).
"""

from __future__ import annotations

import math

import numpy as np

from para_sim_ros.physics import canopy
from para_sim_ros.physics.dynamics import (
    ABOARD,
    C_CA,
    DEPLOYING,
    DESCENDING,
    E_PHASE,
    E_SPEED,
    E_TIME,
    E_VX,
    E_X,
    E_Z,
    ELL,
    EV_LANDED,
    EV_STRETCH,
    INFLATING,
    LANDED,
    N_STATE,
    P_CA0,
    P_D0,
    P_DP_RATIO,
    P_EXIT_TIME,
    P_GX,
    P_GY,
    P_LENGTH,
    P_UX0,
    P_UY0,
    P_WIND,
    P_X0,
    P_Y0,
    P_Z0,
    S_TFI,
    S_TLAND,
    S_V2,
    UX,
    UZ,
    X,
    wind_at,
)
from para_sim_ros.physics.interpolation import hermite_row
from para_sim_ros.physics.jit import compiled
from para_sim_ros.physics.stepping import EXIT_TOL

_jit = compiled()
#: The per-jumper kernels allocate nothing: no reference counts (physics/jit.py).
_kernel = compiled(refcounts=False)
#: The view's per-jumper helpers, compiled into it rather than called (physics/jit.py).
_inlined = compiled(refcounts=False, inline=True)
_parts_behind = _inlined(canopy.parts_behind)


@_inlined
def ground_velocity(x: np.ndarray, j: int, p: np.ndarray, wz: np.ndarray, we: np.ndarray,
            wn: np.ndarray, wb: np.ndarray) -> tuple[float, float, float, float, float]:
    """Ground velocity of row j of a state array, and the wind in it (east, north), m/s.

    Air-relative plus the wind of the jumper's table at its height.
    """
    e, n, _, _ = wind_at(x[j, X + 2], wz, we, wn, wb, int(p[P_WIND]))
    return x[j, UX] + e, x[j, UX + 1] + n, x[j, UZ], e, n


@_jit
def view_rows(rows: np.ndarray, t: float, tol: float, dt: float, horizon: float, settle: float, state: np.ndarray,
              kphase: np.ndarray, ticks: np.ndarray, params: np.ndarray, lines: np.ndarray, wz: np.ndarray,
              we: np.ndarray, wn: np.ndarray, wb: np.ndarray, summary: np.ndarray, events: np.ndarray,
              prev: np.ndarray, current: np.ndarray, seen: np.ndarray, phase: np.ndarray, pos: np.ndarray,
              vel: np.ndarray, ell: np.ndarray, direction: np.ndarray, segment: np.ndarray, disc_at: np.ndarray,
              radius: np.ndarray, busy: np.ndarray, parts_key: np.ndarray, new: np.ndarray) -> int:
    """Fill the outputs of jumpers `rows` at time t (s); returns how many (jumper, slot) rows of `new` it wrote.

    phase (N,), pos/vel (N, 3) m and m/s over the ground, ell (N,) deployed length m, direction
    (N, 3) unit air-relative path (the track aboard, the touchdown path landed), segment/disc_at/
    radius (N,) m (canopy.trailing_parts), busy (N,) within `horizon` s; current (N, k) the
    kernel's current values (the canopy's drag area at C_CA: the whole array is passed, whose
    type never changes, where its column's layout would); `new` (4N, 2) gets the
    events at or before t not yet marked in `seen` (which it marks). parts_key (N,) int64, -1
    to start with: the (own tick, phase) at which each jumper's segment, disc_at and radius
    were last computed (they change only with a step or a phase, but while deploying). Rows
    are read by index throughout (no array view: the view runs once per jumper and sample).
    """
    return _view(rows, t, tol, dt, horizon, settle, state, kphase, ticks, params, lines, wz, we, wn, wb, summary,
                 events, prev, current, seen, phase, pos, vel, ell, direction, segment, disc_at, radius, busy,
                 parts_key, new, np.empty(10), np.empty((10, 3)), np.empty((10, 3)))


@_kernel
def _view(rows: np.ndarray, t: float, tol: float, dt: float, horizon: float, settle: float, state: np.ndarray,
          kphase: np.ndarray, ticks: np.ndarray, params: np.ndarray, lines: np.ndarray, wz: np.ndarray,
          we: np.ndarray, wn: np.ndarray, wb: np.ndarray, summary: np.ndarray, events: np.ndarray, prev: np.ndarray,
          current: np.ndarray, seen: np.ndarray, phase: np.ndarray, pos: np.ndarray, vel: np.ndarray,
          ell: np.ndarray, direction: np.ndarray, segment: np.ndarray, disc_at: np.ndarray, radius: np.ndarray,
          busy: np.ndarray, parts_key: np.ndarray, new: np.ndarray, knot_t: np.ndarray, knot_p: np.ndarray,
          knot_v: np.ndarray) -> int:
    """``view_rows`` with its knot buffers given (10,), (10, 3), (10, 3): it allocates nothing, counts no references.

    Two passes over the rows, the positions then the paths and parts: each jumper's chain of
    dependent arithmetic (divisions and square roots) is shorter, so the processor overlaps
    more jumpers. Between the passes a jumper's direction row holds its wind (east, north)
    and whether its position was interpolated inside its step.
    """
    n_new = 0
    for row in range(rows.size):
        j = rows[row]
        p = params[j]
        ph = ABOARD
        for slot in range(4):
            te = events[j, slot, E_TIME]
            if te <= t + tol:
                ph = max(ph, int(events[j, slot, E_PHASE]))
                if not seen[j, slot]:
                    seen[j, slot] = True
                    new[n_new, 0], new[n_new, 1] = j, slot
                    n_new += 1
        phase[j] = ph
        ell[j] = state[j, ELL]
        w_e, w_n, t1 = 0.0, 0.0, 0.0  # in the air: the wind at pos, the end of the jumper's step (s)
        if ph == ABOARD:
            pos[j, 0], pos[j, 1], pos[j, 2] = p[P_X0] + p[P_GX] * t, p[P_Y0] + p[P_GY] * t, p[P_Z0]
            vel[j, 0], vel[j, 1], vel[j, 2] = p[P_GX], p[P_GY], 0.0
        elif ph == LANDED:
            pos[j, 0], pos[j, 1], pos[j, 2] = events[j, EV_LANDED, E_X], events[j, EV_LANDED, E_X + 1], 0.0
            vel[j, 0], vel[j, 1], vel[j, 2] = 0.0, 0.0, 0.0
        else:
            for c in range(3):
                pos[j, c] = state[j, X + c]
            # at the step's end
            vel[j, 0], vel[j, 1], vel[j, 2], w_e, w_n = ground_velocity(state, j, p, wz, we, wn, wb)
            t1 = summary[j, S_TLAND] if kphase[j] == LANDED else ticks[j] * dt
            if t1 > t + tol:
                t0 = prev[j, N_STATE]
                inside = False
                for slot in range(4):
                    te = events[j, slot, E_TIME]
                    if te > t0 + tol and te <= t1 + tol:
                        inside = True
                knot_t[0] = t0  # the step's start, the first knot
                knot_v[0, 0], knot_v[0, 1], knot_v[0, 2], _, _ = ground_velocity(prev, j, p, wz, we, wn, wb)
                for c in range(3):
                    knot_p[0, c] = prev[j, X + c]
                if not inside:
                    f = (t - t0) / (t1 - t0)
                    ell[j] = prev[j, ELL] + f * (state[j, ELL] - prev[j, ELL])
                    hermite_row(t, t0, knot_p, knot_v, 0, t1, pos, vel, j, pos, vel, j)
                else:
                    m = 1
                    for slot in range(4):
                        te = events[j, slot, E_TIME]
                        if not (knot_t[0] + tol < te <= t1 + tol):
                            continue
                        for q in (m, m + 1):
                            knot_t[q] = te
                            for c in range(3):
                                knot_p[q, c], knot_v[q, c] = events[j, slot, E_X + c], events[j, slot, E_VX + c]
                        m += 1
                        if slot == EV_STRETCH:  # the merge changes the speed, not the direction
                            e, nn, _, _ = wind_at(events[j, slot, E_Z], wz, we, wn, wb, int(p[P_WIND]))
                            k = summary[j, S_V2] / events[j, slot, E_SPEED]
                            knot_v[m, 0] = (knot_v[m, 0] - e) * k + e
                            knot_v[m, 1] = (knot_v[m, 1] - nn) * k + nn
                            knot_v[m, 2] = (knot_v[m, 2] - 0.0) * k + 0.0
                        m += 1
                    knot_t[m] = t1
                    for c in range(3):
                        knot_p[m, c], knot_v[m, c] = pos[j, c], vel[j, c]
                    i = 0
                    for q in range(m):
                        if knot_t[q] <= t + tol:
                            i = q
                    hermite_row(t, knot_t[i], knot_p, knot_v, i, knot_t[i + 1], knot_p, knot_v, i + 1, pos, vel, j)
        direction[j, 0], direction[j, 1], direction[j, 2] = w_e, w_n, (1.0 if t1 > t + tol else 0.0)
    for row in range(rows.size):  # the air-relative path and the parts along it
        j = rows[row]
        p = params[j]
        ph = phase[j]
        if ph == ABOARD:
            ax, ay, az = p[P_UX0], p[P_UY0], 0.0
        elif ph == LANDED:
            ax, ay, az = state[j, UX], state[j, UX + 1], state[j, UZ]
        else:
            w_e, w_n = direction[j, 0], direction[j, 1]
            if direction[j, 2] > 0.0:  # interpolated inside the step: the wind at the new height
                w_e, w_n, _, _ = wind_at(pos[j, 2], wz, we, wn, wb, int(p[P_WIND]))
            ax, ay, az = vel[j, 0] - w_e, vel[j, 1] - w_n, vel[j, 2]
        norm = max(math.sqrt(ax * ax + ay * ay + az * az), 1e-300)
        direction[j, 0], direction[j, 1], direction[j, 2] = ax / norm, ay / norm, az / norm
        busy[j] = (ph == DEPLOYING or ph == INFLATING or (ph == DESCENDING and t < summary[j, S_TFI] + settle)
                   or (ph == ABOARD and p[P_EXIT_TIME] <= t + horizon))
        key = ticks[j] * (LANDED + 1) + ph
        if ph != DEPLOYING and parts_key[j] == key:
            continue  # the same opening (the drag area at its step's end), no line paying out
        parts_key[j] = key
        flying = ph == INFLATING or ph == DESCENDING
        opened = math.sqrt(min(max(current[j, C_CA] / p[P_CA0], 0.0), 1.0)) if flying else np.nan
        segment[j], disc_at[j], radius[j] = _parts_behind(opened, ell[j] if ph == DEPLOYING else 0.0, lines[j],
                                                          p[P_LENGTH], 0.5 * p[P_DP_RATIO] * p[P_D0])
    return n_new


@_inlined
def needs_step(j: int, target: int, dt: float, ticks: np.ndarray, kphase: np.ndarray, exit_time: np.ndarray) -> bool:
    """Whether jumper j has steps to take to reach fine tick `target`.

    In the air: behind it. Aboard: once its exit tick (stepping._advance_jumper's rule) is
    reached; before, the view places it with the aircraft, so a long stick's waiting jumpers
    cost nothing per sample. Landed: never.
    """
    if kphase[j] == ABOARD:
        return int(math.floor((exit_time[j] + EXIT_TOL) / dt)) <= target
    return bool(ticks[j] < target and kphase[j] != LANDED)


@_jit
def due(target: int, t: float, dt: float, ticks: np.ndarray, kphase: np.ndarray,
        exit_time: np.ndarray) -> tuple[np.ndarray, int]:
    """Jumpers to step to fine tick `target` (``needs_step``), and how many of them fly by t."""
    idx = np.empty(ticks.size, dtype=np.int64)
    m, flying = 0, 0
    for j in range(ticks.size):
        if needs_step(j, target, dt, ticks, kphase, exit_time):
            idx[m] = j
            m += 1
            if kphase[j] != ABOARD or exit_time[j] <= t:
                flying += 1
    return idx[:m], flying


def next_sample(tick: int, busy: bool, medium: int, coarse: int, limit: int) -> int:
    """The fine tick of a run's next sample (at most `limit`): the sampling rule.

    The next multiple of the medium step while the run is busy (one of its jumpers exits,
    deploys, inflates or settles), of the coarse step otherwise. Every such tick is a multiple
    of every jumper's own step, so sampling never changes a result. Plain integer arithmetic:
    Python (``run.simulate``) and the compiled flight alike.
    """
    step = medium if busy else coarse
    return min((tick // step + 1) * step, limit)


@_jit
def event_order(js: np.ndarray, slots: np.ndarray, events: np.ndarray) -> np.ndarray:
    """The order in which (jumper, slot) events are handed out: by time, then jumper, then phase."""
    m = js.size
    t, ph = np.empty(m), np.empty(m)
    for q in range(m):
        t[q], ph[q] = events[js[q], slots[q], E_TIME], events[js[q], slots[q], E_PHASE]
    o = np.argsort(ph, kind="mergesort")
    o = o[np.argsort(js[o], kind="mergesort")]
    return o[np.argsort(t[o], kind="mergesort")]
