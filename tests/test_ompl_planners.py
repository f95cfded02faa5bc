"""Tests for planners/ompl_planners.py and planners/_ompl_worker.py: OMPL through navbench."""

from __future__ import annotations

import gc
import math
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from bench import geometry, metrics
from bench.geometry import Ellipses
from bench.planner import ParamError
from bench.registry import Registry, UnknownPlanner
from bench.world import load_world
from planners import _ompl_worker as worker
from planners import ompl_planners

ROOT = Path(__file__).resolve().parents[1]
CLASSIC = ROOT / "worlds" / "classic"
SHORT = 0.3  # seconds: enough for a first path on the classic worlds
ITERATIONS = 300  # an iteration limit reached well within SHORT: a bit-identical run


@pytest.fixture(scope="module")
def registry() -> Registry:
    return Registry(entry_points=False)


def world(name: str):
    return load_world(CLASSIC / f"{name}.json")


def assert_valid_path(w, result, *, solved: bool) -> np.ndarray:
    path = np.asarray(result.path, dtype=float)
    assert path.ndim == 2 and path.shape[1] in (2, 3)
    assert path[0, 0] == w.start[0] and path[0, 1] == w.start[1], "the path starts exactly at the start"
    assert geometry.first_collision(path, w.covers, tol=metrics.COLLISION_TOL) is None
    assert geometry.polyline_in_bounds(path, w.bounds, tol=metrics.COLLISION_TOL)
    status, message = metrics.judge(w, result)
    if solved:
        assert result.status == "success" and status == "success", (result.status, message)
        assert math.dist(path[-1, :2], w.goal) <= w.goal_radius + 1e-9
    return path


# --------------------------------------------------------------------------- exact cover checks

ellipse = st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(0.05, 4), st.floats(0.05, 4),
                    st.floats(-math.pi, math.pi))
point = st.tuples(st.floats(-10, 10), st.floats(-10, 10))


def _unit_radius2(p0, p1, e) -> float:
    """min |u|^2 over the segment in the ellipse's unit-circle frame: how close a call it is."""
    cx, cy, a, b, ang = e
    c, s = math.cos(ang), math.sin(ang)

    def unit(p):
        dx, dy = p[0] - cx, p[1] - cy
        return np.array([(dx * c + dy * s) / a, (-dx * s + dy * c) / b])

    u0, u1 = unit(p0), unit(p1)
    d = u1 - u0
    t = 0.0 if d @ d == 0 else min(1.0, max(0.0, -(u0 @ d) / (d @ d)))
    q = u0 + t * d
    return float(q @ q)


@settings(max_examples=300, deadline=None)
@given(st.lists(ellipse, min_size=1, max_size=4), point, point)
def test_segment_test_agrees_with_bench_geometry(covers, p0, p1):
    assume(all(abs(_unit_radius2(p0, p1, e) - 1.0) > 1e-9 for e in covers))  # not a tangency
    checker = worker.CoverChecker(covers, (-100, -100, 100, 100))
    ells = Ellipses.from_arrays([e[:2] for e in covers], [e[2:4] for e in covers], [e[4] for e in covers])
    expected_free = bool(np.isnan(geometry.segment_entry(np.array([p0]), np.array([p1]), ells, tol=0.0)).all())
    assert checker.segment_free(*p0, *p1) == expected_free
    assert checker.polyline_free(np.array([p0, p1])) == expected_free
    assert checker.point_free(*p0) == (not geometry.any_inside(np.array([p0]), ells, tol=0.0)[0])


def test_a_thin_cover_between_two_states_is_not_missed():
    # A 1e-3-thick sliver across the segment: any resolution-based check coarser than that misses it.
    checker = worker.CoverChecker([(5.0, 0.0, 5e-4, 3.0, 0.0)], (-10, -10, 10, 10))
    assert checker.point_free(0.0, 0.0) and checker.point_free(10.0, 0.0)
    assert not checker.segment_free(0.0, 0.0, 10.0, 0.0)
    assert checker.segment_free(0.0, 3.5, 10.0, 3.5)
    # Touching the boundary is not entering.
    assert checker.segment_free(0.0, 3.0, 10.0, 3.0)


@settings(max_examples=200, deadline=None)
@given(ellipse, st.floats(0.001, 0.5), st.floats(0, 2 * math.pi), st.floats(0.0, 0.999))
def test_an_inflated_cover_holds_every_point_within_the_margin(e, margin, phi, frac):
    """Chords of a Dubins curve are checked against covers grown by the arc's sagitta."""
    ells = Ellipses.from_arrays([e[:2]], [e[2:4]], [e[4]])
    q = geometry.boundary_point(ells, np.array([phi]))[0].reshape(-1)[:2]
    normal = q - np.array(e[:2])
    normal /= np.linalg.norm(normal)
    # A point less than `margin` away from the cover, outwards from a boundary point.
    p = q + frac * margin * normal
    if geometry.signed_distance(p[None, :], ells)[0, 0] < margin * (1 - 1e-9):
        grown = worker.CoverChecker([e], (-100, -100, 100, 100), inflate=margin)
        assert not grown.point_free(*p)


