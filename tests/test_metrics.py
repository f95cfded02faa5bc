"""bench.metrics against hand-computed paths: status judgement, length, PI, clearance, smoothness."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench import metrics
from bench.metrics import (
    clearance,
    evaluate,
    expected_answer,
    is_correct,
    judge,
    ompl_smoothness,
    smoothness,
    trace_figures,
)
from bench.planner import PlanResult
from bench.world import parse_world


def make_world(obstacles=(), start=(0.0, 3.0), goal=(10.0, 3.0), bounds=(-1, -5, 11, 8), **extra):
    doc = {"format": "navbench-world/1", "name": extra.pop("name", "t"), "bounds": list(bounds),
           "start": list(start), "goal": list(goal), "goal_radius": 0.5, "robot_radius": 0.0,
           "safety": extra.pop("safety", 0.5), "obstacles": list(obstacles), **extra}
    return parse_world(doc, "test")


CIRCLE = {"id": "c", "circle": {"center": [5, 0], "radius": 1.0}}
SQUARE = {"id": "sq", "polygon": [[4, -1], [6, -1], [6, 1], [4, 1]]}


def result(path, status="success", trace=None):
    return PlanResult(np.asarray(path, dtype=float), status, 0.0, trace or {})


# -- status ------------------------------------------------------------------------------

def test_a_path_through_a_cover_is_a_collision_whatever_was_claimed():
    w = make_world([CIRCLE], start=(0, 0), goal=(10, 0))
    status, msg = judge(w, result([[0, 0], [10, 0]]))
    assert status == "collision" and "'c'" in msg


def test_a_path_grazing_the_cover_is_not_a_collision():
    w = make_world([CIRCLE], start=(0, 1.5), goal=(10, 1.5))  # cover radius 1.5: tangent at (5, 1.5)
    assert judge(w, result([[0, 1.5], [10, 1.5]]))[0] == "success"


def test_leaving_the_bounds_is_a_collision():
    w = make_world()
    status, msg = judge(w, result([[0, 3], [5, 20], [10, 3]]))
    assert status == "collision" and "bounds" in msg


def test_ending_outside_the_goal_disk_is_not_a_success():
    w = make_world()
    assert judge(w, result([[0, 3], [9.4, 3]]))[0] == "no_solution"
    assert judge(w, result([[0, 3], [9.6, 3]]))[0] == "success"


def test_a_path_not_starting_at_the_start_is_an_error():
    assert judge(make_world(), result([[0.1, 3], [10, 3]]))[0] == "error"


def test_non_finite_coordinates_are_an_error():
    assert judge(make_world(), result([[0, 3], [np.nan, 3], [10, 3]]))[0] == "error"


def test_correct_on_a_no_solution_world_means_a_proved_no_solution():
    w = make_world(expected="no_solution")
    proof = PlanResult(np.array([[0.0, 3.0]]), "no_solution", 0.0, proved=True)
    m = evaluate(w, proof, complete=True)
    assert m["status"] == "no_solution" and m["proved"] is True and m["correct"] is True
    # the same claim from a planner that does not declare itself complete proves nothing
    m = evaluate(w, proof, complete=False)
    assert m["proved"] is False and m["correct"] is False
    # a sampling planner that found nothing: no_solution, not proved, not correct
    m = evaluate(w, result([[0, 3]], "no_solution"), complete=True)
    assert m["status"] == "no_solution" and m["proved"] is False and m["correct"] is False
    assert evaluate(make_world(), proof, complete=True)["correct"] is False
    assert evaluate(make_world(), result([[0, 3], [10, 3]]))["correct"] is True


def test_ground_truth_is_the_label_else_the_exact_optimum():
    unlabelled, sealed = make_world(), make_world(expected="no_solution")
    assert expected_answer(sealed, "success") == "no_solution"  # the label wins (validate warns)
    assert expected_answer(unlabelled, "no_solution") == "no_solution"
    assert expected_answer(unlabelled, "success") == "success"
    assert expected_answer(unlabelled, "timeout") is None and expected_answer(unlabelled) is None
    assert is_correct(unlabelled, "no_solution", proved=True, expected="no_solution")
    assert not is_correct(unlabelled, "no_solution", proved=False, expected="no_solution")
    assert not is_correct(unlabelled, "success", expected="no_solution")
    assert is_correct(unlabelled, "success", expected=None)


# -- length, PI, optimality ratio ----------------------------------------------------------

def test_length_pi_and_optimality_ratio_of_an_l_shaped_path():
    w = make_world(start=(0, 0), goal=(3, 4), bounds=(-1, -1, 5, 5))
    m = evaluate(w, result([[0, 0], [3, 0], [3, 4]]), optimal_length=4.5)
    assert m["path_length"] == pytest.approx(7.0)
    assert m["performance_index"] == pytest.approx(7.0 / 5.0)
    assert m["optimality_ratio"] == pytest.approx(7.0 / 4.5)


def test_no_optimality_ratio_for_a_failed_run():
    w = make_world()
    m = evaluate(w, result([[0, 3], [5, 3]], "local_minimum"), optimal_length=9.5)
    assert m["path_length"] == pytest.approx(5.0) and m["optimality_ratio"] is None


# -- clearance -------------------------------------------------------------------------------

def _mean_distance_to_circle_on_line(h: float, r: float, half: float) -> float:
    """Mean over u in [-half, half] of sqrt(u^2 + h^2) - r, in closed form."""
    def F(u):
        s = math.hypot(u, h)
        return u * s / 2 + h * h / 2 * math.log(u + s)
    return (F(half) - F(-half)) / (2 * half) - r


def test_clearance_to_a_circle_body_and_its_cover():
    w = make_world([CIRCLE])
    c = clearance(w, [[0, 3], [10, 3]])
    assert c["min_clearance"] == pytest.approx(2.0, abs=1e-9)  # (5, 3) is a resampled vertex
    assert c["min_cover_clearance"] == pytest.approx(1.5, abs=1e-9)
    assert c["mean_clearance"] == pytest.approx(_mean_distance_to_circle_on_line(3, 1.0, 5), abs=1e-4)
    assert c["mean_cover_clearance"] == pytest.approx(_mean_distance_to_circle_on_line(3, 1.5, 5), abs=1e-4)


def test_clearance_to_a_polygon_body_uses_its_edges_not_its_cover():
    w = make_world([SQUARE])
    c = clearance(w, [[0, 3], [10, 3]])
    assert c["min_clearance"] == pytest.approx(2.0, abs=1e-9)  # the top edge y = 1
    # the cover is the square's minimum enclosing circle, radius sqrt(2), plus the safety 0.5
    assert c["min_cover_clearance"] == pytest.approx(3 - math.sqrt(2) - 0.5, abs=1e-6)


def test_clearance_is_weighted_by_arc_length_not_by_vertex_count():
    w = make_world([CIRCLE])
    sparse = clearance(w, [[0, 3], [10, 3]])
    dense = clearance(w, [[0, 3], *[[x, 3] for x in np.linspace(0.01, 1, 200)], [10, 3]])
    assert dense["mean_clearance"] == pytest.approx(sparse["mean_clearance"], abs=1e-4)


def test_the_deepest_penetration_is_found_to_within_ten_micrometres():
    w = make_world([{"id": "e", "ellipse": {"center": [5.123, 0], "semi_axes": [3, 0.7], "angle": 0}}],
                   start=(0, 0.2), goal=(10, 0.2))
    c = clearance(w, [[0, 0.2], [10, 0.2]])
    assert c["min_clearance"] == pytest.approx(-0.5, abs=1e-5)  # 0.7 - 0.2, under the centre
    assert c["min_cover_clearance"] == pytest.approx(-1.0, abs=1e-5)


def test_clearance_is_negative_inside_and_none_without_obstacles():
    w = make_world([CIRCLE], start=(0, 0), goal=(10, 0))
    c = clearance(w, [[0, 0], [10, 0]])
    assert c["min_clearance"] == pytest.approx(-1.0, abs=1e-9)
    assert c["min_cover_clearance"] == pytest.approx(-1.5, abs=1e-9)
    assert clearance(make_world(), [[0, 3], [10, 3]])["min_clearance"] is None


# -- smoothness ------------------------------------------------------------------------------

def test_turning_cusps_and_curvature_of_an_l_shaped_path():
    s = smoothness([[0, 0], [3, 0], [3, 4]])
    assert s["total_turning"] == pytest.approx(math.pi / 2)
    assert s["angle_over_length"] == pytest.approx(math.pi / 2 / 7)
    assert s["cusps"] == 1  # 90 degrees > pi/3
    assert s["max_curvature"] == pytest.approx(2 * (math.pi / 2) / 7)
    assert s["smoothness"] == pytest.approx((math.pi / 7) ** 2)


def test_a_gentle_turn_is_not_a_cusp_and_straight_paths_are_perfectly_smooth():
    turn = math.radians(30)
    s = smoothness([[0, 0], [1, 0], [1 + math.cos(turn), math.sin(turn)]])
    assert s["cusps"] == 0 and s["total_turning"] == pytest.approx(turn)
    assert s["max_curvature"] == pytest.approx(turn)  # 2 * turn / (1 + 1)
    straight = smoothness([[0, 0], [1, 0], [2, 0], [5, 0]])
    assert straight["total_turning"] == pytest.approx(0) and straight["cusps"] == 0
    assert straight["max_curvature"] == pytest.approx(0) and straight["smoothness"] == pytest.approx(0)


def test_turning_wraps_headings_and_ignores_repeated_points():
    # headings 170 deg then -170 deg: a 20 degree turn, not 340
    a, b = math.radians(170), math.radians(-170)
    p = [[0, 0], [math.cos(a), math.sin(a)]]
    p.append([p[1][0] + math.cos(b), p[1][1] + math.sin(b)])
    assert smoothness(p)["total_turning"] == pytest.approx(math.radians(20))
    dup = [p[0], p[1], p[1], p[2]]
    assert smoothness(dup) == pytest.approx(smoothness(p))


def test_a_reversal_is_a_cusp_and_adds_nothing_to_omplss_smoothness():
    s = smoothness([[0, 0], [1, 0], [0, 0]])
    assert s["cusps"] == 1 and s["total_turning"] == pytest.approx(math.pi)
    assert s["smoothness"] == 0.0  # OMPL skips pairs whose acos argument is not inside (-1, 1)


def test_ompl_smoothness_matches_ompl_itself():
    ob = pytest.importorskip("ompl.base")
    og = pytest.importorskip("ompl.geometric")
    rng = np.random.default_rng(4)
    pts = np.cumsum(rng.uniform(-1, 1, (12, 2)), axis=0)
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(-100)
    bounds.setHigh(100)
    space.setBounds(bounds)
    path = og.PathGeometric(ob.SpaceInformation(space))
    for x, y in pts:
        s = space.allocState()
        s[0], s[1] = float(x), float(y)
        path.append(s)
    assert ompl_smoothness(pts) == pytest.approx(path.smoothness(), rel=1e-12)


def test_smoothness_uses_positions_of_oriented_paths():
    p2 = [[0, 0], [3, 0], [3, 4]]
    p3 = [[0, 0, 0.0], [3, 0, 1.0], [3, 4, 2.0]]
    assert smoothness(p3) == pytest.approx(smoothness(p2))


# -- trace figures ---------------------------------------------------------------------------

def test_trace_figures_count_lists_and_read_progress_in_either_shape():
    f = trace_figures({"dummy_targets": [[1, 2], [3, 4]], "segments": 3, "lyapunov_share": 0.4,
                       "progress": [[0.1, 12.0], [0.2, 11.0]]})
    assert (f["dummy_targets"], f["segments"], f["lyapunov_share"]) == (2, 3, 0.4)
    assert f["progress"] == [[0.1, 12.0], [0.2, 11.0]]
    g = trace_figures({"progress": {"time": [0.5, 1.0], "cost": [float("inf"), 9.0]}})
    assert g["progress"] == [[0.5, None], [1.0, 9.0]]
    assert trace_figures({"lyapunov": {"t": [0, 1], "V": [2, 1], "share_decreasing": 0.9}})["lyapunov_share"] == 0.9
    assert trace_figures({}) == {"dummy_targets": None, "segments": None, "lyapunov_share": None, "progress": []}


def test_evaluate_reads_the_trace_and_never_the_planners_length():
    w = make_world()
    m = evaluate(w, result([[0, 3], [10, 3]], trace={"path_length": 1.0, "dummy_targets": 4}))
    assert m["path_length"] == pytest.approx(10.0) and m["dummy_targets"] == 4


def test_plan_once_still_measures_like_bench_plan(tmp_path):
    from tests.fault_planners import registry

    w = make_world()
    m = metrics.plan_once(w, "straight", registry=registry("straight"), keep_path=True)
    assert m["status"] == "success" and m["path_length"] == pytest.approx(10.0)
    assert m["path"].shape == (2, 2)


def test_validate_warns_when_expected_contradicts_the_optimum(tmp_path, capsys):
    import json
    from pathlib import Path

    from bench.cli import main
    from bench.metrics import expected_contradiction
    from bench.world import load_world

    root = Path(__file__).resolve().parent.parent / "worlds" / "classic"
    enclosed = json.loads((root / "enclosed_goal.json").read_text())
    assert expected_contradiction(load_world(root / "enclosed_goal.json")) is None  # label agrees
    (tmp_path / "wrong.json").write_text(json.dumps(dict(enclosed, name="wrong", expected="success")))
    (tmp_path / "unlabelled.json").write_text(json.dumps({k: v for k, v in enclosed.items() if k != "expected"}))
    assert "proves the goal unreachable" in expected_contradiction(load_world(tmp_path / "wrong.json"))
    assert expected_contradiction(load_world(tmp_path / "unlabelled.json")) is None
    assert main(["worlds", "validate", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert err.count("warning:") == 1 and "wrong.json" in err and '"expected": "success"' in err
    assert main(["worlds", "validate", "--no-optimal", str(tmp_path)]) == 0
    assert "warning" not in capsys.readouterr().err


def _clearance_one_distance_at_a_time(w, path):
    """clearance() as it was before the bodies' and the covers' distances shared one exact
    solve: each distance and each refinement on its own."""
    from bench import geometry

    xy = metrics._xy(path)
    x0, y0, x1, y1 = w.bounds
    spacing = max(math.hypot(x1 - x0, y1 - y0) * metrics.CLEARANCE_SPACING,
                  geometry.path_length(xy) / metrics.MAX_CLEARANCE_SAMPLES)
    pts, wts = geometry.resample(xy, spacing)
    vertex_s = np.r_[0.0, np.cumsum(np.hypot(*np.diff(xy, axis=0).T))]
    sample_s = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
    out = {}
    for prefix, fn in (("", lambda q: metrics._body_distance(q, w)),
                       ("cover_", lambda q: geometry.nearest_cover_distance(q, w.covers)[0])):
        d = fn(pts)
        i = int(np.argmin(d))
        best = float(d[i])
        lo, hi = sample_s[max(i - 1, 0)], sample_s[min(i + 1, len(sample_s) - 1)]
        for _ in range(1 if d[i] >= 0 else 3):
            s = np.linspace(lo, hi, 33)
            dq = fn(np.column_stack([np.interp(s, vertex_s, xy[:, 0]), np.interp(s, vertex_s, xy[:, 1])]))
            j = int(np.argmin(dq))
            best = min(best, float(dq[j]))
            lo, hi = s[max(j - 1, 0)], s[min(j + 1, 32)]
        out[f"min_{prefix}clearance"] = best
        out[f"mean_{prefix}clearance"] = float(np.dot(d, wts) / float(wts.sum()))
    return out


@pytest.mark.parametrize("obstacles", [
    [CIRCLE, {"id": "e", "ellipse": {"center": [5.123, 0.4], "semi_axes": [3, 0.7], "angle": 0.3}}],
    [SQUARE, CIRCLE],  # a polygon body: its distance from shapely, the cover's on its own
])
def test_clearance_sharing_one_solve_equals_each_distance_on_its_own(obstacles):
    w = make_world(obstacles, start=(0, 0.2), goal=(10, 0.2))
    rng = np.random.default_rng(2)
    paths = [[[0, 0.2], [10, 0.2]], [[0, 0.2], [4, 3], [10, 0.2]], [[0, 0.2], [5, 0.35], [10, 0.2]],
             np.c_[np.linspace(0, 10, 40), rng.uniform(-2, 3, 40)]]
    for path in paths:
        assert clearance(w, path) == _clearance_one_distance_at_a_time(w, path)


def _chord_vertices_one_start_at_a_time(path, starts, tol):
    xy = np.asarray(path, dtype=float)[:, :2]
    out, lo = [], 0
    for s in np.asarray(starts, dtype=float).reshape(-1, 2):
        d = np.hypot(*(xy[lo:] - s[:2]).T)
        if not len(d):
            return None
        k = int(np.argmin(d))
        if d[k] > tol:
            return None
        out.append(lo + k)
        lo += k
    return out


@pytest.mark.parametrize("n", [50, 120_000])  # 120,000 vertices x 10 starts: past the dense limit
def test_chord_vertices_match_each_start_searched_on_its_own(n):
    rng = np.random.default_rng(n)
    path = np.cumsum(rng.normal(0, 1, (n, 2)), axis=0)
    idx = np.sort(rng.choice(n, 10, replace=False))
    starts = path[idx] + rng.normal(0, 1e-12, (10, 2))
    got = metrics.chord_vertices(path, starts, 1e-9)
    assert got == _chord_vertices_one_start_at_a_time(path, starts, 1e-9) == list(idx)
    far = starts.copy()
    far[4] += 1.0  # not a vertex: no chords
    assert metrics.chord_vertices(path, far, 1e-9) is None is _chord_vertices_one_start_at_a_time(path, far, 1e-9)
    assert metrics.chord_vertices(path, starts[::-1], 1e-9) == _chord_vertices_one_start_at_a_time(path, starts[::-1], 1e-9)


def test_chord_vertices_when_a_later_start_is_nearest_to_an_earlier_vertex():
    # the path comes back past its second start: that start's nearest vertex overall (2, at
    # distance 0) comes before the first match (3), so it is searched from the first match on
    # and matches vertex 5, 1e-13 away (one argmin per start over the whole path would say 2)
    path = [[0, 0], [1, 0], [2, 0], [3, 0], [3, 1], [2, 1e-13], [1, 1]]
    starts = [[3, 0], [2, 0]]
    assert metrics.chord_vertices(path, starts, 1e-9) == _chord_vertices_one_start_at_a_time(path, starts, 1e-9) \
        == [3, 5]
    assert metrics.chord_vertices(path, starts, 1e-14) is None  # vertex 5 is too far for this tolerance


def test_evaluate_measures_clearance_and_smoothness_as_their_own_functions():
    # evaluate removes the repeated points once for both; the figures are those of the functions
    w = make_world([CIRCLE, {"id": "e", "ellipse": {"center": [5.1, 5.2], "semi_axes": [2, 0.6], "angle": 0.4}}])
    rng = np.random.default_rng(4)
    for path in ([[0, 3], [5, 2.5], [5, 2.5], [10, 3]], np.c_[np.linspace(0, 10, 60), rng.uniform(-3, 7, 60)]):
        m = evaluate(w, result(path))
        assert {k: m[k] for k in clearance(w, path)} == clearance(w, path)
        assert {k: m[k] for k in smoothness(path)} == smoothness(path)


def _xy_before_sharing(path):
    """metrics._xy as it was before evaluate shared the segment lengths: the reference."""
    p = np.asarray(path, dtype=float)[:, :2]
    if len(p) < 2:
        return p
    extent = float(np.hypot(*(p.max(axis=0) - p.min(axis=0))))
    keep = np.r_[True, np.hypot(*np.diff(p, axis=0).T) > metrics.DUPLICATE_TOL * extent]
    return p if keep.all() else p[keep]


def test_evaluate_shares_segment_lengths_and_gets_each_figure_as_computed_apart():
    from bench import geometry

    w = make_world([CIRCLE, {"id": "e", "ellipse": {"center": [5.1, 5.2], "semi_axes": [2, 0.6], "angle": 0.4}}])
    rng = np.random.default_rng(6)
    walk = np.c_[np.linspace(0, 10, 80), rng.uniform(-3, 7, 80), rng.uniform(-3, 3, 80)]  # with headings
    # repeated points (one a hair off: the segment around it changes), removed for clearance and smoothness
    walk[[20, 21, 50]] = walk[[19, 19, 49]] + [[0, 0, 0], [3e-13, 0, 0], [0, 0, 0]]
    for path in (walk, walk[:, :2], [[0, 3], [10, 3]], [[0, 3], [0, 3], [10, 3]]):
        m = evaluate(w, result(path))
        xy = _xy_before_sharing(path)
        assert m["path_length"] == geometry.path_length(path)
        assert m["performance_index"] == geometry.path_length(path) / w.straight_distance
        assert m["smoothness"] == metrics.ompl_smoothness(xy)
        assert {k: m[k] for k in clearance(w, path)} == _clearance_one_distance_at_a_time(w, path)
        pts, wts = geometry.resample(xy, 0.05)
        got = geometry._resample(np.ascontiguousarray(xy), 0.05, np.hypot(*np.diff(xy, axis=0).T))
        assert np.array_equal(got[0], pts) and np.array_equal(got[1], wts)
        assert np.array_equal(got[2], np.hypot(*np.diff(pts, axis=0).T))


def test_chord_vertices_of_starts_that_are_vertices_exactly():
    # the equality shortcut: each start's first equal vertex, as the distances' argmin picks it
    rng = np.random.default_rng(8)
    path = np.cumsum(rng.normal(0, 1, (200, 2)), axis=0)
    path[[60, 130]] = path[40]  # the path comes back to vertex 40's point twice
    for idx in ([0, 40, 90, 150], [0, 90, 130], [0, 130, 60], [0, 0, 17]):  # [0, 130, 60]: goes back
        starts = path[idx]
        want = _chord_vertices_one_start_at_a_time(path, starts, 1e-9)
        assert metrics.chord_vertices(path, starts, 1e-9) == want
        assert metrics.chord_vertices(path, starts, 0.0) == want
        assert metrics.chord_vertices(path, starts, -1.0) is None  # nothing is within a negative tolerance
    assert metrics.chord_vertices(path, path[[0, 130]], 1e-9) == [0, 40]  # the first of the equal vertices
