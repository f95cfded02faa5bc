"""TangentBug (planners/tangent_bug.py): the sensor, the boundary walker and the algorithm."""

from __future__ import annotations

import inspect
import json
import math

import numpy as np
import pytest

from bench import geometry
from bench.metrics import COLLISION_TOL, judge
from bench.planner import ParamError
from bench.registry import Registry
from bench.world import load_world, parse_world
from planners.tangent_bug import (
    WALL_HALF_THICKNESS,
    WALL_LENGTH,
    TangentBugPlanner,
    _Scene,
    _Sensor,
)
from tests.common import CLASSIC, ROOT

BUDGET = 20.0  # generous: a timeout here would be a failure, not a result


def _world(name: str):
    return load_world(ROOT / "worlds" / "classic" / f"{name}.json")


_cache: dict = {}


def _run(name: str, **params):
    key = (name, tuple(sorted(params.items())))
    if key not in _cache:
        w = _world(name)
        _cache[key] = (w, TangentBugPlanner(**params).plan(w, seed=1, budget=BUDGET))
    return _cache[key]


# -- the sensor ------------------------------------------------------------------------------


def test_endpoints_are_exact_and_visible():
    w = _world("overlapping_cluster")
    sc = _Scene(w, 1e-3, 0.5)
    T = np.array(w.goal)
    sensor = _Sensor(sc, 5.0, T, 90)
    rng = np.random.default_rng(1)
    n_tangent = n_range = 0
    for _ in range(40):
        x = rng.uniform([12, 12], [32, 30])
        if geometry.any_inside(x[None, :], sc.obs, tol=0.0)[0]:
            continue
        ends = sensor.endpoints(x)
        assert len(ends) == len(ends.obs) == len(ends.phi) == len(ends.kind)
        if len(ends) == 0:
            continue
        # every endpoint lies on its obstacle's boundary ...
        local = geometry.to_local(ends.pts, sc.obs)[np.arange(len(ends)), ends.obs]
        r = np.hypot(local[:, 0] / sc.a[ends.obs], local[:, 1] / sc.b[ends.obs])
        np.testing.assert_allclose(r, 1.0, atol=1e-9)
        # ... within range and in plain sight (the segment enters no cover).
        d = np.hypot(*(ends.pts - x).T)
        assert np.all(d <= 5.0 + 1e-9)
        shrunk = x + (ends.pts - x) * (1 - 1e-6)
        for q in shrunk:
            assert geometry.first_collision(np.array([x, q]), sc.obs, tol=1e-7) is None
        # tangent points: the ray is tangent there (direction perpendicular to the normal)
        tang = ends.kind == 0
        if tang.any():
            k, ph = ends.obs[tang], ends.phi[tang]
            u = (ends.pts[tang] - x) / d[tang, None]
            n = np.array([sc.normal(int(kk), float(pp)) for kk, pp in zip(k, ph)])
            np.testing.assert_allclose(np.einsum("ij,ij->i", u, n), 0.0, atol=1e-7)
        # sensing-circle crossings: exactly at range R
        rng_ = ends.kind == 1
        np.testing.assert_allclose(d[rng_], 5.0, atol=1e-9)
        n_tangent += int(tang.sum())
        n_range += int(rng_.sum())
    assert n_tangent > 10 and n_range > 10


def test_walls_stand_for_the_bounds():
    w = _world("empty")
    sc = _Scene(w, 1e-3, 0.5)
    assert sc.n == 4 and sc.n_covers == 0
    x0, y0, x1, y1 = w.bounds
    # The walls' inner sides lie inside the box by at most 1.25e-3 of their half thickness ...
    b = WALL_HALF_THICKNESS * max(x1 - x0, y1 - y0)
    assert b == 1.0  # 50 x 40
    bulge = b * (1 - math.sqrt(1 - (1 / (2 * WALL_LENGTH)) ** 2))
    assert bulge <= 1.26e-3
    for k in range(4):
        phi = np.linspace(0, 2 * np.pi, 200_001)
        p = sc.boundary(k, phi)
        inner = geometry.in_bounds(p, w.bounds, tol=1e-12)
        assert inner.sum() > 100
        depth = np.minimum.reduce([p[inner, 0] - x0, x1 - p[inner, 0], p[inner, 1] - y0, y1 - p[inner, 1]])
        assert depth.max() <= bulge + 1e-12
    # ... they overlap at the corners, so the bounds are one obstacle, and a ray always hits.
    assert len(set(sc.component.tolist())) == 1
    ang = np.linspace(0, 2 * np.pi, 50)
    r = geometry.ray_cast(np.repeat([[25.0, 20.0]], 50, axis=0), ang, sc.obs)
    assert np.all(np.isfinite(r)) and np.all(r <= math.hypot(25, 20) + 1e-9)


