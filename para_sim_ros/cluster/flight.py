"""The flight and the pair ledger in one compiled loop: `jump`, `plan` and the Monte Carlo's batches.

``run.simulate``'s loop (and the Monte Carlo's, each run on its own sample grid) in compiled
code: the engine's jumpers stepped to the earliest next sample of the runs still flying
(stepping.advance_rows), the view taken over the jumpers in the air or about to exit only
(viewing.view_rows), each due run's sample handed to the ledger (ledger_kernel.take_sample) with its
events since its last one, its next sample set by the sampling rule (viewing.next_sample).
Results are those of the Python loop to the last bit (test_ledger, test_montecarlo).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from para_sim_ros.cluster.ledger import Ledger
from para_sim_ros.cluster.ledger_kernel import LedgerState, take_sample
from para_sim_ros.cluster.sleepers import bounds, fall_asleep, reach_bound, recover_previous, step_end_sample, wake
from para_sim_ros.physics.dynamics import E_PHASE, E_TIME, E_VX, E_X, LANDED, N_STATE, P_EXIT_TIME
from para_sim_ros.physics.engine import TIME_TOL, Engine
from para_sim_ros.physics.jit import compiled, runtime_bool, runtime_int
from para_sim_ros.physics.stepping import OK, advance_rows, largest_wind_squared
from para_sim_ros.physics.viewing import event_order, needs_step, next_sample, view_rows

_jit = compiled(errors="python")
_next_sample = _jit(next_sample)
#: Fine ticks between choices of each run's sweep axis for its sleepers (sleepers.widest_axis): 1 s at 1 ms.
AXIS_TICKS = 1000
#: Runs of at least this many jumpers have sleepers. A long stick keeps hundreds in the air on the
#: medium grid, where sleeping pays; a Monte Carlo batch of 10-jumper sticks samples on the coarse
#: grid once its canopies are open, where every step is new at every sample: sleepers there took
#: the in-process batch from 2,174 to 1,224 jumper-jumps/s.
SLEEP_FROM = 50
#: ... and whose jumpers have at most this many report partners each on average. A sleeper's report
#: pairs are looked at every sample it could wake at: a formation follows every cross-stick pair
#: (a nine-ship's jumper has 144 partners), and its Monte Carlo flew at 1,021 jumper-jumps/s with
#: sleepers, 2,244 without (its jump: 0.68 s either way); a stick reports its neighbours (2 at most).
SLEEP_PARTNERS = 4
#: A tick after every flight (no sleeper's step ends before it).
NO_TICK = 1 << 62


@_jit
def _fly(state: np.ndarray, kphase: np.ndarray, ticks: np.ndarray, params: np.ndarray, lines: np.ndarray,
         wz: np.ndarray, we: np.ndarray, wn: np.ndarray, wb: np.ndarray, dt: float, medium: int, coarse: int,
         settle: float, summary: np.ndarray, events: np.ndarray, current: np.ndarray, status: np.ndarray,
         prev: np.ndarray, phase: np.ndarray, pos: np.ndarray, vel: np.ndarray, ell: np.ndarray,
         direction: np.ndarray, segment: np.ndarray, disc_at: np.ndarray, radius: np.ndarray, busy: np.ndarray,
         parts_key: np.ndarray, limit: int, strict: bool, n: int, next_tick: np.ndarray, active: np.ndarray,
         failed: np.ndarray, st: LedgerState, sleepers: bool) -> tuple[int, int]:
    """Fly R runs of n jumpers to the ground, each sampled on its own grid, the ledger fed at every sample.

    The loop of ``run.simulate`` and of the Monte Carlo's batches in compiled code: at the
    earliest next sample of the runs still flying, the jumpers of the runs sampled then (only
    those: a step never depends on when it is taken) are advanced to it (stepping.advance_rows)
    and those of them awake are viewed (viewing.view_rows), each such run's sample handed to the
    ledger with its events since its last one, then its next sample fixed (every medium step
    while one of its jumpers exits, deploys, inflates or settles, else every coarse step).
    Each run keeps its jumpers in the air or about to exit, and those of them awake: a step
    costs the awake, but where a sleeper's step may end before the sample (cluster/sleepers.py).
    Returns (final tick, first jumper whose state went bad, or -1: strict stops there).
    """
    big_j = state.shape[0]
    runs = next_tick.size
    w2 = largest_wind_squared(we, wn)
    exit_time = params[:, P_EXIT_TIME]
    order = np.argsort(exit_time, kind="mergesort")
    horizon = 2.0 * coarse * dt  # jumpers that exit within this much of now are looked at
    # each run's jumpers in the air or about to exit (lv), and those of them awake (aw), in exit order
    lv, aw = np.empty((runs, n), dtype=np.int64), np.empty((runs, n), dtype=np.int64)
    n_lv, n_aw = np.zeros(runs, dtype=np.int64), np.zeros(runs, dtype=np.int64)
    p_next = 0
    todo = np.empty(big_j, dtype=np.int64)  # the jumpers with steps to take to this tick
    rows = np.empty(big_j, dtype=np.int64)  # the awake of the runs sampled now
    flat = np.empty(big_j, dtype=np.int64)  # the live of the runs sampled now (for the sleepers)
    seen = np.zeros((big_j, 4), dtype=np.bool_)
    new = np.empty((4 * big_j, 2), dtype=np.int64)
    pend = np.empty((4 * big_j, 2), dtype=np.int64)
    n_pend = runtime_int(0)  # not 0: a literal would have numba compile each callee for it too (jit.runtime_int)
    landed = np.zeros(runs, dtype=np.int64)
    bad = np.zeros(runs, dtype=np.bool_)
    due = np.zeros(runs, dtype=np.bool_)
    # the sleepers (cluster/sleepers.py): only where every coarse step starts on a sample of every run
    sleeping = sleepers and coarse > medium and coarse % medium == 0
    asleep, near = st.asleep, st.near
    probe = np.zeros((big_j, 3))
    rho, rho_tick, fresh = np.zeros(big_j), np.full(big_j, -1, dtype=np.int64), np.zeros(big_j, dtype=np.bool_)
    cap = reach_bound(params, lines)
    woken = np.empty(big_j, dtype=np.int64)  # the woken now
    fresh_list = np.empty(big_j, dtype=np.int64)
    run_sleepers, run_widest, axes = np.zeros(runs, dtype=np.int64), np.zeros(runs), np.full(runs, -1, dtype=np.int64)
    # each run's index of its sleepers for the sweep: keys and jumpers from r·n on, their count, its axis
    sl_key, sl_idx = np.empty(big_j), np.empty(big_j, dtype=np.int64)
    sl_count, sl_axis = np.zeros(runs, dtype=np.int64), np.full(runs, -1, dtype=np.int64)
    # per run: its sleepers looked at again at its next sample (one stepped, or fell asleep), and a
    # tick no sleeper's step ends before (its sleepers need no step to a sample up to it)
    recheck, sleep_min = np.zeros(runs, dtype=np.bool_), np.full(runs, NO_TICK, dtype=np.int64)
    # per run: its next sample on the medium grid (its jumpers may fall asleep), its sleepers all woken
    # at its next sample (on the coarse grid, where every sleeper's step is new at every sample)
    medium_next, wake_all = np.zeros(runs, dtype=np.bool_), np.zeros(runs, dtype=np.bool_)
    pick = np.zeros(runs, dtype=np.bool_)  # the runs whose lists are gathered (_gather)
    retry = np.zeros(big_j, dtype=np.int64)  # per jumper: no sleep before this tick (sleepers.fall_asleep)
    was_phase, was_pos, was_vel = np.empty(big_j, dtype=np.int64), np.empty((big_j, 3)), np.empty((big_j, 3))
    was_ell, was_dir, was_busy = np.empty(big_j), np.empty((big_j, 3)), np.empty(big_j, dtype=np.bool_)
    was_seg, was_disc, was_rad = np.empty(big_j), np.empty(big_j), np.empty(big_j)
    was_key, was_new = np.full(big_j, -1, dtype=np.int64), np.empty((4 * big_j, 2), dtype=np.int64)
    target, tick = runtime_int(0), runtime_int(0)
    stamp = 0.0
    while True:
        t = target * dt
        tick = target
        while p_next < big_j and exit_time[order[p_next]] <= t + horizon:
            j = order[p_next]
            p_next += 1
            r = j // n
            if active[r]:
                lv[r, n_lv[r]], aw[r, n_aw[r]] = j, j
                n_lv[r] += 1
                n_aw[r] += 1
        # the runs sampled now; their jumpers with steps to take (a sleeper only where its step may end before)
        m_todo = runtime_int(0)
        for r in range(runs):
            due[r] = active[r] and next_tick[r] == tick
            if not due[r]:
                continue
            every = sleep_min[r] < tick
            src = lv if every else aw
            for q in range(n_lv[r] if every else n_aw[r]):
                j = src[r, q]
                if needs_step(j, target, dt, ticks, kphase, exit_time):
                    todo[m_todo] = j
                    m_todo += 1
                    if asleep[j]:  # its step ends at its run's last sample: keep that sample for the ledger
                        recheck[r] = True
                        step_end_sample(j, state, params, wz, we, wn, wb, st.prev_pos, st.prev_vel, st.prev_phase)
        advance_rows(todo, m_todo, target, state, kphase, ticks, params, wz, we, wn, wb, dt, medium, coarse, settle,
                     summary, events, current, status, prev, w2)
        for q in range(m_todo):
            j = todo[q]
            if status[j] != OK:
                bad[j // n] = True
                if strict:
                    asleep[:] = False
                    return target, j
        # a sleeper of a run sampled now wakes where its bound no longer holds, else its bound is taken
        n_woken, n_fresh = runtime_int(0), runtime_int(0)
        if tick % AXIS_TICKS == 0:
            axes[:] = -1  # each run's sweep axis chosen anew now and then (the stick turns with the wind)
        if sleeping:
            for r in range(runs):
                pick[r] = due[r] and recheck[r]
                if pick[r]:
                    recheck[r] = False
                    run_sleepers[r], run_widest[r], sleep_min[r] = 0, 0.0, NO_TICK
            m_flat = _gather(lv, n_lv, pick, flat)
            if m_flat:
                n_fresh, n_woken = bounds(n, due, flat[:m_flat], asleep, dt, coarse, kphase, status, ticks, prev,
                                          state, params, wz, we, wn, wb, rho, rho_tick, probe, fresh, run_sleepers,
                                          run_widest, sleep_min, wake_all, fresh_list, woken)
                _add_awake(woken[:n_woken], n, aw, n_aw)
        m_rows = _gather(aw, n_aw, due, rows)
        count = view_rows(rows[:m_rows], t, TIME_TOL, dt, coarse * dt, settle, state, kphase, ticks, params, lines,
                          wz, we, wn, wb, summary, events, prev, current, seen, phase, pos, vel, ell,
                          direction, segment, disc_at, radius, busy, parts_key, new)
        for q in range(count):
            pend[n_pend] = new[q]
            n_pend += 1
        if sleeping:
            for r in range(runs):
                pick[r] = due[r] and run_sleepers[r] > 0
            m_flat = _gather(lv, n_lv, pick, flat)
            more = runtime_int(0)
            if m_flat:
                more = wake(t, TIME_TOL, n, due, flat[:m_flat], rows[:m_rows], fresh_list[:n_fresh], asleep, rho,
                            fresh, run_sleepers, run_widest, cap, pos, phase, segment, radius, events, pend, n_pend,
                            st.prev_t, st.reach, st.rep_a, st.rep_b, st.rep_ptr, st.rep_idx, st.dsep, st.cl,
                            st.cl_range, st.closest, probe, axes, sl_key, sl_idx, sl_count, sl_axis, woken[n_woken:])
            for q in range(n_fresh):
                fresh[fresh_list[q]] = False  # its bound is looked at: a sleeper as it was from now on
            if more:
                count = view_rows(woken[n_woken:n_woken + more], t, TIME_TOL, dt, coarse * dt, settle, state, kphase,
                                  ticks, params, lines, wz, we, wn, wb, summary, events, prev, current, seen,
                                  phase, pos, vel, ell, direction, segment, disc_at, radius, busy, parts_key, new)
                for q in range(count):
                    pend[n_pend] = new[q]
                    n_pend += 1
                _add_awake(woken[n_woken:n_woken + more], n, aw, n_aw)
            n_woken += more
            for q in range(n_woken):  # the ledger's previous sample of each, taken anew
                j = woken[q]
                t_was = st.prev_t[j // n]
                if math.isnan(t_was) or prev[j, N_STATE] > t_was + TIME_TOL:
                    continue  # stepped since that sample, which was kept before its step (step_end_sample)
                view_rows(woken[q:q + 1], t_was, TIME_TOL, dt, coarse * dt, settle, state, kphase, ticks, params,
                          lines, wz, we, wn, wb, summary, events, prev, current, seen, was_phase, was_pos,
                          was_vel, was_ell, was_dir, was_seg, was_disc, was_rad, was_busy, was_key, was_new)
                recover_previous(j, was_pos, was_vel, was_phase, st.prev_pos, st.prev_vel, st.prev_phase)
        # the events of this sample (only the runs sampled now were viewed), in the ledger's order
        m = n_pend
        js, slots = pend[:m, 0].copy(), pend[:m, 1].copy()
        n_pend = runtime_int(0)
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
        take_sample(t, stamp, n, due, pos, vel, phase, runtime_bool(True), direction, segment, disc_at, radius, ev_j,
                    ev_ph, ev_t, ev_pos, ev_vel, st)
        # each run sampled: whether its next sample is on the medium grid (one of its awake in the air is busy;
        # a sleeper never is)
        for r in range(runs):
            medium_next[r] = False
            if due[r]:
                for q in range(n_aw[r]):
                    j = aw[r, q]
                    medium_next[r] = medium_next[r] or (busy[j] and phase[j] != LANDED)
        if sleeping:
            # only where the run samples next on the medium grid: on the coarse one every sleeper's step
            # is new at every sample, and its bookkeeping outweighs the view it saves
            m_rows = _gather(aw, n_aw, due, rows)
            fall_asleep(stamp, n, medium_next, rows[:m_rows], dt, coarse, kphase, ticks, prev, status, phase, busy,
                        near, pos, vel, probe, rho, cap, st.rep_a, st.rep_b, st.rep_ptr, st.rep_idx, st.dsep, st.cl,
                        st.cl_range, tick, retry, asleep, rho_tick)
        # the runs sampled: those landed (their view is final) leave, those fallen asleep leave the awake;
        # each run finished or its next sample fixed
        any_active = False
        for r in range(runs):
            if due[r]:
                keep, gone = 0, 0
                for q in range(n_aw[r]):
                    j = aw[r, q]
                    if phase[j] == LANDED:
                        gone += 1
                    elif asleep[j]:
                        recheck[r] = True
                        sleep_min[r] = min(sleep_min[r], ticks[j])
                    else:
                        aw[r, keep] = j
                        keep += 1
                n_aw[r] = keep
                if gone:
                    landed[r] += gone
                    keep = 0
                    for q in range(n_lv[r]):
                        j = lv[r, q]
                        if asleep[j] or phase[j] != LANDED:
                            lv[r, keep] = j
                            keep += 1
                    n_lv[r] = keep
                fin = landed[r] == n or bad[r] or tick >= limit
                wake_all[r] = sleeping and not medium_next[r] and run_sleepers[r] > 0
                recheck[r] = recheck[r] or wake_all[r]
                failed[r] = failed[r] or (fin and bad[r])
                if fin:
                    active[r] = False
                else:
                    next_tick[r] = _next_sample(tick, medium_next[r], medium, coarse, limit)
            any_active = any_active or active[r]
        if not any_active:
            break
        target = limit
        for r in range(runs):
            if active[r]:
                target = min(target, next_tick[r])
    asleep[:] = False  # the ledger looks at every jumper again after the flight
    return tick, -1


@_jit
def _gather(lists: np.ndarray, counts: np.ndarray, take: np.ndarray, out: np.ndarray) -> int:
    """The lists (R, n) of the runs `take` (R,) one after another into out, each counts[r] long; returns how many."""
    m = 0
    for r in range(take.size):
        if take[r]:
            out[m:m + counts[r]] = lists[r, :counts[r]]
            m += counts[r]
    return m


@_jit
def _add_awake(idx: np.ndarray, n: int, aw: np.ndarray, n_aw: np.ndarray) -> None:
    """Append the jumpers idx (just woken) to their runs' awake."""
    for q in range(idx.size):
        j = idx[q]
        aw[j // n, n_aw[j // n]] = j
        n_aw[j // n] += 1


def sleepy(ledger: Ledger, *, sleep_from: int = SLEEP_FROM) -> bool:
    """Whether the ledger's runs fly with sleepers: at least sleep_from jumpers, at most SLEEP_PARTNERS each."""
    return ledger.n >= sleep_from and 2 * ledger.rep_a.size <= SLEEP_PARTNERS * ledger.runs * ledger.n


def fly(ledger: Ledger, engine: Engine, *, t_max: float, strict: bool = True,
        sleep_from: int = SLEEP_FROM) -> np.ndarray:
    """Fly the engine's R runs to the ground (or t_max, s) with the ledger fed at every sample.

    The engine holds the ledger's systems (R runs of N); each run is sampled on its own grid,
    so a run's results do not depend on the batch it flies in. Afterwards the engine is at the
    last sample, its events collected. Returns (R,) whether each run failed (a state that
    stopped being finite or plausible: with strict the engine's NumericalError is raised instead).
    sleep_from: runs of at least this many jumpers have sleepers (cluster/sleepers.py; the
    results are the same either way), if they report few pairs (SLEEP_PARTNERS).
    """
    limit = round(t_max / engine.dt)
    next_tick = np.zeros(ledger.runs, dtype=np.int64)
    active = np.ones(ledger.runs, dtype=np.bool_)
    failed = np.zeros(ledger.runs, dtype=np.bool_)
    kernel: Callable[..., tuple[int, int]] = _fly  # the engine's arrays come as one tuple
    tick, bad = kernel(*engine.kernel_arrays(), limit, strict, ledger.n, next_tick, active, failed, ledger.state,
                       sleepy(ledger, sleep_from=sleep_from))
    engine.adopt(tick)
    if bad >= 0:
        raise engine.numerical_error(int(bad))
    return failed
