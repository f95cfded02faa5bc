"""The exact planner against closed forms, the classic worlds and an independent polygonal bracket."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from bench import geometry
from bench.metrics import COLLISION_TOL, judge
from bench.registry import Registry
from bench.world import load_world, parse_world
from planners.optimal import OptimalPlanner

ROOT = Path(__file__).resolve().parents[1]
CLASSIC = ROOT / "worlds" / "classic"
BRACKET_SIDES = 160  # polygon sides per cover in the brute-force bracket
BRACKET_REL = 1e-4  # the bracket must be this tight, relative to the optimum


def world_doc(obstacles, bounds=(0, 0, 20, 12), start=(1, 6), goal=(19, 6), goal_radius=0.5, safety=0.0):
    return {"format": "navbench-world/1", "name": "t", "bounds": list(bounds), "start": list(start),
            "goal": list(goal), "goal_radius": goal_radius, "robot_radius": 0.0, "safety": safety,
            "obstacles": obstacles}


def ellipse(cx, cy, a, b, ang=0.0):
    return {"ellipse": {"center": [cx, cy], "semi_axes": [a, b], "angle": ang}}


def plan(world):
    return OptimalPlanner().plan(world, seed=0, budget=10.0)


def assert_valid_path(world, res):
    """Strict collision check, bounds, start; and an independent shapely check of the covers."""
    path = np.asarray(res.path)
    assert path.shape[1] == 2
    assert np.array_equal(path[0], np.asarray(world.start[:2]))
    assert geometry.first_collision(path, world.covers, tol=COLLISION_TOL) is None
    assert geometry.polyline_in_bounds(path, world.bounds, tol=COLLISION_TOL)
    assert judge(world, res)[0] == res.status
    line = shapely.LineString(path)
    for poly in cover_polygons(world, 720, inscribed=True, shrink=1e-5):
        assert not line.crosses(poly) and not line.within(poly)


# ---- the independent brute force: polygons inscribed in / circumscribed about every cover ----

def cover_polygons(world, sides, inscribed, shrink=0.0):
    """Each cover as a polygon: vertices on the (shrunk) ellipse (inscribed, inside the cover), or
    the tangent polygon whose vertices sit at radius 1/cos(pi/sides) in the unit frame (contains it)."""
    out = []
    k = np.arange(sides)
    if inscribed:
        ang, rad = 2 * np.pi * k / sides, 1.0 - shrink
    else:
        ang, rad = 2 * np.pi * (k + 0.5) / sides, 1.0 / math.cos(math.pi / sides)
    for (cx, cy), (a, b), t in zip(world.covers.centers, world.covers.semi_axes, world.covers.angles):
        lx, ly = a * rad * np.cos(ang), b * rad * np.sin(ang)
        out.append(shapely.Polygon(np.c_[cx + lx * math.cos(t) - ly * math.sin(t),
                                         cy + lx * math.sin(t) + ly * math.cos(t)]))
    return out


def polygon_shortest(world, sides, inscribed):
    """Shortest start-goal path in the box minus the union of the cover polygons, by a visibility
    graph over the free region's vertices (shapely does the geometry; nothing of bench.geometry or
    bench.tangents is used). Inf when the goal is cut off."""
    x0, y0, x1, y1 = world.bounds
    union = shapely.unary_union(cover_polygons(world, sides, inscribed))
    free = shapely.box(x0, y0, x1, y1).difference(union)
    s, g = np.asarray(world.start[:2]), np.asarray(world.goal)
    if not free.buffer(1e-9).covers(shapely.Point(s)) or not free.buffer(1e-9).covers(shapely.Point(g)):
        return math.inf
    verts, prev, nxt = [], [], []
    parts = free.geoms if hasattr(free, "geoms") else [free]
    for part in parts:
        for ring in [part.exterior, *part.interiors]:
            c = np.asarray(ring.coords)[:-1]
            verts.append(c)
            prev.append(np.roll(c, 1, axis=0))
            nxt.append(np.roll(c, -1, axis=0))
    V = np.concatenate([[s, g], *verts])
    Pv = np.concatenate([[s, g], *prev])
    Nv = np.concatenate([[s, g], *nxt])
    iu, ju = np.triu_indices(len(V), k=1)

    def locally_tangent(i, j):
        # A shortest path through a polygon vertex leaves it along a line that has both ring
        # neighbours on one side (start and goal have no neighbours: always true).
        d = V[j] - V[i]
        c1 = d[:, 0] * (Pv[i, 1] - V[i, 1]) - d[:, 1] * (Pv[i, 0] - V[i, 0])
        c2 = d[:, 0] * (Nv[i, 1] - V[i, 1]) - d[:, 1] * (Nv[i, 0] - V[i, 0])
        return (c1 * c2 >= -1e-12) | (i < 2)

    cand = locally_tangent(iu, ju) & locally_tangent(ju, iu)
    iu, ju = iu[cand], ju[cand]
    region = free.buffer(1e-9)
    shapely.prepare(region)
    lines = shapely.linestrings(np.stack([V[iu], V[ju]], axis=1))
    ok = shapely.covers(region, lines)
    iu, ju = iu[ok], ju[ok]
    w = np.hypot(*(V[ju] - V[iu]).T)
    m = csr_matrix((np.maximum(w, 1e-300), (iu, ju)), shape=(len(V), len(V)))
    d = dijkstra(m, directed=False, indices=0)
    return float(d[1])


def polygon_shortest_to_disk(world, sides, inscribed):
    """Shortest path from the start to the goal disk minus the covers, in the polygon world: the
    disk is a polygon too (circumscribed about the circle for the lower bound, inscribed for the
    upper one). The path ends at a vertex of the target region or at the foot of the perpendicular
    from its last bend onto an edge of it."""
    x0, y0, x1, y1 = world.bounds
    union = shapely.unary_union(cover_polygons(world, sides, inscribed))
    free = shapely.box(x0, y0, x1, y1).difference(union)
    k = np.arange(sides)
    if inscribed:  # smaller obstacles, bigger target: lower bound
        ang, rad = 2 * np.pi * (k + 0.5) / sides, world.goal_radius / math.cos(math.pi / sides)
    else:
        ang, rad = 2 * np.pi * k / sides, world.goal_radius
    gx, gy = world.goal
    target = shapely.Polygon(np.c_[gx + rad * np.cos(ang), gy + rad * np.sin(ang)]).intersection(free)
    s = np.asarray(world.start[:2])
    verts = [s[None, :]]
    for part in (free.geoms if hasattr(free, "geoms") else [free]):
        for ring in [part.exterior, *part.interiors]:
            verts.append(np.asarray(ring.coords)[:-1])
    V = np.concatenate(verts)
    tv, te = [], []
    for part in (target.geoms if hasattr(target, "geoms") else [target]):
        c = np.asarray(part.exterior.coords)
        tv.append(c[:-1])
        te.append(np.stack([c[:-1], c[1:]], axis=1))
    TV, TE = np.concatenate(tv), np.concatenate(te)
    region = free.buffer(1e-9)
    shapely.prepare(region)
    iu, ju = np.triu_indices(len(V), k=1)
    ok = shapely.covers(region, shapely.linestrings(np.stack([V[iu], V[ju]], axis=1)))
    iu, ju = iu[ok], ju[ok]
    m = csr_matrix((np.maximum(np.hypot(*(V[ju] - V[iu]).T), 1e-300), (iu, ju)), shape=(len(V), len(V)))
    dist = dijkstra(m, directed=False, indices=0)
    reach = np.nonzero(np.isfinite(dist))[0]
    # From each reached vertex: every target vertex, and its own feet of perpendiculars onto the
    # target edges (clipped to the edge).
    d = TE[:, 1] - TE[:, 0]
    t = np.einsum("vek,ek->ve", V[reach, None, :] - TE[None, :, 0], d) / np.einsum("ek,ek->e", d, d)
    feet = TE[None, :, 0] + np.clip(t, 0, 1)[..., None] * d[None]  # (reached, edges, 2)
    ends = np.concatenate([np.broadcast_to(TV, (len(reach), len(TV), 2)), feet], axis=1)
    src_v = np.repeat(reach, ends.shape[1])
    ends = ends.reshape(-1, 2)
    # Only segments that could beat the best so far need the exact test: sort by cost.
    cost = dist[src_v] + np.hypot(*(ends - V[src_v]).T)
    order = np.argsort(cost)
    best = math.inf
    for chunk in np.array_split(order, max(1, len(order) // 2000)):
        if cost[chunk[0]] >= best:
            break
        ok = shapely.covers(region, shapely.linestrings(np.stack([V[src_v[chunk]], ends[chunk]], axis=1)))
        if ok.any():
            best = min(best, float(cost[chunk][ok].min()))
    return best


def random_world(seed):
    rng = np.random.default_rng(seed)
    for _ in range(100):
        obs = []
        for _ in range(int(rng.integers(3, 8))):
            a = rng.uniform(0.8, 3.5)
            b = a * rng.uniform(0.1, 1.0)
            obs.append(ellipse(rng.uniform(4, 16), rng.uniform(1, 11), a, b, rng.uniform(0, np.pi)))
        w = parse_world(world_doc(obs, start=(1, rng.uniform(2, 10)), goal=(19, rng.uniform(2, 10))))
        # Keep start and goal clear of the circumscribed polygons so the upper bound can exist.
        if geometry.nearest_cover_distance(np.array([w.start[:2], w.goal]), w.covers)[0].min() > 0.2:
            return w
    raise AssertionError("no random world")


RANDOM_SEEDS = range(20)


@pytest.mark.parametrize("seed", RANDOM_SEEDS)
def test_random_worlds_within_independent_bracket(seed):
    world = random_world(seed)
    res = plan(world)
    lower = polygon_shortest(world, BRACKET_SIDES, inscribed=True)
    upper = polygon_shortest(world, BRACKET_SIDES, inscribed=False)
    exact = res.trace["length_to_goal_point"]
    if exact is None:
        assert res.status == "no_solution"
        assert upper == math.inf  # blocked for the ellipses, so for the larger polygons too
        return
    assert res.status == "success"
    assert_valid_path(world, res)
    assert lower <= exact * (1 + 1e-9)
    assert exact <= upper * (1 + 1e-9)
    # Tight unless the larger polygons close a gap the ellipses leave open.
    if upper < math.inf:
        assert (upper - lower) / exact < BRACKET_REL, (lower, exact, upper)
        # Sharper: per unit of arc the inscribed polygon is short by (pi/K)^2/6 and the
        # circumscribed one long by (pi/K)^2/3, so (2 lower + upper)/3 cancels the leading error
        # (when the path wraps enough arc for that term to dominate the polygons' corner effects).
        if (upper - lower) / exact > 1e-6:
            assert abs(exact - (2 * lower + upper) / 3) <= 0.05 * (upper - lower) + 1e-9 * exact


def test_bracket_worlds_are_not_trivial():
    """Guard the test above from passing vacuously: most random worlds are solved with a finite
    upper bound, and most need a real detour (PI above 1.01)."""
    finite = detour = 0
    for seed in RANDOM_SEEDS:
        w = random_world(seed)
        res = plan(w)
        if res.status == "success" and polygon_shortest(w, 48, inscribed=False) < math.inf:
            finite += 1
            detour += res.trace["length_to_goal_point"] > 1.01 * w.straight_distance
    assert finite >= 15 and detour >= 10


def test_empty_world_is_straight_line_minus_goal_radius():
    w = load_world(CLASSIC / "empty.json")
    res = plan(w)
    assert res.status == "success"
    assert res.trace["optimal_length"] == pytest.approx(w.straight_distance - w.goal_radius, abs=1e-12)
    assert res.trace["length_to_goal_point"] == pytest.approx(w.straight_distance, abs=1e-12)
    assert len(res.path) == 2
    assert math.dist(res.path[-1], w.goal) <= w.goal_radius + 1e-9


@pytest.mark.parametrize("offset", [0.0, 0.7, -1.9])
def test_single_circle_closed_form(offset):
    """Start and goal symmetric about a circle of radius R at distance D from its centre (on a line
    through it, shifted by ``offset``): tangent + arc + tangent, computed by hand."""
    R = 2.0
    c = np.array([10.0, 6.0 + offset])
    s, g = np.array([3.0, 6.0]), np.array([17.0, 6.0])
    w = parse_world(world_doc([{"circle": {"center": c.tolist(), "radius": R}}], start=s, goal=g))
    res = plan(w)

    def tangent_and_angle(p, other):
        d = math.dist(p, c)
        t = math.sqrt(d * d - R * R)
        return t, math.acos(R / d)

    # The path goes round the side away from the offset: the arc between the two tangent points.
    ts, hs = tangent_and_angle(s, g)
    tg, hg = tangent_and_angle(g, s)
    ang_s = math.atan2(*(s - c)[::-1])
    ang_g = math.atan2(*(g - c)[::-1])
    # Angle from centre to start/goal, measured over the free side: the short way round is via
    # the side opposite the offset when |offset| > 0; both sides tie for offset 0.
    sep_top = (ang_s - ang_g) % (2 * math.pi)  # counter-clockwise from goal to start (via the top)
    sep_bottom = 2 * math.pi - sep_top
    arc = R * max(0.0, min(sep_top, sep_bottom) - hs - hg)
    expected = ts + tg + arc
    assert res.trace["length_to_goal_point"] == pytest.approx(expected, rel=1e-12)
    assert res.trace["optimal_length"] == pytest.approx(expected - w.goal_radius, rel=1e-12)
    assert_valid_path(w, res)
    # The drawn path is longer than the exact length by less than 1e-5 relative.
    assert 0 <= res.trace["polyline_length"] - res.trace["optimal_length"] < 1e-5 * expected


def test_enclosed_goal_is_no_solution():
    w = load_world(CLASSIC / "enclosed_goal.json")
    res = plan(w)
    assert res.status == "no_solution"
    assert res.trace["optimal_length"] is None
    assert np.array_equal(res.path, np.asarray([w.start[:2]]))
    assert judge(w, res)[0] == "no_solution"


@pytest.mark.parametrize("name", ["narrow_corridor", "u_trap", "long_wall", "overlapping_cluster", "rotated_bar"])
def test_classic_worlds_solved_collision_free(name):
    w = load_world(CLASSIC / f"{name}.json")
    res = plan(w)
    assert res.status == "success"
    assert_valid_path(w, res)
    L = res.trace["optimal_length"]
    assert w.straight_distance - w.goal_radius - 1e-9 <= L
    assert 0 <= res.trace["polyline_length"] - L < 1e-5 * L
    assert math.dist(res.path[-1], w.goal) <= w.goal_radius + 1e-9


def test_u_trap_matches_bracket():
    w = load_world(CLASSIC / "u_trap.json")
    exact = plan(w).trace["length_to_goal_point"]
    lower = polygon_shortest(w, BRACKET_SIDES, inscribed=True)
    upper = polygon_shortest(w, BRACKET_SIDES, inscribed=False)
    assert lower <= exact <= upper
    assert (upper - lower) / exact < BRACKET_REL


def test_overlapping_covers_and_bounds():
    """Two crossing covers that meet the top wall force the path below them; one more cover sits
    inside another (its tangent points are all inside and drop out)."""
    obs = [ellipse(10, 10.5, 5, 1.0, 0.4), ellipse(10, 10.5, 5, 1.0, -0.4), ellipse(10, 10.5, 1.0, 0.5)]
    w = parse_world(world_doc(obs, start=(1, 10), goal=(19, 10)))
    res = plan(w)
    assert res.status == "success"
    assert_valid_path(w, res)
    lower = polygon_shortest(w, BRACKET_SIDES, inscribed=True)
    upper = polygon_shortest(w, BRACKET_SIDES, inscribed=False)
    exact = res.trace["length_to_goal_point"]
    assert lower <= exact <= upper and (upper - lower) / exact < BRACKET_REL
    assert res.path[:, 1].min() < 10.5 - 2.0  # went round below


def test_bounds_wall_cuts_a_corridor():
    """A cover crossing the bottom wall with the goal behind it: the way under it is outside the box."""
    obs = [ellipse(10, 1.5, 1.5, 3.0)]
    w = parse_world(world_doc(obs, bounds=(0, 0, 20, 12), start=(1, 0.5), goal=(19, 0.5)))
    res = plan(w)
    assert res.status == "success"
    assert_valid_path(w, res)
    exact = res.trace["length_to_goal_point"]
    lower = polygon_shortest(w, BRACKET_SIDES, inscribed=True)
    upper = polygon_shortest(w, BRACKET_SIDES, inscribed=False)
    assert lower <= exact <= upper and (upper - lower) / exact < BRACKET_REL
    # Unbounded, the optimum would dip below y = 0 around the cover's bottom at y = -1.5.
    assert res.path[:, 1].min() >= -COLLISION_TOL


def test_goal_disk_met_by_covers_entered_at_a_corner():
    """Three covers cut into a large goal disk; the optimum reaches the disk where the circle
    crosses a cover's boundary, not radially (and is shorter than the goal distance minus r)."""
    obs = [ellipse(15.19, 6.12, 1.28, 0.64, 0.70), ellipse(16.52, 4.06, 1.54, 0.78, 2.71),
           ellipse(15.42, 8.39, 1.91, 1.30, 0.79)]
    w = parse_world(world_doc(obs, goal=(16.0, 6.0), goal_radius=1.5))
    res = plan(w)
    assert res.trace["disk_entry"] == "corner"
    assert res.status == "success"
    assert res.trace["goal_disk_free"] is False
    assert_valid_path(w, res)
    L = res.trace["optimal_length"]
    assert L < res.trace["length_to_goal_point"] - w.goal_radius  # the disk is reached sooner
    assert math.dist(res.path[-1], w.goal) <= w.goal_radius + 1e-9
    lower = polygon_shortest_to_disk(w, BRACKET_SIDES, inscribed=True)
    upper = polygon_shortest_to_disk(w, BRACKET_SIDES, inscribed=False)
    assert lower <= L * (1 + 1e-9) and L <= upper * (1 + 1e-9)
    assert (upper - lower) / L < BRACKET_REL, (lower, L, upper)
    assert 0 <= res.trace["polyline_length"] - L < 1e-5 * L


