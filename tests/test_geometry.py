"""bench.geometry against sampled ground truth: inclusion, distance, segments, rays, tangents."""

from __future__ import annotations

import itertools
import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from bench import geometry as g
from bench.geometry import Ellipses
from tests.common import (
    THIN,
    UNIT_CIRCLE,
    WIDE,
    ellipse_area_enclosing,
    ellipse_matrix,
    one,
    true_distance,
)

# ----------------------------------------------------------------------------- strategies

coord = st.floats(-20, 20, allow_nan=False)
angle = st.floats(-math.pi, math.pi, allow_nan=False)


@st.composite
def ellipses(draw, aspect_max: float = 1000.0):
    """One ellipse: any rotation, semi-axes from 0.05 to 10, aspect up to 1:aspect_max."""
    a = draw(st.floats(0.05, 10.0))
    aspect = draw(st.one_of(st.just(1.0), st.just(aspect_max), st.floats(1.0, aspect_max)))
    b = a / aspect
    if draw(st.booleans()):
        a, b = b, a
    return one([draw(coord), draw(coord)], [a, b], draw(angle))


@st.composite
def point_near(draw, e: Ellipses):
    """A point placed where the distance function is hardest: near the centre, on an axis,
    next to the boundary, in the plane, or far away."""
    c = e.centers[0]
    a, b = e.semi_axes[0]
    ca, sa = math.cos(e.angles[0]), math.sin(e.angles[0])
    kind = draw(st.sampled_from(["centre", "major_axis", "minor_axis", "boundary", "plane", "far"]))
    if kind == "centre":
        r = min(a, b)
        lx, ly = draw(st.floats(-1e-3, 1e-3)) * r, draw(st.floats(-1e-3, 1e-3)) * r
    elif kind == "major_axis":
        lx, ly = draw(st.floats(-2, 2)) * a, 0.0
    elif kind == "minor_axis":
        lx, ly = 0.0, draw(st.floats(-2, 2)) * b
    elif kind == "boundary":
        phi = draw(st.floats(0, 2 * math.pi))
        s = 1.0 + draw(st.floats(-1e-6, 1e-6))
        lx, ly = s * a * math.cos(phi), s * b * math.sin(phi)
    elif kind == "plane":
        lx, ly = draw(st.floats(-3, 3)) * max(a, b), draw(st.floats(-3, 3)) * max(a, b)
    else:
        r, phi = draw(st.floats(50, 1000)), draw(st.floats(0, 2 * math.pi))
        lx, ly = r * math.cos(phi), r * math.sin(phi)
    return np.array([c[0] + lx * ca - ly * sa, c[1] + lx * sa + ly * ca])


def local_radius(p, e: Ellipses) -> float:
    """The unit-circle radius of point p for ellipse 0, computed independently (no geometry)."""
    c, (a, b), t = e.centers[0], e.semi_axes[0], e.angles[0]
    d = np.asarray(p) - c
    x = d[0] * math.cos(t) + d[1] * math.sin(t)
    y = -d[0] * math.sin(t) + d[1] * math.cos(t)
    return math.hypot(x / a, y / b)


# ----------------------------------------------------------------------------- inclusion


def test_inside_basic_and_strict_boundary():
    e = WIDE
    pts = np.array([e.centers[0], g.boundary_point(e, 0.3)[0], e.centers[0] + [100, 0]])
    assert g.inside(pts, e)[:, 0].tolist() == [True, False, False]
    # on the boundary the robot's centre is allowed: not inside even with tol = 0
    assert not g.inside(g.boundary_point(e, 1.1), e, tol=0.0)[0, 0]


@given(st.data())
def test_inside_matches_unit_radius(data):
    e = data.draw(ellipses())
    p = data.draw(point_near(e))
    r = local_radius(p, e)
    assume(abs(r - 1.0) > 1e-6)
    assert bool(g.inside(p, e, tol=0.0)[0, 0]) == (r < 1.0)


@given(st.data())
def test_inside_tolerance_is_a_distance(data):
    """A point counted inside with tol is at least tol from the boundary (or, for an ellipse
    thinner than the tolerance, MAX_PENETRATION of its smaller semi-axis: never invisible)."""
    e = data.draw(ellipses(aspect_max=100.0))
    p = data.draw(point_near(e))
    tol = data.draw(st.sampled_from([1e-7, 1e-3, 1e-2]))
    depth = min(tol, g.MAX_PENETRATION * float(e.semi_axes.min()))
    if g.inside(p, e, tol=tol)[0, 0]:
        assert true_distance(p, e) >= depth * (1 - 1e-9)


def test_a_cover_thinner_than_the_tolerance_is_not_invisible():
    e = one([0, 0], [1.0, 1e-9], 0.3)
    assert g.inside(np.array([[0.0, 0.0]]), e, tol=1e-6)[0, 0]
    assert g.path_collides(np.array([[-1.0, -1.0], [1.0, 1.0]]), e, tol=1e-6)


def test_any_inside_bucketed_equals_dense():
    rng = np.random.default_rng(3)
    e = Ellipses.from_arrays(rng.uniform(0, 100, (60, 2)), rng.uniform(0.1, 6, (60, 2)),
                             rng.uniform(-3, 3, 60))
    pts = rng.uniform(-5, 105, (20_000, 2))
    pts[:10] = e.centers[:10]  # certainly inside
    pts[10] = [np.nan, 1.0]
    dense = g.inside(pts, e).any(axis=1)
    assert dense[:10].all()
    assert np.array_equal(g.any_inside(pts, e, chunk=1000), dense)  # bucketed path
    assert np.array_equal(g.any_inside(pts, e, chunk=10**9), dense)  # dense path
    assert not g.any_inside(pts, Ellipses.empty()).any()
    assert g.any_inside(np.zeros((0, 2)), e).shape == (0,)


# ----------------------------------------------------------------------------- distance


