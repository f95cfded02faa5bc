"""Whether the goal is reachable at all: the connected components of the free space, bracketed by polygons.

The free space is the closed bounds box minus the union of the covers' open interiors, each cover
shrunk by ``tol`` the way the optimal planner's segment test shrinks it (a point is inside cover i
when its unit-circle radius is below ``1 - tol / b_i``, b_i the smaller semi-axis), so a path may
touch a cover's boundary, and two covers that only touch leave a free point between them. The goal
is reachable iff the free component of the start meets the closed goal disk.

The proof brackets every cover between two convex polygons built on the same anomalies of its
unit-circle frame: the *inscribed* polygon (vertices on the shrunk boundary, a hair inside) lies in
the cover, the *circumscribed* one (the tangent lines at those anomalies) contains it. Then

- if the start's component of box - (union of inscribed polygons) misses a polygon that contains the
  goal disk, the goal is surely unreachable (the true free space is smaller);
- if the start's component of box - (union of circumscribed polygons) meets a polygon inside the
  goal disk, the goal is surely reachable (the true free space is larger).

Where neither holds, some cover's inscribed and circumscribed polygons disagree about a contact that
matters: two covers, a cover and a wall, a cover and the start or the goal disk nearer than the
polygons' error. Only the edges at those contacts are split (four ways, so the error there drops
16-fold per round) and the bracket is tried again; a gap or an overlap of ``g`` needs about
``log16(b / g)`` rounds, a few for 1e-6 of the scale. After :data:`MAX_ROUNDS` rounds (a contact
within about 1e-13 of the scale, where float64 cannot tell a touch from an overlap) the answer is
``None``: undecided, and the caller falls back on the exact search.

Only clusters that can cut the start off the goal enter a union (:func:`_separating`): a cluster
of polygons that meets no wall and whose overlap graph has no cycle is contractible (nerve
theorem), so it separates nothing; a cluster that touches no two opposite walls and whose bounding
box holds neither the start nor a point of the goal disk's polygon separates nothing either
(Janiszewski's theorem, :func:`_clusters`). The second rule is applied first to the clusters of
the covers' bounding boxes (:func:`_near_covers`), so on a sparse world most covers never get a
polygon. A GEOS overlay failure ends in ``None``.

A ``deadline`` (a ``time.perf_counter()`` value) is checked between rounds and between GEOS calls
of bounded size (unions of at most :data:`UNION_BATCH` polygons or :data:`UNION_FAN_IN` partial
unions, intersection queries of :data:`QUERY_BATCH`); once it has passed the answer is ``None``
(``by`` "deadline"), never a guess.

Cost: at most two unions per round (16 vertices per cover to begin with). A dense world of 400
covers whose goal is walled off is proved in the first round from the inscribed polygons alone, in
25-30 ms CPU (tests/benchmarks/test_bench_freespace.py); on sparse worlds of the scaling tool's
density the unreachability half costs about 2 ms at 1,000 covers and 20 ms at 10,000.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import shapely

from bench.world import World

__all__ = ["CONTACT_RTOL", "MAX_ROUNDS", "Proof", "prove", "reachable"]

# How deep (fraction of the world's scale) a path may graze a cover and still be free: the optimal
# planner's default clearance_tol, so that both answer the same question.
CONTACT_RTOL = 2e-11
# Vertices of each cover's polygons in the first round.
FIRST_VERTICES = 16
# Rounds of local refinement before giving up (each cuts the error at the contacts 16-fold).
MAX_ROUNDS = 12
# Each edge at an ambiguous contact is split into this many.
SPLIT = 4
# Relative margin that keeps the inscribed polygons strictly inside and the circumscribed ones
# strictly outside despite rounding (far below any error the refinement reaches).
ROUNDING = 1e-13
# Vertices of the goal disk's polygons in the first round (doubled each round the disk matters).
DISK_VERTICES = 64
# Polygons per GEOS union call, partial unions per later call, polygons per intersection query
# (the deadline is checked between calls).
UNION_BATCH = 512
UNION_FAN_IN = 16
QUERY_BATCH = 2048


@dataclass(frozen=True)
class Proof:
    """The verdict on a world's goal: ``reachable`` True, False, or None (undecided), with how.

    ``by`` names the bracket that decided ("inscribed" proves unreachable, "circumscribed" proves
    reachable, "trivial" when the start is in the goal disk) or why nothing was proved
    ("undecided", "not separated" when only unreachability was sought, "deadline" when the
    caller's deadline passed first); ``rounds`` counts the refinement rounds used and
    ``vertices`` the polygon vertices of the last one.
    """

    reachable: bool | None
    by: str
    rounds: int
    vertices: int
    message: str


def _unit_to_world(world: World, i: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Points ``u`` (k, 2) of the unit-circle frames of covers ``i`` (k,) in world coordinates."""
    cov = world.covers
    a, b = cov.semi_axes[i, 0], cov.semi_axes[i, 1]
    c, s = np.cos(cov.angles[i]), np.sin(cov.angles[i])
    lx, ly = a * u[:, 0], b * u[:, 1]
    return np.stack([cov.centers[i, 0] + lx * c - ly * s, cov.centers[i, 1] + lx * s + ly * c], axis=1)


def _world_to_unit(world: World, i: int, p: np.ndarray) -> np.ndarray:
    cov = world.covers
    a, b = cov.semi_axes[i]
    c, s = math.cos(cov.angles[i]), math.sin(cov.angles[i])
    d = np.asarray(p, dtype=float).reshape(-1, 2) - cov.centers[i]
    return np.stack([(d[:, 0] * c + d[:, 1] * s) / a, (-d[:, 0] * s + d[:, 1] * c) / b], axis=1)


def _polygons(world: World, anomalies: list[np.ndarray], shrink: np.ndarray, outside: bool,
              subset: np.ndarray | None = None) -> np.ndarray:
    """The inscribed (or circumscribed, ``outside``) polygons of the covers ``subset`` (all if None),
    a shapely array in the order of ``subset``."""
    idx = np.arange(len(anomalies)) if subset is None else np.asarray(subset)
    counts = np.array([len(anomalies[i]) for i in idx], dtype=int)
    owner = np.repeat(idx, counts)
    theta = np.concatenate([anomalies[i] for i in idx])
    # Next anomaly of the same cover (cyclically): the edge's other end.
    first = np.cumsum(counts) - counts
    nxt = np.arange(len(theta)) + 1
    last = first + counts - 1
    nxt[last] = first
    span = np.mod(theta[nxt] - theta, 2 * np.pi)
    if outside:
        # Tangents at theta and at the next anomaly meet on the bisector at radius 1 / cos(span / 2).
        mid = theta + span / 2
        r_out = shrink[owner] / np.cos(span / 2) * (1.0 + ROUNDING)
        u = np.stack([np.cos(mid), np.sin(mid)], axis=1) * r_out[:, None]
    else:
        r_in = shrink[owner] * (1.0 - ROUNDING)
        u = np.stack([np.cos(theta), np.sin(theta)], axis=1) * r_in[:, None]
    pts = _unit_to_world(world, owner, u)
    # Close each ring: repeat its first vertex at its end.
    ring_index = np.concatenate([np.repeat(np.arange(len(idx)), counts), np.arange(len(idx))])
    closed = np.concatenate([pts, pts[first]])
    order = np.argsort(ring_index, kind="stable")
    rings = shapely.linearrings(closed[order], indices=ring_index[order])
    return shapely.polygons(rings)


def _disk(goal, r: float, m: int, outside: bool):
    """A regular m-gon inscribed in the goal circle, or circumscribed (``outside``)."""
    t = np.linspace(0.0, 2 * np.pi, m, endpoint=False)
    rad = r / math.cos(math.pi / m) * (1 + ROUNDING) if outside else r * (1 - ROUNDING)
    if outside:
        t = t + math.pi / m
    return shapely.Polygon(np.stack([goal[0] + rad * np.cos(t), goal[1] + rad * np.sin(t)], axis=1))


class _PastDeadline(Exception):
    """Raised by :func:`_check` once ``time.perf_counter()`` has passed the caller's deadline."""

    def __init__(self, stage: str):
        super().__init__(stage)
        self.stage = stage


def _check(deadline: float | None, stage: str) -> None:
    if deadline is not None and time.perf_counter() > deadline:
        raise _PastDeadline(stage)


def _clusters(lo: np.ndarray, hi: np.ndarray, ii: np.ndarray, jj: np.ndarray, bounds, start,
              target_bounds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The clusters of items with boxes ``lo``/``hi`` (k, 2) joined by the pairs ``ii``-``jj``
    (i < j): each item's cluster label, and per cluster whether it is *far* and whether its
    graph has a cycle.

    A cluster C is far when it touches no two opposite sides of the bounds' box and its bounding
    box holds neither the start nor a point of the target's bounding box. Such a cluster changes
    no verdict: with Q its bounding box outside the open bounds box (empty, one rectangle, or an
    L around a corner: connected), A = C + Q meets the rest (the other clusters, which C does not
    touch, and everything outside the bounds) exactly in Q; A's holes lie in its bounding box, so
    A does not separate the start from a target point outside it, the rest does not either when
    the verdict without C is "joined", and by Janiszewski's theorem (two closed sets of the sphere
    whose intersection is connected separate no two points that neither separates) neither does
    their union, which is the world with C.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    k = len(lo)
    _, label = connected_components(coo_matrix((np.ones(len(ii)), (ii, jj)), shape=(k, k)), directed=False)
    m = int(label.max()) + 1
    nodes = np.bincount(label, minlength=m)
    cycle = np.bincount(label[ii], minlength=m) >= nodes
    c_lo = np.full((m, 2), np.inf)
    c_hi = np.full((m, 2), -np.inf)
    np.minimum.at(c_lo, label, lo)
    np.maximum.at(c_hi, label, hi)
    x0, y0, x1, y1 = bounds
    opposite = ((c_lo[:, 0] <= x0) & (c_hi[:, 0] >= x1)) | ((c_lo[:, 1] <= y0) & (c_hi[:, 1] >= y1))
    s = np.asarray(start, dtype=float)
    holds_start = np.all((c_lo <= s) & (s <= c_hi), axis=1)
    t_lo, t_hi = np.asarray(target_bounds[:2], dtype=float), np.asarray(target_bounds[2:], dtype=float)
    meets_target = np.all((c_lo <= t_hi) & (t_lo <= c_hi), axis=1)
    far = ~opposite & ~holds_start & ~meets_target
    return label, far, cycle


def _near_covers(world: World, outside: bool, bounds, start, target_bounds) -> np.ndarray:
    """Indices of the covers whose polygons may matter, from the covers' bounding boxes alone.

    The clusters of overlapping boxes are unions of the polygons' own clusters, and a box holds
    its cover's polygons (the circumscribed ones reach at most 1 / cos(pi / FIRST_VERTICES) out):
    a box cluster that is far (:func:`_clusters`) is made of far polygon clusters, and is left
    out before any polygon is built.
    """
    cov = world.covers
    # Refinement only splits edges, so no edge spans more than the first round's 2 pi / FIRST_VERTICES.
    grow = (1.0 + 1e-9) / (math.cos(math.pi / FIRST_VERTICES) if outside else 1.0)
    a, b = cov.semi_axes[:, 0] * grow, cov.semi_axes[:, 1] * grow
    c, s = np.cos(cov.angles), np.sin(cov.angles)
    half = np.stack([np.hypot(a * c, b * s), np.hypot(a * s, b * c)], axis=1)
    # A margin far above the rounding of the polygons' vertices.
    half = half + 1e-9 * (np.abs(cov.centers) + half)
    lo, hi = cov.centers - half, cov.centers + half
    boxes = shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1])
    ii, jj = shapely.STRtree(boxes).query(boxes)
    keep = ii < jj
    label, far, _ = _clusters(lo, hi, ii[keep], jj[keep], bounds, start, target_bounds)
    return np.nonzero(~far[label])[0]