def disk_world(seed):
    """A goal near the bottom wall with a large disk that one to three covers cut into."""
    rng = np.random.default_rng(seed)
    for _ in range(200):
        g, r = (rng.uniform(14, 18), rng.uniform(0.3, 1.2)), rng.uniform(1.0, 1.8)
        obs = []
        for _ in range(int(rng.integers(1, 4))):
            a = rng.uniform(0.3, 2.5)
            ang, d = rng.uniform(0, np.pi), rng.uniform(0.8, 3)
            obs.append(ellipse(g[0] + d * np.cos(ang), g[1] + d * np.sin(ang), a, a * rng.uniform(0.2, 1),
                               rng.uniform(0, np.pi)))
        try:
            w = parse_world(world_doc(obs, start=(1, rng.uniform(1, 11)), goal=g, goal_radius=r))
        except ValueError:
            continue  # the goal landed inside a cover
        if geometry.nearest_cover_distance(np.array([w.start[:2], w.goal]), w.covers)[0].min() > 0.2:
            return w
    raise AssertionError("no random world")


@pytest.mark.parametrize("seed", range(8))
def test_random_goal_disks_cut_by_covers_within_bracket(seed):
    w = disk_world(seed)
    res = plan(w)
    assert res.status == "success"
    assert_valid_path(w, res)
    L = res.trace["optimal_length"]
    lower = polygon_shortest_to_disk(w, BRACKET_SIDES, inscribed=True)
    upper = polygon_shortest_to_disk(w, BRACKET_SIDES, inscribed=False)
    assert lower <= L * (1 + 1e-9) and L <= upper * (1 + 1e-9)
    assert (upper - lower) / L < BRACKET_REL, (lower, L, upper)


