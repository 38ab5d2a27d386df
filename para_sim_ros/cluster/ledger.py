"""The pair ledger: how close the systems of R runs × N jumpers came, compiled (issue 17).

One implementation for every caller: `jump` and the planners (R = 1, fed each sample as it
is flown), the Monte Carlo (R = a batch, each run fed at its own samples), and `analyze` and
the monitor (the one-tick neighbour search ``close_pairs``). It owns, per run:

- each report pair's distance at every sample and at every exit instant between samples (a
  follower is nearest its leader as it leaves the door), its minimum and time;
- the critical distance at the line stretch of whichever of the two left *later* (the pair is
  the order they actually left in: a jittered Monte Carlo exit may swap them), the leader
  placed by cubic Hermite between its samples, its events as exact knots, the follower at the
  kernel's own event state; never measured to a jumper still aboard;
- the nearest distance between their parts (cluster.clearance), at the critical instant and
  over the descent (computed only where a bound says it could be a new minimum);
- every span in which any pair of the run is closer than its Eq. 6 distance (leader = the one
  that left first), found at each sample by a sort-and-sweep along the stick's widest axis over
  the jumpers in the air (an exact all-pairs search: every pair within the largest Eq. 6
  distance is looked at), crossings interpolated linearly between a pair's evaluations.

The state lives in numpy arrays and numba typed containers; each update is one compiled call
over the jumpers in the air, so a 10,000-jumper stick with a few hundred airborne costs what
those few hundred cost.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numba
import numpy as np
from numba import types
from numba.typed import Dict, List

from para_sim_ros.cluster import clearance
from para_sim_ros.cluster.clearance import pair_clearance
from para_sim_ros.physics.dynamics import ABOARD, C_CA, E_PHASE, E_TIME, E_VX, E_X, INFLATING, LANDED, P_EXIT_TIME
from para_sim_ros.physics.engine import SETTLE_TIME, TIME_TOL, Engine, Event, SystemParts
from para_sim_ros.physics.parameters import Parachute
from para_sim_ros.physics.stepping import EXIT_TOL, OK, _largest_wind_squared, advance_jumper
from para_sim_ros.physics.systems import System
from para_sim_ros.physics.viewing import hermite3, view_rows

_jit = numba.njit(cache=True)

#: Open span record: (start s, min distance m, last evaluation time s, distance then m, stamp,
#: Eq. 6 threshold m, 1 if the lower index is the leader).
_SPAN = types.UniTuple(types.float64, 7)
#: A closed span: (leader, follower, start s, end s, min distance m, threshold m).
_CLOSED = types.UniTuple(types.float64, 6)
_EVAL = types.UniTuple(types.float64, 2)


def safety_distance(leader_d0: float | np.ndarray, follower_l0: float | np.ndarray) -> float | np.ndarray:
    """S = D0/2 + L0, m (Eq. 6): the inflated leader's radius plus the deployed follower's length.

    The one statement of Eq. 6 (plain arithmetic: numpy columns and the compiled ledger alike).
    """
    return leader_d0 / 2.0 + follower_l0


_eq6 = _jit(safety_distance)


# -- the neighbour search -------------------------------------------------------------------

@_jit
def _sweep(pos: np.ndarray, idx: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs of the jumpers idx within `reach` m of each other: (i, j, distance), i < j as indices.

    Sort-and-sweep along the axis of widest spread: each jumper is compared only with those
    after it in that order whose coordinate is within reach.
    """
    m = idx.size
    axis, widest = 0, -1.0
    for c in range(3):
        lo, hi = np.inf, -np.inf
        for q in range(m):
            v = pos[idx[q], c]
            lo, hi = min(lo, v), max(hi, v)
        if m and hi - lo > widest:
            axis, widest = c, hi - lo
    key = np.empty(m)
    for q in range(m):
        key[q] = pos[idx[q], axis]
    order = np.argsort(key, kind="mergesort")
    cap = 4 * m + 16
    out_i, out_j, out_d = np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap)
    n = 0
    r2 = reach * reach
    for u in range(m):
        a = idx[order[u]]
        ka = key[order[u]]
        for w in range(u + 1, m):
            if key[order[w]] - ka > reach:
                break
            b = idx[order[w]]
            dx, dy, dz = pos[a, 0] - pos[b, 0], pos[a, 1] - pos[b, 1], pos[a, 2] - pos[b, 2]
            d2 = dx * dx + dy * dy + dz * dz
            if d2 <= r2:
                if n == cap:
                    cap *= 2
                    out_i, out_j, out_d = _grow(out_i, cap), _grow(out_j, cap), _grow(out_d, cap)
                out_i[n], out_j[n], out_d[n] = min(a, b), max(a, b), math.sqrt(d2)
                n += 1
    return out_i[:n], out_j[:n], out_d[:n]


