"""bench/freespace.py: the unreachability proof agrees with the optimal planner's own search.

The search is run with the proof switched off (``prove_unreachable = False``), so each comparison
sets two independent methods against each other: the polygon bracket of the free space's
components and the exact tangent visibility graph.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import shapely

from bench import freespace
from bench.generate import generate_worlds, reachability_checker
from bench.geometry import Ellipses, support_point
from bench.metrics import judge
from bench.world import load_world, parse_world
from planners.optimal import OptimalPlanner
from tests.common import WORLDS, bundled_worlds

BOUNDS = (0.0, 0.0, 20.0, 12.0)
SCALE = math.hypot(20.0, 12.0)


def doc(obstacles, start=(1.0, 6.0), goal=(19.0, 6.0), goal_radius=0.5, bounds=BOUNDS):
    return {"format": "navbench-world/1", "name": "t", "bounds": list(bounds), "start": list(start),
            "goal": list(goal), "goal_radius": goal_radius, "robot_radius": 0.0, "safety": 0.0,
            "obstacles": obstacles}


def ellipse(cx, cy, a, b, ang=0.0):
    return {"ellipse": {"center": [float(cx), float(cy)], "semi_axes": [float(a), float(b)], "angle": float(ang)}}


def search_finds_a_path(world) -> bool:
    """The optimal planner's search alone (no proof), judged by the harness."""
    planner = OptimalPlanner()
    planner.prove_unreachable = False
    status, message = judge(world, planner.plan(world, seed=0, budget=60.0))
    assert status in ("success", "no_solution"), message
    return status == "success"


def assert_agree(world) -> freespace.Proof:
    proof = freespace.prove(world)
    assert proof.reachable is not None, proof.message
    assert proof.reachable == search_finds_a_path(world), (world.name, proof)
    return proof


def facing_pair(gap: float, a=(3.0, 1.2, 0.4), b=(2.5, 0.7, 2.0), centre=(10.0, 6.0), normal=1.3):
    """Two rotated ellipses whose boundaries face each other across a strip ``gap`` wide (a negative
    gap: they overlap that deep), the strip's normal at angle ``normal``: the support points with
    opposite normals are ``gap`` apart along it, so the separating distance is exactly ``gap``."""
    n = np.array([math.cos(normal), math.sin(normal)])
    ea = Ellipses.from_arrays([[0.0, 0.0]], [a[:2]], [a[2]])
    eb = Ellipses.from_arrays([[0.0, 0.0]], [b[:2]], [b[2]])
    pa = support_point(ea, normal)[0]           # A's point facing +n, A centred at the origin
    pb = support_point(eb, normal + math.pi)[0]  # B's point facing -n, B centred at the origin
    ca = np.asarray(centre) - pa
    cb = np.asarray(centre) + gap * n - pb
    return [ellipse(*ca, *a), ellipse(*cb, *b)]


# ---------------------------------------------------------------------------------------
# every bundled world

BUNDLED = bundled_worlds()
# The suite's hard folders take the search seconds each: the quick run keeps the top-level and
# classic worlds and the first world of every suite folder; the slow run takes all of them.
QUICK = [p for p in BUNDLED if "suites" not in p.parts or p.stem.endswith("_000")]


@pytest.mark.parametrize("path", QUICK, ids=lambda p: p.stem)
def test_bundled_worlds_agree_with_the_search(path):
    world = load_world(path)
    proof = assert_agree(world)
    if world.expected is not None:
        assert proof.reachable == (world.expected == "success")


@pytest.mark.slow
def test_every_bundled_world_agrees_with_the_search():
    labelled_unreachable = 0
    for path in BUNDLED:
        world = load_world(path)
        proof = assert_agree(world)
        if world.expected is not None:
            assert proof.reachable == (world.expected == "success"), path
        labelled_unreachable += world.expected == "no_solution"
    assert labelled_unreachable >= 2  # enclosed_goal and the sealed walls of wall/hard