# --------------------------------------------------------------------------- the registry


def test_registered_names_resolve_to_stochastic_planners(registry):
    for name in ("ompl_rrtstar", "ompl_prm", "ompl_rrtstar_dubins", "ompl:RRTConnect", "ompl:BITstar"):
        cls = registry.get(name)
        assert cls.stochastic is True
        assert cls.name == name
        assert cls.description
    rows = dict(registry.describe())
    assert rows["ompl:<Planner>"].startswith("Any OMPL geometric planner by name")


def test_every_planner_the_bindings_expose_is_offered():
    names = ompl_planners.available_planners()
    assert {"RRTstar", "RRTConnect", "InformedRRTstar", "BITstar", "PRMstar", "FMT", "PRM"} <= set(names)


def test_an_unknown_ompl_planner_fails_with_the_list(registry):
    with pytest.raises(UnknownPlanner) as err:
        registry.get("ompl:RRTStarr")
    msg = str(err.value)
    assert "'RRTStarr'" in msg and "ompl:RRTConnect" in msg and "ompl:BITstar" in msg


def test_bad_parameters_are_rejected(registry):
    with pytest.raises(ParamError, match="unknown parameter 'range'"):
        registry.create("ompl_rrtstar", None, {"range": 3})
    with pytest.raises(ParamError, match="turning_radius"):
        registry.create("ompl_rrtstar_dubins", None, {"turning_radius": 0})
    with pytest.raises(ParamError, match="iterations"):
        registry.create("ompl:RRTConnect", None, {"iterations": -1})
    r = registry.create("ompl_rrtstar", None).plan(world("empty"), seed=1, budget=0.0)
    assert r.status == "error" and "budget" in r.message


# --------------------------------------------------------------------------- solving


@pytest.mark.parametrize("name", ["u_trap", "narrow_corridor"])
@pytest.mark.parametrize("planner", ["ompl_rrtstar", "ompl_prm"])
def test_traps_and_corridors_are_solved(registry, planner, name):
    w = world(name)
    r = registry.create(planner, w).plan(w, seed=4, budget=SHORT)
    assert_valid_path(w, r, solved=True)
    assert r.trace["exact"] is True and r.trace["ompl_planner"] in ("RRTstar", "PRM")


@pytest.mark.parametrize("planner", ["RRTConnect", "InformedRRTstar", "BITstar", "PRMstar", "FMT", "KPIECE1"])
def test_planners_work_by_name_with_default_settings(registry, planner):
    w = world("u_trap")
    r = registry.create(f"ompl:{planner}", w).plan(w, seed=2, budget=SHORT)
    assert_valid_path(w, r, solved=True)
    assert r.trace["ompl_planner"] == planner
    assert r.trace["settings"] == {"simplify": False, "iterations": 0}


def test_an_enclosed_goal_gives_an_approximate_path_and_no_solution(registry):
    w = world("enclosed_goal")
    r = registry.create("ompl_rrtstar", w).plan(w, seed=3, budget=SHORT)
    assert r.status == "no_solution"
    assert r.trace["exact"] is False and r.trace["approximate"] is True
    assert "approximate" in r.message
    path = assert_valid_path(w, r, solved=False)
    assert len(path) > 1, "the approximate path is returned"
    assert metrics.judge(w, r)[0] == "no_solution"
    p = registry.create("ompl_prm", w).plan(w, seed=3, budget=0.2)
    assert p.status == "no_solution" and metrics.judge(w, p)[0] == "no_solution"


def test_rrtstar_records_its_anytime_progress(registry):
    w = world("long_wall")
    r = registry.create("ompl:RRTstar", w).plan(w, seed=5, budget=0.4)
    assert r.status == "success"
    prog = np.array(r.trace["progress"])
    assert prog.ndim == 2 and len(prog) >= 2
    assert np.all(np.diff(prog[:, 0]) > 0) and prog[-1, 0] <= 0.4 + 0.05
    assert np.all(np.diff(prog[:, 1]) < 0), "the best cost only improves"
    # The last best cost is the returned path's length (the harness measures the same thing).
    assert prog[-1, 1] == pytest.approx(geometry.path_length(r.path), rel=1e-9)
    assert r.trace["stopped_by"] == "time" and r.trace["reproducible"] is False


def test_simplification_is_a_recorded_setting(registry):
    w = world("u_trap")
    plain = registry.create("ompl_rrtstar", w, {"iterations": ITERATIONS}).plan(w, seed=6, budget=SHORT)
    simple = registry.create("ompl_rrtstar", w, {"simplify": True, "iterations": ITERATIONS}).plan(
        w, seed=6, budget=SHORT)
    assert plain.trace["simplified"] is False and simple.trace["simplified"] is True
    assert simple.trace["settings"]["simplify"] is True
    assert_valid_path(w, simple, solved=True)
    # The same seed and iteration count give the same tree; simplifying only shortens its path.
    assert geometry.path_length(simple.path) <= geometry.path_length(plain.path) + 1e-9


# --------------------------------------------------------------------------- reproducibility