def _meeting_pairs(geoms, deadline: float | None, stage: str) -> tuple[np.ndarray, np.ndarray]:
    """The pairs i < j of ``geoms`` that intersect, queried :data:`QUERY_BATCH` at a time so that
    the deadline is checked between GEOS calls of bounded size."""
    tree = shapely.STRtree(geoms)
    ii, jj = [], []
    for k in range(0, len(geoms), QUERY_BATCH):
        _check(deadline, stage)
        a, b = tree.query(geoms[k:k + QUERY_BATCH], predicate="intersects")
        a = a + k
        keep = a < b
        ii.append(a[keep])
        jj.append(b[keep])
    return np.concatenate(ii), np.concatenate(jj)


def _separating(box, obstacles, start, target, deadline: float | None = None) -> np.ndarray:
    """Which obstacles (convex polygons) belong to a cluster that can cut ``start`` off ``target``.

    Left out are far clusters (:func:`_clusters`) and clusters that meet no wall and whose graph
    of obstacles that meet is a tree. Such a cluster is contractible: by the nerve theorem a union
    of convex sets is homotopy equivalent to its nerve, and a tree has no triangles. The complement
    of a contractible compact set inside the box is connected, and the collar around it is free,
    so dropping such a cluster changes no component's reach (nor whether it meets the goal disk:
    the disk's straight way out of the cluster crosses the collar).
    """
    ii, jj = _meeting_pairs(obstacles, deadline, "the covers' clusters")
    b = shapely.bounds(obstacles)
    lo, hi = b[:, :2], b[:, 2:]
    bounds = box.bounds
    label, far, cycle = _clusters(lo, hi, ii, jj, bounds, shapely.get_coordinates(start)[0],
                                  target.bounds)
    # A convex polygon lies in the open box iff all its vertices do.
    wall = (lo[:, 0] <= bounds[0]) | (lo[:, 1] <= bounds[1]) | (hi[:, 0] >= bounds[2]) | (hi[:, 1] >= bounds[3])
    cut = cycle.copy()
    cut[np.unique(label[wall])] = True
    return (cut & ~far)[label]


