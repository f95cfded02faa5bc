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
grid points) and refined to machine precision by Newton's method safeguarded by bisection.
Both functions are built from the same three terms (see the note above ``_forms``), so one
evaluation serves both kinds.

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
    "support_parts",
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


def support_parts(p, alpha: np.ndarray):
    """The support function h(alpha) = c . n(alpha) + r(alpha) of paired ellipses ``p``
    (:func:`_params`) in parts, with their derivatives: (c . n, r, d(c . n)/d alpha, dr/d alpha).
    r = |(a cos psi, b sin psi)|, psi = alpha - theta, is unchanged by alpha -> alpha + pi, so
    h(alpha + pi) = -c . n + r and its derivative -d(c . n) + dr come from the same parts
    (planners/optimal.py's sight bound uses both)."""
    cx, cy, a, b, th = p
    ca, sa = np.cos(alpha), np.sin(alpha)
    cp, sp = np.cos(alpha - th), np.sin(alpha - th)
    r = np.sqrt((a * cp) ** 2 + (b * sp) ** 2)
    return cx * ca + cy * sa, r, cy * ca - cx * sa, (b * b - a * a) * sp * cp / r


# Both bitangent functions of a pair from one evaluation.
#
# With n = (cos alpha, sin alpha) and psi = alpha - theta, h(alpha) = c . n + r(alpha) with
# r = |(U, V)|, U = a cos psi, V = b sin psi. Under alpha -> alpha + pi both n and
# (cos psi, sin psi) change sign, so r does not and h(alpha + pi) = -c . n + r(alpha). Hence,
# with D = (c1 - c2) . n,
#     outer: h1(alpha) - h2(alpha)      = D + r1 - r2,
#     inner: h1(alpha) + h2(alpha + pi) = D + r1 + r2,
# that is f = D + r1 + s r2 with s = -1 (outer) or +1 (inner), and one evaluation of D, r1, r2
# serves both kinds. By the angle-addition formulas
#     a cos psi = (a cos theta) cos alpha + (a sin theta) sin alpha,
#     b sin psi = (-b sin theta) cos alpha + (b cos theta) sin alpha,
# U, V and D are linear forms P cos alpha + Q sin alpha: on the fixed grid the five of every pair
# (U1, U2, V1, V2, D) are one matrix product, and at any other angle they take one cos and one sin
# for all five. Differentiating, U' = -a sin psi and V' = b cos psi, so r' = (U U' + V V') / r
# = kappa U V / r with kappa = (b^2 - a^2) / (a b) (the same for U2, V2 of ellipse 2 at alpha + pi,
# whose product does not change sign), and D' = Q_D cos alpha - P_D sin alpha.
#
# The differences c1 - c2 are taken before anything is multiplied, so the rounding error of f is
# that of the pair's own size and distance, not of their distance from the origin (h1 - h2 of
# support functions evaluated at world coordinates loses |c| eps to cancellation). r is
# sqrt(U^2 + V^2) rather than np.hypot, which is ~8x slower; squares overflow only above 1e150.

_SIGN = np.array([-1.0, 1.0])  # s of OUTER and INNER in f = D + r1 + s r2
# Rows of the per-pair table W (``_forms``): P and Q of the five forms, kappa1 and kappa2, and for
# a bracket also s and the sign of f at its lower end.
_P, _Q, _KAPPA, _S, _UP = slice(0, 5), slice(5, 10), slice(10, 12), 12, 13


def _forms(e1: Ellipses, e2: Ellipses) -> np.ndarray:
    """Per pair: P and Q of U1, U2, V1, V2 and D, then kappa1 and kappa2 (rows of a (14, k) table
    whose last two rows the brackets fill in)."""
    W = np.empty((14, len(e1)))
    for j, e in enumerate((e1, e2)):
        a, b = e.semi_axes[:, 0], e.semi_axes[:, 1]
        c, s = e.cos, e.sin
        W[j] = a * c
        W[5 + j] = a * s
        W[2 + j] = -b * s
        W[7 + j] = b * c
        W[10 + j] = (b * b - a * a) / (a * b)
    d = e1.centers - e2.centers
    W[4] = d[:, 0]
    W[9] = d[:, 1]
    return W


@functools.lru_cache(maxsize=8)
def _grid(samples: int) -> tuple[np.ndarray, np.ndarray]:
    """The grid of normal angles and its (cos, sin): (samples,), (2, samples); read-only, cached."""
    grid = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    cs = np.stack([np.cos(grid), np.sin(grid)])
    grid.setflags(write=False)
    cs.setflags(write=False)
    return grid, cs