def test_random_goal_disks_are_mostly_cut():
    """Guard the test above from passing vacuously: most of its disks do meet a cover."""
    cut = sum(plan(disk_world(seed)).trace["goal_disk_free"] is False for seed in range(8))
    assert cut >= 6


def test_goal_disk_met_by_a_cover_entered_radially():
    obs = [ellipse(18.8, 6, 0.4, 2.0)]
    w = parse_world(world_doc(obs, goal=(19.5, 6), goal_radius=0.9))
    res = plan(w)
    assert res.status == "success" and res.trace["goal_disk_free"] is False
    assert res.trace["disk_entry"] == "radial"
    assert_valid_path(w, res)
    L = res.trace["optimal_length"]
    assert L == pytest.approx(res.trace["length_to_goal_point"] - w.goal_radius, rel=1e-12)
    lower = polygon_shortest_to_disk(w, BRACKET_SIDES, inscribed=True)
    upper = polygon_shortest_to_disk(w, BRACKET_SIDES, inscribed=False)
    assert lower <= L * (1 + 1e-9) and L <= upper * (1 + 1e-9)
    assert (upper - lower) / L < BRACKET_REL, (lower, L, upper)


def test_free_goal_disk_bracket_matches_goal_distance_minus_radius():
    w = load_world(CLASSIC / "u_trap.json")
    res = plan(w)
    assert res.trace["goal_disk_free"] is True and res.trace["disk_entry"] == "radial"
    L = res.trace["optimal_length"]
    assert L == pytest.approx(res.trace["length_to_goal_point"] - w.goal_radius, rel=1e-12)
    lower = polygon_shortest_to_disk(w, BRACKET_SIDES, inscribed=True)
    upper = polygon_shortest_to_disk(w, BRACKET_SIDES, inscribed=False)
    assert lower <= L <= upper and (upper - lower) / L < BRACKET_REL


def test_deterministic_and_registered():
    w = load_world(CLASSIC / "u_trap.json")
    p = Registry(entry_points=False).create("optimal", w)
    assert p.stochastic is False
    a, b = p.plan(w, seed=1, budget=1.0), p.plan(w, seed=2, budget=1.0)
    assert np.array_equal(a.path, b.path)
    assert a.trace == b.trace