@_jit
def _grow(a: np.ndarray, cap: int) -> np.ndarray:
    out = np.empty(cap, a.dtype)
    out[:a.size] = a
    return out


def close_pairs(positions: np.ndarray, *, d0: np.ndarray, l0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (i < j, i the leader: exit order) of the (n, 3) positions closer than Eq. 6: (i, j, distance m).

    d0, l0: each system's nominal diameter and line length, m. One tick of the monitor or of
    `analyze`: the compiled sweep over the pairs within the largest Eq. 6 distance, then each
    against its own.
    """
    pos = np.ascontiguousarray(positions, dtype=float)
    n = pos.shape[0]
    if n < 2:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)
    reach = float(safety_distance(np.max(d0), np.max(l0)))
    i, j, d = _sweep(pos, np.arange(n, dtype=np.int64), reach)
    hit = d < safety_distance(np.asarray(d0)[i], np.asarray(l0)[j])
    return i[hit], j[hit], d[hit]


def near_pairs(positions: np.ndarray, *, within: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (i < j) of the (n, 3) positions within `within` m: (i, j, distance m), by the same sweep."""
    pos = np.ascontiguousarray(positions, dtype=float)
    if pos.shape[0] < 2 or not within >= 0.0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)
    return _sweep(pos, np.arange(pos.shape[0], dtype=np.int64), float(within))


@dataclass(frozen=True)
class TickPairs:
    """One tick's verdict on the systems in the air (indices into the arrays given, exit order: i leads).

    breaches: (i, j) closer than Eq. 6, their distance m, threshold m and parts' clearance m;
    touching: (i, j) whose parts come within the clearance limit, and that clearance m.
    """

    i: np.ndarray
    j: np.ndarray
    distance: np.ndarray
    threshold: np.ndarray
    clearance: np.ndarray
    near_i: np.ndarray
    near_j: np.ndarray
    near_clearance: np.ndarray


def evaluate_tick(*, position: np.ndarray, direction: np.ndarray, parachutes: Sequence[Parachute],
                  phase: np.ndarray, t: float, stretch: Mapping[int, tuple[float, float]],
                  limit: float) -> TickPairs:
    """The monitor's evaluation of one tick of n airborne systems, seen through poses and phase events.

    position, direction (n, 3) m and unit path; phase (n,) codes at t (s); stretch: system ->
    (line-stretch time s, speed m/s) from its event. Eq. 6 pairs by the compiled sweep; the parts
    drawn as ``clearance.observed_parts`` draws them (never nearer than they are); every breach
    carries its clearance, and every pair whose parts come within `limit` m is listed.
    """
    pos = np.ascontiguousarray(position, dtype=float)
    d0 = np.array([c.nominal_diameter for c in parachutes], dtype=float)
    l0 = np.array([c.system_length for c in parachutes], dtype=float)
    ii, jj, dd = close_pairs(pos, d0=d0, l0=l0)
    segment, disc_at, radius = clearance.observed_parts(parachutes=parachutes, phase=np.asarray(phase)[None],
                                                        t=np.array([t]), stretch=stretch)
    geo = clearance.parts(position=pos, direction=direction, segment=segment[0], disc_at=disc_at[0],
                          radius=radius[0])
    reach = clearance.reach(segment[0], radius[0])
    ni, nj, nd = near_pairs(pos, within=2.0 * float(reach.max(initial=0.0)) + limit)
    keep = nd - reach[ni] - reach[nj] <= limit
    ni, nj = ni[keep], nj[keep]
    near = clearance.clearance(geo.take(ni), geo.take(nj)) if ni.size else np.zeros(0)
    within = near <= limit
    return TickPairs(ii, jj, dd, np.asarray(safety_distance(d0[ii], l0[jj]), dtype=float),
                     clearance.clearance(geo.take(ii), geo.take(jj)) if ii.size else np.zeros(0),
                     ni[within], nj[within], near[within])