def _grid_values(W: np.ndarray, samples: int) -> tuple[np.ndarray, float, np.ndarray]:
    """Both bitangent functions of every pair on the grid: (grid, step, F), F (2, k, samples) with
    the outer function in F[0] and the inner one in F[1]."""
    grid, cs = _grid(samples)
    k = W.shape[1]
    L = (W[:10].reshape(2, 5 * k).T @ cs).reshape(5, k, samples)
    U, V = L[0:2], L[2:4]
    r = np.sqrt(U * U + V * V)
    d = L[4] + r[0]
    F = np.empty((2, k, samples))
    np.subtract(d, r[1], out=F[0])
    np.add(d, r[1], out=F[1])
    return grid, grid[1] - grid[0], F


def _values(W: np.ndarray, x: np.ndarray, deriv: bool = False):
    """f = D + r1 + s r2 at angles x (m,) for brackets with table W (14, m); with deriv, (f, f')."""
    ca, sa = np.cos(x), np.sin(x)
    L = W[_P] * ca + W[_Q] * sa
    U, V = L[0:2], L[2:4]
    r = np.sqrt(U * U + V * V)
    s = W[_S]
    f = L[4] + r[0] + s * r[1]
    if not deriv:
        return f
    dr = W[_KAPPA] * U * V / r
    return f, W[9] * ca - W[4] * sa + dr[0] + s * dr[1]


def _refine(W, lo, hi, flo, fhi, iters=60):
    """Safeguarded Newton on brackets [lo, hi] holding a sign change of f, from the secant of the
    end values flo, fhi: (m,).

    A Newton step is taken when it lands inside the bracket and is at most half the step before
    last (rtsafe's rule, Numerical Recipes 9.4), otherwise the bracket is bisected; without the
    second condition Newton can cycle between two points of a steep, strongly curved f (a thin
    ellipse's tip) with a bracket that never shrinks. The sign of f(lo) (kept in W) stays that of
    flo as lo moves: lo only ever moves to a point where f has lo's sign. A row leaves the working
    arrays at its last step, so its answer does not depend on the other rows and the late
    iterations run on the stragglers only.
    """
    x = lo + (hi - lo) * (flo / (flo - fhi))
    W[_UP] = np.where(flo >= 0, 1.0, -1.0)
    dx = dx_old = hi - lo
    out = np.empty_like(x)
    live = np.arange(len(x))
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(iters):
            if not len(live):
                return out
            fx, dfx = _values(W, x, deriv=True)
            left = fx * W[_UP] < 0  # the root is in [lo, x]
            hi = np.where(left, x, hi)
            lo = np.where(left, lo, x)
            q = fx / dfx
            newton = x - q
            # False for a nan or infinite step too
            ok = (newton >= lo) & (newton <= hi) & (np.abs(q) <= 0.5 * dx_old)
            x_new = np.where(fx == 0, x, np.where(ok, newton, 0.5 * (lo + hi)))
            dx_old, dx = dx, np.abs(x_new - x)
            # Quadratic convergence: once a step is this small the next would be below rounding
            # (x stays in its bracket, within [0, 2 pi]).
            done = dx <= 1e-11 * np.maximum(1.0, x)
            x = x_new
            if done.any():
                out[live[done]] = x[done]
                keep = np.flatnonzero(~done)
                live, x, lo, hi, dx, dx_old = (v[keep] for v in (live, x, lo, hi, dx, dx_old))
                W = np.take(W, keep, axis=1)
    out[live] = x
    return out


def _dip_brackets(W, lo, hi, sgn, M, iters=36):
    """Golden-section minimum of sgn f on [lo, hi] (brackets with table W); where it falls below 0
    there are two roots between grid points that the grid's signs did not show. Returns
    (xmin, f(xmin), dips).

    A row stops at its first value below 0, or as soon as the curvature bound |f''| <= M proves
    sgn f > 0 on its current bracket, where all its later golden-section points would lie: through
    any two points x1, x2 of [lo, hi], f(x) >= line(x) - M/2 |x - x1| |x - x2|, and the line is
    smallest at an end. Only the rows that neither dip nor clear run all ``iters`` steps.
    """
    g = (np.sqrt(5.0) - 1.0) / 2.0
    x1 = hi - g * (hi - lo)
    x2 = lo + g * (hi - lo)
    f1 = sgn * _values(W, x1)
    f2 = sgn * _values(W, x2)
    xm, fm, dips = np.empty_like(lo), np.empty_like(lo), np.zeros(len(lo), dtype=bool)
    live = np.arange(len(lo))
    with np.errstate(divide="ignore", invalid="ignore"):
        for it in range(iters + 1):
            fmin = np.minimum(f1, f2)
            dipped = fmin < 0
            slope = (f2 - f1) / (x2 - x1)
            clear = (np.minimum(f1 - slope * (x1 - lo), f2 + slope * (hi - x2))
                     > 0.5 * M * (hi - lo) ** 2)
            stop = dipped | clear if it < iters else np.ones(len(live), dtype=bool)
            if stop.any():
                at = live[stop]
                xm[at] = np.where(f1 < f2, x1, x2)[stop]
                fm[at] = (sgn * fmin)[stop]
                dips[at] = dipped[stop]
                keep = np.flatnonzero(~stop)
                if not len(keep):
                    break
                live, lo, hi, x1, x2, f1, f2, sgn, M = (
                    v[keep] for v in (live, lo, hi, x1, x2, f1, f2, sgn, M))
                W = np.take(W, keep, axis=1)
            left = f1 < f2
            # Keep [lo, x2] when f1 < f2 (new inner point left of x1), else [x1, hi].
            hi = np.where(left, x2, hi)
            lo = np.where(left, lo, x1)
            xn = np.where(left, hi - g * (hi - lo), lo + g * (hi - lo))
            fn = sgn * _values(W, xn)
            x1, x2, f1, f2 = (np.where(left, xn, x2), np.where(left, x1, xn),
                              np.where(left, fn, f2), np.where(left, f1, fn))
    return xm, fm, dips