@given(st.data())
def test_signed_distance_vs_sampling(data):
    e = data.draw(ellipses())
    p = data.draw(point_near(e))
    d = float(g.signed_distance(p, e)[0, 0])
    truth = true_distance(p, e)
    assert abs(abs(d) - truth) <= 1e-9 * max(1.0, truth)
    r = local_radius(p, e)
    if abs(r - 1.0) > 1e-9:
        assert (d < 0) == (r < 1.0)
    # the closest point is on the boundary, and as far as the distance says
    q = g.closest_boundary_points(p, e)[0, 0]
    assert abs(local_radius(q, e) - 1.0) < 1e-9
    assert math.isclose(math.dist(p, q), abs(d), rel_tol=1e-9, abs_tol=1e-12)


@pytest.mark.parametrize("e", [UNIT_CIRCLE, WIDE, THIN, one([0, 0], [1e-3, 1.0], 0.0)],
                         ids=["circle", "wide", "thin", "thin_vertical"])
def test_distance_at_centre_and_on_axes(e):
    """The centre is the hardest point (Newton's pole): the distance is the minor semi-axis."""
    a, b = e.semi_axes[0]
    c = e.centers[0]
    assert math.isclose(g.signed_distance(c, e)[0, 0], -min(a, b), rel_tol=1e-12)
    for frac in (0.0, 1e-12, 1e-6, 0.3, 0.999):
        # on the major axis, inside
        ca, sa = math.cos(e.angles[0]), math.sin(e.angles[0])
        major = max(a, b)
        ux, uy = (ca, sa) if a >= b else (-sa, ca)
        p = c + frac * major * np.array([ux, uy]) + 1e-13 * np.array([-uy, ux])
        assert math.isclose(abs(g.signed_distance(p, e)[0, 0]), true_distance(p, e),
                            rel_tol=1e-8, abs_tol=1e-12), frac


def test_signed_distance_examples():
    e = one([0, 0], [2.0, 1.0])
    pts = np.array([[4.0, 0.0], [0.0, 3.0], [0.0, 0.0], [2.0, 0.0], [1.0, 0.0]])
    d = g.signed_distance(pts, e)[:, 0]
    assert np.allclose(d[:4], [2.0, 2.0, -1.0, 0.0], atol=1e-12)
    # (1, 0) inside the 2x1 ellipse: the closest point leaves the axis (Eberly's special case)
    qx = 4.0 * 1.0 / 3.0
    qy = math.sqrt(1 - (qx / 2) ** 2)
    assert math.isclose(d[4], -math.hypot(qx - 1.0, qy), rel_tol=1e-12)


def test_overlapping_nearest_cover_distance_matches_dense():
    rng = np.random.default_rng(7)
    centers = rng.uniform(0, 10, (25, 2))
    e = Ellipses.from_arrays(centers, rng.uniform(0.2, 3, (25, 2)), rng.uniform(-3, 3, 25))
    pts = rng.uniform(-2, 12, (3000, 2))
    dense = g.signed_distance(pts, e)
    d, j = g.nearest_cover_distance(pts, e, chunk=5000)
    assert np.allclose(d, dense.min(axis=1), rtol=0, atol=1e-12)
    assert np.allclose(dense[np.arange(len(pts)), j], d, rtol=0, atol=1e-12)
    # many ellipses (the k-d tree path), a few of them huge, points inside and far outside
    n = 400
    axes = rng.uniform(0.05, 2, (n, 2))
    axes[:3] = [[40.0, 0.5], [0.3, 25.0], [10.0, 10.0]]
    many = Ellipses.from_arrays(rng.uniform(0, 100, (n, 2)), axes, rng.uniform(-3, 3, n))
    pts = np.r_[rng.uniform(-60, 160, (800, 2)), many.centers[:50]]
    d, j = g.nearest_cover_distance(pts, many, chunk=20_000)
    dense = g.signed_distance(pts, many)
    assert np.allclose(d, dense.min(axis=1), rtol=0, atol=1e-12)
    assert np.allclose(dense[np.arange(len(pts)), j], d, rtol=0, atol=1e-12)
    d0, j0 = g.nearest_cover_distance(pts[:3], Ellipses.empty())
    assert np.isinf(d0).all() and (j0 == -1).all()


# ----------------------------------------------------------------------------- segments


def sampled_entry(p0, p1, e: Ellipses, n: int = 50_001) -> float | None:
    """First sample parameter where the segment is strictly inside (by a hair), or None."""
    t = np.linspace(0, 1, n)
    pts = p0[None, :] + t[:, None] * (p1 - p0)[None, :]
    ins = np.flatnonzero(g.algebraic(pts, e)[:, 0] < -1e-9)
    return float(t[ins[0]]) if len(ins) else None


@given(st.data())
def test_segment_entry_vs_sampling(data):
    e = data.draw(ellipses(aspect_max=100.0))
    p0 = data.draw(point_near(e))
    p1 = data.draw(point_near(e))
    assume(np.linalg.norm(p1 - p0) > 1e-6)
    t = g.segment_entry(p0, p1, e, tol=0.0)[0, 0]
    ts = sampled_entry(p0, p1, e)
    if ts is None:
        # sampling saw nothing; an exact entry can only be a sliver thinner than the grid
        if not np.isnan(t):
            q = p0 + (t + 1e-5) * (p1 - p0)
            assert g.algebraic(q, e)[0, 0] > -1e-6
    else:
        assert not np.isnan(t)
        assert t <= ts + 1e-12
        assert ts - t <= 2e-5 + 1e-9  # within a grid step
        q = p0 + t * (p1 - p0)
        assert abs(local_radius(q, e) - 1.0) < 1e-7 or t == 0.0