def _union(obstacles, deadline: float | None):
    """The union of ``obstacles``: batches of :data:`UNION_BATCH` neighbours (in Z order of their
    boxes), then :data:`UNION_FAN_IN` partial unions at a time, so that the deadline is checked
    between GEOS calls (on a dense 10,000-cover world about 10 % more CPU than one call)."""
    _check(deadline, "the union of the covers")
    if len(obstacles) <= UNION_BATCH:
        return shapely.union_all(obstacles)
    b = shapely.bounds(obstacles)
    mid = (b[:, :2] + b[:, 2:]) / 2
    span = np.maximum(mid.max(axis=0) - mid.min(axis=0), np.finfo(float).tiny)
    q = np.minimum(((mid - mid.min(axis=0)) / span * 65535).astype(np.int64), 65535)
    key = np.zeros(len(q), dtype=np.int64)
    for bit in range(16):
        key |= ((q[:, 0] >> bit) & 1) << (2 * bit) | ((q[:, 1] >> bit) & 1) << (2 * bit + 1)
    parts = obstacles[np.argsort(key, kind="stable")]
    step = UNION_BATCH
    while len(parts) > 1:
        merged = []
        for k in range(0, len(parts), step):
            merged.append(shapely.union_all(parts[k:k + step]))
            _check(deadline, "the union of the covers")
        parts = np.array(merged, dtype=object)
        step = UNION_FAN_IN
    return parts[0]