def _lines(e1: Ellipses, e2: Ellipses, W: np.ndarray, kind, rows, lo, hi, flo, fhi) -> Bitangents:
    """The common tangents of the brackets: pair ``rows``, ``kind``, [lo, hi] with f(lo) = flo and
    f(hi) = fhi of opposite signs.

    At the root the support point of ellipse k for its normal has, in the local frame, the
    coordinates (a^2 cos psi, b^2 sin psi) / r = (a U, b V) / r, so its anomaly phi is atan2(V, U)
    (cos phi = U / r, sin phi = V / r); in the world it is c + R(theta) (a U, b V) / r, and the
    columns of R(theta) scaled by a and b are U's and V's coefficients. On an inner line ellipse
    2's normal is -n: its U2, V2 change sign.
    """
    Wr = np.take(W, rows, axis=1)
    s = _SIGN[kind]
    Wr[_S] = s
    alpha = np.mod(_refine(Wr, lo, hi, flo, fhi), 2.0 * np.pi)
    P, Q = Wr[_P], Wr[_Q]
    ca, sa = np.cos(alpha), np.sin(alpha)
    U, V = P[:2] * ca + Q[:2] * sa, P[2:4] * ca + Q[2:4] * sa
    U[1] *= -s
    V[1] *= -s
    r = np.sqrt(U * U + V * V)
    xy = np.stack([U * P[:2] + V * P[2:4], U * Q[:2] + V * Q[2:4]], axis=-1) / r[..., None]
    phi = np.arctan2(V, U)
    return Bitangents(rows.astype(int), kind.astype(int), alpha, phi[0], phi[1],
                      e1.centers[rows] + xy[0], e2.centers[rows] + xy[1])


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
    W = _forms(e1, e2)
    grid, step, F = _grid_values(W, samples)
    # A pair whose function vanishes everywhere (identical ellipses) has no isolated roots.
    amax1, amin1 = e1.semi_axes.max(axis=1), e1.semi_axes.min(axis=1)
    amax2, amin2 = e2.semi_axes.max(axis=1), e2.semi_axes.min(axis=1)
    live = (np.max(np.abs(F), axis=2) > 1e-12 * np.maximum(amax1, amax2))[..., None]
    pos = F >= 0
    nxt = np.roll(pos, -1, axis=2)
    kind, rows, cols = np.nonzero((pos != nxt) & live)
    lo = grid[cols]
    hi = lo + step
    flo, fhi = F[kind, rows, cols], F[kind, rows, (cols + 1) % samples]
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
        Wd = np.take(W, drow, axis=1)
        Wd[_S] = _SIGN[dkind]
        xm, fm, dips = _dip_brackets(Wd, grid[dcol], grid[dcol] + step, sgn, M[drow])
        if dips.any():
            k, r, c, x, y = dkind[dips], drow[dips], dcol[dips], xm[dips], fm[dips]
            # Two brackets each: [grid point, xm] and [xm, next grid point].
            kind = np.concatenate([kind, k, k])
            rows = np.concatenate([rows, r, r])
            lo = np.concatenate([lo, grid[c], x])
            hi = np.concatenate([hi, x, grid[c] + step])
            flo = np.concatenate([flo, F[k, r, c], y])
            fhi = np.concatenate([fhi, y, F[k, r, (c + 1) % samples]])
            order = np.argsort(kind, kind="stable")  # outer lines first
            kind, rows, lo, hi, flo, fhi = (v[order] for v in (kind, rows, lo, hi, flo, fhi))
    return _lines(e1, e2, W, kind, rows, lo, hi, flo, fhi)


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
    W = _forms(e1, e2)
    grid, step, F = _grid_values(W, samples)
    pos = F >= 0
    change = pos != np.roll(pos, -1, axis=2)
    kind, rows, cols = np.nonzero(change)
    bt = _lines(e1, e2, W, kind, rows, grid[cols], grid[cols] + step, F[kind, rows, cols],
                F[kind, rows, (cols + 1) % samples])
    return bt, np.all(np.count_nonzero(change, axis=2) == 2, axis=0)
