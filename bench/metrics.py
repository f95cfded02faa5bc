"""Metrics of one run, computed from the path and the world: never taken from the planner.

The harness judges the planner's claim: a path that enters a cover or leaves the bounds is
a collision, a path that does not start at the start or ends outside the goal disk is not a
success, whatever the planner said. Then it measures the path: length, the paper's
performance index, the optimality ratio, clearance to the bodies and to the covers along the
densely resampled path, and smoothness (turning, cusps, curvature, OMPL's smoothness).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from bench import geometry
from bench.planner import PlanResult
from bench.world import World

__all__ = [
    "CHORD_SNAP",
    "COLLISION_TOL",
    "CUSP_ANGLE",
    "START_TOL",
    "chord_figures",
    "chord_length",
    "chord_vertices",
    "clearance",
    "collision_tol",
    "evaluate",
    "expected_answer",
    "expected_contradiction",
    "in_goal",
    "is_correct",
    "judge",
    "measure",
    "ompl_smoothness",
    "plan_once",
    "smoothness",
    "start_tol",
    "trace_figures",
]

# Every tolerance below is relative to the world's length scale (World.scale, the bounds
# diagonal), so that a world scaled by any factor gets the same statuses and ratios.
# A path may trace a cover's boundary; numerical integration and arc discretisation put it a
# hair inside. Penetration deeper than this fraction of the scale is a collision (and, however
# thin a cover, deeper than geometry.MAX_PENETRATION of its smaller semi-axis).
COLLISION_RTOL = 2e-8
# How far the first path point may be from the world's start, relative to the scale.
START_RTOL = 2e-8
# Slack of the closed goal-disk test, relative to the scale.
GOAL_RTOL = 1e-11
# COLLISION_RTOL on a world whose diagonal is 50 units (the bundled worlds' order): kept for code
# that has no world at hand; judging uses collision_tol(world).
COLLISION_TOL = COLLISION_RTOL * 50.0
START_TOL = START_RTOL * 50.0


def collision_tol(world: World) -> float:
    """The penetration depth (world units) past which a path collides: COLLISION_RTOL * scale."""
    return COLLISION_RTOL * world.scale


def start_tol(world: World) -> float:
    """How far (world units) a path's first point may be from the start: START_RTOL * scale."""
    return START_RTOL * world.scale


def in_goal(world: World, point) -> bool:
    """Whether a point (x, y[, theta]) is in the goal disk: goal_radius, plus GOAL_RTOL * scale."""
    return math.dist(point[:2], world.goal) <= world.goal_radius + GOAL_RTOL * world.scale


def path_violation(world: World, path: np.ndarray) -> str | None:
    """Why the path is a collision (it leaves the bounds or enters a cover), or None: the one
    test the harness judges by, which a planner may also run on its own path."""
    tol = collision_tol(world)
    if not geometry.polyline_in_bounds(path, world.bounds, tol=tol):
        i = int(np.argmin(geometry.in_bounds(path, world.bounds, tol=tol)))
        return f"path leaves the bounds at ({path[i, 0]:.4g}, {path[i, 1]:.4g})"
    hit = geometry.first_collision(path, world.covers, tol=tol)
    if hit is not None:
        oid = world.obstacles[hit.cover].id
        return f"path enters the cover of {oid!r} at ({hit.point[0]:.4g}, {hit.point[1]:.4g}) on segment {hit.segment}"
    return None


def judge(world: World, result: PlanResult) -> tuple[str, str]:
    """The run's status and message, from the path and the world (the planner's claim is input)."""
    path = np.asarray(result.path, dtype=float)
    claimed, message = result.status, result.message
    if claimed in ("error", "timeout"):
        return claimed, message
    if path.ndim != 2 or path.shape[0] == 0 or path.shape[1] not in (2, 3):
        return "error", f"planner returned no usable path (shape {path.shape}); claimed {claimed}"
    if not np.all(np.isfinite(path)):
        return "error", f"planner returned non-finite coordinates; claimed {claimed}"
    if math.dist(path[0, :2], world.start[:2]) > start_tol(world):
        return "error", (f"path starts at ({path[0, 0]:.4g}, {path[0, 1]:.4g}), not at the start "
                         f"({world.start[0]:.4g}, {world.start[1]:.4g}); claimed {claimed}")
    violation = path_violation(world, path)
    if violation is not None:
        return "collision", f"{violation}; claimed {claimed}"
    reached = in_goal(world, path[-1])
    if claimed == "success" and not reached:
        d = math.dist(path[-1, :2], world.goal)
        return "no_solution", f"path ends {d:.4g} from the goal, outside goal_radius {world.goal_radius:g}"
    if claimed != "success" and reached:
        return "success", f"planner claimed {claimed} but the path reaches the goal"
    return claimed, message


