"""Seeded world generators (random, cluttered, trap, wall, corridor, maze) and the standard suites.

Every world is a navbench-world/1 document built from one ``numpy.random.Generator``
(PCG64 through :func:`numpy.random.default_rng`) seeded by ``(seed, index, attempt)``, with
every coordinate rounded to :data:`DECIMALS` places, so the same seed writes byte-identical
files on every machine. A generated world is validated by the world loader, its start and
goal are kept at least :data:`CLEARANCE_RADII` robot radii from every cover, and whether its goal
is reachable is decided as the optimal planner would decide it, but proved from the free space's
components (:mod:`bench.freespace`, milliseconds where the planner needs seconds on dense worlds;
the planner itself runs only when that proof is undecided): a world that should be solvable but is
not is regenerated with the next attempt number; a world whose point is to be unsolvable (a closed
wall) is labelled ``"expected": "no_solution"`` and must be proved so.

Bodies of walls and traps are chains of overlapping ellipses (the paper's obstacles are
ellipses); every width quoted here (corridor, gap, trap mouth) is free space between
*covers* (body + safety), the space the robot's centre may use, and is given in robot
diameters (2 * robot_radius) where the option says so.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bench import geometry
from bench.world import FORMAT, World, WorldError, dump_world, parse_world

__all__ = [
    "CLEARANCE_RADII",
    "DECIMALS",
    "GENERATOR",
    "KINDS",
    "STANDARD_SUITE",
    "GeneratedWorld",
    "GenerationError",
    "generate_detailed",
    "generate_world",
    "generate_worlds",
    "make_standard_suite",
    "optimal_checker",
    "reachability_checker",
    "write_worlds",
]

GENERATOR = "bench.generate/1"
DECIMALS = 4
# Start and goal keep at least this many robot radii from every cover.
CLEARANCE_RADII = 4.0
# Bodies are placed at least this far (world units) inside the bounds' edges from start/goal.
EDGE_MARGIN = 2.5
MAX_ATTEMPTS = 40
CHECK_BUDGET = 20.0


class GenerationError(ValueError):
    """Bad generator parameters, or a world that could not be generated and checked."""


# ----------------------------------------------------------------------------------------
# parameters

COMMON = {
    "size": (50.0, 40.0),
    "safety": 0.5,
    "robot_radius": 0.3,
    "goal_radius": 0.5,
}

KIND_DEFAULTS: dict[str, dict[str, Any]] = {
    "random": {"obstacles": 25},
    "cluttered": {"obstacles": 25},
    "trap": {"traps": 1, "shape": "mixed", "obstacles": 0},
    "wall": {"walls": 1, "opening": "mixed", "closed": 0.0, "obstacles": 0},
    "corridor": {"width": 2.0, "corridors": 1},
    "maze": {"walls": 4},
}
KINDS = tuple(KIND_DEFAULTS)

KIND_HELP = {
    "random": "OBSTACLES ellipses of random size and rotation, placed uniformly",
    "cluttered": "OBSTACLES ellipses in dense clusters of overlapping covers (the paper's clusters)",
    "trap": "TRAPS U- or V-shaped traps facing the start on the start-goal line (+ OBSTACLES)",
    "wall": "WALLS long walls across the start-goal line, each with a gap or an end opening "
            "(+ OBSTACLES); CLOSED is the chance that a world is sealed (expected no_solution)",
    "corridor": "CORRIDORS barriers, each passable only through a passage WIDTH robot diameters wide",
    "maze": "WALLS walls with gaps on alternating sides, so the shortest path winds",
}


def _check_params(kind: str, params: Mapping[str, Any]) -> dict[str, Any]:
    if kind not in KIND_DEFAULTS:
        raise GenerationError(f"unknown world kind {kind!r}; known kinds: {', '.join(KINDS)}")
    allowed = {**COMMON, **KIND_DEFAULTS[kind]}
    out = dict(allowed)
    for k, v in params.items():
        if v is None:
            continue
        if k not in allowed:
            raise GenerationError(f"{kind}: unknown parameter {k!r} (known: {', '.join(sorted(allowed))})")
        out[k] = v

    def fail(k: str, what: str):
        raise GenerationError(f"{kind}: {k}: expected {what}, got {json.dumps(out[k], default=str)}")

    def is_num(x) -> bool:
        return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)

    size = out["size"]
    if not (isinstance(size, (list, tuple)) and len(size) == 2 and all(is_num(x) and x > 0 for x in size)):
        fail("size", "two positive numbers W H")
    out["size"] = (float(size[0]), float(size[1]))
    if min(out["size"]) < 4 * EDGE_MARGIN:
        fail("size", f"W and H of at least {4 * EDGE_MARGIN:g}")
    for k in ("safety", "robot_radius"):
        if not (is_num(out[k]) and out[k] >= 0):
            fail(k, "a non-negative number")
        out[k] = float(out[k])
    if not (is_num(out["goal_radius"]) and out["goal_radius"] > 0):
        fail("goal_radius", "a positive number")
    out["goal_radius"] = float(out["goal_radius"])
    for k in ("obstacles", "traps", "walls", "corridors"):
        if k in out:
            v = out[k]
            if not (is_num(v) and float(v).is_integer() and v >= 0):
                fail(k, "a whole number >= 0")
            out[k] = int(v)
    for k in ("traps", "walls", "corridors"):
        if k in out and out[k] < 1:
            fail(k, "a whole number >= 1")
    if "width" in out:
        if not (is_num(out["width"]) and out["width"] > 0):
            fail("width", "a positive number of robot diameters")
        if out["robot_radius"] <= 0:
            fail("robot_radius", "a positive number (a corridor width is given in robot diameters)")
        out["width"] = float(out["width"])
    if "closed" in out:
        if not (is_num(out["closed"]) and 0 <= out["closed"] <= 1):
            fail("closed", "a probability between 0 and 1")
        out["closed"] = float(out["closed"])
    if "shape" in out and out["shape"] not in ("U", "V", "mixed"):
        fail("shape", "one of U, V, mixed")
    if "opening" in out and out["opening"] not in ("gap", "end", "mixed"):
        fail("opening", "one of gap, end, mixed")
    return out


# ----------------------------------------------------------------------------------------
# building blocks (body ellipses as (cx, cy, a, b, angle))

Body = tuple[float, float, float, float, float]


@dataclass
class _Layout:
    """What a kind's builder returns: bodies, start, goal, an expected label and a summary."""

    bodies: list[Body]
    start: tuple[float, float]
    goal: tuple[float, float]
    expected: str | None = None
    summary: str = ""
    keepouts: list[tuple[float, float, float]] = field(default_factory=list)


