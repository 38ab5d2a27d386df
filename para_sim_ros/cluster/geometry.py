"""The distances between the parts of two systems: points, segments and discs (the clearance's geometry).

Plain scalar code on 3-vectors, compiled by numba. The kernels allocate nothing and count no
references (physics/jit.py): their rims and work rows come from ``scratch()``, made once by
whoever loops over pairs (the clearance of a monitor's tick of 700 pairs took 4.3 ms with a rim
and three buffers made per pair). A disc's rim is a regular polygon of RIM_EDGES edges, so a
rim distance is within r·(1 − cos(π/RIM_EDGES)) (0.8 % of r) of the circle's.
``cluster.clearance`` draws the parts of whole systems and asks these for their distances.
"""

from __future__ import annotations

import math

import numpy as np

from para_sim_ros.physics.jit import compiled

#: Edges of the polygon standing for a canopy's rim.
RIM_EDGES = 16
#: Below this a length or a squared length is taken as zero (directions, degenerate segments), m.
EPS = 1e-12
#: Rounding allowance of the pruning bounds, m (far above float error, far below any clearance that matters).
_SLACK = 1e-9
_jit = compiled(errors="python")
_kernel = compiled(refcounts=False, errors="python")
#: cos and sin of the rim vertices' angles 2πk/RIM_EDGES (the C library's, as math.cos compiled gives them).
_RIM_COS = np.array([math.cos(2.0 * math.pi * k / RIM_EDGES) for k in range(RIM_EDGES + 1)])
_RIM_SIN = np.array([math.sin(2.0 * math.pi * k / RIM_EDGES) for k in range(RIM_EDGES + 1)])


@_kernel
def point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance, m, from point p to segment [a, b]."""
    abx, aby, abz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    apx, apy, apz = p[0] - a[0], p[1] - a[1], p[2] - a[2]
    t = min(max((apx * abx + apy * aby + apz * abz) / max(abx * abx + aby * aby + abz * abz, EPS), 0.0), 1.0)
    dx, dy, dz = apx - t * abx, apy - t * aby, apz - t * abz
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@_kernel
def segment_segment(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> float:
    """Distance, m, between segments [a0, a1] and [b0, b1] (clamped closest points; parallel safe)."""
    ux, uy, uz = a1[0] - a0[0], a1[1] - a0[1], a1[2] - a0[2]
    vx, vy, vz = b1[0] - b0[0], b1[1] - b0[1], b1[2] - b0[2]
    wx, wy, wz = a0[0] - b0[0], a0[1] - b0[1], a0[2] - b0[2]
    a = ux * ux + uy * uy + uz * uz
    b = ux * vx + uy * vy + uz * vz
    c = vx * vx + vy * vy + vz * vz
    d = ux * wx + uy * wy + uz * wz
    e = vx * wx + vy * wy + vz * wz
    den = a * c - b * b
    s = (b * e - c * d) / den if den > EPS * max(a * c, EPS) else 0.0
    s = min(max(s, 0.0), 1.0)
    t = min(max((b * s + e) / max(c, EPS), 0.0), 1.0)
    s = min(max((b * t - d) / max(a, EPS), 0.0), 1.0)  # re-clamp s for the clamped t
    rx, ry, rz = wx + s * ux - t * vx, wy + s * uy - t * vy, wz + s * uz - t * vz
    return math.sqrt(rx * rx + ry * ry + rz * rz)


@_kernel
def point_disc(p: np.ndarray, c: np.ndarray, n: np.ndarray, r: float) -> float:
    """Distance, m, from point p to the disc (centre c, unit normal n, radius r)."""
    dx, dy, dz = p[0] - c[0], p[1] - c[1], p[2] - c[2]
    h = dx * n[0] + dy * n[1] + dz * n[2]
    rx, ry, rz = dx - h * n[0], dy - h * n[1], dz - h * n[2]
    out = max(math.sqrt(rx * rx + ry * ry + rz * rz) - r, 0.0)
    return math.sqrt(h * h + out * out)


#: Scratch rows of the geometry kernels (SCRATCH_SHAPE): rim-vertex distances and edge bounds of
#: _segment_disc (rows 0, 1), of _disc_disc (rows 2, 3 and 4: its edges of rim 1 then rim 2).
SCRATCH_SHAPE = (5, 2 * RIM_EDGES)


@_jit
def scratch() -> tuple[np.ndarray, np.ndarray]:
    """The buffers of ``pair_clearance_into``: two rims (2, RIM_EDGES + 1, 3) and the work rows SCRATCH_SHAPE."""
    return np.empty((2, RIM_EDGES + 1, 3)), np.empty(SCRATCH_SHAPE)


@_kernel
def _rim_into(c: np.ndarray, n: np.ndarray, r: float, out: np.ndarray) -> None:
    """The (RIM_EDGES + 1, 3) vertices of a disc's rim, closed, into out."""
    hx, hy, hz = (0.0, 0.0, 1.0) if abs(n[2]) < 0.9 else (1.0, 0.0, 0.0)
    ux, uy, uz = n[1] * hz - n[2] * hy, n[2] * hx - n[0] * hz, n[0] * hy - n[1] * hx  # n x helper
    norm = max(math.sqrt(ux * ux + uy * uy + uz * uz), EPS)
    ux, uy, uz = ux / norm, uy / norm, uz / norm
    wx, wy, wz = n[1] * uz - n[2] * uy, n[2] * ux - n[0] * uz, n[0] * uy - n[1] * ux  # n x u
    for k in range(RIM_EDGES + 1):
        ca, sa = _RIM_COS[k], _RIM_SIN[k]
        out[k, 0] = c[0] + r * (ca * ux + sa * wx)
        out[k, 1] = c[1] + r * (ca * uy + sa * wy)
        out[k, 2] = c[2] + r * (ca * uz + sa * wz)