# -- the streaming ledger ------------------------------------------------------------------

@_jit
def _between(o: int, t: float, ta: float, pa: np.ndarray, va: np.ndarray, tb: float, pb: np.ndarray,
             vb: np.ndarray, ev_j: np.ndarray, ev_t: np.ndarray, ev_pos: np.ndarray, ev_vel: np.ndarray,
             out: np.ndarray) -> None:
    """physics.run.position_between compiled: jumper o at t from its bracketing samples, its events as knots."""
    va_, vb_ = va, vb
    pa_, pb_ = pa, pb
    for e in range(ev_j.size):
        if ev_j[e] == o and ta < ev_t[e] < tb:
            if t <= ev_t[e]:
                tb, pb_, vb_ = ev_t[e], ev_pos[e], ev_vel[e]
            else:
                ta, pa_, va_ = ev_t[e], ev_pos[e], ev_vel[e]
    vel = np.empty(3)
    hermite3(t, ta, pa_, va_, tb, pb_, vb_, out, vel)


@_jit
def _phase_at(o: int, t: float, prev_phase: np.ndarray, ev_j: np.ndarray, ev_t: np.ndarray,
              ev_ph: np.ndarray) -> int:
    """Jumper o's phase at t inside the interval: its previous sample's, advanced by its events up to t."""
    ph = prev_phase[o]
    for e in range(ev_j.size):
        if ev_j[e] == o and ev_t[e] <= t:
            ph = max(ph, ev_ph[e])
    return ph


@_jit
def _dist(p: np.ndarray, q: np.ndarray) -> float:
    dx, dy, dz = p[0] - q[0], p[1] - q[1], p[2] - q[2]
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@_jit
def _crossing(t0: float, d0: float, t1: float, d1: float, level: float) -> float:
    """Time at which a linearly interpolated distance crosses level."""
    return t0 if d1 == d0 else t0 + (level - d0) * (t1 - t0) / (d1 - d0)


@_jit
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
def _parts_of(j: int, at: np.ndarray, direction: np.ndarray, segment: float, disc_at: float,
              out: np.ndarray) -> None:
    """Rows jumper, tail, centre of a system at `at` flying along direction[j] (clearance.parts)."""
    ex, ey, ez = direction[j, 0], direction[j, 1], direction[j, 2]
    norm = max(math.sqrt(ex * ex + ey * ey + ez * ez), 1e-12)
    out[3, 0], out[3, 1], out[3, 2] = ex / norm, ey / norm, ez / norm
    for c in range(3):
        out[0, c] = at[c]
        out[1, c] = at[c] - segment * out[3, c]
        out[2, c] = at[c] - disc_at * out[3, c]


@_jit
def _clear(a: int, pa: np.ndarray, seg_a: float, disc_a: float, rad_a: float, b: int, pb: np.ndarray,
           seg_b: float, disc_b: float, rad_b: float, direction: np.ndarray, bound: float,
           ga: np.ndarray, gb: np.ndarray) -> float:
    """Clearance of systems a and b drawn at pa, pb (a value ≥ bound where it cannot be below it)."""
    _parts_of(a, pa, direction, seg_a, disc_a, ga)
    _parts_of(b, pb, direction, seg_b, disc_b, gb)
    return pair_clearance(ga[0], ga[1], ga[2], ga[3], rad_a, gb[0], gb[1], gb[2], gb[3], rad_b, bound)


