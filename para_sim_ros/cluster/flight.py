"""The flight and the pair ledger in one compiled loop: `jump`, `plan` and the Monte Carlo's batches.

``run.simulate``'s loop (and the Monte Carlo's, each run on its own sample grid) in compiled
code: the engine's jumpers stepped to the earliest next sample of the runs still flying
(stepping.advance_rows), the view taken over the jumpers in the air or about to exit only
(viewing.view_rows), each due run's sample handed to the ledger (ledger_kernel.take_sample) with its
events since its last one, its next sample set by the sampling rule (viewing.next_sample).
Results are those of the Python loop to the last bit (test_ledger, test_montecarlo).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from para_sim_ros.cluster.ledger import Ledger
from para_sim_ros.cluster.ledger_kernel import LedgerState, take_sample
from para_sim_ros.physics.dynamics import C_CA, E_PHASE, E_TIME, E_VX, E_X, LANDED, P_EXIT_TIME
from para_sim_ros.physics.engine import TIME_TOL, Engine
from para_sim_ros.physics.jit import compiled
from para_sim_ros.physics.stepping import OK, advance_rows, largest_wind_squared
from para_sim_ros.physics.viewing import event_order, needs_step, next_sample, view_rows

_jit = compiled(errors="python")
_next_sample = _jit(next_sample)


@_jit
def _fly(state: np.ndarray, kphase: np.ndarray, ticks: np.ndarray, params: np.ndarray, lines: np.ndarray,
         wz: np.ndarray, we: np.ndarray, wn: np.ndarray, wb: np.ndarray, dt: float, medium: int, coarse: int,
         settle: float, summary: np.ndarray, events: np.ndarray, current: np.ndarray, status: np.ndarray,
         prev: np.ndarray, phase: np.ndarray, pos: np.ndarray, vel: np.ndarray, ell: np.ndarray,
         direction: np.ndarray, segment: np.ndarray, disc_at: np.ndarray, radius: np.ndarray, busy: np.ndarray,
         parts_key: np.ndarray, limit: int, strict: bool, n: int, next_tick: np.ndarray, active: np.ndarray,
         failed: np.ndarray, st: LedgerState) -> tuple[int, int]:
    """Fly R runs of n jumpers to the ground, each sampled on its own grid, the ledger fed at every sample.

    The loop of ``run.simulate`` and of the Monte Carlo's batches in compiled code: the engine
    advanced to the earliest next sample of the runs still flying (stepping.advance_rows), the
    view taken over the jumpers in the air or about to exit only (viewing.view_rows), each due
    run's sample handed to the ledger with its events since its last one, then its next sample
    fixed (every medium step while one of its jumpers exits, deploys, inflates or settles, else
    every coarse step). Returns (final tick, first jumper whose state went bad, or -1: strict
    stops there).
    """
    big_j = state.shape[0]
    runs = next_tick.size
    w2 = largest_wind_squared(we, wn)
    exit_time = params[:, P_EXIT_TIME]
    order = np.argsort(exit_time, kind="mergesort")
    horizon = 2.0 * coarse * dt  # jumpers that exit within this much of now are looked at
    live = np.empty(big_j, dtype=np.int64)
    todo = np.empty(big_j, dtype=np.int64)  # the live jumpers with steps to take to this tick
    n_live, p_next = 0, 0
    seen = np.zeros((big_j, 4), dtype=np.bool_)
    new = np.empty((4 * big_j, 2), dtype=np.int64)
    pend = np.empty((4 * big_j, 2), dtype=np.int64)
    n_pend = 0
    landed = np.zeros(runs, dtype=np.int64)
    bad = np.zeros(runs, dtype=np.bool_)
    run_busy = np.zeros(runs, dtype=np.bool_)
    due = np.zeros(runs, dtype=np.bool_)
    target, tick = 0, 0
    stamp = 0.0
    while True:
        t = target * dt
        while p_next < big_j and exit_time[order[p_next]] <= t + horizon:
            j = order[p_next]
            p_next += 1
            if active[j // n]:
                live[n_live] = j
                n_live += 1
        m_todo = 0
        for q in range(n_live):
            j = live[q]
            if needs_step(j, target, dt, ticks, kphase, exit_time):
                todo[m_todo] = j
                m_todo += 1
        advance_rows(todo, m_todo, target, state, kphase, ticks, params, wz, we, wn, wb, dt, medium, coarse, settle,
                     summary, events, current, status, prev, w2)
        for q in range(m_todo):
            j = todo[q]
            if status[j] != OK:
                bad[j // n] = True
                if strict:
                    return target, j
        tick = target
        count = view_rows(live[:n_live], t, TIME_TOL, dt, coarse * dt, settle, state, kphase, ticks, params, lines,
                          wz, we, wn, wb, summary, events, prev, current[:, C_CA], seen, phase, pos, vel, ell,
                          direction, segment, disc_at, radius, busy, parts_key, new)
        for q in range(count):
            pend[n_pend] = new[q]
            n_pend += 1
        # the runs' samples at this tick
        any_due = False
        for r in range(runs):
            due[r] = active[r] and next_tick[r] == tick
            any_due = any_due or due[r]
        if any_due:
            keep, m = 0, 0
            take = np.empty(n_pend, dtype=np.int64)
            for q in range(n_pend):
                if due[pend[q, 0] // n]:
                    take[m] = q
                    m += 1
            js, slots = pend[take[:m], 0].copy(), pend[take[:m], 1].copy()
            for q in range(n_pend):
                if not due[pend[q, 0] // n]:
                    pend[keep] = pend[q]
                    keep += 1
            n_pend = keep
            o = event_order(js, slots, events)
            js, slots = js[o], slots[o]
            ev_j, ev_ph = js.copy(), np.empty(m, dtype=np.int64)
            ev_t, ev_pos, ev_vel = np.empty(m), np.empty((m, 3)), np.empty((m, 3))
            for q in range(m):
                e = events[js[q], slots[q]]
                ev_ph[q], ev_t[q] = int(e[E_PHASE]), e[E_TIME]
                for c in range(3):
                    ev_pos[q, c], ev_vel[q, c] = e[E_X + c], e[E_VX + c]
            stamp += 1.0
            take_sample(t, stamp, n, due, pos, vel, phase, True, direction, segment, disc_at, radius, ev_j, ev_ph, ev_t,
                    ev_pos, ev_vel, st)
        # retire the jumpers that have landed (their view is final) and those of finished runs
        run_busy[:] = False
        keep = 0
        for q in range(n_live):
            j = live[q]
            r = j // n
            if phase[j] == LANDED:
                landed[r] += 1
                continue
            run_busy[r] = run_busy[r] or busy[j]
            live[keep] = j
            keep += 1
        n_live = keep
        any_active = False
        for r in range(runs):
            if due[r]:
                fin = landed[r] == n or bad[r] or tick >= limit
                failed[r] = failed[r] or (fin and bad[r])
                if fin:
                    active[r] = False
                else:
                    next_tick[r] = _next_sample(tick, run_busy[r], medium, coarse, limit)
            any_active = any_active or active[r]
        if not any_active:
            break
        if any_due:  # a finished run's jumpers are no longer stepped
            keep = 0
            for q in range(n_live):
                if active[live[q] // n]:
                    live[keep] = live[q]
                    keep += 1
            n_live = keep
        target = limit
        for r in range(runs):
            if active[r]:
                target = min(target, next_tick[r])
    return tick, -1


def fly(ledger: Ledger, engine: Engine, *, t_max: float, strict: bool = True) -> np.ndarray:
    """Fly the engine's R runs to the ground (or t_max, s) with the ledger fed at every sample.

    The engine holds the ledger's systems (R runs of N); each run is sampled on its own grid,
    so a run's results do not depend on the batch it flies in. Afterwards the engine is at the
    last sample, its events collected. Returns (R,) whether each run failed (a state that
    stopped being finite or plausible: with strict the engine's NumericalError is raised instead).
    """
    limit = round(t_max / engine.dt)
    next_tick = np.zeros(ledger.runs, dtype=np.int64)
    active = np.ones(ledger.runs, dtype=np.bool_)
    failed = np.zeros(ledger.runs, dtype=np.bool_)
    kernel: Callable[..., tuple[int, int]] = _fly  # the engine's arrays come as one tuple
    tick, bad = kernel(*engine.kernel_arrays(), limit, strict, ledger.n, next_tick, active, failed, ledger.state)
    engine.adopt(tick)
    if bad >= 0:
        raise engine.numerical_error(int(bad))
    return failed