def test_boundary_walk_stays_just_outside_the_union():
    w = _world("u_trap")
    delta = 1e-3
    sc = _Scene(w, delta, 0.5)
    k, phi = 0, sc.project(0, [26.0, 20.0])
    pts = [sc.offset_point(k, phi)[None, :]]
    total = 0.0
    visited = set()
    for _ in range(120):
        p, k, phi, walked, switched, _ = sc.walk(k, phi, 1, 0.5)
        visited.update(switched)
        pts.append(p)
        total += walked
    P = np.vstack(pts)
    assert visited == {0, 1, 2}  # round all three bars of the U
    assert total == pytest.approx(60.0, rel=1e-3)
    assert geometry.first_collision(P, w.covers, tol=COLLISION_TOL) is None
    assert geometry.first_collision(P, w.covers, tol=1e-7) is None
    d, _ = geometry.nearest_cover_distance(P, w.covers)
    np.testing.assert_allclose(d, delta, atol=1e-6)  # every vertex at the offset
    assert np.hypot(*np.diff(P, axis=0).T).max() <= 0.5 + 1e-9


# -- the algorithm on the classic worlds ----------------------------------------------------


def test_u_trap_is_solved():
    w, r = _run("u_trap")
    assert r.status == "success", r.message
    assert judge(w, r)[0] == "success"
    assert r.trace["boundary_following_episodes"] >= 1
    switches = r.trace["mode_switches"]
    assert switches[0]["to"] == "boundary_following"
    assert any(s["to"] == "motion_to_goal" and s["reason"] == "d_reach<d_followed" for s in switches)


def test_enclosed_goal_is_unreachable_not_a_timeout():
    w, r = _run("enclosed_goal")
    assert r.status == "no_solution", r.message
    assert r.trace["stop_reason"] == "loop_completed"
    assert judge(w, r)[0] == "no_solution"
    # the loop went all the way round the ring (outer perimeter ~ 2 pi 6.5)
    assert r.trace["boundary_walked"] > 30


@pytest.mark.parametrize("name", ["empty", "long_wall", "rotated_bar", "narrow_corridor", "overlapping_cluster"])
def test_solves(name):
    w, r = _run(name)
    assert r.status == "success", r.message
    assert np.array_equal(r.path[-1], np.array(w.goal))


@pytest.mark.parametrize("R", [math.inf, 2.0])
def test_other_sensor_ranges(R):
    _, r = _run("u_trap", sensor_range=R)
    assert r.status == "success", r.message
    _, r = _run("enclosed_goal", sensor_range=R)
    assert r.status == "no_solution", r.message


def test_straight_when_nothing_blocks():
    _, r = _run("narrow_corridor")
    assert len(r.path) == 2  # the start-goal segment threads the corridor
    assert r.trace["sensor_readings"] == 0


@pytest.mark.parametrize("world_file", CLASSIC, ids=[p.stem for p in CLASSIC])
def test_path_contract(world_file):
    w, r = _run(world_file.stem)
    path = np.asarray(r.path)
    assert path.ndim == 2 and path.shape[1] == 2
    assert np.array_equal(path[0], np.array(w.start[:2]))  # exactly the start
    assert geometry.first_collision(path, w.covers, tol=COLLISION_TOL) is None
    assert geometry.polyline_in_bounds(path, w.bounds, tol=0.0)
    assert judge(w, r)[0] == r.status  # the harness agrees with the planner's claim


