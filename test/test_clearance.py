"""Clearance geometry against hand-computed distances (points, segments, discs, two whole systems)."""

import numpy as np
import pytest

from para_sim_ros.cluster.clearance import clearance, pair_clearances, parts
from para_sim_ros.cluster.geometry import RIM_EDGES, disc_disc, point_disc, point_segment, segment_disc, segment_segment

X, Y, Z = np.eye(3)
RIM = 1.0 - np.cos(np.pi / RIM_EDGES)  # the polygon's largest inward error, as a fraction of r


def test_points_and_segments():
    assert point_segment(np.array([1.0, 2.0, 0.0]), np.zeros(3), 3 * X) == pytest.approx(2.0)
    assert point_segment(np.array([-3.0, 4.0, 0.0]), np.zeros(3), 3 * X) == pytest.approx(5.0)  # beyond an end
    # skew segments: x-axis [0, 4] and a segment parallel to y at x = 2, z = 3
    assert segment_segment(np.zeros(3), 4 * X, np.array([2.0, -1.0, 3.0]), np.array([2.0, 1.0, 3.0])) == \
        pytest.approx(3.0)
    assert segment_segment(np.zeros(3), 4 * X, np.array([0.0, 2.0, 0.0]), np.array([4.0, 2.0, 0.0])) == \
        pytest.approx(2.0)  # parallel
    assert segment_segment(np.zeros(3), X, np.array([3.0, 0.0, 4.0]), np.array([3.0, 0.0, 5.0])) == \
        pytest.approx(np.hypot(2.0, 4.0))  # nearest at two ends


def test_points_and_discs():
    c, n, r = np.zeros(3), Z, 2.0
    assert point_disc(np.array([0.5, 0.5, 3.0]), c, n, r) == pytest.approx(3.0)  # above the face
    assert point_disc(np.array([5.0, 0.0, 0.0]), c, n, r) == pytest.approx(3.0)  # in the plane, outside
    assert point_disc(np.array([5.0, 0.0, 4.0]), c, n, r) == pytest.approx(5.0)  # to the rim: hypot(3, 4)


def test_segments_and_discs():
    c, n, r = np.zeros(3), Z, 2.0
    assert segment_disc(np.array([0.5, 0.0, -1.0]), np.array([0.5, 0.0, 1.0]), c, n, r) == 0.0  # pierces
    assert segment_disc(np.array([-5.0, 0.0, 1.5]), np.array([5.0, 0.0, 1.5]), c, n, r) == pytest.approx(1.5)
    # passing beside the rim in the plane, 1 m outside it (the polygon may add up to RIM·r)
    d = segment_disc(np.array([3.0, -5.0, 0.0]), np.array([3.0, 5.0, 0.0]), c, n, r)
    assert 1.0 <= d <= 1.0 + RIM * 2.0 + 1e-12


def test_discs():
    # coplanar, centres 10 m apart, radii 2 and 3: 5 m between the rims
    d = disc_disc(np.zeros(3), Z, 2.0, 10 * X, Z, 3.0)
    assert 5.0 <= d <= 5.0 + RIM * 5.0
    # stacked on one axis, 4 m apart: the faces
    assert disc_disc(np.zeros(3), Z, 2.0, 4 * Z, Z, 3.0) == pytest.approx(4.0)
    # a small disc through a large one: they cut
    assert disc_disc(np.zeros(3), Z, 5.0, np.zeros(3), X, 1.0) == 0.0


def test_two_hand_placed_systems():
    # Leader at the origin flying +x, canopy open: lines 8 m back to a disc of radius 3 at x = -8.
    # Follower 12 m ahead and 3 m to its side, just stretched: its 13.85 m of lines and canopy
    # trail back to x = -1.85, alongside the leader's lines, 3 m away; its tail is 6.15 m in front
    # of the leader's canopy (in line with its rim). Nearest parts: the two line segments, 3 m.
    lead = parts(position=np.zeros((1, 3)), direction=X[None], segment=np.array([8.0]), disc_at=np.array([8.0]),
                 radius=np.array([3.0]))
    fol = parts(position=np.array([[12.0, 3.0, 0.0]]), direction=X[None], segment=np.array([13.85]),
                disc_at=np.zeros(1), radius=np.zeros(1))
    assert clearance(lead, fol)[0] == pytest.approx(3.0)
    # The follower 0.5 m lower, trailing 20 m: its segment crosses the canopy's plane at
    # (x=-8, y=3, z=-0.5), 3.04 m from the centre, just outside the 3 m rim: the clearance is the
    # rim's distance, sqrt(3² + 0.5²) - 3 (the polygon may add up to RIM·r).
    fol = parts(position=np.array([[12.0, 3.0, -0.5]]), direction=X[None], segment=np.array([20.0]),
                disc_at=np.zeros(1), radius=np.zeros(1))
    expect = np.hypot(3.0, 0.5) - 3.0
    assert expect <= clearance(lead, fol)[0] <= expect + RIM * 3.0
    fol = parts(position=np.array([[12.0, 2.0, 0.0]]), direction=X[None], segment=np.array([25.0]),
                disc_at=np.zeros(1), radius=np.zeros(1))
    assert clearance(lead, fol)[0] == 0.0  # its lines pass through the leader's canopy


