"""bench.tangents against sampled ground truth: bitangents, crossings, arc lengths, tangent chords."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.spatial import ConvexHull

from bench import geometry, tangents
from bench.geometry import Ellipses

SAMPLES = 20_000  # boundary points per ellipse for the sampled ground truth

coord = st.floats(-10, 10, allow_nan=False)
axis = st.floats(0.05, 6.0, allow_nan=False)
angle = st.floats(-math.pi, math.pi, allow_nan=False)
thinness = st.floats(0.01, 1.0, allow_nan=False)  # b / a, down to very thin


@st.composite
def ellipse(draw):
    a = draw(axis)
    return Ellipses.from_arrays([[draw(coord), draw(coord)]], [[a, a * draw(thinness)]], [draw(angle)])


def boundary(e: Ellipses, k: int = SAMPLES) -> np.ndarray:
    return geometry.boundary_point(e, np.linspace(0, 2 * np.pi, k, endpoint=False)[None, :].T)[:, 0, :]


def scale(*es) -> float:
    return max(float(np.max(e.semi_axes)) for e in es) + max(float(np.max(np.abs(e.centers))) for e in es)


@settings(max_examples=150, deadline=None)
@given(ellipse(), ellipse())
def test_bitangent_lines_touch_and_support_both(e1, e2):
    bt = tangents.bitangents(e1, e2)
    L = scale(e1, e2)
    b1, b2 = boundary(e1), boundary(e2)
    for k in range(len(bt)):
        n = np.array([math.cos(bt.alpha[k]), math.sin(bt.alpha[k])])
        p = n @ bt.p1[k]
        # The tangent points lie on their ellipses (exact signed distance ~ 0) and on one line.
        assert abs(geometry.signed_distance(bt.p1[k:k + 1], e1)[0, 0]) < 1e-9 * L
        assert abs(geometry.signed_distance(bt.p2[k:k + 1], e2)[0, 0]) < 1e-9 * L
        assert abs(n @ bt.p2[k] - p) < 1e-9 * L
        # A supporting line of each: no sampled boundary point beyond it on the wrong side.
        assert np.max(b1 @ n) <= p + 1e-9 * L
        if bt.kind[k] == tangents.OUTER:
            assert np.max(b2 @ n) <= p + 1e-9 * L
        else:
            assert np.min(b2 @ n) >= p - 1e-9 * L
        # The anomalies give back the points.
        assert np.allclose(geometry.boundary_point(e1, bt.phi1[k]), bt.p1[k], atol=1e-9 * L)
        assert np.allclose(geometry.boundary_point(e2, bt.phi2[k]), bt.p2[k], atol=1e-9 * L)


def _random_pairs(n, seed):
    rng = np.random.default_rng(seed)
    a = rng.uniform(0.2, 4, (n, 2))
    a[:, 1] = a[:, 0] * rng.uniform(0.02, 1.0, n)
    c = rng.uniform(-4, 4, (n, 2))
    b = rng.uniform(0.2, 4, (n, 2))
    b[:, 1] = b[:, 0] * rng.uniform(0.02, 1.0, n)
    d = rng.uniform(-4, 4, (n, 2))
    return (Ellipses.from_arrays(c, a, rng.uniform(0, np.pi, n)),
            Ellipses.from_arrays(d, b, rng.uniform(0, np.pi, n)))


def _hull_bridges(p1, p2) -> int:
    """Edges of the convex hull of the two sampled boundaries that join the two ellipses."""
    pts = np.concatenate([p1, p2])
    owner = np.r_[np.zeros(len(p1), int), np.ones(len(p2), int)]
    hull = ConvexHull(pts)
    return int(np.sum(owner[hull.simplices[:, 0]] != owner[hull.simplices[:, 1]]))


def test_bitangent_counts_match_sampled_hull_and_overlap():
    """Outer bitangents are the convex hull's bridges between the two ellipses (2 for disjoint,
    2 or 4 for crossing, 0 for nested); inner ones exist (2 of them) exactly when the ellipses are
    disjoint. Ground truth from 2,000 samples per boundary (hull) and 720-gons (overlap); near-ties
    are skipped."""
    import shapely

    e1, e2 = _random_pairs(300, seed=3)
    bt = tangents.bitangents(e1, e2)
    seen = {0: 0, 2: 0, 4: 0}
    for k in range(len(e1)):
        a, b = e1.take(k), e2.take(k)
        p1, p2 = boundary(a, 2000), boundary(b, 2000)
        pa, pb = shapely.Polygon(boundary(a, 720)), shapely.Polygon(boundary(b, 720))
        gap = pa.distance(pb)
        rim = pa.exterior.distance(pb.exterior)  # 0 when the boundaries cross
        overlap = pa.intersection(pb).area
        near_touch = 0 < rim < 1e-2
        thin_cross = rim == 0 and min(overlap, pa.area - overlap, pb.area - overlap) < 1e-2
        if near_touch or thin_cross:
            continue  # nearly touching or barely crossing: the sampled truth is not decisive
        outer = int(np.sum((bt.pair == k) & (bt.kind == tangents.OUTER)))
        inner = int(np.sum((bt.pair == k) & (bt.kind == tangents.INNER)))
        bridges = _hull_bridges(p1, p2)
        assert outer == bridges, (k, outer, bridges)
        assert inner == (2 if gap > 0 else 0), (k, inner, gap)
        seen[outer] = seen.get(outer, 0) + 1
    # The random set exercises all three cases.
    assert seen[0] > 0 and seen[2] > 0 and seen[4] > 0, seen


def test_pairwise_bitangents_indexing():
    e = Ellipses.from_arrays([[0, 0], [5, 0], [0, 6]], [[1, 0.5], [2, 1], [1, 1]], [0.1, 0.2, 0.3])
    ii, jj, bt = tangents.pairwise_bitangents(e)
    assert len(bt) == 12  # three disjoint pairs, four lines each
    for k in range(len(bt)):
        i, j = ii[bt.pair[k]], jj[bt.pair[k]]
        assert abs(geometry.signed_distance(bt.p1[k:k + 1], e.take(i))[0, 0]) < 1e-12
        assert abs(geometry.signed_distance(bt.p2[k:k + 1], e.take(j))[0, 0]) < 1e-12


def test_identical_ellipses_have_no_isolated_bitangents():
    e = Ellipses.from_arrays([[1, 2]], [[3, 1]], [0.4])
    assert len(tangents.bitangents(e, e)) == 0


@settings(max_examples=100, deadline=None)
@given(ellipse(), st.floats(-20, 20), st.floats(-20, 20))
def test_tangent_anomalies_match_tangent_points(e, px, py):
    p = np.array([px, py])
    assume(geometry.algebraic(p[None, :], e)[0, 0] > 1e-6)
    ph = tangents.tangent_anomalies(p, e)
    pts = geometry.tangent_points(p, e)[0]
    for side in range(2):
        q = geometry.boundary_point(e, ph[0, side])[0]
        assert np.allclose(q, pts[side], atol=1e-9 * scale(e) + 1e-9 * math.hypot(px, py))
        # The line p -> q is tangent: q is the support point for the normal perpendicular to it.
        d = q - p
        if np.hypot(*d) > 1e-6:
            n = np.array([-d[1], d[0]]) / np.hypot(*d)
            b = boundary(e)
            s = (b - q) @ n
            assert s.max() <= 1e-8 * scale(e) or s.min() >= -1e-8 * scale(e)


@settings(max_examples=100, deadline=None)
@given(axis, thinness, angle, st.floats(-7, 7), st.floats(-7, 7))
def test_arc_length_matches_quadrature(a, ratio, th, phi0, phi1):
    b = a * ratio
    e = Ellipses.from_arrays([[1.0, -2.0]], [[a, b]], [th])
    exact, _ = quad(lambda t: math.hypot(a * math.sin(t), b * math.cos(t)), phi0, phi1,
                    epsabs=1e-13, epsrel=1e-13, limit=200)
    assert tangents.arc_length(e, [phi0], [phi1])[0] == pytest.approx(exact, rel=1e-10, abs=1e-11)


def test_arc_length_of_whole_ellipse_is_the_perimeter():
    from scipy.special import ellipe

    a, b = 3.0, 1.0
    e = Ellipses.from_arrays([[0, 0]], [[a, b]], [0.0])
    assert tangents.arc_length(e, [0.3], [0.3 + 2 * np.pi])[0] == pytest.approx(4 * a * ellipe(1 - (b / a) ** 2))


@settings(max_examples=150, deadline=None)
@given(ellipse(), ellipse())
def test_boundary_crossings_lie_on_both_and_match_sampled_sign_changes(on, other):
    phis = tangents.boundary_crossings(on, other)[0]
    pts = geometry.boundary_point(on, phis[:, None])[:, 0, :] if len(phis) else np.zeros((0, 2))
    for q in pts:
        assert abs(geometry.signed_distance(q[None, :], other)[0, 0]) < 1e-7 * scale(on, other)
    t = np.linspace(0, 2 * np.pi, SAMPLES, endpoint=False)
    g = geometry.algebraic(boundary(on), other)[:, 0]
    assume(np.max(np.abs(g)) > 1e-6)  # not the same ellipse twice
    gn = np.roll(g, -1)
    # Sign changes of g between samples, except rounding noise at a tangential contact.
    changes = np.nonzero((np.sign(g) != np.sign(gn)) & (np.maximum(np.abs(g), np.abs(gn)) > 1e-10))[0]
    # Every sampled sign change has a computed crossing in its sample interval (a crossing pair
    # closer than one sample step may hide from the samples, never the other way round).
    step = t[1] - t[0]
    for c in changes:
        mid = t[c] + step / 2
        assert len(phis) and np.min(np.abs(geometry.wrap_angle(phis - mid))) <= step, (c, phis)
    assert len(phis) <= 4


def test_wall_crossings():
    e = Ellipses.from_arrays([[2, 3]], [[2, 1]], [0.5])
    for axis_, val in [(0, 1.0), (1, 3.4), (0, 3.5)]:
        phis = tangents.wall_crossings(e, axis_, val)[0]
        assert len(phis) == 2
        pts = geometry.boundary_point(e, phis[:, None])[:, 0, :]
        assert np.allclose(pts[:, axis_], val, atol=1e-12)
    assert len(tangents.wall_crossings(e, 1, 10.0)[0]) == 0


@settings(max_examples=100, deadline=None)
@given(ellipse(), angle, st.floats(0.01, 6.2), st.integers(1, 200))
def test_circumscribed_arc_is_tangent_outside_and_longer(e, phi0, dphi, pieces):
    half = dphi / pieces / 2
    assume(half < 1.5)
    phis = phi0 + np.linspace(0, dphi, pieces + 1)
    poly = tangents.circumscribed_arc(e, phis)
    L = scale(e)
    assert np.allclose(poly[0], geometry.boundary_point(e, phi0)[0], atol=1e-12 * L)
    assert np.allclose(poly[-1], geometry.boundary_point(e, phi0 + dphi)[0], atol=1e-12 * L)
    # Never inside, by more than rounding.
    assert geometry.first_collision(poly, e, tol=1e-9 * L) is None
    # Every segment touches the ellipse: its unit-frame distance to the centre is 1.
    u = geometry.to_local(poly, e)[:, 0, :] / e.semi_axes[0]
    d = np.diff(u, axis=0)
    t = np.clip(-np.sum(u[:-1] * d, axis=1) / np.sum(d * d, axis=1), 0, 1)
    closest = np.hypot(*(u[:-1] + t[:, None] * d).T)
    assert np.allclose(closest, 1.0, atol=1e-9)
    arc = tangents.arc_length(e, [phi0], [phi0 + dphi])[0]
    assert geometry.path_length(poly) >= arc * (1 - 1e-12)


def test_normal_angle_inverse_and_monotone():
    e = Ellipses.from_arrays([[0, 0]], [[4, 0.1]], [0.3]).take(np.zeros(400, int))
    phi = np.linspace(-7, 7, 400)
    al = tangents.normal_angle(e, phi)
    assert np.all(np.diff(al) > 0)
    assert np.allclose(tangents.anomaly_of_normal(e, al), phi, atol=1e-12)
    # The normal is perpendicular to the boundary's tangent x'(phi).
    a, b, th = 4.0, 0.1, 0.3
    tx, ty = -a * np.sin(phi), b * np.cos(phi)
    wx, wy = tx * math.cos(th) - ty * math.sin(th), tx * math.sin(th) + ty * math.cos(th)
    assert np.allclose(wx * np.cos(al) + wy * np.sin(al), 0, atol=1e-9)


def test_bitangents_do_not_depend_on_the_grid():
    """The curvature bound makes the root search grid-independent: a 12-point grid finds the same
    lines as a 512-point one on 3,000 random pairs (thin, rotated, crossing, nested)."""
    e1, e2 = _random_pairs(3000, seed=11)
    fine = tangents.bitangents(e1, e2, samples=512)
    coarse = tangents.bitangents(e1, e2, samples=12)
    key = lambda bt: np.lexsort((np.round(bt.alpha, 9), bt.kind, bt.pair))
    f, c = key(fine), key(coarse)
    assert len(f) == len(c)
    assert np.array_equal(fine.pair[f], coarse.pair[c]) and np.array_equal(fine.kind[f], coarse.kind[c])
    assert np.allclose(fine.p1[f], coarse.p1[c], atol=1e-9) and np.allclose(fine.p2[f], coarse.p2[c], atol=1e-9)


# -- the vectorised root search against the formulas it replaced ------------------------------
#
# The reference below is bench.tangents' bitangent search as it was before both kinds were
# evaluated from one set of linear forms (commit 6d533ed): h1 - h2 and h1(alpha) + h2(alpha + pi)
# from support functions at world coordinates, one kind at a time, Newton from the bracket's
# middle. The new code must find the same lines of the same pairs, in the same order.

def _ref_h(p, alpha, deriv=False):
    cx, cy, a, b, th = (v[:, None] for v in p) if alpha.ndim == 2 else p
    psi = alpha - th
    cp, sp = np.cos(psi), np.sin(psi)
    r = np.hypot(a * cp, b * sp)
    h = cx * np.cos(alpha) + cy * np.sin(alpha) + r
    if not deriv:
        return h
    return h, -cx * np.sin(alpha) + cy * np.cos(alpha) + (b * b - a * a) * sp * cp / r


def _ref_f(kind, p1, p2, alpha, deriv=False):
    shift, sign = (0.0, -1.0) if kind == tangents.OUTER else (np.pi, 1.0)
    if not deriv:
        return _ref_h(p1, alpha) + sign * _ref_h(p2, alpha + shift)
    (h1, d1), (h2, d2) = _ref_h(p1, alpha, True), _ref_h(p2, alpha + shift, True)
    return h1 + sign * h2, d1 + sign * d2


def _ref_refine(kind, p1, p2, lo, hi):
    flo = _ref_f(kind, p1, p2, lo)
    x = 0.5 * (lo + hi)
    for _ in range(60):
        fx, dfx = _ref_f(kind, p1, p2, x, deriv=True)
        left = (fx >= 0) != (flo >= 0)
        hi, lo, flo = np.where(left, x, hi), np.where(left, lo, x), np.where(left, flo, fx)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = x - fx / dfx
        ok = np.isfinite(newton) & (newton >= lo) & (newton <= hi)
        x_new = np.where(fx == 0, x, np.where(ok, newton, 0.5 * (lo + hi)))
        done = np.abs(x_new - x) <= 1e-11 * np.maximum(1.0, np.abs(x))
        x = x_new
        if np.all(done):
            break
    return x


def _ref_dips(kind, p1, p2, lo, hi, s):
    g = (np.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = s * _ref_f(kind, p1, p2, x1), s * _ref_f(kind, p1, p2, x2)
    for _ in range(36):
        left = f1 < f2
        hi, lo = np.where(left, x2, hi), np.where(left, lo, x1)
        xn = np.where(left, hi - g * (hi - lo), lo + g * (hi - lo))
        fn = s * _ref_f(kind, p1, p2, xn)
        x1, x2, f1, f2 = (np.where(left, xn, x2), np.where(left, x1, xn),
                          np.where(left, fn, f2), np.where(left, f1, fn))
        if np.all(np.minimum(f1, f2) < 0):
            break
    return np.where(f1 < f2, x1, x2), np.minimum(f1, f2) < 0


def _ref_roots(kind, e1, e2, samples, dips):
    """(rows, alpha, number of grid sign changes per pair) of one kind."""
    k = len(e1)
    p1 = (e1.centers[:, 0], e1.centers[:, 1], e1.semi_axes[:, 0], e1.semi_axes[:, 1], e1.angles)
    p2 = (e2.centers[:, 0], e2.centers[:, 1], e2.semi_axes[:, 0], e2.semi_axes[:, 1], e2.angles)
    grid = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    step = grid[1] - grid[0]
    f = _ref_f(kind, p1, p2, np.broadcast_to(grid, (k, samples)))
    amax1, amin1 = e1.semi_axes.max(axis=1), e1.semi_axes.min(axis=1)
    amax2, amin2 = e2.semi_axes.max(axis=1), e2.semi_axes.min(axis=1)
    live = np.ones(k, bool)
    if dips:
        live = ~(np.max(np.abs(f), axis=1) <= 1e-12 * np.maximum(amax1, amax2))
    pos = f >= 0
    nxt = np.roll(pos, -1, axis=1)
    changes = np.count_nonzero(pos != nxt, axis=1)
    rows, cols = np.nonzero((pos != nxt) & live[:, None])
    lo, hi = grid[cols], grid[cols] + step
    if dips:
        af = np.abs(f)
        M = (amax1**2 / amin1 + amax2**2 / amin2 + amax1 + amax2
             + np.hypot(*(e1.centers - e2.centers).T))
        near0 = np.minimum(af, np.roll(af, -1, axis=1)) <= (M * step * step / 8.0)[:, None]
        drow, dcol = np.nonzero(near0 & (pos == nxt) & live[:, None])
        if len(drow):
            s = np.where(pos[drow, dcol], 1.0, -1.0)
            xm, dip = _ref_dips(kind, tuple(v[drow] for v in p1), tuple(v[drow] for v in p2),
                                grid[dcol], grid[dcol] + step, s)
            r, c, x = drow[dip], dcol[dip], xm[dip]
            rows = np.concatenate([rows, r, r])
            lo, hi = np.concatenate([lo, grid[c], x]), np.concatenate([hi, x, grid[c] + step])
    if not len(rows):
        return rows, np.zeros(0), changes
    alpha = _ref_refine(kind, tuple(v[rows] for v in p1), tuple(v[rows] for v in p2), lo, hi)
    return rows, np.mod(alpha, 2.0 * np.pi), changes


def _ref_support(e, alpha):
    """Reference support anomaly and point of ellipse k for the normal angle alpha[k]."""
    a, b, th = e.semi_axes[:, 0], e.semi_axes[:, 1], e.angles
    phi = np.arctan2(b * np.sin(alpha - th), a * np.cos(alpha - th))
    lx, ly = a * np.cos(phi), b * np.sin(phi)
    c, s = np.cos(th), np.sin(th)
    return phi, e.centers + np.stack([lx * c - ly * s, lx * s + ly * c], axis=1)


def _reference(e1, e2, samples, dips=True):
    """(pair, kind, alpha) of the reference search, and for dips=False the complete flags."""
    parts = [_ref_roots(kind, e1, e2, samples, dips) for kind in (tangents.OUTER, tangents.INNER)]
    pair = np.concatenate([p[0] for p in parts]).astype(int)
    kind = np.concatenate([np.full(len(p[0]), k) for k, p in enumerate(parts)]).astype(int)
    alpha = np.concatenate([p[1] for p in parts])
    return pair, kind, alpha, (parts[0][2] == 2) & (parts[1][2] == 2)


def _pair_family(name: str, n: int, rng) -> tuple[Ellipses, Ellipses]:
    """Random pairs of one kind of configuration, the adversarial ones included."""
    a = rng.uniform(0.2, 4, (n, 2))
    a[:, 1] = a[:, 0] * rng.uniform(0.02, 1.0, n)
    b = rng.uniform(0.2, 4, (n, 2))
    b[:, 1] = b[:, 0] * rng.uniform(0.02, 1.0, n)
    c, d = rng.uniform(-4, 4, (n, 2)), rng.uniform(-4, 4, (n, 2))
    t1, t2 = rng.uniform(0, np.pi, n), rng.uniform(0, np.pi, n)
    u = np.stack([np.cos(2 * t1), np.sin(2 * t1)], axis=1)
    gap = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-12, -3, n)
    if name == "disjoint":
        d = c + (a[:, :1] + b[:, :1] + rng.uniform(0.01, 5, (n, 1))) * u
    elif name == "touching_circles":  # gaps and overlaps of 1e-12 .. 1e-3
        a[:, 1], b[:, 1] = a[:, 0], b[:, 0]
        d = c + (a[:, :1] + b[:, :1] + gap[:, None]) * u
    elif name == "touching":  # e2 moved along u until its support line nearly meets e1's
        e1 = Ellipses.from_arrays(c, a, t1)
        e2 = Ellipses.from_arrays(np.zeros((n, 2)), b, t2)
        h = tangents.support_function(e1, 2 * t1) + tangents.support_function(e2, 2 * t1 + np.pi)
        d = u * (h + gap)[:, None]
    elif name == "crossing":
        d = c + rng.uniform(-0.5, 0.5, (n, 2)) * a[:, :1]
    elif name == "nested":
        b = a * rng.uniform(0.05, 0.5, (n, 1))
        d = c + rng.uniform(-0.2, 0.2, (n, 2)) * b[:, 1:]
    elif name == "nearly_identical":
        eps = 10.0 ** rng.uniform(-10, -3, n)
        b = a * (1 + eps[:, None] * rng.normal(size=(n, 2)))
        d, t2 = c + eps[:, None] * rng.normal(size=(n, 2)), t1 + eps * rng.normal(size=n)
    elif name == "identical":
        b, d, t2 = a.copy(), c.copy(), t1.copy()
    elif name == "rotated_copies":  # same shape and centre: four crossings
        b, d = a.copy(), c.copy()
    elif name == "elongated":  # b / a down to 1e-4
        a[:, 1] = a[:, 0] * 10.0 ** rng.uniform(-4, -2, n)
        b[:, 1] = b[:, 0] * 10.0 ** rng.uniform(-4, -2, n)
    elif name in ("tiny", "huge"):
        s = 1e-7 if name == "tiny" else 1e7
        a, b, c, d = a * s, b * s, c * s, d * s
    elif name == "far_from_origin":
        off = rng.uniform(-1e4, 1e4, (n, 2))
        c, d = c + off, d + off
    else:
        assert name == "random"
    return Ellipses.from_arrays(c, a, t1), Ellipses.from_arrays(d, b, t2)


FAMILIES = ["random", "disjoint", "touching_circles", "touching", "crossing", "nested",
            "nearly_identical", "identical", "rotated_copies", "elongated", "tiny", "huge",
            "far_from_origin"]


def _pair_scale(e1, e2, pair):
    """Per line: the size of its pair's setting (centre magnitudes plus semi-axes)."""
    s1 = np.max(np.abs(e1.centers), axis=1) + np.max(e1.semi_axes, axis=1)
    s2 = np.max(np.abs(e2.centers), axis=1) + np.max(e2.semi_axes, axis=1)
    return np.maximum(s1, s2)[pair]