def test_first_plan_imports_nothing():
    """A worker imports a planner's module before any run's clock starts, so what plan() needs
    must come with the module: the first plan in a fresh process, on a world the unreachability
    proof decides (enclosed_goal: shapely) and on one the search solves (u_trap), imports no
    module. (shapely came with the first plan before: some 40 ms of its planning time.)"""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from bench.world import load_world\n"
        "from planners.optimal import OptimalPlanner\n"
        f"worlds = [load_world(p) for p in {[str(CLASSIC / n) for n in ('enclosed_goal.json', 'u_trap.json')]!r}]\n"
        "before = set(sys.modules)\n"
        "status = [OptimalPlanner().plan(w, seed=1, budget=30.0).status for w in worlds]\n"
        "print(status, sorted(set(sys.modules) - before))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=Path(__file__).resolve().parents[1],
                         capture_output=True, text=True, timeout=120, check=True).stdout.strip()
    assert out == "['no_solution', 'success'] []", out


def test_many_obstacles_scale():
    """A hundred random covers: still solved and collision-free (the STRtree path is exercised)."""
    rng = np.random.default_rng(5)
    obs = [ellipse(rng.uniform(5, 95), rng.uniform(5, 95), rng.uniform(0.5, 2), rng.uniform(0.3, 1.5),
                   rng.uniform(0, np.pi)) for _ in range(100)]
    doc = world_doc(obs, bounds=(0, 0, 100, 100), start=(1, 1), goal=(99, 99))
    w = parse_world(doc)
    res = plan(w)
    assert res.status == "success"
    assert_valid_path(w, res)
    assert res.trace["optimal_length"] >= w.straight_distance - w.goal_radius


# ----------------------------------------------------------------------------- budget and memory (issue 14 item 8)