def test_enclosed_goal_is_proved_in_the_first_round_and_the_planner_says_so_without_a_graph():
    world = load_world(WORLDS / "classic" / "enclosed_goal.json")
    proof = freespace.prove(world)
    assert (proof.reachable, proof.by, proof.rounds) == (False, "inscribed", 0)
    res = OptimalPlanner().plan(world, seed=0, budget=10.0)
    assert res.status == "no_solution" and res.proved
    assert "separates start and goal" in res.message and res.trace["proof"] == "inscribed"
    assert "nodes" not in res.trace  # no graph was built


# ---------------------------------------------------------------------------------------
# generated worlds, unchecked (so that unreachable attempts are kept)

GENERATED = [
    ("random", 11, {"obstacles": 60}),
    ("random", 12, {"obstacles": 90}),
    ("cluttered", 13, {"obstacles": 60}),
    ("wall", 14, {"walls": 2, "closed": 0.5}),
    ("trap", 15, {"traps": 2, "obstacles": 6}),
    ("maze", 16, {"walls": 3}),
    ("corridor", 17, {"width": 1.2}),
]


@pytest.mark.parametrize("kind,seed,params", GENERATED, ids=[f"{k}-{s}" for k, s, _ in GENERATED])
def test_generated_worlds_agree_with_the_search(kind, seed, params):
    answers = [assert_agree(parse_world(d)).reachable for d in generate_worlds(kind, 2, seed, checker=None, **params)]
    if kind == "wall":  # half the walls sealed: this seed draws one open and one sealed world
        assert answers == [True, False]


@pytest.mark.slow
def test_dense_generated_worlds_hold_both_answers_and_agree():
    # 200 random covers on the generator's 50 x 40 box: the first draw of seed 5 is passable, the
    # second walls the goal off.
    answers = [assert_agree(parse_world(d)).reachable
               for d in generate_worlds("random", 2, 5, checker=None, obstacles=200)]
    assert answers == [True, False]


@pytest.mark.slow
@pytest.mark.parametrize("kind,seed,params", GENERATED + [("random", 21, {"obstacles": 150}),
                                                          ("cluttered", 22, {"obstacles": 150})],
                         ids=lambda v: str(v) if not isinstance(v, dict) else "")
def test_more_generated_worlds_agree_with_the_search(kind, seed, params):
    for d in generate_worlds(kind, 4, seed + 1000, checker=None, **params):
        assert_agree(parse_world(d))


def _random_dense_world(seed: int):
    rng = np.random.default_rng(seed)
    obstacles = []
    while len(obstacles) < 26:
        c = rng.uniform((2.0, 0.0), (18.0, 12.0))
        a = rng.uniform(0.6, 2.4)
        b = a * rng.uniform(0.25, 1.0)
        o = ellipse(*c, a, b, rng.uniform(0, math.pi))
        # keep start and goal free
        e = Ellipses.from_arrays([c], [[a, b]], [o["ellipse"]["angle"]])
        from bench.geometry import signed_distance
        if signed_distance(np.array([[1.0, 6.0], [19.0, 6.0]]), e).min() > 0.7:
            obstacles.append(o)
    return parse_world(doc(obstacles))


def test_random_dense_worlds_agree_with_the_search():
    answers = [assert_agree(_random_dense_world(seed)).reachable for seed in range(12)]
    assert True in answers and False in answers


# ---------------------------------------------------------------------------------------
# adversarial contacts: a hair apart and a hair over, at the world's scale

def _wall_with_a_contact(gap: float):
    """A wall across the box: a pair of facing ellipses in the middle (their contact ``gap`` wide)
    and two long ellipses from each of them well into the top and bottom walls."""
    pair = facing_pair(gap, normal=math.pi / 2)  # one above the other, strip horizontal
    (lo, hi) = pair
    lo_c, hi_c = lo["ellipse"]["center"], hi["ellipse"]["center"]
    return parse_world(doc(pair + [ellipse(lo_c[0], lo_c[1] - 3.0, 0.8, 4.0),
                                   ellipse(hi_c[0], hi_c[1] + 3.0, 0.8, 4.0)]))


