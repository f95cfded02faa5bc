"""Exact, vectorised geometry of ellipse covers: inclusion, clearance, segments, rays, tangents.

Everything here is pure: numpy arrays in, numpy arrays out, no I/O and no plotting.
An :class:`Ellipses` value holds *n* ellipses as arrays, and every function works on
many points (or segments, or rays) against all of them at once.

The robot's centre may lie *on* a cover's boundary but never strictly inside it, so
"inside" here always means strictly inside, with a tolerance ``tol`` expressed as a
distance in world units (a point counts as inside when it is more than ``tol``
inside the boundary, measured in the ellipse's own scale; see :func:`inside`).

Tolerances scale with the world. A caller that judges a world passes a tolerance derived
from :func:`length_scale` (the bounds diagonal); the default ``tol=None`` is relative to each
ellipse's own size (``DEFAULT_RTOL`` of its smaller semi-axis). Whatever ``tol`` is, a point
or segment deeper than ``MAX_PENETRATION`` of an ellipse's smaller semi-axis is inside it, so
an ellipse thinner than the tolerance never becomes invisible. The tests map each ellipse to
its unit circle by a rotation and a scaling (never through the expanded quadratic form,
which loses everything to cancellation on thin ellipses), so their rounding error is about
``eps * |coordinates| / b``; the loader bounds that ratio (``bench.world``).

>>> import numpy as np
>>> unit = Ellipses.from_arrays([[0.0, 0.0]], [[2.0, 1.0]], [0.0])
>>> bool(inside(np.array([[1.0, 0.0]]), unit)[0, 0])
True
>>> float(round(signed_distance(np.array([[4.0, 0.0]]), unit)[0, 0], 12))
2.0
>>> float(round(signed_distance(np.array([[0.0, 0.0]]), unit)[0, 0], 12))
-1.0
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from itertools import pairwise

import numpy as np

__all__ = [
    "Collision",
    "Ellipses",
    "algebraic",
    "any_inside",
    "boundary_point",
    "closest_boundary_points",
    "first_collision",
    "in_bounds",
    "inside",
    "inside_pairs",
    "length_scale",
    "min_enclosing_ellipse",
    "nearest_cover_distance",
    "nearest_cover_distances",
    "path_collides",
    "path_length",
    "polyline_in_bounds",
    "ray_cast",
    "resample",
    "segment_entry",
    "signed_distance",
    "support_point",
    "tangent_points",
    "to_local",
    "wrap_angle",
]

# Default inclusion tolerance, relative to each ellipse's smaller semi-axis.
DEFAULT_RTOL = 1e-8
# However large a tolerance, penetration deeper than this fraction of an ellipse's smaller
# semi-axis is inside (the unit-circle radius threshold never drops below 1 - MAX_PENETRATION).
MAX_PENETRATION = 0.5
# Default slack of the box test, relative to the bounds diagonal.
IN_BOUNDS_RTOL = 1e-12


def length_scale(bounds) -> float:
    """The length every tolerance of a world is relative to: the bounds diagonal.

    >>> length_scale((0.0, 0.0, 3.0, 4.0))
    5.0
    """
    x0, y0, x1, y1 = (float(v) for v in bounds)
    return float(np.hypot(x1 - x0, y1 - y0))


@dataclass(frozen=True, eq=False)
class Ellipses:
    """*n* ellipses: centres (n, 2), semi-axes (n, 2) along the local x and y, angles (n,).

    ``angle`` rotates the ellipse's local x axis counter-clockwise from the world's x axis.
    """

    centers: np.ndarray
    semi_axes: np.ndarray
    angles: np.ndarray

    @staticmethod
    def from_arrays(centers, semi_axes, angles) -> Ellipses:
        c = np.asarray(centers, dtype=float).reshape(-1, 2)
        a = np.asarray(semi_axes, dtype=float).reshape(-1, 2)
        t = np.asarray(angles, dtype=float).reshape(-1)
        if not (len(c) == len(a) == len(t)):
            raise ValueError("centers, semi_axes and angles must have the same length")
        for arr in (c, a, t):
            arr.setflags(write=False)
        return Ellipses(c, a, t)

    @staticmethod
    def empty() -> Ellipses:
        return Ellipses.from_arrays(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))

    def __len__(self) -> int:
        return len(self.centers)

    def take(self, index) -> Ellipses:
        """The ellipses at ``index`` (an int, a slice, or an index array), as a new value."""
        idx = np.atleast_1d(np.arange(len(self))[index])
        return Ellipses.from_arrays(self.centers[idx], self.semi_axes[idx], self.angles[idx])

    @property
    def cos(self) -> np.ndarray:
        return np.cos(self.angles)

    @property
    def sin(self) -> np.ndarray:
        return np.sin(self.angles)

    def bounding_boxes(self) -> np.ndarray:
        """Axis-aligned boxes (n, 4) as [xmin, ymin, xmax, ymax], exact for rotated ellipses."""
        a, b = self.semi_axes[:, 0], self.semi_axes[:, 1]
        c, s = self.cos, self.sin
        hx = np.hypot(a * c, b * s)
        hy = np.hypot(a * s, b * c)
        cx, cy = self.centers[:, 0], self.centers[:, 1]
        return np.stack([cx - hx, cy - hy, cx + hx, cy + hy], axis=1)

    def areas(self) -> np.ndarray:
        return np.pi * self.semi_axes[:, 0] * self.semi_axes[:, 1]

    @cached_property
    def _parts(self) -> _Parts:
        """The per-ellipse arrays the exact tests read on every call, computed on first use.
        An Ellipses does not change (from_arrays makes its arrays read-only), and a world's
        covers are judged run after run: the same values as computing them each call."""
        return _Parts(self)


class _Parts:
    """Per-ellipse arrays of one :class:`Ellipses` (see ``Ellipses._parts``), read-only."""

    def __init__(self, e: Ellipses):
        self.cx, self.cy = e.centers[:, 0], e.centers[:, 1]
        self.a, self.b = e.semi_axes[:, 0], e.semi_axes[:, 1]
        self.cos, self.sin = e.cos, e.sin
        self.amax = e.semi_axes.max(axis=1)
        self.amin = e.semi_axes.min(axis=1)
        self.boxes = e.bounding_boxes()
        # first_collision's pad of the boxes: far beyond rounding, so the exact test decides
        half = 0.5 * (self.boxes[:, 2:] - self.boxes[:, :2])
        pad = 1e-9 * half.max(axis=1) + 1e-12 * np.abs(self.boxes).max(axis=1)
        self.padded_boxes = (self.boxes[:, 0] - pad, self.boxes[:, 1] - pad, self.boxes[:, 2] + pad,
                             self.boxes[:, 3] + pad)
        for v in (self.cx, self.cy, self.a, self.b, self.cos, self.sin, self.amax, self.amin, self.boxes,
                  *self.padded_boxes):
            v.setflags(write=False)
        self._ellipses = e
        self._tree = None
        self._box_tree = None

    def box_tree(self):
        """shapely's STRtree of the bounding boxes, built on first use."""
        if self._box_tree is None:
            import shapely

            b = self.boxes
            self._box_tree = shapely.STRtree(shapely.box(b[:, 0], b[:, 1], b[:, 2], b[:, 3]))
        return self._box_tree

    def centre_tree(self):
        """The k-d tree of the centres, the ellipses much larger than the typical one (paired
        with every point instead: they would inflate every search radius) and the largest
        semi-axis of the others; built on first use."""
        if self._tree is None:
            from scipy.spatial import cKDTree

            big = self.amax > 4.0 * np.median(self.amax)
            small_amax = float(self.amax[~big].max()) if (~big).any() else 0.0
            self._tree = (cKDTree(self._ellipses.centers), np.flatnonzero(big), small_amax)
        return self._tree