def test_segment_entry_cases():
    e = UNIT_CIRCLE
    # through the centre: enters at the boundary x = -1
    assert math.isclose(g.segment_entry([-2, 0], [2, 0], e)[0, 0], 0.25, rel_tol=1e-6)
    # tangent (touching y = 1) does not count as entering
    assert np.isnan(g.segment_entry([-2, 1], [2, 1], e, tol=0.0)[0, 0])
    # ends on the boundary: does not enter
    assert np.isnan(g.segment_entry([-2, 0], [-1, 0], e, tol=0.0)[0, 0])
    # starts inside: enters at once
    assert g.segment_entry([0, 0], [2, 0], e)[0, 0] == 0.0
    # a degenerate segment (a point)
    assert g.segment_entry([0.1, 0], [0.1, 0], e)[0, 0] == 0.0
    assert np.isnan(g.segment_entry([3, 0], [3, 0], e)[0, 0])
    # against several ellipses at once
    two = Ellipses.from_arrays([[0, 0], [5, 0]], [[1, 1], [1, 1]], [0, 0])
    t = g.segment_entry([[-2, 0], [-2, 3]], [[7, 0], [7, 3]], two)
    assert t.shape == (2, 2)
    assert np.allclose(t[0], [1 / 9, 6 / 9]) and np.isnan(t[1]).all()


def test_segment_entry_thin_ellipse_crossing():
    """A segment crossing a 1:1000 ellipse across its thin direction enters it."""
    e = one([0, 0], [1.0, 1e-3], 0.0)
    t = g.segment_entry([0.5, -1], [0.5, 1], e, tol=0.0)[0, 0]
    y_in = -1e-3 * math.sqrt(1 - 0.25)
    assert math.isclose(-1 + 2 * t, y_in, rel_tol=1e-9)


# ----------------------------------------------------------------------------- polylines


def test_first_collision_reports_the_first_entry():
    covers = Ellipses.from_arrays([[5, 0], [2, 0], [8, 0]], [[0.5, 0.5], [0.5, 0.5], [0.5, 0.5]],
                                  [0, 0, 0])
    path = np.array([[0, 0], [1, 0], [10, 0]])
    c = g.first_collision(path, covers)
    assert c is not None and c.cover == 1 and c.segment == 1
    assert math.isclose(c.point[0], 1.5, rel_tol=1e-6)
    assert g.first_collision([[0, 3], [10, 3]], covers) is None
    assert g.first_collision([[2, 0]], covers).cover == 1  # a single point inside
    assert g.first_collision([[0, 0], [1, 0]], Ellipses.empty()) is None
    # (x, y, heading) rows are accepted
    assert g.first_collision(np.c_[path, np.zeros(3)], covers).cover == 1


@settings(max_examples=20)
@given(st.integers(0, 2**32 - 1), st.sampled_from([50, 2000]))
def test_first_collision_matches_brute_force(seed, n_covers):
    """Indexed (STRtree) and dense pairing agree with a brute-force scan of every segment."""
    rng = np.random.default_rng(seed)
    covers = Ellipses.from_arrays(rng.uniform(0, 100, (n_covers, 2)),
                                  rng.uniform(0.05, 2.0, (n_covers, 2)) * (10 if n_covers == 50 else 1),
                                  rng.uniform(-3, 3, n_covers))
    path = np.cumsum(rng.normal(0, 1.0, (60, 2)), axis=0) + rng.uniform(20, 80, 2)
    c = g.first_collision(path, covers)
    t = g.segment_entry(path[:-1], path[1:], covers)
    hits = np.argwhere(~np.isnan(t))
    if len(hits) == 0:
        assert c is None
        return
    key = hits[:, 0] + t[hits[:, 0], hits[:, 1]]
    s, j = hits[int(np.argmin(key))]
    assert c is not None and c.segment == s
    assert math.isclose(c.t, t[s, j], abs_tol=1e-12)
    if s > 0:
        assert not g.path_collides(path[: s + 1], covers)


# ----------------------------------------------------------------------------- rays


@given(st.data())
def test_ray_cast_vs_marching(data):
    e = data.draw(ellipses(aspect_max=100.0))
    o = data.draw(point_near(e))
    th = data.draw(angle)
    r = float(g.ray_cast(o, np.array([th]), e, max_range=1e4)[0])
    d = np.array([math.cos(th), math.sin(th)])
    if local_radius(o, e) < 1.0:
        assert r == 0.0
        return
    far = np.linalg.norm(o - e.centers[0]) + max(e.semi_axes[0]) + 1.0
    s = np.linspace(0, far, 100_001)
    u = g.algebraic(o[None, :] + s[:, None] * d[None, :], e)[:, 0]
    idx = np.flatnonzero(u < 0)
    if len(idx) == 0:
        # march saw nothing: a hit can only be a graze thinner than the step
        if r < 1e4:
            q = o + r * d
            assert abs(local_radius(q, e) - 1.0) < 1e-6
    else:
        step = s[1]
        assert s[idx[0]] - step - 1e-9 <= r <= s[idx[0]] + 1e-9


def test_ray_cast_cases():
    e = UNIT_CIRCLE
    assert math.isclose(g.ray_cast([[-3, 0]], [0.0], e)[0], 2.0)
    assert g.ray_cast([[-3, 0]], [math.pi], e, max_range=7.0)[0] == 7.0  # pointing away
    assert g.ray_cast([[0, 0]], [1.0], e)[0] == 0.0  # from inside
    # one origin, many directions (a range sensor sweep)
    ang = np.linspace(-math.pi, math.pi, 9)
    r = g.ray_cast([[-3, 0]], ang, e, max_range=100.0)
    assert r.shape == (9,) and math.isclose(r[4], 2.0)
    # unit-vector directions and no ellipses
    assert math.isclose(g.ray_cast([[0, -5]], np.array([[0.0, 1.0]]), e)[0], 4.0)
    assert g.ray_cast([[0, 0]], [0.0], Ellipses.empty(), max_range=3.0)[0] == 3.0
    # overlapping ellipses: the nearest boundary wins
    two = Ellipses.from_arrays([[0, 0], [1.5, 0]], [[1, 1], [1, 1]], [0, 0])
    assert math.isclose(g.ray_cast([[5, 0]], [math.pi], two)[0], 2.5)