@_kernel
def _segment_disc(a0: np.ndarray, a1: np.ndarray, c: np.ndarray, n: np.ndarray, r: float, rim: np.ndarray,
                  bound: float, work: np.ndarray) -> float:
    """segment_disc with the disc's rim polygon given (computed once per disc); a value ≥ bound where not below it.

    work: the scratch rows SCRATCH_SHAPE (rows 0 and 1 used).
    """
    h0 = (a0[0] - c[0]) * n[0] + (a0[1] - c[1]) * n[1] + (a0[2] - c[2]) * n[2]
    h1 = (a1[0] - c[0]) * n[0] + (a1[1] - c[1]) * n[1] + (a1[2] - c[2]) * n[2]
    if h0 * h1 <= 0.0:
        t = min(max(h0 / (h0 - h1) if abs(h0 - h1) > EPS else 0.0, 0.0), 1.0)
        hx = a0[0] + t * (a1[0] - a0[0]) - c[0]
        hy = a0[1] + t * (a1[1] - a0[1]) - c[1]
        hz = a0[2] + t * (a1[2] - a0[2]) - c[2]
        if math.sqrt(hx * hx + hy * hy + hz * hz) <= r:
            return 0.0
    best = min(point_disc(a0, c, n, r), point_disc(a1, c, n, r), bound)
    if r > 0.0 and best > 0.0:
        # an edge is no nearer the segment than its nearer vertex less half its length (disc_disc's bound)
        ps, low = work[0], work[1, :RIM_EDGES]
        for k in range(RIM_EDGES + 1):
            ps[k] = point_segment(rim[k], a0, a1)
        h = 0.5 * _span(rim[0], rim[1]) + _SLACK
        for k in range(RIM_EDGES):
            low[k] = min(ps[k], ps[k + 1]) - h
        first = np.argmin(low)  # the likeliest nearest first: most of the rest are then ruled out
        best = min(best, segment_segment(a0, a1, rim[first], rim[first + 1]))
        for k in range(RIM_EDGES):
            if k != first and low[k] < best:
                best = min(best, segment_segment(a0, a1, rim[k], rim[k + 1]))
    return best


@_jit
def segment_disc(a0: np.ndarray, a1: np.ndarray, c: np.ndarray, n: np.ndarray, r: float,
                 bound: float = np.inf) -> float:
    """Distance, m, between segment [a0, a1] and a disc: 0 if the segment pierces it (≥ bound where not below it)."""
    rims, work = scratch()
    _rim_into(c, n, r, rims[0])
    return _segment_disc(a0, a1, c, n, r, rims[0], bound, work)


@_kernel
def _span(a: np.ndarray, b: np.ndarray) -> float:
    """|b - a|, m."""
    dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@_jit