@pytest.mark.parametrize("rel", [1e-6, -1e-6, 1e-9, -1e-9])
def test_two_covers_a_hair_apart_or_over(rel):
    world = _wall_with_a_contact(rel * SCALE)
    proof = assert_agree(world)
    assert proof.reachable == (rel > 0)
    # The first round's 16-gons cannot see a contact that fine: the proof refined it.
    assert proof.rounds >= 1


@pytest.mark.parametrize("rel", [1e-6, -1e-6])
def test_a_chain_of_covers_touching_the_bounds(rel):
    # Overlapping circles from the top wall down, the lowest a hair off the bottom wall (rel > 0)
    # or a hair into it (rel < 0).
    r = 1.0
    g = rel * SCALE
    ys = np.arange(12.5, r + g - 1e-12, -1.4 * r)
    ys = np.append(ys, r + g)
    # (rotated a little, so that no polygon vertex sits where the lowest circle meets the wall)
    world = parse_world(doc([ellipse(10.0, y, r, r, 0.1) for y in ys]))
    proof = assert_agree(world)
    assert proof.reachable == (rel > 0) and proof.rounds >= 1


def _ring(centre, radius, count, r, skip_gap: float | None = None):
    """``count`` overlapping circles of radius ``r`` on a ring; with ``skip_gap`` the last one is
    pushed outward along its radius until it stands that far from the first (a slit)."""
    cx, cy = centre
    angles = 2 * np.pi * np.arange(count) / count
    out = [ellipse(cx + radius * math.cos(t), cy + radius * math.sin(t), r, r) for t in angles[:-1]]
    t = angles[-1]
    if skip_gap is None:
        out.append(ellipse(cx + radius * math.cos(t), cy + radius * math.sin(t), r, r))
        return out
    # Place the last circle on the ray at angle t so that its distance to circle 0 is skip_gap.
    p0 = np.array([cx + radius, cy])
    u = np.array([math.cos(t), math.sin(t)])
    # |c + s u - p0| = 2 r + skip_gap, for s > 0
    d = np.array([cx, cy]) - p0
    want = 2 * r + skip_gap
    bq = 2 * d @ u
    cq = d @ d - want * want
    s = (-bq + math.sqrt(bq * bq - 4 * cq)) / 2
    c = np.array([cx, cy]) + s * u
    out.append(ellipse(c[0], c[1], r, r))
    return out


@pytest.mark.parametrize("where", ["start", "goal"])
@pytest.mark.parametrize("slit", [None, 1e-6])
def test_start_or_goal_in_a_pocket(where, slit):
    centre = (4.0, 6.0) if where == "start" else (16.0, 6.0)
    obstacles = _ring(centre, 3.0, 12, 0.9, None if slit is None else slit * SCALE)
    start = centre if where == "start" else (1.0, 6.0)
    goal = centre if where == "goal" else (19.0, 6.0)
    if where == "start":
        start = (centre[0] - 0.2, centre[1])
        goal = (19.0, 6.0)
    else:
        start = (1.0, 6.0)
        goal = (centre[0] + 0.2, centre[1])
    world = parse_world(doc(obstacles, start=start, goal=goal))
    proof = assert_agree(world)
    assert proof.reachable == (slit is not None)


def test_a_goal_disk_that_reaches_out_of_its_pocket_is_reachable():
    # The goal point is walled in, but its disk crosses the thin wall into the start's side.
    wall = [ellipse(15.0, y, 0.2, 0.2) for y in np.arange(-0.1, 12.2, 0.3)]
    world = parse_world(doc(wall, goal=(15.5, 6.0), goal_radius=1.0))
    assert assert_agree(world).reachable is True
    sealed = parse_world(doc(wall, goal=(16.5, 6.0), goal_radius=1.0))
    assert assert_agree(sealed).reachable is False