# ----------------------------------------------------------------------------- tangents, support


@given(st.data())
def test_tangent_points_are_supporting(data):
    e = data.draw(ellipses(aspect_max=100.0))
    p = data.draw(point_near(e))
    assume(local_radius(p, e) > 1.0 + 1e-6)
    tp = g.tangent_points(p, e)[0]
    assert np.isfinite(tp).all()
    # the whole ellipse lies on one side of each line p -> tangent point, touching it there
    phi = np.linspace(0, 2 * math.pi, 4001)
    b = g.boundary_point(e, phi[:, None])[:, 0]
    scale = max(e.semi_axes[0]) + np.linalg.norm(p - e.centers[0])
    sides = []
    for q in tp:
        assert abs(local_radius(q, e) - 1.0) < 1e-9
        v = q - p
        n = np.array([-v[1], v[0]]) / np.linalg.norm(v)
        s = (b - p) @ n
        assert (s.min() >= -1e-9 * scale) or (s.max() <= 1e-9 * scale)
        sides.append(np.sign(s[np.argmax(np.abs(s))]))
    # index 0 is on the left looking from p to the centre, index 1 on the right
    to_c = e.centers[0] - p
    cross = [to_c[0] * (q - p)[1] - to_c[1] * (q - p)[0] for q in tp]
    assert cross[0] >= -1e-9 * scale**2 and cross[1] <= 1e-9 * scale**2


def test_tangent_points_inside_is_nan():
    assert np.isnan(g.tangent_points([0, 0], UNIT_CIRCLE)).all()
    tp = g.tangent_points([2, 0], UNIT_CIRCLE)[0]
    assert np.allclose(sorted(tp[:, 1]), [-math.sqrt(3) / 2, math.sqrt(3) / 2])
    assert np.allclose(tp[:, 0], 0.5)


@given(st.data())
def test_support_point_maximises_the_normal(data):
    e = data.draw(ellipses())
    th = data.draw(angle)
    q = g.support_point(e, th)[0]
    n = np.array([math.cos(th), math.sin(th)])
    phi = np.linspace(0, 2 * math.pi, 20001)
    b = g.boundary_point(e, phi[:, None])[:, 0]
    assert abs(local_radius(q, e) - 1.0) < 1e-9
    assert q @ n >= (b @ n).max() - 1e-9 * max(1.0, max(e.semi_axes[0]))


# ----------------------------------------------------------------------------- polylines


@given(st.lists(st.tuples(coord, coord), min_size=0, max_size=30), st.floats(0.01, 5.0))
def test_path_length_and_resample(points, spacing):
    p = np.array(points, dtype=float).reshape(-1, 2)
    L = g.path_length(p)
    assert math.isclose(L, sum(math.dist(a, b) for a, b in itertools.pairwise(points)), abs_tol=1e-9)
    pts, w = g.resample(p, spacing)
    if len(p) >= 2:
        assert math.isclose(w.sum(), L, rel_tol=1e-9, abs_tol=1e-9)
        assert np.all(np.hypot(*np.diff(pts, axis=0).T) <= spacing * (1 + 1e-9))
        assert math.isclose(g.path_length(pts), L, rel_tol=1e-9, abs_tol=1e-9)
        assert np.allclose(pts[0], p[0]) and np.allclose(pts[-1], p[-1])


def test_resample_rejects_bad_spacing():
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="spacing"):
            g.resample([[0, 0], [1, 0]], bad)


def test_in_bounds():
    b = (0, 0, 10, 5)
    assert g.in_bounds([[0, 0], [10, 5], [5, 2], [10.1, 2], [5, -0.1]], b).tolist() == [
        True, True, True, False, False]
    assert g.polyline_in_bounds([[1, 1], [9, 4]], b)
    assert not g.polyline_in_bounds([[1, 1], [11, 4]], b)


def test_wrap_angle():
    a = np.array([0, math.pi, -math.pi, 3 * math.pi, 7.0])
    w = g.wrap_angle(a)
    assert np.all((w >= -math.pi) & (w < math.pi))
    assert np.allclose(np.cos(w), np.cos(a)) and np.allclose(np.sin(w), np.sin(a))


def test_bounding_boxes_are_exact():
    e = Ellipses.from_arrays([[1, 2], [0, 0]], [[3, 1], [2, 1e-3]], [0.7, -1.2])
    box = e.bounding_boxes()
    phi = np.linspace(0, 2 * math.pi, 200_001)
    b = g.boundary_point(e, phi[:, None])  # (k, n, 2)
    assert np.allclose(box[:, :2], b.min(axis=0), atol=1e-8)
    assert np.allclose(box[:, 2:], b.max(axis=0), atol=1e-8)


# ----------------------------------------------------------------------------- enclosing ellipse


def assert_encloses(points, c, semi, ang):
    A = ellipse_matrix(semi, ang)
    d = np.asarray(points) - c
    assert np.einsum("ki,ij,kj->k", d, A, d).max() <= 1.0 + 1e-9


def test_mee_triangle_is_steiner_circumellipse():
    tri = np.array([[0.0, 0.0], [4.0, 0.0], [1.0, 3.0]])
    c, semi, ang = g.min_enclosing_ellipse(tri)
    (ux, uy), (vx, vy) = tri[1] - tri[0], tri[2] - tri[0]
    area_t = 0.5 * abs(ux * vy - uy * vx)
    assert math.isclose(math.pi * semi[0] * semi[1], 4 * math.pi * area_t / (3 * math.sqrt(3)),
                        rel_tol=1e-9)
    assert np.allclose(c, tri.mean(axis=0))  # its centre is the centroid
    assert_encloses(tri, c, semi, ang)