def disc_disc(c1: np.ndarray, n1: np.ndarray, r1: float, c2: np.ndarray, n2: np.ndarray, r2: float,
              bound: float = np.inf) -> float:
    """Distance, m, between two discs: the nearer of either rim to the other disc (0 if they cut).

    Each rim edge's distance is worked out only where it can be below the best found so far
    (or `bound`: a value ≥ bound comes back where the distance is not below it): a point of an
    edge lies within half the edge's length of one of its vertices, and the distance to a disc
    changes no faster than the point moves, so an edge is no nearer than its nearer vertex less
    half its length. The vertices' own distances are among the values taken, so the result is
    the unpruned minimum.
    """
    rims, work = scratch()
    _rim_into(c1, n1, r1, rims[0])
    _rim_into(c2, n2, r2, rims[1])
    return _disc_disc(c1, n1, r1, rims[0], c2, n2, r2, rims[1], bound, work)


@_kernel
def _disc_disc(c1: np.ndarray, n1: np.ndarray, r1: float, rim1: np.ndarray, c2: np.ndarray, n2: np.ndarray,
               r2: float, rim2: np.ndarray, bound: float, work: np.ndarray) -> float:
    """disc_disc with both rims given; work: the scratch rows SCRATCH_SHAPE (all used)."""
    pd1, pd2, low = work[2, :RIM_EDGES + 1], work[3, :RIM_EDGES + 1], work[4]
    best = bound
    for k in range(RIM_EDGES + 1):
        pd1[k] = point_disc(rim1[k], c2, n2, r2)
        pd2[k] = point_disc(rim2[k], c1, n1, r1)
        best = min(best, pd1[k], pd2[k])
    h1, h2 = 0.5 * _span(rim1[0], rim1[1]) + _SLACK, 0.5 * _span(rim2[0], rim2[1]) + _SLACK
    # low: edges of rim 1, then of rim 2
    for k in range(RIM_EDGES):
        low[k] = min(pd1[k], pd1[k + 1]) - h1
        low[RIM_EDGES + k] = min(pd2[k], pd2[k + 1]) - h2
    first = np.argmin(low)  # the likeliest nearest first: most of the rest are then ruled out
    for q in range(2 * RIM_EDGES + 1):
        e = first if q == 0 else q - 1
        if best == 0.0:
            break
        if (q > 0 and e == first) or low[e] >= best:
            continue
        if e < RIM_EDGES:
            best = min(best, _segment_disc(rim1[e], rim1[e + 1], c2, n2, r2, rim2, best, work))
        else:
            best = min(best, _segment_disc(rim2[e - RIM_EDGES], rim2[e - RIM_EDGES + 1], c1, n1, r1, rim1, best,
                                                work))
    return best


@_kernel
def pair_clearance_into(ja: np.ndarray, ta: np.ndarray, ca: np.ndarray, na: np.ndarray, ra: float, jb: np.ndarray,
                        tb: np.ndarray, cb: np.ndarray, nb: np.ndarray, rb: float, bound: float, rims: np.ndarray,
                        work: np.ndarray) -> float:
    """Clearance of one pair of systems (jumper, tail, disc centre, disc normal, disc radius each), m.

    Where it cannot be below `bound` a value ≥ bound (a lower bound) is returned instead: every
    disc lies within its radius of its system's segment, and a disc within its radius of its
    centre, so the costly rim work is skipped whenever these bounds already exceed the best
    distance known. rims, work: the buffers ``scratch()`` makes (the kernel allocates nothing).
    """
    d = segment_segment(ja, ta, jb, tb)  # covers the two jumpers too
    if d - ra - rb >= min(bound, d):
        return d - ra - rb if d - ra - rb >= bound else d
    rim_a, rim_b = rims[0], rims[1]  # each disc's rim drawn once for the pair
    _rim_into(ca, na, ra, rim_a)
    _rim_into(cb, nb, rb, rim_b)
    if rb > 0.0 and point_segment(cb, ja, ta) - rb < d:
        d = min(d, _segment_disc(ja, ta, cb, nb, rb, rim_b, d, work))
    if ra > 0.0 and point_segment(ca, jb, tb) - ra < d:
        d = min(d, _segment_disc(jb, tb, ca, na, ra, rim_a, d, work))
    if ra > 0.0 and rb > 0.0 and d > 0.0:
        cx, cy, cz = ca[0] - cb[0], ca[1] - cb[1], ca[2] - cb[2]
        if math.sqrt(cx * cx + cy * cy + cz * cz) - ra - rb < d:
            d = min(d, _disc_disc(ca, na, ra, rim_a, cb, nb, rb, rim_b, d, work))
    return d