def test_stays_in_bounds_next_to_walls():
    """A cover that meets the bounds: following it leads along the wall, never out of the box."""
    doc = {"format": "navbench-world/1", "name": "wall", "bounds": [0, 0, 30, 20],
           "start": [3, 10], "goal": [27, 10],
           "obstacles": [{"id": "w", "ellipse": {"center": [15, 6], "semi_axes": [1.0, 9.0], "angle": 0.0}}]}
    w = parse_world(doc)
    r = TangentBugPlanner().plan(w, 1, BUDGET)
    assert r.status == "success", r.message
    assert geometry.polyline_in_bounds(r.path, w.bounds, tol=0.0)
    assert geometry.first_collision(r.path, w.covers, tol=COLLISION_TOL) is None
    # and with the passage closed by the bounds too, it is unreachable
    doc["obstacles"].append({"id": "v", "ellipse": {"center": [15, 17], "semi_axes": [1.0, 5.0], "angle": 0.0}})
    r = TangentBugPlanner().plan(parse_world(doc), 1, BUDGET)
    assert r.status == "no_solution", r.message


# -- contract details -----------------------------------------------------------------------


def test_deterministic():
    w = _world("u_trap")
    a = TangentBugPlanner().plan(w, 1, BUDGET)
    b = TangentBugPlanner().plan(w, 99, BUDGET)
    assert a.status == b.status
    np.testing.assert_array_equal(a.path, b.path)
    assert TangentBugPlanner.stochastic is False


def test_timeout_when_budget_is_spent():
    w = _world("u_trap")
    r = TangentBugPlanner().plan(w, 1, budget=0.0)
    assert r.status == "timeout" and r.trace["stop_reason"] == "budget"
    assert np.array_equal(r.path[0], np.array(w.start[:2]))
    r = TangentBugPlanner(max_iterations=3).plan(w, 1, BUDGET)
    assert r.status == "timeout" and "sensor readings" in r.message


def test_trace_figures():
    _, r = _run("u_trap")
    t = r.trace
    for key in ("stop_reason", "final_mode", "mode_switches", "n_mode_switches",
                "boundary_following_episodes", "boundary_walked", "sensor_readings", "sensor_range"):
        assert key in t
    assert t["n_mode_switches"] == len(t["mode_switches"])
    json.dumps(t)
    _, r = _run("u_trap", sensor_range=math.inf)
    json.dumps(r.trace)  # inf is written as "inf"


def test_parameters_documented_and_checked():
    src = inspect.getsource(TangentBugPlanner)
    for key in TangentBugPlanner.defaults:
        line = next(ln for ln in src.splitlines() if f'"{key}":' in ln)
        assert "#" in line, f"parameter {key} has no comment"
    reg = Registry(entry_points=False)
    assert isinstance(reg.create("tangent_bug", overrides={"sensor_range": "inf"}), TangentBugPlanner)
    with pytest.raises(ParamError):
        reg.create("tangent_bug", overrides={"range": 3})
    with pytest.raises(ParamError):
        TangentBugPlanner(sensor_range=0.0)
    with pytest.raises(ParamError):
        TangentBugPlanner(rays=2)


SUITE_CASES = [  # worlds that once exposed bugs (a stale goal direction in the leave test)
    "corridor/easy/corridor_s501_005", "maze/hard/maze_s603_008", "maze/medium/maze_s602_006",
    "random/hard/random_s103_007", "wall/hard/wall_s403_007",
]


@pytest.mark.parametrize("case", SUITE_CASES)
def test_suite_worlds(case):
    path = ROOT / "worlds" / "suites" / "standard" / f"{case}.json"
    if not path.exists():
        pytest.skip(f"{case} is not in this checkout")
    w = load_world(path)
    r = TangentBugPlanner().plan(w, 1, BUDGET)
    assert geometry.first_collision(r.path, w.covers, tol=COLLISION_TOL) is None
    assert geometry.polyline_in_bounds(r.path, w.bounds, tol=0.0)
    # TangentBug is complete: it reaches every reachable goal and proves the others unreachable.
    assert r.status == ("no_solution" if w.expected == "no_solution" else "success"), r.message
    assert judge(w, r)[0] == r.status