@pytest.mark.parametrize("factor", [1e-3, 1e4])
def test_the_answer_does_not_depend_on_the_world_scale(factor):
    for rel in (1e-6, -1e-6):
        d = _wall_with_a_contact(rel * SCALE).to_dict()
        d["bounds"] = [v * factor for v in d["bounds"]]
        d["start"] = [v * factor for v in d["start"][:2]]
        d["goal"] = [v * factor for v in d["goal"]]
        d["goal_radius"] *= factor
        for o in d["obstacles"]:
            o["ellipse"]["center"] = [v * factor for v in o["ellipse"]["center"]]
            o["ellipse"]["semi_axes"] = [v * factor for v in o["ellipse"]["semi_axes"]]
        assert freespace.reachable(parse_world(d)) is (rel > 0)


def test_a_contact_below_float_resolution_is_undecided_not_guessed():
    # With two rounds the bracket cannot resolve a 1e-9 gap: the verdict says so, and the
    # generator's checker then asks the optimal planner.
    world = _wall_with_a_contact(1e-9 * SCALE)
    proof = freespace.prove(world, max_rounds=2)
    assert proof.reachable is None and proof.by == "undecided"
    assert freespace.prove(world).reachable is True


def test_only_unreachable_stops_after_the_inscribed_polygons():
    world = _wall_with_a_contact(1e-3 * SCALE)
    assert freespace.prove(world, only_unreachable=True).reachable is None
    assert freespace.prove(world).reachable is True


def test_the_generator_checker_answers_with_the_proof():
    check = reachability_checker()
    assert check(load_world(WORLDS / "classic" / "enclosed_goal.json"))[0] == "no_solution"
    assert check(_wall_with_a_contact(1e-6 * SCALE))[0] == "success"


def _pruning_world():
    """Start (1, 6), goal (17, 6) with goal_radius 1, and six clusters, each listed with whether
    it can cut the start off the goal (the answer is: reachable)."""
    # A tree of overlapping covers (no wall, no cycle) across the goal disk: contractible.
    chain = [ellipse(16.0 + 0.9 * k, 6.8, 0.6, 0.3, 0.2 * k) for k in range(4)]
    # A cover a hair (1e-7 of the scale) from the start, its box just short of it.
    near_start = facing_pair(1e-7 * SCALE, a=(0.01, 0.01, 0.0), b=(1.0, 0.5, 0.3), centre=(1.0, 6.0),
                             normal=0.0)[1:]
    # A closed ring (a cycle: a pocket) and a cover on the bottom wall, both far from start and goal.
    ring = _ring((8.0, 3.0), 1.5, 8, 0.7)
    wall = [ellipse(12.0, 0.2, 0.5, 0.5)]
    # A barrier from the bottom wall to the top one, beyond the goal: opposite walls, kept.
    barrier = [ellipse(19.7, y, 0.35, 0.35) for y in np.arange(-0.2, 12.3, 0.5)]
    # A ring whose box meets the goal disk's (the disk outside the ring itself): kept.
    pocket = _ring((14.6, 3.6), 1.2, 8, 0.5)
    groups = [(chain, False), (near_start, False), (ring, False), (wall, False), (barrier, True),
              (pocket, True)]
    world = parse_world(doc([o for g, _ in groups for o in g], goal=(17.0, 6.0), goal_radius=1.0))
    kept = [k for g, k in groups for _ in g]
    return world, kept