def _start_component(box, obstacles, start, target, deadline: float | None = None):
    """The component of box - union(obstacles) that holds the start, or None (start covered)."""
    obstacles = obstacles[_separating(box, obstacles, start, target, deadline)]
    if len(obstacles) == 0:
        return box
    covered = _union(obstacles, deadline)
    _check(deadline, "the free space")
    free = shapely.difference(box, covered)
    parts = shapely.get_parts(free)
    hit = shapely.intersects(parts, start)
    if not hit.any():
        return None
    return parts[int(np.argmax(hit))]


def _reaches(world: World, anomalies, shrink, outside: bool, box, start, target,
             deadline: float | None) -> bool:
    """Whether the start's component outside the inscribed (``outside``: circumscribed) polygons
    meets ``target``; only the covers :func:`_near_covers` keeps get polygons."""
    near = _near_covers(world, outside, box.bounds, shapely.get_coordinates(start)[0], target.bounds)
    _check(deadline, "the covers' clusters")
    if len(near) == 0:
        return bool(box.intersects(target))
    polys = _polygons(world, anomalies, shrink, outside, near)
    _check(deadline, "the covers' polygons")
    comp = _start_component(box, polys, start, target, deadline)
    return comp is not None and bool(comp.intersects(target))


def _split_near(anomalies: np.ndarray, centre: float, half_width: float) -> np.ndarray:
    """The anomalies with every edge within ``half_width`` of angle ``centre`` split SPLIT ways."""
    span = np.mod(np.roll(anomalies, -1) - anomalies, 2 * np.pi)
    mid = anomalies + span / 2
    off = np.abs(np.mod(mid - centre + np.pi, 2 * np.pi) - np.pi)
    pick = off <= half_width + span / 2
    if not pick.any():
        pick[int(np.argmin(off))] = True
    extra = [anomalies[pick] + span[pick] * k / SPLIT for k in range(1, SPLIT)]
    return np.sort(np.mod(np.concatenate([anomalies, *extra]), 2 * np.pi))


