"""Settled jumpers far from everyone, not looked at every sample: the compiled flight's sleepers (issue 17).

A long stick spends most of its samples on jumpers in steady descent, tens of metres from
anyone, whose view and pair arithmetic change nothing: at 1,000 jumpers the flight viewed ~600
of them at each of ~20,000 samples. A jumper *sleeps* (is neither viewed nor given to the
ledger) while a bound proves that looking at it could change no result; the results are those of
flying with every jumper looked at, to the bit (test_ledger flies both ways).

The bound. Within a step from (p0, v0) at t0 to (p1, v1) at t1 (ground velocities, h = t1 − t0)
the view's cubic Hermite p(s) − p0 = (s³ − 2s² + s)·h·v0 + (3s² − 2s³)·(p1 − p0) + (s³ − s²)·h·v1,
and on s ∈ [0, 1] |s³ − 2s² + s| ≤ 4/27, 0 ≤ 3s² − 2s³ ≤ 1, |s³ − s²| ≤ 4/27: every point of the
step lies within ρ = |p1 − p0| + (4/27)·h·(|v0| + |v1|) of its start p0 (``step_bound``; ~3 m for
a 0.5 s step at 5 m/s). A sleeper is measured by its step's start and ρ: two canopies descending
side by side stay as far apart as their steps' starts say, however long they sleep.

Asleep only (``fall_asleep``): descending past its settling time in the view and the kernel (no
event left in its step but its landing, which wakes it), its current step the coarse one, no
pair of it within the run's largest Eq. 6 distance at its last sample (so no span of it open),
its report partners past line stretch (their critical instant taken). Woken (``wake``), at a
sample of its run, when:

- its state leaves what the bound covers: a step that is not the coarse one, its landing, a bad state;
- a pair of it may come within the run's largest Eq. 6 distance: a sweep over every airborne
  jumper at its exact position or its step's start, out to that distance plus twice the largest ρ
  (cluster/sleep_sweep.py);
- a report pair of it may come closer than its closest approach so far, or its parts within
  reach of its smallest clearance so far (the largest parts a canopy can have: ``reach_bound``);
- a jumper of its run exits between two samples, and it may be within the run's reach of the
  exit or nearer than the run's closest approach so far, or (a report pair of the one who left)
  nearer than that pair's (the ledger measures every airborne jumper at that instant from both
  samples, and passes over a sleeper: it could change nothing there).

Woken at a sample, a jumper is viewed there, and its previous sample's position and velocity,
which the ledger reads (a span's start, an exit instant), are the ledger's again. A sleeper's
coarse step ends on a sample of every run (the coarse step is a multiple of the medium one, and
every run samples every multiple of the coarse step), so that sample is either inside the step
it is in now (``recover_previous``: a view at that time) or the end of the step it took since,
kept just before it stepped (``step_end_sample``: it may have taken several shorter steps since).
Flags are cleared when the flight ends.
"""

from __future__ import annotations

import math

import numpy as np

from para_sim_ros.cluster import clearance
from para_sim_ros.cluster.sleep_sweep import ROOM_ABS, ROOM_REL, by_run, gap, sweep_run, wake_both
from para_sim_ros.physics.dynamics import (
    ABOARD,
    DESCENDING,
    E_TIME,
    E_X,
    EV_EXIT,
    LANDED,
    N_STATE,
    P_D0,
    P_DP_RATIO,
    P_LENGTH,
    X,
)
from para_sim_ros.physics.jit import compiled, runtime_int
from para_sim_ros.physics.stepping import OK
from para_sim_ros.physics.viewing import ground_velocity

_jit = compiled(errors="python")
_kernel = compiled(refcounts=False, errors="python")
#: numpy's error model, as the view's ground velocity it compiles in has (physics/jit.py).
_numpy = compiled(refcounts=False)
_reach = _kernel(clearance.reach)