def _points(points) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    return p.reshape(-1, 2) if p.ndim == 1 else p[..., :2]


def to_local(points, ellipses: Ellipses) -> np.ndarray:
    """Points (m, 2) in every ellipse's frame (centre at 0, axes along x and y): (m, n, 2)."""
    p = _points(points)
    d = p[:, None, :] - ellipses.centers[None, :, :]
    c, s = ellipses.cos[None, :], ellipses.sin[None, :]
    x = d[..., 0] * c + d[..., 1] * s
    y = -d[..., 0] * s + d[..., 1] * c
    return np.stack([x, y], axis=-1)


def _local_pairs(points: np.ndarray, ellipses: Ellipses) -> np.ndarray:
    """Point k in the frame of ellipse k, for k paired points and ellipses: (k, 2)."""
    d = points - ellipses.centers
    c, s = ellipses.cos, ellipses.sin
    return np.stack([d[:, 0] * c + d[:, 1] * s, -d[:, 0] * s + d[:, 1] * c], axis=1)


def _to_unit(points, ellipses: Ellipses) -> np.ndarray:
    """Points in every ellipse's unit-circle frame (the ellipse mapped to the unit circle)."""
    return to_local(points, ellipses) / ellipses.semi_axes[None, :, :]


def algebraic(points, ellipses: Ellipses) -> np.ndarray:
    """The algebraic value (x/a)^2 + (y/b)^2 - 1 per point and ellipse: (m, n).

    Negative inside, zero on the boundary. Not a distance: use :func:`signed_distance`.
    """
    u = _to_unit(points, ellipses)
    return np.einsum("mnk,mnk->mn", u, u) - 1.0


def _unit_frame_coeffs(ellipses: Ellipses):
    """Rows of the map from (x - cx, y - cy) to the unit-circle frame, one per ellipse:
    u = dx cos/a + dy sin/a, v = -dx sin/b + dy cos/b. Rotating before scaling keeps the
    rounding error at about eps |d| / b, where the expanded quadratic form
    (dx^2 qxx + 2 dx dy qxy + dy^2 qyy) cancels terms of size (|d| / b)^2."""
    c, s = ellipses.cos, ellipses.sin
    a, b = ellipses.semi_axes[:, 0], ellipses.semi_axes[:, 1]
    return c / a, s / a, s / b, c / b


def _shrink(ellipses: Ellipses, tol: float | None) -> np.ndarray:
    """The unit-circle radius below which a point is inside by more than tol (world units), or
    by more than DEFAULT_RTOL of the smaller semi-axis when tol is None; never below
    1 - MAX_PENETRATION."""
    if tol is None:
        return np.full(len(ellipses), 1.0 - DEFAULT_RTOL)
    rel = float(tol) / np.min(ellipses.semi_axes, axis=1)
    return 1.0 - np.minimum(rel, MAX_PENETRATION)


def _inside_threshold(ellipses: Ellipses, tol: float | None) -> np.ndarray:
    """The squared unit-circle radius below which a point is strictly inside by more than tol."""
    return _shrink(ellipses, tol) ** 2


def inside(points, ellipses: Ellipses, tol: float | None = None) -> np.ndarray:
    """Whether each point is strictly inside each ellipse, by more than about ``tol``: (m, n).

    The test is on the unit-circle radius: a point is inside when its radius there is below
    ``1 - tol / b`` (b the smaller semi-axis), which is never looser than ``tol`` in world units
    (and never above 1 - MAX_PENETRATION; ``tol=None``: 1 - DEFAULT_RTOL).
    """
    p = _points(points)
    ua, ub, va, vb = _unit_frame_coeffs(ellipses)
    dx = p[:, 0, None] - ellipses.centers[None, :, 0]
    dy = p[:, 1, None] - ellipses.centers[None, :, 1]
    u = dx * ua + dy * ub
    v = dy * vb - dx * va
    return u * u + v * v < _inside_threshold(ellipses, tol)[None, :]


def inside_pairs(points, ellipses: Ellipses, point_index, ellipse_index,
                 tol: float | None = None) -> np.ndarray:
    """``inside`` for chosen pairs only: whether points[point_index[k]] is strictly inside
    ellipses[ellipse_index[k]], with the same arithmetic as :func:`inside`: (k,).

    For callers that already know which (point, ellipse) pairs can meet, e.g. from a spatial
    index, so that no (m, n) table is built.
    """
    p = _points(points)
    pi = np.asarray(point_index, dtype=np.intp)
    oj = np.asarray(ellipse_index, dtype=np.intp)
    ua, ub, va, vb = _unit_frame_coeffs(ellipses)
    thr = _inside_threshold(ellipses, tol)
    dx = p[pi, 0] - ellipses.centers[oj, 0]
    dy = p[pi, 1] - ellipses.centers[oj, 1]
    u = dx * ua[oj] + dy * ub[oj]
    v = dy * vb[oj] - dx * va[oj]
    return u * u + v * v < thr[oj]


def any_inside(points, ellipses: Ellipses, tol: float | None = None, chunk: int = 200_000) -> np.ndarray:
    """Whether each point (m,) is strictly inside any ellipse; memory bounded by ``chunk``.

    Many points against many ellipses are bucketed along x first (an O(m) radix sort of
    bin keys), so each ellipse is tested only against the points under its bounding box.
    """
    p = _points(points)
    m, n = len(p), len(ellipses)
    out = np.zeros(m, dtype=bool)
    if n == 0 or m == 0:
        return out
    if m * n <= 4 * chunk or n == 1 or m < 4096:
        step = max(1, chunk // n)
        for i in range(0, m, step):
            out[i : i + step] = inside(p[i : i + step], ellipses, tol).any(axis=1)
        return out
    ua, ub, va, vb = _unit_frame_coeffs(ellipses)
    thr = _inside_threshold(ellipses, tol)
    boxes = ellipses.bounding_boxes()
    x, y = np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1])
    finite = np.isfinite(x) & np.isfinite(y)
    x0, x1 = (float(x[finite].min()), float(x[finite].max())) if finite.any() else (0.0, 1.0)
    nbins = 32_000  # fits int16, so the stable sort is a radix sort
    scale = nbins / max(x1 - x0, 1e-300)
    keys = np.clip((np.where(finite, x, x0) - x0) * scale, 0, nbins - 1).astype(np.int16)
    order = np.argsort(keys, kind="stable")
    # Bin b's points are order[starts[b]:starts[b + 1]]; x and y are gathered once in that order
    # so that each ellipse reads contiguous slices.
    starts = np.zeros(nbins + 1, dtype=np.int64)
    np.cumsum(np.bincount(keys, minlength=nbins), out=starts[1:])
    xs, ys = x[order], y[order]
    klo = np.clip(np.floor((boxes[:, 0] - x0) * scale), 0, nbins).astype(np.int64)
    khi = np.clip(np.floor((boxes[:, 2] - x0) * scale) + 1, 0, nbins).astype(np.int64)
    lo, hi = starts[klo], starts[khi]
    hit = np.zeros(m, dtype=bool)
    for j in range(n):
        if hi[j] <= lo[j]:
            continue
        py = ys[lo[j] : hi[j]]
        sel = np.flatnonzero((py >= boxes[j, 1]) & (py <= boxes[j, 3]))
        dx = xs[lo[j] : hi[j]][sel] - ellipses.centers[j, 0]
        dy = py[sel] - ellipses.centers[j, 1]
        u = dx * ua[j] + dy * ub[j]
        v = dy * vb[j] - dx * va[j]
        hit[lo[j] + sel[u * u + v * v < thr[j]]] = True
    out[order] = hit
    return out