@pytest.mark.parametrize("w,h,theta", [(4.0, 1.0, 0.0), (2.0, 2.0, 0.0), (10.0, 0.01, 0.6)])
def test_mee_rectangle(w, h, theta):
    R = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    rect = np.array([[0, 0], [w, 0], [w, h], [0, h]]) @ R.T + [3.0, -2.0]
    c, semi, ang = g.min_enclosing_ellipse(rect)
    assert np.allclose(sorted(semi), sorted([w / math.sqrt(2), h / math.sqrt(2)]), rtol=1e-9)
    assert np.allclose(c, rect.mean(axis=0))
    assert_encloses(rect, c, semi, ang)


@given(st.integers(0, 2**32 - 1), st.integers(3, 12))
def test_mee_random_points_enclosing_and_minimal(seed, k):
    rng = np.random.default_rng(seed)
    pts = rng.normal(0, 1, (k, 2)) * rng.uniform(0.1, 10, 2) + rng.uniform(-100, 100, 2)
    assume(abs(np.linalg.det(np.cov(pts.T))) > 1e-9)
    c, semi, ang = g.min_enclosing_ellipse(pts)
    assert_encloses(pts, c, semi, ang)
    area = math.pi * semi[0] * semi[1]
    A0 = ellipse_matrix(semi, ang)
    # no nearby enclosing ellipse (perturbed centre and shape, rescaled to enclose) is smaller
    for _ in range(200):
        dc = rng.normal(0, 1e-3, 2) * semi.max()
        dA = rng.normal(0, 1e-3, (2, 2))
        A = A0 @ (np.eye(2) + (dA + dA.T) / 2)
        if np.linalg.eigvalsh(A).min() <= 0:
            continue
        assert ellipse_area_enclosing(pts, c + dc, A) >= area * (1 - 1e-9)


def test_mee_near_cocircular_polygon_is_fast_and_valid():
    """Points almost on a circle made Khachiyan's iteration crawl for seconds."""
    pts = np.array([[459.7124, 331.3481], [459.1371, 332.3059], [458.8041, 332.4902],
                    [456.9421, 331.7317], [456.9359, 331.7178], [456.8395, 331.4063],
                    [458.1319, 329.6835], [459.6819, 330.7696]])
    c, semi, ang = g.min_enclosing_ellipse(pts)
    assert_encloses(pts, c, semi, ang)
    interior = np.vstack([pts, pts.mean(axis=0)])  # an interior point changes nothing
    _, semi2, _ = g.min_enclosing_ellipse(interior)
    assert np.allclose(semi2, semi, rtol=1e-9)


def test_inside_pairs_is_inside_on_the_chosen_pairs():
    rng = np.random.default_rng(3)
    ell = Ellipses.from_arrays(rng.uniform(-5, 5, (40, 2)), rng.uniform(0.01, 3, (40, 2)),
                               rng.uniform(-3, 3, 40))
    pts = rng.uniform(-8, 8, (500, 2))
    pi, oj = rng.integers(0, 500, 3000), rng.integers(0, 40, 3000)
    full = g.inside(pts, ell)
    got = g.inside_pairs(pts, ell, pi, oj)
    np.testing.assert_array_equal(got, full[pi, oj])
    assert got.any() and not got.all()


# ----------------------------------------------------------------------------- thin covers, exactly


def _exact_min_unit_radius2(p0, p1, ellipse: Ellipses) -> Fraction:
    """min over the segment of the squared unit-circle radius, in exact rational arithmetic on the
    float inputs (the ellipse is the one its float centre, axes, cos and sin describe)."""
    (cx, cy), (a, b) = ellipse.centers[0], ellipse.semi_axes[0]
    cs, sn = Fraction(float(ellipse.cos[0])), Fraction(float(ellipse.sin[0]))

    def unit(p):
        dx, dy = Fraction(float(p[0])) - Fraction(float(cx)), Fraction(float(p[1])) - Fraction(float(cy))
        return (dx * cs + dy * sn) / Fraction(float(a)), (dy * cs - dx * sn) / Fraction(float(b))

    u0, u1 = unit(p0), unit(p1)
    d = (u1[0] - u0[0], u1[1] - u0[1])
    t = min(max(-(u0[0] * d[0] + u0[1] * d[1]) / (d[0] ** 2 + d[1] ** 2), Fraction(0)), Fraction(1))
    q = (u0[0] + t * d[0], u0[1] + t * d[1])
    return q[0] ** 2 + q[1] ** 2


@pytest.mark.parametrize("minor", [1e-7, 1e-8, 3e-9])
def test_segment_test_is_exact_on_thin_ellipses(minor):
    """Safety 0, a semi-axis of 1e-7 and less, random segments: the float test agrees with exact
    rational arithmetic on every segment that stays out (min radius >= 1) and every one that goes
    deeper than 1e-6 of the way in. (On main 5% of the segments that never touch were flagged.)"""
    rng = np.random.default_rng(int(-math.log10(minor) * 10))
    missed = clear = entered = 0
    for _ in range(300):
        e = one(rng.uniform(-5, 5, 2), [rng.uniform(0.5, 3.0), minor], rng.uniform(-math.pi, math.pi))
        p0, p1 = rng.uniform(-10, 10, 2), rng.uniform(-10, 10, 2)
        m2 = _exact_min_unit_radius2(p0, p1, e)
        flagged = not np.isnan(g.segment_entry(p0[None], p1[None], e, tol=0.0)[0, 0])
        if m2 >= 1:
            clear += 1
            missed += flagged
        elif m2 < Fraction(1) - Fraction(1, 10**6):
            entered += 1
            missed += not flagged
    assert missed == 0
    assert clear > 100 and entered > 10  # both sides of the question were asked