#: A jumper about to sleep takes its bound at its next sample as this many coarse steps at its
#: speed (a straight step's |p1 − p0| + (4/27)·h·(|v0| + |v1|) is 1.3 of them, and room): only who
#: sleeps depends on it, never a result.
SLEEP_REACH = 1.5
#: max |s³ − 2s² + s| and max |s³ − s²| over s ∈ [0, 1] (at s = 1/3 and 2/3): the cubic's reach from its start.
HERMITE_TANGENT = 4.0 / 27.0


@_jit
def reach_bound(params: np.ndarray, lines: np.ndarray) -> np.ndarray:
    """(J,) m: the farthest any part of each system can be from its jumper (canopy.parts_behind at its largest).

    The segment lies between the lines' length and the deployed length, the disc radius at most
    the projected radius; clearance.reach of those, with room for rounding.
    """
    out = np.empty(params.shape[0])
    for j in range(params.shape[0]):
        segment = max(lines[j], params[j, P_LENGTH])
        radius = 0.5 * params[j, P_DP_RATIO] * params[j, P_D0]
        out[j] = math.sqrt(segment * segment + radius * radius) * (1.0 + ROOM_REL) + ROOM_ABS
    return out


@_numpy
def step_bound(j: int, dt: float, state: np.ndarray, prev: np.ndarray, ticks: np.ndarray, params: np.ndarray,
               wz: np.ndarray, we: np.ndarray, wn: np.ndarray, wb: np.ndarray) -> float:
    """ρ, m: how far jumper j can be from its current step's start at any time inside the step (module docstring)."""
    h = float(ticks[j] * dt - prev[j, N_STATE])
    p = params[j]
    a0, a1, a2, _, _ = ground_velocity(prev, j, p, wz, we, wn, wb)
    b0, b1, b2, _, _ = ground_velocity(state, j, p, wz, we, wn, wb)
    dx, dy, dz = state[j, X] - prev[j, X], state[j, X + 1] - prev[j, X + 1], state[j, X + 2] - prev[j, X + 2]
    span = math.sqrt(dx * dx + dy * dy + dz * dz) + HERMITE_TANGENT * h * (
        math.sqrt(a0 * a0 + a1 * a1 + a2 * a2) + math.sqrt(b0 * b0 + b1 * b1 + b2 * b2))
    return span * (1.0 + ROOM_REL) + ROOM_ABS


@_jit
def coarse_step(j: int, dt: float, coarse: int, prev: np.ndarray, ticks: np.ndarray) -> bool:
    """Whether jumper j's current step is the coarse step (the only one a sleeper may take)."""
    return bool(ticks[j] - round(prev[j, N_STATE] / dt) == coarse)


@_jit
def bounds(n: int, due: np.ndarray, live: np.ndarray, asleep: np.ndarray, dt: float, coarse: int,
           kphase: np.ndarray, status: np.ndarray, ticks: np.ndarray, prev: np.ndarray, state: np.ndarray,
           params: np.ndarray, wz: np.ndarray, we: np.ndarray, wn: np.ndarray, wb: np.ndarray, rho: np.ndarray,
           rho_tick: np.ndarray, probe: np.ndarray, fresh: np.ndarray, sleepers: np.ndarray, widest: np.ndarray,
           sleep_min: np.ndarray, wake_all: np.ndarray, fresh_out: np.ndarray,
           woken_out: np.ndarray) -> tuple[int, int]:
    """Each sleeper of a run sampled now: woken if its state left what its bound covers, its bound anew if it stepped.

    A sleeper that took no step since its last sample is as it was (its phase and status change
    only with a step). One that did is woken if it landed, went bad or took other than the
    coarse step; else its bound (step_bound) and probe (its step's start) are taken, and it is
    *fresh*. Per run, added to what the caller set (zero, zero and a tick past the flight for the
    runs in live): sleepers (count), widest (largest bound) and sleep_min (earliest step end of a
    sleeper, fine tick). Every sleeper of a run with wake_all (R,) is woken: its run samples on
    the coarse grid now, where every step is new at every sample. Returns (fresh, woken) counts,
    in fresh_out and woken_out; woken jumpers are marked awake.
    """
    m_fresh, m_woken = 0, 0
    for q in range(live.size):
        j = live[q]
        r = j // n
        if not asleep[j] or not due[r]:
            continue
        fresh[j] = rho_tick[j] != ticks[j]
        if wake_all[r] or fresh[j]:
            if wake_all[r] or kphase[j] != DESCENDING or status[j] != OK or not coarse_step(j, dt, coarse, prev, ticks):
                asleep[j] = False
                woken_out[m_woken] = j
                m_woken += 1
                continue
            rho[j] = step_bound(j, dt, state, prev, ticks, params, wz, we, wn, wb)
            rho_tick[j] = ticks[j]
            for c in range(3):
                probe[j, c] = prev[j, X + c]
            fresh_out[m_fresh] = j
            m_fresh += 1
        sleepers[r] += 1
        widest[r] = max(widest[r], rho[j])
        sleep_min[r] = min(sleep_min[r], ticks[j])
    return m_fresh, m_woken


