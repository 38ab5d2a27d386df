"""Who is near whom at one instant: Eq. 6, the compiled neighbour search and the monitor's tick.

``safety_distance`` is the one statement of Eq. 6. ``sweep`` finds every pair of a set of
jumpers within a reach (a sort-and-sweep along their widest axis: each is compared only with
those after it in that order whose coordinate is within reach), compiled; the pair ledger calls
it at every sample, ``close_pairs`` and ``near_pairs`` at one tick (the monitor, `analyze`).
``evaluate_tick`` is the monitor's evaluation of a tick, testable without DDS.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from para_sim_ros.cluster import clearance
from para_sim_ros.physics.jit import Real, compiled
from para_sim_ros.physics.parameters import Parachute

_jit = compiled(errors="python")


def safety_distance(leader_d0: Real, follower_l0: Real) -> Real:
    """S = D0/2 + L0, m (Eq. 6): the inflated leader's radius plus the deployed follower's length.

    The one statement of Eq. 6 (plain arithmetic: numpy columns and the compiled ledger alike).
    """
    s: Real = leader_d0 / 2.0 + follower_l0
    return s


#: Eq. 6 compiled (the pair ledger's kernels call it).
eq6 = _jit(safety_distance)


#: The sweep sorts by insertion (stable, as np.argsort's mergesort) while it shifts at most
#: SORT_SHIFTS_PER_ITEM × m + SORT_SHIFTS_SMALL times, else by the mergesort: jumpers come in
#: exit order, which runs along the track, so a stick's order is nearly sorted already (a
#: 1,000-jumper jump sorted ~420 keys at each of ~20,000 samples), and any run of up to 32
#: (32·31/2 = 496 shifts) is sorted without np.argsort's allocations.
SORT_SHIFTS_PER_ITEM = 8
SORT_SHIFTS_SMALL = 512


@_jit
def sweep(pos: np.ndarray, idx: np.ndarray, reach: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs of the jumpers idx within `reach` m of each other: (i, j, distance), i < j as indices.

    Sort-and-sweep along the axis of widest spread: each jumper is compared only with those
    after it in that order whose coordinate is within reach (``sweep_into``, its buffers made here).
    """
    m = idx.size
    cap = 4 * m + 16
    n, out_i, out_j, out_d = sweep_into(pos, idx, m, reach, np.empty(m), np.empty(m, np.int64),
                                        np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap))
    return out_i[:n], out_j[:n], out_d[:n]


@_jit
def sweep_into(pos: np.ndarray, idx: np.ndarray, m: int, reach: float, key: np.ndarray, order: np.ndarray,
               out_i: np.ndarray, out_j: np.ndarray,
               out_d: np.ndarray) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """``sweep`` over idx[:m] into the caller's buffers: key, order (at least m); out_* grown if full.

    Returns (pairs found, out_i, out_j, out_d): the out arrays are the ones given unless they
    had to grow. A caller that sweeps at every sample makes its buffers once.
    """
    axis, widest = 0, -1.0
    for c in range(3):
        lo, hi = np.inf, -np.inf
        for q in range(m):
            v = pos[idx[q], c]
            lo, hi = min(lo, v), max(hi, v)
        if m and hi - lo > widest:
            axis, widest = c, hi - lo
    for q in range(m):
        key[q] = pos[idx[q], axis]
    sort_order(key, m, order)
    cap = out_i.size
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
                    cap = 2 * cap + 16
                    out_i, out_j, out_d = _grow(out_i, cap), _grow(out_j, cap), _grow(out_d, cap)
                out_i[n], out_j[n], out_d[n] = min(a, b), max(a, b), math.sqrt(d2)
                n += 1
    return n, out_i, out_j, out_d


@_jit
def sort_order(key: np.ndarray, m: int, order: np.ndarray) -> None:
    """order[:m]: the permutation that sorts key[:m] as np.argsort(kind="mergesort") does (stable, NaN last).

    By insertion while the keys come nearly sorted (a stick in exit order, along its track), at
    most SORT_SHIFTS_PER_ITEM × m + SORT_SHIFTS_SMALL shifts; else by the mergesort itself.
    """
    budget = SORT_SHIFTS_PER_ITEM * m + SORT_SHIFTS_SMALL
    for q in range(m):
        order[q] = q
        w = q
        while w > 0 and budget > 0 and _after(key[order[w - 1]], key[q]):  # equal keys keep their order
            order[w] = order[w - 1]
            w -= 1
            budget -= 1
        order[w] = q
        if budget == 0:  # far from sorted: the mergesort (the same permutation)
            order[:m] = np.argsort(key[:m], kind="mergesort")
            break