def test_ray_cast_is_exact_on_thin_ellipses():
    """The sensor's ray test uses the same stable chord formula: a ray that passes a thin cover
    well outside its unit circle does not see it, one through its middle does."""
    e = one([0.0, 0.0], [2.0, 1e-8], 0.7)
    n = np.array([-math.sin(0.7), math.cos(0.7)])  # the minor-axis direction
    along = np.array([math.cos(0.7), math.sin(0.7)])
    origins = np.array([n * 5e-8 - 9 * along, -n * 3e-8 - 9 * along, -9 * along])
    d = g.ray_cast(origins, np.full(3, 0.7), e)
    assert np.isinf(d[0]) and np.isinf(d[1])
    assert math.isclose(d[2], 7.0, rel_tol=1e-9)


def test_min_enclosing_ellipse_memory_is_linear_in_the_vertices(monkeypatch):
    """On main a 2 x 10^4-vertex polygon took 3.2 GB (k x k matrices on the hull); the core set
    keeps the peak to a few arrays of the hull's size. A near-elliptical wobbly ring is the hard
    case: every vertex is almost on the optimum."""
    import tracemalloc

    t = np.linspace(0.0, 2.0 * np.pi, 20_000, endpoint=False)
    P = np.c_[3.0 * np.cos(t) + 10.0, np.sin(t) + 5.0] * (1.0 + 1e-3 * np.sin(7.0 * t))[:, None]
    tracemalloc.start()
    try:
        c, semi, ang = g.min_enclosing_ellipse(P)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 50 * 2**20, peak
    # the answer is enclosing and minimal: every vertex inside, the extreme ones on the boundary
    body = Ellipses.from_arrays([c], [semi], [ang])
    r = np.sqrt(g.algebraic(P, body)[:, 0] + 1.0)
    assert r.max() <= 1.0 + 1e-9 and r.max() >= 1.0 - 1e-9
    # the same ellipse as the dense solver (no core set) on a subsample that keeps the vertices
    # nearest the boundary
    idx = np.unique(np.r_[np.argsort(r)[-40:], np.arange(0, len(P), 400)])
    monkeypatch.setattr(g, "CORE_SET_SIZE", 10**6)
    c2, semi2, _ = g.min_enclosing_ellipse(P[idx])
    assert np.allclose(c, c2, rtol=1e-7) and np.allclose(semi, semi2, rtol=1e-7)


def _closest_local_newton_on_f(x, y, a, b):
    """The closest-point iteration before Newton's method moved from F to G (bench.geometry at
    d4990c9, verbatim): Newton on F(s) = (A X / (s + D))^2 + (B Y / s)^2 - 1 from the lower end of
    the bracket, with a geometric bisection step alongside, 10 rounds on the reference workload.
    It equalled the in-place iteration before it bit for bit; it is the reference the current
    iteration must agree with to rounding."""
    x, y, a, b = (np.asarray(v, dtype=float) for v in (x, y, a, b))
    if not x.shape == y.shape == a.shape == b.shape:  # (np.broadcast_arrays costs ~10 us)
        x, y, a, b = np.broadcast_arrays(x, y, a, b)
    shape = x.shape
    x, y, a, b = (v.reshape(-1) for v in (x, y, a, b))  # flat: the iteration indexes points
    px, py = np.abs(x), np.abs(y)
    # Work with the major axis along x; swap where it is not. (Each np.where below that has
    # no point to choose for is skipped: it would only copy.)
    swap = b > a
    swapped = bool(swap.any())
    if swapped:
        A, B = np.where(swap, b, a), np.where(swap, a, b)
        X, Y = np.where(swap, py, px), np.where(swap, px, py)
    else:
        A, B, X, Y = a, b, px, py
    D = A * A - B * B
    AX, BY = A * X, B * Y
    # Y == 0: on the major axis. Near the centre (A X <= D) the closest point leaves the axis.
    on_axis = Y == 0
    special = on_axis & (AX <= D)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        lo = np.maximum(BY, AX - D)
        hi = np.maximum(np.hypot(AX, BY), lo)
        s = lo.copy()
        # Only the points still iterating are carried (each point's arithmetic is its own, so
        # the result is the same as iterating all of them in place).
        act = (~special & (hi > lo)).nonzero()[0]  # (np.flatnonzero without its wrapper)
        if len(act) < len(s):
            lo, hi, s_, ax, by, dd = lo[act], hi[act], s[act], AX[act], BY[act], D[act]
        else:  # every point iterates (lo, hi and s_ are replaced before anything writes them)
            s_, ax, by, dd = s, AX, BY, D
        # The round below does the same arithmetic as one expression per quantity, element by
        # element (the same operands, the same order), with fewer numpy calls: temporaries
        # updated in place, constants as 0-d arrays (a Python float is converted on every
        # call), survivors taken by index (cheaper than a boolean mask).
        one, minus_two, zero, rel, f_tol = (np.array(v) for v in (1.0, -2.0, 0.0, 4e-16, 1e-15))
        k = len(act)
        for _ in range(200):
            if not k:
                break
            # (sd, g1, g2 and df are this round's own arrays: once read, each holds the next
            # quantity instead of a new one)
            sd = s_ + dd
            g1 = ax / sd
            g2 = by / s_
            g1 *= g1
            g2 *= g2
            f = g1 + g2
            f -= one  # F(s) = (A X / (s + D))^2 + (B Y / s)^2 - 1
            df = g1 / sd
            df += np.divide(g2, s_, out=g2)
            df *= minus_two  # F'(s) = -2 (g1 / (s + D) + g2 / s)
            # F >= 0 at s (s never passes the root), so s is a lower bound.
            newton_ok = df < zero
            newton_ok &= f > zero
            step = np.divide(f, df, out=sd)
            newton = np.where(newton_ok, np.subtract(s_, step, out=step), s_)
            mid = lo * hi
            np.sqrt(mid, out=mid)
            m1 = np.add(mid, dd, out=g1)
            np.divide(ax, m1, out=m1)
            m1 *= m1
            m2 = np.divide(by, mid, out=g2)
            m2 *= m2
            m1 += m2
            # F(mid) >= 0: the root is above mid (v - 1 >= 0 exactly when v >= 1: a difference
            # from 1 never rounds to zero or changes sign)
            above = m1 >= one
            lo = np.where(above, np.maximum(lo, mid, out=df), lo)
            hi = np.where(above, hi, np.minimum(hi, mid, out=g1))
            s_new = np.maximum(newton, lo, out=newton)
            np.minimum(s_new, hi, out=s_new)
            np.maximum(lo, s_new, out=lo)  # lo is np.where's new array, no one else's
            # done: (s_new - s <= 4e-16 s_new) & (f <= 1e-15) | (hi - lo <= 4e-16 hi)
            done = np.subtract(s_new, s_, out=df) <= np.multiply(s_new, rel, out=g1)
            done &= f <= f_tol
            done |= np.subtract(hi, lo, out=df) <= np.multiply(hi, rel, out=g1)
            s[act] = s_new
            if np.count_nonzero(done):
                keep = np.logical_not(done, out=done).nonzero()[0]
                act, lo, hi, s_ = act[keep], lo[keep], hi[keep], s_new[keep]
                ax, by, dd = ax[keep], by[keep], dd[keep]
                k = len(act)
            else:
                s_ = s_new
        qx = A * A * X / (s + D)
        qy = np.where(Y > 0, B * B * Y / s, 0.0)
        if special.any():
            sqx = np.where(D > 0, A * AX / D, 0.0)
            sqy = B * np.sqrt(np.clip(1.0 - (sqx / A) ** 2, 0.0, None))
            qx = np.where(special, sqx, qx)
            qy = np.where(special, sqy, qy)
    # On the major axis beyond the special region the closest point is the vertex (A, 0).
    if on_axis.any():
        qx = np.where(on_axis & ~special, A, qx)
    if swapped:
        qx, qy = np.where(swap, qy, qx), np.where(swap, qx, qy)
    return (qx * np.where(x < 0, -1.0, 1.0)).reshape(shape), (qy * np.where(y < 0, -1.0, 1.0)).reshape(shape)


