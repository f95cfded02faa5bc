"""The exact shortest path among the covers: a tangent visibility graph (bitangents and elliptic arcs), lazy A* or Dijkstra.

Why this graph holds the optimum. The free space is the bounds box minus the union of the
(convex, smooth) covers. A shortest path is straight wherever it is off the obstacles, and
it can only bend on the convex side of a cover's boundary: the free space has no reflex
corner anywhere (where two covers cross, or a cover crosses a wall of the box, the free
region near the corner lies in a half-plane, so its angle is below 180 degrees and no
shortest path bends there). So an optimal path is a chain of segments tangent to the covers
(from the start, to the goal, or common tangents of two covers) joined by arcs of cover
boundaries, and every segment between points of the box stays in the box because the box is
convex. The graph's nodes are those tangent points (start, goal, up to 4 bitangents per pair
of covers), its edges the tangent segments that enter no cover and the boundary arcs between
consecutive nodes of one cover that stay out of every other cover and inside the box. Any
path in the graph is free, and the optimum is one of them, so Dijkstra's answer is exact up to
floating point. (Corner points where a cover meets a wall are therefore not needed as nodes.)

The length reported is to the goal *disk* (where the harness counts the goal as reached).
When no cover meets the disk it is the length to the goal point minus the goal radius r:
for any point q of the disk, d(s, g) <= d(s, q) + |q - g| <= d(s, q) + r because the segment
q -> g lies in the (free, convex) disk; and the optimal path to g, cut where it first enters the
disk, is no longer than d(s, g) - r. When covers do cut into the disk that argument fails, and
the graph gets a virtual disk node instead: a shortest path to the free part of the disk first
meets the goal circle either radially (first-order optimality on a smooth part of the circle),
i.e. on the line from the goal through a goal tangent point (or the start), or at a *corner*
where a cover's boundary crosses the circle, reached along that cover's arc or by a segment
tangent to a cover (the corner is then treated like another goal); where the disk sticks out of
the box, the points where the circle meets a wall are corners too. Both kinds of endpoint join
the disk node by zero-weight, one-way edges, so the answer is exact in both cases
(``trace["disk_entry"]`` says which one the optimum used).

Two searches over that graph (parameter ``search``):

* ``full_graph`` (the method before issue 17): all O(n^2) common tangents, every segment tested
  against the covers whose bounding boxes it meets (a shapely STRtree past ``dense_limit``
  covers), then Dijkstra. About n^2.2; a world with more than ``max_pairs`` pairs of covers is
  refused up front (status ``error``), which bounds the memory the O(n^2) graph can take.
* ``lazy_astar``: A* from the start with the Euclidean distance to the goal disk as heuristic,
  over the same graph generated only where the search goes. The point part (start, goal, disk
  entries, corners and their tangents) is built first; a cover is *opened* when the search
  settles its first node, and only then are its common tangents computed, tested and its arcs
  laid. Which covers an opened cover (or a point) can see is bounded exactly by ``_Sight``: from
  its nearest covers (shrunk by the clearance tolerance, as the segment test shrinks them) and
  the walls it gets, per direction of the cover's tangent lines, an upper bound on how far a ray
  along that line can run free; a cover farther than that in every direction from which a
  tangent could reach it cannot be joined by a free segment and is skipped. A free common
  tangent of two covers is thus found by whichever of them is opened first, so every cover's
  node set, and its arcs, are those of the full graph when it is opened. Segment tests go to the
  exact test (``_pair_enters``) only for the covers whose bounding circle the segment meets.
  Memory is O(what the search touched), and the deadline is checked between bounded steps.
  With ``taut`` the search runs over states (node, sense) and drops the turns no shortest path
  takes (a wrong-way arc or tangent at a cover: ``_taut_astar``); same graph, same answer.
* ``auto`` (the default): ``lazy_astar`` from ``AUTO_LAZY_FROM`` covers, ``full_graph`` below.

Both give the same answer to 1e-9 (tests/test_optimal.py compares them on every bundled world,
the generated kinds and the test worlds); reports/scaling/ has their cost growth side by side.
Either search is exact or nothing: past ``budget`` the planner stops with status ``timeout``.
Parameters are range-checked (``PARAM_RANGES``).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

# bench.freespace (shapely) with the module, not in the first plan(): a worker imports a planner's
# module before any run's clock starts, so no run's planning time holds the import (some 40 ms)
from bench import freespace, geometry, tangents
from bench.geometry import Ellipses
from bench.metrics import collision_tol
from bench.planner import ParamError, PlanResult
from bench.world import World

__all__ = ["OptimalPlanner", "TangentGraph", "build_graph", "shortest_path"]

SEGMENT, ARC, SINK = 0, 1, 2


class OutOfBudget(Exception):
    """Raised by a deadline check inside :func:`build_graph`; ``stage`` says where it stopped."""

    def __init__(self, stage: str):
        super().__init__(stage)
        self.stage = stage


def deadline_check(deadline: float):
    """A callable ``check(stage)`` that raises :class:`OutOfBudget` (naming ``stage``) once
    ``time.perf_counter()`` passes ``deadline``."""

    def check(stage: str = "") -> None:
        if time.perf_counter() > deadline:
            raise OutOfBudget(stage)

    return check


def _staged(check, stage: str):
    """``check`` bound to one stage's name, for the chunked loops (None stays None)."""
    return None if check is None else (lambda: check(stage))