# -- the STRtree of obstacle boxes answers exactly as the dense scans did -----------------------


@pytest.fixture(scope="module")
def random_2000():
    from bench.generate import generate_world

    g = generate_world("random", 7, 0, checker=None, obstacles=2000, size=(8000.0, 40.0))
    return parse_world(dict(g.doc, name="random_2000"), "<random 2000>")


def test_box_index_equals_the_dense_scans(random_2000):
    sc = _Scene(random_2000, 1e-3, 0.5)
    bx = sc.boxes
    rng = np.random.default_rng(11)
    for x, y in rng.uniform([0.0, 0.0], [8000.0, 40.0], size=(100, 2)):
        for R in (0.0, 5.0, 60.0):
            dense = np.flatnonzero((bx[:, 0] <= x + R) & (bx[:, 2] >= x - R)
                                   & (bx[:, 1] <= y + R) & (bx[:, 3] >= y - R))
            assert np.array_equal(sc.index.query(x - R, y - R, x + R, y + R), dense)
    # overlapping pairs: the dense i < j scan, in the same (lexicographic) order
    ov = ((bx[:, None, 0] <= bx[None, :, 2]) & (bx[None, :, 0] <= bx[:, None, 2])
          & (bx[:, None, 1] <= bx[None, :, 3]) & (bx[None, :, 1] <= bx[:, None, 3]))
    ii, jj = np.nonzero(np.triu(ov, 1))
    gi, gj = sc.index.overlapping_pairs()
    assert len(ii) > 100 and np.array_equal(gi, ii) and np.array_equal(gj, jj)
    # points inside some cover: near the centres, and uniformly spread
    pts = np.vstack([sc.C[:2000] + rng.normal(0.0, 1.0, size=(2000, 2)),
                     rng.uniform([0.0, 0.0], [8000.0, 40.0], size=(2000, 2))])
    dense = geometry.inside(pts, sc.obs, tol=1e-9).any(axis=1)
    assert dense.sum() > 500
    assert np.array_equal(sc.index.any_inside(pts, sc.obs, tol=1e-9), dense)


def test_free_along_equals_the_full_ray_cast(random_2000):
    sc = _Scene(random_2000, 1e-3, 0.5)
    T = np.array(random_2000.goal, dtype=float)
    sensor = _Sensor(sc, 5.0, T, 90)
    rng = np.random.default_rng(12)
    hits = 0
    for x in rng.uniform([0.0, 0.0], [8000.0, 40.0], size=(200, 2)):
        u = T - x
        dT = float(np.hypot(*u))
        u = u / dT
        full = float(geometry.ray_cast(x[None, :], u[None, :], sc.obs)[0])
        fast = sensor.free_along(x, u, dT)
        if full < dT:
            assert fast == full
            hits += 1
        else:
            assert fast >= dT * (1 - 1e-12)
    assert hits > 100


def test_set_up_of_a_big_world_ends_in_timeout_at_the_budget(random_2000):
    r = TangentBugPlanner().plan(random_2000, 1, 1e-6)
    assert r.status == "timeout"
    assert "setting up" in r.message
    assert np.array_equal(r.path, np.array([random_2000.start[:2]], dtype=float))


# -- the paths pinned before the boundary walker moved to bench/boundary.py -----------------

# Per bundled world: status, points, path length, sum of x, sum of y of TangentBug's path with the
# defaults (seed 1, budget 20 s), recorded by the code before the extraction (commit on main
# 0230dc3); u_trap re-pinned at the merge of main 1968d44, whose geometry changes moved its path
# (main's own tangent_bug.py gives the same 259 points there). The shared walker must give the
# same paths.
#
# model1-4 (one layout) have two recorded paths: the 209-point one of the machine the pins were
# recorded on and the 199-point one of an AMD EPYC machine without AVX-512 (2026-12-23, numpy
# 2.4.6, scipy 1.17.1, shapely 2.2.0 and 2.1.2 alike; the same code, main at 6d533ed, gives 199
# there). The likely cause, not verified for want of an AVX-512 machine here: numpy's sin and cos
# round their last bit differently with AVX-512 (SVML) than without, and one of TangentBug's
# discrete choices on this layout follows those bits. Perturbing the start by up to 1e-10 does not
# move the 199-point path, so it is not chaotic in the input. Either recorded path passes; any
# other fails.
_MODEL_PATHS = (("success", 209, 59.71844976717027, 3702.195276036672, 3454.5313269726175),
                ("success", 199, 61.5312200355161, 3394.0853764297767, 3217.851190886462))
