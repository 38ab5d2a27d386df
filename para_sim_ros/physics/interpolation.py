"""Cubic Hermite interpolation of positions from states at two times: the one interpolant of the package."""

from __future__ import annotations

import numpy as np


def hermite(t: float, ta: np.ndarray | float, pa: np.ndarray, va: np.ndarray, tb: np.ndarray | float,
            pb: np.ndarray, vb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position (m) and velocity (m/s) at time t between (ta, pa, va) and (tb, pb, vb).

    Times in s; positions and velocities (..., 3) with one row per time pair. The cubic matches
    both ends' positions and velocities, so its error is O(h⁴) in position; where tb <= ta it
    returns the start.
    """
    ta, tb = np.asarray(ta, dtype=float), np.asarray(tb, dtype=float)
    h = tb - ta
    safe = np.where(h > 0.0, h, 1.0)
    s = np.where(h > 0.0, (t - ta) / safe, 0.0)[..., None]
    hh = np.where(h > 0.0, h, 0.0)[..., None]
    s2, s3 = s * s, s * s * s
    pos = (2 * s3 - 3 * s2 + 1) * pa + (s3 - 2 * s2 + s) * hh * va + (-2 * s3 + 3 * s2) * pb + (s3 - s2) * hh * vb
    # d/dt of the same cubic (ds/dt = 1/h)
    vel = np.where(hh > 0.0, ((6 * s - 6 * s2) * (pb - pa)) / np.where(hh > 0.0, hh, 1.0), 0.0) \
        + (3 * s2 - 4 * s + 1) * va + (3 * s2 - 2 * s) * vb
    vel = np.where(hh > 0.0, vel, va)
    return pos, vel