def test_the_same_seed_gives_the_same_path_also_after_other_solves(registry):
    w = world("u_trap")
    fixed = {"iterations": ITERATIONS}
    first = registry.create("ompl_rrtstar", w, fixed).plan(w, seed=11, budget=SHORT)
    assert first.trace["stopped_by"] == "iterations" and first.trace["reproducible"] is True
    # Other OMPL solves in this process in between: the seed still decides everything.
    registry.create("ompl:RRTConnect", w).plan(w, seed=99, budget=SHORT)
    registry.create("ompl_prm", w).plan(w, seed=98, budget=0.1)
    second = registry.create("ompl_rrtstar", w, fixed).plan(w, seed=11, budget=SHORT)
    np.testing.assert_array_equal(second.path, first.path)
    other = registry.create("ompl_rrtstar", w, fixed).plan(w, seed=12, budget=SHORT)
    assert not np.array_equal(other.path, first.path), "a different seed gives a different path"
    conn = [registry.create("ompl:RRTConnect", w).plan(w, seed=5, budget=SHORT) for _ in range(2)]
    np.testing.assert_array_equal(conn[0].path, conn[1].path)
    assert conn[0].trace["stopped_by"] == "planner" and conn[0].trace["reproducible"]
    prm = [registry.create("ompl_prm", w, {"iterations": 600}).plan(w, seed=5, budget=SHORT) for _ in range(2)]
    assert prm[0].trace["reproducible"] and prm[0].status == "success"
    np.testing.assert_array_equal(prm[0].path, prm[1].path)


