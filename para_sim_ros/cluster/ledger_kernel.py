"""The pair ledger's compiled kernel: one sample of R runs taken into a ``LedgerState`` (issue 17).

``take_sample`` is the ledger's one piece of arithmetic: exit instants, critical distances and
clearances at line stretch, the sample's report pairs and its Eq. 6 spans by the neighbour
sweep, the spans that closed. ``cluster.ledger.Ledger`` holds the state and reads the results;
``cluster.flight`` calls the same kernel inside the compiled flight.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import types
from numba.typed import Dict, List

from para_sim_ros.cluster import clearance
from para_sim_ros.cluster.clearance import systems_clearance
from para_sim_ros.cluster.geometry import scratch
from para_sim_ros.cluster.neighbours import eq6, sweep_into
from para_sim_ros.physics.dynamics import ABOARD, INFLATING, LANDED
from para_sim_ros.physics.engine import TIME_TOL
from para_sim_ros.physics.interpolation import hermite_between
from para_sim_ros.physics.jit import compiled, float_tuple, runtime_int

_jit = compiled(errors="python")
#: The per-pair helpers allocate nothing: no reference counts (physics/jit.py).
_kernel = compiled(refcounts=False, errors="python")
_reach = _kernel(clearance.reach)
#: segment + radius times this is at least clearance.reach (√(segment² + radius²)) however it rounds.
_REACH_BOUND = 1.0 + 1e-9

#: Open span record: (start s, min distance m, last evaluation time s, distance then m, stamp,
#: Eq. 6 threshold m, 1 if the lower index is the leader).
_SPAN = float_tuple(7)
#: A closed span: (leader, follower, start s, end s, min distance m, threshold m).
_CLOSED = float_tuple(6)
_EVAL = float_tuple(2)


class LedgerState(NamedTuple):
    """Everything the compiled ledger reads and writes, arrays updated in place (J = R·N jumpers, P pairs).

    Per jumper: d0, l0, deployed (m; Eq. 6 and the parts), exit_t (s, NaN aboard), prev_pos,
    prev_vel, prev_phase (its run's previous sample). Per run: reach (its largest Eq. 6 distance,
    m), lo, hi (the window of slots that may be in the air), prev_t (s), inside (any span),
    closest (m). Per report pair: rep_a, rep_b (global indices), rep_ptr, rep_idx (the pairs of
    each jumper, those it is rep_a of first, up to rep_own), t2, crit, crit_thr, crit_cl,
    swapped, dmin, tmin, dsep, dsep_t (the closest approach from the pair's critical instant on: the
    deployed separation, criteria.DEPLOYED_SEPARATION), cl, cl_t, cl_range (the clearance over the
    descent is followed only while it may be below this, m; inf: always, a formation's
    cross-stick pairs: their Eq. 6 distance). search: 0 none, 1 every pair, 2 the pairs in
    allowed; open, closed: the spans.
    asleep (J,): jumpers the compiled flight does not look at this sample (cluster/sleepers.py:
    left out of the report pairs, the search and the exit instants); near (J,): the stamp of the last sample at
    which each was in a pair within its run's reach.
    """

    d0: np.ndarray
    l0: np.ndarray
    deployed: np.ndarray
    reach: np.ndarray
    search: int
    allowed: Dict
    exit_t: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    prev_t: np.ndarray
    prev_pos: np.ndarray
    prev_vel: np.ndarray
    prev_phase: np.ndarray
    rep_a: np.ndarray
    rep_b: np.ndarray
    rep_ptr: np.ndarray
    rep_own: np.ndarray
    rep_idx: np.ndarray
    t2: np.ndarray
    crit: np.ndarray
    crit_thr: np.ndarray
    crit_cl: np.ndarray
    swapped: np.ndarray
    dmin: np.ndarray
    tmin: np.ndarray
    dsep: np.ndarray
    dsep_t: np.ndarray
    cl: np.ndarray
    cl_t: np.ndarray
    cl_range: np.ndarray
    open: Dict
    closed: List
    inside: np.ndarray
    closest: np.ndarray
    asleep: np.ndarray
    near: np.ndarray


@_kernel
def _phase_at(o: int, t: float, prev_phase: np.ndarray, ev_j: np.ndarray, ev_t: np.ndarray,
              ev_ph: np.ndarray) -> int:
    """Jumper o's phase at t inside the interval: its previous sample's, advanced by its events up to t."""
    ph: int = prev_phase[o]
    for e in range(ev_j.size):
        if ev_j[e] == o and ev_t[e] <= t:
            ph = max(ph, ev_ph[e])
    return ph


@_kernel
def _dist(p: np.ndarray, a: int, q: np.ndarray, b: int) -> float:
    """Distance of row a of p from row b of q, m (rows by index: no array view, see dynamics.wind_at)."""
    dx, dy, dz = p[a, 0] - q[b, 0], p[a, 1] - q[b, 1], p[a, 2] - q[b, 2]
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@_kernel
def _crossing(t0: float, d0: float, t1: float, d1: float, level: float) -> float:
    """Time at which a linearly interpolated distance crosses level."""
    return t0 if d1 == d0 else t0 + (level - d0) * (t1 - t0) / (d1 - d0)


@_kernel
def _leads(a: int, b: int, exit_t: np.ndarray) -> bool:
    """Whether a left before b (ties: exit order)."""
    return exit_t[a] < exit_t[b] or (exit_t[a] == exit_t[b] and a < b)


@_jit
def _note(key: int, a: int, b: int, t: float, d: float, thr: float, stamp: float, open_: Dict,
          inside: np.ndarray, run: int, start: float) -> None:
    """A pair inside its Eq. 6 distance at t: extend its open span, or open one from `start`."""
    if key in open_:
        s = open_[key]
        open_[key] = (s[0], min(s[1], d), t, d, stamp, s[5], s[6])
    else:
        open_[key] = (start, d, t, d, stamp, thr, 1.0 if a < b else 0.0)
    inside[run] = True


@_jit
def take_sample(t: float, stamp: float, n: int, due: np.ndarray, pos: np.ndarray, vel: np.ndarray, phase: np.ndarray,
            has_parts: bool, direction: np.ndarray, segment: np.ndarray, disc_at: np.ndarray, radius: np.ndarray,
            ev_j: np.ndarray, ev_ph: np.ndarray, ev_t: np.ndarray, ev_pos: np.ndarray, ev_vel: np.ndarray,
            st: LedgerState) -> None:
    """Take the sample at t of the runs `due` (their events since their last sample in ev_*, time order).

    pos, vel (J, 3) m and m/s over the ground, phase (J,); direction, segment, disc_at, radius:
    Engine.parts()'s (used only with has_parts); st.search: 0 no breach spans, 1 every pair, 2
    only the pairs in st.allowed (keys a·J + b, a < b).
    """
    d0, l0, deployed, reach, search, allowed = st.d0, st.l0, st.deployed, st.reach, st.search, st.allowed
    exit_t, lo, hi, prev_t, prev_pos, prev_vel, prev_phase = (st.exit_t, st.lo, st.hi, st.prev_t, st.prev_pos,
                                                              st.prev_vel, st.prev_phase)
    rep_a, rep_b, rep_ptr, rep_own, rep_idx = st.rep_a, st.rep_b, st.rep_ptr, st.rep_own, st.rep_idx
    t2, crit, crit_thr, crit_cl, swapped = st.t2, st.crit, st.crit_thr, st.crit_cl, st.swapped
    dmin, tmin, cl, cl_t, open_, closed, inside, closest = (st.dmin, st.tmin, st.cl, st.cl_t, st.open, st.closed,
                                                            st.inside, st.closest)
    cl_range, asleep, near, dsep, dsep_t = st.cl_range, st.asleep, st.near, st.dsep, st.dsep_t
    big_j = pos.shape[0]
    at = np.empty((1, 3))  # a jumper's position between samples (row 0)
    here = at[0]
    parts = np.empty((2, 4, 3))
    rims, work = scratch()
    evals = Dict.empty(key_type=types.int64, value_type=_EVAL)
    # the sweep's buffers, made once a sample for every run (a run has at most n jumpers in the air)
    act, key_buf, order_buf = np.empty(n, dtype=np.int64), np.empty(n), np.empty(n, dtype=np.int64)
    cap = 4 * n + 16
    ii, jj, dd = np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64), np.empty(cap)
    # the events grouped by run (time order kept): each run looks only at its own
    order = np.argsort(ev_j // n, kind="mergesort")
    all_j, all_ph, all_t, all_pos, all_vel = ev_j[order], ev_ph[order], ev_t[order], ev_pos[order], ev_vel[order]
    ptr = np.zeros(due.size + 1, dtype=np.int64)
    for e in range(all_j.size):
        ptr[all_j[e] // n + 1] += 1
    for r in range(due.size):
        ptr[r + 1] += ptr[r]
    noted = 0  # spans noted at this sample (the sweep sees each pair once)
    for r in range(due.size):
        if not due[r]:
            continue
        first = math.isnan(prev_t[r])
        base = r * n
        a0, a1 = ptr[r], ptr[r + 1]
        ev_j, ev_ph, ev_t, ev_pos, ev_vel = all_j[a0:a1], all_ph[a0:a1], all_t[a0:a1], all_pos[a0:a1], all_vel[a0:a1]
        # exits: the first event of a jumper; its pairs at that instant if it lies between samples
        for e in range(ev_j.size):
            j = ev_j[e]
            if not math.isnan(exit_t[j]):
                continue
            exit_t[j] = ev_t[e]
            hi[r] = max(hi[r], j - base + 1)
            te = ev_t[e]
            if first or te >= t - TIME_TOL:
                continue  # the sample itself is the exit instant
            for q in range(lo[r], hi[r]):
                o = base + q
                if o == j or asleep[o]:
                    continue  # a sleeper there could change nothing (cluster/sleepers.py: _wake_for_exits)
                ph = _phase_at(o, te, prev_phase, ev_j, ev_t, ev_ph)
                if not (ABOARD < ph < LANDED):
                    continue
                hermite_between(o, te, prev_t[r], prev_pos[o], prev_vel[o], t, pos[o], vel[o], ev_j, ev_t, ev_pos,
                                ev_vel, here)
                d = _dist(at, 0, ev_pos, e)
                closest[r] = min(closest[r], d)
                for k in range(rep_ptr[j], rep_ptr[j + 1]):
                    p = rep_idx[k]
                    if rep_a[p] + rep_b[p] - j == o and d < dmin[p]:
                        dmin[p], tmin[p] = d, te
                if search == 0:
                    continue
                a, b = min(o, j), max(o, j)
                key = a * big_j + b
                if search == 2 and key not in allowed:
                    continue
                evals[key] = (te, d)
                thr = eq6(d0[o], l0[j])  # o was in the air before j left: o leads
                if d < thr:
                    _note(key, o, j, te, d, thr, stamp - 0.5, open_, inside, r, te)
        # critical distance at the line stretch of whichever of the pair left later
        for e in range(ev_j.size):
            f = ev_j[e]
            if ev_ph[e] != INFLATING:
                continue
            for k in range(rep_ptr[f], rep_ptr[f + 1]):
                p = rep_idx[k]
                o = rep_a[p] + rep_b[p] - f
                if math.isnan(exit_t[o]) or not _leads(o, f, exit_t):
                    continue  # o leaves later: the pair's critical instant is o's line stretch
                if first or ev_t[e] >= t:
                    here[:] = pos[o]
                else:
                    hermite_between(o, ev_t[e], prev_t[r], prev_pos[o], prev_vel[o], t, pos[o], vel[o], ev_j, ev_t,
                                    ev_pos, ev_vel, here)
                crit[p] = _dist(at, 0, ev_pos, e)
                t2[p] = ev_t[e]
                if crit[p] < dsep[p]:
                    dsep[p], dsep_t[p] = crit[p], ev_t[e]
                crit_thr[p] = eq6(d0[o], l0[f])
                swapped[p] = o == rep_b[p]
                if has_parts:
                    c = systems_clearance(here, direction[o], segment[o], disc_at[o], radius[o], ev_pos[e],
                                          direction[f], deployed[f], 0.0, 0.0, np.inf, parts, rims, work)
                    crit_cl[p] = c
                    if c < cl[p]:
                        cl[p], cl_t[p] = c, ev_t[e]
        # the sample: the jumpers in the air
        while lo[r] < hi[r] and phase[base + lo[r]] == LANDED:
            lo[r] += 1
        m = runtime_int(0)  # not 0: a literal would have numba compile sweep_into for it too
        for q in range(lo[r], hi[r]):
            if ABOARD < phase[base + q] < LANDED and not asleep[base + q]:
                act[m] = base + q
                m += 1
        for u in range(m):  # report pairs, each from its rep_a
            a = act[u]
            for k in range(rep_ptr[a], rep_own[a]):
                p = rep_idx[k]
                b = rep_b[p]
                if asleep[b] or not (ABOARD < phase[b] < LANDED):
                    continue
                d = _dist(pos, a, pos, b)
                closest[r] = min(closest[r], d)
                if d < dmin[p]:
                    dmin[p], tmin[p] = d, t
                if t >= t2[p] and d < dsep[p]:  # from the critical instant on (NaN before it: never)
                    dsep[p], dsep_t[p] = d, t
                if has_parts:
                    below = min(cl[p], cl_range[p])
                    # segment + radius bounds the reach (a square root) from above, with room for rounding:
                    # a pair it puts out of reach is out of reach (most pairs, most samples)
                    if d - _REACH_BOUND * (segment[a] + radius[a]) - _REACH_BOUND * (segment[b] + radius[b]) >= below:
                        continue
                    if d - _reach(segment[a], radius[a]) - _reach(segment[b], radius[b]) < below:
                        c = systems_clearance(pos[a], direction[a], segment[a], disc_at[a], radius[a], pos[b],
                                              direction[b], segment[b], disc_at[b], radius[b], cl[p], parts, rims,
                                              work)
                        if c < cl[p]:
                            cl[p], cl_t[p] = c, t
        if search != 0 and m >= 2:
            found, ii, jj, dd = sweep_into(pos, act, m, reach[r], key_buf, order_buf, ii, jj, dd)
            for w in range(found):
                a, b, d = ii[w], jj[w], dd[w]
                near[a], near[b] = stamp, stamp
                closest[r] = min(closest[r], d)
                key = a * big_j + b
                if search == 2 and key not in allowed:
                    continue
                lead, fol = (a, b) if _leads(a, b, exit_t) else (b, a)
                thr = eq6(d0[lead], l0[fol])
                if d >= thr:
                    continue
                noted += 1
                if key in open_:
                    _note(key, lead, fol, t, d, thr, stamp, open_, inside, r, t)
                    continue
                start = t
                if key in evals:
                    t0, dist0 = evals[key]
                    start = _crossing(t0, dist0, t, d, thr)
                elif not first and ABOARD < prev_phase[a] < LANDED and ABOARD < prev_phase[b] < LANDED:
                    start = _crossing(prev_t[r], _dist(prev_pos, a, prev_pos, b), t, d, thr)
                _note(key, lead, fol, t, d, thr, stamp, open_, inside, r, start)
    # spans of the due runs not inside at this sample end where their distance crossed back (none
    # to look for when every open span was noted at this sample: a long stick's ~400 open spans
    # were scanned at each of its ~20,000 samples)
    done = List.empty_list(types.int64)
    if noted < len(open_):
        for key, s in open_.items():
            a, b = key // big_j, key % big_j
            if s[4] == stamp or not due[a // n]:
                continue
            end = s[2]
            if ABOARD < phase[a] < LANDED and ABOARD < phase[b] < LANDED:
                end = _crossing(s[2], s[3], t, _dist(pos, a, pos, b), s[5])
            lead, fol = (a, b) if s[6] > 0.5 else (b, a)
            closed.append((float(lead), float(fol), s[0], end, s[1], s[5]))
            done.append(key)
    for key in done:
        open_.pop(key)
    for r in range(due.size):  # the sample is the runs' previous one from now on
        if not due[r]:
            continue
        prev_t[r] = t
        for q in range(lo[r], hi[r]):
            o = r * n + q
            if asleep[o]:
                continue  # not looked at: its previous sample is taken when it wakes (cluster/sleepers.py)
            prev_phase[o] = phase[o]
            for c in range(3):
                prev_pos[o, c] = pos[o, c]
                prev_vel[o, c] = vel[o, c]


@_jit
def containers() -> tuple[Dict, List, Dict]:
    """The ledger's typed containers (open spans, closed spans, allowed pairs), made in compiled code.

    Made from Python, numba's typed containers compile their methods on first use (0.6 s a
    process); made here they come from the cache, and only compiled code touches them.
    """
    return (Dict.empty(key_type=types.int64, value_type=_SPAN), List.empty_list(_CLOSED),
            Dict.empty(key_type=types.int64, value_type=types.int64))


@_jit
def allow(allowed: Dict, a: np.ndarray, b: np.ndarray, big_j: int) -> None:
    """Only these pairs are searched."""
    for q in range(a.size):
        allowed[min(a[q], b[q]) * big_j + max(a[q], b[q])] = 1


@_jit
def span_rows(open_: Dict, closed: List, big_j: int, n: int, prev_t: np.ndarray) -> np.ndarray:
    """(S, 6) span rows: leader, follower, start s, end s, min distance m, threshold m.

    The closed spans, then the open ones ending at their run's last sample.
    """
    out = np.empty((len(closed) + len(open_), 6))
    q = 0
    for row in closed:
        for c in range(6):
            out[q, c] = row[c]
        q += 1
    for key, s in open_.items():
        a, b = key // big_j, key % big_j
        lead, fol = (a, b) if s[6] > 0.5 else (b, a)
        out[q, 0], out[q, 1], out[q, 2], out[q, 3], out[q, 4], out[q, 5] = lead, fol, s[0], prev_t[a // n], s[1], s[5]
        q += 1
    return out