@_jit
def wake(t: float, tol: float, n: int, due: np.ndarray, live: np.ndarray, awake: np.ndarray, fresh_list: np.ndarray,
         asleep: np.ndarray, rho: np.ndarray, fresh: np.ndarray, sleepers: np.ndarray, widest: np.ndarray,
         cap: np.ndarray, pos: np.ndarray, phase: np.ndarray, segment: np.ndarray, radius: np.ndarray,
         events: np.ndarray, pend: np.ndarray, n_pend: int, prev_t: np.ndarray, reach: np.ndarray,
         rep_a: np.ndarray, rep_b: np.ndarray, rep_ptr: np.ndarray, rep_idx: np.ndarray, dmin: np.ndarray,
         cl: np.ndarray, cl_range: np.ndarray, closest: np.ndarray, probe: np.ndarray, axes: np.ndarray,
         sl_key: np.ndarray, sl_idx: np.ndarray, sl_count: np.ndarray, sl_axis: np.ndarray, out: np.ndarray) -> int:
    """Wake the sleepers of the due runs that the sample may concern (module docstring); returns how many, in out.

    live: the jumpers of every run in the air or about to exit; awake: those awake, viewed at t
    (pos, phase, segment, radius); fresh_list: the sleepers whose bound is new (``bounds``: with
    rho, probe, fresh, sleepers and widest); a pair of two sleepers neither of them fresh is as
    it was at its last look, so only the pairs of the awake and the fresh are looked at. cap:
    reach_bound; pend: the events (jumper, slot) not yet handed to the ledger; reach, prev_t,
    rep_*, dmin, cl, cl_range, closest: the ledger's (dmin: its closest approach from each pair's
    critical instant on, LedgerState.dsep, never below the closest over the whole descent, so a
    wake for either is a wake for both); axes (R,): each run's sweep axis, −1 to choose it
    (widest_axis). Per run, its index of sleepers (sleep_sweep.sweep_run): sl_key, sl_idx (J,), run
    r's sl_count[r] from r·n on, swept along sl_axis[r] (−1: none). Woken jumpers are marked awake.
    """
    runs = due.size
    for q in range(awake.size):
        j = awake[q]
        rho[j] = 0.0
        for c in range(3):
            probe[j, c] = pos[j, c]
    m_out = 0
    # an exit between two samples: the ledger measures every airborne jumper of the run then
    exits, n_exits = np.empty(max(n_pend, 1), dtype=np.int64), 0
    for q in range(n_pend):
        j, slot = pend[q, 0], pend[q, 1]
        r = j // n
        if (due[r] and sleepers[r] and slot == EV_EXIT and not math.isnan(prev_t[r])
                and events[j, slot, E_TIME] < t - tol):
            exits[n_exits] = j
            n_exits += 1
    if n_exits:
        m_out = _wake_for_exits(exits[:n_exits], n, live, asleep, probe, rho, events, reach, closest, rep_a, rep_b,
                                rep_ptr, rep_idx, dmin, out, m_out)
    # a report pair of an awake or fresh jumper: its closest approach or its clearance
    for lst in (awake, fresh_list):
        for q in range(lst.size):
            s = lst[q]
            if not sleepers[s // n]:
                continue
            for k in range(rep_ptr[s], rep_ptr[s + 1]):
                pr = rep_idx[k]
                o = rep_a[pr] + rep_b[pr] - s
                if not (asleep[s] or asleep[o]) or not ABOARD < phase[o] < LANDED or not ABOARD < phase[s] < LANDED:
                    continue
                low = gap(probe, s, 0, probe, o) - rho[s] - rho[o] - ROOM_ABS
                parts_s = cap[s] if asleep[s] else _reach(segment[s], radius[s])
                parts_o = cap[o] if asleep[o] else _reach(segment[o], radius[o])
                if low < dmin[pr] or low - parts_s - parts_o < min(cl[pr], cl_range[pr]):
                    m_out = wake_both(s, o, asleep, out, m_out)
    # every live jumper of the runs with sleepers (the aboard too: a pair more is never one too few),
    # grouped by run in exit order, for the sweep
    if runs == 1:
        if not sleepers[0]:
            return m_out
        return sweep_run(runtime_int(0), n, live, awake, fresh_list, probe, rho, asleep, fresh, reach[0], widest[0],
                         axes, sl_key, sl_idx, sl_count, sl_axis, out, m_out)
    idx, start = by_run(live, n, sleepers)
    aw, aw_start = by_run(awake, n, sleepers)
    fr, fr_start = by_run(fresh_list, n, sleepers)
    for r in range(runs):
        if not sleepers[r]:
            continue
        a0, m = start[r], start[r + 1] - start[r]
        m_out = sweep_run(r, n, idx[a0:a0 + m], aw[aw_start[r]:aw_start[r + 1]], fr[fr_start[r]:fr_start[r + 1]],
                           probe, rho, asleep, fresh, reach[r], widest[r], axes, sl_key, sl_idx, sl_count, sl_axis,
                           out, m_out)
    return m_out


@_jit
def _wake_for_exits(exits: np.ndarray, n: int, live: np.ndarray, asleep: np.ndarray, probe: np.ndarray,
                    rho: np.ndarray, events: np.ndarray, reach: np.ndarray, closest: np.ndarray, rep_a: np.ndarray,
                    rep_b: np.ndarray, rep_ptr: np.ndarray, rep_idx: np.ndarray, dmin: np.ndarray, out: np.ndarray,
                    m_out: int) -> int:
    """Wake the sleepers an exit between two samples may concern; returns the count in out.

    The ledger measures every airborne jumper of the run at that instant (inside each sleeper's
    step, so within its bound of its probe) against the one who left: a sleeper matters only
    where it may be within the run's reach or nearer than the run's closest approach so far, or,
    for a report pair of the one who left, nearer than that pair's closest approach. The ledger
    passes over the others (ledger_kernel.take_sample): they would change nothing.
    """
    for e in range(exits.size):
        j = exits[e]
        r = j // n
        at = events[j]
        bound = max(reach[r] * (1.0 + ROOM_REL) + ROOM_ABS, closest[r])
        for k in range(rep_ptr[j], rep_ptr[j + 1]):
            pr = rep_idx[k]
            o = rep_a[pr] + rep_b[pr] - j
            if asleep[o] and gap(at, EV_EXIT, E_X, probe, o) - rho[o] - ROOM_ABS < max(bound, dmin[pr]):
                m_out = wake_both(o, o, asleep, out, m_out)
        for q in range(live.size):
            o = live[q]
            if o // n == r and asleep[o] and gap(at, EV_EXIT, E_X, probe, o) - rho[o] - ROOM_ABS < bound:
                m_out = wake_both(o, o, asleep, out, m_out)
    return m_out


@_jit
def fall_asleep(stamp: float, n: int, due: np.ndarray, live: np.ndarray, dt: float, coarse: int, kphase: np.ndarray,
                ticks: np.ndarray, prev: np.ndarray, status: np.ndarray, phase: np.ndarray, busy: np.ndarray,
                near: np.ndarray, pos: np.ndarray, vel: np.ndarray, probe: np.ndarray, rho: np.ndarray,
                cap: np.ndarray, rep_a: np.ndarray, rep_b: np.ndarray, rep_ptr: np.ndarray, rep_idx: np.ndarray,
                dmin: np.ndarray, cl: np.ndarray, cl_range: np.ndarray, tick: int, retry: np.ndarray,
                asleep: np.ndarray, rho_tick: np.ndarray) -> None:
    """Put to sleep the jumpers of the runs just sampled that may sleep (module docstring).

    Not one that a report pair would wake at its next sample (``wake``'s test, its bound
    estimated as SLEEP_REACH coarse steps at its speed now): a pair at its closest approach so
    far, or whose clearance bound (the largest parts each) is within its smallest clearance,
    would wake it there, and it would fall asleep again, at every sample (a stick's neighbours
    37 m apart: sleeping made a 300-jumper stick's flight five times slower). One kept awake so is
    not asked again for a coarse step (retry, fine ticks: its neighbours stay where they are).
    Which jumpers sleep changes no result: ``wake`` decides. dmin: as ``wake``'s.
    """
    h = coarse * dt
    for q in range(live.size):
        j = live[q]
        if asleep[j] or not due[j // n] or tick < retry[j]:
            continue
        if not (phase[j] == DESCENDING and kphase[j] == DESCENDING and not busy[j] and status[j] == OK
                and near[j] != stamp and coarse_step(j, dt, coarse, prev, ticks)):
            continue
        r_j = _bound_to_come(vel, j, h)
        ok = True
        for k in range(rep_ptr[j], rep_ptr[j + 1]):
            pr = rep_idx[k]
            o = rep_a[pr] + rep_b[pr] - j
            if not (phase[o] == DESCENDING or phase[o] == LANDED):
                ok = False
                break
            if phase[o] == LANDED:
                continue
            if asleep[o]:
                low = gap(pos, j, 0, probe, o) - r_j - rho[o]
            else:
                low = gap(pos, j, 0, pos, o) - r_j - _bound_to_come(vel, o, h)
            if low < dmin[pr] or low - cap[j] - cap[o] < min(cl[pr], cl_range[pr]):
                ok = False
                retry[j] = tick + coarse
                break
        if ok:
            asleep[j] = True
            rho_tick[j] = -1  # its bound taken at its next sample


@_kernel
def _bound_to_come(vel: np.ndarray, j: int, h: float) -> float:
    """SLEEP_REACH coarse steps (h, s) at jumper j's ground speed now, m: its bound at its next sample, guessed."""
    return SLEEP_REACH * h * math.sqrt(vel[j, 0] ** 2 + vel[j, 1] ** 2 + vel[j, 2] ** 2)


@_numpy
def step_end_sample(j: int, state: np.ndarray, params: np.ndarray, wz: np.ndarray, we: np.ndarray, wn: np.ndarray,
                    wb: np.ndarray, prev_pos: np.ndarray, prev_vel: np.ndarray, prev_phase: np.ndarray) -> None:
    """The ledger's previous sample of sleeper j from the end of its step, which is that sample's time.

    Taken just before the sleeper steps on: the view at a step's end is its state and ground
    velocity there. A step shorter than the coarse one (refused where the relaxation is fast)
    can take several in one advance, after which the step it is in no longer holds that sample.
    """
    u0, u1, u2, _, _ = ground_velocity(state, j, params[j], wz, we, wn, wb)
    for c in range(3):
        prev_pos[j, c] = state[j, X + c]
    prev_vel[j, 0], prev_vel[j, 1], prev_vel[j, 2] = u0, u1, u2
    prev_phase[j] = DESCENDING


@_kernel
def recover_previous(j: int, src_pos: np.ndarray, src_vel: np.ndarray, src_phase: np.ndarray,
                     prev_pos: np.ndarray, prev_vel: np.ndarray, prev_phase: np.ndarray) -> None:
    """The ledger's previous sample of jumper j from a view taken at that sample's time."""
    for c in range(3):
        prev_pos[j, c] = src_pos[j, c]
        prev_vel[j, c] = src_vel[j, c]
    prev_phase[j] = src_phase[j]