def segments_free(p0: np.ndarray, p1: np.ndarray, covers: Ellipses, tol: float,
                  dense_limit: int = 40, check=None) -> np.ndarray:
    """Whether each segment p0[k] -> p1[k] stays out of every cover's interior (shrunk by ``tol``): (k,).

    In a cover's unit-circle frame the segment stays a segment; it enters the (shrunk) disc iff its
    point closest to the centre is inside. A segment tangent to a cover only touches it.
    """
    k, n = len(p0), len(covers)
    free = np.ones(k, dtype=bool)
    if n == 0 or k == 0:
        return free
    if n <= dense_limit:
        step = max(1, 400_000 // n)
        for s in range(0, k, step):
            if check is not None:
                check()
            rows = np.repeat(np.arange(s, min(k, s + step)), n)
            cols = np.tile(np.arange(n), len(rows) // n)
            hit = _pair_enters(p0[rows], p1[rows], covers, cols, tol)
            free[s:s + step] &= ~hit.reshape(-1, n).any(axis=1)
        return free
    import shapely

    boxes = covers.bounding_boxes()
    tree = shapely.STRtree(shapely.box(boxes[:, 0], boxes[:, 1], boxes[:, 2], boxes[:, 3]))
    step = 20_000  # small chunks: the deadline is checked between them
    for s in range(0, k, step):
        if check is not None:
            check()
        a, b = p0[s:s + step], p1[s:s + step]
        lines = shapely.linestrings(np.stack([a, b], axis=1))
        rows, cols = tree.query(lines, predicate="intersects")
        if len(rows) == 0:
            continue
        hit = _pair_enters(a[rows], b[rows], covers, cols, tol)
        blocked = np.zeros(len(a), dtype=bool)
        blocked[rows[hit]] = True
        free[s:s + step] &= ~blocked
    return free


def _pair_enters(p0: np.ndarray, p1: np.ndarray, covers: Ellipses, idx: np.ndarray, tol: float) -> np.ndarray:
    c = covers.centers[idx]
    ab = covers.semi_axes[idx]
    cs, sn = np.cos(covers.angles[idx]), np.sin(covers.angles[idx])

    def unit(p):
        d = p - c
        return np.stack([(d[:, 0] * cs + d[:, 1] * sn) / ab[:, 0], (-d[:, 0] * sn + d[:, 1] * cs) / ab[:, 1]], axis=1)

    u0, u1 = unit(p0), unit(p1)
    d = u1 - u0
    dd = np.einsum("kj,kj->k", d, d)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(dd > 0, np.clip(-np.einsum("kj,kj->k", u0, d) / dd, 0.0, 1.0), 0.0)
    q = u0 + t[:, None] * d
    shrink = np.clip(1.0 - tol / ab.min(axis=1), 0.0, None)
    return np.einsum("kj,kj->k", q, q) < shrink * shrink


class TangentGraph:
    """The tangent visibility graph of a world: node positions, their covers and anomalies, edges.

    Node 0 is the start, node 1 the goal point, node 2 the virtual goal-disk node (cover -1 for
    all three). ``edges`` holds (u, v, weight, kind, cover, phi_u, dphi): segments have kind
    SEGMENT; an arc (kind ARC) runs on ``cover`` from anomaly phi_u at u through the signed turn
    dphi in the unit-circle frame to v; SINK edges (weight 0, one-way) lead into the disk node.
    """

    def __init__(self, pos, cover, phi, edges):
        self.pos = pos
        self.cover = cover
        self.phi = phi
        self.u, self.v, self.w, self.kind, self.arc_cover, self.arc_phi, self.arc_dphi = edges

    @property
    def n_nodes(self) -> int:
        return len(self.pos)

    @property
    def n_edges(self) -> int:
        return len(self.u)


class _Candidates:
    """Candidate nodes (position, cover, anomaly) and candidate segments between them."""

    def __init__(self):
        self.pts, self.cov, self.phi, self.a, self.b = [], [], [], [], []
        self.n = 0

    def add_points(self, p, cover, phi) -> np.ndarray:
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        self.pts.append(p)
        self.cov.append(np.broadcast_to(np.asarray(cover, dtype=int), (len(p),)))
        self.phi.append(np.broadcast_to(np.asarray(phi, dtype=float), (len(p),)))
        idx = self.n + np.arange(len(p))
        self.n += len(p)
        return idx

    def add_segments(self, a, b) -> None:
        a, b = np.broadcast_arrays(np.asarray(a, dtype=int), np.asarray(b, dtype=int))
        self.a.append(a.ravel())
        self.b.append(b.ravel())

    def add_tangents_from(self, node: int, point: np.ndarray, covers: Ellipses) -> None:
        """The tangent points from ``point`` on every cover, joined to ``node`` by candidate segments."""
        ph = tangents.tangent_anomalies(point, covers)  # (n, 2), nan inside
        ok = np.isfinite(ph).all(axis=1)
        idx = np.nonzero(ok)[0]
        e = covers.take(idx)
        for side in (0, 1):
            t = self.add_points(_boundary_points(e, ph[ok, side]), idx, ph[ok, side])
            self.add_segments(np.full(len(t), node), t)

    def arrays(self):
        cat = np.concatenate
        return (cat(self.pts), cat(self.cov).astype(int), np.mod(cat(self.phi), 2.0 * np.pi),
                cat(self.a).astype(int) if self.a else np.zeros(0, int),
                cat(self.b).astype(int) if self.b else np.zeros(0, int))


def build_graph(world: World, samples: int = 32, tol: float | None = None, dense_limit: int = 40,
                check=None) -> TangentGraph:
    """The tangent visibility graph of ``world`` (see the module docstring for why it holds the optimum).

    ``tol`` (world units) is how far a segment or arc may graze a cover and still count as free;
    None: ``OptimalPlanner.defaults["clearance_tol"]`` of the world's scale. ``check``, when given,
    is called between stages and chunks (a deadline that raises :class:`OutOfBudget`).

    Node 0 is the start, node 1 the goal point and node 2 a virtual *disk* node: every way of first
    reaching the goal disk ends in it through a zero-weight edge (kind SINK). A shortest path to
    the disk arrives on its circle either radially (along a line through the goal, from the start
    or from a tangent point of a line through the goal: the *radial points*) or at a point where
    a cover's boundary crosses the circle (a *corner*, reached along that cover's arc or by a
    segment tangent to some cover, as from the goal). When no cover meets the disk there are no
    corners and the disk distance is the goal distance minus the radius.
    """
    if tol is None:
        tol = OptimalPlanner.defaults["clearance_tol"] * world.scale
    covers = world.covers
    n = len(covers)
    s = np.asarray(world.start[:2], dtype=float)
    g = np.asarray(world.goal, dtype=float)
    r = float(world.goal_radius)
    cand = _Candidates()
    cand.add_points(np.stack([s, g, g]), -1, 0.0)  # start, goal, disk (virtual)
    cand.add_segments(0, 1)
    sink_from = []

    def radial(node_idx, points):
        # From each point outside the disk, the segment towards the goal up to the circle.
        d = points - g
        dist = np.hypot(d[:, 0], d[:, 1])
        out = dist > r
        q = g + d[out] * (r / dist[out])[:, None]
        qi = cand.add_points(q, -1, 0.0)
        cand.add_segments(node_idx[out], qi)
        sink_from.append(qi)

    radial(np.array([0]), s[None, :])
    corners = np.zeros(0, dtype=int)
    if n:
        cand.add_tangents_from(0, s, covers)
        first_goal_tangent = cand.n
        cand.add_tangents_from(1, g, covers)
        gt = np.arange(first_goal_tangent, cand.n)
        radial(gt, np.concatenate(cand.pts)[gt])
        # Corners: the goal circle crossing a cover's boundary.
        near = np.nonzero(geometry.signed_distance(g[None, :], covers)[0] < r)[0]
        if len(near):
            circle = Ellipses.from_arrays(np.repeat(g[None, :], len(near), 0), np.full((len(near), 2), r),
                                          np.zeros(len(near)))
            cross = tangents.boundary_crossings(covers.take(near), circle)
            for i, phis in zip(near, cross):
                if len(phis) == 0:
                    continue
                e = covers.take(np.full(len(phis), i))
                ci = cand.add_points(_boundary_points(e, phis), i, phis)
                corners = np.concatenate([corners, ci])
            # Where the circle leaves the box, the disk's free part also has corners on the walls:
            # needed only here, since with a free disk the radial entry always wins.
            circle1 = circle.take(0)
            x0, y0, x1, y1 = world.bounds
            for axis, val in ((0, x0), (0, x1), (1, y0), (1, y1)):
                phis = tangents.wall_crossings(circle1, axis, val)[0]
                if len(phis):
                    wp = _boundary_points(circle.take(np.zeros(len(phis), dtype=int)), phis)
                    corners = np.concatenate([corners, cand.add_points(wp, -1, 0.0)])
            cpts = np.concatenate(cand.pts)[corners] if len(corners) else np.zeros((0, 2))
            for c, cp in zip(corners, cpts):
                cand.add_segments(0, c)
                cand.add_tangents_from(int(c), cp, covers)
            sink_from.append(corners)
        if n >= 2:
            ii, jj, bt = tangents.pairwise_bitangents(covers, samples=samples, check=_staged(check, "bitangents"))
            t1 = cand.add_points(bt.p1, ii[bt.pair], bt.phi1)
            t2 = cand.add_points(bt.p2, jj[bt.pair], bt.phi2)
            cand.add_segments(t1, t2)
    P, C, F, A, B = cand.arrays()
    # Every candidate point must lie in the box (the segments between two of them then do too).
    okp = geometry.in_bounds(P, world.bounds, tol=tol)
    keep = okp[A] & okp[B]
    A, B = A[keep], B[keep]
    free = segments_free(P[A], P[B], covers, tol, dense_limit, _staged(check, "segment tests"))
    A, B = A[free], B[free]
    # Keep the points some free segment uses, start, goal and disk, and the free corners (a corner
    # may be reached along its cover's arc alone).
    used = np.zeros(len(P), dtype=bool)
    used[:3] = True
    used[A] = True
    used[B] = True
    if len(corners):
        cp = P[corners]
        ok = okp[corners] & ~geometry.any_inside(cp, covers, tol=tol)
        used[corners[ok]] = True
    remap = np.cumsum(used) - 1
    sinks = np.concatenate(sink_from) if sink_from else np.zeros(0, int)
    sinks = remap[sinks[used[sinks]]]
    P, C, F = P[used], C[used], F[used]
    A, B = remap[A], remap[B]
    seg_w = np.hypot(*(P[B] - P[A]).T)
    arcs = _arcs(world, P, C, F, tol, _staged(check, "arcs"))
    k, m, z = len(A), len(arcs[0]), len(sinks)
    edges = (
        np.concatenate([A, arcs[0], sinks]).astype(int),
        np.concatenate([B, arcs[1], np.full(z, 2)]).astype(int),
        np.concatenate([seg_w, arcs[2], np.zeros(z)]),
        np.concatenate([np.full(k, SEGMENT), np.full(m, ARC), np.full(z, SINK)]).astype(int),
        np.concatenate([np.full(k, -1), arcs[3], np.full(z, -1)]).astype(int),
        np.concatenate([np.zeros(k), arcs[4], np.zeros(z)]),
        np.concatenate([np.zeros(k), arcs[5], np.zeros(z)]),
    )
    return TangentGraph(P, C, F, edges)


def _boundary_points(e: Ellipses, phi: np.ndarray) -> np.ndarray:
    a, b = e.semi_axes[:, 0], e.semi_axes[:, 1]
    lx, ly = a * np.cos(phi), b * np.sin(phi)
    c, s = e.cos, e.sin
    return np.stack([e.centers[:, 0] + lx * c - ly * s, e.centers[:, 1] + lx * s + ly * c], axis=1)


def _arcs(world: World, P, C, F, tol, check=None):
    """Boundary arcs between consecutive nodes of each cover that stay free and in the box.

    The boundary of cover i is cut at its crossings with every other cover (exact, from a quartic)
    and with the walls (closed form); each piece between cuts is wholly inside or outside, so its
    midpoint decides. An arc between consecutive nodes is free iff all its pieces are.
    """
    covers = world.covers
    n = len(covers)
    out = [[] for _ in range(6)]
    if n == 0:
        return [np.zeros(0) for _ in range(6)]
    boxes = covers.bounding_boxes()
    order = np.lexsort((F, C))
    Cs = C[order]
    starts = np.searchsorted(Cs, np.arange(n), side="left")
    ends = np.searchsorted(Cs, np.arange(n), side="right")
    for i in range(n):
        if check is not None and i % 64 == 0:
            check()
        nodes = order[starts[i]:ends[i]]
        if len(nodes) < 2:
            continue
        # Other covers whose boxes overlap this one's: the only ones its boundary can cross.
        bi = boxes[i]
        near = np.nonzero((boxes[:, 0] <= bi[2]) & (boxes[:, 2] >= bi[0]) & (boxes[:, 1] <= bi[3])
                          & (boxes[:, 3] >= bi[1]))[0]
        for lst, val in zip(out, _cover_arcs(world, i, nodes, F, near[near != i], tol)):
            lst.append(val)
    return [np.concatenate(lst) if lst else np.zeros(0) for lst in out]


def _cover_arcs(world: World, i: int, nodes: np.ndarray, F: np.ndarray, near: np.ndarray, tol: float):
    """The free arcs of cover ``i`` between consecutive ``nodes`` (sorted by anomaly ``F[nodes]``):
    (u, v, length, cover, phi_u, dphi). ``near``: the other covers whose boxes overlap cover i's."""
    covers = world.covers
    x0, y0, x1, y1 = world.bounds
    m = len(nodes)
    ei = covers.take(i)
    cuts = [np.zeros(0)]
    if len(near):
        cuts += tangents.boundary_crossings(covers.take(np.full(len(near), i)), covers.take(near))
    for axis, val in ((0, x0), (0, x1), (1, y0), (1, y1)):
        cuts += tangents.wall_crossings(ei, axis, val)
    cut = np.concatenate(cuts)
    ph = F[nodes]
    vals = np.concatenate([ph, cut])
    is_node = np.concatenate([np.ones(m, dtype=bool), np.zeros(len(cut), dtype=bool)])
    o = np.lexsort((~is_node, vals))
    vals, is_node = vals[o], is_node[o]
    nxt = np.concatenate([vals[1:], vals[:1] + 2 * np.pi])
    mid = 0.5 * (vals + nxt)
    mp = _boundary_points(covers.take(np.zeros(len(mid), dtype=int) + i), mid)
    bad = ~geometry.in_bounds(mp, world.bounds, tol=0.0)
    if len(near):
        bad |= geometry.inside(mp, covers.take(near), tol=tol).any(axis=1)
    # Piece t belongs to the arc that starts at the last node at or before it (cyclically).
    arc_of = (np.cumsum(is_node) - 1) % m
    blocked = np.zeros(m, dtype=bool)
    np.logical_or.at(blocked, arc_of, bad)
    k = np.nonzero(~blocked)[0]
    u = nodes[k]
    v = nodes[(k + 1) % m]
    dphi = np.mod(F[v] - F[u], 2 * np.pi)
    e = covers.take(np.full(len(k), i))
    w = tangents.arc_length(e, F[u], F[u] + dphi)
    return u, v, w, np.full(len(k), i), F[u], dphi


def shortest_path(graph: TangentGraph):
    """Dijkstra from the start (node 0).

    Returns (distance to the goal point, distance to the goal disk, node sequence from the start to
    the last real node before the disk node or None, edge lookup (u, v) -> (edge id, reversed)).
    Segments and arcs are undirected; disk (SINK) edges only lead in, so that the disk is never a
    shortcut between two points of the circle.
    """
    u, v, w = graph.u, graph.v, graph.w
    two = graph.kind != SINK
    ids = np.arange(len(u))
    uu = np.concatenate([u, v[two]])
    vv = np.concatenate([v, u[two]])
    ww = np.concatenate([w, w[two]])
    eid = np.concatenate([ids, ids[two]])
    rev = np.concatenate([np.zeros(len(u), dtype=bool), np.ones(int(two.sum()), dtype=bool)])
    # Parallel edges (the two arcs around a cover, a segment and an arc): keep the shortest.
    o = np.lexsort((ww, vv, uu))
    uu, vv, ww, eid, rev = uu[o], vv[o], ww[o], eid[o], rev[o]
    first = np.r_[True, (uu[1:] != uu[:-1]) | (vv[1:] != vv[:-1])]
    uu, vv, ww, eid, rev = uu[first], vv[first], ww[first], eid[first], rev[first]
    # scipy drops explicit zeros as non-edges; a zero-length edge (start on a cover boundary,
    # coincident tangent points, the disk edges) must stay an edge: the tiny weight changes nothing.
    mat = csr_matrix((np.maximum(ww, 1e-300), (uu, vv)), shape=(graph.n_nodes, graph.n_nodes))
    dist, pred = dijkstra(mat, directed=True, indices=0, return_predecessors=True)
    lookup = {(int(a), int(b)): (int(e), bool(r)) for a, b, e, r in zip(uu, vv, eid, rev)}
    d_goal, d_disk = float(dist[1]), float(dist[2])
    if not np.isfinite(d_disk):
        return d_goal, d_disk, None, lookup
    seq = [int(pred[2])]
    while seq[-1] != 0:
        seq.append(int(pred[seq[-1]]))
    return d_goal, d_disk, seq[::-1], lookup


def _discretise_arc(e: Ellipses, phi0: float, dphi: float, tol: float, exact: float) -> np.ndarray:
    """Tangent-chord polyline of the arc phi0 -> phi0 + dphi, uniform in the normal angle so that the
    relative excess, about (turn per piece)^2 / 12, is at most ``tol`` on every piece."""
    if abs(dphi) < 1e-15:  # coincident nodes
        return tangents.circumscribed_arc(e, np.array([phi0, phi0]))
    al = tangents.normal_angle(e.take([0, 0]), np.array([phi0, phi0 + dphi]))
    turn = abs(al[1] - al[0])
    pieces = max(1, math.ceil(turn / math.sqrt(12.0 * tol)))
    # Anomaly steps under 1 rad keep every chord vertex near the ellipse, whatever the tolerance.
    uniform_phi = phi0 + np.linspace(0.0, dphi, math.ceil(abs(dphi)) + 1)
    while True:
        alphas = np.linspace(al[0], al[1], pieces + 1)
        phis = tangents.anomaly_of_normal(e.take(np.zeros(pieces + 1, dtype=int)), alphas)
        phis[0], phis[-1] = phi0, phi0 + dphi
        phis = np.unique(np.concatenate([phis, uniform_phi]))
        if dphi < 0:
            phis = phis[::-1]
        poly = tangents.circumscribed_arc(e, phis)
        if geometry.path_length(poly) <= exact * (1.0 + tol) or pieces > 1 << 20:
            return poly
        pieces *= 2


MAX_BOUND_SLACK = 4.0  # past this slack (a bound of 5 straight distances), a round without a bound

# Sane limits of each parameter: beyond them the graph's memory or rounding is not controlled
# (issue 14: bitangent_samples=10^8 grew to 19.8 GB).
PARAM_RANGES: dict[str, tuple[float, float]] = {
    "arc_tolerance": (1e-12, 1e-2),
    "bitangent_samples": (8, 4096),
    "bound_slack": (0.0, MAX_BOUND_SLACK),
    "clearance_tol": (0.0, 1e-6),
    "dense_limit": (1, 100_000),
    "max_pairs": (1, 50_000_000),
}


SEARCHES = ("auto", "lazy_astar", "full_graph")
AUTO_LAZY_FROM = 100  # covers


class OptimalPlanner:
    """Exact shortest path among the covers (the reference for the optimality ratio)."""

    name: ClassVar[str] = "optimal"
    description: ClassVar[str] = ("exact shortest path: tangent visibility graph of the covers "
                                  "(bitangents + elliptic arcs), lazy A* or Dijkstra")
    stochastic: ClassVar[bool] = False
    complete: ClassVar[bool] = True  # exact: its no_solution proves the goal unreachable
    version: ClassVar[str] = "2.2"
    # Prove unreachability with bench.freespace before building the graph; False only to compare
    # the search's own answer with the proof (tests/test_freespace.py).
    prove_unreachable: ClassVar[bool] = True
    defaults: ClassVar[Mapping[str, Any]] = {
        # Relative excess of the emitted tangent-chord polyline over each exact arc (the reported
        # optimal_length is exact; only the drawn path is longer, by at most this fraction).
        "arc_tolerance": 1e-6,
        # Grid on the normal angle that brackets the roots of the bitangent equations.
        "bitangent_samples": 32,
        # The lazy search's first length bound, as a fraction of the straight distance D to the goal
        # disk: round k leaves out what only paths longer than D (1 + bound_slack 4^k) could use, and
        # the first round that finds a path within its bound has the optimum (lazy_shortest_path).
        # Speed only: every value gives the same answer; 0: no bound. Chosen by
        # tools/tune_bound_slack.py on worlds other than the scaling and bundled ones
        # (docs/data/bound_slack.csv).
        "bound_slack": 0.003,
        # A segment or arc may graze a cover by this fraction of the world's scale (its bounds
        # diagonal) and still count as free.
        "clearance_tol": 2e-11,
        # Past this many covers, segment tests are paired with covers through an STRtree.
        "dense_limit": 40,
        # "lazy_astar": A* that generates the graph only where it searches; "full_graph": the whole
        # graph, then Dijkstra (the previous method); "auto": the lazy search past AUTO_LAZY_FROM
        # covers, where it wins (below, the one vectorised pass of the full graph is faster: on the
        # standard suite's 69-cover mazes 0.19 s against 0.47 s, on model4 11 against 15 ms).
        "search": "auto",
        # The lazy search prunes the turns no shortest path takes (a wrong-way arc or tangent at a
        # cover, _taut_astar); the same answer either way. search=full_graph ignores it. Off: it
        # relaxes a fifth to a half of the edges but opens about the same covers, which are the cost
        # (CPU 0.93-1.18 of the untaut search's, geometric mean 1.03 on 14 worlds; README).
        "taut": False,
        # search=full_graph refuses worlds with more pairs of covers than this (status error): its
        # graph holds up to 4 bitangents per pair, about 0.5 kB per pair at its peak.
        "max_pairs": 500_000,
    }
    # checked wherever a parameter is set (bench.planner.resolve_params): the bitangent grid's
    # size bounds the memory (1e8 samples grew to 19.8 GB), the arc tolerance is a fraction
    ranges: ClassVar[Mapping[str, Any]] = {"arc_tolerance": (1e-12, 0.1), "bitangent_samples": (4, 4096),
                                           "bound_slack": (0.0, MAX_BOUND_SLACK),
                                           "clearance_tol": (0.0, None), "dense_limit": (1, 10**6),
                                           "search": SEARCHES, "taut": (False, True)}

    def __init__(self, **params: Any) -> None:
        self.params = {**self.defaults, **params}
        for key, (lo, hi) in PARAM_RANGES.items():
            v = self.params[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (lo <= v <= hi):
                raise ParamError(f"optimal.{key}: expected a number in [{lo:g}, {hi:g}], got {v!r}")
        if not isinstance(self.params["taut"], bool):
            raise ParamError(f"optimal.taut: expected true or false, got {self.params['taut']!r}")
        if self.params["search"] not in SEARCHES:
            raise ParamError(f"optimal.search: expected one of {', '.join(SEARCHES)}, "
                             f"got {self.params['search']!r}")

    def plan(self, world: World, seed: int, budget: float) -> PlanResult:
        t0 = time.perf_counter()
        p = self.params
        tol = float(p["clearance_tol"]) * world.scale
        start = np.asarray(world.start[:2], dtype=float)
        goal = np.asarray(world.goal, dtype=float)
        r = world.goal_radius
        if math.dist(start, goal) <= r:
            return PlanResult(start[None, :].copy(), "success", time.perf_counter() - t0,
                              {"optimal_length": 0.0, "length_to_goal_point": math.dist(start, goal),
                               "nodes": 0, "edges": 0, "goal_disk_free": True},
                              "the start is within goal_radius of the goal")
        n = len(world.covers)
        # Unreachable goals are proved from the free space's components before any graph (issue 17);
        # the proof stops undecided at the budget's end, and the plan with it.
        if self.prove_unreachable:
            proof = freespace.prove(world, tol, only_unreachable=True, deadline=t0 + float(budget))
            if proof.reachable is False:
                return PlanResult(start[None, :].copy(), "no_solution", time.perf_counter() - t0,
                                  {"optimal_length": None, "length_to_goal_point": None,
                                   "proof": proof.by, "proof_rounds": proof.rounds},
                                  f"the goal is not reachable: {proof.message}", proved=True)
            if proof.by == "deadline":
                return PlanResult(start[None, :].copy(), "timeout", time.perf_counter() - t0,
                                  {"optimal_length": None, "stage": "unreachability proof"},
                                  f"budget {budget:g} s spent in the unreachability proof of {n} covers "
                                  f"({proof.message})")
        check = deadline_check(t0 + float(budget))
        stats: dict[str, Any] = {}
        search = p["search"]
        if search == "auto":
            search = "lazy_astar" if n >= AUTO_LAZY_FROM else "full_graph"
        if search == "full_graph":
            pairs = n * (n - 1) // 2
            if pairs > int(p["max_pairs"]):
                return PlanResult(start[None, :].copy(), "error", time.perf_counter() - t0,
                                  {"optimal_length": None, "pairs": pairs},
                                  f"{n} covers make {pairs} pairs, more than max_pairs={int(p['max_pairs'])}: "
                                  "the exact tangent graph would not fit in memory")
            try:
                graph = build_graph(world, int(p["bitangent_samples"]), tol, int(p["dense_limit"]), check)
                check("graph built")
            except OutOfBudget as stop:
                return PlanResult(start[None, :].copy(), "timeout", time.perf_counter() - t0,
                                  {"optimal_length": None, "stage": stop.stage},
                                  f"budget {budget:g} s spent building the tangent graph of {n} covers "
                                  f"(stopped in: {stop.stage})")
            d_goal, d_disk, seq, lookup = shortest_path(graph)
        else:
            try:
                graph, d_goal, d_disk, seq, lookup, stats = lazy_shortest_path(
                    world, int(p["bitangent_samples"]), tol, int(p["dense_limit"]), check,
                    float(p["bound_slack"]), p["taut"])
            except OutOfBudget as stop:
                return PlanResult(start[None, :].copy(), "timeout", time.perf_counter() - t0,
                                  {"optimal_length": None, "stage": stop.stage},
                                  f"budget {budget:g} s spent in the lazy A* search over the tangent graph "
                                  f"of {n} covers (stopped in: {stop.stage})")
        if len(world.covers):
            clearance = float(geometry.nearest_cover_distance(goal[None, :], world.covers)[0][0])
        else:
            clearance = math.inf
        trace: dict[str, Any] = {
            "optimal_length": d_disk if math.isfinite(d_disk) else None,
            "length_to_goal_point": d_goal if math.isfinite(d_goal) else None,
            "nodes": graph.n_nodes, "edges": graph.n_edges,
            "goal_disk_free": bool(clearance >= r),
            "search": search,
            "taut": False,  # whether the taut search ran (the lazy search's statistics say so)
            **stats,
        }
        if seq is None:
            return PlanResult(start[None, :].copy(), "no_solution", time.perf_counter() - t0, trace,
                              "the goal is not reachable: no free path in the tangent visibility graph",
                              proved=True)
        # How the optimum first reaches the disk: radially (along a line through the goal), at a
        # corner where a cover's boundary crosses the goal circle, or where the circle meets a wall.
        last = seq[-1]
        on_circle = abs(math.dist(graph.pos[last], goal) - r) <= 1e-9 * r
        trace["disk_entry"] = ("corner" if graph.cover[last] >= 0 else
                               "wall" if on_circle and not _on_radial(graph, seq, goal) else "radial")
        path = self._polyline(world, graph, seq, lookup, float(p["arc_tolerance"]))
        # The optimal path meets the disk only at its end; the cut guards against rounding.
        path, _ = _truncate_at_disk(path, goal, r)
        path[0] = start
        trace["polyline_length"] = geometry.path_length(path)
        return PlanResult(path, "success", time.perf_counter() - t0, trace, "")

    def _polyline(self, world, graph, seq, lookup, arc_tol) -> np.ndarray:
        pieces = [graph.pos[seq[0]][None, :]]
        boxes = None
        for a, b in itertools.pairwise(seq):
            e, rev = lookup[(a, b)]
            if graph.kind[e] == SEGMENT:
                pieces.append(graph.pos[b][None, :])
                continue
            i = int(graph.arc_cover[e])
            phi0, dphi = float(graph.arc_phi[e]), float(graph.arc_dphi[e])
            if rev:
                phi0, dphi = phi0 + dphi, -dphi
            ell = world.covers.take(i)
            exact = float(graph.w[e])
            poly = _discretise_arc(ell, phi0, dphi, arc_tol, exact)
            if boxes is None:
                boxes = world.covers.bounding_boxes()
            poly = _clear_arc(world, i, ell, phi0, dphi, poly, arc_tol, exact, boxes)
            poly[0], poly[-1] = graph.pos[a], graph.pos[b]
            pieces.append(poly[1:])
        return np.concatenate(pieces)


def _clear_arc(world, i, ell, phi0, dphi, poly, arc_tol, exact, boxes=None):
    """The tangent chords stand off the arc by about b (turn/2)^2 / 2; where that meets another cover
    or a wall within the harness's collision tolerance, refine until it does not.

    Only the other covers whose bounding boxes (``boxes``: world.covers.bounding_boxes()) meet the
    polyline's, grown by the tolerance, can be met: they alone are tested (testing all covers for
    every arc made drawing the path O(arcs x covers): a quarter of the plan at 10^4 covers)."""
    if boxes is None:
        boxes = world.covers.bounding_boxes()
    pad = 0.5 * collision_tol(world)
    tol = arc_tol
    for _ in range(12):
        ok = geometry.polyline_in_bounds(poly, world.bounds, tol=pad)
        if ok and len(world.covers) > 1:
            lo, hi = poly.min(axis=0) - pad, poly.max(axis=0) + pad
            near = np.nonzero((boxes[:, 0] <= hi[0]) & (boxes[:, 2] >= lo[0]) & (boxes[:, 1] <= hi[1])
                              & (boxes[:, 3] >= lo[1]))[0]
            near = near[near != i]
            if len(near):
                ok = geometry.first_collision(poly, world.covers.take(near), tol=pad) is None
        if ok:
            return poly
        tol /= 4.0
        poly = _discretise_arc(ell, phi0, dphi, tol, exact)
    return poly


def _on_radial(graph: TangentGraph, seq, goal) -> bool:
    """Whether the last segment of the node sequence runs straight at the goal."""
    if len(seq) < 2:
        return True
    a, b = graph.pos[seq[-2]], graph.pos[seq[-1]]
    u, v = b - a, goal - a
    return abs(u[0] * v[1] - u[1] * v[0]) <= 1e-9 * float(np.hypot(*u) * np.hypot(*v))


def _truncate_at_disk(path: np.ndarray, goal: np.ndarray, r: float):
    """The path cut where it first reaches the closed goal disk (its end lies on the circle, within
    rounding), and the cut path's length."""
    if len(path) < 2:
        return path.copy(), 0.0
    a, b = path[:-1], path[1:]
    dv, f = b - a, a - goal
    A = np.einsum("kj,kj->k", dv, dv)
    B = 2 * np.einsum("kj,kj->k", f, dv)
    Cq = np.einsum("kj,kj->k", f, f) - (r * (1 + 1e-12)) ** 2
    disc = B * B - 4 * A * Cq
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(Cq <= 0, 0.0, (-B - np.sqrt(np.clip(disc, 0, None))) / (2 * A))
    hit = (disc >= 0) & (t >= 0) & (t <= 1) | (Cq <= 0)
    if not hit.any():
        return path.copy(), geometry.path_length(path)
    k = int(np.argmax(hit))
    q = a[k] + t[k] * dv[k]
    # Land a hair inside so that the harness's closed-disk test holds despite rounding.
    q = goal + (q - goal) * min(1.0, (r * (1 - 1e-12)) / max(float(np.hypot(*(q - goal))), 1e-300))
    out = np.concatenate([path[:k + 1], q[None, :]])
    return out, geometry.path_length(out)


# ----------------------------------------------------------------------------- the lazy A* search
#
# The same graph as build_graph's, explored from the start and generated only where the search
# goes. A cover is *opened* when the search first settles one of its nodes: then (and only then)
# its common tangents with the covers that can see it are computed, tested, and its free arcs are
# laid between its nodes. A free common tangent of covers i and j is found by whichever of the
# two is opened first (the other one's visibility bound admits it too, see _CoverSight), so every
# node of a cover exists when the cover is opened and its arcs are those of the full graph.
#
# A round with a length bound U (lazy_shortest_path, bound_slack) builds the same graph less what only
# paths longer than U can use: covers whose bounding circle lies outside the ellipse
# |s - p| + |p - g| - r <= U, pairs of covers and tangent segments whose straight-line lower bound
# (start -> one end, the segment or the gap between the covers, the other end -> the disk, either way)
# exceeds U, and nodes whose distance plus heuristic exceeds U. The rule is symmetric in the two covers
# of a pair, so a tangent is left out by both or by neither; arcs join the nodes that exist, and an arc
# over a left-out node is the sum of the two it replaces. Any path within U is therefore in the round's
# graph, and a round that finds one has the whole graph's optimum.

_FIRST_K = 128  # nearest covers the first visibility bound is built from (measured on the scaling worlds: 64 mostly needed a second round)
_FAR = 4.0  # a bound this many times the k nearest covers' reach asks for more covers first
_GRID = 64  # fixed directions added to the certificate's cuts: short pieces keep the wall bounds valid
_ROOT_EPS = 1e-9  # angles this close to a blocker's own tangent direction are not counted as blocked


def _wall_bounds(p_lo: np.ndarray, p_hi: np.ndarray, dirs: np.ndarray, bounds, tol: float) -> np.ndarray:
    """Upper bound on how far rays from a point of the box [p_lo, p_hi] (x, y ranges of where the rays
    may start) can go before leaving the world's box, for rays whose direction lies between dirs[:, 0]
    and dirs[:, 1] (unit vectors (e, 2, 2) at the two ends of each short piece of directions): (e,).

    On a piece shorter than pi a direction component positive at both ends is positive inside and its
    minimum is at an end, so the bound holds on the whole piece; + tol: a point within tol outside the
    box still counts as in."""
    x0, y0, x1, y1 = bounds
    out = np.full(len(dirs), np.inf)
    for axis, lo_side, wall in ((0, True, x0), (0, False, x1), (1, True, y0), (1, False, y1)):
        comp = dirs[:, :, axis]
        rate = np.min(-comp if lo_side else comp, axis=1)  # speed towards the wall, worst end
        room = (p_hi[axis] - wall) if lo_side else (wall - p_lo[axis])
        with np.errstate(divide="ignore", invalid="ignore"):
            d = np.where(rate > 0, (max(room, 0.0) + tol) / rate, np.inf)
        out = np.minimum(out, d)
    return out


def _tangent_wall_bounds(p_lo: np.ndarray, p_hi: np.ndarray, cuts: np.ndarray, bounds,
                         tol: float) -> list[np.ndarray]:
    """:func:`_wall_bounds` for the two families of rays along a cover's tangent lines: directions
    +t(alpha) and -t(alpha), t = (-sin alpha, cos alpha), on the pieces between consecutive ``cuts``
    (the last piece wraps to cuts[0] + 2 pi). The same bounds, from one evaluation of the sines and
    cosines: a direction's component towards a wall is, at its worse end, the min (or minus the max)
    of the two ends' sines or cosines."""
    x0, y0, x1, y1 = bounds
    nxt = np.r_[cuts[1:], cuts[0] + 2 * np.pi]
    sa, ca, sb, cb = np.sin(cuts), np.cos(cuts), np.sin(nxt), np.cos(nxt)
    smin, smax = np.minimum(sa, sb), np.maximum(sa, sb)
    cmin, cmax = np.minimum(ca, cb), np.maximum(ca, cb)
    rooms = (max(p_hi[0] - x0, 0.0) + tol, max(x1 - p_lo[0], 0.0) + tol,
             max(p_hi[1] - y0, 0.0) + tol, max(y1 - p_lo[1], 0.0) + tol)
    out = []
    # speed towards the walls x0, x1, y0, y1 at the worse end: +t has components (-sin, cos)
    for rates in ((smin, -smax, -cmax, cmin), (-smax, smin, cmin, -cmax)):
        best = np.full(len(cuts), np.inf)
        for rate, room in zip(rates, rooms):
            with np.errstate(divide="ignore", invalid="ignore"):
                best = np.minimum(best, np.where(rate > 0, room / rate, np.inf))
        out.append(best)
    return out


def _envelope(cuts: np.ndarray, lo: np.ndarray, hi: np.ndarray, weight: np.ndarray,
              walls: np.ndarray) -> np.ndarray:
    """Per direction, the min over the blockers blocking it of their bound: (e,) on the closed piece p
    combined with the cut that starts it, max(piece p, cut p), as a ``_Bound`` row.

    ``cuts`` (e,) sorted angles splitting the circle into pieces [cuts[p], cuts[p+1]); blocker m blocks
    the open arc from cuts[lo[m]] to cuts[hi[m] mod e] (hi > lo, hi - lo <= e: indices on the doubled
    circle) with bound ``weight[m]``; ``walls`` (e,) is the walls' bound on each closed piece. At a
    cut itself only blockers whose open arc contains it count (an arc's own ends only graze)."""
    e = len(cuts)
    piece = np.full(2 * e, np.inf)
    at_cut = np.full(2 * e, np.inf)
    span = hi - lo
    if len(span):
        # every (blocker, piece) pair it blocks, as flat indices: the minimum per piece wins
        off = np.arange(int(span.sum())) - np.repeat(np.cumsum(span) - span, span)
        idx = np.repeat(lo, span) + off
        w = np.repeat(weight, span)
        np.minimum.at(piece, idx, w)
        inside = off > 0  # the cuts strictly inside the open arc
        np.minimum.at(at_cut, idx[inside], w[inside])
    piece = np.minimum(np.minimum(piece[:e], piece[e:]), walls)
    at_cut = np.minimum(np.minimum(at_cut[:e], at_cut[e:]), np.minimum(walls, np.roll(walls, 1)))
    return np.stack([piece, at_cut])


class _Bound:
    """Upper bounds on the free length of rays by direction: ``rows[f]`` = (piece, at_cut) arrays of
    family f over the pieces of ``cuts``; ``shift[f]`` turns a travel direction into the family's angle."""

    def __init__(self, cuts: np.ndarray, rows: list[np.ndarray], shift: list[float]):
        self.cuts, self.rows, self.shift = cuts, rows, shift
        self.max = float(max(r.max() for r in rows))
        e = len(cuts)
        # max(piece p, cut p) on the doubled circle, with a sentinel so that reduceat may end at 2 e
        self.comb = [np.r_[np.tile(np.maximum(r[0], r[1]), 2), -np.inf] for r in rows]
        self.piece = [np.tile(r[0], 2) for r in rows]
        self.e = e

    def within(self, heading: np.ndarray, half: np.ndarray, reach: np.ndarray) -> np.ndarray:
        """Whether some ray whose travel direction is within ``half`` of ``heading`` may be free for
        ``reach`` (the least distance to the target): (k,)."""
        ok = half >= np.pi / 2  # a near target: any direction
        for f, sh in enumerate(self.shift):
            lo = np.mod(heading - half + sh, 2 * np.pi)
            a = np.searchsorted(self.cuts, lo, side="right") - 1
            a = np.where(a < 0, a + self.e, a)
            span = np.minimum(2 * half, np.pi)
            b = np.searchsorted(self.cuts, np.mod(lo + span, 2 * np.pi), side="right") - 1
            b = np.where(b < 0, b + self.e, b)
            b = np.where(b < a, b + self.e, b)
            idx = np.stack([a + 1, b + 1], axis=1).ravel()
            best = np.maximum.reduceat(self.comb[f], idx)[::2]
            best = np.where(b > a, np.maximum(best, self.piece[f][a]), self.piece[f][a])
            ok |= best >= reach
        return ok


def _arc_indices(cuts: np.ndarray, start: np.ndarray, end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices on the doubled circle of arcs from ``start`` counter-clockwise to ``end`` (both values
    present in ``cuts``, in [0, 2 pi))."""
    a = np.searchsorted(cuts, start)
    b = np.searchsorted(cuts, end)
    b = np.where(b <= a, b + len(cuts), b)
    return a, b


class _Sight:
    """Which covers a point or a cover can possibly see: an exact upper bound on the free length of
    every relevant ray, from the nearest covers (shrunk by the clearance tolerance, as the segment
    test shrinks them) and the box's walls. A cover whose distance exceeds the bound cannot be
    reached by a free segment, so only the covers within it are candidates."""

    def __init__(self, world: World, tol: float, samples: int = 32):
        from scipy.spatial import cKDTree

        self.world = world
        self.covers = world.covers
        self.tol = tol
        n = len(self.covers)
        self.rho = self.covers.semi_axes.max(axis=1) if n else np.zeros(0)
        self.rho_max = float(self.rho.max()) if n else 0.0
        amin = self.covers.semi_axes.min(axis=1) if n else np.zeros(0)
        self.shrink = np.clip(1.0 - tol / np.maximum(amin, 1e-300), 0.0, None)
        self.shrunk = Ellipses.from_arrays(self.covers.centers, self.covers.semi_axes * self.shrink[:, None],
                                           self.covers.angles) if n else self.covers
        self.tree = cKDTree(self.covers.centers) if n else None
        self.params = tangents._params(self.covers)
        # each cover's erosion that the segment test's shrinking contains (see _cover_bound)
        self.delta = tol * self.rho / np.maximum(amin, 1e-300) if n else np.zeros(0)
        self.pairs = _PairCache(self.covers, samples)
        self.grid = np.linspace(0.0, 2.0 * np.pi, _GRID, endpoint=False)
        self.first_k = _FIRST_K
        self.check = None  # the deadline, set by the search
        # the nearest covers the last bound was built from (None: all covers): the covers most
        # likely to block the segments from the same cover or point, tested first
        self.last_near: np.ndarray | None = None

    def candidates(self, center: np.ndarray, reach: float, pad: float, exclude: int = -1,
                   among: np.ndarray | None = None) -> np.ndarray:
        """Covers j with |center - c_j| - pad - rho_j <= reach (sorted indices), of ``among`` (sorted)
        if given, else of all covers."""
        if among is not None:
            idx = among
        elif self.tree is None or not math.isfinite(reach):
            idx = np.arange(len(self.covers))
        else:
            idx = np.asarray(self.tree.query_ball_point(center, reach + pad + self.rho_max), dtype=int)
        if len(idx):
            d = np.hypot(*(self.covers.centers[idx] - center).T) - pad - self.rho[idx]
            idx = np.sort(idx[d <= reach])
        return idx[idx != exclude]

    def _nearest(self, center, k: int, exclude: int = -1) -> np.ndarray:
        n = len(self.covers)
        k = min(n, k + (exclude >= 0))
        dist, idx = self.tree.query(center, k=k)
        idx, dist = np.atleast_1d(idx), np.atleast_1d(dist)
        return idx[idx != exclude], float(dist.max())

    def _grow(self, bound_of, center, pad: float, exclude: int = -1, among: np.ndarray | None = None) -> np.ndarray:
        """The candidates admitted by the bound from the k nearest covers, k growing until they are
        few compared with k (or every cover was used): the covers within the bound's largest reach,
        then those whose direction from ``center`` (within the angle their size and ``pad`` allow)
        has a ray free far enough. ``among``: only these covers are candidates (sorted indices)."""
        n = len(self.covers) - (exclude >= 0)
        if n <= self.first_k:  # a bound from all the covers would admit about all of them anyway
            idx = np.arange(len(self.covers)) if among is None else among
            self.last_near = None
            return idx[idx != exclude]
        k = min(n, self.first_k)
        while True:
            near, reach = self._nearest(center, k, exclude)
            self.last_near = near
            bound = bound_of(near)
            if among is None and k < n and bound.max > _FAR * (reach + pad):
                # some rays run past the nearest covers (blocked only by far walls): a ball that
                # large would hold a good part of the world, so first look at more covers (not
                # for a given few candidates: no ball is queried then)
                k = min(n, 2 * k)
                continue
            cand = self._admitted(bound, center, pad, self.candidates(center, bound.max, pad, exclude, among))
            if k >= n or len(cand) <= 2 * k:
                return cand
            if self.check is not None:
                self.check("visibility bound")
            k = min(n, 2 * k)

    def _admitted(self, bound, center, pad: float, cand: np.ndarray) -> np.ndarray:
        """The covers of ``cand`` that some ray the bound allows could reach: those whose direction
        from ``center`` (within the angle their size and ``pad`` allow) has a ray free far enough."""
        if not len(cand):
            return cand
        d = self.covers.centers[cand] - center
        dist = np.hypot(d[:, 0], d[:, 1])
        size = pad + self.rho[cand]
        with np.errstate(invalid="ignore", divide="ignore"):
            half = np.where(dist > size, np.arcsin(np.clip(size / dist, 0.0, 1.0)), np.pi)
        # + a relative pad so that rounding in the angle cannot drop a cover
        half = np.where(half < np.pi, half * (1 + 1e-9) + 1e-12, half)
        return cand[bound.within(np.arctan2(d[:, 1], d[:, 0]), half, dist - size)]

    def from_cover_among(self, i: int, among: np.ndarray) -> np.ndarray:
        """The covers of ``among`` (sorted) a free common tangent of cover ``i`` can reach: the sight
        bound of :meth:`from_cover`, grown until it admits few of them (a bound from any blockers is
        a bound: fewer make it looser, never wrong). For a round with a length bound, whose
        candidates are already thinned: the bound grows only when many of them pass it."""
        if len(self.covers) < 2 or not len(among):
            self.last_near = None
            return among
        c = self.covers.centers[i]
        return self._grow(lambda idx: self._cover_bound(i, idx), c, float(self.rho[i]), exclude=i, among=among)

    # -- from a point: rays in every direction
    def from_point(self, x: np.ndarray, beyond: float = 0.0) -> np.ndarray:
        """The covers a free segment from point ``x`` can reach (a superset); with ``beyond`` > 0, the
        covers a free segment from the circle of that radius about x, running radially outwards, can
        reach (blockers that come within ``beyond`` of x are not used)."""
        if not len(self.covers):
            return np.zeros(0, dtype=int)
        return self._grow(lambda idx: self._point_bound(x, idx, beyond), x, 0.0)

    def _point_bound(self, x: np.ndarray, idx: np.ndarray, beyond: float = 0.0) -> float:
        if beyond > 0.0:
            idx = idx[np.hypot(*(self.covers.centers[idx] - x).T) - self.rho[idx] > beyond]
        sh = self.shrunk.take(idx)
        ph = tangents.tangent_anomalies(x, sh)
        d = x - sh.centers
        c, s = sh.cos, sh.sin
        ur = np.hypot((d[:, 0] * c + d[:, 1] * s) / sh.semi_axes[:, 0], (-d[:, 0] * s + d[:, 1] * c) / sh.semi_axes[:, 1])
        ok = np.isfinite(ph).all(axis=1) & (ur > 1.0 + 1e-6)  # x clearly outside: a proper blocker
        idx_ok, ph = np.nonzero(ok)[0], ph[ok]
        sub = sh.take(idx_ok)
        t1 = _boundary_points(sub, ph[:, 0]) - x
        t2 = _boundary_points(sub, ph[:, 1]) - x
        tc = sub.centers - x
        base = np.arctan2(tc[:, 1], tc[:, 0])
        d1 = np.mod(np.arctan2(t1[:, 1], t1[:, 0]) - base + np.pi, 2 * np.pi) - np.pi
        d2 = np.mod(np.arctan2(t2[:, 1], t2[:, 0]) - base + np.pi, 2 * np.pi) - np.pi
        start = np.mod(base + np.minimum(d1, d2), 2 * np.pi)
        end = np.mod(base + np.maximum(d1, d2), 2 * np.pi)
        cuts = np.unique(np.concatenate([start, end, self.grid]))
        nxt = np.r_[cuts[1:], cuts[0] + 2 * np.pi]
        lo, hi = _arc_indices(cuts, start, end)
        weight = np.hypot(*tc.T) + self.rho[idx[idx_ok]]
        dirs = np.stack([np.stack([np.cos(cuts), np.sin(cuts)], axis=1),
                         np.stack([np.cos(nxt), np.sin(nxt)], axis=1)], axis=1)
        walls = _wall_bounds(x, x, dirs, self.world.bounds, self.tol)
        return _Bound(cuts, [_envelope(cuts, lo, hi, weight, walls)], [0.0])

    # -- from a cover: rays along its tangent lines, both ways
    def from_cover(self, i: int) -> np.ndarray:
        """The covers a free common tangent of cover ``i`` can reach (a superset)."""
        if len(self.covers) < 2:
            return np.zeros(0, dtype=int)
        c = self.covers.centers[i]
        return self._grow(lambda idx: self._cover_bound(i, idx), c, float(self.rho[i]), exclude=i)

    def _cover_bound(self, i: int, idx: np.ndarray) -> float:
        """Bound on the free length of the rays from the support point p(alpha) of cover i along its
        tangent line (normal alpha), both ways, over all alpha. The tangent line of i at normal alpha
        meets a blocker k iff -h_k(alpha + pi) < h_i(alpha) < h_k(alpha); that changes only at their
        common tangents, which cut the circle of alpha into pieces. For a cover disjoint from i (it
        has inner common tangents) the chord lies on one side of p(alpha) throughout a piece.

        The segment test lets a segment graze a cover by the clearance tolerance, so the blocker is
        cover k eroded by delta_k = tol a_max / a_min (support h_k - delta_k): every point at least
        delta_k inside k's boundary lies in k shrunk as the segment test shrinks it, so what meets
        the eroded cover is blocked. Its common tangents with i are those of k itself (cached per
        pair, the same lines the search joins) moved by one Newton step on h_i - h_k + delta_k and
        h_i + h_k(. + pi) - delta_k; a blocker whose lines would move by more than 1e-6 rad (nearly
        touching covers) is left out, which only loosens the bound."""
        complete, alpha = self.pairs.lines(i, idx)
        use = np.nonzero(complete)[0]
        roots = alpha[use]  # (m, 4): outer, outer, inner, inner, in i's frame
        m = len(use)
        pi_ = tuple(np.full(4 * m, v[i]) for v in self.params)  # cover i, once per line
        if m:
            pk = tuple(np.repeat(v[idx[use]], 4) for v in self.params)
            delta = np.repeat(self.delta[idx[use]], 4)
            inner = np.tile(np.array([False, False, True, True]), m)
            x = roots.ravel()
            # one step: the lines move by about delta / |g'| (~1e-12 rad), so the step's own error,
            # of the order of that squared, is far below the angles' rounding
            cn1, r1, dcn1, dr1 = tangents.support_parts(pi_, x)
            cn2, r2, dcn2, dr2 = tangents.support_parts(pk, x)
            # h_k(x + pi) = -c_k . n(x) + r_k(x): the inner function from the same evaluation
            g = np.where(inner, cn1 + r1 - cn2 + r2 - delta, cn1 + r1 - cn2 - r2 + delta)
            dg = np.where(inner, dcn1 + dr1 - dcn2 + dr2, dcn1 + dr1 - dcn2 - dr2)
            with np.errstate(divide="ignore", invalid="ignore"):
                x = x - g / dg
            moved = np.abs(x - roots.ravel()).reshape(-1, 4).max(axis=1)
            good = np.isfinite(moved) & (moved <= 1e-6)
            use, roots = use[good], np.sort(np.mod(x.reshape(-1, 4)[good], 2 * np.pi), axis=1)
            m = len(use)
            pi_ = tuple(v[:4 * m] for v in pi_)
        blk = use
        c = self.covers.centers[i]
        r = float(self.rho[i])
        cuts = np.unique(np.concatenate([roots.ravel(), self.grid]))
        walls = _tangent_wall_bounds(c - r, c + r, cuts, self.world.bounds, self.tol)
        if m == 0:
            return _Bound(cuts, [np.stack([w, np.minimum(w, np.roll(w, 1))]) for w in walls],
                          [-np.pi / 2, np.pi / 2])
        # The four arcs between a blocker's common tangents; on each the line meets it or not, on one
        # side of the support point: decided at the arc's middle.
        start = roots
        end = np.roll(roots, -1, axis=1)
        mids = 0.5 * (start + np.where(end > start, end, end + 2 * np.pi))  # (m, 4)
        pk = tuple(np.repeat(v[idx[blk]], 4) for v in self.params)
        delta = np.repeat(self.delta[idx[blk]], 4)
        mf = mids.ravel()
        cn1, r1, _, _ = tangents.support_parts(pi_, mf)
        cn2, r2, _, _ = tangents.support_parts(pk, mf)
        hi_ = cn1 + r1
        meets = (hi_ < cn2 + r2 - delta) & (hi_ > delta + cn2 - r2)  # h_k(mf + pi) = -cn2 + r2
        ci = self.covers.take(np.zeros(4 * m, dtype=int) + i)
        p = _boundary_points(ci, tangents.support_anomaly(ci, mf))
        t = np.stack([-np.sin(mf), np.cos(mf)], axis=1)
        cx, cy, ax, ay, th = pk
        cs, sn = np.cos(th), np.sin(th)
        dx, dy = p[:, 0] - cx, p[:, 1] - cy
        # which side of p the chord lies on: the eroded cover's chord is part of cover k's, and p
        # (on cover i, disjoint from k) is on neither, so k's own chord tells
        uv = ((dx * cs + dy * sn) * (t[:, 0] * cs + t[:, 1] * sn) / (ax * ax)
              + (-dx * sn + dy * cs) * (-t[:, 0] * sn + t[:, 1] * cs) / (ay * ay))
        forward = uv < 0  # the chord's middle, -u.v / |v|^2 in the unit frame, is ahead of p
        weight = np.repeat(np.hypot(*(self.covers.centers[idx[blk]] - c).T) + r + self.rho[idx[blk]], 4)
        lo, hi = _arc_indices(cuts, start.ravel(), end.ravel())
        meets &= start.ravel() != end.ravel()  # a double root (touching covers) bounds no arc
        # family 0 travels along t(alpha), at angle alpha + pi/2; family 1 along -t(alpha)
        rows = [_envelope(cuts, lo[sel], hi[sel], weight[sel], walls[fam])
                for fam, sel in ((0, meets & forward), (1, meets & ~forward))]
        return _Bound(cuts, rows, [-np.pi / 2, np.pi / 2])


class _PairCache:
    """The common tangents of pairs of covers, computed once per unordered pair (both covers' sight
    bounds and the search's segments use them). Disjoint pairs whose four lines the grid's sign
    changes show (tangents.sign_change_bitangents) are *complete*; for the others only that is kept.

    A line is stored by its normal angle alpha in the frame of the pair's lower-numbered cover
    (the line n(alpha) . x = h_lo(alpha), n pointing away from it): an outer line has the same
    normal from either cover, an inner one the opposite normal, alpha + pi."""

    def __init__(self, covers: Ellipses, samples: int):
        self.covers, self.samples = covers, samples
        self.n = len(covers)
        self.row: dict[int, int] = {}
        self.alpha = np.empty((256, 4))
        self.complete = np.empty(256, dtype=bool)
        self.size = 0

    def lines(self, i: int, others: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For the pairs (i, others[k]): whether each is complete, and its four lines' normal angles
        in i's frame, [outer, outer, inner, inner] (meaningful where complete): (m,), (m, 4)."""
        others = np.asarray(others, dtype=int)
        lo, hi = np.minimum(others, i), np.maximum(others, i)
        keys = (lo * self.n + hi).tolist()
        get = self.row.get
        rows = np.array([get(k, -1) for k in keys], dtype=int)
        new = np.nonzero(rows < 0)[0]
        if len(new):
            rows[new] = self._compute(lo[new], hi[new], [keys[k] for k in new.tolist()])
        alpha = self.alpha[rows]
        alpha[others < i, 2:] += np.pi  # i is the pair's second cover: its inner normals are opposite
        return self.complete[rows], np.mod(alpha, 2 * np.pi)

    def _compute(self, lo: np.ndarray, hi: np.ndarray, keys: list[int]) -> np.ndarray:
        bt, complete = tangents.sign_change_bitangents(self.covers.take(lo), self.covers.take(hi), self.samples)
        k = len(lo)
        alpha = np.full((k, 4), np.nan)
        sel = np.nonzero(complete[bt.pair])[0]
        sel = sel[np.lexsort((bt.kind[sel], bt.pair[sel]))]  # per pair: outer, outer, inner, inner
        alpha[complete] = bt.alpha[sel].reshape(-1, 4)
        if self.size + k > len(self.alpha):
            cap = max(2 * len(self.alpha), self.size + k)
            self.alpha = np.resize(self.alpha, (cap, 4))
            self.complete = np.resize(self.complete, cap)
        rows = np.arange(self.size, self.size + k)
        self.alpha[rows] = alpha
        self.complete[rows] = complete
        self.size += k
        self.row.update(zip(keys, rows.tolist()))
        return rows

    def bitangents(self, i: int, others: np.ndarray) -> tangents.Bitangents:
        """tangents.bitangents of the pairs (cover i, others[k]) (``pair`` indexes ``others``): the
        complete pairs' lines from the cache, the rest from the full search."""
        others = np.asarray(others, dtype=int)
        complete, alpha = self.lines(i, others)
        ok = np.nonzero(complete)[0]
        pair = np.repeat(ok, 4)
        a1 = alpha[ok].ravel()
        inner = np.tile(np.array([False, False, True, True]), len(ok))
        e1 = self.covers.take(np.full(len(pair), i))
        e2 = self.covers.take(others[pair])
        phi1 = tangents.support_anomaly(e1, a1)
        phi2 = tangents.support_anomaly(e2, np.where(inner, a1 + np.pi, a1))
        parts = [(pair, np.where(inner, tangents.INNER, tangents.OUTER), a1, phi1, phi2,
                  _boundary_points(e1, phi1), _boundary_points(e2, phi2))]
        rest = np.nonzero(~complete)[0]
        if len(rest):
            full = tangents.bitangents(self.covers.take(np.full(len(rest), i)), self.covers.take(others[rest]),
                                       self.samples)
            parts.append((rest[full.pair], full.kind, full.alpha, full.phi1, full.phi2, full.p1, full.p2))
        cat = [np.concatenate([q[k] for q in parts]) for k in range(7)]
        return tangents.Bitangents(cat[0].astype(int), cat[1].astype(int), cat[2], cat[3], cat[4],
                                   cat[5].reshape(-1, 2), cat[6].reshape(-1, 2))


class _CoverGrid:
    """A uniform grid of the covers' bounding circles: which covers a segment may enter.

    Cover k is listed in every cell that the box of its bounding circle (radius rho_k), grown by half
    a cell, overlaps. A segment that enters cover k passes within rho_k of its centre, at a point q;
    the segment is sampled at most one cell apart, so some sample lies within half a cell of q, and
    that sample's cell lists k. The covers listed in the cells of a segment's samples therefore
    include every cover it enters: a superset, for the exact test to decide."""

    MAX_CELLS = 4_000_000  # the cell grows past rho_max when the covers' extent would need more
    MAX_SAMPLES = 500_000  # samples per batch of segments (memory)

    def __init__(self, centers: np.ndarray, rho: np.ndarray):
        self.n = len(centers)
        lo = (centers - rho[:, None]).min(axis=0)
        hi = (centers + rho[:, None]).max(axis=0)
        ext = np.maximum(hi - lo, 1e-300)
        h = max(float(rho.max()), math.sqrt(float(ext[0] * ext[1]) / self.MAX_CELLS), 1e-12 * float(ext.max()))
        self.h = h
        grow = 0.5 * h * (1.0 + 1e-9)
        self.origin = lo - h
        self.shape = np.floor((hi + h - self.origin) / h).astype(int) + 2
        c0 = np.floor((centers - rho[:, None] - grow - self.origin) / h).astype(int)
        c1 = np.floor((centers + rho[:, None] + grow - self.origin) / h).astype(int)
        nx, ny = c1[:, 0] - c0[:, 0] + 1, c1[:, 1] - c0[:, 1] + 1
        cnt = nx * ny
        cover = np.repeat(np.arange(self.n), cnt)
        j = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        ix = c0[cover, 0] + j % nx[cover]
        iy = c0[cover, 1] + j // nx[cover]
        cell = ix * self.shape[1] + iy
        order = np.argsort(cell, kind="stable")
        self.items = cover[order]
        self.start = np.searchsorted(cell[order], np.arange(self.shape[0] * self.shape[1] + 1))

    def samples(self, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
        """How many points :meth:`pairs` samples on each segment (spacing <= the cell)."""
        d = p1 - p0
        return np.floor(np.hypot(d[:, 0], d[:, 1]) / self.h).astype(int) + 2

    def pairs(self, p0: np.ndarray, p1: np.ndarray, j0: int = 0, j1: int | None = None,
              m: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(segment, cover) index pairs, each once, that include every cover each segment enters.

        With ``j0``, ``j1``: only from the samples j0 <= j < j1 of each segment's ``m`` (from
        :meth:`samples`) samples, so that a segment can be listed piece by piece from its start:
        the pairs of all pieces together are those of the whole segment."""
        d = p1 - p0
        if m is None:
            m = self.samples(p0, p1)
        rows_out, cols_out = [], []
        # the segments with samples in [j0, j1), their sample counts there, and their totals
        top = m if j1 is None else np.minimum(m, j1)
        keep = np.nonzero(top > j0)[0]
        p0, d, total, m = p0[keep], d[keep], m[keep], top[keep] - j0
        ends = np.cumsum(m)
        s = 0
        while s < len(p0):
            e = max(s + 1, int(np.searchsorted(ends, (ends[s - 1] if s else 0) + self.MAX_SAMPLES, side="right")))
            mm = m[s:e]
            seg = np.repeat(np.arange(s, e), mm)
            j = np.arange(int(mm.sum())) - np.repeat(np.cumsum(mm) - mm, mm) + j0
            t = j / (total[s:e] - 1)[seg - s]
            x = p0[seg] + t[:, None] * d[seg]
            c = np.floor((x - self.origin) / self.h).astype(int)
            ok = (c[:, 0] >= 0) & (c[:, 1] >= 0) & (c[:, 0] < self.shape[0]) & (c[:, 1] < self.shape[1])
            seg, cell = seg[ok], c[ok, 0] * self.shape[1] + c[ok, 1]
            first, count = self.start[cell], self.start[cell + 1] - self.start[cell]
            take = np.repeat(first, count) + (np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count))
            key = np.unique(np.repeat(seg, count) * self.n + self.items[take])
            rows_out.append(key // self.n)
            cols_out.append(key % self.n)
            s = e
        if not rows_out:
            return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
        return keep[np.concatenate(rows_out)], np.concatenate(cols_out)


class _SegmentTest:
    """segments_free with the covers' indexes built once per plan: a batch of segments is paired with
    the covers near it (a k-d tree of the centres), those pairs are thinned by the covers' bounding
    circles (a segment that enters a cover passes within its largest semi-axis of the centre), and the
    exact test runs only on what remains; batches spread over much of the world use a grid of the
    covers (_CoverGrid), whose cost grows with the segments' length, not with the number of covers
    near their bounding box (shapely's STRtree with an intersects predicate cost ~50 us per long
    segment in sparse worlds)."""

    DENSE_PAIRS = 20_000  # above this many segment-cover pairs, the grid of covers

    def __init__(self, covers: Ellipses, tol: float, dense_limit: int, kdtree, rho: np.ndarray):
        self.covers, self.tol, self.dense_limit = covers, tol, dense_limit
        self.kdtree, self.rho = kdtree, rho
        self.check = None  # the deadline, set by the search
        self.rho_max = float(rho.max()) if len(rho) else 0.0
        self.indexed = len(covers) > dense_limit  # below: every segment against every cover
        self.grid = None  # a _CoverGrid, built on first need

    CHUNK = 256  # segments per batch: the deadline is checked between batches

    FIRST_PAIRS = 65_536  # segment-cover pairs per batch of the first (local) passes
    FIRST_NEAR = 64  # covers in the first pass (measured: 16, 32, 64 on the scaling worlds)

    def free(self, p0: np.ndarray, p1: np.ndarray, first: np.ndarray | None = None) -> np.ndarray:
        """Whether each segment p0[k] -> p1[k] enters no cover (shrunk by ``tol``), as segments_free.

        ``first``: covers to test every segment against first (the covers nearest to where the
        segments start). Most candidate segments are blocked, and by a cover near their start, so
        this cheap dense pass leaves few for the full test, whose cost grows with the segment's
        length; the full test then sees all covers again, so the answer is the same either way."""
        if first is not None and len(first) and len(p0):
            # one dense pass against the FIRST_NEAR nearest covers
            near = first[:self.FIRST_NEAR]
            keep = np.ones(len(p0), dtype=bool)
            step = max(1, self.FIRST_PAIRS // len(near))
            for s in range(0, len(p0), step):
                if self.check is not None:
                    self.check("segment tests")
                keep[s:s + step] = ~self._blocked_by(p0[s:s + step], p1[s:s + step], near)
            out = np.zeros(len(p0), dtype=bool)
            if keep.any():
                out[keep] = self.free(p0[keep], p1[keep])
            return out
        if len(p0) > self.CHUNK:
            out = np.empty(len(p0), dtype=bool)
            for s in range(0, len(p0), self.CHUNK):
                if self.check is not None:
                    self.check("segment tests")
                out[s:s + self.CHUNK] = self.free(p0[s:s + self.CHUNK], p1[s:s + self.CHUNK])
            return out
        if not self.indexed or len(p0) == 0:
            return segments_free(p0, p1, self.covers, self.tol, self.dense_limit)
        lo = np.minimum(p0.min(axis=0), p1.min(axis=0))
        hi = np.maximum(p0.max(axis=0), p1.max(axis=0))
        near = np.asarray(self.kdtree.query_ball_point(0.5 * (lo + hi), 0.5 * math.dist(lo, hi) + self.rho_max
                                                       + 1e-9 * (1.0 + float(np.abs(hi).max()))), dtype=int)
        if len(near) * len(p0) <= self.DENSE_PAIRS:
            return ~self._blocked_by(p0, p1, near)
        if self.grid is None:
            self.grid = _CoverGrid(self.covers.centers, self.rho)
        free = np.ones(len(p0), dtype=bool)
        # The covers are listed piece by piece from each segment's start (windows of samples doubling
        # in length), and the exact test of the whole segment runs on each piece's pairs: a blocked
        # segment, most of them, is decided near where its blocker is, without listing the rest of
        # its length (the pieces' pairs together are the whole segment's, so the answer is the same).
        m = self.grid.samples(p0, p1)
        alive = np.arange(len(p0))
        j0, width = 0, self.WINDOW
        while len(alive):
            rows, cols = self.grid.pairs(p0[alive], p1[alive], j0, j0 + width, m[alive])
            if len(rows):
                rows = alive[rows]
                # the bounding-circle test, then the exact one, on the listed pairs only
                d = p1[rows] - p0[rows]
                dd = np.einsum("kj,kj->k", d, d)
                rel = self.covers.centers[cols] - p0[rows]
                t = np.clip(np.einsum("kj,kj->k", rel, d) * np.divide(1.0, dd, out=np.zeros_like(dd), where=dd > 0),
                            0.0, 1.0)
                off = rel - t[:, None] * d
                r = self.rho[cols] * (1.0 + 1e-9)
                near = np.einsum("kj,kj->k", off, off) < r * r
                hit = _pair_enters(p0[rows[near]], p1[rows[near]], self.covers, cols[near], self.tol)
                free[rows[near][hit]] = False
            j0 += width
            width *= 2
            alive = alive[free[alive] & (m[alive] > j0)]
        return free

    WINDOW = 8  # samples (cells) in the first piece of a long segment listed from the grid

    def _blocked_by(self, p0: np.ndarray, p1: np.ndarray, near: np.ndarray) -> np.ndarray:
        """Whether each segment enters one of the covers ``near``: every pair, thinned by the covers'
        bounding circles (a segment entering a cover passes within its largest semi-axis of the
        centre), then the exact test."""
        blocked = np.zeros(len(p0), dtype=bool)
        if not len(near) or not len(p0):
            return blocked
        c = self.covers.centers[near]
        dx, dy = (p1 - p0).T
        dd = dx * dx + dy * dy
        inv = np.divide(1.0, dd, out=np.zeros_like(dd), where=dd > 0)  # a point segment: t = 0
        # (s, m): the centre relative to the segment's start, the closest point's parameter, the offset
        rx = c[None, :, 0] - p0[:, 0, None]
        ry = c[None, :, 1] - p0[:, 1, None]
        t = np.clip((rx * dx[:, None] + ry * dy[:, None]) * inv[:, None], 0.0, 1.0)
        rx -= t * dx[:, None]
        ry -= t * dy[:, None]
        r = self.rho[near] * (1.0 + 1e-9)
        rows, cols = np.nonzero(rx * rx + ry * ry < (r * r)[None, :])
        if len(rows):
            hit = _pair_enters(p0[rows], p1[rows], self.covers, near[cols], self.tol)
            blocked[rows[hit]] = True
        return blocked


class _LazyGraph:
    """The tangent visibility graph, grown as the search opens covers (see the section comment).

    Nodes and edges are appended to lists; ``adj[u]`` holds (v, weight, edge id, reversed) and, for
    the taut search, the senses in which the edge leaves u and arrives at v (see ``_senses``)."""

    def __init__(self, world: World, samples: int, tol: float, dense_limit: int, check=None,
                 bound: float = math.inf, shared: tuple | None = None, taut: bool = False):
        self.world, self.samples, self.tol = world, samples, tol
        self.goal = np.asarray(world.goal, dtype=float)
        self.goal_radius = float(world.goal_radius)
        self.start = np.asarray(world.start[:2], dtype=float)
        self.check = check if check is not None else (lambda stage="": None)
        self.covers = world.covers
        n = len(self.covers)
        if shared is None:  # the sight bound and the segment test, kept across the search's rounds
            sight = _Sight(world, tol, samples)
            shared = (sight, _SegmentTest(self.covers, tol, dense_limit, sight.tree, sight.rho))
        self.sight, self.seg = shared
        # The length bound of this round (see lazy_shortest_path): what only a path longer than it can
        # use is left out. Kept a relative 1e-9 above the round's bound, so that rounding in the lower
        # bounds below can never drop what a path within the bound uses.
        self.bound = bound
        self.keep_below = bound * (1.0 + 1e-9) if math.isfinite(bound) else math.inf
        if math.isfinite(bound) and n:
            # a cover lies within the ellipse |s - p| + |p - g| - r <= bound only if its bounding circle
            # does: |s - c| + |c - g| - 2 rho - r <= bound
            c, rho = self.covers.centers, self.sight.rho
            ds, dg = np.hypot(*(c - self.start).T), np.hypot(*(c - self.goal).T)
            self.in_bound = ds + dg - 2.0 * rho - self.goal_radius <= self.keep_below
            # per cover, lower bounds on the straight distance from the start to it and from it to the disk
            self.to_start = np.maximum(ds - rho, 0.0)
            self.to_disk = np.maximum(dg - rho - self.goal_radius, 0.0)
        else:
            self.in_bound = None
        self.boxes = self.covers.bounding_boxes() if n else np.zeros((0, 4))
        self.pos_chunks: list[np.ndarray] = []  # node positions, in the batches they were added in
        self.n_nodes = 0
        self.h: list[float] = []  # A*'s heuristic per node: the straight distance to the goal disk
        self.cov: list[int] = []
        self.phi: list[float] = []
        self.adj: list[list] = []
        self.edges: list[list] = [[] for _ in range(7)]  # u, v, w, kind, cover, phi_u, dphi
        self.on_cover: dict[int, list[int]] = {}
        self.opened = np.zeros(n, dtype=bool)
        self.n_open = 0
        self.n_edges = 0
        # The taut search's data (see _taut_astar): per node its position and the unit
        # counter-clockwise tangent T of its cover's boundary there (zero where a node's segments
        # need not be tangent: point nodes and corners). Each edge's senses, in which it leaves u and
        # arrives at v when run forwards (+1 along T, -1 against it, 0 when unknown: not pruned), ride
        # in its adjacency entries (add_edges).
        self.taut = taut
        if taut:
            self.pos_arr = np.zeros((64, 2))
            self.tan_arr = np.zeros((64, 2))
            # the covers' shape per index, for the tangents (Ellipses.take per batch cost more)
            self.axes = self.covers.semi_axes
            self.rot = np.stack([self.covers.cos, self.covers.sin], axis=1) if n else np.zeros((0, 2))
            # a segment or arc this short (or a segment this far from tangent) gives no sense
            self.sense_tol = max(tol, 1e-9 * world.scale)

    # -- building blocks
    def add_nodes(self, pts: np.ndarray, cover, phi, tangent: bool = True) -> np.ndarray:
        """New nodes at ``pts`` on ``cover`` (-1: a point node) at anomalies ``phi``; ``tangent``
        False for nodes whose segments are not tangent to their cover there (the corners)."""
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        cover = np.broadcast_to(np.asarray(cover, dtype=int), (len(pts),))
        phi = np.mod(np.broadcast_to(np.asarray(phi, dtype=float), (len(pts),)), 2.0 * np.pi)
        first, k = self.n_nodes, len(pts)
        self.n_nodes += k
        self.pos_chunks.append(pts)
        if self.taut:
            if self.n_nodes > len(self.pos_arr):
                cap = max(2 * len(self.pos_arr), self.n_nodes)
                self.pos_arr = np.resize(self.pos_arr, (cap, 2))
                self.tan_arr = np.resize(self.tan_arr, (cap, 2))
            self.pos_arr[first:first + k] = pts
            tan = self.tan_arr[first:first + k]
            tan[:] = 0.0
            if tangent:
                on = cover >= 0
                if on.any():
                    # d/dphi of the boundary point (a cos phi, b sin phi), rotated: the way the anomaly advances
                    c, ph = cover[on], phi[on]
                    lx, ly = -self.axes[c, 0] * np.sin(ph), self.axes[c, 1] * np.cos(ph)
                    cs, sn = self.rot[c, 0], self.rot[c, 1]
                    t = np.stack([lx * cs - ly * sn, lx * sn + ly * cs], axis=1)
                    tan[on] = t / np.hypot(t[:, 0], t[:, 1])[:, None]
        self.h.extend(self._hd(pts).tolist())
        self.cov.extend(cover.tolist())
        self.phi.extend(phi.tolist())
        self.adj.extend([] for _ in range(k))
        for u, c in enumerate(cover.tolist(), start=first):
            if c >= 0:
                self.on_cover.setdefault(c, []).append(u)
        return np.arange(first, first + k)

    def add_edges(self, u, v, w, kind, cover=None, phi_u=None, dphi=None, both=True) -> None:
        u, v, w = np.asarray(u, int), np.asarray(v, int), np.asarray(w, float)
        k = len(u)
        cols = (u, v, w, np.full(k, kind), np.full(k, -1) if cover is None else cover,
                np.zeros(k) if phi_u is None else phi_u, np.zeros(k) if dphi is None else dphi)
        first = self.n_edges
        self.n_edges += k
        for lst, col in zip(self.edges, cols):
            lst.append(np.asarray(col))
        if self.taut:
            su, sv = (x.tolist() for x in self._senses(u, v, w, kind))
            # the taut search's entries also carry the senses in which they leave and arrive
            for e, (a, b, ww, lu, lv) in enumerate(zip(u.tolist(), v.tolist(), w.tolist(), su, sv), start=first):
                self.adj[a].append((b, ww, e, False, lu, lv))
                if both:
                    self.adj[b].append((a, ww, e, True, -lv, -lu))
            return
        for e, (a, b, ww) in enumerate(zip(u.tolist(), v.tolist(), w.tolist()), start=first):
            self.adj[a].append((b, ww, e, False))
            if both:
                self.adj[b].append((a, ww, e, True))

    def _senses(self, u: np.ndarray, v: np.ndarray, w: np.ndarray, kind: int) -> tuple[np.ndarray, np.ndarray]:
        """The sense (+1, -1, or 0: unknown) in which each edge u -> v leaves u and arrives at v.

        A segment's sense at an end is the sign of its direction's component along T there, kept
        only when that component is clearly the segment's whole length (a tangent segment; not a
        degenerate one shorter than ``sense_tol``, nor one that meets the node at an angle). An arc
        runs counter-clockwise from u to v (its anomaly grows), so +1 at both ends unless it is
        shorter than ``sense_tol`` (coincident nodes, whose order is rounding). A SINK edge and any
        end at a point node or a corner: 0."""
        if kind == ARC:
            has = self.tan_arr[np.stack([u, v])].any(axis=2) & (w > self.sense_tol)  # (2, k)
            return has[0].astype(int), has[1].astype(int)
        if kind != SEGMENT:
            return np.zeros(len(u), dtype=int), np.zeros(len(u), dtype=int)
        d = self.pos_arr[v] - self.pos_arr[u]
        floor = np.maximum(self.sense_tol, 0.5 * np.hypot(d[:, 0], d[:, 1]))
        # (k, 2): the direction's component along T at u and at v
        along = np.einsum("kj,kij->ki", d, self.tan_arr[np.stack([u, v], axis=1)])
        sense = np.where(np.abs(along) > floor[:, None], np.sign(along), 0.0).astype(int)
        return sense[:, 0], sense[:, 1]

    def _hd(self, p: np.ndarray) -> np.ndarray:
        """The straight distance from each point to the goal disk (A*'s heuristic)."""
        return np.maximum(np.hypot(p[:, 0] - self.goal[0], p[:, 1] - self.goal[1]) - self.goal_radius, 0.0)

    def within_bound(self, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
        """Whether a path from the start to the goal disk along segment p0 -> p1, either way, can be
        within the round's bound: its length is at least |p0 p1| + the straight distances from the
        start to one end and from the other end to the disk."""
        if not math.isfinite(self.bound):
            return np.ones(len(p0), dtype=bool)
        seg = np.hypot(*(p1 - p0).T)
        s0 = np.hypot(*(p0 - self.start).T)
        s1 = np.hypot(*(p1 - self.start).T)
        return seg + np.minimum(s0 + self._hd(p1), s1 + self._hd(p0)) <= self.keep_below

    def free_segments(self, p0: np.ndarray, p1: np.ndarray, first: np.ndarray | None = None) -> np.ndarray:
        """Both ends in the box (then the whole segment is) and no cover entered (``first``: the
        covers to test first, see _SegmentTest.free)."""
        ok = geometry.in_bounds(p0, self.world.bounds, tol=self.tol) & geometry.in_bounds(p1, self.world.bounds,
                                                                                           tol=self.tol)
        if ok.any():
            ok[ok] = self.seg.free(p0[ok], p1[ok], first)
        return ok

    def tangents_from_point(self, node: int, x: np.ndarray) -> np.ndarray:
        """Free tangent segments from point node ``node`` to the covers it can see; the new nodes."""
        idx = self.sight.from_point(x)
        first = self.sight.last_near
        if not len(idx):
            return np.zeros(0, dtype=int)
        if self.in_bound is not None:
            idx = idx[self.in_bound[idx]]
        ph = tangents.tangent_anomalies(x, self.covers.take(idx))
        ok = np.isfinite(ph).all(axis=1)
        idx, ph = idx[ok], ph[ok]
        cov = np.concatenate([idx, idx])
        phs = np.concatenate([ph[:, 0], ph[:, 1]])
        pts = _boundary_points(self.covers.take(cov), phs)
        xs = np.broadcast_to(x, pts.shape).copy()
        free = self.within_bound(xs, pts)
        if free.any():
            free[free] = self.free_segments(xs[free], pts[free], first)
        new = self.add_nodes(pts[free], cov[free], phs[free])
        self.add_edges(np.full(len(new), node), new, np.hypot(*(pts[free] - x).T), SEGMENT)
        return new

    # -- opening a cover
    def open(self, i: int) -> None:
        """Common tangents of cover i with the unopened covers it can see, then its free arcs."""
        self.opened[i] = True
        self.n_open += 1
        if self.in_bound is not None:
            inside = np.nonzero(self.in_bound & ~self.opened)[0]
            # a path along a common tangent of i and j, either way, is at least as long as the straight
            # lines from the start to one cover, between the two and from the other to the disk
            gap = np.maximum(np.hypot(*(self.covers.centers[inside] - self.covers.centers[i]).T)
                             - self.sight.rho[inside] - self.sight.rho[i], 0.0)
            lb = gap + np.minimum(self.to_start[i] + self.to_disk[inside], self.to_start[inside] + self.to_disk[i])
            # then the sight bound on those alone (it grows only while many of them pass it)
            cand = self.sight.from_cover_among(i, inside[lb <= self.keep_below])
        else:
            cand = self.sight.from_cover(i)
            cand = cand[~self.opened[cand]]
        first = self.sight.last_near
        self.check("opening a cover: common tangents")
        if len(cand):
            bt = self.sight.pairs.bitangents(i, cand)
            if len(bt):
                free = self.within_bound(bt.p1, bt.p2)
                if free.any():
                    free[free] = self.free_segments(bt.p1[free], bt.p2[free], first)
                if free.any():
                    j = cand[bt.pair[free]]
                    a = self.add_nodes(bt.p1[free], i, bt.phi1[free])
                    b = self.add_nodes(bt.p2[free], j, bt.phi2[free])
                    self.add_edges(a, b, np.hypot(*(bt.p2[free] - bt.p1[free]).T), SEGMENT)
        nodes = np.asarray(self.on_cover.get(i, []), dtype=int)
        if len(nodes) < 2:
            return
        self.check("opening a cover: arcs")
        # this cover's anomalies only (the whole list grows with the search: converting it on every
        # opening made the search quadratic)
        F = np.array([self.phi[k] for k in nodes.tolist()])
        order = np.argsort(F, kind="stable")
        nodes, F = nodes[order], F[order]
        bi = self.boxes[i]
        # every cover whose box can overlap cover i's (boxes of half-width <= rho: centres within
        # sqrt(2) (rho_i + rho_j)), then the exact box test
        near = self.sight.candidates(self.covers.centers[i], 0.0,
                                     math.sqrt(2.0) * (float(self.sight.rho[i]) + self.sight.rho_max))
        nb = self.boxes[near]
        near = near[(nb[:, 0] <= bi[2]) & (nb[:, 2] >= bi[0]) & (nb[:, 1] <= bi[3]) & (nb[:, 3] >= bi[1])
                    & (near != i)]
        u, v, w, c, f0, d = _cover_arcs(self.world, i, np.arange(len(nodes)), F, near, self.tol)
        if len(u):
            self.add_edges(nodes[u], nodes[v], w, ARC, c, f0, d)

    def graph(self) -> TangentGraph:
        cat = [np.concatenate(x) if x else np.zeros(0) for x in self.edges]
        edges = tuple(col.astype(int) if k in (0, 1, 3, 4) else col.astype(float) for k, col in enumerate(cat))
        pos = np.concatenate(self.pos_chunks) if self.pos_chunks else np.zeros((0, 2))
        return TangentGraph(pos, np.asarray(self.cov, dtype=int),
                            np.asarray(self.phi, dtype=float), edges)


def lazy_shortest_path(world: World, samples: int = 32, tol: float | None = None, dense_limit: int = 40,
                       check=None, bound_slack: float = 0.0, taut: bool = False):
    """A* from the start to the goal disk over the tangent graph, generated as it is explored.

    The heuristic is the Euclidean distance to the goal disk (consistent: every edge is at least as
    long as the straight line between its ends). The graph's point part (start, goal, goal-disk
    entries and corners, and the tangents from them) is built first, exactly as :func:`build_graph`
    builds it but only towards the covers each point can see; covers are opened as the search
    settles their first node. After the disk the search goes on until the goal point is settled too
    (its distance is ``length_to_goal_point``). Returns (graph so far, distance to the goal point,
    distance to the disk, node sequence or None, edge lookup for the sequence, statistics) like
    :func:`shortest_path`; raises :class:`OutOfBudget` from ``check``.

    ``bound_slack`` > 0: the search runs in rounds, round k with the length bound
    U_k = D (1 + bound_slack 4^k), D the straight distance from the start to the goal disk; a round
    leaves out every cover, tangent and node that only a path longer than U_k could use (their
    straight-line lower bounds exceed it). A round that finds the disk and the goal point within U_k
    has found the optimum of the whole graph (anything left out is longer); otherwise the next
    round's bound is four times the slack, until a slack over MAX_BOUND_SLACK, then a round without a
    bound. 0: one round without a bound. The tangents of pairs are computed once for all rounds.

    ``taut``: the search prunes the turns no shortest path takes (:func:`_taut_astar`): same graph,
    same answer, fewer states. The statistics count the states settled (``settled``; nodes when not
    taut), the edges relaxed and, when taut, the wrong-way turns pruned, summed over the rounds.
    """
    if tol is None:
        tol = OptimalPlanner.defaults["clearance_tol"] * world.scale
    s = np.asarray(world.start[:2], dtype=float)
    g = np.asarray(world.goal, dtype=float)
    r = float(world.goal_radius)
    straight = max(math.dist(s, g) - r, 0.0)
    shared = None
    total = {"covers_opened": 0, "cover_openings": 0, "settled": 0, "edges_relaxed": 0, "turns_pruned": 0}
    ever = np.zeros(len(world.covers), dtype=bool)  # covers opened in any round
    slack = float(bound_slack)
    rounds = 0
    while True:
        bound = straight * (1.0 + slack) if 0.0 < slack <= MAX_BOUND_SLACK and straight > 0 else math.inf
        rounds += 1
        graph, d_goal, d_disk, seq, lookup, stats, shared = _lazy_round(world, samples, tol, dense_limit,
                                                                         check, bound, shared, taut)
        ever |= stats.pop("opened")
        total["cover_openings"] += stats["covers_opened"]
        for key in ("settled", "edges_relaxed", "turns_pruned"):
            total[key] += stats[key]
        # (the loader keeps the goal point out of every cover; a goal point the disk's paths cannot
        # reach, in a pocket of covers, takes the rounds up to the unbounded one)
        if not math.isfinite(bound) or (d_disk <= bound and d_goal <= bound):
            break
        slack *= 4.0
    total["covers_opened"] = int(ever.sum())
    total["bound_rounds"] = rounds
    total["bound"] = bound if math.isfinite(bound) else None
    total["taut"] = bool(taut)
    return graph, d_goal, d_disk, seq, lookup, total


def _lazy_round(world: World, samples: int, tol: float, dense_limit: int, check, bound: float, shared,
                taut: bool = False):
    """One round of :func:`lazy_shortest_path` with length bound ``bound`` (inf: none): the graph's
    point part, then the search (:func:`_astar`, or :func:`_taut_astar` when ``taut``)."""
    covers = world.covers
    n = len(covers)
    s = np.asarray(world.start[:2], dtype=float)
    g = np.asarray(world.goal, dtype=float)
    r = float(world.goal_radius)
    G = _LazyGraph(world, samples, tol, dense_limit, check, bound, shared, taut)
    G.sight.check = G.seg.check = check
    G.add_nodes(np.stack([s, g, g]), -1, 0.0)  # start, goal, disk (virtual)
    sinks: list[np.ndarray] = []

    def segments(node, x, targets, tnodes):
        ok = G.free_segments(np.broadcast_to(x, targets.shape).copy(), targets)
        G.add_edges(np.full(int(ok.sum()), node), tnodes[ok], np.hypot(*(targets[ok] - x).T), SEGMENT)

    def radial(nodes, pts):
        # From each point outside the disk, the segment towards the goal up to the circle.
        d = pts - g
        dist = np.hypot(d[:, 0], d[:, 1])
        out = dist > r
        q = g + d[out] * (r / dist[out])[:, None]
        free = G.free_segments(pts[out], q)
        qi = G.add_nodes(q[free], -1, 0.0)
        G.add_edges(nodes[out][free], qi, np.hypot(*(q[free] - pts[out][free]).T), SEGMENT)
        sinks.append(qi)

    segments(0, s, g[None, :], np.array([1]))
    radial(np.array([0]), s[None, :])
    if check is not None:
        check("tangents from the start and the goal")
    if n:
        G.tangents_from_point(0, s)
        # Goal tangents: kept if the segment to the goal or its radial part outside the disk is free.
        idx = G.sight.from_point(g, beyond=r)
        if G.in_bound is not None:
            idx = idx[G.in_bound[idx]]
        if len(idx):
            ph = tangents.tangent_anomalies(g, covers.take(idx))
            ok = np.isfinite(ph).all(axis=1)
            cov = np.concatenate([idx[ok], idx[ok]])
            phs = np.concatenate([ph[ok, 0], ph[ok, 1]])
            pts = _boundary_points(covers.take(cov), phs)
            to_goal = G.free_segments(pts, np.broadcast_to(g, pts.shape).copy())
            d = pts - g
            dist = np.hypot(d[:, 0], d[:, 1])
            out = dist > r
            q = np.where(out[:, None], g + d * (r / np.where(out, dist, 1.0))[:, None], pts)
            rad = out & G.free_segments(pts, q)
            keep = to_goal | rad
            t = G.add_nodes(pts[keep], cov[keep], phs[keep])
            G.add_edges(t[to_goal[keep]], np.ones(int(to_goal.sum()), dtype=int), dist[to_goal], SEGMENT)
            qi = G.add_nodes(q[rad], -1, 0.0)
            G.add_edges(t[rad[keep]], qi, dist[rad] - r, SEGMENT)
            sinks.append(qi)
        # Corners: the goal circle crossing a cover's boundary (only covers reaching into the disk).
        near = G.sight.candidates(g, r, 0.0)
        if len(near):
            near = near[geometry.signed_distance(g[None, :], covers.take(near))[0] < r]
        corner_pts, corner_cov, corner_phi = [], [], []
        if len(near):
            circle = Ellipses.from_arrays(np.repeat(g[None, :], len(near), 0), np.full((len(near), 2), r),
                                          np.zeros(len(near)))
            for i, phis in zip(near, tangents.boundary_crossings(covers.take(near), circle)):
                if len(phis):
                    corner_pts.append(_boundary_points(covers.take(np.full(len(phis), i)), phis))
                    corner_cov.append(np.full(len(phis), i))
                    corner_phi.append(phis)
            circle1 = circle.take(0)
            x0, y0, x1, y1 = world.bounds
            for axis, val in ((0, x0), (0, x1), (1, y0), (1, y1)):
                phis = tangents.wall_crossings(circle1, axis, val)[0]
                if len(phis):
                    corner_pts.append(_boundary_points(circle.take(np.zeros(len(phis), dtype=int)), phis))
                    corner_cov.append(np.full(len(phis), -1))
                    corner_phi.append(np.zeros(len(phis)))
        if corner_pts:
            cp, cc, cf = (np.concatenate(x) for x in (corner_pts, corner_cov, corner_phi))
            free = geometry.in_bounds(cp, world.bounds, tol=tol) & ~geometry.any_inside(cp, covers, tol=tol)
            ci = G.add_nodes(cp[free], cc[free], cf[free], tangent=False)
            segments(0, s, cp[free], ci)
            for c, x in zip(ci.tolist(), cp[free]):
                G.tangents_from_point(c, x)
            sinks.append(ci)
    sink = np.concatenate(sinks) if sinks else np.zeros(0, dtype=int)
    G.add_edges(sink, np.full(len(sink), 2), np.zeros(len(sink)), SINK, both=False)
    d_goal, d_disk, seq, lookup, stats = (_taut_astar if taut else _astar)(G, check)
    stats.update(covers_opened=G.n_open, opened=G.opened)
    return G.graph(), d_goal, d_disk, seq, lookup, stats, (G.sight, G.seg)


def _astar(G: _LazyGraph, check):
    """A* over the lazy graph's nodes, opening covers as it settles their first node: (distance to
    the goal point, to the disk, node sequence or None, edge lookup, statistics)."""
    import heapq

    h = G.h.__getitem__  # the straight distance to the goal disk, computed as each node is added

    dist: dict[int, float] = {0: 0.0}
    pred: dict[int, tuple[int, int, bool]] = {}
    done: set[int] = set()
    heap = [(h(0), 0.0, 0)]
    keep = G.keep_below  # a node whose path plus straight line to the disk exceeds the bound is not queued
    d_goal = d_disk = math.inf
    pops = relaxed = 0
    while heap:
        _, du, u = heapq.heappop(heap)
        if u in done:
            continue
        done.add(u)
        pops += 1
        if check is not None:
            check("search")
        if u == 2:
            d_disk = du
            if 1 in done:
                break
            continue
        if u == 1:
            d_goal = du
            if 2 in done:
                break
        c = G.cov[u]
        if c >= 0 and not G.opened[c]:
            G.open(c)
        relaxed += len(G.adj[u])
        for v, w, e, rev in G.adj[u]:
            nd = du + w
            if nd < dist.get(v, math.inf) and nd + h(v) <= keep:
                dist[v] = nd
                pred[v] = (u, e, rev)
                heapq.heappush(heap, (nd + h(v), nd, v))
    stats = {"settled": pops, "edges_relaxed": relaxed, "turns_pruned": 0}
    if not math.isfinite(d_disk):
        return d_goal, d_disk, None, {}, stats
    seq, lookup = [], {}
    u = 2
    while u != 0:
        a, e, rev = pred[u]
        if u != 2:
            lookup[(a, u)] = (e, rev)
        seq.append(a)
        u = a
    return d_goal, d_disk, seq[::-1], lookup, stats


def _taut_astar(G: _LazyGraph, check):
    """:func:`_astar` over states (node, sense) that drops the turns no shortest path takes.

    A shortest path wraps a convex cover in one sense: the segment that arrives on it, the arc
    along it and the segment that leaves it all run along the boundary's tangent T in that sense
    (+1 counter-clockwise, -1 clockwise); turning back at a node is never shorter. So a node on a
    cover is searched as up to two states, the sense the path arrived in, and from state (p, s)
    an arc runs only in sense s (arriving at (q, s)) and a segment leaves only if its direction
    at p is s T(p). A state of sense 0 is unrestricted: the point nodes (start, goal, disk,
    radial entries), the corners where a cover's boundary crosses the goal circle (their
    segments are not tangent there, and arcs may reach them either way: nothing is pruned at a
    corner), and a cover node reached by an edge whose sense is unknown (_LazyGraph._senses:
    degenerate, too short or not tangent); an edge of unknown sense may leave any state. The goal
    tangents are ordinary cover nodes: their segments to the goal and to the circle lie on the
    tangent line. The graph and the opening of covers (at the first state settled on a cover) are
    those of :func:`_astar`, and a taut shortest path is in the graph, so the answer is the same."""
    import heapq

    h = G.h.__getitem__
    adj, cov, opened = G.adj, G.cov, G.opened
    # state key 3 node + sense + 1
    dist: dict[int, float] = {1: 0.0}
    pred: dict[int, tuple[int, int, bool]] = {}
    done: set[int] = set()
    heap = [(h(0), 0.0, 1)]
    keep = G.keep_below
    d_goal = d_disk = math.inf
    pops = relaxed = pruned = 0
    goal_key, disk_key = 4, 7  # sense 0 only
    while heap:
        _, du, k = heapq.heappop(heap)
        if k in done:
            continue
        done.add(k)
        pops += 1
        if check is not None:
            check("search")
        if k == disk_key:
            d_disk = du
            if goal_key in done:
                break
            continue
        if k == goal_key:
            d_goal = du
            if disk_key in done:
                break
        u, sense = divmod(k, 3)
        sense -= 1
        c = cov[u]
        if c >= 0 and not opened[c]:
            G.open(c)
        for v, w, e, rev, leave, arrive in adj[u]:
            if sense and leave and leave != sense:
                pruned += 1
                continue
            relaxed += 1
            nd = du + w
            kv = 3 * v + arrive + 1
            if nd < dist.get(kv, math.inf) and nd + h(v) <= keep:
                dist[kv] = nd
                pred[kv] = (k, e, rev)
                heapq.heappush(heap, (nd + h(v), nd, kv))
    stats = {"settled": pops, "edges_relaxed": relaxed, "turns_pruned": pruned}
    if not math.isfinite(d_disk):
        return d_goal, d_disk, None, {}, stats
    # the states back from the disk, as nodes and the edges into them
    chain = []
    k = disk_key
    while k != 1:
        a, e, rev = pred[k]
        chain.append((k // 3, e, rev))
        k = a
    chain.append((0, -1, False))
    chain.reverse()
    # A node met twice (in two senses, joined by edges of unknown sense: a loop of length zero up
    # to rounding) is met once: the loop is cut, so that the lookup is one edge per pair of nodes.
    path: list[tuple[int, int, bool]] = []
    at: dict[int, int] = {}
    for node, e, rev in chain:
        if node in at:
            for dropped, _, _ in path[at[node] + 1:]:
                del at[dropped]
            del path[at[node] + 1:]
            continue
        at[node] = len(path)
        path.append((node, e, rev))
    seq = [node for node, _, _ in path[:-1]]  # without the disk
    lookup = {(a, b): (e, rev) for (a, _, _), (b, e, rev) in itertools.pairwise(path[:-1])}
    return d_goal, d_disk, seq, lookup, stats