def _closest_local(x: np.ndarray, y: np.ndarray, a: np.ndarray, b: np.ndarray):
    """Closest boundary point, in the local frame, to local points (x, y) of ellipses (a, b).

    Exact up to floating point (Eberly, "Distance from a point to an ellipse"): in the first
    quadrant with the major axis along x, the closest point is (A^2 X / (s + D), B^2 Y / s)
    with D = A^2 - B^2 and s > 0 the root of
    F(s) = (A X / (s + D))^2 + (B Y / s)^2 - 1, convex and decreasing on s > 0, bracketed by
    [max(B Y, A X - D), hypot(A X, B Y)] (and so by A X + B Y above). Working in s (Eberly's t
    plus B^2) rather than t keeps full precision near the pole (points near the axis of a thin
    ellipse).

    The same root solves s = R(s) with R(s) = hypot(A X s / (s + D), B Y), and Newton's method
    on G(s) = s - R(s), started at the lower end, converges much faster than on F: it is exact
    for a circle (R constant), nearly so far away, and near the pole G is nearly linear where F
    grows like 1 / s^2 (5 rounds instead of 10 on the reference workload). G has no fixed
    convexity, so the iteration is safeguarded (rtsafe): the sign of G at each iterate shrinks
    the bracket, and a geometric bisection replaces a Newton step that leaves the bracket or
    fails to halve the step of two rounds before (near the evolute's cusp on the major axis,
    A X ~ D, Newton alone only doubles or halves s a round). Arrays broadcast together.
    """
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
        hi = np.maximum(AX + BY, lo)  # (looser than hypot(A X, B Y), and ~15x cheaper)
        s = lo.copy()
        # Only the points still iterating are carried (each point's arithmetic is its own).
        act = (~special & (hi > lo)).nonzero()[0]  # (np.flatnonzero without its wrapper)
        if len(act) < len(s):
            lo, hi, s_, ax, by, dd = lo[act], hi[act], s[act], AX[act], BY[act], D[act]
        else:  # every point iterates (lo and s_ are replaced before anything writes them)
            s_, ax, by, dd = s, AX, BY, D
        # A X + B Y rounds: a few ulp more keeps hi an upper bound, so that a Newton step landing
        # on a root at hi (a circle's where A X or B Y is negligible) stays inside the bracket
        hi = hi * (1.0 + 4e-16)
        # Temporaries are updated in place and constants are 0-d arrays (a Python float is
        # converted on every call): the cost is numpy's per-call overhead, not the arithmetic.
        one, half, tau, resid, close, tiny = (np.array(v) for v in (1.0, 0.5, 1e-9, 5e-16,
                                                                     1.0 - 4e-16, 1e-300))
        k = len(act)
        earlier = last = np.full(k, np.inf)  # half the relative steps of two and one rounds ago
        for _ in range(200):
            if not k:
                break
            # R(s) / s = hypot(g1, g2) with g1 = A X / (s + D), g2 = B Y / s, both <= 1 on the
            # bracket: no overflow or underflow at any scale, and a sqrt is cheaper than hypot
            sd = s_ + dd
            g1 = np.divide(ax, sd)
            g2 = np.divide(by, s_)
            g2 *= g2
            g1 *= g1
            rho = np.add(g1, g2, out=g2)
            np.sqrt(rho, out=rho)  # R(s) / s
            below = rho > one  # R(s) > s: G(s) = s - R(s) < 0, s is below the root
            lo = np.where(below, s_, lo)
            hi = np.where(below, hi, s_)
            g1 *= dd
            g1 /= sd
            g1 /= rho  # R'(s) = g1^2 D / ((s + D) R(s) / s)
            dg = np.subtract(one, g1, out=g1)  # G'(s) = 1 - R'(s), in [0, 1] on the bracket
            # G' rounds to 0 where s + D rounds to D at the vertex of a needle (B^2 below D's
            # ulp): where G is 0 there too, s is a root in floating point and h below is 0
            np.maximum(dg, tiny, out=dg)
            # Newton's step relative to s: G(s) / (s G'(s)) = (1 - R(s) / s) / G'(s)
            g = np.subtract(one, rho, out=rho)  # G(s) / s
            h = np.divide(g, dg, out=dg)
            newton = np.subtract(one, h, out=sd)
            newton *= s_
            np.abs(h, out=h)
            # |h| <= 1e-9: the step just taken leaves a relative error of order h^2, below
            # rounding, so the point is done without a round to confirm it
            converged = h <= tau
            take = newton >= lo
            take &= newton <= hi
            take &= h <= earlier
            take |= converged
            if np.count_nonzero(take) == k:
                s_new = newton
            else:  # a geometric bisection where Newton leaves the bracket or is slow
                mid = np.sqrt(lo)  # (sqrt(lo hi) would underflow or overflow at extreme scales)
                mid *= np.sqrt(hi)
                # ... unless |G / s| <= 5e-16 (the residual F <= 1e-15): then s solves the
                # equation to rounding and the root is ill-conditioned (G' tiny, near the
                # evolute's cusp), where Newton's steps from rounding noise only bounce: s stays
                noise = np.abs(g, out=g) <= resid
                noise &= ~take
                np.copyto(mid, s_, where=noise)
                converged |= noise
                s_new = np.where(take, newton, mid)
            earlier, last = last, np.multiply(h, half, out=h)
            # or the bracket has closed: hi - lo <= 4e-16 hi
            done = lo >= np.multiply(hi, close, out=g)
            done |= converged
            s[act] = s_new
            if np.count_nonzero(done):
                keep = np.logical_not(done, out=done).nonzero()[0]
                act, lo, hi, s_ = act[keep], lo[keep], hi[keep], s_new[keep]
                ax, by, dd, earlier, last = ax[keep], by[keep], dd[keep], earlier[keep], last[keep]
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


def closest_boundary_points(points, ellipses: Ellipses) -> np.ndarray:
    """The closest point on each ellipse's boundary to each point, in world frame: (m, n, 2)."""
    loc = to_local(points, ellipses)
    a = ellipses.semi_axes[None, :, 0]
    b = ellipses.semi_axes[None, :, 1]
    qx, qy = _closest_local(loc[..., 0], loc[..., 1], a, b)
    c, s = ellipses.cos[None, :], ellipses.sin[None, :]
    wx = qx * c - qy * s + ellipses.centers[None, :, 0]
    wy = qx * s + qy * c + ellipses.centers[None, :, 1]
    return np.stack([wx, wy], axis=-1)