def _chain(p, q, half_thickness: float, max_semi: float = 2.5) -> list[Body]:
    """Overlapping ellipses whose union runs from tip ``p`` to tip ``q`` (bodies, not covers).

    Centres are spaced at most 1.4 semi-major axes apart, so neighbours overlap and the
    chain's waist between two centres keeps at least 70 % of its thickness: no leak.
    """
    p, q = np.asarray(p, float), np.asarray(q, float)
    length = float(np.hypot(*(q - p)))
    d = (q - p) / length
    ang = math.atan2(d[1], d[0])
    a = max(min(max_semi, length / 2), half_thickness)
    if length <= 2 * a:
        centers = [(p + q) / 2]
        a = max(length / 2, half_thickness)
    else:
        n = math.ceil((length - 2 * a) / (1.4 * a)) + 1
        centers = [p + d * (a + (length - 2 * a) * k / (n - 1)) for k in range(n)]
    return [(float(c[0]), float(c[1]), a, half_thickness, ang) for c in centers]


def _frame(start, goal):
    """Origin, unit vector along start->goal, unit normal, and the start-goal distance."""
    s, g = np.asarray(start, float), np.asarray(goal, float)
    dist = float(np.hypot(*(g - s)))
    eu = (g - s) / dist
    ev = np.array([-eu[1], eu[0]])
    return s, eu, ev, dist


def _covers(bodies: Iterable[Body], safety: float) -> geometry.Ellipses:
    bodies = list(bodies)
    if not bodies:
        return geometry.Ellipses.empty()
    b = np.array(bodies, float)
    return geometry.Ellipses.from_arrays(b[:, :2], b[:, 2:4] + safety, b[:, 4])


def _clearance_ok(bodies: list[Body], points, safety: float, clearance: float) -> bool:
    if not bodies:
        return True
    # A cover lies within its larger semi-axis (+ safety) of its centre, so a point farther than that
    # plus the clearance (and a margin far above the exact distance's rounding) is clear without the
    # exact distance; the rest get it. The verdict, hence every seed's draws, is the exact test's.
    def surely_clear(px, py, cx, cy, a, b) -> bool:
        reach = max(a, b) + safety
        d = math.hypot(px - cx, py - cy)
        return d - reach >= clearance + 1e-9 * (d + reach)

    if all(surely_clear(px, py, cx, cy, a, b) for cx, cy, a, b, _ in bodies for px, py in points):
        return True
    d = geometry.signed_distance(np.asarray(points, float), _covers(bodies, safety))
    return bool(d.min() >= clearance)


