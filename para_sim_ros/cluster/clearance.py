"""Clearance: the nearest distance between the parts of two parachute systems (issue 9).

The paper's critical distance is jumper to jumper; the systems are larger than that. Each
system is its jumper (a point), the line (and, before line stretch, bag) segment trailing along
its air-relative path, and, once the canopy opens, the canopy as a disc of its projected
diameter normal to the path at the lines' end. The clearance is the smallest distance between
any part of one and any part of the other: 0 is contact. The disc's rim is a regular polygon of
RIM_EDGES edges, so a rim distance is within r·(1 − cos(π/RIM_EDGES)) (0.8 % of r) of the circle's.

The geometry is plain scalar code on 3-vectors, compiled by numba (one source; the pair
analysis calls it every sample for the pairs that could be near).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from para_sim_ros.physics.canopy import opened_by_time_law, trailing_parts
from para_sim_ros.physics.dynamics import Phase
from para_sim_ros.physics.jit import compiled
from para_sim_ros.physics.parameters import Parachute

#: Edges of the polygon standing for a canopy's rim.
RIM_EDGES = 16
_EPS = 1e-12
#: Rounding allowance of the pruning bounds, m (far above float error, far below any clearance that matters).
_SLACK = 1e-9
_jit = compiled(errors="python")
#: The geometry kernels allocate nothing (their scratch is given): no reference counts (physics/jit.py);
#: the clearance of a tick's 700 pairs took 4.3 ms with a rim and three buffers made per pair.
_kernel = compiled(refcounts=False, errors="python")
#: cos and sin of the rim vertices' angles 2πk/RIM_EDGES (the C library's, as math.cos compiled gives them).
_RIM_COS = np.array([math.cos(2.0 * math.pi * k / RIM_EDGES) for k in range(RIM_EDGES + 1)])
_RIM_SIN = np.array([math.sin(2.0 * math.pi * k / RIM_EDGES) for k in range(RIM_EDGES + 1)])


@dataclass(frozen=True)
class Parts:
    """Systems' parts, arrays (n, 3) and (n,), m.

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
    """Parts of systems at position (n, 3) m flying along direction (n, 3).

    segment: the line/bag segment's length behind the jumper, m; disc_at: the canopy disc's
    distance behind the jumper, m; radius: its projected radius, m. Each system as
    ``system_parts`` draws it.
    """
    pos = np.ascontiguousarray(position, dtype=float)
    rows = _parts_rows(pos.reshape(-1, 3), np.ascontiguousarray(direction, dtype=float).reshape(-1, 3),
                       np.ascontiguousarray(segment, dtype=float).reshape(-1),
                       np.ascontiguousarray(disc_at, dtype=float).reshape(-1))
    shape = pos.shape
    return Parts(pos, rows[:, 1].reshape(shape), rows[:, 2].reshape(shape), rows[:, 3].reshape(shape),
                 np.asarray(radius, dtype=float))


@_kernel
def system_parts(at: np.ndarray, direction: np.ndarray, segment: float, disc_at: float, out: np.ndarray) -> None:
    """One system's parts as rows of out (4, 3): jumper, segment's tail, disc centre, unit path (the disc normal).

    The system at `at` flying along `direction` (any length): the segment trails `segment` m
    behind the jumper along the path, the disc `disc_at` m behind it.
    """
    ex, ey, ez = direction[0], direction[1], direction[2]
    norm = max(math.sqrt(ex * ex + ey * ey + ez * ez), _EPS)
    out[3, 0], out[3, 1], out[3, 2] = ex / norm, ey / norm, ez / norm
    for c in range(3):
        out[0, c] = at[c]
        out[1, c] = at[c] - segment * out[3, c]
        out[2, c] = at[c] - disc_at * out[3, c]


@_jit
def _parts_rows(position: np.ndarray, direction: np.ndarray, segment: np.ndarray, disc_at: np.ndarray) -> np.ndarray:
    """system_parts of every row: (n, 4, 3)."""
    out = np.empty((position.shape[0], 4, 3))
    for i in range(position.shape[0]):
        system_parts(position[i], direction[i], segment[i], disc_at[i], out[i])
    return out


@_kernel
def _dot(a: np.ndarray, b: np.ndarray) -> float:
    d: float = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    return d