def measure(world: World, result: PlanResult) -> dict[str, Any]:
    """Status, message, path length and performance index of a planner result."""
    status, message = judge(world, result)
    path = np.asarray(result.path, dtype=float)
    usable = path.ndim == 2 and len(path) > 0 and np.all(np.isfinite(path))
    length = geometry.path_length(path) if usable else None
    return {
        "world": world.name,
        "status": status,
        "message": message,
        "path_length": length,
        "performance_index": length / world.straight_distance if length is not None else None,
        "planning_time": float(result.planning_time),
    }


def plan_once(world: World, planner: str, params: Mapping[str, Any] | None = None,
              seed: int = 1, budget: float = 1.0, registry=None, keep_path: bool = False) -> dict[str, Any]:
    """Plan in this process and measure: what `bench plan` prints."""
    from bench.registry import default_registry

    reg = registry or default_registry()
    p = reg.create(planner, world, params)
    t0 = time.perf_counter()
    result = p.plan(world, seed=seed, budget=budget)
    wall = time.perf_counter() - t0
    m = measure(world, result)
    m.update(planner=planner, seed=seed, wall_time=wall)
    if keep_path:
        m["path"] = np.asarray(result.path, dtype=float)
    return m


# A heading change sharper than this between consecutive segments is a cusp (a turn on the spot
# or a reversal, not a curve a unicycle follows at speed).
CUSP_ANGLE = math.pi / 3
# Clearance is sampled along the path at most this fraction of the world's diagonal apart, and
# with at most MAX_CLEARANCE_SAMPLES points (the vertices are always kept, so the exact minimum at
# a vertex is never missed).
CLEARANCE_SPACING = 1.0 / 500
MAX_CLEARANCE_SAMPLES = 20_000
# Consecutive points closer than this fraction of the path's extent (its bounding-box diagonal)
# are one point (a repeated state, not a segment).
DUPLICATE_TOL = 1e-12


def expected_answer(world: World, optimum_status: str | None = None) -> str | None:
    """The ground truth of a world: its ``expected`` label when it has one, else what the exact
    optimum answered (``optimal`` is complete: its no_solution is a proof of unreachability, its
    success proves reachability); None when neither is known (the optimum timed out or failed)."""
    if world.expected:
        return world.expected
    if optimum_status in ("success", "no_solution"):
        return optimum_status
    return None


def expected_contradiction(world: World, registry=None, budget: float = 30.0) -> str | None:
    """Why a world's ``expected`` label contradicts the exact optimum, or None (no label, they
    agree, or no optimum: ``optimal`` is not installed or did not answer within ``budget``)."""
    if not world.expected:
        return None
    from bench.registry import default_registry

    reg = registry or default_registry()
    if "optimal" not in reg:
        return None
    r = reg.create("optimal", world).plan(world, seed=1, budget=budget)
    status, _ = judge(world, r)
    if status not in ("success", "no_solution") or status == world.expected:
        return None
    if status == "success":
        return (f'"expected": "{world.expected}" but the exact optimum reaches the goal '
                f"(length {geometry.path_length(np.asarray(r.path, dtype=float)):.4g}); the judge uses the label")
    return (f'"expected": "{world.expected}" but the exact optimum proves the goal unreachable; '
            f"the judge uses the label")


def is_correct(world: World, status: str, proved: bool = False, expected: str | None = None) -> bool:
    """Success on a reachable world; a *proved* no_solution on an unreachable one.

    ``expected`` is the ground truth (:func:`expected_answer`); without it the world's label is
    used and an unlabelled world counts as reachable. A no_solution without a proof (a sampling
    planner that found nothing, a field planner stuck) is never a correct answer.
    """
    answer = expected or world.expected or "success"
    if answer == "no_solution":
        return status == "no_solution" and bool(proved)
    return status == "success"


def _xy(path) -> np.ndarray:
    """The path's positions with repeated points removed: (M, 2)."""
    return _xy_seg(path)[0]


