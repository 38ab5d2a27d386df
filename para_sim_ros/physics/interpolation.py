"""Cubic Hermite interpolation of positions from states at two times: the one interpolant of the package.

``cubic`` is the one statement of the cubic, plain arithmetic: numpy runs it on arrays
(``hermite``), numba compiles it for one jumper (``hermite_row``: the engine's view;
``hermite_between``: the pair ledger, a trajectory's positions between samples).
"""

from __future__ import annotations

import numpy as np

from para_sim_ros.physics.jit import compiled

#: The per-jumper interpolants allocate nothing: no reference counts (physics/jit.py).
_kernel = compiled(refcounts=False)


def cubic(s: np.ndarray | float, hh: np.ndarray | float, pa: np.ndarray | float, va: np.ndarray | float,
          pb: np.ndarray | float, vb: np.ndarray | float) -> tuple[np.ndarray | float, np.ndarray | float]:
    """Position (m) and velocity (m/s) of the cubic at s = (t − ta)/hh in [0, 1] of a span of hh > 0 s.

    The cubic matches both ends' positions pa, pb and velocities va, vb, so its error is O(h⁴)
    in position; the velocity is its time derivative (ds/dt = 1/hh).
    """
    s2, s3 = s * s, s * s * s
    pos = (2 * s3 - 3 * s2 + 1) * pa + (s3 - 2 * s2 + s) * hh * va + (-2 * s3 + 3 * s2) * pb + (s3 - s2) * hh * vb
    vel = ((6 * s - 6 * s2) * (pb - pa)) / hh + (3 * s2 - 4 * s + 1) * va + (3 * s2 - 2 * s) * vb
    return pos, vel


_cubic = _kernel(cubic)
#: The view's interpolant, compiled into the view (physics/jit.py: an inlined function takes its
#: caller's error model, and the view's is numpy's, as its own is).
_inlined = compiled(refcounts=False, inline=True)
_cubic_inlined = _inlined(cubic)


def hermite(t: float, ta: np.ndarray | float, pa: np.ndarray, va: np.ndarray, tb: np.ndarray | float,
            pb: np.ndarray, vb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position (m) and velocity (m/s) at time t between (ta, pa, va) and (tb, pb, vb).

    Times in s; positions and velocities (..., 3) with one row per time pair; where tb <= ta it
    returns the start.
    """
    ta, tb = np.asarray(ta, dtype=float), np.asarray(tb, dtype=float)
    h = tb - ta
    safe = np.where(h > 0.0, h, 1.0)
    s = np.where(h > 0.0, (t - ta) / safe, 0.0)[..., None]
    hh = np.where(h > 0.0, h, 0.0)[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        pos, vel = cubic(s, hh, pa, va, pb, vb)
    return np.asarray(pos, dtype=float), np.where(hh > 0.0, vel, va)


@_inlined
def _span(t: float, ta: float, tb: float) -> tuple[float, float]:
    """(s, hh) of ``cubic`` for time t in a span from ta to tb, s; (0, 0) for an empty span."""
    h = tb - ta
    return ((t - ta) / h if h > 0.0 else 0.0), (h if h > 0.0 else 0.0)


@_inlined
def hermite_row(t: float, ta: float, pa: np.ndarray, va: np.ndarray, a: int, tb: float, pb: np.ndarray,
                vb: np.ndarray, b: int, pos: np.ndarray, vel: np.ndarray, j: int) -> None:
    """``hermite`` for one jumper, its ends and its output rows of (N, 3) arrays, by index.

    Start: row a of pa and va; end: row b of pb and vb; written into row j of pos and vel
    (which may be the end's arrays: the engine's view). No array view is made (each costs two
    atomic reference counts: dynamics.wind_at).
    """
    s, hh = _span(t, ta, tb)
    for c in range(3):  # both read before either is written
        pc, vc = _cubic_inlined(s, hh, pa[a, c], va[a, c], pb[b, c], vb[b, c])
        pos[j, c], vel[j, c] = pc, (vc if hh > 0.0 else va[a, c])


@_kernel
def hermite_between(j: int, t: float, ta: float, pa: np.ndarray, va: np.ndarray, tb: float, pb: np.ndarray,
                    vb: np.ndarray, ev_j: np.ndarray, ev_t: np.ndarray, ev_pos: np.ndarray, ev_vel: np.ndarray,
                    out: np.ndarray) -> None:
    """Jumper j's position at t from the samples (ta, pa, va), (tb, pb, vb) bracketing it, into out (3,).

    Its events (ev_*: jumper, time, position, velocity rows) strictly inside the interval are
    exact samples: the cubic runs between the two knots around t.
    """
    pa_, va_, pb_, vb_ = pa, va, pb, vb
    for e in range(ev_j.size):
        if ev_j[e] == j and ta < ev_t[e] < tb:
            if t <= ev_t[e]:
                tb, pb_, vb_ = ev_t[e], ev_pos[e], ev_vel[e]
            else:
                ta, pa_, va_ = ev_t[e], ev_pos[e], ev_vel[e]
    s, hh = _span(t, ta, tb)
    for c in range(3):  # the cubic's position only
        out[c] = _cubic(s, hh, pa_[c], va_[c], pb_[c], vb_[c])[0]