def signed_distance(points, ellipses: Ellipses) -> np.ndarray:
    """Exact Euclidean distance from each point to each ellipse's boundary, negative inside: (m, n)."""
    p = _points(points)
    q = closest_boundary_points(p, ellipses)
    d = np.linalg.norm(q - p[:, None, :], axis=-1)
    return np.where(algebraic(p, ellipses) < 0, -d, d)


def nearest_cover_distance(points, ellipses: Ellipses, chunk: int = 100_000):
    """Signed distance from each point to the nearest ellipse and that ellipse's index: (m,), (m,).

    Prunes with cheap bounds (|p - c| - a_max <= d <= |p - c| - a_min) so that only
    candidate ellipses get the exact computation; with many ellipses the candidates come
    from a k-d tree of the centres instead of all pairs. Returns (+inf, -1) with no ellipses.
    """
    p = _points(points)
    m, n = len(p), len(ellipses)
    if n == 0:
        return np.full(m, np.inf), np.full(m, -1, dtype=int)
    prep = _NearestPrep(ellipses, m)
    best = np.empty(m)
    which = np.empty(m, dtype=int)
    for i in range(0, m, prep.step(chunk)):
        pc = p[i : i + prep.step(chunk)]
        rows, cols, loc, a, b = prep.candidates(pc)
        qx, qy = _closest_local(loc[:, 0], loc[:, 1], a, b)
        best[i : i + len(pc)], which[i : i + len(pc)] = _nearest_of(len(pc), rows, cols, loc, a, b, qx, qy,
                                                                    prep.row_major_n)
    return best, which


def nearest_cover_distances(queries, chunk: int = 100_000) -> list[tuple[np.ndarray, np.ndarray]]:
    """:func:`nearest_cover_distance` of several (points, ellipses) queries at once, each answer
    identical to its own call: the candidate pairs of all queries share one exact solve, which
    costs a fixed number of array operations per call, not per pair."""
    queries = [(_points(q), e) for q, e in queries]
    if any(len(e) == 0 or len(q) * max(len(e), 64) > chunk for q, e in queries):
        return [nearest_cover_distance(q, e, chunk) for q, e in queries]
    preps = [_NearestPrep(e, len(q)) for q, e in queries]
    parts = [(len(q), *prep.candidates(q)) for (q, _), prep in zip(queries, preps)]
    loc = np.concatenate([pt[3] for pt in parts])
    a = np.concatenate([pt[4] for pt in parts])
    b = np.concatenate([pt[5] for pt in parts])
    qx, qy = _closest_local(loc[:, 0], loc[:, 1], a, b)
    d = _signed_of(loc, a, b, qx, qy)  # every pair's, element by element as query by query
    ms = [pt[0] for pt in parts]
    ns = [prep.row_major_n for prep in preps]
    cuts = np.cumsum([0] + [len(pt[1]) for pt in parts])
    if (all(n and m * n <= 1_000_000 and len(pt[1]) for m, n, pt in zip(ms, ns, parts))
            and sum(ms) * max(ns) <= 1_000_000 and np.isfinite(d).all()):
        # every query takes the dense table: one table with the queries' rows one after the
        # other (a row holds its own query's pairs only, so its argmin is the same pair)
        starts = np.cumsum([0] + ms)
        rows = np.concatenate([pt[1] + s for pt, s in zip(parts, starts)])
        best, which = _nearest_pick(sum(ms), rows, np.concatenate([pt[2] for pt in parts]), d, max(ns))
        return [(best[s:e], which[s:e]) for s, e in pairwise(starts)]
    return [_nearest_pick(m, pt[1], pt[2], d[lo:hi], n) for m, n, pt, (lo, hi) in zip(ms, ns, parts, pairwise(cuts))]


class _NearestPrep:
    """The per-ellipse-set part of :func:`nearest_cover_distance`: bounds, and the k-d tree of
    the centres when there are many ellipses and many points."""

    def __init__(self, ellipses: Ellipses, m: int):
        n = len(ellipses)
        self.ellipses = ellipses
        self.n = n
        self.indexed = n > 64 and m > 64
        # per ellipse, once for the ellipse set: what each candidate pair reads
        parts = ellipses._parts
        self.amax, self.amin = parts.amax, parts.amin
        self.cx, self.cy, self.cos, self.sin, self.a, self.b = parts.cx, parts.cy, parts.cos, parts.sin, parts.a, parts.b
        if self.indexed:
            self.tree, self.big_idx, self.small_amax = parts.centre_tree()

    @property
    def row_major_n(self) -> int:
        """The ellipse count when candidates come in row-major order (all pairs pruned, not
        the k-d tree's lists), else 0 (see :func:`_nearest_of`)."""
        return 0 if self.indexed else self.n

    def step(self, chunk: int) -> int:
        return max(1, chunk // self.n) if not self.indexed else max(1, chunk // 64)

    def candidates(self, pc: np.ndarray):
        """Candidate (point row, ellipse) pairs of the points ``pc``, each point in its
        ellipse's frame, and that ellipse's semi-axes: rows, cols, loc (k, 2), a, b."""
        ellipses, amax, amin = self.ellipses, self.amax, self.amin
        if not self.indexed:
            # |p - c| as np.linalg.norm computes it (the root of the sum of the two squares),
            # with the differences kept: they are the candidates' offsets below
            dx = pc[:, 0, None] - self.cx[None, :]
            dy = pc[:, 1, None] - self.cy[None, :]
            dc = dx * dx
            dc += dy * dy
            np.sqrt(dc, out=dc)
            lower = dc - amax[None, :]
            # (the minimum over each row, taken down the columns of the transposed table: a
            # reduction along a short last axis costs several times as much)
            upper = np.ascontiguousarray((dc - amin[None, :]).T).min(axis=0)
            pad = dc + amax[None, :]
            pad *= 1e-12
            pad += upper[:, None]
            # by flat index: the same pairs in the same order as np.nonzero's rows and columns
            flat = (lower <= pad).ravel().nonzero()[0]
            cand_rows, cand_cols = np.divmod(flat, self.n)
            ox, oy = dx.take(flat), dy.take(flat)
        else:
            tree, n, big_idx = self.tree, self.n, self.big_idx
            # Upper bound from the few nearest centres, then every ellipse whose lower bound
            # |p - c| - a_max can beat it: those centres lie within upper + a_max of p.
            dk, jk = tree.query(pc, k=min(n, 8))
            dk, jk = dk.reshape(len(pc), -1), jk.reshape(len(pc), -1)
            upper = np.min(dk - amin[jk], axis=1)
            if len(big_idx):
                dbig = np.linalg.norm(pc[:, None, :] - ellipses.centers[None, big_idx, :], axis=-1)
                upper = np.minimum(upper, np.min(dbig - amin[big_idx][None, :], axis=1))
            # The pads are relative (to the lengths compared), so that no world scale loses a candidate.
            lists = tree.query_ball_point(pc, np.maximum(upper + self.small_amax, 0.0) * (1.0 + 1e-9)
                                         + 1e-12 * np.abs(pc).max(axis=1))
            counts = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(pc))
            rows = np.repeat(np.arange(len(pc)), counts)
            cols = (np.concatenate([np.asarray(x, dtype=np.int64) for x in lists])
                    if counts.sum() else np.zeros(0, dtype=np.int64))
            if len(big_idx):
                rows = np.r_[rows, np.repeat(np.arange(len(pc)), len(big_idx))]
                cols = np.r_[cols, np.tile(big_idx, len(pc))]
            dc = np.hypot(pc[rows, 0] - ellipses.centers[cols, 0], pc[rows, 1] - ellipses.centers[cols, 1])
            keep = dc - amax[cols] <= upper[rows] + 1e-12 * (dc + amax[cols])
            cand_rows, cand_cols = rows[keep], cols[keep]
            ox = pc[cand_rows, 0] - self.cx[cand_cols]
            oy = pc[cand_rows, 1] - self.cy[cand_cols]
        # each point in its ellipse's frame: the arithmetic of _local_pairs, element by element
        c, s = self.cos[cand_cols], self.sin[cand_cols]
        loc = np.stack([ox * c + oy * s, -ox * s + oy * c], axis=1)
        return cand_rows, cand_cols, loc, self.a[cand_cols], self.b[cand_cols]