def _xy_seg(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_xy`, the lengths of its segments and those of the path's own positions (the
    same array when nothing was removed), each as ``np.hypot(*np.diff(p, axis=0).T)``: the
    metrics below share them instead of computing them again."""
    # contiguous (a path's third column, the heading, would make every step below strided);
    # the extent from each column's max and min (a reduction along axis 0 of an (N, 2) array
    # costs ten times as much)
    p = np.ascontiguousarray(np.asarray(path, dtype=float)[:, :2])
    if len(p) < 2:
        return p, np.zeros(0), np.zeros(0)
    x, y = p[:, 0], p[:, 1]
    extent = float(np.hypot(x.max() - x.min(), y.max() - y.min()))
    seg = np.hypot(*np.diff(p, axis=0).T)
    keep = np.empty(len(p), dtype=bool)
    keep[0] = True
    np.greater(seg, DUPLICATE_TOL * extent, out=keep[1:])
    if keep.all():
        return p, seg, seg
    xy = p[keep]
    return xy, np.hypot(*np.diff(xy, axis=0).T), seg


def _body_distance(points: np.ndarray, world: World) -> np.ndarray:
    """Signed Euclidean distance from each point to the nearest obstacle body (negative inside)."""
    d = np.full(len(points), np.inf)
    if len(world.body_ellipses):
        d = np.minimum(d, geometry.nearest_cover_distance(points, world.body_ellipses)[0])
    if world.body_polygons:
        import shapely

        pts = shapely.points(points)
        for verts in world.body_polygons:
            poly = shapely.Polygon(verts)
            dp = shapely.distance(pts, poly.exterior)
            d = np.minimum(d, np.where(shapely.contains(poly, pts), -dp, dp))
    return d


def _distances(world: World, queries: list[np.ndarray | None]) -> list[np.ndarray | None]:
    """[distance to the bodies of queries[0], distance to the covers of queries[1]] (a None
    query is skipped); with ellipse bodies only, both share one exact solve
    (:func:`geometry.nearest_cover_distances`), each value the same as on its own."""
    body_q, cover_q = queries
    if body_q is not None and cover_q is not None and len(world.body_ellipses) and not world.body_polygons:
        (d_body, _), (d_cover, _) = geometry.nearest_cover_distances(
            [(body_q, world.body_ellipses), (cover_q, world.covers)])
        return [np.minimum(np.full(len(body_q), np.inf), d_body), d_cover]
    return [None if body_q is None else _body_distance(body_q, world),
            None if cover_q is None else geometry.nearest_cover_distance(cover_q, world.covers)[0]]


def clearance(world: World, path) -> dict[str, float | None]:
    """Minimum and arc-length-weighted mean clearance of the robot centre along the path, to the
    obstacle bodies (``min_clearance``, ``mean_clearance``) and to the safety covers
    (``min_cover_clearance``, ...). None for a world without obstacles (the clearance is infinite)."""
    xy, seg, _ = _xy_seg(path)
    return _clearance_of(world, xy, seg)


def _arc_length(p: np.ndarray) -> np.ndarray:
    """Cumulative arc length at each vertex of a polyline (N, 2), 0 at the first."""
    return _arc_length_of(np.hypot(*np.diff(p, axis=0).T))


def _arc_length_of(seg: np.ndarray) -> np.ndarray:
    """:func:`_arc_length` from the polyline's segment lengths."""
    s = np.empty(len(seg) + 1)
    s[0] = 0.0
    np.cumsum(seg, out=s[1:])
    return s


def _clearance_of(world: World, xy: np.ndarray, seg: np.ndarray) -> dict[str, float | None]:
    """:func:`clearance` of the positions ``xy`` (repeated points already removed), whose
    segment lengths are ``seg``."""
    out: dict[str, float | None] = dict.fromkeys(
        ("min_clearance", "mean_clearance", "min_cover_clearance", "mean_cover_clearance"))
    if not len(world.obstacles) or not len(xy):
        return out
    x0, y0, x1, y1 = world.bounds
    length = float(np.sum(seg))  # geometry.path_length(xy)
    spacing = max(math.hypot(x1 - x0, y1 - y0) * CLEARANCE_SPACING, length / MAX_CLEARANCE_SAMPLES)
    pts, w, sample_seg = geometry._resample(xy, spacing, seg)
    total = float(w.sum())
    vertex_s = _arc_length_of(seg)
    sample_s = _arc_length_of(sample_seg)
    ds = _distances(world, [pts, pts])
    mins = _refine_mins(world, xy, vertex_s, sample_s, ds)
    for prefix, d, best in zip(("", "cover_"), ds, mins):
        out[f"min_{prefix}clearance"] = best
        out[f"mean_{prefix}clearance"] = float(np.dot(d, w) / total) if total > 0 else float(d[0])
    return out


def _refine_mins(world: World, xy: np.ndarray, vertex_s: np.ndarray, sample_s: np.ndarray,
                 ds: list[np.ndarray], k: int = 33) -> list[float]:
    """The minimum of each distance (to the bodies, to the covers) along the path near its
    smallest sample, to well below the sample spacing: the distance is smooth between samples,
    so k points across the bracket cut its error ~k^2-fold. Inside an obstacle the distance has
    a kink (the medial axis): 3 rounds there instead of 1. Both refine side by side, sharing
    each round's exact solve."""
    best, rounds, brackets = [], [], []
    for d in ds:
        i = int(np.argmin(d))
        best.append(float(d[i]))
        rounds.append(1 if d[i] >= 0 else 3)
        brackets.append((sample_s[max(i - 1, 0)], sample_s[min(i + 1, len(sample_s) - 1)]))
    for r in range(max(rounds)):
        grids = [np.linspace(lo, hi, k) if r < n else None for (lo, hi), n in zip(brackets, rounds)]
        qs = [None if s is None else np.column_stack([np.interp(s, vertex_s, xy[:, 0]),
                                                      np.interp(s, vertex_s, xy[:, 1])]) for s in grids]
        for j, d in enumerate(_distances(world, qs)):
            if d is None:
                continue
            m = int(np.argmin(d))
            best[j] = min(best[j], float(d[m]))
            brackets[j] = (grids[j][max(m - 1, 0)], grids[j][min(m + 1, k - 1)])
    return best


def ompl_smoothness(path) -> float:
    """OMPL's ``PathGeometric::smoothness()`` on the positions: for each pair of consecutive
    segments a, b with c the distance between their outer ends, the outside angle
    ``pi - acos((a^2 + b^2 - c^2) / 2ab)`` normalised to ``k = 2 angle / (a + b)``, summed as k^2.
    Pairs with ``acos`` argument outside (-1, 1) (straight or a degenerate triangle) add nothing,
    as in OMPL. 0 for a straight path; smaller is smoother."""
    p = np.asarray(path, dtype=float)[:, :2]
    return _ompl_smoothness_of(p, np.hypot(*np.diff(p, axis=0).T) if len(p) >= 3 else None)


def _ompl_smoothness_of(p: np.ndarray, seg: np.ndarray | None) -> float:
    """:func:`ompl_smoothness` of the positions ``p`` (N, 2) whose segment lengths are ``seg``."""
    if len(p) < 3:
        return 0.0
    a, b = seg[:-1], seg[1:]
    c = np.hypot(*(p[2:] - p[:-2]).T)
    with np.errstate(divide="ignore", invalid="ignore"):
        cos_value = (a * a + b * b - c * c) / (2.0 * a * b)
        ok = (cos_value > -1.0) & (cos_value < 1.0)
        angle = math.pi - np.arccos(np.where(ok, cos_value, 0.0))
        k = 2.0 * angle / (a + b)
    return float(np.sum(np.where(ok, k * k, 0.0)))


def smoothness(path) -> dict[str, float | int | None]:
    """Turning figures of the path's positions: ``total_turning`` (sum of |wrapped heading
    change| between consecutive segments, rad), ``angle_over_length`` (that over the length),
    ``cusps`` (heading changes above :data:`CUSP_ANGLE`), ``max_curvature`` (largest discrete
    curvature ``2 |turn| / (a + b)`` at a vertex between segments of lengths a and b) and
    ``smoothness`` (:func:`ompl_smoothness`)."""
    xy, seg, _ = _xy_seg(path)
    return _smoothness_of(xy, seg)


def _smoothness_of(xy: np.ndarray, seg: np.ndarray) -> dict[str, float | int | None]:
    """:func:`smoothness` of the positions ``xy`` (repeated points already removed), whose
    segment lengths are ``seg``."""
    if len(xy) < 2:
        return {"total_turning": None, "angle_over_length": None, "cusps": None,
                "max_curvature": None, "smoothness": None}
    d = np.diff(xy, axis=0)
    turn = np.abs(geometry.wrap_angle(np.diff(np.arctan2(d[:, 1], d[:, 0]))))
    length = float(seg.sum())
    total = float(turn.sum())
    curvature = 2.0 * turn / (seg[:-1] + seg[1:]) if len(turn) else np.zeros(0)
    return {
        "total_turning": total,
        "angle_over_length": total / length if length > 0 else None,
        "cusps": int(np.count_nonzero(turn > CUSP_ANGLE)),
        "max_curvature": float(curvature.max()) if len(curvature) else 0.0,
        "smoothness": _ompl_smoothness_of(xy, seg),
    }


def _count(v: Any) -> int | None:
    if isinstance(v, bool):
        return None
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, float) and v.is_integer():
        return int(v)
    if isinstance(v, (list, tuple)):
        return len(v)
    return None


def _progress(v: Any) -> list[list[float]]:
    """Anytime progress as [[time_s, best_cost], ...]: from a list of pairs or {time: [], cost: []}."""
    if isinstance(v, Mapping):
        times = v.get("time") or v.get("times") or []
        costs = v.get("cost") or v.get("best_cost") or v.get("costs") or []
        v = list(zip(times, costs))
    out = []
    for item in v or []:
        if isinstance(item, Mapping):
            item = (item.get("time"), item.get("best_cost", item.get("cost")))
        try:
            t, c = float(item[0]), item[1]
            c = None if c is None or not math.isfinite(float(c)) else float(c)
        except (TypeError, ValueError, IndexError):
            continue
        if math.isfinite(t):
            out.append([t, c])
    return out


def trace_figures(trace: Mapping[str, Any]) -> dict[str, Any]:
    """Planner-specific figures from the trace: ``dummy_targets`` and ``segments`` (a count or a
    list), ``lyapunov_share`` (the share of time the Lyapunov function decreases: a number, or
    ``lyapunov.share_decreasing``) and ``progress`` (anytime best cost over time)."""
    share = trace.get("lyapunov_share")
    lyapunov = trace.get("lyapunov")
    if share is None and isinstance(lyapunov, Mapping):
        share = lyapunov.get("share_decreasing")
    try:
        share = float(share) if share is not None and not isinstance(share, bool) else None
        share = share if share is not None and math.isfinite(share) else None
    except (TypeError, ValueError):
        share = None
    return {
        "dummy_targets": _count(trace.get("dummy_targets", trace.get("n_dummy_targets"))),
        "segments": _count(trace.get("segments", trace.get("n_segments"))),
        "lyapunov_share": share,
        "progress": _progress(trace.get("progress", trace.get("anytime_progress"))),
    }


def evaluate(world: World, result: PlanResult, optimal_length: float | None = None,
             complete: bool = False) -> dict[str, Any]:
    """Every harness metric of one planner result: judged status, ``proved``, ``correct``,
    length, PI, optimality ratio (successful runs only), clearance, smoothness and the trace
    figures. ``complete``: the planner's class declares itself complete, so its no_solution
    with ``proved=True`` is recorded as a proof; anyone else's claim of a proof is ignored."""
    status, message = judge(world, result)
    proved = bool(complete) and status == "no_solution" and bool(getattr(result, "proved", False))
    path = np.asarray(result.path, dtype=float) if _is_array_like(result.path) else np.zeros((0, 2))
    shaped = path.ndim == 2 and path.shape[1:] in ((2,), (3,))
    usable = shaped and len(path) > 0 and bool(np.all(np.isfinite(path)))
    out: dict[str, Any] = {
        "status": status, "message": message, "claimed_status": result.status,
        "proved": proved, "correct": is_correct(world, status, proved),
        "path": path if shaped else np.zeros((0, 2)), "path_points": len(path) if shaped else 0,
        "path_length": None, "performance_index": None, "optimality_ratio": None,
        "optimal_length": optimal_length,
    }
    if usable:
        xy, seg, path_seg = _xy_seg(path)  # once for all: the path's length, clearance, smoothness
        length = float(np.sum(path_seg))  # geometry.path_length(path)
        straight = world.straight_distance
        out["path_length"] = length
        out["performance_index"] = length / straight if straight > 0 else None
        if status == "success" and optimal_length:
            out["optimality_ratio"] = length / optimal_length
        out.update(_clearance_of(world, xy, seg))
        out.update(_smoothness_of(xy, seg))
    trace = result.trace if isinstance(result.trace, Mapping) else {}
    out.update(trace_figures(trace))
    out.update(chord_figures(world, path if usable else None, trace, status))
    return out


def _is_array_like(x: Any) -> bool:
    try:
        np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return False
    return True


# --- The paper's own path length: straight chords between segment starts, the last to T ------
#
# Every segment length of the paper's Tables I-IV whose two end points are printed equals the
# straight chord between them: row k's length is |P_k P_{k+1}|, where P_k is row k's initial
# condition of ODE45 (the point where segment k starts), and the last row's length is
# |P_last T|, to the target point T itself (Table I's last two rows: 2.2134 to an unprinted point,
# then 14.4907 to T). The paper's path length is therefore
#     L_chord = sum_k |P_k P_{k+1}| + |P_n T|,
# and its PI (section 8) is L_chord / |R T|. The points P_k are read off the path: the planner's
# trace says where its segments start (``trace["segments"]``: rows [x, y, theta, length], the
# dummy-target planner's ODE initial conditions), each is matched to the path vertex it names and
# the chords join those vertices. A segment start that is not a vertex of the returned path is a
# false claim, and no chord length is computed.

# A segment start matches a path vertex within this fraction of the world's bounds diagonal.
CHORD_SNAP = 1e-9


def chord_length(points, goal) -> float:
    """Sum of straight chords through ``points`` (N, >= 2 columns), the last one ending at ``goal``.

    >>> chord_length([[0, 0], [3, 4]], (3, 8))
    9.0
    """
    p = np.asarray(points, dtype=float)[:, :2]
    if len(p) == 0:
        raise ValueError("chord_length needs at least one point")
    q = np.vstack([p, np.asarray(goal, dtype=float)[None, :2]])
    return float(np.hypot(*np.diff(q, axis=0).T).sum())


def chord_vertices(path, starts, tol: float) -> list[int] | None:
    """Indices of the path vertices at the segment starts, in order; None if a start is not a
    vertex of the path (within ``tol``) at or after the previous one."""
    xy = np.asarray(path, dtype=float)[:, :2]
    starts = np.asarray(starts, dtype=float).reshape(-1, 2)
    # each start searches from the vertex the previous one matched; up to a million pairs, all
    # the distances come from one array operation (the same values as one start at a time)
    dense = len(starts) * len(xy) <= 1_000_000
    if dense and len(xy):
        # a start that is a vertex exactly (a planner's own point: the usual case) is at distance
        # 0 from it, and nothing is nearer: the argmin below picks its first equal vertex, which
        # equality tests find at a fraction of the distances' cost
        equal = xy[None, :, 0] == starts[:, None, 0]
        equal &= xy[None, :, 1] == starts[:, None, 1]
        if equal.any(axis=1).all():
            first = equal.argmax(axis=1)
            if np.all(first[1:] >= first[:-1]):
                return None if 0.0 > tol else first.tolist()
    dist = np.hypot(xy[None, :, 0] - starts[:, None, 0], xy[None, :, 1] - starts[:, None, 1]) if dense else None
    if dist is not None and len(xy):
        # each start's nearest vertex over the whole path (the first of equal ones); when these
        # never go back, the search from the previous match finds the same vertex (nothing
        # before it in the searched range is as near), so one argmin per row decides them all
        first = np.argmin(dist, axis=1)
        if np.all(first[1:] >= first[:-1]):
            if np.any(dist[np.arange(len(starts)), first] > tol):
                return None
            return first.tolist()
    out: list[int] = []
    lo = 0
    for i, s in enumerate(starts):
        d = dist[i, lo:] if dist is not None else np.hypot(xy[lo:, 0] - s[0], xy[lo:, 1] - s[1])
        if not len(d):
            return None
        k = int(np.argmin(d))
        if d[k] > tol:
            return None
        out.append(lo + k)
        lo += k
    return out


def _segment_starts(trace: Mapping[str, Any]) -> np.ndarray | None:
    segs = trace.get("segments")
    if not isinstance(segs, (list, tuple)) or not segs:
        return None
    try:
        starts = np.array([[float(s[0]), float(s[1])] for s in segs])
    except (TypeError, ValueError, IndexError):
        return None
    return starts if np.all(np.isfinite(starts)) else None


def chord_figures(world: World, path, trace: Mapping[str, Any], status: str) -> dict[str, float | None]:
    """``chord_length`` and ``chord_performance_index`` (the paper's convention, see above) of a
    successful run whose trace reports segments; None for every other run."""
    none = {"chord_length": None, "chord_performance_index": None}
    starts = _segment_starts(trace) if status == "success" and path is not None else None
    if starts is None:
        return none
    x0, y0, x1, y1 = world.bounds
    idx = chord_vertices(path, starts, CHORD_SNAP * math.hypot(x1 - x0, y1 - y0))
    if idx is None or idx[0] != 0:
        return none
    length = chord_length(np.asarray(path, dtype=float)[idx], world.goal)
    straight = world.straight_distance
    pi = length / straight if straight > 0 else None
    return {"chord_length": length, "chord_performance_index": pi}
