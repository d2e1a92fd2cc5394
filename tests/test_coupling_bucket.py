"""Bucket section: capacity, tags, frames, and the payload count."""
import numpy as np
import pytest

from coupling.core.bucket import SHELL, TEETH, default_bucket, payload, points_in_polygon, polygon_area, to_local, to_world
from coupling.core.config import validate


def _geo(width=3.4, **bucket):
    cfg = validate({"bucket": bucket}).bucket
    return default_bucket(cfg, width, (-2.2, -1.2))


@pytest.mark.parametrize("width", [3.0, 3.4])
def test_default_bucket_is_a_7620_class_bucket(width):
    """Struck capacity 15-27 m^3 (MARION 7620, Demirel and Frimpong Sec. 4), proportional to width."""
    g = _geo(width)
    assert 15.0 <= g.capacity_m3 <= 27.0
    assert g.capacity_m3 == pytest.approx(g.inner_area_m2 * width)
    assert _geo(2 * width).capacity_m3 == pytest.approx(2 * g.capacity_m3)


def test_teeth_tagged_apart_and_tip_placed_on_the_mechanism_teeth():
    g = _geo()
    assert set(g.tags) == {TEETH, SHELL} and g.tags.count(TEETH) >= 2
    assert len(g.tags) == len(g.segments)
    assert np.allclose(g.tip_m, (-2.2, -1.2))
    # the tip is a vertex of a teeth segment, ahead of the whole shell contour (-x is forward
    # here) and, pitched lip-down, the lowest point: the teeth meet the bank first
    teeth_vertices = {int(i) for s, t in zip(g.segments, g.tags) if t == TEETH for i in s}
    assert any(np.allclose(g.vertices_m[i], g.tip_m) for i in teeth_vertices)
    assert g.tip_m[0] < g.outline_m()[:, 0].min()
    assert g.tip_m[1] == pytest.approx(g.vertices_m[:, 1].min())
    # the payload region lies inside the shell's bounding box and winds counter-clockwise
    assert polygon_area(g.inner_polygon_m) > 0
    lo, hi = g.vertices_m.min(axis=0), g.vertices_m.max(axis=0)
    assert np.all(g.inner_polygon_m >= lo - 1e-12) and np.all(g.inner_polygon_m <= hi + 1e-12)


def test_forward_sign_mirrors_the_section():
    a = validate({"bucket": {"forward_sign": -1, "heel_in_frame_m": [0.0, 0.0]}}).bucket
    b = validate({"bucket": {"forward_sign": 1, "heel_in_frame_m": [0.0, 0.0]}}).bucket
    ga, gb = default_bucket(a, 3.0), default_bucket(b, 3.0)
    assert np.allclose(ga.vertices_m[:, 0], -gb.vertices_m[:, 0])
    assert ga.capacity_m3 == pytest.approx(gb.capacity_m3)


def test_frames_round_trip():
    rng = np.random.default_rng(3)
    p = rng.normal(size=(50, 2))
    x, y, a = 60.2, -1.3, 0.7
    w = to_world(p, x, y, a)
    assert np.allclose(to_local(w, x, y, a), p)
    # a rotation keeps distances to the origin
    assert np.allclose(np.hypot(*(w - (x, y)).T), np.hypot(*p.T))


def _inside_convex(points, poly):
    """Independent test for a counter-clockwise convex polygon: left of every edge."""
    e0, e1 = poly, np.roll(poly, -1, axis=0)
    cross = ((e1[:, 0] - e0[:, 0])[None] * (points[:, 1:2] - e0[:, 1][None])
             - (e1[:, 1] - e0[:, 1])[None] * (points[:, 0:1] - e0[:, 0][None]))
    return np.all(cross > 0, axis=1), np.min(np.abs(cross) / np.hypot(*(e1 - e0).T)[None], axis=1)


def test_points_in_polygon_against_half_planes_and_a_concave_case():
    g = _geo()
    poly = g.inner_polygon_m
    inside_ref, dist = _inside_convex(poly[:1] * 0 + poly.mean(axis=0), poly)
    assert inside_ref.all()
    rng = np.random.default_rng(0)
    lo, hi = poly.min(axis=0) - 0.5, poly.max(axis=0) + 0.5
    pts = rng.uniform(lo, hi, size=(20000, 2))
    ref, dist = _inside_convex(pts, poly)
    far = dist > 1e-9
    got = points_in_polygon(pts, poly)
    assert np.array_equal(got[far], ref[far])
    assert 0.2 < ref.mean() < 0.9
    # concave: an L-shape, area 3, counted on a grid of cell centres
    ell = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float)
    h = 0.01
    gx, gy = np.meshgrid(np.arange(h / 2, 2, h), np.arange(h / 2, 2, h))
    grid = np.c_[gx.ravel(), gy.ravel()]
    assert points_in_polygon(grid, ell).sum() * h * h == pytest.approx(3.0, abs=1e-9)


def test_payload_counts_exactly_the_discs_inside_the_bucket():
    """Discs on a grid in the bucket frame, moved to the world by a pose: the payload is exactly
    the discs whose centres the half-plane test puts inside, and their mass."""
    g = _geo()
    poly = g.inner_polygon_m
    rng = np.random.default_rng(7)
    lo, hi = g.vertices_m.min(axis=0) - 0.3, g.vertices_m.max(axis=0) + 0.3
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0], 0.073), np.arange(lo[1], hi[1], 0.061))
    local = np.c_[gx.ravel(), gy.ravel()] + rng.uniform(-0.01, 0.01, (gx.size, 2))
    ref, dist = _inside_convex(local, poly)
    keep = dist > 1e-6                            # no centre exactly on the boundary
    local, ref = local[keep], ref[keep]
    masses = rng.uniform(20.0, 40.0, len(local))
    x, y, a = 57.3, -0.9, 0.35
    world = to_world(local, x, y, a)
    m_kg, n = payload(world, masses, g, x, y, a)
    assert n == int(ref.sum()) and n > 100
    assert m_kg == pytest.approx(masses[ref].sum(), rel=1e-12)
    # a disc just inside / just outside the lip-top-to-arch mouth flips the count by one
    mouth_mid = 0.5 * (poly[2] + poly[3])
    normal = np.array([poly[3, 1] - poly[2, 1], poly[2, 0] - poly[3, 0]])
    normal /= np.linalg.norm(normal)                  # outward for a CCW polygon
    for sign, expect in ((-1, 1), (+1, 0)):
        p = to_world((mouth_mid + sign * 1e-4 * normal)[None], x, y, a)
        assert payload(p, np.array([5.0]), g, x, y, a) == (5.0 * expect, expect)
