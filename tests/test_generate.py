"""Tests for bench/generate.py: determinism, validity, and what each kind of world is for."""

from __future__ import annotations

import hashlib
import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bench import geometry
from bench.generate import (
    CLEARANCE_RADII,
    KINDS,
    STANDARD_SUITE,
    GenerationError,
    generate_world,
    generate_worlds,
    make_standard_suite,
    optimal_checker,
    write_worlds,
)
from bench.world import load_world, parse_world, world_files

ROOT = Path(__file__).resolve().parent.parent
SUITE = ROOT / "worlds" / "suites" / "standard"

HAS_POTENTIAL_FIELD = importlib.util.find_spec("planners.potential_field") is not None


@pytest.fixture(scope="module")
def optimal():
    return optimal_checker(budget=10.0)


def _optimal_length(world) -> tuple[str, float | None]:
    from bench.metrics import plan_once

    m = plan_once(world, "optimal", budget=10.0)
    return m["status"], m["path_length"]


# ---------------------------------------------------------------------------------------
# determinism

_SCRIPT = """
import sys
from bench.generate import STANDARD_SUITE, generate_worlds, write_worlds
for kind, level, seed, params in STANDARD_SUITE:
    if level == "medium":
        write_worlds(generate_worlds(kind, 2, seed, **params), sys.argv[1] + "/" + kind)
"""