def _assert_same_lines(bt, ref_pair, ref_kind, ref_alpha, e1, e2):
    """Same lines as the reference, and each line's anomalies and points those of its normal."""
    assert np.array_equal(bt.pair, ref_pair) and np.array_equal(bt.kind, ref_kind)
    if not len(bt):
        return
    L = _pair_scale(e1, e2, bt.pair)
    # At a root f' = +-|p1 - p2| (both tangent points lie on the line, f' = (p1 - p2) . t), so an
    # evaluation error of a few eps L moves the root by eps L / |p1 - p2|: the reference's own
    # error.
    sep = np.hypot(*(bt.p1 - bt.p2).T)
    dalpha = np.abs(geometry.wrap_angle(bt.alpha - ref_alpha))
    tol = 64 * np.finfo(float).eps * L / np.maximum(sep, 1e-300) + 1e-15
    assert np.all(dalpha <= tol), dalpha.max()
    assert np.all((bt.alpha >= 0) & (bt.alpha < 2 * np.pi))
    a1, a2 = e1.take(bt.pair), e2.take(bt.pair)
    phi1, q1 = _ref_support(a1, bt.alpha)
    phi2, q2 = _ref_support(a2, np.where(bt.kind == tangents.OUTER, bt.alpha, bt.alpha + np.pi))
    assert np.all(np.abs(bt.p1 - q1).max(axis=1) <= 1e-12 * L)
    assert np.all(np.abs(bt.p2 - q2).max(axis=1) <= 1e-12 * L)
    # phi is atan2 of (b sin psi, a cos psi): its rounding grows with a / b.
    thin1 = a1.semi_axes.max(axis=1) / a1.semi_axes.min(axis=1)
    thin2 = a2.semi_axes.max(axis=1) / a2.semi_axes.min(axis=1)
    assert np.all(np.abs(geometry.wrap_angle(bt.phi1 - phi1)) <= 1e-13 * thin1)
    assert np.all(np.abs(geometry.wrap_angle(bt.phi2 - phi2)) <= 1e-13 * thin2)