def test_jump_reports_clearance_below_the_critical_distance(config_dir):
    from para_sim_ros.cli import jump_result
    from para_sim_ros.physics.parameters import Scenario

    result, _ = jump_result(Scenario.load(config_dir / "two_queue_stick.yaml"))
    for p in result["pairs"]:
        assert 0.0 <= p["clearance"] <= p["min_distance"] + 1e-9
        assert 0.0 <= p["critical_clearance"] < p["critical_distance"]
        assert p["clearance"] <= p["critical_clearance"] + 1e-9


def _rim_np(c, n, r):
    """The rim polygon's vertices (RIM_EDGES + 1, 3), drawn here independently of the module."""
    helper = Z if abs(n[2]) < 0.9 else X
    u = np.cross(n, helper)
    u /= np.linalg.norm(u)
    w = np.cross(n, u)
    ang = 2.0 * np.pi * np.arange(RIM_EDGES + 1) / RIM_EDGES
    return c + r * (np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * w)


def _unit(v):
    return v / np.linalg.norm(v)


def test_pruned_disc_distances_equal_every_edge_worked_out():
    """disc_disc and segment_disc skip rim edges a bound rules out: the same minimum as all edges' (random discs)."""
    rng = np.random.default_rng(7)
    for _ in range(400):
        c1, c2 = rng.normal(0, 4, 3), rng.normal(0, 4, 3)
        # near-vertical normals (descending canopies) and any direction alike
        n1 = _unit(rng.normal(0, 1, 3) + (6 * Z if rng.random() < 0.5 else 0))
        n2 = _unit(rng.normal(0, 1, 3) + (6 * Z if rng.random() < 0.5 else 0))
        r1, r2 = rng.uniform(0.5, 4.5), rng.uniform(0.5, 4.5)
        rim1, rim2 = _rim_np(c1, n1, r1), _rim_np(c2, n2, r2)
        every = min(min(segment_disc(rim1[k], rim1[k + 1], c2, n2, r2) for k in range(RIM_EDGES)),
                    min(segment_disc(rim2[k], rim2[k + 1], c1, n1, r1) for k in range(RIM_EDGES)))
        assert disc_disc(c1, n1, r1, c2, n2, r2) == pytest.approx(every, abs=1e-9)
        a0, a1 = rng.normal(0, 4, 3), rng.normal(0, 4, 3)
        edges = min(segment_segment(a0, a1, rim2[k], rim2[k + 1]) for k in range(RIM_EDGES))
        pierce = segment_disc(a0, a1, c2, n2, r2) == 0.0
        from_ends = min(point_disc(a0, c2, n2, r2), point_disc(a1, c2, n2, r2))
        assert pierce or segment_disc(a0, a1, c2, n2, r2) == pytest.approx(min(edges, from_ends), abs=1e-9)
        bound = 0.5 * every
        assert disc_disc(c1, n1, r1, c2, n2, r2, bound) >= min(bound, every) - 1e-12  # a bound: never below it


def test_pair_clearances_by_index_equal_the_drawn_parts():
    rng = np.random.default_rng(3)
    n = 40
    pos = rng.normal(0, 8, (n, 3))
    direction = rng.normal(0, 1, (n, 3)) + 3 * Z
    segment, disc_at = rng.uniform(2, 14, n), rng.uniform(0, 8, n)
    radius = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(1, 4.5, n))
    i, j = np.triu_indices(n, 1)
    geo = parts(position=pos, direction=direction, segment=segment, disc_at=disc_at, radius=radius)
    whole = clearance(geo.take(i), geo.take(j))
    indexed = pair_clearances(position=pos, direction=direction, segment=segment, disc_at=disc_at, radius=radius,
                              i=i, j=j)
    np.testing.assert_array_equal(indexed, whole)
    assert (whole == 0.0).any() and (whole > 5.0).any()  # touching and clear pairs both tried
    bounded = pair_clearances(position=pos, direction=direction, segment=segment, disc_at=disc_at, radius=radius,
                              i=i, j=j, bound=2.0)
    below = whole < 2.0
    np.testing.assert_array_equal(bounded[below], whole[below])
    assert (bounded[~below] >= 2.0).all()
