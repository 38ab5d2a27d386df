"""The sleepers' sweep: which sleepers of a run an awake or freshly bounded jumper may reach (issue 17).

cluster/sleepers.py decides who sleeps and when one wakes; this is its one spatial search. Each
jumper is measured at its *probe* within its bound ρ (an awake one at its exact position, ρ = 0;
a sleeper at its step's start, ρ its step's bound), and a pair is woken where the two may come
within `far` of each other. A pair of two sleepers neither of them fresh (bounded anew this
sample) is as it was at its last look, so only the pairs of the awake and the fresh are looked
at: swept along one axis out to far plus the two largest bounds (any axis finds every pair, the
widest fewest). Between full sweeps each run keeps its sleepers in an index in key order along
that axis; where few of them are fresh, the fresh go into it and the awake and the fresh are
swept against it alone.
"""

from __future__ import annotations

import math

import numpy as np

from para_sim_ros.cluster.neighbours import sort_order
from para_sim_ros.physics.jit import compiled

_jit = compiled(errors="python")
#: numpy's error model, as the view's ground velocity compiled in beside it has (physics/jit.py).
_numpy = compiled(refcounts=False)

#: Relative and absolute room (m) added to every bound: rounding never makes a bound too small.
ROOM_REL, ROOM_ABS = 1e-9, 1e-6
#: A run's fresh sleepers go into its sweep index while at most one in this many of it is fresh, else it is made anew.
FRESH_SHARE = 8


@_numpy
def gap(a: np.ndarray, i: int, c0: int, b: np.ndarray, k: int) -> float:
    """|a[i, c0:c0+3] − b[k, 0:3]|, m (rows by index: no array view)."""
    dx, dy, dz = a[i, c0] - b[k, 0], a[i, c0 + 1] - b[k, 1], a[i, c0 + 2] - b[k, 2]
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@_jit
def wake_both(a: int, b: int, asleep: np.ndarray, out: np.ndarray, m_out: int) -> int:
    """Mark a and b awake (those asleep), listed in out; returns the count in out."""
    for s in (a, b):
        if asleep[s]:
            asleep[s] = False
            out[m_out] = s
            m_out += 1
    return m_out


@_jit
def _wake_pair(a: int, b: int, probe: np.ndarray, rho: np.ndarray, asleep: np.ndarray, far: float,
               out: np.ndarray, m_out: int) -> int:
    """Wake a and b if asleep and their pair may be within far (m) of each other; returns the count in out."""
    if gap(probe, a, 0, probe, b) - rho[a] - rho[b] < far:
        m_out = wake_both(a, b, asleep, out, m_out)
    return m_out


@_jit
def widest_axis(probe: np.ndarray, idx: np.ndarray) -> int:
    """The axis (0-2) along which the probes of idx spread widest: the sweep's, for fewest pairs."""
    axis, widest = 0, -1.0
    for c in range(3):
        lo, hi = np.inf, -np.inf
        for q in range(idx.size):
            v = probe[idx[q], c]
            lo, hi = min(lo, v), max(hi, v)
        if hi - lo > widest:
            axis, widest = c, hi - lo
    return axis


@_jit
def _sweep_active(probe: np.ndarray, idx: np.ndarray, axis: int, rho: np.ndarray, asleep: np.ndarray,
                  fresh: np.ndarray, far: float, radius: float, out: np.ndarray, m_out: int, sl_key: np.ndarray,
                  sl_idx: np.ndarray) -> tuple[int, int]:
    """Wake every sleeper of idx that may be within far of another jumper (each at its probe, within its rho).

    Swept along axis out to radius (far plus the two largest bounds; any axis finds every pair,
    the widest fewest). A pair of two sleepers neither of them fresh is as it was at its last
    look, so only the pairs of an awake or fresh jumper are looked at: each from its forward
    scan, a quiet sleeper also from behind. The sleepers left, in key order, go to sl_key and
    sl_idx (the run's index: ``_sweep_known``). Returns (the count in out, the sleepers indexed).
    """
    m = idx.size
    key, order = np.empty(m), np.empty(m, dtype=np.int64)
    for q in range(m):
        key[q] = probe[idx[q], axis]
    sort_order(key, m, order)
    for u in range(m):
        a = idx[order[u]]
        if asleep[a] and not fresh[a]:
            continue
        ka = key[order[u]]
        for w in range(u + 1, m):
            if key[order[w]] - ka > radius:
                break
            b = idx[order[w]]
            if asleep[a] or asleep[b]:
                m_out = _wake_pair(a, b, probe, rho, asleep, far, out, m_out)
        for w in range(u - 1, -1, -1):
            if ka - key[order[w]] > radius:
                break
            b = idx[order[w]]
            if asleep[b] and not fresh[b]:
                m_out = _wake_pair(a, b, probe, rho, asleep, far, out, m_out)
    count = 0
    for u in range(m):
        if asleep[idx[order[u]]]:
            sl_key[count], sl_idx[count] = key[order[u]], idx[order[u]]
            count += 1
    return m_out, count