PINNED = {
    "model1": _MODEL_PATHS,
    "model2": _MODEL_PATHS,
    "model3": _MODEL_PATHS,
    "model4": _MODEL_PATHS,
    "wall_following": ("success", 367, 78.1651882320788, 9351.480492441056, 5191.631549654052),
    "empty": ("success", 2, 40.0, 50.0, 40.0),
    "enclosed_goal": ("no_solution", 652, 75.65776540800533, 26001.782089888162, 13034.654239826632),
    "long_wall": ("success", 271, 66.23801917906596, 6664.956037062386, 8910.48308173058),
    "narrow_corridor": ("success", 2, 46.0, 50.0, 16.0),
    "overlapping_cluster": ("success", 99, 49.29726693973209, 1921.4919262663475, 1657.1764902097782),
    "rotated_bar": ("success", 98, 44.666865754099526, 1592.4937609600302, 2645.6612353299),
    "u_trap": ("success", 259, 74.86490074079813, 5466.4102934274615, 6968.98976255993),
}


@pytest.mark.parametrize("name", sorted(PINNED))
def test_paths_are_those_pinned_before_the_extraction(name):
    from tests.test_conformance import WORLDS

    world = load_world(next(p for p in WORLDS if p.stem == name))
    r = TangentBugPlanner().plan(world, seed=1, budget=BUDGET)
    p = np.asarray(r.path, dtype=float)
    pins = PINNED[name] if isinstance(PINNED[name][0], tuple) else (PINNED[name],)
    matching = [pin for pin in pins if (r.status, len(p)) == pin[:2]]
    assert matching, (name, r.status, len(p), [pin[:2] for pin in pins])
    length, sx, sy = matching[0][2:]
    got = (float(np.hypot(*np.diff(p[:, :2], axis=0).T).sum()), float(p[:, 0].sum()), float(p[:, 1].sum()))
    np.testing.assert_allclose(got, (length, sx, sy), rtol=1e-9)


def test_a_long_chord_along_a_wall_does_not_cut_the_tip_of_a_cover():
    # A tall cover pokes through the top bound; where the walk along the top wall runs, its tip
    # is 0.78 wide, placed between two vertices of a walk of step 1.28 (both 0.25 from it): the
    # chord between them must not cut through the tip.
    def tip_world(x_tip):
        return parse_world({
            "format": "navbench-world/1", "name": "tip", "bounds": [0, 0, 50, 40], "start": [5, 5],
            "goal": [45, 5], "safety": 0.0, "robot_radius": 0.1,
            "obstacles": [{"id": "tip", "ellipse": {"center": [x_tip, 40.3], "semi_axes": [0.6, 0.4],
                                                    "angle": 0.0}}],
        })

    def walk(w):
        sc = _Scene(w, 1e-3, 1.28)
        top = sc.n_covers + 2
        phi = sc.project(top, np.array([20.0, 39.99]))
        assert float(sc.tangent(top, phi)[0]) > 0  # counter-clockwise runs toward +x here
        pts, _, _, _, switched, _ = sc.walk(top, phi, 1, 15.0)
        return sc, top, phi, pts, switched

    _, _, _, free_pts, _ = walk(tip_world(45.0))  # the tip out of the way: the bare vertices
    x6, x7 = free_pts[6, 0], free_pts[7, 0]
    assert 1.2 < x7 - x6 < 1.3
    w = tip_world(0.5 * (x6 + x7))
    sc, top, phi, pts, switched = walk(w)
    assert 0 in switched
    assert geometry.first_collision(np.vstack([sc.offset_point(top, phi), pts]), w.covers, tol=0.0) is None