def _random_ellipses(rng: np.random.Generator, n: int, region, semi_range, aspect_range,
                     avoid_points, safety: float, clearance: float,
                     keepouts: list[tuple[float, float, float]] = (),
                     centers: Callable[[], np.ndarray] | None = None) -> list[Body]:
    """``n`` ellipses with uniform centres in ``region`` (or drawn by ``centers``), semi-major in
    ``semi_range``, minor/major in ``aspect_range`` and uniform rotation; a draw whose cover comes
    within ``clearance`` of a point in ``avoid_points`` or into a keep-out disc is drawn again."""
    x0, y0, x1, y1 = region
    out: list[Body] = []
    tries = 0
    while len(out) < n:
        tries += 1
        if tries > 200 * max(n, 1):
            raise GenerationError(f"could not place {n} obstacles away from the start, goal and "
                                  f"structures (placed {len(out)}); use fewer obstacles or a larger size")
        c = centers() if centers is not None else rng.uniform((x0, y0), (x1, y1))
        a = rng.uniform(*semi_range)
        b = a * rng.uniform(*aspect_range)
        ang = rng.uniform(0.0, math.pi)
        body = (float(c[0]), float(c[1]), float(a), float(b), float(ang))
        reach = a + safety
        if any(math.hypot(c[0] - kx, c[1] - ky) < kr + reach for kx, ky, kr in keepouts):
            continue
        if not _clearance_ok([body], avoid_points, safety, clearance):
            continue
        out.append(body)
    return out


def _choice(rng: np.random.Generator, n: int) -> int:
    """A uniform index in range(n) from one uniform draw."""
    return min(int(rng.random() * n), n - 1)


def _start_goal(rng, size, spread: float):
    """Start near the left edge, goal near the right edge, heights uniform in the middle band."""
    W, H = size
    lo, hi = 0.5 - spread / 2, 0.5 + spread / 2
    start = (EDGE_MARGIN, float(rng.uniform(lo * H, hi * H)))
    goal = (W - EDGE_MARGIN, float(rng.uniform(lo * H, hi * H)))
    return start, goal


# ----------------------------------------------------------------------------------------
# kinds

def _build_random(rng, p) -> _Layout:
    W, H = p["size"]
    start, goal = _start_goal(rng, p["size"], 0.6)
    clear = CLEARANCE_RADII * p["robot_radius"]
    scale = min(W, H) / 40.0
    bodies = _random_ellipses(rng, p["obstacles"], (0, 0, W, H), (0.5 * scale, 2.5 * scale), (0.2, 1.0),
                              [start, goal], p["safety"], clear)
    return _Layout(bodies, start, goal, summary=f"{p['obstacles']} random ellipses placed uniformly")


def _build_cluttered(rng, p) -> _Layout:
    W, H = p["size"]
    start, goal = _start_goal(rng, p["size"], 0.6)
    clear = CLEARANCE_RADII * p["robot_radius"]
    scale = min(W, H) / 40.0
    n = p["obstacles"]
    n_clusters = max(1, round(n / 6))
    cluster_centers = rng.uniform((0.15 * W, 0.15 * H), (0.85 * W, 0.85 * H), size=(n_clusters, 2))
    spread = 3.0 * scale

    def around_a_cluster() -> np.ndarray:
        # Uniform in a disc around a uniformly chosen cluster centre (only uniform draws, whose
        # PCG64 streams numpy keeps stable).
        k = _choice(rng, n_clusters)
        rad, phi = spread * math.sqrt(rng.random()), rng.uniform(0.0, 2 * math.pi)
        return cluster_centers[k] + np.array([rad * math.cos(phi), rad * math.sin(phi)])

    bodies = _random_ellipses(rng, n, (0, 0, W, H), (0.6 * scale, 2.0 * scale), (0.3, 1.0),
                              [start, goal], p["safety"], clear, centers=around_a_cluster)
    return _Layout(bodies, start, goal,
                   summary=f"{n} ellipses in {n_clusters} clusters of overlapping covers")


def _u_trap(rng, s: float):
    """A U in its own frame (u towards the goal, v across): bodies, extent behind and ahead of
    the back bar's centre line, and half-width. Widths are free space between covers."""
    mouth = rng.uniform(4.0, 8.0)   # free width between the arms' covers
    depth = rng.uniform(4.0, 8.0)   # free depth from the mouth to the back bar's cover
    t = rng.uniform(0.3, 0.6)       # body half-thickness of the bars
    arm_v = mouth / 2 + s + t
    outer = arm_v + t
    back = _chain((0.0, -outer), (0.0, outer), t)
    front = -(t + s + depth)
    arms = _chain((front, arm_v), (0.0, arm_v), t) + _chain((front, -arm_v), (0.0, -arm_v), t)
    return back + arms, -front + s, t + s, outer + s, mouth