def _refine(world: World, i: int, anomalies: list[np.ndarray], region) -> None:
    """Split cover i's edges that face ``region`` (a geometry near its boundary)."""
    pts = shapely.get_coordinates(region)
    if len(pts) == 0:
        return
    u = _world_to_unit(world, i, pts)
    ang = np.arctan2(u[:, 1], u[:, 0])
    c = math.atan2(float(np.sin(ang).mean()), float(np.cos(ang).mean()))
    half = float(np.abs(np.mod(ang - c + np.pi, 2 * np.pi) - np.pi).max()) if len(ang) else 0.0
    anomalies[i] = _split_near(anomalies[i], c, min(half, np.pi))


def prove(world: World, tol: float | None = None, max_rounds: int = MAX_ROUNDS,
          only_unreachable: bool = False, deadline: float | None = None) -> Proof:
    """Whether the free space joins the start to the goal disk (see the module docstring).

    ``tol`` (world units): how deep a path may graze a cover; None: ``CONTACT_RTOL * world.scale``.
    ``only_unreachable``: look for a proof of unreachability only (the first round's inscribed
    polygons, half the cost; ``reachable`` is then False or None), for a caller whose own search
    settles the other cases.
    ``deadline``: a ``time.perf_counter()`` value; once it has passed (checked between rounds and
    between the bounded steps of each), the proof stops and answers undecided (``by`` "deadline").
    """
    if tol is None:
        tol = CONTACT_RTOL * world.scale
    s = np.asarray(world.start[:2], dtype=float)
    g = np.asarray(world.goal, dtype=float)
    r = float(world.goal_radius)
    if math.dist(s, g) <= r:
        return Proof(True, "trivial", 0, 0, "the start is within goal_radius of the goal")
    cov = world.covers
    n = len(cov)
    box = shapely.box(*world.bounds)
    start = shapely.Point(s)
    if n == 0:
        return Proof(True, "circumscribed", 0, 0, "no covers: the box is convex")
    shrink = 1.0 - np.minimum(tol / cov.semi_axes.min(axis=1), 0.5)
    base = np.linspace(0.0, 2 * np.pi, FIRST_VERTICES, endpoint=False)
    anomalies = [base] * n  # refinement replaces a cover's array, never edits it
    state = {"round": 0}
    try:
        return _bracket(world, anomalies, shrink, box, start, g, r, max_rounds, only_unreachable,
                        deadline, state)
    except shapely.errors.GEOSException as e:
        # GEOS's overlay gave up on near-degenerate polygons: say so rather than guess.
        return Proof(None, "undecided", 0, 0, f"shapely could not build the union of the covers ({e})")
    except _PastDeadline as stop:
        return Proof(None, "deadline", state["round"], sum(len(t) for t in anomalies),
                     f"stopped at the deadline in round {state['round']} ({stop.stage}): undecided")