def _nearest_of(m: int, cand_rows, cand_cols, loc, a, b, qx, qy, n: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Per point of m, the smallest signed distance over its candidate pairs and that ellipse.

    ``n`` (the number of ellipses) when the pairs are in row-major order (each point's
    ellipses in increasing index): then a dense (m, n) table's argmin picks the same pair as
    the stable sort by (point, distance), the first of equal distances."""
    return _nearest_pick(m, cand_rows, cand_cols, _signed_of(loc, a, b, qx, qy), n)


def _signed_of(loc, a, b, qx, qy) -> np.ndarray:
    """The signed distance of each candidate pair (negative inside): local point to its
    closest boundary point (qx, qy)."""
    d = np.hypot(loc[:, 0] - qx, loc[:, 1] - qy)
    return np.where((loc[:, 0] / a) ** 2 + (loc[:, 1] / b) ** 2 < 1.0, -d, d)


def _nearest_pick(m: int, cand_rows, cand_cols, d, n: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_nearest_of` from the pairs' signed distances ``d``."""
    if n and m * n <= 1_000_000 and len(d) and np.isfinite(d).all():
        table = np.full((m, n), np.inf)
        table[cand_rows, cand_cols] = d
        blk_idx = table.argmin(axis=1)
        blk = table[np.arange(m), blk_idx]
        has = np.zeros(m, dtype=bool)
        has[cand_rows] = True
        return np.where(has, blk, np.inf), np.where(has, blk_idx, -1)
    blk = np.full(m, np.inf)
    blk_idx = np.full(m, -1, dtype=int)
    order = np.lexsort((d, cand_rows))
    rows_sorted = cand_rows[order]
    first = np.r_[True, rows_sorted[1:] != rows_sorted[:-1]]
    blk[rows_sorted[first]] = d[order][first]
    blk_idx[rows_sorted[first]] = cand_cols[order][first]
    return blk, blk_idx


def _pairwise_unit_segments(p0: np.ndarray, p1: np.ndarray, ellipses: Ellipses):
    """Segment endpoints (k,) paired with ellipses (k,) mapped to the unit-circle frame."""
    return _local_pairs(p0, ellipses) / ellipses.semi_axes, _local_pairs(p1, ellipses) / ellipses.semi_axes


def _entry_params(u0: np.ndarray, u1: np.ndarray, shrink: np.ndarray):
    """Parameter interval (t_in, t_out) where u0 + t (u1 - u0) is inside the circle of radius
    ``shrink``, clipped to [0, 1]; empty (t_in >= t_out) when it never is. Arrays (k, 2).

    From the point of the line closest to the centre, t* = -u0.d / |d|^2 at squared distance
    h^2 = |u0 + t* d|^2, the chord is t* -/+ sqrt(r^2 - h^2) / |d|. Unlike the roots of
    |u0 + t d|^2 = r^2 written as a quadratic (whose discriminant cancels terms of size
    |u0|^4, hopeless on a thin ellipse where |u0| ~ length / b), every step here has a
    rounding error of about eps |u0|, far below the tolerance.
    """
    d = u1 - u0
    A = np.einsum("kj,kj->k", d, d)
    deg = A <= 1e-300
    with np.errstate(divide="ignore", invalid="ignore"):
        ts = np.where(deg, 0.0, -np.einsum("kj,kj->k", u0, d) / np.where(deg, 1.0, A))
    foot = u0 + ts[:, None] * d
    h2 = np.einsum("kj,kj->k", foot, foot)
    r2 = shrink * shrink
    with np.errstate(divide="ignore", invalid="ignore"):
        half = np.sqrt(np.clip(r2 - h2, 0.0, None) / np.where(deg, 1.0, A))
    meets = h2 < r2
    lo = np.where(meets, ts - half, 1.0)
    hi = np.where(meets, ts + half, 0.0)
    # Degenerate segment: a point; inside iff it is inside.
    c0 = np.einsum("kj,kj->k", u0, u0) < r2
    lo = np.where(deg, np.where(c0, 0.0, 1.0), lo)
    hi = np.where(deg, np.where(c0, 1.0, 0.0), hi)
    return np.clip(lo, 0.0, 1.0), np.clip(hi, 0.0, 1.0)


def segment_entry(p0, p1, ellipses: Ellipses, tol: float | None = None) -> np.ndarray:
    """For segments (k, 2)->(k, 2) against all ellipses: the parameter t in [0, 1] at which each
    segment first enters each ellipse's interior (shrunk by ``tol``), or nan: (k, n).

    Exact: each ellipse is mapped to the unit circle, where the segment stays a segment,
    and the quadratic |u0 + t d|^2 = r^2 is solved. Touching the boundary is not entering.
    """
    p0 = _points(p0)
    p1 = _points(p1)
    k, n = len(p0), len(ellipses)
    if n == 0 or k == 0:
        return np.full((k, n), np.nan)
    rows = np.repeat(np.arange(k), n)
    cols = np.tile(np.arange(n), k)
    t = _segment_entry_pairs(p0[rows], p1[rows], ellipses.take(cols), tol)
    return t.reshape(k, n)


def _segment_entry_pairs(p0, p1, ell: Ellipses, tol: float | None) -> np.ndarray:
    u0, u1 = _pairwise_unit_segments(p0, p1, ell)
    shrink = _shrink(ell, tol)
    t_in, t_out = _entry_params(u0, u1, shrink)
    return np.where(t_out > t_in, t_in, np.nan)


def _segment_entry_of(p0, p1, ellipses: Ellipses, index, tol: float | None) -> np.ndarray:
    """:func:`_segment_entry_pairs` of the segments against ``ellipses.take(index)``, reading
    the per-ellipse arrays at ``index`` (the same values, element by element) instead of
    building the taken ellipses; both ends mapped in one pass."""
    parts = ellipses._parts
    c, s = parts.cos[index], parts.sin[index]
    k = len(p0)
    d = np.concatenate([p0, p1]) - np.concatenate([ellipses.centers[index]] * 2)  # _local_pairs
    c2, s2 = np.concatenate([c, c]), np.concatenate([s, s])
    u = np.stack([d[:, 0] * c2 + d[:, 1] * s2, -d[:, 0] * s2 + d[:, 1] * c2], axis=1)
    u /= np.concatenate([ellipses.semi_axes[index]] * 2)
    t_in, t_out = _entry_params(u[:k], u[k:], _shrink(ellipses, tol)[index])
    return np.where(t_out > t_in, t_in, np.nan)


@dataclass(frozen=True)
class Collision:
    """Where a polyline first enters a cover: segment index, parameter, point and cover index."""

    segment: int
    t: float
    point: tuple[float, float]
    cover: int


def _candidate_pairs(p0: np.ndarray, p1: np.ndarray, ellipses: Ellipses):
    """(segment, ellipse) pairs whose bounding boxes overlap, through shapely's STRtree."""
    import shapely

    tree = ellipses._parts.box_tree()
    lo = np.minimum(p0, p1)
    hi = np.maximum(p0, p1)
    seg_boxes = shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1])
    seg_idx, ell_idx = tree.query(seg_boxes)
    return seg_idx, ell_idx