def _v_trap(rng, s: float):
    """A V with its apex towards the goal and its mouth facing the start."""
    half = math.radians(rng.uniform(25.0, 40.0))
    arm = rng.uniform(6.0, 10.0)
    t = rng.uniform(0.3, 0.6)
    tip = (-arm * math.cos(half), arm * math.sin(half))
    bodies = _chain(tip, (0.0, 0.0), t) + _chain((tip[0], -tip[1]), (0.0, 0.0), t)
    mouth = 2 * arm * math.sin(half) - 2 * (t + s)
    return bodies, arm * math.cos(half) + t + s, t + 2 * s, arm * math.sin(half) + t + s, mouth


def _place(bodies_local, origin, eu, ev) -> list[Body]:
    base = math.atan2(eu[1], eu[0])
    out = []
    for u, v, a, b, ang in bodies_local:
        c = origin + u * eu + v * ev
        out.append((float(c[0]), float(c[1]), a, b, ang + base))
    return out


def _build_trap(rng, p) -> _Layout:
    W, H = p["size"]
    s = p["safety"]
    start, goal = _start_goal(rng, p["size"], 0.2)
    origin, eu, ev, dist = _frame(start, goal)
    n = p["traps"]
    lo, hi = 0.2 * dist, dist - max(4.0, CLEARANCE_RADII * p["robot_radius"] + 2 * s)
    slot = (hi - lo) / n
    bodies: list[Body] = []
    keepouts: list[tuple[float, float, float]] = []
    shapes = []
    for i in range(n):
        shape = p["shape"] if p["shape"] != "mixed" else ("U" if rng.random() < 0.5 else "V")
        for _ in range(50):
            local, behind, ahead, half_w, mouth = (_u_trap if shape == "U" else _v_trap)(rng, s)
            if behind + ahead <= slot:
                break
        else:
            raise GenerationError(f"trap: {n} traps do not fit on a start-goal line {dist:.3g} long; "
                                  f"use fewer traps or a larger size")
        u = rng.uniform(lo + i * slot + behind, lo + (i + 1) * slot - ahead)
        # The start-goal line enters the mouth: the trap's axis stays within a quarter mouth of it.
        v = rng.uniform(-mouth / 4, mouth / 4)
        centre = origin + u * eu + v * ev
        bodies += _place(local, centre, eu, ev)
        mid = centre + (ahead - behind) / 2 * eu
        keepouts.append((float(mid[0]), float(mid[1]), math.hypot((behind + ahead) / 2, half_w) + 1.0))
        shapes.append(shape)
    clear = CLEARANCE_RADII * p["robot_radius"]
    extra = _random_ellipses(rng, p["obstacles"], (0, 0, W, H), (0.5, 2.0), (0.2, 1.0),
                             [start, goal], s, clear, keepouts)
    summary = f"{n} trap(s) ({', '.join(shapes)}) facing the start on the start-goal line"
    if extra:
        summary += f", {len(extra)} random ellipses away from the traps"
    return _Layout(bodies + extra, start, goal, summary=summary, keepouts=keepouts)


def _vertical_wall(x: float, tilt: float, H: float, t: float, s: float,
                   openings: list[tuple[float, float]]) -> list[Body]:
    """A wall through (x, H/2) tilted by ``tilt`` from vertical, from beyond the bottom bound to
    beyond the top one, minus ``openings`` given as (lo, hi) free intervals of the height y
    measured between covers. Cover tips sit exactly at the opening's edges."""
    d = np.array([math.sin(tilt), math.cos(tilt)])
    mid = np.array([x, H / 2])

    def at(y: float) -> np.ndarray:  # the wall's point at height y
        return mid + d * (y - H / 2) / d[1]

    ext = t + s + 1.0  # beyond the bounds, so nothing slips around an end
    pieces = []
    y = -ext
    for lo, hi in sorted(openings):
        # The cover reaches s further than the body along the chain: the body stops s / cos short.
        if lo > y:
            pieces.append((y, lo - s * d[1]))
        y = hi + s * d[1]
    if y < H + ext:
        pieces.append((y, H + ext))
    bodies: list[Body] = []
    for y0, y1 in pieces:
        if y1 > y0:
            bodies += _chain(at(y0), at(y1), t)
    return bodies