def _bracket(world, anomalies, shrink, box, start, g, r, max_rounds, only_unreachable, deadline,
             state) -> Proof:
    disk_m = DISK_VERTICES
    for rnd in range(max_rounds + 1):
        state["round"] = rnd
        _check(deadline, "between rounds")
        verts = sum(len(t) for t in anomalies)
        disk_out = _disk(g, r, disk_m, True)
        if not _reaches(world, anomalies, shrink, False, box, start, disk_out, deadline):
            return Proof(False, "inscribed", rnd, verts,
                         "the free space separates start and goal (proved on the covers' inscribed polygons)")
        if only_unreachable:
            return Proof(None, "not separated", rnd, verts,
                         "the inscribed polygons do not separate start and goal (reachability not checked)")
        if _reaches(world, anomalies, shrink, True, box, start, _disk(g, r, disk_m, False), deadline):
            return Proof(True, "circumscribed", rnd, verts,
                         "a free path joins start and goal (proved outside the covers' circumscribed polygons)")
        if rnd == max_rounds:
            break
        inner = _polygons(world, anomalies, shrink, False)
        outer = _polygons(world, anomalies, shrink, True)
        _check(deadline, "the covers' polygons")
        _refine_ambiguous(world, anomalies, inner, outer, box, start, disk_out, deadline)
        disk_m *= 2
    return Proof(None, "undecided", max_rounds, sum(len(t) for t in anomalies),
                 f"a contact closer than float64 resolves after {max_rounds} refinements")


def _refine_ambiguous(world: World, anomalies, inner, outer, box, start, disk_out,
                      deadline: float | None = None) -> None:
    """Split the edges at every contact where a cover's two polygons disagree."""
    ii, jj = _meeting_pairs(outer, deadline, "refining the contacts")
    unsure = ~shapely.intersects(inner[ii], inner[jj])
    for i, j in zip(ii[unsure], jj[unsure]):
        _check(deadline, "refining the contacts")
        lens = shapely.intersection(outer[i], outer[j])
        _refine(world, int(i), anomalies, lens)
        _refine(world, int(j), anomalies, lens)
    # Walls: the circumscribed polygon leaves the box, the inscribed one does not.
    ring = box.exterior
    wall = np.nonzero(shapely.intersects(outer, ring) & ~shapely.intersects(inner, ring))[0]
    for i in wall:
        _check(deadline, "refining the contacts")
        _refine(world, int(i), anomalies, shapely.difference(outer[i], box))
    # Start and goal disk near a cover.
    for target in (start, disk_out):
        near = np.nonzero(shapely.intersects(outer, target) & ~shapely.intersects(inner, target))[0]
        for i in near:
            _check(deadline, "refining the contacts")
            _refine(world, int(i), anomalies, shapely.intersection(outer[i], target))


def reachable(world: World, tol: float | None = None) -> bool | None:
    """True if a free path joins the start to the goal disk, False if none does, None if a contact
    is too close for float64 to decide (see :func:`prove`)."""
    return prove(world, tol).reachable