@_jit
def _after(x: float, y: float) -> bool:
    """Whether x sorts after y as numpy sorts: by value, NaN last (a failed run's jumpers are still swept)."""
    return x > y or (math.isnan(x) and not math.isnan(y))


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
    i, j, d = sweep(pos, np.arange(n, dtype=np.int64), reach)
    hit = d < safety_distance(np.asarray(d0)[i], np.asarray(l0)[j])
    return i[hit], j[hit], d[hit]


def near_pairs(positions: np.ndarray, *, within: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (i < j) of the (n, 3) positions within `within` m: (i, j, distance m), by the same sweep."""
    pos = np.ascontiguousarray(positions, dtype=float)
    if pos.shape[0] < 2 or not within >= 0.0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)
    return sweep(pos, np.arange(pos.shape[0], dtype=np.int64), float(within))


@dataclass(frozen=True)
class TickPairs:
    """One tick's verdict on the systems in the air (indices into the arrays given, exit order: i leads).

    The breaches: (i, j) closer than Eq. 6, their distance m, threshold m and parts' clearance m
    (the parts drawn from the phase events: never nearer than they are).
    """

    i: np.ndarray
    j: np.ndarray
    distance: np.ndarray
    threshold: np.ndarray
    clearance: np.ndarray


def near_contacts(*, position: np.ndarray, direction: np.ndarray, segment: np.ndarray, disc_at: np.ndarray,
                  radius: np.ndarray, limit: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (i < j) of n systems whose parts (as given: the engine's, or as recorded) come within `limit` m.

    (i, j, clearance m): the sweep over the pairs whose parts could reach (their balls), then
    each pair's exact clearance (cluster.clearance), bounded by the limit.
    """
    pos = np.ascontiguousarray(position, dtype=float)
    reach = clearance.reach(segment, radius)  # each jumper's parts lie within this ball about it
    ni, nj, nd = near_pairs(pos, within=2.0 * float(reach.max(initial=0.0)) + limit)
    keep = nd - reach[ni] - reach[nj] <= limit
    ni, nj = ni[keep], nj[keep]
    near = clearance.pair_clearances(position=pos, direction=direction, segment=segment, disc_at=disc_at,
                                     radius=radius, i=ni, j=nj, bound=np.nextafter(limit, np.inf))
    within = near <= limit
    return ni[within], nj[within], near[within]


def evaluate_tick(*, position: np.ndarray, direction: np.ndarray, parachutes: Sequence[Parachute],
                  phase: np.ndarray, t: float, stretch: Mapping[int, tuple[float, float]]) -> TickPairs:
    """The monitor's Eq. 6 evaluation of one tick of n airborne systems, seen through poses and phase events.

    position, direction (n, 3) m and unit path; phase (n,) codes at t (s); stretch: system ->
    (line-stretch time s, speed m/s) from its event. Eq. 6 pairs by the compiled sweep, each with
    its parts' clearance, the parts drawn as ``clearance.observed_parts`` draws them (the tick's
    poses come before its recorded parts; near contact waits for those: ``near_contacts``).
    """
    pos = np.ascontiguousarray(position, dtype=float)
    const = clearance.constants(parachutes)
    d0, l0 = const[:, 8], const[:, 6]
    ii, jj, dd = close_pairs(pos, d0=d0, l0=l0)
    segment, disc_at, radius = clearance.observed_parts(parachutes=const, phase=np.asarray(phase)[None],
                                                        t=np.array([t]), stretch=stretch)
    breach_cl = clearance.pair_clearances(position=pos, direction=direction, segment=segment[0], disc_at=disc_at[0],
                                          radius=radius[0], i=ii, j=jj)
    return TickPairs(ii, jj, dd, np.asarray(safety_distance(d0[ii], l0[jj]), dtype=float), breach_cl)