def _crossing_height(start, goal, x: float, tilt: float, H: float) -> float:
    """Height where the start-goal line crosses the wall through (x, H/2) tilted by ``tilt``."""
    slope = (goal[1] - start[1]) / (goal[0] - start[0])
    # Line: y = start_y + slope (X - start_x); wall: X = x + tan(tilt) (y - H/2).
    t = math.tan(tilt)
    return (start[1] + slope * (x - t * H / 2 - start[0])) / (1.0 - slope * t)


def _build_wall(rng, p) -> _Layout:
    W, H = p["size"]
    s, r = p["safety"], p["robot_radius"]
    diam = 2 * r if r > 0 else 0.6
    start, goal = _start_goal(rng, p["size"], 0.3)
    n = p["walls"]
    x_lo, x_hi = 0.2 * W, 0.85 * W
    slot = (x_hi - x_lo) / n
    sealed = _choice(rng, n) if rng.random() < p["closed"] else -1
    bodies: list[Body] = []
    keepouts = []
    kinds = []
    for i in range(n):
        x = rng.uniform(x_lo + (i + 0.3) * slot, x_lo + (i + 0.7) * slot)
        tilt = math.radians(rng.uniform(-20.0, 20.0))
        t = rng.uniform(0.3, 0.6)
        width = rng.uniform(3.0, 6.0) * diam
        opening = p["opening"] if p["opening"] != "mixed" else ("gap" if rng.random() < 0.5 else "end")
        y_line = _crossing_height(start, goal, x, tilt, H)
        if i == sealed:
            openings, kinds_i = [], "sealed"
        elif opening == "gap":
            # The gap keeps away from where the start-goal line crosses: the wall blocks it.
            keep = width / 2 + t + s + 1.0
            choices = [(width / 2 + 1.0, y_line - keep), (y_line + keep, H - width / 2 - 1.0)]
            choices = [c for c in choices if c[1] > c[0]]
            lo_c, hi_c = choices[_choice(rng, len(choices))]
            yc = rng.uniform(lo_c, hi_c)
            openings, kinds_i = [(yc - width / 2, yc + width / 2)], "gap"
        else:
            if rng.random() < 0.5:
                openings = [(H - width, H + 10.0)]
            else:
                openings = [(-10.0, width)]
            kinds_i = "end opening"
        bodies += _vertical_wall(x, tilt, H, t, s, openings)
        for lo, hi in openings:
            yc = (max(lo, 0.0) + min(hi, H)) / 2
            xc = x + math.tan(tilt) * (yc - H / 2)
            keepouts.append((xc, yc, width / 2 + 2.0))
        kinds.append(kinds_i)
    clear = CLEARANCE_RADII * r
    extra = _random_ellipses(rng, p["obstacles"], (0, 0, W, H), (0.5, 2.0), (0.2, 1.0),
                             [start, goal], s, clear, keepouts)
    summary = f"{n} wall(s) of overlapping ellipses across the start-goal line ({', '.join(kinds)})"
    if extra:
        summary += f", {len(extra)} random ellipses away from the openings"
    expected = "no_solution" if sealed >= 0 else None
    if expected:
        summary += "; one wall is sealed from bound to bound, so the goal cannot be reached"
    return _Layout(bodies + extra, start, goal, expected=expected, summary=summary, keepouts=keepouts)


def _corridor_barrier(x: float, yc: float, half_length: float, free: float, H: float, s: float,
                      rng) -> list[Body]:
    """A barrier from bound to bound at x whose only passage is between two long flat ellipses
    (the corridor's walls) whose covers are ``free`` apart at x; a tall ellipse joins each of
    them to its bound. The joins' covers stay above (below) the walls' centre lines, so the
    narrowest free width is exactly ``free``, between the walls' cover vertices at x."""
    b = rng.uniform(0.4, 1.0)
    top_wall_y = yc + free / 2 + b + s
    bot_wall_y = yc - free / 2 - b - s
    bodies: list[Body] = [(x, top_wall_y, half_length, b, 0.0), (x, bot_wall_y, half_length, b, 0.0)]
    join_a = rng.uniform(0.4, 0.9)
    ext = 1.0
    # Upper join: cover from the top wall's centre line to beyond the top bound.
    y0, y1 = top_wall_y, H + ext
    half = (y1 - y0) / 2
    bodies.append((x, (y0 + y1) / 2, join_a, max(half - s, join_a), 0.0))
    y0, y1 = -ext, bot_wall_y
    half = (y1 - y0) / 2
    bodies.append((x, (y0 + y1) / 2, join_a, max(half - s, join_a), 0.0))
    return bodies