def test_the_seed_holds_even_where_ompl_random_numbers_were_drawn_before(registry):
    """A process whose OMPL generator already started: the job moves to a fresh interpreter."""
    w = world("u_trap")
    # An iteration-terminated run: a time-terminated anytime planner's tree depends on CPU speed.
    here = registry.create("ompl_rrtstar", w, {"iterations": ITERATIONS}).plan(w, seed=21, budget=SHORT)
    assert here.trace["reproducible"] is True
    script = textwrap.dedent(f"""
        import sys, numpy as np
        import ompl.util as ou
        ou.RNG().uniform01()  # OMPL's generator starts here, unseeded
        from bench.registry import Registry
        from bench.world import load_world
        w = load_world({str(CLASSIC / 'u_trap.json')!r})
        r = Registry(entry_points=False).create("ompl_rrtstar", w, {{"iterations": {ITERATIONS}}}).plan(w, seed=21, budget={SHORT})
        np.save(sys.stdout.buffer, np.asarray(r.path))
        sys.stderr.write(r.trace["process"])
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, cwd=ROOT, timeout=60, check=False)
    assert out.returncode == 0, out.stderr.decode()[-2000:]
    import io

    there = np.load(io.BytesIO(out.stdout))
    assert out.stderr.decode().endswith("fresh interpreter")
    np.testing.assert_array_equal(there, here.path)


# --------------------------------------------------------------------------- the child process


def test_a_crashing_solve_is_an_error_not_a_hang(registry, monkeypatch):
    def segfault(job):
        os.kill(os.getpid(), signal.SIGSEGV)

    monkeypatch.setattr(worker, "solve", segfault)
    w = world("empty")
    r = registry.create("ompl_rrtstar", w).plan(w, seed=1, budget=0.2)
    assert r.status == "error" and "SIGSEGV" in r.message
    assert metrics.judge(w, r)[0] == "error"


def test_an_exception_in_the_child_is_an_error_with_its_message(registry, monkeypatch):
    def broken(job):
        raise RuntimeError("no such thing")

    monkeypatch.setattr(worker, "solve", broken)
    w = world("empty")
    r = registry.create("ompl_prm", w).plan(w, seed=1, budget=0.2)
    assert r.status == "error" and "RuntimeError: no such thing" in r.message


def test_a_solve_runs_with_the_objects_it_inherited_frozen(monkeypatch):
    # A full garbage collection in the child would otherwise walk everything the parent holds
    # (16-18 ms on this process's heap, once within a PRM query of 2,500 milestones: twice
    # the query's own time, and what the roadmap's timed estimate cannot foresee).
    monkeypatch.setattr(worker, "solve", lambda job: {"seed_applied": True, "frozen_objects": gc.get_freeze_count()})
    w = world("empty")
    result = worker.run_job(ompl_planners.RRTstarPlanner()._job(w, 1, 0.05))
    assert result["frozen_objects"] > 1000
    assert gc.get_freeze_count() == 0  # the parent is not frozen by it


def test_a_hung_solve_is_stopped(monkeypatch):
    def hang(job):
        time.sleep(3600)

    monkeypatch.setattr(worker, "solve", hang)
    w = world("empty")
    job = ompl_planners.RRTstarPlanner()._job(w, 1, 0.1)
    with pytest.raises(worker.ChildFailure) as err:
        worker.run_job(job, timeout=2.0)
    assert err.value.kind == "timeout" and "did not return within 2 s" in str(err.value)


def _solve_that_runs_on(said_stop: bool):
    """A stand-in for an OMPL solve that stops evaluating its termination condition (or, with
    said_stop, runs on after it said stop): it reports as solve() does, then burns CPU."""

    def run_on(job):
        t0 = time.process_time()
        worker._watch_report(1, t0, t0 + job["budget"], t0, 0.0)
        if said_stop:
            worker._watch_report(1, t0, t0 + job["budget"], t0 + 0.01, t0 + 0.01)
        while time.process_time() < t0 + 60.0:
            pass

    return run_on


@pytest.mark.parametrize("said_stop", [False, True])
def test_a_solve_that_ignores_its_termination_condition_is_stopped_soon_after_its_budget(monkeypatch, said_stop):
    monkeypatch.setattr(worker, "solve", _solve_that_runs_on(said_stop))
    w = world("empty")
    job = ompl_planners.RRTstarPlanner()._job(w, 1, 0.2)
    with pytest.raises(worker.ChildFailure) as err:
        worker.run_job(job, timeout=30.0)
    message = str(err.value)
    assert err.value.kind == "timeout" and "OMPL's RRTstar" in message
    if said_stop:
        assert "ignored its termination condition: the condition said stop 0.01 s CPU into the solve" in message
    else:
        assert "stopped evaluating its termination condition 0 s CPU into the solve" in message
        assert "ran past its 0.2 s CPU budget" in message
    # stopped at the budget (or the stop) + the grace of max(0.5 s, half the budget), in CPU
    # seconds, checked every 0.1 s of wall time; not at the 30 s limit
    killed = float(re.search(r"killed after ([0-9.]+) s CPU of solving", message).group(1))
    assert worker.STOP_GRACE_MIN <= killed < 0.2 + worker.STOP_GRACE_MIN + 0.3


def test_aorrtc_that_stops_evaluating_its_termination_condition_is_a_timeout_saying_so(registry):
    """OMPL 2.0.1's AORRTC on model4, seed 5: after 759 iterations it loops in C++ (still
    checking motions) without evaluating the termination condition again."""
    w = load_world(ROOT / "worlds" / "model4.json")
    r = registry.create("ompl:AORRTC", w).plan(w, seed=5, budget=0.5)
    assert r.status == "timeout"
    assert "OMPL's AORRTC stopped evaluating its termination condition" in r.message
    killed = float(re.search(r"killed after ([0-9.]+) s CPU of solving", r.message).group(1))
    assert killed < 0.5 + worker.STOP_GRACE_MIN + 0.3
    assert metrics.judge(w, r) == ("timeout", r.message)


def test_aorrtc_one_point_path_at_the_goal_is_no_path_from_the_start(registry):
    """AORRTC without a solution offers as its approximate solution one state of its goal tree:
    a one-point path at the goal. It is recorded as no path from the start, saying so."""
    w = load_world(ROOT / "worlds" / "suites" / "standard" / "maze" / "hard" / "maze_s603_000.json")
    r = registry.create("ompl:AORRTC", w, {"iterations": ITERATIONS}).plan(w, seed=1, budget=5.0)
    assert r.trace["ompl_path_points"] == 1
    assert math.dist(r.trace["ompl_path_first"], w.goal) <= w.goal_radius + 1e-9
    assert r.status == "no_solution"
    assert r.message.startswith("OMPL's AORRTC returned a one-point path at the goal (no path from the start); "
                                f"stopped by its limit of {ITERATIONS} iterations")
    assert np.array_equal(r.path, [w.start[:2]])
    assert metrics.judge(w, r) == ("no_solution", r.message)


def test_the_child_dies_with_its_parent(tmp_path):
    pid_file = tmp_path / "child.pid"
    script = textwrap.dedent(f"""
        import os, time
        from planners import _ompl_worker as worker
        def hang(job):
            open({str(pid_file)!r}, "w").write(str(os.getpid()))
            time.sleep(3600)
        worker.solve = hang
        worker.run_job({{"budget": 100.0}}, timeout=600)
    """)
    parent = subprocess.Popen([sys.executable, "-c", script], cwd=ROOT)
    try:
        deadline = time.monotonic() + 20
        while not (pid_file.exists() and pid_file.read_text()) and time.monotonic() < deadline:
            time.sleep(0.05)
        child = int(pid_file.read_text())
        parent.kill()
        parent.wait()
        deadline = time.monotonic() + 5
        while Path(f"/proc/{child}").exists() and time.monotonic() < deadline:
            # A killed child the init process has not reaped yet is a zombie: as good as gone.
            stat = Path(f"/proc/{child}/stat").read_text() if Path(f"/proc/{child}/stat").exists() else ""
            if ") Z" in stat:
                break
            time.sleep(0.05)
        alive = Path(f"/proc/{child}/stat").exists() and ") Z" not in Path(f"/proc/{child}/stat").read_text()
        assert not alive, "the child outlived its killed parent"
    finally:
        if parent.poll() is None:
            parent.kill()


def test_the_command_line_shows_no_ompl_or_binding_noise():
    out = subprocess.run([sys.executable, "-m", "bench", "plan", str(CLASSIC / "u_trap.json"),
                          "--planner", "ompl_rrtstar", "--budget", "0.2"],
                         capture_output=True, text=True, cwd=ROOT, timeout=60, check=False)
    assert out.returncode == 0, out.stderr
    assert "status=success" in out.stdout
    assert out.stderr == "", out.stderr


# --------------------------------------------------------------------------- Dubins


def test_dubins_paths_are_kinematically_feasible(registry):
    w = world("u_trap")
    radius = 2.0
    p = registry.create("ompl_rrtstar_dubins", w, {"turning_radius": radius})
    r = p.plan(w, seed=3, budget=0.6)
    path = assert_valid_path(w, r, solved=True)
    assert path.shape[1] == 3
    assert path[0, 2] == w.start[2], "the start heading is the world's"
    step = np.hypot(*np.diff(path[:, :2], axis=0).T)
    assert step.max() <= p.params["curve_step"] + 1e-9, "densely interpolated"
    # Forward motion along the heading, and curvature no sharper than 1 / turning_radius.
    travel = np.arctan2(*np.diff(path[:, :2], axis=0).T[::-1])
    mid_heading = path[:-1, 2] + geometry.wrap_angle(path[1:, 2] - path[:-1, 2]) / 2
    off = np.abs(geometry.wrap_angle(travel - mid_heading))
    # On an arc the chord runs exactly along the mean heading; a chord that spans an arc's
    # end and a straight piece is off by less than half the turn it spans.
    assert np.median(off) < 1e-9 and np.all(off <= step / (2 * radius) + 1e-9)
    turn = np.abs(geometry.wrap_angle(np.diff(path[:, 2])))
    # A chord of an arc of radius r that turns by phi is 2 r sin(phi / 2) long.
    assert np.all(turn <= 2 * np.arcsin(np.minimum(1.0, step / (2 * radius))) + 1e-9)
    assert r.trace["goal"] == "disk" and r.trace["turning_radius"] == radius
    assert r.trace["cover_margin"] > 0


def test_dubins_is_reproducible_and_fails_cleanly_on_an_enclosed_goal(registry):
    w = world("narrow_corridor")
    a = registry.create("ompl_rrtstar_dubins", w, {"iterations": 60}).plan(w, seed=8, budget=SHORT)
    b = registry.create("ompl_rrtstar_dubins", w, {"iterations": 60}).plan(w, seed=8, budget=SHORT)
    assert a.trace["stopped_by"] == "iterations" and a.trace["reproducible"]
    assert a.status == b.status
    np.testing.assert_array_equal(a.path, b.path)
    e = world("enclosed_goal")
    r = registry.create("ompl_rrtstar_dubins", e).plan(e, seed=8, budget=0.2)
    assert r.status == "no_solution" and r.trace["exact"] is False
    assert_valid_path(e, r, solved=False)


# --------------------------------------------------------------------------- the 10-seed check


def reference_length(w) -> tuple[float, str]:
    """The optimal length to the goal disk: the ``optimal`` planner's when it exists, else a
    visibility graph over polygons circumscribing the covers (an upper bound, within 1e-3)."""
    try:
        from planners.optimal import OptimalPlanner
    except ImportError:
        OptimalPlanner = None
    if OptimalPlanner is not None:
        r = OptimalPlanner().plan(w, seed=0, budget=10.0)
        return float(r.trace["optimal_length"]), "optimal planner"
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    n = 256
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    k = (1.0 + 1e-9) / math.cos(math.pi / n)  # the n-gon's edges are tangent to the cover
    pts = [np.array(w.start[:2]), np.array(w.goal)]
    for o in w.obstacles:
        (cx, cy), (a, b), ang = o.cover_center, o.cover_semi_axes, o.cover_angle
        lx, ly = a * k * np.cos(phi), b * k * np.sin(phi)
        pts.extend(np.c_[cx + lx * math.cos(ang) - ly * math.sin(ang), cy + lx * math.sin(ang) + ly * math.cos(ang)])
    P = np.array(pts)
    P = P[geometry.in_bounds(P, w.bounds, 0) & ~geometry.any_inside(P, w.covers, tol=0.0)]
    i, j = np.triu_indices(len(P), 1)
    free = np.isnan(geometry.segment_entry(P[i], P[j], w.covers, tol=1e-9)).all(axis=1)
    d = np.hypot(*(P[i] - P[j]).T)
    g = csr_matrix((d[free], (i[free], j[free])), shape=(len(P), len(P)))
    # No cover meets the goal disk on these worlds: the length to it is the point's minus r.
    return float(dijkstra(g, directed=False, indices=0)[1]) - w.goal_radius, "independent visibility graph"


def slow_worlds() -> list[Path]:
    model4 = ROOT / "worlds" / "model4.json"
    return [model4] if model4.exists() else [CLASSIC / f"{n}.json" for n in ("u_trap", "long_wall", "rotated_bar")]


@pytest.mark.slow
@pytest.mark.parametrize("world_file", slow_worlds(), ids=lambda p: p.stem)
def test_ten_seeds_rrtstar_near_optimal_and_prm_solves(registry, world_file):
    w = load_world(world_file)
    ref, source = reference_length(w)
    rrt, prm = [], []
    for seed in range(1, 11):
        r = registry.create("ompl_rrtstar", w).plan(w, seed=seed, budget=1.0)
        assert metrics.judge(w, r)[0] == "success", r.message
        rrt.append(geometry.path_length(r.path))
        p = registry.create("ompl_prm", w).plan(w, seed=seed, budget=1.0)
        prm.append(metrics.judge(w, p)[0])
    ratio = float(np.median(rrt)) / ref
    print(f"\n{w.name}: reference {ref:.4f} ({source}); RRT* median {np.median(rrt):.4f} "
          f"(ratio {ratio:.4f}, worst {max(rrt) / ref:.4f}); PRM solved {prm.count('success')}/10")
    assert ratio <= 1.015
    assert prm.count("success") == 10


# -- the grid of cover boxes gives the answers of the loop over every cover ------------------


def _random_2000_covers():
    from bench.generate import generate_world
    from bench.world import parse_world

    g = generate_world("random", 7, 0, checker=None, obstacles=2000, size=(8000.0, 40.0))
    w = parse_world(dict(g.doc, name="random_2000"), "<random 2000>")
    c = w.covers
    return w, [(float(x), float(y), float(a), float(b), float(t))
               for (x, y), (a, b), t in zip(c.centers, c.semi_axes, c.angles)]


def test_grid_checks_agree_with_the_full_loop_on_2000_covers():
    w, covers = _random_2000_covers()
    for inflate in (0.0, 0.032):
        grid = worker.CoverChecker(covers, w.bounds, inflate=inflate)
        brute = worker.CoverChecker(covers, w.bounds, inflate=inflate)
        brute._grid = None  # the loop over all 2,000 covers
        assert grid._grid is not None
        rng = np.random.default_rng(21)
        lo, hi = np.array(w.bounds[:2]), np.array(w.bounds[2:])
        k = rng.integers(0, len(covers), 1500)
        p0 = np.vstack([rng.uniform(lo, hi, size=(1500, 2)),
                        w.covers.centers[k] + rng.normal(0.0, 2.0, size=(1500, 2))])
        # short, medium and long segments (PRM edges, RRT steps, far across the strip: RRT*'s
        # default range is a fifth of the world), the long ones walked cell by cell
        length = np.tile([0.5, 5.0, 60.0, 2000.0], 750)
        ang = rng.uniform(0, 2 * np.pi, 3000)
        p1 = p0 + length[:, None] * np.column_stack([np.cos(ang), np.sin(ang)])
        blocked_pts = blocked_segs = blocked_motions = 0
        for (x0, y0), (x1, y1) in zip(p0, p1):
            fp = grid.point_free(x0, y0)
            assert fp == brute.point_free(x0, y0)
            fs = grid.segment_free(x0, y0, x1, y1)
            assert fs == brute.segment_free(x0, y0, x1, y1)
            fm = grid.motion_free(x0, y0, x1, y1)
            assert fm == (brute.point_free(x1, y1) and brute.segment_free(x0, y0, x1, y1))
            blocked_pts += not fp
            blocked_segs += not fs
            blocked_motions += not fm
        assert blocked_pts > 250 and blocked_segs > 500 and blocked_motions >= blocked_segs
        dense = worker.CoverChecker(covers, w.bounds, inflate=inflate)
        dense._boxes = np.tile([-np.inf, -np.inf, np.inf, np.inf], (len(covers), 1))  # no prefilter
        blocked_lines = 0
        for i in range(1500, 1800):  # polylines near covers: the box prefilter against all columns
            pts = np.vstack([p0[i], p0[i] + np.cumsum(rng.normal(0.0, 0.3, size=(40, 2)), axis=0)])
            free = grid.polyline_free(pts)
            assert free == dense.polyline_free(pts)
            blocked_lines += not free
        assert 0 < blocked_lines < 300
        # long polylines (several runs of POLYLINE_CHUNK chords), blocked or not late along them
        assert worker.POLYLINE_CHUNK < 299
        blocked_lines = 0
        for i in range(1800, 1860):
            pts = np.vstack([p0[i], p0[i] + np.cumsum(rng.normal(0.0, 0.15, size=(299, 2)), axis=0)])
            free = grid.polyline_free(pts)
            # the reference: every vertex in the bounds and every chord free, by the full loop
            expected = (all(brute.in_bounds(x, y) for x, y in pts)
                        and all(brute.segment_free(*pts[j], *pts[j + 1]) for j in range(len(pts) - 1)))
            assert free == expected
            blocked_lines += not free
        assert 0 < blocked_lines < 60


HARD_MAZE = ROOT / "worlds" / "suites" / "standard" / "maze" / "hard" / "maze_s603_000.json"


@pytest.mark.parametrize("memo", [worker.BLOCK_MEMO_MAX, 5])
def test_motion_check_is_the_point_and_segment_tests_of_the_full_loop(monkeypatch, memo):
    """CoverChecker.motion_free, OMPL's motion check (the end state, then the segment), answers
    as point_free and segment_free over every cover, whatever it tried first (the previous
    blocker) and however often its memo of grid blocks is cleared."""
    monkeypatch.setattr(worker, "BLOCK_MEMO_MAX", memo)
    w = load_world(HARD_MAZE)
    covers = [(*o.cover_center, *o.cover_semi_axes, o.cover_angle) for o in w.obstacles]
    fast = worker.CoverChecker(covers, w.bounds)
    brute = worker.CoverChecker(covers, w.bounds)
    brute._grid = None
    assert fast._grid is not None
    rng = np.random.default_rng(5)
    lo, hi = np.array(w.bounds[:2]) - 1.0, np.array(w.bounds[2:]) + 1.0  # some end states outside
    # RRT*'s way: one new state checked against many near states in a row, then the next one
    outcomes = []
    for _ in range(150):
        x1, y1 = lo + rng.random(2) * (hi - lo)
        length = rng.choice([0.3, 3.0, 13.0, 80.0], size=12)  # the last spans the walk
        ang = rng.uniform(0, 2 * np.pi, 12)
        for d, a in zip(length, ang):
            x0, y0 = x1 + d * math.cos(a), y1 + d * math.sin(a)
            free = fast.motion_free(x0, y0, x1, y1)
            assert free == (brute.point_free(x1, y1) and brute.segment_free(x0, y0, x1, y1))
            assert fast.segment_free(x0, y0, x1, y1) == brute.segment_free(x0, y0, x1, y1)
            outcomes.append(free)
    assert 0.05 < np.mean(outcomes) < 0.95
    if memo == 5:
        assert len(fast._blocks) <= 5
    # an end state inside a cover, with the segment to it touching nothing else first
    cx, cy = w.obstacles[0].cover_center
    assert not fast.motion_free(cx, cy, cx, cy) and not brute.point_free(cx, cy)
    # an infinite coordinate falls back to every cover
    assert fast.segment_free(0.0, 0.0, math.inf, 0.0) == brute.segment_free(0.0, 0.0, math.inf, 0.0)


def test_motion_check_tests_the_end_state_itself_where_rounding_would_let_the_segment_pass():
    """A hair inside the cover by the point test, outside it by the segment's closest point (one
    rounding apart, found by search): the motion is invalid, as point_free(end) says."""
    checker = worker.CoverChecker([(0.3, 0.7, 2.0, 0.5, 0.4)], (-1e3, -1e3, 1e3, 1e3))
    s0, s1 = (20.576792252398942, 2.066072234156682), (-0.7534640324235552, -0.1569907014135819)
    assert checker.segment_free(*s0, *s1) and not checker.point_free(*s1)
    assert not checker.motion_free(*s0, *s1)


def test_small_cover_sets_use_the_plain_loop():
    assert worker.CoverChecker([(0.0, 0.0, 1.0, 2.0, 0.3)] * 5, (-10, -10, 10, 10))._grid is None


# -- one budget semantics -------------------------------------------------------------------


@pytest.mark.parametrize("planner", ["ompl_rrtstar", "ompl_prm", "ompl:PRMstar", "ompl_rrtstar_dubins", "ompl:InformedRRTstar"])
def test_anytime_planners_use_the_whole_budget_by_default(registry, planner):
    w = world("u_trap")
    budget = 0.2
    r = registry.create(planner, w).plan(w, seed=3, budget=budget)
    assert r.trace["settings"]["iterations"] == 0
    assert r.trace["stopped_by"] == "time" and r.trace["reproducible"] is False
    # CPU seconds of the solve: the budget (checked once per iteration, so a hair over). PRM
    # and PRM* stop growing their roadmap when the budget left pays for its query, as timed on
    # this machine (scaled from the roadmap of 1,000 milestones by its edges), so they end
    # early by as much as the estimate runs over, and late by as much as it falls short; a fixed
    # cost per milestone, the code before that, used 0.52 of this budget on a machine 2-3 times
    # faster than the one it was measured on, and n log n scaling 0.83-0.91 (PRM) and 1.06-1.15
    # (PRM*) of 1 s.
    used = r.trace["solve_cpu_time"] / budget
    if planner in ("ompl_prm", "ompl:PRMstar"):
        roadmap = r.trace["roadmap"]
        assert roadmap["query_calibration"]["milestones"] >= worker.QUERY_CALIBRATION_MILESTONES
        assert roadmap["milestones"] > roadmap["query_calibration"]["milestones"]
        assert 0.8 <= used <= 1.1
    else:
        assert used >= 1.0


def test_the_roadmap_query_estimate_is_the_timed_query_scaled_by_the_edges_but_its_connections():
    assert worker._query_cpu_estimate({}, 4000) == pytest.approx(worker.QUERY_COST_PER_MILESTONE * 4000)
    timed = {"milestones": 1000, "edges": 6000, "cpu_time": 0.008}
    assert worker._query_cpu_estimate(timed, 1000) == pytest.approx(0.008)
    # PRM's k is 10: its edges grow as the milestones
    assert worker._query_cpu_estimate(timed, 8000) == pytest.approx(0.008 * 8)
    assert worker._query_cpu_estimate(timed, 0) >= 0.0
    # from the last count of the edges: twice the edges per milestone seen, twice the cost
    recounted = {**timed, "counted": (4000, 48000)}
    assert worker._query_cpu_estimate(recounted, 4000) == pytest.approx(0.008 * 8)
    assert worker._query_cpu_estimate(recounted, 8000) == pytest.approx(0.008 * 16)
    # the connections' exact checks cost the same on any roadmap; the rest scales with the edges
    dear = {"milestones": 1000, "edges": 6000, "cpu_time": 0.03, "connect_cpu_time": 0.02, "k": 10}
    assert worker._query_cpu_estimate(dear, 8000) == pytest.approx(0.02 + 0.01 * 8)
    # PRM*: k = ceil(e 1.5 ln n) connections a milestone, so its edges grow as n k(n)
    star = {**dear, "k": 29, "star": True}
    k = math.ceil(math.e * 1.5 * math.log(8000))
    assert worker._query_cpu_estimate(star, 8000) == pytest.approx(0.02 * k / 29 + 0.01 * 8 * k / 29)
    # OMPL's copy of the roadmap (getPlannerData) looks both ends of an edge up in an ordered map:
    # edges x log n
    copied = {**dear, "planner_data_cpu": 0.004}
    assert worker._query_cpu_estimate(copied, 8000) == pytest.approx(
        0.02 + 0.004 * 8 * math.log(8000) / math.log(1000) + 0.006 * 8)
    assert worker._query_cpu_estimate({**dear, "planner_data_cpu": 0.5}, 8000) == pytest.approx(
        0.02 + 0.01 * 8 * math.log(8000) / math.log(1000))  # no more than the rest of the query


@pytest.mark.parametrize("planner", ["ompl_prm", "ompl:PRMstar"])
def test_timing_the_roadmap_query_changes_no_roadmap_and_no_path(registry, planner, monkeypatch):
    # An iteration-limited roadmap is reproducible: the timed query on the way (it draws no
    # random number, the goal samples are drawn before it) must leave the same roadmap and path
    # as a run that never times it. The solve forks from this process, so the patch reaches it.
    w = world("u_trap")
    runs = {}
    for calibrate in (True, False):
        if not calibrate:
            monkeypatch.setattr(worker, "QUERY_CALIBRATION_MILESTONES", 10**9)
        r = registry.create(planner, w, {"iterations": 3000}).plan(w, seed=1, budget=5.0)
        assert r.trace["stopped_by"] == "iterations"
        assert ("query_calibration" in r.trace["roadmap"]) is calibrate
        runs[calibrate] = r
    assert runs[True].trace["roadmap"]["milestones"] == runs[False].trace["roadmap"]["milestones"]
    assert np.array_equal(np.asarray(runs[True].path), np.asarray(runs[False].path))


def test_a_failure_says_how_the_run_stopped_and_after_how_long(registry):
    w = world("enclosed_goal")
    capped = registry.create("ompl_rrtstar", w, {"iterations": 50}).plan(w, seed=3, budget=1.0)
    assert capped.status == "no_solution" and capped.trace["stopped_by"] == "iterations"
    cpu = capped.trace["solve_cpu_time"]
    assert cpu < 1.0 and "limit of 50 iterations" in capped.message
    assert f"after {cpu:.3g} s CPU of the 1 s budget" in capped.message and "in 1 s" not in capped.message
    timed = registry.create("ompl_rrtstar", w).plan(w, seed=3, budget=0.1)
    assert timed.trace["stopped_by"] == "time" and "stopped by the 0.1 s CPU budget after" in timed.message


def test_budget_iterations_gives_identical_paths_on_two_runs(tmp_path):
    """`bench run --budget-iterations N`: every OMPL planner iteration-terminated, the same
    paths twice (the runs of the two invocations, compared by planner and seed)."""
    import json

    paths = []
    for k in range(2):
        out = subprocess.run(
            [sys.executable, "-m", "bench", "run", str(CLASSIC / "u_trap.json"), "--planners",
             "ompl_rrtstar,ompl_prm,ompl:BITstar", "--seed", "3", "--budget", "2",
             "--budget-iterations", "300", "--jobs", "1", "--db", str(tmp_path / f"r{k}.sqlite"),
             "--output", "json"], cwd=ROOT, capture_output=True, text=True, timeout=300, check=False)
        assert out.returncode == 0, out.stderr
        recs = [json.loads(line) for line in out.stdout.splitlines()]
        assert {r["params"]["iterations"] for r in recs} == {300}
        assert all(r["trace"]["stopped_by"] == "iterations" and r["trace"]["reproducible"] for r in recs)
        paths.append({(r["planner"], r["seed"]): r["path"] for r in recs})
    assert len(paths[0]) == 3 and paths[0] == paths[1]


def test_the_roadmap_planners_say_their_roadmap_stops_by_the_timed_query(registry):
    # Version 3: a stored run of version 1 (a fixed query cost per milestone) or 2 (the timed
    # query scaled as n log n) is another run.
    assert registry.get("ompl_prm").version == registry.get("ompl:PRM").version == "3"
    assert registry.get("ompl:PRMstar").version == "3"
    assert registry.get("ompl_rrtstar").version == registry.get("ompl:RRTConnect").version == "1"
