"""Common tangents of ellipses, boundary crossings and elliptic arcs: the pieces of a tangent visibility graph.

Pure geometry, vectorised over *pairs*: every function takes paired arrays (the k-th
entry of each argument belongs together) and returns arrays. An ellipse's boundary is
parametrised by its eccentric anomaly ``phi`` (the angle in the ellipse's unit-circle
frame): ``x(phi) = c + R(theta) (a cos phi, b sin phi)``, as in
:func:`bench.geometry.boundary_point`.

Common tangents are found on the support functions ``h(alpha)`` (the largest ``n . x``
over the ellipse for the unit normal ``n = (cos alpha, sin alpha)``): the line
``n . x = h1(alpha)`` supports both ellipses on the same side (an *outer* bitangent)
where ``h1(alpha) = h2(alpha)``, and separates them (an *inner* bitangent) where
``h1(alpha) = -h2(alpha + pi)``. Both functions are smooth and 2 pi periodic; their roots
are bracketed on a grid (plus the local extrema of ``|f|`` that dip through zero between
grid points) and refined by bisection to machine precision.

>>> import numpy as np
>>> from bench.geometry import Ellipses
>>> e1 = Ellipses.from_arrays([[0.0, 0.0]], [[1.0, 1.0]], [0.0])
>>> e2 = Ellipses.from_arrays([[4.0, 0.0]], [[1.0, 1.0]], [0.0])
>>> bt = bitangents(e1, e2)
>>> int(np.sum(bt.kind == OUTER)), int(np.sum(bt.kind == INNER))
(2, 2)
>>> float(round(arc_length(e1, [0.0], [np.pi])[0], 12))  # half a unit circle
3.14159265359
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.special import ellipeinc

from bench.geometry import Ellipses

__all__ = [
    "INNER",
    "OUTER",
    "Bitangents",
    "anomaly_of_normal",
    "arc_length",
    "bitangents",
    "boundary_crossings",
    "circumscribed_arc",
    "eccentric_anomaly",
    "normal_angle",
    "pairwise_bitangents",
    "sign_change_bitangents",
    "support_anomaly",
    "support_function",
    "tangent_anomalies",
    "wall_crossings",
]

OUTER = 0  # both ellipses on the same side of the line
INNER = 1  # the line separates the two ellipses


def _parts(e: Ellipses):
    return e.centers[:, 0], e.centers[:, 1], e.semi_axes[:, 0], e.semi_axes[:, 1], e.angles


def support_function(e: Ellipses, alpha) -> np.ndarray:
    """h(alpha) = max over the ellipse of (cos alpha, sin alpha) . x, for each ellipse.

    ``alpha`` broadcasts against (n,) or (n, m) (one row of angles per ellipse).
    """
    cx, cy, a, b, th = _parts(e)
    alpha = np.asarray(alpha, dtype=float)
    extra = (None,) * (alpha.ndim - 1) if alpha.ndim > 1 else ()
    cx, cy, a, b, th = (v[(slice(None),) + extra] for v in (cx, cy, a, b, th))
    psi = alpha - th
    return cx * np.cos(alpha) + cy * np.sin(alpha) + np.hypot(a * np.cos(psi), b * np.sin(psi))


def support_anomaly(e: Ellipses, alpha) -> np.ndarray:
    """The eccentric anomaly of the support point of normal angle ``alpha`` on each ellipse.

    In the local frame the support point of the normal (lx, ly) is (a^2 lx, b^2 ly) / |(a lx, b ly)|,
    so in the unit-circle frame it sits at angle atan2(b ly, a lx).
    """
    a, b, th = e.semi_axes[:, 0], e.semi_axes[:, 1], e.angles
    psi = np.asarray(alpha, dtype=float) - th
    return np.arctan2(b * np.sin(psi), a * np.cos(psi))


@dataclass(frozen=True)
class Bitangents:
    """Common tangent lines of paired ellipses, one row per line.

    pair: index of the pair the line belongs to; kind: OUTER or INNER; alpha: the angle of the
    line's unit normal n, pointing away from the first ellipse (the line is n . x = h1(alpha));
    phi1, phi2: eccentric anomalies of the tangent points; p1, p2: the tangent points (m, 2).
    """

    pair: np.ndarray
    kind: np.ndarray
    alpha: np.ndarray
    phi1: np.ndarray
    phi2: np.ndarray
    p1: np.ndarray
    p2: np.ndarray

    def __len__(self) -> int:
        return len(self.pair)


def _params(e: Ellipses, rows=None) -> tuple[np.ndarray, ...]:
    """(cx, cy, a, b, theta) of each ellipse (optionally of rows ``rows``), for :func:`_h`."""
    p = _parts(e)
    return p if rows is None else tuple(v[rows] for v in p)


def _h(p, alpha, deriv=False):
    """Support function (and its derivative in alpha) for paired parameters p and angles alpha;
    alpha may carry a trailing axis (then p is broadcast along it)."""
    cx, cy, a, b, th = p
    if alpha.ndim == 2:
        cx, cy, a, b, th = (v[:, None] for v in p)
    ca, sa = np.cos(alpha), np.sin(alpha)
    psi = alpha - th
    cp, sp = np.cos(psi), np.sin(psi)
    r = np.hypot(a * cp, b * sp)
    h = cx * ca + cy * sa + r
    if not deriv:
        return h
    return h, -cx * sa + cy * ca + (b * b - a * a) * sp * cp / r


# Both bitangent functions of a pair from one evaluation.
#
# With n = (cos alpha, sin alpha) and psi = alpha - theta, h(alpha) = c . n + r(alpha), r = |(U, V)|,
# U = a cos psi, V = b sin psi. Under alpha -> alpha + pi both n and (cos psi, sin psi) change sign,
# so r does not and h(alpha + pi) = -c . n + r(alpha). Hence, with D = (c1 - c2) . n,
#     outer: h1(alpha) - h2(alpha)      = D + r1 - r2,
#     inner: h1(alpha) + h2(alpha + pi) = D + r1 + r2,
# that is f = D + r1 + s r2 with s = -1 (outer) or +1 (inner), and one evaluation of D, r1, r2
# serves both kinds. By the angle-addition formulas
#     a cos psi = (a cos theta) cos alpha + (a sin theta) sin alpha,
#     b sin psi = (-b sin theta) cos alpha + (b cos theta) sin alpha,
# U, V and D are linear forms in (cos alpha, sin alpha): the five of a pair (U1, U2, V1, V2, D) are a
# (5, 2) coefficient block, so on the fixed grid they are one matrix product and at any other angle
# they take one cos and one sin for all five. The derivative of P cos alpha + Q sin alpha is
# Q cos alpha - P sin alpha, and r' = (U U' + V V') / r.

_SIGN = np.array([-1.0, 1.0])  # s of OUTER and INNER in f = D + r1 + s r2


def _forms(e1: Ellipses, e2: Ellipses) -> np.ndarray:
    """Coefficients (P, Q) of cos alpha and sin alpha in U1, U2, V1, V2 and D, per pair: (5, k, 2)."""
    C = np.empty((5, len(e1), 2))
    for j, e in enumerate((e1, e2)):
        a, b = e.semi_axes[:, 0], e.semi_axes[:, 1]
        c, s = e.cos, e.sin
        C[j, :, 0] = a * c
        C[j, :, 1] = a * s
        C[2 + j, :, 0] = -b * s
        C[2 + j, :, 1] = b * c
    C[4] = e1.centers - e2.centers
    return C


@functools.lru_cache(maxsize=8)
def _grid(samples: int) -> tuple[np.ndarray, np.ndarray]:
    """The grid of normal angles and its (cos, sin): (samples,), (2, samples); read-only, cached."""
    grid = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    cs = np.stack([np.cos(grid), np.sin(grid)])
    grid.setflags(write=False)
    cs.setflags(write=False)
    return grid, cs


def _grid_values(C: np.ndarray, samples: int) -> tuple[np.ndarray, float, np.ndarray]:
    """Both bitangent functions of every pair on the grid: (grid, step, F), F (2, k, samples) with
    the outer function in F[0] and the inner one in F[1]."""
    grid, cs = _grid(samples)
    k = C.shape[1]
    L = (C.reshape(5 * k, 2) @ cs).reshape(5, k, samples)
    r = np.hypot(L[0:2], L[2:4])
    d = L[4] + r[0]
    F = np.empty((2, k, samples))
    np.subtract(d, r[1], out=F[0])
    np.add(d, r[1], out=F[1])
    return grid, grid[1] - grid[0], F


def _values(P: np.ndarray, Q: np.ndarray, s: np.ndarray, x: np.ndarray, deriv: bool = False):
    """f = D + r1 + s r2 at angles x (m,), for rows with form coefficients P, Q (5, m) and signs s
    (m,); with deriv, (f, f')."""
    ca, sa = np.cos(x), np.sin(x)
    L = P * ca + Q * sa
    r = np.hypot(L[:2], L[2:4])
    f = L[4] + r[0] + s * r[1]
    if not deriv:
        return f
    Ld = Q * ca - P * sa
    dr = (L[:2] * Ld[:2] + L[2:4] * Ld[2:4]) / r
    return f, Ld[4] + dr[0] + s * dr[1]


def _refine(P, Q, s, lo, hi, up, iters=60):
    """Safeguarded Newton (bisection whenever a Newton step leaves the bracket) on brackets [lo, hi]
    holding a sign change of f, ``up`` = (f(lo) >= 0): (m,).

    ``up`` stays true of the moving lo, which only ever moves to a point where f has lo's sign. A
    row leaves the working arrays at its last step, so its answer does not depend on the other rows
    and the late iterations run on the stragglers only.
    """
    x = 0.5 * (lo + hi)
    out = np.empty_like(x)
    live = np.arange(len(x))
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(iters):
            if not len(live):
                return out
            fx, dfx = _values(P, Q, s, x, deriv=True)
            left = (fx >= 0) != up  # the root is in [lo, x]
            hi = np.where(left, x, hi)
            lo = np.where(left, lo, x)
            newton = x - fx / dfx
            ok = (newton >= lo) & (newton <= hi)  # False for a nan or infinite step too
            x_new = np.where(fx == 0, x, np.where(ok, newton, 0.5 * (lo + hi)))
            # Quadratic convergence: once a step is this small the next would be below rounding.
            done = np.abs(x_new - x) <= 1e-11 * np.maximum(1.0, np.abs(x))
            x = x_new
            if done.any():
                out[live[done]] = x[done]
                keep = ~done
                live, x, lo, hi, up, s = live[keep], x[keep], lo[keep], hi[keep], up[keep], s[keep]
                P, Q = P[:, keep], Q[:, keep]
    out[live] = x
    return out


def _dip_brackets(P, Q, s, lo, hi, sgn, iters=36):
    """Golden-section minimum of sgn f on [lo, hi] (paired); where it falls below 0 there are two
    roots between grid points that the grid's signs did not show. Returns (xmin, dips)."""
    g = (np.sqrt(5.0) - 1.0) / 2.0
    x1 = hi - g * (hi - lo)
    x2 = lo + g * (hi - lo)
    f1 = sgn * _values(P, Q, s, x1)
    f2 = sgn * _values(P, Q, s, x2)
    for _ in range(iters):
        left = f1 < f2
        # Keep [lo, x2] when f1 < f2 (new inner point left of x1), else [x1, hi].
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        xn = np.where(left, hi - g * (hi - lo), lo + g * (hi - lo))
        fn = sgn * _values(P, Q, s, xn)
        x1, x2, f1, f2 = (np.where(left, xn, x2), np.where(left, x1, xn),
                          np.where(left, fn, f2), np.where(left, f1, fn))
        if np.all(np.minimum(f1, f2) < 0):
            break
    xm = np.where(f1 < f2, x1, x2)
    fm = np.minimum(f1, f2)
    return xm, fm < 0


def _lines(e1: Ellipses, e2: Ellipses, C: np.ndarray, kind, rows, lo, hi, up) -> Bitangents:
    """The common tangents of the brackets (pair ``rows``, ``kind``, [lo, hi], sign of f(lo)).

    At the root the support point of ellipse k for its normal has, in the local frame, the
    coordinates (a^2 cos psi, b^2 sin psi) / r = (a U, b V) / r, so its anomaly phi is atan2(V, U)
    (cos phi = U / r, sin phi = V / r). On an inner line ellipse 2's normal is -n: its U2, V2 change
    sign.
    """
    Cr = C[:, rows]
    P, Q = np.ascontiguousarray(Cr[..., 0]), np.ascontiguousarray(Cr[..., 1])
    s = _SIGN[kind]
    alpha = np.mod(_refine(P, Q, s, lo, hi, up), 2.0 * np.pi)
    L = P[:4] * np.cos(alpha) + Q[:4] * np.sin(alpha)
    U, V = L[:2], L[2:4]
    U[1] *= -s
    V[1] *= -s
    r = np.hypot(U, V)
    phi = np.arctan2(V, U)
    # World point: c + R(theta) (a U, b V) / r; the columns of R(theta) scaled by a and b are the
    # coefficients of U and V.
    pts = [e.centers[rows] + (U[j][:, None] * Cr[j] + V[j][:, None] * Cr[2 + j]) / r[j][:, None]
           for j, e in enumerate((e1, e2))]
    return Bitangents(rows.astype(int), kind.astype(int), alpha, phi[0], phi[1], pts[0], pts[1])


def bitangents(e1: Ellipses, e2: Ellipses, samples: int = 32) -> Bitangents:
    """Every common tangent line of each pair (e1[k], e2[k]): outer ones, then inner ones.

    Disjoint ellipses have 2 outer and 2 inner bitangents; crossing ones 2 or 4 outer and no
    inner; nested ones none. ``samples`` is the grid on the normal angle used to bracket roots;
    grid intervals that a curvature bound cannot clear are searched for a pair of roots between
    grid points too, so the grid size trades speed between the two searches, not correctness
    (only a double root, two ellipses that touch, can slip through).
    """
    if len(e1) != len(e2):
        raise ValueError("bitangents takes paired ellipses of the same length")
    C = _forms(e1, e2)
    grid, step, F = _grid_values(C, samples)
    # A pair whose function vanishes everywhere (identical ellipses) has no isolated roots.
    amax1, amin1 = e1.semi_axes.max(axis=1), e1.semi_axes.min(axis=1)
    amax2, amin2 = e2.semi_axes.max(axis=1), e2.semi_axes.min(axis=1)
    live = (np.max(np.abs(F), axis=2) > 1e-12 * np.maximum(amax1, amax2))[..., None]
    pos = F >= 0
    nxt = np.roll(pos, -1, axis=2)
    kind, rows, cols = np.nonzero((pos != nxt) & live)
    lo = grid[cols]
    hi = lo + step
    up = pos[kind, rows, cols]
    # An interval whose end values share a sign may still hold two roots. Since h'' + h is the
    # radius of curvature rho, |f''| <= rho1 + rho2 + |f| <= M below, and f departs from its
    # linear interpolant by at most M step^2 / 8 inside an interval: only intervals whose smaller
    # end value is within that of zero need a (golden-section) search for a dip through zero.
    af = np.abs(F)
    M = (amax1**2 / amin1 + amax2**2 / amin2 + amax1 + amax2
         + np.hypot(e1.centers[:, 0] - e2.centers[:, 0], e1.centers[:, 1] - e2.centers[:, 1]))
    near0 = np.minimum(af, np.roll(af, -1, axis=2)) <= (M * step * step / 8.0)[:, None]
    dkind, drow, dcol = np.nonzero(near0 & (pos == nxt) & live)
    if len(drow):
        sgn = np.where(pos[dkind, drow, dcol], 1.0, -1.0)
        Cd = C[:, drow]
        xm, dips = _dip_brackets(Cd[..., 0], Cd[..., 1], _SIGN[dkind], grid[dcol], grid[dcol] + step, sgn)
        if dips.any():
            k, r, c, x, u = dkind[dips], drow[dips], dcol[dips], xm[dips], sgn[dips] > 0
            # Two brackets each: [grid point, xm] and [xm, next grid point]; f(xm) has the sign
            # opposite to the grid's.
            kind = np.concatenate([kind, k, k])
            rows = np.concatenate([rows, r, r])
            lo = np.concatenate([lo, grid[c], x])
            hi = np.concatenate([hi, x, grid[c] + step])
            up = np.concatenate([up, u, ~u])
            order = np.argsort(kind, kind="stable")  # outer lines first
            kind, rows, lo, hi, up = kind[order], rows[order], lo[order], hi[order], up[order]
    return _lines(e1, e2, C, kind, rows, lo, hi, up)


def pairwise_bitangents(e: Ellipses, samples: int = 32, chunk: int = 4096, check=None):
    """Bitangents of every pair i < j of ``e``: (i, j, Bitangents with pair indexing i and j).

    ``check``, when given, is called before each chunk of pairs (a deadline that raises)."""
    n = len(e)
    ii, jj = np.triu_indices(n, k=1)
    parts = []
    for s in range(0, len(ii), chunk):
        if check is not None:
            check()
        bt = bitangents(e.take(ii[s:s + chunk]), e.take(jj[s:s + chunk]), samples)
        parts.append((bt.pair + s, bt))
    if not parts:
        empty = np.zeros(0)
        return ii, jj, Bitangents(empty.astype(int), empty.astype(int), empty, empty, empty,
                                  np.zeros((0, 2)), np.zeros((0, 2)))
    bts = [p[1] for p in parts]
    return ii, jj, Bitangents(
        np.concatenate([p[0] for p in parts]), np.concatenate([b.kind for b in bts]),
        np.concatenate([b.alpha for b in bts]), np.concatenate([b.phi1 for b in bts]),
        np.concatenate([b.phi2 for b in bts]), np.concatenate([b.p1 for b in bts]),
        np.concatenate([b.p2 for b in bts]))


def eccentric_anomaly(points, e: Ellipses) -> np.ndarray:
    """The unit-frame angle of point k relative to ellipse k (its anomaly when on the boundary): (k,)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    d = p - e.centers
    c, s = e.cos, e.sin
    return np.arctan2((-d[:, 0] * s + d[:, 1] * c) / e.semi_axes[:, 1],
                      (d[:, 0] * c + d[:, 1] * s) / e.semi_axes[:, 0])


def tangent_anomalies(point, e: Ellipses) -> np.ndarray:
    """Anomalies of the two tangent points from ``point`` on each ellipse: (n, 2), nan inside.

    In the unit-circle frame the tangent points from q sit at atan2(q) -/+ acos(1/|q|); the
    order matches :func:`bench.geometry.tangent_points` (left, right).
    """
    p = np.broadcast_to(np.asarray(point, dtype=float).reshape(1, 2), (len(e), 2))
    d = p - e.centers
    c, s = e.cos, e.sin
    ux = (d[:, 0] * c + d[:, 1] * s) / e.semi_axes[:, 0]
    uy = (-d[:, 0] * s + d[:, 1] * c) / e.semi_axes[:, 1]
    r = np.hypot(ux, uy)
    with np.errstate(invalid="ignore", divide="ignore"):
        half = np.arccos(np.where(r >= 1.0, np.minimum(1.0, 1.0 / r), np.nan))
    base = np.arctan2(uy, ux)
    return np.stack([base - half, base + half], axis=1)


def _arc_primitive(a: np.ndarray, b: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """F(phi) with F' = |x'(phi)| = sqrt(a^2 sin^2 phi + b^2 cos^2 phi), F(0) = 0 (paired).

    With b >= a: b sqrt(1 - m sin^2 phi), m = 1 - a^2/b^2, so F = b E(phi | m). With a > b the
    roles swap through phi -> pi/2 - phi: F = a (E(pi/2 | m') - E(pi/2 - phi | m')).
    """
    big_b = b >= a
    m = np.where(big_b, 1.0 - (a / b) ** 2, 1.0 - (b / a) ** 2)
    f_b = b * ellipeinc(phi, m)
    f_a = a * (ellipeinc(np.pi / 2, m) - ellipeinc(np.pi / 2 - phi, m))
    return np.where(big_b, f_b, f_a)


def arc_length(e: Ellipses, phi0, phi1) -> np.ndarray:
    """Length of the boundary arc of ellipse k from anomaly phi0[k] to phi1[k] (signed: negative
    when phi1 < phi0; the arc runs counter-clockwise for phi1 > phi0): (k,)."""
    a, b = e.semi_axes[:, 0], e.semi_axes[:, 1]
    phi0 = np.asarray(phi0, dtype=float)
    phi1 = np.asarray(phi1, dtype=float)
    return _arc_primitive(a, b, phi1) - _arc_primitive(a, b, phi0)


def _trig2_coefficients(on: Ellipses, other: Ellipses) -> np.ndarray:
    """Coefficients (A0, A1, B1, A2, B2) of g(phi) = |U(x(phi))|^2 - 1, where x(phi) runs on the
    boundary of ``on`` and U maps into the unit-circle frame of ``other`` (paired): (k, 5).
    g < 0 where the boundary of ``on`` is inside ``other``."""
    ca, sa = on.cos, on.sin
    P = np.stack([on.semi_axes[:, 0] * ca, on.semi_axes[:, 0] * sa], axis=1)   # x'(0) direction
    Q = np.stack([-on.semi_axes[:, 1] * sa, on.semi_axes[:, 1] * ca], axis=1)
    cb, sb = other.cos, other.sin
    ia, ib = 1.0 / other.semi_axes[:, 0], 1.0 / other.semi_axes[:, 1]

    def unit(v):
        return np.stack([(v[:, 0] * cb + v[:, 1] * sb) * ia, (-v[:, 0] * sb + v[:, 1] * cb) * ib], axis=1)

    u0 = unit(on.centers - other.centers)
    p, q = unit(P), unit(Q)
    pp, qq, pq = np.sum(p * p, 1), np.sum(q * q, 1), np.sum(p * q, 1)
    return np.stack([np.sum(u0 * u0, 1) + 0.5 * (pp + qq) - 1.0, 2.0 * np.sum(u0 * p, 1),
                     2.0 * np.sum(u0 * q, 1), 0.5 * (pp - qq), pq], axis=1)


def _trig2(coef: np.ndarray, phi: np.ndarray) -> np.ndarray:
    A0, A1, B1, A2, B2 = coef
    return A0 + A1 * np.cos(phi) + B1 * np.sin(phi) + A2 * np.cos(2 * phi) + B2 * np.sin(2 * phi)


def _trig2_dphi(coef: np.ndarray, phi: np.ndarray) -> np.ndarray:
    _, A1, B1, A2, B2 = coef
    return -A1 * np.sin(phi) + B1 * np.cos(phi) - 2 * A2 * np.sin(2 * phi) + 2 * B2 * np.cos(2 * phi)


def boundary_crossings(on: Ellipses, other: Ellipses) -> list[np.ndarray]:
    """For each pair k: the anomalies on ``on[k]`` where its boundary meets ``other[k]``'s boundary.

    g(phi) is a trigonometric polynomial of degree 2, so z^2 g with z = exp(i phi) is a quartic
    whose roots on the unit circle are the crossings (at most 4); each is polished by Newton's
    method on g. Tangential contacts (double roots) are returned too; callers classify the
    pieces between crossings by their midpoints.
    """
    coefs = _trig2_coefficients(on, other)
    out = []
    for A0, A1, B1, A2, B2 in coefs:
        poly = np.array([(A2 - 1j * B2) / 2, (A1 - 1j * B1) / 2, A0, (A1 + 1j * B1) / 2, (A2 + 1j * B2) / 2])
        scale = np.max(np.abs(poly))
        if scale == 0:
            out.append(np.zeros(0))
            continue
        poly = poly / scale
        nz = np.nonzero(np.abs(poly) > 1e-14)[0]
        poly = poly[nz[0]: nz[-1] + 1]
        z = np.roots(poly) if len(poly) > 1 else np.zeros(0)
        z = z[np.abs(np.abs(z) - 1.0) < 1e-3]
        phi = np.angle(z)
        c = (A0, A1, B1, A2, B2)
        for _ in range(3):
            d = _trig2_dphi(c, phi)
            ok = np.abs(d) > 1e-300
            phi = np.where(ok, phi - _trig2(c, phi) / np.where(ok, d, 1.0), phi)
        keep = np.abs(_trig2(c, phi)) < 1e-9 * max(1.0, abs(A0) + abs(A1) + abs(B1) + abs(A2) + abs(B2))
        out.append(np.sort(np.mod(phi[keep], 2 * np.pi)))
    return out


def wall_crossings(e: Ellipses, axis: int, value: float) -> list[np.ndarray]:
    """For each ellipse: the anomalies where its boundary meets the line x[axis] = value.

    x[axis](phi) = c + P cos phi + Q sin phi = c + R cos(phi - delta), solved in closed form.
    """
    a, b, th = e.semi_axes[:, 0], e.semi_axes[:, 1], e.angles
    c = e.centers[:, axis]
    if axis == 0:
        P, Q = a * np.cos(th), -b * np.sin(th)
    else:
        P, Q = a * np.sin(th), b * np.cos(th)
    R = np.hypot(P, Q)
    delta = np.arctan2(Q, P)
    ratio = (value - c) / R
    out = []
    for rt, dl in zip(ratio, delta):
        if abs(rt) <= 1.0:
            h = np.arccos(rt)
            out.append(np.sort(np.mod(np.array([dl - h, dl + h]), 2 * np.pi)))
        else:
            out.append(np.zeros(0))
    return out


def normal_angle(e: Ellipses, phi) -> np.ndarray:
    """The outward normal angle at anomaly phi[k] on ellipse k, lifted so that it stays within
    pi/2 of theta + phi (the map phi -> alpha is an increasing bijection of the circle): (k,)."""
    a, b, th = e.semi_axes[:, 0], e.semi_axes[:, 1], e.angles
    phi = np.asarray(phi, dtype=float)
    # The local normal at (a cos phi, b sin phi) is along (b cos phi, a sin phi).
    raw = np.arctan2(a * np.sin(phi), b * np.cos(phi))
    return th + phi + _wrap(raw - phi)


def anomaly_of_normal(e: Ellipses, alpha) -> np.ndarray:
    """Inverse of :func:`normal_angle`: the anomaly whose normal angle is alpha[k], lifted to stay
    within pi/2 of alpha - theta: (k,)."""
    psi = np.asarray(alpha, dtype=float) - e.angles
    return psi + _wrap(support_anomaly(e, np.asarray(alpha, dtype=float)) - psi)


def _wrap(x):
    return (x + np.pi) % (2.0 * np.pi) - np.pi


def circumscribed_arc(e: Ellipses, phis) -> np.ndarray:
    """A polyline along the boundary of the single ellipse ``e`` through the anomalies ``phis``
    (monotone, m + 1 of them) whose every segment is tangent to the ellipse: it starts and ends on
    the boundary (at phis[0] and phis[-1]), never enters the ellipse and is never shorter than the
    arc: (m + 2, 2).

    In the unit-circle frame the tangents at phis[k] and phis[k+1] meet at the mean angle, at
    radius 1 / cos(half the difference); the affine map back to the world keeps tangency.
    """
    phis = np.asarray(phis, dtype=float)
    if len(phis) < 2:
        raise ValueError("circumscribed_arc needs at least two anomalies")
    half = 0.5 * np.diff(phis)
    if np.any(np.abs(half) >= np.pi / 2):
        raise ValueError("consecutive anomalies must be less than pi apart")
    ang = np.concatenate([phis[:1], phis[:-1] + half, phis[-1:]])
    r = np.concatenate([[1.0], 1.0 / np.cos(half), [1.0]])
    a, b = e.semi_axes[0]
    lx, ly = a * r * np.cos(ang), b * r * np.sin(ang)
    c, s = e.cos[0], e.sin[0]
    cx, cy = e.centers[0]
    return np.stack([cx + lx * c - ly * s, cy + lx * s + ly * c], axis=1)


def sign_change_bitangents(e1: Ellipses, e2: Ellipses, samples: int = 32) -> tuple[Bitangents, np.ndarray]:
    """The common tangents that the grid's sign changes alone reveal, and whether each pair is
    *complete*: two outer and two inner lines found, which is all a disjoint pair has.

    The same brackets and refinement as :func:`bitangents` without its search for two roots
    between grid points, so it is cheaper and may miss lines of crossing or very close pairs;
    a complete pair's lines are exactly those :func:`bitangents` finds (same brackets, same
    refinement). Callers redo the incomplete pairs with :func:`bitangents` or do without them.
    """
    if len(e1) != len(e2):
        raise ValueError("sign_change_bitangents takes paired ellipses of the same length")
    C = _forms(e1, e2)
    grid, step, F = _grid_values(C, samples)
    pos = F >= 0
    change = pos != np.roll(pos, -1, axis=2)
    kind, rows, cols = np.nonzero(change)
    bt = _lines(e1, e2, C, kind, rows, grid[cols], grid[cols] + step, pos[kind, rows, cols])
    return bt, np.all(np.count_nonzero(change, axis=2) == 2, axis=0)