def _build_corridor(rng, p) -> _Layout:
    W, H = p["size"]
    s, r = p["safety"], p["robot_radius"]
    free = p["width"] * 2 * r
    start, goal = _start_goal(rng, p["size"], 0.5)
    n = p["corridors"]
    x_lo, x_hi = 0.2 * W, 0.8 * W
    slot = (x_hi - x_lo) / n
    bodies: list[Body] = []
    for i in range(n):
        half_length = rng.uniform(3.0, min(8.0, max(3.0, slot / 2 - s - 1.0)))
        x = rng.uniform(x_lo + i * slot + half_length + s, x_lo + (i + 1) * slot - half_length - s) \
            if slot > 2 * (half_length + s) else x_lo + (i + 0.5) * slot
        yc = rng.uniform(0.3 * H, 0.7 * H)
        bodies += _corridor_barrier(x, yc, half_length, free, H, s, rng)
    return _Layout(bodies, start, goal,
                   summary=f"{n} barrier(s), each passable only through a corridor {p['width']:g} robot "
                           f"diameters ({free:.4g} units) wide between covers at its narrowest")


def _build_maze(rng, p) -> _Layout:
    W, H = p["size"]
    s, r = p["safety"], p["robot_radius"]
    diam = 2 * r if r > 0 else 0.6
    start, goal = _start_goal(rng, p["size"], 0.2)
    n = p["walls"]
    x_lo, x_hi = 0.15 * W, 0.85 * W
    slot = (x_hi - x_lo) / n
    top_first = rng.random() < 0.5
    bodies: list[Body] = []
    for i in range(n):
        x = x_lo + (i + 0.5) * slot + rng.uniform(-0.15, 0.15) * slot
        t = rng.uniform(0.3, 0.5)
        width = rng.uniform(3.0, 5.0) * diam
        top = (i % 2 == 0) == top_first
        yc = rng.uniform(0.75 * H, H - width / 2 - 1.0) if top else rng.uniform(width / 2 + 1.0, 0.25 * H)
        bodies += _vertical_wall(x, 0.0, H, t, s, [(yc - width / 2, yc + width / 2)])
    return _Layout(bodies, start, goal,
                   summary=f"{n} walls with gaps on alternating sides ({'top' if top_first else 'bottom'} first)")


BUILDERS: dict[str, Callable[[np.random.Generator, dict], _Layout]] = {
    "random": _build_random,
    "cluttered": _build_cluttered,
    "trap": _build_trap,
    "wall": _build_wall,
    "corridor": _build_corridor,
    "maze": _build_maze,
}


# ----------------------------------------------------------------------------------------
# documents, checking and the public API

def _r(x: float) -> float:
    v = round(float(x), DECIMALS)
    return v + 0.0  # -0.0 -> 0.0


def _angle(a: float) -> float:
    # An ellipse is symmetric under a half turn: keep angles in [-pi/2, pi/2).
    return _r((a + math.pi / 2) % math.pi - math.pi / 2)


def _param_text(params: Mapping[str, Any]) -> str:
    parts = []
    for k in sorted(params):
        v = params[k]
        if k == "size":
            v = f"{v[0]:g}x{v[1]:g}"
        elif isinstance(v, float):
            v = f"{v:g}"
        parts.append(f"{k}={v}")
    return " ".join(parts)


def _document(kind: str, layout: _Layout, p: dict, seed: int, index: int, attempt: int,
              checked: bool) -> dict:
    W, H = p["size"]
    obstacles = [
        {"id": f"o{j + 1}", "ellipse": {"center": [_r(cx), _r(cy)], "semi_axes": [_r(a), _r(b)],
                                         "angle": _angle(ang)}}
        for j, (cx, cy, a, b, ang) in enumerate(layout.bodies)
    ]
    check = "goal reachability decided by the optimal planner" if checked else "reachability not checked"
    description = (f"{layout.summary}. Generated by {GENERATOR}: kind={kind} {_param_text(p)} "
                   f"seed={seed} index={index} attempt={attempt}; {check}.")
    doc = {
        "format": FORMAT,
        "name": f"{kind}_s{seed}_{index:03d}",
        "description": description,
        "bounds": [0.0, 0.0, _r(W), _r(H)],
        "start": [_r(layout.start[0]), _r(layout.start[1])],
        "goal": [_r(layout.goal[0]), _r(layout.goal[1])],
        "goal_radius": p["goal_radius"],
        "robot_radius": p["robot_radius"],
        "safety": p["safety"],
        "obstacles": obstacles,
    }
    if layout.expected:
        doc["expected"] = layout.expected
    return doc


Checker = Callable[[World], tuple[str, str]]


