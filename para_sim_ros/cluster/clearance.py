"""Clearance: the nearest distance between the parts of two parachute systems (issue 9).

The paper's critical distance is jumper to jumper; the systems are larger than that. Each
system is its jumper (a point), the line (and, before line stretch, bag) segment trailing along
its air-relative path, and, once the canopy opens, the canopy as a disc of its projected
diameter normal to the path at the lines' end. The clearance is the smallest distance between
any part of one and any part of the other: 0 is contact. The disc's rim is a regular polygon of
RIM_EDGES edges, so a rim distance is within r·(1 − cos(π/RIM_EDGES)) (0.8 % of r) of the circle's.
All functions are vectorised over leading axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Edges of the polygon standing for a canopy's rim.
RIM_EDGES = 16
_EPS = 1e-12


@dataclass(frozen=True)
class Parts:
    """One system's parts, arrays over leading axes (…, 3) and (…,): m.

    jumper: the jumper; tail: the far end of the line/bag segment; centre, normal, radius: the
    canopy disc (radius 0 before it opens).
    """

    jumper: np.ndarray
    tail: np.ndarray
    centre: np.ndarray
    normal: np.ndarray
    radius: np.ndarray

    def take(self, idx: np.ndarray) -> Parts:
        """The parts of systems idx."""
        return Parts(self.jumper[idx], self.tail[idx], self.centre[idx], self.normal[idx], self.radius[idx])


def parts(*, position: np.ndarray, direction: np.ndarray, segment: np.ndarray, disc_at: np.ndarray,
          radius: np.ndarray) -> Parts:
    """Parts of systems at position (…, 3) m flying along unit direction (…, 3).

    segment: the line/bag segment's length behind the jumper, m; disc_at: the canopy disc's
    distance behind the jumper, m; radius: its projected radius, m.
    """
    e = direction / np.maximum(np.linalg.norm(direction, axis=-1, keepdims=True), _EPS)
    return Parts(position, position - segment[..., None] * e, position - disc_at[..., None] * e, e,
                 np.asarray(radius, dtype=float))


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A · b over the last axis."""
    return (a * b).sum(axis=-1)


def point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance, m, from points p to segments [a, b]."""
    ab = b - a
    t = np.clip(_dot(p - a, ab) / np.maximum(_dot(ab, ab), _EPS), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


def segment_segment(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> np.ndarray:
    """Distance, m, between segments [a0, a1] and [b0, b1] (clamped closest points; parallel safe)."""
    u, v, w = a1 - a0, b1 - b0, a0 - b0
    a, b, c, d, e = _dot(u, u), _dot(u, v), _dot(v, v), _dot(u, w), _dot(v, w)
    den = a * c - b * b
    s = np.where(den > _EPS * np.maximum(a * c, _EPS), (b * e - c * d) / np.where(den > 0, den, 1.0), 0.0)
    s = np.clip(s, 0.0, 1.0)
    t = np.clip((b * s + e) / np.maximum(c, _EPS), 0.0, 1.0)
    s = np.clip((b * t - d) / np.maximum(a, _EPS), 0.0, 1.0)  # re-clamp s for the clamped t
    return np.linalg.norm(w + s[..., None] * u - t[..., None] * v, axis=-1)


def point_disc(p: np.ndarray, c: np.ndarray, n: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Distance, m, from points p to discs (centre c, unit normal n, radius r)."""
    d = p - c
    h = _dot(d, n)
    radial = d - h[..., None] * n
    rho = np.linalg.norm(radial, axis=-1)
    out = np.maximum(rho - r, 0.0)
    return np.sqrt(h * h + out * out)


_ANGLES = np.linspace(0.0, 2.0 * np.pi, RIM_EDGES + 1)
_COS, _SIN = np.cos(_ANGLES)[:, None], np.sin(_ANGLES)[:, None]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A × b over the last axis (numpy's cross is slow on small arrays)."""
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1], a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _rim(c: np.ndarray, n: np.ndarray, r: np.ndarray) -> np.ndarray:
    """(…, RIM_EDGES + 1, 3) polygon vertices of the discs' rims (closed)."""
    helper = np.where(np.abs(n[..., 2:3]) < 0.9, np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
    u = _cross(n, helper)
    u /= np.maximum(np.sqrt(_dot(u, u))[..., None], _EPS)
    w = _cross(n, u)
    return c[..., None, :] + r[..., None, None] * (_COS * u[..., None, :] + _SIN * w[..., None, :])


def segment_disc(a0: np.ndarray, a1: np.ndarray, c: np.ndarray, n: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Distance, m, between segments [a0, a1] and discs: 0 if the segment pierces the disc."""
    h0, h1 = _dot(a0 - c, n), _dot(a1 - c, n)
    crossing = (h0 * h1) <= 0.0
    t = np.where(np.abs(h0 - h1) > _EPS, h0 / np.where(np.abs(h0 - h1) > _EPS, h0 - h1, 1.0), 0.0)
    hit = a0 + np.clip(t, 0.0, 1.0)[..., None] * (a1 - a0)
    pierces = crossing & (np.linalg.norm(hit - c, axis=-1) <= r)
    ends = np.minimum(point_disc(a0, c, n, r), point_disc(a1, c, n, r))
    rim = _rim(c, n, r)
    edges = segment_segment(a0[..., None, :], a1[..., None, :], rim[..., :-1, :], rim[..., 1:, :]).min(axis=-1)
    return np.where(pierces, 0.0, np.minimum(ends, edges))


def disc_disc(c1: np.ndarray, n1: np.ndarray, r1: np.ndarray, c2: np.ndarray, n2: np.ndarray,
              r2: np.ndarray) -> np.ndarray:
    """Distance, m, between two discs: the nearer of either rim to the other disc (0 if they cut)."""
    rim1, rim2 = _rim(c1, n1, r1), _rim(c2, n2, r2)
    e12 = segment_disc(rim1[..., :-1, :], rim1[..., 1:, :], c2[..., None, :], n2[..., None, :], r2[..., None])
    e21 = segment_disc(rim2[..., :-1, :], rim2[..., 1:, :], c1[..., None, :], n1[..., None, :], r1[..., None])
    return np.minimum(e12.min(axis=-1), e21.min(axis=-1))


def clearance(a: Parts, b: Parts) -> np.ndarray:
    """Nearest distance, m, between the parts of systems a and b (paired along the leading axes)."""
    d = np.minimum(segment_segment(a.jumper, a.tail, b.jumper, b.tail),  # covers the two jumpers too
                   np.minimum(segment_disc(a.jumper, a.tail, b.centre, b.normal, b.radius),
                              segment_disc(b.jumper, b.tail, a.centre, a.normal, a.radius)))
    both = (a.radius > 0.0) & (b.radius > 0.0)
    if np.any(both):
        dd = disc_disc(a.centre[both], a.normal[both], a.radius[both], b.centre[both], b.normal[both],
                       b.radius[both])
        d = d.copy()
        d[both] = np.minimum(d[both], dd)
    return d


def reach(segment: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """How far, m, a system's parts reach from its jumper: no part is farther than this."""
    return np.sqrt(segment * segment + radius * radius)