def _closest_point_cases():
    rng = np.random.default_rng(11)
    n = 20_000
    x, y = rng.normal(0, 5, n), rng.normal(0, 5, n)
    a, b = rng.uniform(0.01, 5, n), rng.uniform(0.01, 5, n)
    # on an axis, circles, near the centre, near the pole of thin ellipses, far away, on the boundary
    x[:500] = 0
    y[500:1000] = 0
    a[1000:1500] = b[1000:1500]
    x[1500:2000] *= 1e-9
    y[2000:2500] *= 1e-12
    b[2500:3000] = 1e-9 * a[2500:3000]
    x[3000:3500] *= 1e8
    x[3500:4000], y[3500:4000] = 0, a[3500:4000] * (1 + 1e-7)
    x[4000:4010] = np.nan
    # near the evolute's cusp on the major axis (x = (a^2 - b^2) / a, Newton on G alone is slow
    # there), at the vertex of needles (b^2 below a's ulp), near the boundary inside and out
    k = slice(5000, 6000)
    b[k] = a[k] * 10 ** rng.uniform(-12, 0, 1000)
    off = rng.choice([-1, 1], 1000) * 10 ** rng.uniform(-16, 0, 1000)
    x[k] = (a[k] ** 2 - b[k] ** 2) / a[k] * (1 + off)
    y[k] = b[k] * 10 ** rng.uniform(-16, 0, 1000)
    k = slice(6000, 6500)
    b[k] = a[k] * 10 ** rng.uniform(-12, -8, 500)
    x[k], y[k] = a[k], b[k] * 10 ** rng.uniform(-14, 0, 500)
    k = slice(6500, 7500)
    t = rng.uniform(0, 2 * np.pi, 1000)
    f = 1 + rng.choice([-1, 1], 1000) * 10 ** rng.uniform(-16, -1, 1000)
    x[k], y[k] = a[k] * np.cos(t) * f, b[k] * np.sin(t) * f
    return x, y, a, b


def test_the_closest_point_iteration_agrees_with_newton_on_f_to_rounding():
    # Newton on G instead of F stops at a different last bit: the distances agree within a few
    # ulp (1e-14 of the distance plus 1e-15 of the axes), the points are on the ellipse, and
    # exactly the same points are NaN
    x, y, a, b = _closest_point_cases()
    for args in [(x, y, a, b), (x[:300, None], y[:300, None], a[None, :40], b[None, :40]),
                 (3.0, 0.5, 2.0, 1.0), (x[:50], y[:50], 2.0, 1.0),
                 (x[5000:7500], y[5000:7500], a[5000:7500], b[5000:7500])]:
        got, want = g._closest_local(*args), _closest_local_newton_on_f(*args)
        px, py, pa, pb = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in args))
        for u, v in zip(got, want):
            assert np.shape(u) == np.shape(v)
            assert np.array_equal(np.isnan(u), np.isnan(v))
        ok = ~np.isnan(want[0]) & ~np.isnan(want[1])
        d_got = np.hypot(px - got[0], py - got[1])[ok]
        d_want = np.hypot(px - want[0], py - want[1])[ok]
        axes = np.maximum(pa, pb)[ok]
        assert np.all(np.abs(d_got - d_want) <= 1e-14 * d_want + 1e-15 * axes)
        on = (got[0][ok] / pa[ok]) ** 2 + (got[1][ok] / pb[ok]) ** 2 - 1.0
        assert np.abs(on).max() <= 4e-15
        # the same quadrant: the sign of each coordinate is the point's
        assert np.all(got[0][ok] * px[ok] >= 0) and np.all(got[1][ok] * py[ok] >= 0)