def _random_circles(n: int, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    L = 10.0 * math.sqrt(n)
    obs = [{"circle": {"center": [float(x), float(y)], "radius": 0.3}} for x, y in rng.uniform(2, L - 2, (n, 2))]
    return world_doc(obs, bounds=(0, 0, L, L), start=(0.5, 0.5), goal=(L - 0.5, L - 0.5), safety=0.2)


def test_optimal_returns_timeout_within_its_budget():
    """On main 10^4 obstacles with budget 1 ran past 100 s (2.8 GB); now the graph's stages check
    the deadline. 300 covers take seconds to solve, so a 0.05 s budget cannot be met."""
    w = parse_world(_random_circles(300))
    res = OptimalPlanner().plan(w, seed=1, budget=0.05)
    assert res.status == "timeout"
    assert "budget 0.05 s" in res.message and res.trace["stage"]
    assert res.trace["optimal_length"] is None


def test_optimal_stops_in_the_unreachability_proof_at_its_budget(monkeypatch):
    """The proof before the search gets the plan's deadline: out of budget there, the plan is a
    timeout naming the proof (not no_solution, and no search afterwards)."""
    import time as time_mod

    from bench import freespace

    w = load_world(CLASSIC / "enclosed_goal.json")
    assert plan(w).status == "no_solution"  # proved, with time
    clock = iter(np.arange(0.0, 1e6, 1.0))  # every reading one second later
    monkeypatch.setattr(time_mod, "perf_counter", lambda: float(next(clock)))
    seen = []
    real = freespace.prove
    monkeypatch.setattr(freespace, "prove", lambda *a, **k: seen.append(k.get("deadline")) or real(*a, **k))
    res = OptimalPlanner().plan(w, seed=0, budget=0.5)
    assert seen and seen[0] is not None and math.isfinite(seen[0])
    assert res.status == "timeout" and res.trace["stage"] == "unreachability proof"
    assert "budget 0.5 s spent in the unreachability proof" in res.message and "undecided" in res.message


def test_optimal_refuses_worlds_whose_graph_cannot_fit():
    """The full graph (search=full_graph) refuses up front; the lazy search needs no such limit."""
    assert OptimalPlanner().plan(parse_world(_random_circles(1200)), seed=1, budget=0.2).status == "timeout"
    w = parse_world(_random_circles(1200))
    res = OptimalPlanner(search="full_graph").plan(w, seed=1, budget=1.0)
    assert res.status == "error" and "max_pairs" in res.message
    assert res.trace["pairs"] == 1200 * 1199 // 2


def test_optimal_search_is_a_choice():
    from bench.planner import ParamError

    with pytest.raises(ParamError, match="optimal.search"):
        Registry(entry_points=False).create("optimal", None, {"search": "dijkstra"})
    with pytest.raises(ParamError, match="optimal.search"):
        OptimalPlanner(search="dijkstra")


@pytest.mark.parametrize("key, value", [("bitangent_samples", 100_000_000), ("bitangent_samples", 2),
                                         ("arc_tolerance", 0.0), ("clearance_tol", -1.0),
                                         ("max_pairs", 10**12), ("dense_limit", 0), ("bound_slack", -0.1),
                                         ("bound_slack", 5.0)])
def test_optimal_parameters_are_range_checked(key, value):
    """bitangent_samples=10^8 grew to 19.8 GB on main."""
    from bench.planner import ParamError

    with pytest.raises(ParamError, match=f"optimal.{key}: expected a number in"):
        Registry(entry_points=False).create("optimal", None, {key: value})


# ----------------------------------------------------------------------------- the lazy A* search (issue 17)
#
# search="lazy_astar" (the default) must give the answers of search="full_graph" (the previous
# method: the whole graph, then Dijkstra) to 1e-9 relative, with the same status and proof flag.


def _searched(search: str) -> OptimalPlanner:
    """The search alone: bench.freespace's proof would answer unreachable worlds before either search."""
    planner = OptimalPlanner(search=search)
    planner.prove_unreachable = False
    return planner


def _assert_same_answer(world, ref, res) -> None:
    """``res`` has ``ref``'s status, proof flag and lengths (to the disk, to the goal point) to 1e-9,
    and its path, when it has one, is judged a success."""
    assert (res.status, res.proved) == (ref.status, ref.proved), world.name
    for key in ("optimal_length", "length_to_goal_point"):
        a, b = ref.trace[key], res.trace[key]
        assert (a is None) == (b is None), (world.name, key, a, b)
        if a is not None:
            assert b == pytest.approx(a, rel=1e-9, abs=0.0), (world.name, key)
    if res.status == "success":
        assert judge(world, res)[0] == "success"


def _same_answer(world):
    full = _searched("full_graph").plan(world, seed=0, budget=60.0)
    lazy = _searched("lazy_astar").plan(world, seed=0, budget=60.0)
    _assert_same_answer(world, full, lazy)
    return full, lazy


def _bundled(quick: bool):
    files = sorted(p for p in (ROOT / "worlds").rglob("*.json") if p.name != "schema.json")
    if quick:  # the top-level and classic worlds, and the first world of each suite folder
        seen, out = set(), []
        for p in files:
            if p.parent in (ROOT / "worlds", CLASSIC) or p.parent not in seen:
                out.append(p)
            seen.add(p.parent)
        files = out
    return files


def _generated(seeds):
    from bench.generate import KINDS

    return [(kind, seed) for kind in KINDS for seed in seeds]


def _generated_world(kind, seed):
    from bench.generate import generate_world

    return parse_world(generate_world(kind, seed, 0, checker=None).doc)


# ---- the taut search (taut): states (node, sense) that drop the turns no shortest path takes


def _taut_planner(taut: bool, **params) -> OptimalPlanner:
    planner = OptimalPlanner(search="lazy_astar", taut=taut, **params)
    planner.prove_unreachable = False
    return planner


def _same_taut_answer(world):
    """taut=True gives taut=False's status, proof flag and lengths to 1e-9, and a drawn path the
    judge accepts; the trace records the choice and its counts."""
    off = _taut_planner(False).plan(world, seed=0, budget=60.0)
    on = _taut_planner(True).plan(world, seed=0, budget=60.0)
    _assert_same_answer(world, off, on)
    if on.status == "success":
        assert geometry.path_length(on.path) == pytest.approx(on.trace["optimal_length"], rel=1e-5)
    if "settled" in off.trace:  # a search ran (not the start already in the disk)
        assert off.trace["taut"] is False and on.trace["taut"] is True
        assert off.trace["turns_pruned"] == 0
    return off, on


# the two equalities every world set below must keep: the lazy search's answer is the whole graph's,
# and the taut search's is the untaut one's
SAME = pytest.mark.parametrize("same", [_same_answer, _same_taut_answer], ids=["lazy_vs_full", "taut_vs_untaut"])


@SAME
@pytest.mark.parametrize("path", _bundled(quick=True), ids=lambda p: str(p.relative_to(ROOT / "worlds")))
def test_lazy_equals_full_graph_on_bundled_worlds(path, same):
    same(load_world(path))


@pytest.mark.slow
@SAME
@pytest.mark.parametrize("path", _bundled(quick=False), ids=lambda p: str(p.relative_to(ROOT / "worlds")))
def test_lazy_equals_full_graph_on_every_bundled_world(path, same):
    same(load_world(path))


@SAME
@pytest.mark.parametrize("kind, seed", _generated([0, 1]))
def test_lazy_equals_full_graph_on_generated_worlds(kind, seed, same):
    same(_generated_world(kind, seed))


@pytest.mark.slow
@SAME
@pytest.mark.parametrize("kind, seed", _generated([2, 3, 4]))
def test_lazy_equals_full_graph_on_more_generated_worlds(kind, seed, same):
    same(_generated_world(kind, seed))


def test_lazy_equals_full_graph_on_the_test_worlds():
    statuses = set()
    for w in [random_world(s) for s in RANDOM_SEEDS] + [disk_world(s) for s in range(8)]:
        full, _ = _same_answer(w)
        statuses.add(full.status)
    assert "success" in statuses


@pytest.mark.parametrize("n", [25, 100])
def test_lazy_equals_full_graph_on_random_circles(n):
    _same_answer(parse_world(_random_circles(n)))


@pytest.mark.slow
def test_lazy_equals_full_graph_at_300_covers():
    _same_answer(parse_world(_random_circles(300)))
    from bench.generate import generate_world

    w = parse_world(generate_world("random", 3, 0, checker=None, obstacles=300, size=(1200.0, 40.0)).doc)
    _same_answer(w)


def test_lazy_search_proves_unreachable_like_the_full_graph():
    w = load_world(CLASSIC / "enclosed_goal.json")
    _, lazy = _same_answer(w)
    assert lazy.status == "no_solution" and lazy.proved


def test_lazy_search_opens_only_covers_it_reaches():
    """A wall of covers far behind the start is never opened: the search touches only what it needs."""
    obs = [ellipse(10, 6, 1.0, 1.0)] + [ellipse(x, 1.5 + 3 * k, 0.4, 0.4) for x in (60, 64) for k in range(4)]
    w = parse_world(world_doc(obs, bounds=(0, 0, 70, 12), start=(1, 6), goal=(19, 6)))
    _, lazy = _same_answer(w)
    assert lazy.trace["covers_opened"] <= 1


def test_taut_equals_untaut_on_the_test_worlds():
    """The random test worlds and the goal disks cut by covers (corners, where nothing is pruned)."""
    entries = set()
    for w in [random_world(s) for s in RANDOM_SEEDS] + [disk_world(s) for s in range(8)]:
        _, on = _same_taut_answer(w)
        entries.add(on.trace.get("disk_entry"))
    assert "corner" in entries and "radial" in entries


@pytest.mark.parametrize("n", [25, 300])
def test_taut_equals_untaut_on_random_circles(n):
    _same_taut_answer(parse_world(_random_circles(n)))


def test_taut_search_prunes_the_wrong_way_turns_around_one_cover():
    """One circle on the straight line. Arriving at its upper start tangent the path runs clockwise;
    the untaut search also relaxes the arc counter-clockwise round to the lower start tangent and the
    segment back to the start (2 wrong-way turns), the same at the lower start tangent (2), and at each
    goal tangent, reached clockwise over the top (counter-clockwise under the bottom), the arc back (1):
    6 turns pruned, 20 edges relaxed against 14, the same 9 nodes settled, the same length."""
    w = parse_world(world_doc([ellipse(10, 6, 2, 2)]))
    off = _taut_planner(False, bound_slack=0.0).plan(w, seed=0, budget=10.0)
    on = _taut_planner(True, bound_slack=0.0).plan(w, seed=0, budget=10.0)
    assert on.trace["optimal_length"] == pytest.approx(off.trace["optimal_length"], rel=1e-12)
    assert (off.trace["settled"], off.trace["edges_relaxed"], off.trace["turns_pruned"]) == (9, 20, 0)
    assert (on.trace["settled"], on.trace["edges_relaxed"], on.trace["turns_pruned"]) == (9, 14, 6)
    assert_valid_path(w, on)


@pytest.mark.parametrize("case", ["start_on_boundary", "start_on_a_common_tangent", "goal_circle_corners"])
def test_taut_search_keeps_the_degenerate_turns(case, monkeypatch):
    """Where a sense is not defined nothing is pruned: a start on a cover's boundary (its tangent
    segments have length zero), a start on the common tangent of two circles (coincident tangent
    points: an arc of length zero between them), and covers cutting into the goal disk (corners,
    reached along arcs either way, and tangent points a hair from them). Each world has edges of
    unknown sense at a cover node, and the answers are those of the untaut search and the whole
    graph."""
    import planners.optimal as optimal_mod

    if case == "start_on_boundary":
        doc = world_doc([ellipse(3, 6, 2, 1), ellipse(10, 6.3, 2, 2)], start=(1, 6))
    elif case == "start_on_a_common_tangent":
        doc = world_doc([ellipse(8, 6, 1, 1), ellipse(12, 6, 1, 1)], start=(1, 7), goal=(19, 4.5))
    else:  # the covers of test_goal_disk_met_by_covers_entered_at_a_corner
        doc = world_doc([ellipse(15.19, 6.12, 1.28, 0.64, 0.70), ellipse(16.52, 4.06, 1.54, 0.78, 2.71),
                         ellipse(15.42, 8.39, 1.91, 1.30, 0.79)], goal=(16.0, 6.0), goal_radius=1.5)
    w = parse_world(doc)
    graphs = []
    search = optimal_mod._taut_astar

    def spy(G, check):
        graphs.append(G)
        return search(G, check)

    monkeypatch.setattr(optimal_mod, "_taut_astar", spy)
    _, on = _same_taut_answer(w)
    full = _searched("full_graph").plan(w, seed=0, budget=10.0)
    assert on.trace["optimal_length"] == pytest.approx(full.trace["optimal_length"], rel=1e-9, abs=0.0)
    assert on.trace["turns_pruned"] > 0
    assert_valid_path(w, on)
    G = graphs[-1]
    u, v = (np.concatenate(G.edges[k]) for k in (0, 1))
    # each edge's senses, from its forward adjacency entry (v, w, edge, reversed, leave, arrive)
    su, sv = np.zeros(G.n_edges, dtype=int), np.zeros(G.n_edges, dtype=int)
    for entries in G.adj:
        for _, _, e, rev, leave, arrive in entries:
            if not rev:
                su[e], sv[e] = leave, arrive
    on_cover = G.tan_arr[:G.n_nodes].any(axis=1)
    assert ((on_cover[u] & (su == 0)) | (on_cover[v] & (sv == 0))).any()
    if case == "goal_circle_corners":
        assert on.trace["disk_entry"] == "corner"


def test_taut_search_keeps_its_budget():
    """The taut search checks the deadline like the untaut one: a budget far below the plan's time
    ends in timeout, in the lazy search (not in the proof, which is left out here)."""
    res = _taut_planner(True).plan(parse_world(_random_circles(300)), seed=1, budget=0.05)
    assert res.status == "timeout" and "lazy A* search" in res.message
    assert res.trace["optimal_length"] is None


def test_taut_is_a_boolean():
    from bench.planner import ParamError

    for bad in (1, "yes", None):
        with pytest.raises(ParamError, match="optimal.taut"):
            OptimalPlanner(taut=bad)
    with pytest.raises(ParamError, match="optimal.taut"):
        Registry(entry_points=False).create("optimal", None, {"taut": "maybe"})
    assert Registry(entry_points=False).create("optimal", None, {"taut": "false"}).params["taut"] is False


# ---- the length bound (bound_slack): rounds of the lazy search that leave out what only longer paths use


def _bounded(slack: float) -> OptimalPlanner:
    planner = OptimalPlanner(search="lazy_astar", bound_slack=slack)
    planner.prove_unreachable = False
    return planner


def _bent_world(seed: int = 11):
    """A wall with an opening and 150 random obstacles: the route bends (optimum ~1.26 straight
    distances), so a small first bound fails and the search needs several rounds."""
    from bench.generate import generate_world

    return parse_world(generate_world("wall", seed, 0, checker=None, obstacles=150, size=(80.0, 80.0)).doc)


@pytest.mark.parametrize("slack", [0.0, 0.001, 0.1, 4.0])
def test_every_bound_slack_gives_the_full_graphs_answer(slack):
    """The bound changes what is built, never the answer: each slack, on a bent and a straight world,
    gives the whole graph's lengths to 1e-9."""
    for w in (_bent_world(), parse_world(_random_circles(150, seed=3))):
        full = _searched("full_graph").plan(w, seed=0, budget=60.0)
        res = _bounded(slack).plan(w, seed=0, budget=60.0)
        assert res.status == full.status == "success"
        for key in ("optimal_length", "length_to_goal_point"):
            assert res.trace[key] == pytest.approx(full.trace[key], rel=1e-9, abs=0.0), (w.name, slack, key)
        if slack == 0.0:
            assert res.trace["bound_rounds"] == 1 and res.trace["bound"] is None


def test_bounded_rounds_grow_until_the_optimum_fits():
    """From a bound below the optimum the rounds widen it (x4 slack) until the optimum is within it:
    the accepted round's bound holds the path, the one before did not, and the answer is the whole
    graph's."""
    w = _bent_world()
    straight = math.dist(w.start[:2], w.goal) - w.goal_radius
    res = _bounded(0.001).plan(w, seed=0, budget=60.0)
    full = _searched("full_graph").plan(w, seed=0, budget=60.0)
    L = res.trace["optimal_length"]
    assert L == pytest.approx(full.trace["optimal_length"], rel=1e-9, abs=0.0)
    k = res.trace["bound_rounds"]
    assert k >= 3
    assert res.trace["bound"] == pytest.approx(straight * (1 + 0.001 * 4 ** (k - 1)))
    assert res.trace["length_to_goal_point"] <= res.trace["bound"]
    # the round before could not hold it: the goal point's distance (the larger) was beyond its bound
    assert res.trace["length_to_goal_point"] > straight * (1 + 0.001 * 4 ** (k - 2))
    assert res.trace["cover_openings"] >= res.trace["covers_opened"] > 0


def test_the_bound_prunes_the_graph():
    """On a world whose route is nearly straight the first round's bound holds the optimum and leaves
    out most of the graph (otherwise the bound would be doing nothing)."""
    w = parse_world(_random_circles(400, seed=4))
    off = _bounded(0.0).plan(w, seed=0, budget=60.0)
    on = _bounded(OptimalPlanner.defaults["bound_slack"]).plan(w, seed=0, budget=60.0)
    assert on.trace["optimal_length"] == pytest.approx(off.trace["optimal_length"], rel=1e-9, abs=0.0)
    assert on.trace["bound_rounds"] <= 2
    assert on.trace["nodes"] < 0.5 * off.trace["nodes"]


@pytest.mark.parametrize("seed", range(3))
def test_visibility_bound_keeps_every_cover_a_free_tangent_reaches(seed):
    """The sight bound (from the nearest covers and the walls) may drop a cover only if none of its
    common tangents with the cover in question is free: checked against all pairs' free tangents."""
    from bench import tangents
    from planners.optimal import _LazyGraph

    w = _generated_world("random", 10 + seed)
    G = _LazyGraph(w, 32, OptimalPlanner.defaults["clearance_tol"] * w.scale, 40)
    G.sight.first_k = 6  # below the world's 25 covers, so that the bound is built and used
    n = len(w.covers)
    ii, jj = np.triu_indices(n, 1)
    bt = tangents.bitangents(w.covers.take(ii), w.covers.take(jj))
    free = G.free_segments(bt.p1, bt.p2)
    needed = {i: set() for i in range(n)}
    for p in np.unique(bt.pair[free]):
        needed[int(ii[p])].add(int(jj[p]))
        needed[int(jj[p])].add(int(ii[p]))
    dropped = 0
    among_dropped = 0
    for i in range(n):
        sight = set(G.sight.from_cover(i).tolist())
        assert needed[i] <= sight, (i, needed[i] - sight)
        dropped += n - 1 - len(sight)
        # the bound from the nearest few covers alone, as a round with a length bound builds it
        others = np.delete(np.arange(n), i)
        among = set(G.sight.from_cover_among(i, others).tolist())
        assert needed[i] <= among <= set(others.tolist()), (i, needed[i] - among)
        among_dropped += n - 1 - len(among)
    assert among_dropped > 0
    assert sum(map(len, needed.values())) > 0
    # and from a point: every cover a free tangent from the start reaches
    s = np.asarray(w.start[:2])
    ph = tangents.tangent_anomalies(s, w.covers)
    ok = np.isfinite(ph).all(axis=1)
    idx = np.nonzero(ok)[0]
    e = w.covers.take(idx)
    pts = np.concatenate([geometry.boundary_point(e, ph[ok, 0]), geometry.boundary_point(e, ph[ok, 1])])
    reach = set(np.concatenate([idx, idx])[G.free_segments(np.broadcast_to(s, pts.shape).copy(), pts)].tolist())
    assert reach and reach <= set(G.sight.from_point(s).tolist())
    assert dropped > 0  # the bound does prune: otherwise this test would check nothing


def test_lazy_search_keeps_its_budget_and_memory_at_10000_covers():
    """On main 10^4 covers with budget 1 ran past 100 s and took 2.8 GB. The lazy search checks its
    deadline between bounded steps and holds no all-pairs array: it stops with a timeout near the
    budget (the CPU allowance is generous: a contract, not a speed target) in little memory."""
    import time
    import tracemalloc

    w = parse_world(_random_circles(10_000))
    tracemalloc.start()
    t = time.process_time()
    res = OptimalPlanner().plan(w, seed=1, budget=0.3)
    cpu = time.process_time() - t
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert res.status == "timeout"
    assert "budget 0.3 s" in res.message and res.trace["stage"]
    assert res.trace["optimal_length"] is None
    assert cpu < 0.3 + 1.5, cpu
    assert peak < 200e6, peak


def test_sign_change_bitangents_complete_pairs_equal_the_full_search():
    """The lazy search's cheap common tangents (bench.tangents.sign_change_bitangents): a pair it calls
    complete has exactly the lines of tangents.bitangents; crossing pairs are never complete."""
    from bench import tangents
    from bench.geometry import Ellipses

    rng = np.random.default_rng(3)
    k = 400
    e1 = Ellipses.from_arrays(rng.uniform(0, 10, (k, 2)), rng.uniform(0.2, 2.0, (k, 2)), rng.uniform(0, np.pi, k))
    e2 = Ellipses.from_arrays(rng.uniform(0, 10, (k, 2)), rng.uniform(0.2, 2.0, (k, 2)), rng.uniform(0, np.pi, k))
    fast, complete = tangents.sign_change_bitangents(e1, e2)
    full = tangents.bitangents(e1, e2)
    assert 0 < complete.sum() < k  # both kinds of pair occur
    for p in range(k):
        inner = np.sum((full.pair == p) & (full.kind == tangents.INNER))
        if complete[p]:
            a = np.sort(fast.alpha[fast.pair == p])
            b = np.sort(full.alpha[full.pair == p])
            assert len(a) == len(b) == 4 and inner == 2  # disjoint
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
        else:
            assert inner == 0 or np.sum(fast.pair == p) < 4


# ------------------------------------------------------------------ the lazy search's indexes (issue 17)


def _line_key(p1, p2):
    """A tangent segment as a sortable key, the same whichever end comes first."""
    a, b = (tuple(p1), tuple(p2)) if tuple(p1) <= tuple(p2) else (tuple(p2), tuple(p1))
    return a + b


@pytest.mark.parametrize("seed", range(3))
def test_pair_cache_gives_the_full_searchs_lines_from_either_cover(seed):
    """_PairCache computes a pair's common tangents once, in the frame of its lower-numbered cover; asked
    from either cover it must give what tangents.bitangents gives for that order: the same segments
    (ends on the same covers), for disjoint pairs from the cache and for crossing ones by the full search."""
    from bench import tangents
    from bench.geometry import Ellipses
    from planners.optimal import _PairCache

    rng = np.random.default_rng(seed)
    n = 60
    covers = Ellipses.from_arrays(rng.uniform(0, 12, (n, 2)), rng.uniform(0.2, 1.5, (n, 2)), rng.uniform(0, np.pi, n))
    cache = _PairCache(covers, 32)
    crossing = 0
    for i in (0, 17, n - 1, 17):  # 17 twice: the second time every pair comes from the cache
        others = np.delete(np.arange(n), i)
        got = cache.bitangents(i, others)
        ref = tangents.bitangents(covers.take(np.full(len(others), i)), covers.take(others))
        for k in range(len(others)):
            g, r = got.pair == k, ref.pair == k
            assert g.sum() == r.sum(), (i, others[k])
            gs = sorted(_line_key(a, b) for a, b in zip(got.p1[g], got.p2[g]))
            rs = sorted(_line_key(a, b) for a, b in zip(ref.p1[r], ref.p2[r]))
            np.testing.assert_allclose(np.array(gs).reshape(-1, 4), np.array(rs).reshape(-1, 4), rtol=0, atol=1e-9)
            # p1 lies on cover i, p2 on the other one
            for pts, j in ((got.p1[g], i), (got.p2[g], others[k])):
                d = pts - covers.centers[j]
                cs, sn = math.cos(covers.angles[j]), math.sin(covers.angles[j])
                a, b = covers.semi_axes[j]
                norm = ((d[:, 0] * cs + d[:, 1] * sn) / a) ** 2 + ((-d[:, 0] * sn + d[:, 1] * cs) / b) ** 2
                np.testing.assert_allclose(norm, 1.0, atol=1e-9)
            complete, _ = cache.lines(i, others[k:k + 1])
            crossing += int(not complete[0])
    assert crossing > 0  # both kinds of pair were checked
    assert cache.size == len({(min(i, j), max(i, j)) for i in (0, 17, n - 1) for j in range(n) if j != i})


def test_cover_grid_lists_every_cover_a_segment_enters():
    """_CoverGrid.pairs is a superset of the (segment, cover) pairs whose segment enters the cover: checked
    against the exact test on every pair, for short, long, grazing, zero-length segments and segments
    outside the covers' extent, with covers of very different sizes."""
    from bench.geometry import Ellipses
    from planners.optimal import _CoverGrid, _pair_enters

    rng = np.random.default_rng(5)
    n = 300
    semi = np.where(rng.random((n, 1)) < 0.1, rng.uniform(2.0, 6.0, (n, 2)), rng.uniform(0.05, 0.8, (n, 2)))
    covers = Ellipses.from_arrays(rng.uniform(0, 100, (n, 2)), semi, rng.uniform(0, np.pi, n))
    rho = covers.semi_axes.max(axis=1)
    grid = _CoverGrid(covers.centers, rho)
    k = 3000
    p0 = rng.uniform(-20, 120, (k, 2))
    p1 = np.where(rng.random((k, 1)) < 0.5, p0 + rng.normal(0, 2, (k, 2)), rng.uniform(-20, 120, (k, 2)))
    p1[:50] = p0[:50]  # zero length
    # grazing: segments along a tangent line of a cover, 1e-9 inside it
    c, a = covers.centers[:200], covers.semi_axes[:200]
    th = covers.angles[:200]
    u = np.stack([np.cos(th), np.sin(th)], axis=1)
    v = np.stack([-np.sin(th), np.cos(th)], axis=1)
    base = c + v * (a[:, 1:2] * (1 - 1e-9))
    p0 = np.concatenate([p0, base - 3 * a[:, :1] * u])
    p1 = np.concatenate([p1, base + 3 * a[:, :1] * u])
    grid.MAX_SAMPLES = 5000  # several batches
    rows, cols = grid.pairs(p0, p1)
    listed = set(zip(rows.tolist(), cols.tolist()))
    assert len(listed) == len(rows)  # each pair once
    ii = np.repeat(np.arange(len(p0)), n)
    jj = np.tile(np.arange(n), len(p0))
    hit = _pair_enters(p0[ii], p1[ii], covers, jj, 0.0)
    need = set(zip(ii[hit].tolist(), jj[hit].tolist()))
    assert len(need) > 1000 and need <= listed
    assert len(listed) < 0.2 * len(p0) * n  # and it prunes
    # listed piece by piece from the start (as _SegmentTest.free does), the same pairs
    m = grid.samples(p0, p1)
    pieces, j0, width = set(), 0, 3
    while j0 < m.max():
        r, c = grid.pairs(p0, p1, j0, j0 + width, m)
        pieces |= set(zip(r.tolist(), c.tolist()))
        j0, width = j0 + width, 2 * width
    assert pieces == listed


def test_segment_test_by_pieces_gives_the_same_answers():
    """_SegmentTest.free lists a long segment's covers piece by piece and stops at a blocker: the same
    answers as one listing of the whole segment, on long segments through a 2,000-cover field."""
    from planners.optimal import _SegmentTest, _Sight

    w = parse_world(_random_circles(2000, seed=6))
    tol = OptimalPlanner.defaults["clearance_tol"] * w.scale
    sight = _Sight(w, tol)
    rng = np.random.default_rng(7)
    L = w.bounds[2]
    p0, p1 = rng.uniform(0, L, (4000, 2)), rng.uniform(0, L, (4000, 2))
    p1[:2000] = p0[:2000] + rng.normal(0, 8, (2000, 2))  # short ones, often free
    answers = []
    for window in (1, 8, 10**9):
        seg = _SegmentTest(w.covers, tol, 40, sight.tree, sight.rho)
        seg.WINDOW = window
        seg.DENSE_PAIRS = 0  # every batch through the grid
        answers.append(seg.free(p0, p1))
    assert np.array_equal(answers[0], answers[2]) and np.array_equal(answers[1], answers[2])
    assert 100 < answers[2].sum() < len(p0) - 100  # both kinds of answer occur


def test_tangent_wall_bounds_equal_wall_bounds():
    """_tangent_wall_bounds is _wall_bounds for the two families of tangent directions, bit for bit,
    including cuts at the axis directions where a component changes sign."""
    from planners.optimal import _tangent_wall_bounds, _wall_bounds

    rng = np.random.default_rng(2)
    for trial in range(500):
        cuts = np.unique(rng.uniform(0, 2 * np.pi, rng.integers(1, 40)))
        if trial % 3 == 0:
            cuts = np.unique(np.r_[cuts, 0.0, np.pi / 2, np.pi, 1.5 * np.pi])
        nxt = np.r_[cuts[1:], cuts[0] + 2 * np.pi]
        c, r = rng.uniform(-5, 15, 2), rng.uniform(0, 3)
        got = _tangent_wall_bounds(c - r, c + r, cuts, (0.0, 0.0, 10.0, 8.0), 1e-9)
        for fam, sign in enumerate((1.0, -1.0)):
            t0 = sign * np.stack([-np.sin(cuts), np.cos(cuts)], axis=1)
            t1 = sign * np.stack([-np.sin(nxt), np.cos(nxt)], axis=1)
            ref = _wall_bounds(c - r, c + r, np.stack([t0, t1], axis=1), (0.0, 0.0, 10.0, 8.0), 1e-9)
            assert np.array_equal(got[fam], ref)


def test_envelope_is_the_least_bound_of_the_blockers_over_each_piece():
    """_envelope against the plain definition: per piece the least weight of the arcs holding it, per cut
    the least of the arcs holding it strictly inside, folded from the doubled circle, capped by the walls."""
    from planners.optimal import _envelope

    rng = np.random.default_rng(4)
    for _ in range(200):
        e = int(rng.integers(1, 60))
        cuts = np.sort(rng.uniform(0, 2 * np.pi, e))
        m = int(rng.integers(0, 40))
        lo = rng.integers(0, e, m)
        hi = lo + rng.integers(1, e + 1, m)
        w = rng.uniform(1, 100, m)
        walls = rng.uniform(20, 200, e)
        piece = np.array([min([w[k] for k in range(m) if lo[k] <= p < hi[k] or lo[k] <= p + e < hi[k]] + [walls[p]])
                          for p in range(e)])
        at_cut = np.array([min([w[k] for k in range(m) if lo[k] < p < hi[k] or lo[k] < p + e < hi[k]]
                               + [walls[p], walls[p - 1]]) for p in range(e)])
        got = _envelope(cuts, lo, hi, w, walls)
        np.testing.assert_array_equal(got[0], piece)
        np.testing.assert_array_equal(got[1], at_cut)


@pytest.mark.parametrize("graze", [0.25, 0.9])
def test_sight_bound_keeps_a_cover_whose_tangent_grazes_a_blocker_within_the_tolerance(graze):
    """The sight bound treats a blocker as cover k eroded by the clearance tolerance. Here the only free
    common tangent of covers i and j, y = 1, enters cover k (above it) by less than the tolerance, so the
    segment test counts it as free; every other ray from i towards j meets k or cover m (below, its top
    just under y = 1). The bound must keep j; built from the covers themselves it would drop j."""
    from planners.optimal import _LazyGraph

    tol_rel = OptimalPlanner.defaults["clearance_tol"]
    bounds = (-1.5, -3.5, 21.5, 3.1)
    scale = math.hypot(bounds[2] - bounds[0], bounds[3] - bounds[1])
    eps = graze * tol_rel * scale  # how far the tangent y = 1 enters cover k
    obs = [ellipse(0, 0, 1, 1), ellipse(20, 0, 1, 1), ellipse(10, 2 - eps, 1, 1),  # i, j, k
           ellipse(10, -1, 1, 2 - eps / 2)]  # m: from y = -3 to just under the tangent
    w = parse_world(world_doc(obs, bounds=bounds, start=(-1.2, -3.3), goal=(21.2, -3.3), goal_radius=0.1))
    G = _LazyGraph(w, 32, tol_rel * w.scale, 40)
    G.sight.first_k = 2  # the bound from k and m
    assert 1 in set(G.sight.from_cover(0).tolist())
    free = G.free_segments(np.array([[0.0, 1.0], [0.0, -1.0]]), np.array([[20.0, 1.0], [20.0, -1.0]]))
    assert free.tolist() == [True, False]  # the segment test: y = 1 free, y = -1 blocked by m
    _same_answer(w)


@pytest.mark.parametrize("name", ["model4", "classic/u_trap", "classic/overlapping_cluster"])
def test_drawn_arcs_tested_against_nearby_covers_only_are_the_same_paths(name, monkeypatch):
    """_clear_arc tests a refined arc only against the covers whose boxes meet its own; the path must
    be bit for bit the one of the test against every other cover (the method before issue 17)."""
    import planners.optimal as optimal_mod

    def against_all(world, i, ell, phi0, dphi, poly, arc_tol, exact, boxes=None):
        others = world.covers.take(np.delete(np.arange(len(world.covers)), i)) if len(world.covers) > 1 else None
        tol = arc_tol
        for _ in range(12):
            ok = geometry.polyline_in_bounds(poly, world.bounds, tol=0.5 * optimal_mod.collision_tol(world))
            if ok and others is not None:
                ok = geometry.first_collision(poly, others, tol=0.5 * optimal_mod.collision_tol(world)) is None
            if ok:
                return poly
            tol /= 4.0
            poly = optimal_mod._discretise_arc(ell, phi0, dphi, tol, exact)
        return poly

    w = load_world(ROOT / "worlds" / f"{name}.json")
    new = plan(w)
    monkeypatch.setattr(optimal_mod, "_clear_arc", against_all)
    old = plan(w)
    assert new.status == old.status == "success"
    assert len(new.path) > 3 and np.array_equal(new.path, old.path)