@pytest.mark.parametrize("samples", [32, 64])
@pytest.mark.parametrize("family", FAMILIES)
def test_bitangents_find_the_reference_lines(family, samples):
    e1, e2 = _pair_family(family, 1500, np.random.default_rng(FAMILIES.index(family)))
    pair, kind, alpha, _ = _reference(e1, e2, samples)
    _assert_same_lines(tangents.bitangents(e1, e2, samples), pair, kind, alpha, e1, e2)


@pytest.mark.parametrize("samples", [32, 64])
@pytest.mark.parametrize("family", FAMILIES)
def test_sign_change_bitangents_find_the_reference_lines_and_complete_pairs(family, samples):
    e1, e2 = _pair_family(family, 1500, np.random.default_rng(100 + FAMILIES.index(family)))
    pair, kind, alpha, complete = _reference(e1, e2, samples, dips=False)
    bt, got = tangents.sign_change_bitangents(e1, e2, samples)
    assert np.array_equal(got, complete)
    _assert_same_lines(bt, pair, kind, alpha, e1, e2)


def test_sign_change_bitangents_of_one_cover_against_its_neighbours():
    """The optimal planner's use: one ellipse repeated against many (paired arrays)."""
    rng = np.random.default_rng(5)
    e1, e2 = _pair_family("random", 400, rng)
    one = e1.take(np.zeros(400, dtype=int))
    pair, kind, alpha, complete = _reference(one, e2, 32, dips=False)
    bt, got = tangents.sign_change_bitangents(one, e2)
    assert np.array_equal(got, complete) and got.any() and not got.all()
    _assert_same_lines(bt, pair, kind, alpha, one, e2)