def test_clusters_that_cannot_separate_are_dropped_and_the_answer_holds():
    world, kept = _pruning_world()
    inner = freespace._polygons(world, [np.linspace(0, 2 * np.pi, 16, endpoint=False)] * len(world.covers),
                                np.ones(len(world.covers)), False)
    disk = freespace._disk(world.goal, world.goal_radius, 64, True)
    box = shapely.box(*world.bounds)
    assert freespace._separating(box, inner, shapely.Point(world.start[:2]), disk).tolist() == kept
    # The covers' boxes alone already drop the far clusters (not the tree across the goal disk,
    # whose box meets it, nor the cover near the start, whose box overlaps none of the others'),
    # before any polygon is built.
    near = freespace._near_covers(world, False, world.bounds, world.start[:2], disk.bounds)
    boxes_far = [False] * 4 + [True] + [True] * 8 + [True] * 1
    assert [i not in set(near.tolist()) for i in range(len(kept))] == boxes_far + [False] * (len(kept) - 14)
    assert assert_agree(world).reachable is True


def test_a_far_ring_is_dropped_but_the_same_ring_around_the_goal_is_not():
    # The same closed ring, once far from start and goal (reachable), once around the goal.
    far = parse_world(doc(_ring((8.0, 6.0), 2.0, 10, 0.8)))
    around = parse_world(doc(_ring((16.0, 6.0), 2.0, 10, 0.8), goal=(16.0, 6.0)))
    assert assert_agree(far).reachable is True
    assert assert_agree(around).reachable is False
    for world in (far, around):
        assert freespace.prove(world, only_unreachable=True).reachable is (None if world is far else False)


def test_a_cluster_on_two_opposite_walls_is_kept_even_far_away():
    # A barrier from wall to wall between start and goal, its box far from both: it is what
    # separates them.
    barrier = [ellipse(10.0, y, 0.6, 0.6) for y in np.arange(-0.3, 12.4, 0.8)]
    world = parse_world(doc(barrier))
    proof = assert_agree(world)
    assert (proof.reachable, proof.by) == (False, "inscribed")


def test_a_corner_cluster_that_walls_the_goal_in_is_kept():
    # An arc of covers from the right wall to the bottom wall around the goal in the corner: two
    # adjacent walls, but its box holds the goal disk, so it is kept and proves the goal sealed.
    arc = [ellipse(20.0 - 4.0 * math.cos(t), 4.0 * math.sin(t), 0.6, 0.6)
           for t in np.linspace(-0.2, math.pi / 2 + 0.2, 14)]
    world = parse_world(doc(arc, goal=(19.0, 1.0)))
    assert assert_agree(world).reachable is False


def test_sparse_worlds_build_polygons_for_few_covers(monkeypatch):
    # A strip of 1,000 random covers at the suite's medium density: reachable, and nearly every
    # cluster is far from start and goal and on at most two adjacent walls.
    world = parse_world(generate_worlds("random", 1, 3, checker=None, obstacles=1000, size=(2000.0, 40.0))[0])
    built = []
    real = freespace._polygons

    def counting(world, anomalies, shrink, outside, subset=None):
        polys = real(world, anomalies, shrink, outside, subset)
        built.append(len(polys))
        return polys

    monkeypatch.setattr(freespace, "_polygons", counting)
    proof = freespace.prove(world, only_unreachable=True)
    assert (proof.reachable, proof.by) == (None, "not separated")
    assert sum(built) < 0.05 * len(world.covers), built


# ---------------------------------------------------------------------------------------
# the deadline

def test_a_deadline_already_past_answers_undecided_before_any_polygon(monkeypatch):
    world = load_world(WORLDS / "classic" / "enclosed_goal.json")
    assert freespace.prove(world).reachable is False  # what the proof says with time

    def no_polygons(*args, **kwargs):
        raise AssertionError("a polygon was built after the deadline")

    monkeypatch.setattr(freespace, "_polygons", no_polygons)
    monkeypatch.setattr(freespace, "_near_covers", no_polygons)
    for only in (False, True):
        proof = freespace.prove(world, only_unreachable=only, deadline=time.perf_counter() - 1.0)
        assert (proof.reachable, proof.by, proof.rounds) == (None, "deadline", 0)
        assert "stopped at the deadline" in proof.message and "undecided" in proof.message