def optimal_checker(budget: float = CHECK_BUDGET, registry=None) -> Checker:
    """Reachability by the optimal planner, judged by the harness: (status, message)."""
    from bench.metrics import judge
    from bench.registry import Registry

    reg = registry or Registry()
    try:
        reg.get("optimal")
    except ImportError as e:
        raise GenerationError(f"the optimal planner cannot be loaded ({e}); it decides whether a "
                              f"generated goal is reachable (skip the check with --no-check)") from None

    def check(world: World) -> tuple[str, str]:
        planner = reg.create("optimal", world)
        result = planner.plan(world, seed=0, budget=budget)
        return judge(world, result)

    return check


def reachability_checker(budget: float = CHECK_BUDGET, registry=None) -> Checker:
    """Reachability proved by :func:`bench.freespace.prove`: ("success" | "no_solution", message).

    The proof answers the optimal planner's question (same grazing tolerance) without building its
    graph; where it is undecided (a contact within float64 resolution) the optimal planner decides,
    loaded only then.
    """
    from bench import freespace

    fallback: list[Checker] = []

    def check(world: World) -> tuple[str, str]:
        proof = freespace.prove(world)
        if proof.reachable is None:
            if not fallback:
                fallback.append(optimal_checker(budget, registry))
            return fallback[0](world)
        return ("success" if proof.reachable else "no_solution"), proof.message

    return check


def _resolve_checker(checker: Checker | None | str) -> Checker | None:
    """A checker from its name: "reachability" (the default; "optimal" is kept as its old name, since
    the verdict is the optimal planner's) or "optimal-planner" to run the planner on every world."""
    if checker in ("reachability", "optimal"):
        return reachability_checker()
    if checker == "optimal-planner":
        return optimal_checker()
    if isinstance(checker, str):
        raise GenerationError(f"unknown checker {checker!r}; known: reachability, optimal, optimal-planner")
    return checker


@dataclass(frozen=True)
class GeneratedWorld:
    """A generated document with how it was obtained: attempts used and the checker's verdict."""

    doc: dict
    attempts: int
    verdict: str  # the reachability verdict (the optimal planner's status), or "unchecked"
    rejected: tuple[str, ...] = ()  # why each earlier attempt was discarded

    @property
    def expected(self) -> str:
        return self.doc.get("expected", "success")


def _world_seed(seed: int, index: int, attempt: int) -> np.random.Generator:
    # SeedSequence mixes the three integers; PCG64 streams from it are stable across versions.
    return np.random.default_rng(np.random.SeedSequence([seed, index, attempt]))


def generate_world(kind: str, seed: int, index: int = 0, *, checker: Checker | None | str = "reachability",
                   max_attempts: int = MAX_ATTEMPTS, on_reject: Callable[[str], None] | None = None,
                   **params: Any) -> GeneratedWorld:
    """One world of ``kind``, the ``index``-th of the series seeded by ``seed``.

    ``checker`` decides reachability ("reachability": proved from the free space, see
    :func:`reachability_checker`; "optimal-planner" to run the optimal planner; a callable
    ``world -> (status, message)``; or None for no check). Attempts whose start or goal is
    too near a cover, or whose goal is unexpectedly unreachable, are regenerated;
    ``on_reject`` hears why each one was.
    """
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise GenerationError(f"seed: expected a whole number >= 0, got {seed!r}")
    p = _check_params(kind, params)
    check = _resolve_checker(checker)
    rejected: list[str] = []

    def reject(why: str) -> None:
        rejected.append(why)
        if on_reject:
            on_reject(f"{kind}_s{seed}_{index:03d} {why}")

    clearance = CLEARANCE_RADII * p["robot_radius"]
    for attempt in range(max_attempts):
        rng = _world_seed(seed, index, attempt)
        layout = BUILDERS[kind](rng, p)
        doc = _document(kind, layout, p, seed, index, attempt, check is not None)
        try:
            world = parse_world(doc, f"<generated {doc['name']}>")
        except WorldError as e:
            if e.field not in ("start", "goal"):
                raise GenerationError(f"generated an invalid world (a generator defect): {e}") from None
            reject(f"attempt {attempt}: {e.field} inside a cover")
            continue
        if len(world.covers):
            d, _ = geometry.nearest_cover_distance(np.array([world.start[:2], world.goal]), world.covers)
            if d.min() < clearance:
                reject(f"attempt {attempt}: start or goal {d.min():.3g} from a cover")
                continue
        if check is None:
            return GeneratedWorld(doc, attempt + 1, "unchecked", tuple(rejected))
        status, message = check(world)
        expected = layout.expected or "success"
        if status == expected:
            return GeneratedWorld(doc, attempt + 1, status, tuple(rejected))
        if status == "no_solution" and expected == "success":
            reject(f"attempt {attempt}: goal unreachable ({message or 'no_solution'})")
            continue
        if expected == "no_solution" and status == "success":
            raise GenerationError(f"{doc['name']}: a sealed wall was passed by the reachability check "
                                  f"(a generator defect): {message}")
        raise GenerationError(f"{doc['name']}: the reachability check could not decide: "
                              f"{status}: {message}")
    raise GenerationError(f"{kind}: no acceptable world for seed {seed} index {index} in {max_attempts} "
                          f"attempts ({'; '.join(rejected[-3:])}); use fewer obstacles or a larger size")