def test_complete_pairs_have_exactly_the_lines_bitangents_finds():
    e1, e2 = _pair_family("random", 2000, np.random.default_rng(8))
    bt, complete = tangents.sign_change_bitangents(e1, e2)
    full = tangents.bitangents(e1, e2)
    assert complete.sum() > 500
    a, b = complete[bt.pair], complete[full.pair]
    for field in ("pair", "kind", "alpha", "phi1", "phi2", "p1", "p2"):
        assert np.array_equal(getattr(bt, field)[a], getattr(full, field)[b]), field


def test_every_returned_line_is_a_common_tangent_of_thin_ellipses_on_coarse_grids():
    """Newton could cycle between two points of a thin ellipse's steep, strongly curved support
    function inside a bracket that never shrank, and return the last iterate, a non-root, after
    60 steps; rtsafe's rule (bisect unless the step halves) converges. Lines may be missed on so
    coarse a grid, never invented."""
    rng = np.random.default_rng(0)
    e1, e2 = _pair_family("elongated", 6000, rng)
    for samples in (8, 12, 16):
        for bt in (tangents.bitangents(e1, e2, samples),
                   tangents.sign_change_bitangents(e1, e2, samples)[0]):
            a1, a2 = e1.take(bt.pair), e2.take(bt.pair)
            h1 = tangents.support_function(a1, bt.alpha)
            h2 = np.where(bt.kind == tangents.OUTER, tangents.support_function(a2, bt.alpha),
                          -tangents.support_function(a2, bt.alpha + np.pi))
            assert np.all(np.abs(h1 - h2) <= 1e-9 * _pair_scale(e1, e2, bt.pair)), samples