def _tree_digest(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*.json"))}


def test_same_seed_gives_byte_identical_files_in_two_processes(tmp_path):
    # Every kind at its medium level, reachability checked, in two fresh interpreters.
    for name in ("a", "b"):
        subprocess.run([sys.executable, "-c", _SCRIPT, str(tmp_path / name)], check=True, cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    a, b = _tree_digest(tmp_path / "a"), _tree_digest(tmp_path / "b")
    assert len(a) == 2 * len(KINDS)
    assert a == b


def test_committed_suite_regenerates_byte_for_byte(tmp_path, optimal):
    # The committed files are the golden output: numpy's PCG64 streams and the rounding must
    # reproduce them (here for three folders). wall/hard holds sealed worlds: regenerating it
    # with the optimal planner as checker also proves each label is what the optimum finds.
    labelled = 0
    for kind, level, seed, params in STANDARD_SUITE:
        if (kind, level) not in {("random", "medium"), ("wall", "hard"), ("corridor", "hard")}:
            continue
        docs = generate_worlds(kind, 10, seed, checker=optimal, **params)
        written = write_worlds(docs, tmp_path / kind / level)
        for p in written:
            assert p.read_bytes() == (SUITE / kind / level / p.name).read_bytes(), p.name
        labelled += sum(d.get("expected") == "no_solution" for d in docs)
    assert labelled >= 1


def test_whole_suite_regenerates_byte_for_byte_with_the_reachability_proof(tmp_path):
    # The committed suite was checked by the optimal planner, attempt by attempt: the proof of
    # bench.freespace (the default checker) must accept and reject the very same attempts.
    make_standard_suite(tmp_path)
    committed = sorted(p.relative_to(SUITE) for p in SUITE.rglob("*.json"))
    assert len(committed) == 180
    for rel in committed:
        assert (tmp_path / rel).read_bytes() == (SUITE / rel).read_bytes(), rel


def test_dense_random_worlds_are_rejected_in_milliseconds_with_a_clear_reason():
    # 400 random covers on the default 50 x 40 box wall the goal off in every draw: the generator
    # says so after its attempts instead of running the optimal planner for seconds on each.
    seen = []
    with pytest.raises(GenerationError, match="no acceptable world .* in 3 attempts"):
        generate_world("random", 1, 0, max_attempts=3, on_reject=seen.append, obstacles=400)
    assert len(seen) == 3
    assert all("goal unreachable (the free space separates start and goal" in why for why in seen)


def test_a_cover_far_from_start_and_goal_is_accepted_without_the_exact_distance(monkeypatch):
    # The generator's per-draw clearance test: a body whose bounding circle (larger semi-axis +
    # safety) is farther than the clearance from every point needs no exact distance.
    from bench import generate

    def exact(*args, **kwargs):
        raise AssertionError("the exact distance was computed")

    far = (10.0, 0.0, 2.0, 1.0, 0.3)  # circle of radius 2.5 about (10, 0): 7.5 from the origin
    monkeypatch.setattr(generate.geometry, "signed_distance", exact)
    assert generate._clearance_ok([far], [(0.0, 0.0), (0.0, 1.0)], 0.5, 7.0)
    with pytest.raises(AssertionError, match="exact distance"):  # within its circle: exact test
        generate._clearance_ok([far], [(0.0, 0.0)], 0.5, 7.6)


def test_the_clearance_shortcut_agrees_with_the_exact_distance():
    # Bodies whose circle bound is just above, at, or below the clearance, and whose exact distance
    # straddles it: the verdict (hence every seed's later draws) is the exact test's.
    from bench import generate

    rng = np.random.default_rng(4)
    cases = 0
    for _ in range(400):
        a = rng.uniform(0.5, 2.5)
        body = (float(rng.uniform(-6, 6)), float(rng.uniform(-6, 6)), a, a * rng.uniform(0.2, 1.0),
                float(rng.uniform(0, math.pi)))
        pts = [(0.0, 0.0)]
        exact = float(geometry.signed_distance(np.array(pts), generate._covers([body], 0.5)).min())
        circle = math.hypot(body[0], body[1]) - (a + 0.5)
        for clearance in (exact, exact - 1e-12, exact + 1e-12, circle, circle + 1e-12, circle - 1e-12,
                          rng.uniform(circle, exact) if circle < exact else exact):
            if clearance < 0:
                continue
            cases += 1
            assert generate._clearance_ok([body], pts, 0.5, clearance) == (exact >= clearance)
    assert cases > 1000


def test_checker_names():
    g = generate_world("corridor", 3, 0, checker="optimal-planner", width=1.5)
    assert g.verdict == "success" and g.doc == generate_world("corridor", 3, 0, width=1.5).doc
    with pytest.raises(GenerationError, match="unknown checker 'bogus'"):
        generate_world("corridor", 3, 0, checker="bogus")


def test_different_seeds_and_indices_differ():
    a = generate_worlds("random", 2, 1, checker=None, obstacles=5)
    b = generate_worlds("random", 2, 2, checker=None, obstacles=5)
    assert a[0]["obstacles"] != a[1]["obstacles"]
    assert a[0]["obstacles"] != b[0]["obstacles"]
    assert a[0]["name"] != b[0]["name"]


# ---------------------------------------------------------------------------------------
# validity of the committed suite

def _suite_files() -> list[Path]:
    return world_files([SUITE])


def test_suite_layout_is_every_kind_at_three_levels_of_ten():
    for kind in KINDS:
        for level in ("easy", "medium", "hard"):
            assert len(list((SUITE / kind / level).glob("*.json"))) == 10, (kind, level)
    assert len(_suite_files()) == 180


def test_suite_passes_bench_worlds_validate():
    r = subprocess.run([sys.executable, "-m", "bench", "worlds", "validate", str(SUITE)], cwd=ROOT,
                       capture_output=True, text=True, timeout=120, check=False)
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("ok  ") == 180
    assert "warning" not in r.stderr


def test_suite_start_and_goal_are_free_and_clear():
    for f in _suite_files():
        w = load_world(f)
        pts = np.array([w.start[:2], w.goal])
        assert geometry.in_bounds(pts, w.bounds, tol=0.0).all(), f
        d, _ = geometry.nearest_cover_distance(pts, w.covers)
        assert d.min() >= CLEARANCE_RADII * w.robot_radius - 1e-9, (f, d)
        # The description records the generator, kind, parameters and seed.
        assert "bench.generate/1" in w.description and "seed=" in w.description, f
        assert f"kind={f.parent.parent.name}" in w.description, f


# ---------------------------------------------------------------------------------------
# generation logic

def test_unreachable_worlds_are_regenerated_with_the_next_attempt():
    calls = []

    def blocked_first_time(world):
        calls.append(world.name)
        return ("no_solution", "stand-in: blocked") if len(calls) == 1 else ("success", "")

    g = generate_world("random", 4, 0, checker=blocked_first_time, obstacles=8)
    assert g.attempts == 2 and g.verdict == "success"
    assert "attempt=1" in g.doc["description"]
    assert len(g.rejected) == 1 and "unreachable" in g.rejected[0]
    first = generate_world("random", 4, 0, checker=None, obstacles=8)
    assert first.doc["obstacles"] != g.doc["obstacles"]


def test_sealed_wall_is_labelled_and_must_be_unsolvable(optimal):
    g = generate_world("wall", 9, 0, checker=optimal, walls=2, closed=1.0)
    assert g.doc["expected"] == "no_solution" and g.verdict == "no_solution"
    with pytest.raises(GenerationError, match="sealed wall was passed"):
        generate_world("wall", 9, 0, checker=lambda w: ("success", "stand-in"), walls=2, closed=1.0)


def test_undecided_reachability_is_an_error_not_a_label():
    with pytest.raises(GenerationError, match="could not decide"):
        generate_world("maze", 1, 0, checker=lambda w: ("timeout", "stand-in"), walls=2)


@pytest.mark.parametrize("kind, params, match", [
    ("spiral", {}, "unknown world kind"),
    ("random", {"width": 2.0}, "unknown parameter 'width'"),
    ("corridor", {"width": 0.0}, "width: expected a positive"),
    ("random", {"obstacles": 2.5}, "obstacles: expected a whole number"),
    ("maze", {"walls": 0}, "walls: expected a whole number >= 1"),
    ("wall", {"closed": 1.5}, "closed: expected a probability"),
    ("trap", {"size": (5, 40)}, "size: expected W and H of at least"),
    ("trap", {"traps": 40}, "do not fit"),
])
def test_bad_parameters_fail_clearly(kind, params, match):
    with pytest.raises(GenerationError, match=match):
        generate_world(kind, 1, 0, checker=None, **params)


def test_cli_generate_writes_files_and_rejects_bad_options(tmp_path):
    out = tmp_path / "w"
    r = subprocess.run([sys.executable, "-m", "bench", "worlds", "generate", "corridor", "--count", "2",
                        "--seed", "3", "--width", "1.5", "-o", str(out)], cwd=ROOT,
                       capture_output=True, text=True, timeout=60, check=False)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.glob("*.json")) == ["corridor_s3_000.json", "corridor_s3_001.json"]
    assert "optimal: success" in r.stdout
    r = subprocess.run([sys.executable, "-m", "bench", "worlds", "generate", "random", "--width", "2",
                        "-o", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=60, check=False)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == ["bench: worlds generate: --width does not apply to kind 'random'"]


# ---------------------------------------------------------------------------------------
# what each kind is for

def test_random_and_cluttered_have_the_requested_obstacles_and_clutter_overlaps_more():
    def overlap_fraction(doc) -> float:
        w = parse_world(doc)
        phi = np.linspace(0, 2 * np.pi, 400, endpoint=False)
        pts = geometry.boundary_point(w.covers, phi[:, None])  # (400, n, 2)
        n = len(w.covers)
        touching = 0
        for j in range(n):
            ins = geometry.inside(pts[:, j], w.covers, tol=0.0)
            ins[:, j] = False
            touching += bool(ins.any())
        return touching / n

    rnd = generate_worlds("random", 4, 5, checker=None, obstacles=25)
    clu = generate_worlds("cluttered", 4, 5, checker=None, obstacles=25)
    assert all(len(d["obstacles"]) == 25 for d in rnd + clu)
    f_rnd = np.mean([overlap_fraction(d) for d in rnd])
    f_clu = np.mean([overlap_fraction(d) for d in clu])
    assert f_clu > 0.6
    assert f_clu > f_rnd + 0.2


@pytest.mark.skipif(not HAS_POTENTIAL_FIELD, reason="planners/potential_field.py is not written yet")
def test_traps_trap_the_potential_field_planner():
    from bench.metrics import plan_once

    trapped = 0
    docs = generate_worlds("trap", 3, 21, checker=None, shape="U") + \
        generate_worlds("trap", 3, 22, checker=None, shape="V")
    for doc in docs:
        w = parse_world(doc)
        m = plan_once(w, "potential_field", budget=10.0)
        trapped += m["status"] == "local_minimum"
        # Control: the same start and goal without the trap is an easy success, so it is the
        # trap that stops the field, not the setting.
        free = parse_world({**doc, "obstacles": []})
        assert plan_once(free, "potential_field", budget=10.0)["status"] == "success"
    assert trapped >= 5, f"only {trapped} of {len(docs)} trap worlds trapped the potential field"
    # And the committed easy level (one trap, nothing else).
    suite = [load_world(f) for f in sorted((SUITE / "trap" / "easy").glob("*.json"))]
    trapped = sum(plan_once(w, "potential_field", budget=10.0)["status"] == "local_minimum" for w in suite)
    assert trapped >= 8, f"only {trapped} of {len(suite)} trap/easy worlds trapped the potential field"


def _narrowest_gap(covers: geometry.Ellipses) -> float:
    """The smallest distance between two covers that do not overlap, from 20,000 boundary
    samples per cover and the exact point-to-ellipse distance."""
    phi = np.linspace(0, 2 * np.pi, 20_000, endpoint=False)
    best = math.inf
    for i in range(len(covers)):
        pts = geometry.boundary_point(covers.take(i), phi[:, None])[:, 0]
        d = geometry.signed_distance(pts, covers)
        d[:, i] = np.inf
        for j in range(len(covers)):
            if j != i and d[:, j].min() > 1e-9:
                best = min(best, float(d[:, j].min()))
    return best


def _bottleneck_connected(world, clearance: float, h: float = 0.1) -> bool:
    """Whether start and goal are joined by grid cells (spacing h) with at least ``clearance``."""
    from scipy import ndimage

    x0, y0, x1, y1 = world.bounds
    xs, ys = np.arange(x0, x1 + h / 2, h), np.arange(y0, y1 + h / 2, h)
    X, Y = np.meshgrid(xs, ys)
    d, _ = geometry.nearest_cover_distance(np.stack([X.ravel(), Y.ravel()], axis=1), world.covers)
    labels, _ = ndimage.label((d >= clearance).reshape(X.shape))

    def cell(p):
        return labels[round((p[1] - y0) / h), round((p[0] - x0) / h)]

    return cell(world.start) != 0 and cell(world.start) == cell(world.goal)


@pytest.mark.parametrize("width", [3.0, 1.2])
def test_corridor_narrowest_free_width_is_what_was_asked(width):
    for doc in generate_worlds("corridor", 1, 31, checker=None, width=width):
        w = parse_world(doc)
        free = width * 2 * w.robot_radius
        assert _narrowest_gap(w.covers) == pytest.approx(free, abs=1e-3)
        # And the corridor is the only way through: a clearance a little above half its
        # width disconnects start and goal, a little below it does not.
        assert _bottleneck_connected(w, free / 2 - 0.15)
        assert not _bottleneck_connected(w, free / 2 + 0.15)


def test_walls_block_the_straight_line_and_lengthen_the_optimal_path():
    for doc in generate_worlds("wall", 4, 41, checker=None, walls=1):
        w = parse_world(doc)
        seg = np.array([w.start[:2]]), np.array([w.goal])
        assert geometry.segment_entry(*seg, w.covers).any(), doc["name"]
        status, length = _optimal_length(w)
        assert status == "success"
        assert length > w.straight_distance - w.goal_radius + 0.1


def test_maze_shortest_path_winds():
    ratios = []
    for doc in generate_worlds("maze", 3, 61, checker=None, walls=3):
        w = parse_world(doc)
        status, length = _optimal_length(w)
        assert status == "success"
        ratios.append(length / w.straight_distance)
    assert min(ratios) > 1.3, ratios


def test_standard_experiment_runs_every_builtin_planner_untuned_on_the_whole_suite():
    from bench.experiment import load_experiment
    from bench.registry import BUILTIN

    exp = load_experiment(ROOT / "experiments" / "standard.toml")
    assert sorted(Path(w).resolve() for w in exp.worlds) == sorted(p.resolve() for p in _suite_files())
    assert sorted(p.name for p in exp.planners) == sorted(BUILTIN)
    assert all(not p.params for p in exp.planners)  # documented defaults only, never per-suite tuning


def test_an_undecided_proof_falls_back_on_the_optimal_planner(monkeypatch):
    from bench import freespace
    from bench.generate import reachability_checker

    calls = []

    def undecided(world, *args, **kwargs):
        calls.append(world.name)
        return freespace.Proof(None, "undecided", 12, 0, "stand-in: a contact too close to call")

    monkeypatch.setattr(freespace, "prove", undecided)
    check = reachability_checker(budget=10.0)
    enclosed = load_world(ROOT / "worlds" / "classic" / "enclosed_goal.json")
    status, message = check(enclosed)
    # The planner's own verdict (its search, or its own proof, which the stand-in also leaves open).
    assert calls and status == "no_solution" and "not reachable" in message
    status, _ = check(load_world(ROOT / "worlds" / "model4.json"))
    assert status == "success"