@_kernel
def point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance, m, from point p to segment [a, b]."""
    abx, aby, abz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    apx, apy, apz = p[0] - a[0], p[1] - a[1], p[2] - a[2]
    t = min(max((apx * abx + apy * aby + apz * abz) / max(abx * abx + aby * aby + abz * abz, _EPS), 0.0), 1.0)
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
    s = (b * e - c * d) / den if den > _EPS * max(a * c, _EPS) else 0.0
    s = min(max(s, 0.0), 1.0)
    t = min(max((b * s + e) / max(c, _EPS), 0.0), 1.0)
    s = min(max((b * t - d) / max(a, _EPS), 0.0), 1.0)  # re-clamp s for the clamped t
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
    norm = max(math.sqrt(ux * ux + uy * uy + uz * uz), _EPS)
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
        t = min(max(h0 / (h0 - h1) if abs(h0 - h1) > _EPS else 0.0, 0.0), 1.0)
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
    rims, work = np.empty((1, RIM_EDGES + 1, 3)), np.empty(SCRATCH_SHAPE)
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
    rims, work = np.empty((2, RIM_EDGES + 1, 3)), np.empty(SCRATCH_SHAPE)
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


@_jit
def pair_clearance(ja: np.ndarray, ta: np.ndarray, ca: np.ndarray, na: np.ndarray, ra: float, jb: np.ndarray,
                   tb: np.ndarray, cb: np.ndarray, nb: np.ndarray, rb: float, bound: float) -> float:
    """``pair_clearance_into`` with its buffers made here (one pair; loops pass theirs)."""
    rims, work = np.empty((2, RIM_EDGES + 1, 3)), np.empty(SCRATCH_SHAPE)
    return pair_clearance_into(ja, ta, ca, na, ra, jb, tb, cb, nb, rb, bound, rims, work)


@_jit
def _clearances(ja: np.ndarray, ta: np.ndarray, ca: np.ndarray, na: np.ndarray, ra: np.ndarray, jb: np.ndarray,
                tb: np.ndarray, cb: np.ndarray, nb: np.ndarray, rb: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """pair_clearance of each row."""
    out = np.empty(ja.shape[0])
    rims, work = np.empty((2, RIM_EDGES + 1, 3)), np.empty(SCRATCH_SHAPE)
    for i in range(ja.shape[0]):
        out[i] = pair_clearance_into(ja[i], ta[i], ca[i], na[i], ra[i], jb[i], tb[i], cb[i], nb[i], rb[i], bound[i],
                                     rims, work)
    return out


@_jit
def _indexed(position: np.ndarray, direction: np.ndarray, segment: np.ndarray, disc_at: np.ndarray,
             radius: np.ndarray, i: np.ndarray, j: np.ndarray, bound: float) -> np.ndarray:
    """pair_clearance of systems i[q] and j[q], each drawn by system_parts where it is needed."""
    out = np.empty(i.size)
    _indexed_into(position, direction, segment, disc_at, radius, i, j, bound, out, np.empty((4, 3)),
                  np.empty((4, 3)), np.empty((2, RIM_EDGES + 1, 3)), np.empty(SCRATCH_SHAPE))
    return out


@_kernel
def _indexed_into(position: np.ndarray, direction: np.ndarray, segment: np.ndarray, disc_at: np.ndarray,
                  radius: np.ndarray, i: np.ndarray, j: np.ndarray, bound: float, out: np.ndarray, ga: np.ndarray,
                  gb: np.ndarray, rims: np.ndarray, work: np.ndarray) -> None:
    """``_indexed`` into out, its buffers given (no allocation, no reference counts: the monitor's tick)."""
    for q in range(i.size):
        a, b = i[q], j[q]
        system_parts(position[a], direction[a], segment[a], disc_at[a], ga)
        system_parts(position[b], direction[b], segment[b], disc_at[b], gb)
        out[q] = pair_clearance_into(ga[0], ga[1], ga[2], ga[3], radius[a], gb[0], gb[1], gb[2], gb[3], radius[b],
                                     bound, rims, work)


def pair_clearances(*, position: np.ndarray, direction: np.ndarray, segment: np.ndarray, disc_at: np.ndarray,
                    radius: np.ndarray, i: np.ndarray, j: np.ndarray, bound: float = np.inf) -> np.ndarray:
    """(P,) clearance, m, of the pairs (i[q], j[q]) of systems drawn as ``parts`` draws them.

    position, direction (n, 3); segment, disc_at, radius (n,) m. Where a pair's clearance cannot
    be below `bound`, a value at or above it. One compiled pass (the monitor's tick: no copies).
    """
    def arr(x: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(x, dtype=float)

    return _indexed(arr(position), arr(direction), arr(segment), arr(disc_at), arr(radius),
                    np.ascontiguousarray(i, dtype=np.int64), np.ascontiguousarray(j, dtype=np.int64), float(bound))


def clearance(a: Parts, b: Parts, *, bound: np.ndarray | None = None) -> np.ndarray:
    """(n,) nearest distance, m, between the parts of systems a[i] and b[i].

    bound: the best distances already known (n,); where the clearance cannot be below one,
    a value at or above it is returned (the streaming pair analysis keeps minima).
    """
    def arr(x: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(np.atleast_1d(x), dtype=float)

    n = np.atleast_1d(a.radius).shape[0]
    lim = np.full(n, np.inf) if bound is None else arr(bound)
    return _clearances(arr(a.jumper), arr(a.tail), arr(a.centre), arr(a.normal), arr(a.radius), arr(b.jumper),
                       arr(b.tail), arr(b.centre), arr(b.normal), arr(b.radius), lim)


def reach(segment: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """How far, m, a system's parts reach from its jumper: no part is farther than this."""
    far: np.ndarray = np.sqrt(segment * segment + radius * radius)
    return far


def observed_parts(*, parachutes: Sequence[Parachute] | np.ndarray, phase: np.ndarray, t: np.ndarray,
                   stretch: Mapping[int, tuple[float, float]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(segment, disc distance, disc radius), m, of systems seen only through poses and phase events.

    phase: (n, m) Phase codes at the n times t (s) of the m systems; stretch: system column ->
    (line-stretch time s, speed m/s) from its event. Each part is drawn at its largest, so never
    nearer than it is: a pose does not carry the paid-out length, so deploying the segment is the
    whole deployed length; inflating under the time law the fill follows from the line-stretch
    event (Eq. 5 at v_s·(t − t2), as the engine has it), under the distance law (or without the
    event) the disc is full; once open the canopy is the disc of projected diameter at the lines'
    end. The monitor (one tick) and `analyze` (every recorded tick) both draw parts this way.
    parachutes: the systems' parachutes, or their ``constants`` table.
    """
    phase, t = np.asarray(phase), np.asarray(t, dtype=float)
    const = parachutes if isinstance(parachutes, np.ndarray) else constants(parachutes)
    m = const.shape[0]
    t2, v_s = np.full(m, np.nan), np.full(m, np.nan)
    for k, (a, b) in stretch.items():
        t2[k], v_s[k] = a, b
    law = np.isfinite(t2) & (const[:, 0] > 0.5)
    inflating = phase == Phase.INFLATING
    by_law = inflating & law[None, :]
    opened = np.where(inflating | (phase == Phase.DESCENDING), 1.0, np.nan)
    if by_law.any():  # every system on one call (a 1,000-jumper tick: no loop over systems)
        rows, cols = np.nonzero(by_law)
        opened[rows, cols] = opened_by_time_law(t[rows] - t2[cols], v_s[cols], k1=const[cols, 1], s1=const[cols, 2],
                                                beta=const[cols, 3], ca0=const[cols, 4])
    deployed = const[:, 5]
    return trailing_parts(opened=opened, paid_out=np.where(phase == Phase.DEPLOYING, deployed, 0.0),
                          lines=const[:, 6], deployed=deployed, projected_radius=const[:, 7])


def constants(parachutes: Sequence[Parachute]) -> np.ndarray:
    """(m, 9) per system: time law (1/0), k1, S1, beta, (CA)0, deployed length, L0, projected radius, D0 (m, m²).

    Worked out once per distinct parachute (a stick shares a few): a 1,000-system tick costs
    an id per system, not 9,000 attribute reads.
    """
    ids = list(map(id, parachutes))
    distinct = {i: c for i, c in zip(ids, parachutes, strict=True)}
    row = {i: q for q, i in enumerate(distinct)}
    table = [(1.0 if c.inflation_law == "time" else 0.0, c.k1, c.initial_fill_distance, c.beta, c.drag_area,
              c.deployed_length, c.system_length, 0.5 * c.projected_diameter_ratio * c.nominal_diameter,
              c.nominal_diameter) for c in distinct.values()]
    return np.array(table, dtype=float).reshape(-1, 9)[np.fromiter(map(row.__getitem__, ids), np.int64, len(ids))]