def test_bitangents_are_exact_far_from_the_origin():
    """f's rounding is that of the pair's own size and distance: the centres' difference is taken
    first. Moved by 3 * 2^20 (exactly: the centres are multiples of 2^-16), a pair keeps its
    angles to a few eps (size / |p1 - p2|); support functions at world coordinates lost
    ~eps * 3e6."""
    rng = np.random.default_rng(21)
    e1, e2 = _pair_family("random", 2000, rng)
    c1, c2 = (np.round(e.centers * 2**16) / 2**16 for e in (e1, e2))
    near1 = Ellipses.from_arrays(c1, e1.semi_axes, e1.angles)
    near2 = Ellipses.from_arrays(c2, e2.semi_axes, e2.angles)
    shift = np.array([3.0, -3.0]) * 2**20
    far1 = Ellipses.from_arrays(c1 + shift, e1.semi_axes, e1.angles)
    far2 = Ellipses.from_arrays(c2 + shift, e2.semi_axes, e2.angles)
    assert np.array_equal(far1.centers - far2.centers, near1.centers - near2.centers)
    for fn in (tangents.bitangents, lambda a, b: tangents.sign_change_bitangents(a, b)[0]):
        bn, bf = fn(near1, near2), fn(far1, far2)
        assert np.array_equal(bn.pair, bf.pair) and np.array_equal(bn.kind, bf.kind)
        L = _pair_scale(near1, near2, bn.pair)
        sep = np.hypot(*(bn.p1 - bn.p2).T)
        tol = 64 * np.finfo(float).eps * L / sep
        assert np.all(np.abs(geometry.wrap_angle(bn.alpha - bf.alpha)) <= tol)
        assert np.allclose(bf.p1 - shift, bn.p1, rtol=0, atol=1e-9 * np.max(L))


