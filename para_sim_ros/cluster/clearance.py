"""Clearance: the nearest distance between the parts of two parachute systems (issue 9).

The paper's critical distance is jumper to jumper; the systems are larger than that. Each
system is its jumper (a point), the line (and, before line stretch, bag) segment trailing along
its air-relative path, and, once the canopy opens, the canopy as a disc of its projected
diameter normal to the path at the lines' end. The clearance is the smallest distance between
any part of one and any part of the other: 0 is contact. The distances between points,
segments and discs are ``cluster.geometry``'s; this module draws whole systems' parts (as the
engine, a monitor or a playback sees them) and asks it, pair by pair (``systems_clearance``: the
pair analysis calls it every sample for the pairs that could be near).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from para_sim_ros.cluster.geometry import EPS, pair_clearance_into, scratch
from para_sim_ros.physics.canopy import opened_by_time_law, trailing_parts
from para_sim_ros.physics.dynamics import Phase
from para_sim_ros.physics.jit import compiled
from para_sim_ros.physics.parameters import Parachute

_jit = compiled(errors="python")
_kernel = compiled(refcounts=False, errors="python")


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
    norm = max(math.sqrt(ex * ex + ey * ey + ez * ez), EPS)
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


@_jit
def _clearances(ja: np.ndarray, ta: np.ndarray, ca: np.ndarray, na: np.ndarray, ra: np.ndarray, jb: np.ndarray,
                tb: np.ndarray, cb: np.ndarray, nb: np.ndarray, rb: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """pair_clearance of each row."""
    out = np.empty(ja.shape[0])
    rims, work = scratch()
    for i in range(ja.shape[0]):
        out[i] = pair_clearance_into(ja[i], ta[i], ca[i], na[i], ra[i], jb[i], tb[i], cb[i], nb[i], rb[i], bound[i],
                                     rims, work)
    return out


@_jit
def _indexed(position: np.ndarray, direction: np.ndarray, segment: np.ndarray, disc_at: np.ndarray,
             radius: np.ndarray, i: np.ndarray, j: np.ndarray, bound: float) -> np.ndarray:
    """pair_clearance of systems i[q] and j[q], each drawn by system_parts where it is needed."""
    out = np.empty(i.size)
    rims, work = scratch()
    _indexed_into(position, direction, segment, disc_at, radius, i, j, bound, out, np.empty((2, 4, 3)), rims, work)
    return out


@_kernel
def _indexed_into(position: np.ndarray, direction: np.ndarray, segment: np.ndarray, disc_at: np.ndarray,
                  radius: np.ndarray, i: np.ndarray, j: np.ndarray, bound: float, out: np.ndarray, drawn: np.ndarray,
                  rims: np.ndarray, work: np.ndarray) -> None:
    """``_indexed`` into out, its buffers given (no allocation, no reference counts: the monitor's tick)."""
    for q in range(i.size):
        a, b = i[q], j[q]
        out[q] = systems_clearance(position[a], direction[a], segment[a], disc_at[a], radius[a], position[b],
                                   direction[b], segment[b], disc_at[b], radius[b], bound, drawn, rims, work)


@_kernel
def systems_clearance(pa: np.ndarray, dir_a: np.ndarray, seg_a: float, disc_a: float, rad_a: float, pb: np.ndarray,
                      dir_b: np.ndarray, seg_b: float, disc_b: float, rad_b: float, bound: float, drawn: np.ndarray,
                      rims: np.ndarray, work: np.ndarray) -> float:
    """Clearance of two systems at pa, pb along their paths, drawn by system_parts (≥ bound where not below it).

    drawn (2, 4, 3), rims and work (geometry.scratch()): the buffers, given. The one per-pair
    clearance of the monitor's tick and the pair ledger.
    """
    ga, gb = drawn[0], drawn[1]
    system_parts(pa, dir_a, seg_a, disc_a, ga)
    system_parts(pb, dir_b, seg_b, disc_b, gb)
    return pair_clearance_into(ga[0], ga[1], ga[2], ga[3], rad_a, gb[0], gb[1], gb[2], gb[3], rad_b, bound, rims,
                               work)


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