def first_collision(path, ellipses: Ellipses, tol: float | None = None) -> Collision | None:
    """The first point where the polyline ``path`` (N, 2+) enters any ellipse's interior, or None.

    A path of a single point collides when that point is inside. Uses a bounding-box
    index to pair segments with nearby ellipses only, then the exact segment test.
    """
    p = np.ascontiguousarray(_points(path))  # (a heading column would make every step strided)
    if len(ellipses) == 0 or len(p) == 0:
        return None
    if len(p) == 1:
        ins = inside(p, ellipses, tol)[0]
        if ins.any():
            j = int(np.argmax(ins))
            return Collision(0, 0.0, (float(p[0, 0]), float(p[0, 1])), j)
        return None
    p0, p1 = p[:-1], p[1:]
    if len(p0) * len(ellipses) <= 4096:
        # every pair whose boxes overlap: a segment outside an ellipse's box cannot enter it (the
        # boxes are padded far beyond rounding, so the exact test below decides every close call)
        bx0, by0, bx1, by1 = ellipses._parts.padded_boxes
        lo, hi = np.minimum(p0, p1), np.maximum(p0, p1)
        near = lo[:, None, 0] <= bx1[None, :]
        near &= hi[:, None, 0] >= bx0[None, :]
        near &= lo[:, None, 1] <= by1[None, :]
        near &= hi[:, None, 1] >= by0[None, :]
        seg_idx, ell_idx = np.nonzero(near)
    else:
        seg_idx, ell_idx = _candidate_pairs(p0, p1, ellipses)
    if len(seg_idx) == 0:
        return None
    t = _segment_entry_of(p0[seg_idx], p1[seg_idx], ellipses, ell_idx, tol)
    hit = ~np.isnan(t)
    if not hit.any():
        return None
    key = seg_idx[hit] + t[hit]
    best = int(np.argmin(key))
    s, tt, j = int(seg_idx[hit][best]), float(t[hit][best]), int(ell_idx[hit][best])
    pt = p0[s] + tt * (p1[s] - p0[s])
    return Collision(s, tt, (float(pt[0]), float(pt[1])), j)


def path_collides(path, ellipses: Ellipses, tol: float | None = None) -> bool:
    """Whether the polyline enters any ellipse's interior."""
    return first_collision(path, ellipses, tol) is not None


def ray_cast(origins, directions, ellipses: Ellipses, max_range: float = np.inf) -> np.ndarray:
    """Distance along each ray (origin (k, 2), direction angle (k,) or unit vector (k, 2)) to the
    nearest ellipse boundary it meets, capped at ``max_range``: (k,).

    A ray whose origin is inside an ellipse reports 0.
    """
    o = _points(origins)
    d = np.asarray(directions, dtype=float)
    if d.ndim == 1 or d.shape[-1] != 2:
        ang = d.reshape(-1)
        d = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    d = np.broadcast_to(d, o.shape) if len(d) == 1 else d
    k, n = len(o), len(ellipses)
    if n == 0:
        return np.full(k, float(max_range))
    uo = _to_unit(o, ellipses)  # (k, n, 2)
    c, s = ellipses.cos[None, :], ellipses.sin[None, :]
    dx = (d[:, None, 0] * c + d[:, None, 1] * s) / ellipses.semi_axes[None, :, 0]
    dy = (-d[:, None, 0] * s + d[:, None, 1] * c) / ellipses.semi_axes[None, :, 1]
    A = dx * dx + dy * dy
    # The line's point closest to the centre (t*, at squared distance h2) and the chord
    # half-length around it: stable where the quadratic's discriminant would cancel (see
    # _entry_params).
    ts = -(uo[..., 0] * dx + uo[..., 1] * dy) / A
    fx, fy = uo[..., 0] + ts * dx, uo[..., 1] + ts * dy
    h2 = fx * fx + fy * fy
    inside0 = uo[..., 0] ** 2 + uo[..., 1] ** 2 < 1.0
    t1 = ts - np.sqrt(np.clip(1.0 - h2, 0.0, None) / A)
    # From outside the ray meets the ellipse iff the line does (h2 <= 1) ahead of the origin.
    t = np.where(inside0, 0.0, np.where((h2 <= 1.0) & (t1 >= 0), t1, np.inf))
    return np.minimum(t.min(axis=1), max_range)


def boundary_point(ellipses: Ellipses, phi) -> np.ndarray:
    """World point of parameter ``phi`` (the unit-circle angle) on each ellipse: (n, 2) or (m, n, 2)."""
    phi = np.asarray(phi, dtype=float)
    a, b = ellipses.semi_axes[:, 0], ellipses.semi_axes[:, 1]
    lx, ly = a * np.cos(phi), b * np.sin(phi)
    c, s = ellipses.cos, ellipses.sin
    return np.stack([lx * c - ly * s + ellipses.centers[:, 0], lx * s + ly * c + ellipses.centers[:, 1]], axis=-1)


def tangent_points(point, ellipses: Ellipses) -> np.ndarray:
    """The two points where lines through ``point`` touch each ellipse: (n, 2, 2), nan inside.

    In the unit-circle frame the tangent points from q are at angles atan2(q) +/- acos(1/|q|);
    an affine map keeps tangency, so they map back exactly. Index 0 is the one on the left
    when looking from ``point`` towards the centre (counter-clockwise side), index 1 the right.
    """
    p = _points(point)[0]
    u = _to_unit(p[None, :], ellipses)[0]  # (n, 2)
    r = np.hypot(u[:, 0], u[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        half = np.arccos(np.where(r >= 1.0, 1.0 / r, np.nan))
    base = np.arctan2(u[:, 1], u[:, 0])
    # From outside looking at the centre, "left" is base - half for a CCW-oriented frame; the
    # rotation of the frame preserves orientation, and the scaling by (a, b) > 0 does too.
    left = boundary_point(ellipses, base - half)
    right = boundary_point(ellipses, base + half)
    out = np.stack([left, right], axis=1)
    out[np.isnan(half)] = np.nan
    return out


def support_point(ellipses: Ellipses, normal_angle) -> np.ndarray:
    """The boundary point of each ellipse whose outward normal has angle ``normal_angle``: (n, 2)."""
    ang = np.asarray(normal_angle, dtype=float)
    nx, ny = np.cos(ang), np.sin(ang)
    c, s = ellipses.cos, ellipses.sin
    lx = nx * c + ny * s
    ly = -nx * s + ny * c
    a, b = ellipses.semi_axes[:, 0], ellipses.semi_axes[:, 1]
    # In the local frame the support point of direction n is (a^2 n_x, b^2 n_y) / |(a n_x, b n_y)|.
    h = np.hypot(a * lx, b * ly)
    qx, qy = a * a * lx / h, b * b * ly / h
    return np.stack([qx * c - qy * s + ellipses.centers[:, 0], qx * s + qy * c + ellipses.centers[:, 1]], axis=-1)


def path_length(path) -> float:
    """Euclidean length of a polyline (N, 2+)."""
    p = _points(path)
    if len(p) < 2:
        return 0.0
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T)))