def test_a_generous_deadline_gives_the_same_proof():
    for world in (load_world(WORLDS / "classic" / "enclosed_goal.json"), _wall_with_a_contact(1e-6 * SCALE),
                  _wall_with_a_contact(-1e-6 * SCALE)):
        for only in (False, True):
            assert freespace.prove(world, only_unreachable=only,
                                   deadline=time.perf_counter() + 3600.0) == freespace.prove(world, only_unreachable=only)


class _Clock:
    """A fake ``time.perf_counter`` that advances one second per call."""

    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        self.t += 1.0
        return self.t


def _stages(monkeypatch, world, **kwargs) -> list[str]:
    """The stages at which a whole proof of ``world`` checks its deadline, in order."""
    stages = []
    real = freespace._check

    def recording(deadline, stage):
        stages.append(stage)
        real(deadline, stage)

    monkeypatch.setattr(freespace, "_check", recording)
    freespace.prove(world, deadline=math.inf, **kwargs)
    monkeypatch.setattr(freespace, "_check", real)
    return stages


def test_the_deadline_is_checked_inside_the_union_and_the_cluster_queries(monkeypatch):
    # Batches of one or two polygons, so that the union and the queries are loops of GEOS calls;
    # a clock that passes the deadline after k checks stops the proof at check k + 1, wherever
    # that is.
    monkeypatch.setattr(freespace, "UNION_BATCH", 2)
    monkeypatch.setattr(freespace, "UNION_FAN_IN", 2)
    monkeypatch.setattr(freespace, "QUERY_BATCH", 1)
    world = load_world(WORLDS / "classic" / "enclosed_goal.json")
    assert freespace.prove(world) == freespace.prove(world, deadline=math.inf)  # batches change nothing
    assert freespace.prove(world).reachable is False
    clock = _Clock()
    monkeypatch.setattr(freespace.time, "perf_counter", clock)
    stages = _stages(monkeypatch, world)
    assert stages.count("the covers' clusters") > 2 and stages.count("the union of the covers") > 2
    for k, stage in enumerate(stages):
        clock.t = 0.0
        proof = freespace.prove(world, deadline=k + 0.5)
        assert (proof.reachable, proof.by) == (None, "deadline")
        assert f"({stage})" in proof.message
        assert clock.t == k + 1  # stopped at the first check past the deadline, no later


def test_the_deadline_stops_the_refinement_in_a_later_round(monkeypatch):
    world = _wall_with_a_contact(1e-9 * SCALE)
    full = freespace.prove(world)
    assert full.reachable is True and full.rounds >= 2
    clock = _Clock()
    monkeypatch.setattr(freespace.time, "perf_counter", clock)
    stages = _stages(monkeypatch, world)
    assert "refining the contacts" in stages
    second = stages.index("between rounds", 1)  # where round 1 starts
    clock.t = 0.0
    proof = freespace.prove(world, deadline=second + 1.5)  # past at round 1's second check
    assert (proof.reachable, proof.by, proof.rounds) == (None, "deadline", 1)
    assert f"({stages[second + 1]})" in proof.message


def test_a_geos_failure_is_undecided_not_a_crash(monkeypatch):
    def fail(*args, **kwargs):
        raise shapely.errors.GEOSException("TopologyException: side location conflict")

    monkeypatch.setattr(shapely, "union_all", fail)
    proof = freespace.prove(load_world(WORLDS / "classic" / "enclosed_goal.json"))
    assert proof.reachable is None and "side location conflict" in proof.message


def test_the_proof_answers_for_the_optimal_planners_own_clearance():
    """bench cannot import a planner, so the proof's default tolerance is its own constant:
    it must be the optimal planner's default clearance_tol, or the two answer different questions."""
    from bench.freespace import CONTACT_RTOL
    from planners.optimal import OptimalPlanner

    assert CONTACT_RTOL == OptimalPlanner.defaults["clearance_tol"]