@_jit
def _sweep_known(probe: np.ndarray, awake: np.ndarray, axis: int, sl_key: np.ndarray, sl_idx: np.ndarray,
                 rho: np.ndarray, asleep: np.ndarray, far: float, radius: float, out: np.ndarray, m_out: int) -> int:
    """``_sweep_active`` against a run's index: each jumper of `awake` (its awake, or its fresh sleepers) in turn.

    The index (sl_key, sl_idx in key order along axis: the sleepers of the last full sweep and
    the fresh added since) holds every sleeper of the run, each at its probe's key: one that
    fell asleep since is fresh at its next sample, and goes in then. Only pairs of a jumper of
    `awake` and a sleeper are looked at (two quiet sleepers are as they were); those woken
    since are passed over. Returns the count in out.
    """
    for q in range(awake.size):
        a = awake[q]
        ka = probe[a, axis]
        for w in range(np.searchsorted(sl_key, ka - radius), sl_key.size):
            if sl_key[w] - ka > radius:
                break
            b = sl_idx[w]
            if b != a and asleep[b]:
                m_out = _wake_pair(a, b, probe, rho, asleep, far, out, m_out)
    return m_out


@_jit
def by_run(lst: np.ndarray, n: int, sleepers: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The jumpers of lst of the runs with sleepers, grouped by run (order kept), and where each run's start."""
    runs = sleepers.size
    count = np.zeros(runs, dtype=np.int64)
    for q in range(lst.size):
        if sleepers[lst[q] // n]:
            count[lst[q] // n] += 1
    start = np.zeros(runs + 1, dtype=np.int64)
    for r in range(runs):
        start[r + 1] = start[r] + count[r]
    out = np.empty(max(start[runs], 1), dtype=np.int64)
    fill = start[:runs].copy()
    for q in range(lst.size):
        r = lst[q] // n
        if sleepers[r]:
            out[fill[r]] = lst[q]
            fill[r] += 1
    return out, start


@_jit
def sweep_run(r: int, n: int, live: np.ndarray, awake: np.ndarray, fresh_r: np.ndarray, probe: np.ndarray,
               rho: np.ndarray, asleep: np.ndarray, fresh: np.ndarray, reach: float, widest: float, axes: np.ndarray,
               sl_key: np.ndarray, sl_idx: np.ndarray, sl_count: np.ndarray, sl_axis: np.ndarray, out: np.ndarray,
               m_out: int) -> int:
    """Run r's sweep (live, awake, fresh_r: its own): against its index, else every jumper of it anew.

    Where its index is along its axis and few of its sleepers are fresh (one that fell asleep,
    not the coarse step's end, where all step), the fresh go into the index at their new keys
    (an old entry stays: a sleeper twice is looked at twice), then the awake and the fresh are
    swept against it (``_sweep_known``); else ``_sweep_active`` over every jumper of the run,
    which makes the index anew.
    """
    far = reach * (1.0 + ROOM_REL) + ROOM_ABS
    radius = far + 2.0 * widest
    lo, count = r * n, sl_count[r]
    axis = axes[r]
    if axis >= 0 and sl_axis[r] == axis and fresh_r.size * FRESH_SHARE <= count and count + fresh_r.size <= n:
        keys, idx = sl_key[lo:lo + n], sl_idx[lo:lo + n]
        for q in range(fresh_r.size):
            f = fresh_r[q]
            k = probe[f, axis]
            w = count
            while w > 0 and keys[w - 1] > k:
                keys[w], idx[w] = keys[w - 1], idx[w - 1]
                w -= 1
            keys[w], idx[w] = k, f
            count += 1
        sl_count[r] = count
        m_out = _sweep_known(probe, awake, axis, keys[:count], idx[:count], rho, asleep, far, radius, out, m_out)
        return _sweep_known(probe, fresh_r, axis, keys[:count], idx[:count], rho, asleep, far, radius, out, m_out)
    if axis < 0:
        axes[r] = axis = widest_axis(probe, live)
    m_out, sl_count[r] = _sweep_active(probe, live, axis, rho, asleep, fresh, far, radius, out, m_out,
                                       sl_key[lo:lo + n], sl_idx[lo:lo + n])
    sl_axis[r] = axis
    return m_out