def in_bounds(points, bounds, tol: float | None = None) -> np.ndarray:
    """Whether each point lies in the closed box bounds = [xmin, ymin, xmax, ymax], with slack
    ``tol`` (world units; None: IN_BOUNDS_RTOL of the box's diagonal): (m,)."""
    p = _points(points)
    x0, y0, x1, y1 = bounds
    if tol is None:
        tol = IN_BOUNDS_RTOL * length_scale(bounds)
    return (p[:, 0] >= x0 - tol) & (p[:, 0] <= x1 + tol) & (p[:, 1] >= y0 - tol) & (p[:, 1] <= y1 + tol)


def polyline_in_bounds(path, bounds, tol: float | None = None) -> bool:
    """Whether a polyline stays in the box: the box is convex, so its vertices decide."""
    return bool(np.all(in_bounds(path, bounds, tol)))


def resample(path, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points along a polyline at most ``spacing`` apart (the vertices kept) and the arc-length
    weight of each point (trapezoid rule), for arc-length-weighted means."""
    if not spacing > 0:
        raise ValueError(f"spacing must be a positive distance, got {spacing!r}")
    return _resample(_points(path), spacing)[:2]


def _resample(p: np.ndarray, spacing: float, seg: np.ndarray | None = None):
    """:func:`resample` of the positions ``p`` (N, 2), given their segment lengths ``seg``
    (``np.hypot(*np.diff(p, axis=0).T)``; computed when None): the points, their weights and
    the lengths between consecutive points."""
    if len(p) < 2:
        return p.copy(), np.ones(len(p)), np.zeros(0)
    if seg is None:
        seg = np.hypot(*np.diff(p, axis=0).T)
    counts = np.maximum(1, np.ceil(seg / spacing).astype(int))
    # segment i gives p[i] + (j / k_i)(p[i+1] - p[i]), j = 0..k_i - 1: all segments at once (the
    # same operations, element by element, as one segment at a time; the harness judges every
    # run's path with this, and a Python loop per segment was a third of its time per run)
    seg_of = np.repeat(np.arange(len(counts)), counts)
    j = np.arange(len(seg_of)) - np.repeat(np.cumsum(counts) - counts, counts)
    t = (j / counts[seg_of])[:, None]
    start = p[seg_of]
    pts = np.empty((len(seg_of) + 1, 2))
    np.multiply(t, p[seg_of + 1] - start, out=pts[:-1])
    pts[:-1] += start  # start + t (end - start), into place
    pts[-1] = p[-1]
    ds = np.hypot(*np.diff(pts, axis=0).T)
    half = ds / 2
    w = np.zeros(len(pts))
    w[:-1] += half
    w[1:] += half
    return pts, w, ds


def wrap_angle(a):
    """Angles wrapped into [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def _newton_on_support(Q: np.ndarray, u: np.ndarray, tol: float) -> np.ndarray | None:
    """Solve the MVEE dual exactly by an active-set Newton method, from weights ``u``.

    The dual maximises log det(Q diag(u) Q^T) over the simplex; on a fixed support it is
    smooth and concave, its optimality condition M_j = 3 there, and Newton's method converges
    quadratically. A weight that would go negative is dropped from the support; when the
    support is optimal but another point has M_j > 3 (outside the ellipse), that point enters
    with a Khachiyan step. Returns None when this does not settle.
    """
    v = np.where(u > 1e-9 * u.max(), u, 0.0)
    v /= v.sum()
    last_residual = np.inf
    for _ in range(100):
        S = np.flatnonzero(v > 0)
        if len(S) < 3:
            return None
        Qs = Q[:, S]
        w = v[S]
        try:
            G = Qs.T @ np.linalg.solve((Qs * w) @ Qs.T, Qs)
        except np.linalg.LinAlgError:
            return None
        g = np.diag(G)
        residual = float(np.max(np.abs(g - 3.0)))
        if residual > 0.5 * last_residual and residual < 1e-4 and len(S) > 5:
            # Stalled: more supporting points than the optimum has and no single Newton step
            # can reach M_j = 3 on all of them; drop the innermost (it re-enters if needed).
            v[S[int(np.argmin(g))]] = 0.0
            v /= v.sum()
            last_residual = np.inf
            continue
        last_residual = residual
        if residual <= 3.0 * tol:
            M = np.einsum("ik,ik->k", Q, np.linalg.solve((Q * v) @ Q.T, Q))
            j = int(np.argmax(M))
            if M[j] <= 3.0 * (1.0 + tol):
                return v
            step = (M[j] - 3.0) / (3.0 * (M[j] - 1.0))
            v = (1.0 - step) * v
            v[j] += step
            last_residual = np.inf
            continue
        n = len(S)
        K = np.zeros((n + 1, n + 1))
        K[:n, :n] = -(G * G)
        K[:n, n] = 1.0
        K[n, :n] = 1.0
        rhs = np.r_[3.0 - g, 0.0]
        try:
            if n > 5:
                raise np.linalg.LinAlgError
            step = np.linalg.solve(K, rhs)[:n]
        except np.linalg.LinAlgError:
            # With more than 5 supporting points (d (d + 3) / 2 for d = 2) K is singular and
            # the optimum not unique; the least-squares step is then still a Newton step.
            step = np.linalg.lstsq(K, rhs, rcond=None)[0][:n]
        neg = step < 0
        alpha = min(1.0, float(np.min(-w[neg] / step[neg]))) if neg.any() else 1.0
        w = w + alpha * step
        w[w < 1e-15] = 0.0
        v = np.zeros_like(v)
        v[S] = w / w.sum()
    return None


def _mvee_barrier(Q: np.ndarray, tol: float) -> np.ndarray | None:
    """The MVEE dual by a primal log-barrier path-following Newton method (robust fallback).

    Maximises log det(Q diag(u) Q^T) + mu sum(log u) on the simplex for mu -> 0. The barrier
    keeps the Hessian -(G o G) - mu diag(1 / u^2) negative definite whatever the support, so
    each Newton step is well defined; a fraction-to-boundary rule and Armijo backtracking keep
    u > 0 and the objective increasing. The duality gap at the end is about k mu.
    """
    k = Q.shape[1]
    u = np.full(k, 1.0 / k)

    def objective(w: np.ndarray, mu: float) -> float:
        sign, logdet = np.linalg.slogdet((Q * w) @ Q.T)
        return logdet + mu * float(np.sum(np.log(w))) if sign > 0 else -np.inf

    mu = 0.1
    K = np.zeros((k + 1, k + 1))
    K[:k, k] = 1.0
    K[k, :k] = 1.0
    try:
        while True:
            for _ in range(50):
                G = Q.T @ np.linalg.solve((Q * u) @ Q.T, Q)
                grad = np.diag(G) + mu / u
                H = -(G * G) - np.diag(mu / u**2)
                K[:k, :k] = H
                d = np.linalg.solve(K, np.r_[-grad, 0.0])[:k]
                decrement = float(-d @ H @ d)
                if decrement < 1e-20:
                    break
                neg = d < 0
                a = min(1.0, 0.99 * float(np.min(-u[neg] / d[neg]))) if neg.any() else 1.0
                if decrement > 1e-8:  # in Newton's quadratic region rounding defeats Armijo
                    f0 = objective(u, mu)
                    while objective(u + a * d, mu) < f0 + 1e-4 * a * float(grad @ d) and a > 1e-12:
                        a *= 0.5
                u = u + a * d
            if k * mu <= tol:
                return u / u.sum()
            mu *= 0.1
    except np.linalg.LinAlgError:
        return None


def min_enclosing_ellipse(points, tol: float = 1e-12, max_iter: int = 20_000):
    """Minimum-area ellipse enclosing ``points`` (k >= 3, not collinear): (center, semi_axes, angle).

    The dual of the minimum-volume enclosing ellipsoid problem (Khachiyan's formulation:
    maximise log det(Q diag(u) Q^T) over weights u on the lifted points) is solved on the
    convex-hull vertices only (no other point can touch the ellipse) by an active-set Newton
    method, which converges quadratically; should it not settle, Khachiyan's algorithm with
    the Todd-Yildirim away steps takes over (it slows to a crawl when a point lies almost on
    the optimal ellipse without supporting it, hence Newton first). Optimality: every point's
    lifted Mahalanobis value is at most 3 (1 + tol) and every supporting point's at least
    3 (1 - tol) (the duality gap). The ellipse is then scaled so that the farthest point
    lies exactly on its boundary (so the result always encloses the points, and after
    ``max_iter`` iterations without convergence it is enclosing but not quite minimal).
    ``semi_axes`` are in decreasing order, ``angle`` is the major axis's.

    A hull of more than CORE_SET_SIZE vertices is solved on a growing core set (see
    :func:`_mvee_core_set`), so memory stays O(k) where the Newton step on all k vertices
    needs k x k matrices.
    """
    P = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(P) < 3:
        raise ValueError("need at least 3 points")
    try:
        from scipy.spatial import ConvexHull, QhullError

        H = P[ConvexHull(P).vertices]
    except (QhullError, ValueError):  # collinear or otherwise degenerate: let the iteration fail loudly
        H = P
    k = len(H)
    # Centre and scale first: the lifted matrix is then well conditioned whatever the units.
    mid = H.mean(axis=0)
    span = float(np.max(np.abs(H - mid))) or 1.0
    Hn = (H - mid) / span
    Q = np.vstack([Hn.T, np.ones(k)])  # 3 x k, the lifted points
    u = _mvee_core_set(Q, tol, max_iter) if k > CORE_SET_SIZE else _mvee_weights(Q, tol, max_iter)
    c = Hn.T @ u
    S = (Hn - c).T @ (u[:, None] * (Hn - c))
    A = np.linalg.inv(S) / 2.0
    # Scale so that the farthest point lies on the boundary exactly.
    vals = np.einsum("ki,ij,kj->k", Hn - c, A, Hn - c)
    A = A / float(vals.max())
    w, V = np.linalg.eigh(A)
    semi = span / np.sqrt(w)  # w ascending -> semi descending
    angle = float(np.arctan2(V[1, 0], V[0, 0]))
    return c * span + mid, semi, angle


# Hulls with more vertices than this are solved on a growing core set (memory O(k), not O(k^2)).
CORE_SET_SIZE = 48


def _lifted_mahalanobis(Q: np.ndarray, Qs: np.ndarray, w: np.ndarray) -> np.ndarray:
    """M_j = q_j^T (Qs diag(w) Qs^T)^-1 q_j for every lifted point q_j of Q: (k,), in O(k) memory."""
    return np.einsum("ik,ik->k", Q, np.linalg.solve((Qs * w) @ Qs.T, Q))


def _mvee_core_set(Q: np.ndarray, tol: float, max_iter: int) -> np.ndarray:
    """The MVEE dual weights of many lifted points through a core set: solve on a small working
    set, add the points the working set's ellipse leaves out (M_j > 3 (1 + tol)), repeat. The
    optimum on a set that encloses every point is the optimum of all (at most 5 points support
    it), and each round costs O(k) memory for the check plus O(s^2) for the small solve."""
    k = Q.shape[1]
    # Start from the extreme points in 16 directions: they already touch any enclosing ellipse.
    ang = np.linspace(0.0, np.pi, 8, endpoint=False)
    proj = np.stack([np.cos(ang), np.sin(ang)], axis=1) @ Q[:2]
    work = np.unique(np.r_[np.argmax(proj, axis=1), np.argmin(proj, axis=1)])
    for _ in range(k):
        w = _mvee_weights(Q[:, work], tol, max_iter)
        M = _lifted_mahalanobis(Q, Q[:, work], w)
        out = np.flatnonzero(M > 3.0 * (1.0 + tol))
        out = out[~np.isin(out, work)]
        if len(out) == 0:
            break
        worst = out[np.argsort(M[out])[::-1][:8]]
        # The set stays small: keep only the points that support the working ellipse.
        support = w > 1e-9 * w.max()
        keep = work[support] if support.sum() >= 3 else work
        work = np.unique(np.r_[keep, worst])
    u = np.zeros(k)
    u[work] = w
    return u


def _mvee_weights(Q: np.ndarray, tol: float, max_iter: int) -> np.ndarray:
    """The MVEE dual weights u of lifted points Q (3 x k): Newton on the support, the barrier
    method should that not settle, Khachiyan with away steps as the last resort."""
    k = Q.shape[1]
    u = np.full(k, 1.0 / k)
    polished = _newton_on_support(Q, u, tol)
    if polished is None:
        polished = _mvee_barrier(Q, tol)
    for it in range(0 if polished is not None else max_iter):
        M = np.einsum("ik,ik->k", Q, np.linalg.solve((Q * u) @ Q.T, Q))
        j_up = int(np.argmax(M))
        support = np.flatnonzero(u > 0)
        j_down = int(support[np.argmin(M[support])])
        eps_up = M[j_up] / 3.0 - 1.0
        eps_down = 1.0 - M[j_down] / 3.0
        if eps_up <= tol and eps_down <= tol:
            break
        if it % 2000 == 1999:
            polished = _newton_on_support(Q, u, tol)
            if polished is not None:
                break
        if eps_up > eps_down:
            j = j_up
            step = (M[j] - 3.0) / (3.0 * (M[j] - 1.0))
        else:
            j = j_down
            # Away step, clipped so that the weight stays non-negative (a drop step).
            step = max((M[j] - 3.0) / (3.0 * (M[j] - 1.0)), -u[j] / (1.0 - u[j]))
        u = (1.0 - step) * u
        u[j] += step
        u[u < 0] = 0.0
    if polished is not None:
        u = polished
    return u