def test_nearest_distances_of_several_queries_equal_their_own_calls():
    rng = np.random.default_rng(3)
    few = Ellipses.from_arrays(rng.uniform(0, 10, (7, 2)), rng.uniform(0.2, 3, (7, 2)), rng.uniform(-3, 3, 7))
    n = 120  # more than 64 ellipses and points: the k-d tree path
    many = Ellipses.from_arrays(rng.uniform(0, 100, (n, 2)), rng.uniform(0.05, 2, (n, 2)), rng.uniform(-3, 3, n))
    queries = [(rng.uniform(-2, 12, (600, 2)), few), (rng.uniform(-2, 12, (33, 2)), few),
               (rng.uniform(-10, 110, (300, 2)), many), (rng.uniform(0, 1, (5, 2)), Ellipses.empty())]
    for chunk in (100_000, 500):  # 500: too big for one solve, each query on its own
        for (d, j), (p, e) in zip(g.nearest_cover_distances(queries, chunk=chunk), queries):
            d0, j0 = g.nearest_cover_distance(p, e, chunk=chunk)
            assert np.array_equal(d, d0) and np.array_equal(j, j0)


def test_first_collision_with_box_pruning_equals_the_exact_test_on_every_pair():
    rng = np.random.default_rng(8)
    e = Ellipses.from_arrays(rng.uniform(0, 20, (12, 2)), rng.uniform(0.1, 3, (12, 2)), rng.uniform(-3, 3, 12))
    boxes = e.bounding_boxes()
    for k in range(300):
        n = int(rng.integers(2, 40))
        path = rng.uniform(-2, 22, (n, 2))
        if k % 3 == 0:  # segments grazing a box's edge or an ellipse's extreme point
            j = int(rng.integers(len(e)))
            path[:, 0] = boxes[j, 2] + rng.choice([-1e-9, 0.0, 1e-9])
        tol = [None, 1e-6, 0.0][k % 3]
        p0, p1 = path[:-1], path[1:]
        seg = np.repeat(np.arange(n - 1), len(e))
        ell = np.tile(np.arange(len(e)), n - 1)
        t = g._segment_entry_pairs(p0[seg], p1[seg], e.take(ell), tol)
        hit = ~np.isnan(t)
        got = g.first_collision(path, e, tol)
        if not hit.any():
            assert got is None
            continue
        best = int(np.argmin(seg[hit] + t[hit]))
        assert got is not None and (got.segment, got.t, got.cover) == (int(seg[hit][best]), float(t[hit][best]),
                                                                        int(ell[hit][best]))


def _nearest_of_by_sort(m, rows, cols, loc, a, b, qx, qy):
    """_nearest_of's stable sort by (point, distance): the reference for its dense table."""
    return g._nearest_of(m, rows, cols, loc, a, b, qx, qy)  # n omitted: the sort


def test_nearest_of_dense_table_picks_what_the_sort_picks():
    rng = np.random.default_rng(5)
    m, n = 40, 6
    pick = rng.random((m, n)) < 0.5
    pick[[3, 17]] = False  # points without candidates: (inf, -1)
    rows, cols = np.nonzero(pick)  # row-major, as the all-pairs pruning gives
    k = len(rows)
    a, b = rng.uniform(0.5, 2, k), rng.uniform(0.5, 2, k)
    loc = rng.normal(0, 3, (k, 2))
    # exact ties: two candidates of one point at the same distance (the same local point and axes)
    same = np.flatnonzero(np.r_[False, rows[1:] == rows[:-1]])[:5]
    loc[same], a[same], b[same] = loc[same - 1], a[same - 1], b[same - 1]
    qx, qy = g._closest_local(loc[:, 0], loc[:, 1], a, b)
    want = _nearest_of_by_sort(m, rows, cols, loc, a, b, qx, qy)
    got = g._nearest_of(m, rows, cols, loc, a, b, qx, qy, n)
    assert len(same) and set(range(m)) - set(rows.tolist())  # ties and empty rows are exercised
    assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
    assert np.all(got[1][np.setdiff1d(np.arange(m), rows)] == -1)


def test_nearest_distance_of_few_ellipses_equals_the_pairwise_exact_distance():
    # the all-pairs pruning with offsets kept, and the dense table: the exact distance to every
    # ellipse (signed_distance, in the world frame: equal to rounding), and the first of equal ones
    rng = np.random.default_rng(9)
    e = Ellipses.from_arrays(rng.uniform(0, 10, (9, 2)), rng.uniform(0.1, 3, (9, 2)), rng.uniform(-3, 3, 9))
    twin = Ellipses.from_arrays(np.r_[e.centers, e.centers[:2]], np.r_[e.semi_axes, e.semi_axes[:2]],
                                np.r_[e.angles, e.angles[:2]])  # ellipses 9, 10 repeat 0, 1: exact ties
    pts = rng.uniform(-3, 13, (500, 2))
    for ells in (e, twin):
        d, j = g.nearest_cover_distance(pts, ells)
        full = g.signed_distance(pts, ells)
        assert np.allclose(d, full.min(axis=1), rtol=0, atol=1e-12)
        assert np.allclose(d, full[np.arange(len(pts)), j], rtol=0, atol=1e-12)  # j is where it is
    assert not np.isin(g.nearest_cover_distance(pts, twin)[1], [9, 10]).any()


def test_an_ellipse_sets_parts_are_its_arrays_computed_once_and_read_only():
    rng = np.random.default_rng(12)
    e = Ellipses.from_arrays(rng.uniform(0, 10, (9, 2)), rng.uniform(0.1, 3, (9, 2)), rng.uniform(-3, 3, 9))
    parts = e._parts
    assert e._parts is parts  # computed once
    assert np.array_equal(parts.boxes, e.bounding_boxes()) and np.array_equal(parts.cos, e.cos)
    assert np.array_equal(parts.amax, e.semi_axes.max(axis=1)) and np.array_equal(parts.amin, e.semi_axes.min(axis=1))
    for v in (parts.cx, parts.cos, parts.amax, parts.boxes, *parts.padded_boxes):
        assert not v.flags.writeable
    assert parts.centre_tree() is parts.centre_tree() and parts.box_tree() is parts.box_tree()