@_jit
def _update(t: float, stamp: float, n: int, due: np.ndarray, pos: np.ndarray, phase: np.ndarray,
            has_parts: bool, direction: np.ndarray, segment: np.ndarray, disc_at: np.ndarray, radius: np.ndarray,
            ev_j: np.ndarray, ev_ph: np.ndarray, ev_t: np.ndarray, ev_pos: np.ndarray, ev_vel: np.ndarray,
            d0: np.ndarray, l0: np.ndarray, deployed: np.ndarray, reach: np.ndarray, search: int, allowed: Dict,
            exit_t: np.ndarray, lo: np.ndarray, hi: np.ndarray, prev_t: np.ndarray, prev_pos: np.ndarray,
            prev_vel: np.ndarray, vel: np.ndarray, prev_phase: np.ndarray, rep_a: np.ndarray, rep_b: np.ndarray,
            rep_ptr: np.ndarray, rep_idx: np.ndarray, t2: np.ndarray, crit: np.ndarray, crit_thr: np.ndarray,
            crit_cl: np.ndarray, swapped: np.ndarray, dmin: np.ndarray, tmin: np.ndarray, cl: np.ndarray,
            cl_t: np.ndarray, open_: Dict, closed: List, inside: np.ndarray, closest: np.ndarray) -> None:
    """Take the sample at t of the runs `due` (their events since their last sample in ev_*, time order).

    search: 0 no breach spans, 1 every pair, 2 only the pairs in `allowed` (keys a·J + b, a < b).
    """
    big_j = pos.shape[0]
    here = np.empty(3)
    ga, gb = np.empty((4, 3)), np.empty((4, 3))
    evals = Dict.empty(key_type=types.int64, value_type=_EVAL)
    # the events grouped by run (time order kept): each run looks only at its own
    order = np.argsort(ev_j // n, kind="mergesort")
    all_j, all_ph, all_t, all_pos, all_vel = ev_j[order], ev_ph[order], ev_t[order], ev_pos[order], ev_vel[order]
    ptr = np.zeros(due.size + 1, dtype=np.int64)
    for e in range(all_j.size):
        ptr[all_j[e] // n + 1] += 1
    for r in range(due.size):
        ptr[r + 1] += ptr[r]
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
            pe = ev_pos[e]
            for q in range(lo[r], hi[r]):
                o = base + q
                if o == j:
                    continue
                ph = _phase_at(o, te, prev_phase, ev_j, ev_t, ev_ph)
                if not (ABOARD < ph < LANDED):
                    continue
                _between(o, te, prev_t[r], prev_pos[o], prev_vel[o], t, pos[o], vel[o], ev_j, ev_t, ev_pos, ev_vel,
                         here)
                d = _dist(here, pe)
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
                thr = _eq6(d0[o], l0[j])  # o was in the air before j left: o leads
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
                    _between(o, ev_t[e], prev_t[r], prev_pos[o], prev_vel[o], t, pos[o], vel[o], ev_j, ev_t,
                             ev_pos, ev_vel, here)
                crit[p] = _dist(here, ev_pos[e])
                t2[p] = ev_t[e]
                crit_thr[p] = _eq6(d0[o], l0[f])
                swapped[p] = o == rep_b[p]
                if has_parts:
                    c = _clear(o, here, segment[o], disc_at[o], radius[o], f, ev_pos[e], deployed[f], 0.0, 0.0,
                               direction, np.inf, ga, gb)
                    crit_cl[p] = c
                    if c < cl[p]:
                        cl[p], cl_t[p] = c, ev_t[e]
        # the sample: the jumpers in the air
        while lo[r] < hi[r] and phase[base + lo[r]] == LANDED:
            lo[r] += 1
        m = 0
        act = np.empty(hi[r] - lo[r], dtype=np.int64)
        for q in range(lo[r], hi[r]):
            if ABOARD < phase[base + q] < LANDED:
                act[m] = base + q
                m += 1
        act = act[:m]
        for u in range(m):  # report pairs
            a = act[u]
            for k in range(rep_ptr[a], rep_ptr[a + 1]):
                p = rep_idx[k]
                b = rep_b[p]
                if rep_a[p] != a or not (ABOARD < phase[b] < LANDED):
                    continue
                d = _dist(pos[a], pos[b])
                closest[r] = min(closest[r], d)
                if d < dmin[p]:
                    dmin[p], tmin[p] = d, t
                if has_parts:
                    ra = math.sqrt(segment[a] ** 2 + radius[a] ** 2)
                    rb = math.sqrt(segment[b] ** 2 + radius[b] ** 2)
                    if d - ra - rb < cl[p]:
                        c = _clear(a, pos[a], segment[a], disc_at[a], radius[a], b, pos[b], segment[b], disc_at[b],
                                   radius[b], direction, cl[p], ga, gb)
                        if c < cl[p]:
                            cl[p], cl_t[p] = c, t
        if search != 0 and m >= 2:
            ii, jj, dd = _sweep(pos, act, reach[r])
            for w in range(ii.size):
                a, b, d = ii[w], jj[w], dd[w]
                closest[r] = min(closest[r], d)
                key = a * big_j + b
                if search == 2 and key not in allowed:
                    continue
                lead, fol = (a, b) if _leads(a, b, exit_t) else (b, a)
                thr = _eq6(d0[lead], l0[fol])
                if d >= thr:
                    continue
                if key in open_:
                    _note(key, lead, fol, t, d, thr, stamp, open_, inside, r, t)
                    continue
                start = t
                if key in evals:
                    t0, dist0 = evals[key]
                    start = _crossing(t0, dist0, t, d, thr)
                elif not first and ABOARD < prev_phase[a] < LANDED and ABOARD < prev_phase[b] < LANDED:
                    start = _crossing(prev_t[r], _dist(prev_pos[a], prev_pos[b]), t, d, thr)
                _note(key, lead, fol, t, d, thr, stamp, open_, inside, r, start)
    # spans of the due runs not inside at this sample end where their distance crossed back
    done = List.empty_list(types.int64)
    for key, s in open_.items():
        a, b = key // big_j, key % big_j
        if s[4] == stamp or not due[a // n]:
            continue
        end = s[2]
        if ABOARD < phase[a] < LANDED and ABOARD < phase[b] < LANDED:
            end = _crossing(s[2], s[3], t, _dist(pos[a], pos[b]), s[5])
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
            prev_phase[o] = phase[o]
            for c in range(3):
                prev_pos[o, c] = pos[o, c]
                prev_vel[o, c] = vel[o, c]


# -- the compiled flight: engine and ledger in one loop ---------------------------------------

@_jit
def _event_order(js: np.ndarray, slots: np.ndarray, events: np.ndarray) -> np.ndarray:
    """Order of (jumper, slot) events by (time, jumper, phase), as Engine._collect hands them out."""
    m = js.size
    t, ph = np.empty(m), np.empty(m)
    for q in range(m):
        t[q], ph[q] = events[js[q], slots[q], E_TIME], events[js[q], slots[q], E_PHASE]
    o = np.argsort(ph, kind="mergesort")
    o = o[np.argsort(js[o], kind="mergesort")]
    return o[np.argsort(t[o], kind="mergesort")]


@_jit
def _fly(state: np.ndarray, kphase: np.ndarray, ticks: np.ndarray, params: np.ndarray, lines: np.ndarray,
         wz: np.ndarray, we: np.ndarray, wn: np.ndarray, dt: float, medium: int, coarse: int, settle: float,
         summary: np.ndarray, events: np.ndarray, current: np.ndarray, status: np.ndarray, prev: np.ndarray,
         phase: np.ndarray, pos: np.ndarray, vel: np.ndarray, ell: np.ndarray, direction: np.ndarray,
         segment: np.ndarray, disc_at: np.ndarray, radius: np.ndarray, busy: np.ndarray, limit: int, strict: bool,
         n: int, next_tick: np.ndarray, active: np.ndarray, failed: np.ndarray, has_parts: bool,
         d0: np.ndarray, l0: np.ndarray, deployed: np.ndarray, reach: np.ndarray, search: int, allowed: Dict,
         exit_t: np.ndarray, lo: np.ndarray, hi: np.ndarray, prev_t: np.ndarray, prev_pos: np.ndarray,
         prev_vel: np.ndarray, prev_phase: np.ndarray, rep_a: np.ndarray, rep_b: np.ndarray, rep_ptr: np.ndarray,
         rep_idx: np.ndarray, t2: np.ndarray, crit: np.ndarray, crit_thr: np.ndarray, crit_cl: np.ndarray,
         swapped: np.ndarray, dmin: np.ndarray, tmin: np.ndarray, cl: np.ndarray, cl_t: np.ndarray, open_: Dict,
         closed: List, inside: np.ndarray, closest: np.ndarray) -> tuple[int, int]:
    """Fly R runs of n jumpers to the ground, each sampled on its own grid, the ledger fed at every sample.

    The loop of ``run.simulate`` and of the Monte Carlo's batches in compiled code: the engine
    advanced to the earliest next sample of the runs still flying (stepping.advance_jumper), the
    view taken over the jumpers in the air or about to exit only (viewing.view_rows), each due
    run's sample handed to the ledger with its events since its last one, then its next sample
    fixed (every medium step while one of its jumpers exits, deploys, inflates or settles, else
    every coarse step). Returns (final tick, first jumper whose state went bad, or -1: strict
    stops there).
    """
    big_j = state.shape[0]
    runs = next_tick.size
    w2 = _largest_wind_squared(we, wn)
    exit_time = params[:, P_EXIT_TIME]
    order = np.argsort(exit_time, kind="mergesort")
    horizon = 2.0 * coarse * dt  # jumpers that exit within this much of now are looked at
    live = np.empty(big_j, dtype=np.int64)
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
        for q in range(n_live):
            j = live[q]
            if kphase[j] == ABOARD:
                step = int(math.floor((exit_time[j] + EXIT_TOL) / dt)) <= target
            else:
                step = ticks[j] < target and kphase[j] != LANDED
            if step:
                advance_jumper(j, target, state, kphase, ticks, params, wz, we, wn, dt, medium, coarse, settle,
                               summary, events, current, status, prev, w2)
                if status[j] != OK:
                    bad[j // n] = True
                    if strict:
                        return target, j
        tick = target
        count = view_rows(live[:n_live], t, TIME_TOL, dt, coarse * dt, settle, state, kphase, ticks, params, lines,
                          wz, we, wn, summary, events, prev, current[:, C_CA], seen, phase, pos, vel, ell, direction,
                          segment, disc_at, radius, busy, new)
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
            o = _event_order(js, slots, events)
            js, slots = js[o], slots[o]
            ev_j, ev_ph = js.copy(), np.empty(m, dtype=np.int64)
            ev_t, ev_pos, ev_vel = np.empty(m), np.empty((m, 3)), np.empty((m, 3))
            for q in range(m):
                e = events[js[q], slots[q]]
                ev_ph[q], ev_t[q] = int(e[E_PHASE]), e[E_TIME]
                for c in range(3):
                    ev_pos[q, c], ev_vel[q, c] = e[E_X + c], e[E_VX + c]
            stamp += 1.0
            _update(t, stamp, n, due, pos, phase, has_parts, direction, segment, disc_at, radius, ev_j, ev_ph, ev_t,
                    ev_pos, ev_vel, d0, l0, deployed, reach, search, allowed, exit_t, lo, hi, prev_t, prev_pos,
                    prev_vel, vel, prev_phase, rep_a, rep_b, rep_ptr, rep_idx, t2, crit, crit_thr, crit_cl, swapped,
                    dmin, tmin, cl, cl_t, open_, closed, inside, closest)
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
                    k = medium if run_busy[r] else coarse
                    next_tick[r] = min((tick // k + 1) * k, limit)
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


@_jit
def _containers() -> tuple[Dict, List, Dict]:
    """The ledger's typed containers (open spans, closed spans, allowed pairs), made in compiled code.

    Made from Python, numba's typed containers compile their methods on first use (0.6 s a
    process); made here they come from the cache, and only compiled code touches them.
    """
    return (Dict.empty(key_type=types.int64, value_type=_SPAN), List.empty_list(_CLOSED),
            Dict.empty(key_type=types.int64, value_type=types.int64))


@_jit
def _allow(allowed: Dict, a: np.ndarray, b: np.ndarray, big_j: int) -> None:
    """Only these pairs are searched."""
    for q in range(a.size):
        allowed[min(a[q], b[q]) * big_j + max(a[q], b[q])] = 1


@_jit
def _span_rows(open_: Dict, closed: List, big_j: int, n: int, prev_t: np.ndarray) -> np.ndarray:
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


@dataclass(frozen=True)
class SpanRow:
    """One span closer than Eq. 6: indices of leader and follower (the one that left first leads), s, m."""

    leader: int
    follower: int
    start: float
    end: float
    min_distance: float
    threshold: float


class Ledger:
    """Pair analysis of R runs of N jumpers each (jumper r·N + k is slot k of run r), fed sample by sample.

    systems: the R·N systems (their parachutes give Eq. 6 and the parts); report: (P, 2) pairs
    of global indices (leader slot, follower slot) whose critical distance, minimum and
    clearance are kept; search: "all" (every pair's Eq. 6 spans), "none", or a sequence of
    (a, b) pairs to search only.
    """

    def __init__(self, systems: Sequence[System], *, runs: int = 1, report: np.ndarray,
                 search: str | Sequence[tuple[int, int]] = "all") -> None:
        big_j = len(systems)
        if runs < 1 or big_j % runs:
            raise ValueError(f"{big_j} systems do not split into {runs} runs")
        self.systems = list(systems)
        self.runs, self.n = runs, big_j // runs
        chutes = [s.parachute for s in self.systems]
        self.d0 = np.array([c.nominal_diameter for c in chutes], dtype=float)
        self.l0 = np.array([c.system_length for c in chutes], dtype=float)
        self.deployed = np.array([c.deployed_length for c in chutes], dtype=float)
        by_run = lambda a: a.reshape(runs, self.n).max(axis=1)  # noqa: E731
        self.reach = np.asarray(safety_distance(by_run(self.d0), by_run(self.l0)), dtype=float)
        self.open, self.closed, self.allowed = _containers()
        if isinstance(search, str):
            if search not in ("all", "none"):
                raise ValueError(f"search: 'all', 'none' or a list of pairs, got {search!r}")
            self.search = 1 if search == "all" else 0
        else:
            self.search = 2
            pairs = np.asarray(list(search), dtype=np.int64).reshape(-1, 2)
            _allow(self.allowed, pairs[:, 0].copy(), pairs[:, 1].copy(), big_j)
        rep = np.asarray(report, dtype=np.int64).reshape(-1, 2)
        self.rep_a, self.rep_b = rep[:, 0].copy(), rep[:, 1].copy()
        members = np.concatenate([self.rep_a, self.rep_b])
        order = np.argsort(members, kind="stable")
        self.rep_idx = (order % max(len(rep), 1)).astype(np.int64)
        self.rep_ptr = np.searchsorted(members[order], np.arange(big_j + 1)).astype(np.int64)
        p = len(rep)
        self.t2, self.crit, self.crit_cl = np.full(p, np.nan), np.full(p, np.nan), np.full(p, np.nan)
        self.crit_thr = np.asarray(safety_distance(self.d0[self.rep_a], self.l0[self.rep_b]), dtype=float)
        self.swapped = np.zeros(p, dtype=np.bool_)
        self.dmin, self.tmin = np.full(p, np.inf), np.full(p, np.nan)
        self.cl, self.cl_t = np.full(p, np.inf), np.full(p, np.nan)
        self.exit_t = np.full(big_j, np.nan)
        self.lo, self.hi = np.zeros(runs, dtype=np.int64), np.zeros(runs, dtype=np.int64)
        self.prev_t = np.full(runs, np.nan)
        self.prev_pos, self.prev_vel = np.zeros((big_j, 3)), np.zeros((big_j, 3))
        self.prev_phase = np.zeros(big_j, dtype=np.int64)
        self.inside = np.zeros(runs, dtype=np.bool_)
        self.closest = np.full(runs, np.inf)
        self.stamp = 0.0
        self.last_t = np.full(runs, np.nan)

    def update(self, *, t: float, position: np.ndarray, velocity: np.ndarray, phase: np.ndarray,
               events: Sequence[Event], parts: SystemParts | None, due: np.ndarray | None = None) -> None:
        """Take the sample at t (s) of the runs `due` (default: all).

        position, velocity (J, 3) m and m/s over the ground; phase (J,); events: those runs'
        events since their previous sample; parts: Engine.parts() (None: no clearances).
        """
        self.stamp += 1.0
        due = np.ones(self.runs, dtype=np.bool_) if due is None else np.asarray(due, dtype=np.bool_)
        k = len(events)
        ev_j = np.fromiter((e.jumper for e in events), np.int64, k)
        ev_ph = np.fromiter((int(e.phase) for e in events), np.int64, k)
        ev_t = np.fromiter((e.time for e in events), float, k)
        ev_pos = np.array([e.position for e in events], dtype=float).reshape(k, 3)
        ev_vel = np.array([e.velocity for e in events], dtype=float).reshape(k, 3)
        if parts is None:
            z1, z3 = np.zeros(1), np.zeros((1, 3))
            geo = (z3, z1, z1, z1)
        else:
            geo = tuple(np.ascontiguousarray(g, dtype=float) for g in (parts.direction, parts.segment, parts.disc_at,
                                                                       parts.radius))
        _update(float(t), self.stamp, self.n, due, np.ascontiguousarray(position, dtype=float),
                np.ascontiguousarray(phase, dtype=np.int64), parts is not None, *geo, ev_j, ev_ph, ev_t, ev_pos,
                ev_vel, self.d0, self.l0, self.deployed, self.reach, self.search, self.allowed, self.exit_t,
                self.lo, self.hi, self.prev_t, self.prev_pos, self.prev_vel,
                np.ascontiguousarray(velocity, dtype=float), self.prev_phase, self.rep_a, self.rep_b, self.rep_ptr,
                self.rep_idx, self.t2, self.crit, self.crit_thr, self.crit_cl, self.swapped, self.dmin, self.tmin,
                self.cl, self.cl_t, self.open, self.closed, self.inside, self.closest)

    def fly(self, engine: Engine, *, t_max: float, strict: bool = True) -> np.ndarray:
        """Fly the engine's R runs to the ground (or t_max, s) with this ledger fed at every sample.

        The engine holds this ledger's systems (R runs of N); each run is sampled on its own
        grid by ``run.simulate``'s rule, so a run's results do not depend on the batch it flies
        in. Afterwards the engine is at the last sample, its events collected. Returns (R,)
        whether each run failed (a state that stopped being finite or plausible: with strict
        the engine's NumericalError is raised instead).
        """
        limit = round(t_max / engine.dt)
        next_tick = np.zeros(self.runs, dtype=np.int64)
        active = np.ones(self.runs, dtype=np.bool_)
        failed = np.zeros(self.runs, dtype=np.bool_)
        e = engine
        tick, bad = _fly(e.state, e._kernel_phase, e.ticks, e.params, e.p.lines, *e.wind, e.dt, e.medium_ticks,
                         e.coarse_ticks, SETTLE_TIME, e._summary, e._events, e.current, e.status, e.prev, e.phase,
                         e._pos, e._vel, e._ell, e._dir, e._segment, e._disc_at, e._radius, e._busy, limit, strict,
                         self.n, next_tick, active, failed, True, self.d0, self.l0, self.deployed, self.reach,
                         self.search, self.allowed, self.exit_t, self.lo, self.hi, self.prev_t, self.prev_pos,
                         self.prev_vel, self.prev_phase, self.rep_a, self.rep_b, self.rep_ptr, self.rep_idx, self.t2,
                         self.crit, self.crit_thr, self.crit_cl, self.swapped, self.dmin, self.tmin, self.cl,
                         self.cl_t, self.open, self.closed, self.inside, self.closest)
        engine.tick = int(tick)
        engine._view()
        engine._collect()
        if bad >= 0:
            raise engine.numerical_error(int(bad))
        return failed

    # -- results ------------------------------------------------------------------------------
    def minimum(self) -> tuple[np.ndarray, np.ndarray]:
        """(P,) each report pair's closest approach (m; the critical instant included) and its time (s)."""
        dmin = np.where(np.isfinite(self.dmin), self.dmin, np.nan)
        tmin = np.where(np.isfinite(self.dmin), self.tmin, np.nan)
        crit_closer = np.isfinite(self.crit) & ~(self.crit >= dmin)
        return np.where(crit_closer, self.crit, dmin), np.where(crit_closer, self.t2, tmin)

    def clearance(self) -> np.ndarray:
        """(P,) nearest distance between each report pair's parts over the descent, m (NaN: never both up)."""
        return np.where(np.isfinite(self.cl), self.cl, np.nan)

    def any_breach(self) -> np.ndarray:
        """(R,) whether any pair of each run came closer than its Eq. 6 distance (a critical distance included)."""
        with np.errstate(invalid="ignore"):
            crit_in = (self.crit < self.crit_thr).reshape(self.runs, -1).any(axis=1) if self.crit.size else False
        return self.inside | crit_in

    def closest_approach(self) -> np.ndarray:
        """(R,) the closest any two systems of each run came, m (NaN: never two in the air).

        Exact wherever it is within the run's largest Eq. 6 distance (the search's reach), the
        report pairs' closest otherwise.
        """
        crit = np.where(np.isnan(self.crit), np.inf, self.crit).reshape(self.runs, -1)
        best = np.fmin(self.closest, crit.min(axis=1, initial=np.inf))
        return np.where(np.isfinite(best), best, np.nan)

    def spans(self) -> list[SpanRow]:
        """Every span closer than Eq. 6 so far (open ones end at their run's last sample), in time order."""
        rows = _span_rows(self.open, self.closed, len(self.systems), self.n, self.prev_t)
        out = [SpanRow(int(a), int(b), float(s), float(e), float(d), float(thr)) for a, b, s, e, d, thr in rows]
        return sorted(out, key=lambda r: (r.start, r.leader, r.follower))