def generate_detailed(kind: str, count: int, seed: int, *, checker: Checker | None | str = "reachability",
                      progress: Callable[[GeneratedWorld], None] | None = None,
                      on_reject: Callable[[str], None] | None = None,
                      **params: Any) -> list[GeneratedWorld]:
    """``count`` worlds of ``kind`` (indices 0..count-1) with their generation records."""
    if not isinstance(count, int) or isinstance(count, bool) or count < 1:
        raise GenerationError(f"count: expected a whole number >= 1, got {count!r}")
    _check_params(kind, params)
    check = _resolve_checker(checker)
    out = []
    for i in range(count):
        g = generate_world(kind, seed, i, checker=check, on_reject=on_reject, **params)
        if progress:
            progress(g)
        out.append(g)
    return out


def generate_worlds(kind: str, count: int, seed: int, *, checker: Checker | None | str = "reachability",
                    **params: Any) -> list[dict]:
    """``count`` navbench-world/1 documents of ``kind``, the same for the same seed everywhere."""
    return [g.doc for g in generate_detailed(kind, count, seed, checker=checker, **params)]


def write_worlds(docs: Iterable[Mapping], out_dir: str | Path) -> list[Path]:
    """Write each document to ``out_dir/<name>.json`` with stable formatting; the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for doc in docs:
        path = out / f"{doc['name']}.json"
        dump_world(doc, path)
        paths.append(path)
    return paths


# ----------------------------------------------------------------------------------------
# the standard suites

# (kind, level, seed, parameters): 10 worlds each, in <out>/<kind>/<level>/. The seeds are
# fixed so that any one folder can be regenerated alone with `bench worlds generate`.
STANDARD_SUITE: tuple[tuple[str, str, int, dict[str, Any]], ...] = (
    ("random", "easy", 101, {"obstacles": 10}),
    ("random", "medium", 102, {"obstacles": 25}),
    ("random", "hard", 103, {"obstacles": 60}),
    ("cluttered", "easy", 201, {"obstacles": 10}),
    ("cluttered", "medium", 202, {"obstacles": 25}),
    ("cluttered", "hard", 203, {"obstacles": 60}),
    ("trap", "easy", 301, {"traps": 1}),
    ("trap", "medium", 302, {"traps": 2, "obstacles": 6}),
    ("trap", "hard", 303, {"traps": 3, "obstacles": 15}),
    ("wall", "easy", 401, {"walls": 1}),
    ("wall", "medium", 402, {"walls": 2, "obstacles": 6}),
    ("wall", "hard", 403, {"walls": 3, "obstacles": 15, "closed": 0.2}),
    ("corridor", "easy", 501, {"width": 3.0}),
    ("corridor", "medium", 502, {"width": 2.0}),
    ("corridor", "hard", 503, {"width": 1.2}),
    ("maze", "easy", 601, {"walls": 2}),
    ("maze", "medium", 602, {"walls": 4}),
    ("maze", "hard", 603, {"walls": 6}),
)
STANDARD_COUNT = 10


def make_standard_suite(out_dir: str | Path, count: int = STANDARD_COUNT, *,
                        checker: Checker | None | str = "reachability",
                        progress: Callable[[str, str, GeneratedWorld], None] | None = None,
                        on_reject: Callable[[str], None] | None = None,
                        ) -> dict[tuple[str, str], list[GeneratedWorld]]:
    """Generate every (kind, level) of :data:`STANDARD_SUITE` into ``out_dir/<kind>/<level>/``."""
    check = _resolve_checker(checker)
    out: dict[tuple[str, str], list[GeneratedWorld]] = {}
    for kind, level, seed, params in STANDARD_SUITE:
        cb = (lambda g, k=kind, lv=level: progress(k, lv, g)) if progress else None
        gens = generate_detailed(kind, count, seed, checker=check, progress=cb, on_reject=on_reject,
                                 **params)
        folder = Path(out_dir) / kind / level
        if folder.is_dir():  # a regenerated suite replaces the old files, never mixes with them
            for old in folder.glob("*.json"):
                old.unlink()
        write_worlds([g.doc for g in gens], folder)
        out[(kind, level)] = gens
    return out