def test_empty_pairs():
    e = Ellipses.empty()
    for bt in (tangents.bitangents(e, e), tangents.sign_change_bitangents(e, e)[0]):
        assert len(bt) == 0 and bt.p1.shape == (0, 2) and bt.p2.shape == (0, 2)
    assert tangents.sign_change_bitangents(e, e)[1].shape == (0,)


def test_support_parts_are_the_support_function_and_its_derivative():
    """support_parts: c.n + r is support_function; -c.n + r is its value at alpha + pi; the two
    derivatives are those of the parts (central differences)."""
    rng = np.random.default_rng(11)
    k = 500
    e = Ellipses.from_arrays(rng.uniform(-50, 50, (k, 2)), rng.uniform(0.01, 5.0, (k, 2)), rng.uniform(0, np.pi, k))
    alpha = rng.uniform(0, 2 * np.pi, k)
    cn, r, dcn, dr = tangents.support_parts(tangents._params(e), alpha)
    np.testing.assert_allclose(cn + r, tangents.support_function(e, alpha), rtol=0, atol=1e-12)
    np.testing.assert_allclose(-cn + r, tangents.support_function(e, alpha + np.pi), rtol=0, atol=1e-12)
    step = 1e-6
    up = tangents.support_parts(tangents._params(e), alpha + step)
    down = tangents.support_parts(tangents._params(e), alpha - step)
    np.testing.assert_allclose(dcn, (up[0] - down[0]) / (2 * step), rtol=0, atol=1e-6)
    np.testing.assert_allclose(dr, (up[1] - down[1]) / (2 * step), rtol=0, atol=1e-6)
