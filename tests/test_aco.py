"""planners/aco.py: the grid roadmap, the Ant System rule and update, the budget and the seed."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from bench import geometry, metrics
from bench.world import load_world
from planners.aco import (
    ACOPlanner,
    Roadmap,
    build_roadmap,
    construct_tours,
    heuristic,
    update_pheromone,
)
from tests.common import WORLDS


def diamond() -> Roadmap:
    """start 0 -> {1 (short way), 2 (long way)} -> goal 3."""
    pts = np.array([[0.0, 0.0], [1.0, 0.5], [1.0, 3.0], [2.0, 0.0]])
    return Roadmap.from_edges(pts, np.array([[0, 1], [0, 2], [1, 3], [2, 3]]), start=0, goal=3)


def test_evaporation_and_deposit_follow_the_ant_system_rule():
    rm = diamond()
    tau = np.ones(rm.n_edges)
    short = np.array([0, 1, 3])
    L = geometry.path_length(rm.points[short])
    new = update_pheromone(tau, [short, short], [L, L], rho=0.25, Q=2.0, roadmap=rm)
    # eq. (1)-(2): (1 - rho) tau + sum over ants of Q / L_k on the edges each ant used.
    np.testing.assert_allclose(new, [0.75 + 2 * 2.0 / L, 0.75, 0.75 + 2 * 2.0 / L, 0.75], rtol=1e-12)


def test_ants_choose_by_pheromone_and_heuristic():
    rm = diamond()
    eta_beta = heuristic(rm, "distance") ** 0.0  # no heuristic: the pheromone decides
    tau = np.array([9.0, 1.0, 1.0, 1.0])         # edge 0 -> 1 carries 9 times the pheromone
    tours = construct_tours(rm, tau, eta_beta, ants=4000, alpha=1.0, rng=np.random.default_rng(0))
    assert len(tours) == 4000, "on this graph every ant reaches the goal"
    share = np.mean([t[1] == 1 for t in tours])
    assert share == pytest.approx(0.9, abs=0.02)


def test_the_astar_heuristic_adds_the_edge_length():
    rm = diamond()
    to_goal = np.hypot(*(rm.points - rm.points[3]).T)
    slot = int(np.flatnonzero(rm.neighbours[0] == 2)[0])
    assert heuristic(rm, "distance")[0, slot] == pytest.approx(1 / to_goal[2])
    assert heuristic(rm, "astar")[0, slot] == pytest.approx(1 / (rm.length[0, slot] + to_goal[2]))


def test_a_stuck_ant_dies_and_is_not_a_tour():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 5.0]])
    rm = Roadmap.from_edges(pts, np.array([[0, 1]]), start=0, goal=2)  # the goal is cut off
    assert construct_tours(rm, np.ones(1), np.ones_like(rm.length), 10, 1.0, np.random.default_rng(0)) == []


@pytest.fixture(scope="module")
def model4():
    return load_world(WORLDS / "model4.json")


def test_roadmap_nodes_and_edges_are_free(model4):
    rm = build_roadmap(model4, 30)
    assert not geometry.any_inside(rm.points, model4.covers, metrics.COLLISION_TOL).any()
    a = np.repeat(np.arange(len(rm.points)), rm.neighbours.shape[1])
    b = rm.neighbours.ravel()
    keep = b >= 0
    for i, j in zip(a[keep][::7], b[keep][::7]):
        assert not geometry.path_collides(rm.points[[i, j]], model4.covers, tol=metrics.COLLISION_TOL)
    assert np.allclose(rm.points[rm.start], model4.start[:2]) and np.allclose(rm.points[rm.goal], model4.goal)


@pytest.mark.parametrize("kind", ["distance", "astar"])
def test_a_solved_path_is_feasible_and_progress_improves(model4, kind):
    # 24 colony iterations, as at the default rate with a 0.3 s budget, but with twice its CPU time to
    # run them in (about 0.26 s on a quiet machine: at the default rate a loaded one ran out of budget)
    rate = ACOPlanner.defaults["iterations_per_second"] / 2
    r = ACOPlanner(**{**ACOPlanner.defaults, "heuristic": kind, "iterations_per_second": rate}).plan(
        model4, seed=1, budget=0.6)
    assert r.status == "success" and metrics.judge(model4, r)[0] == "success"
    costs = [c for _, c in metrics.trace_figures(r.trace)["progress"]]
    assert costs and all(a > b for a, b in itertools.pairwise(costs))
    assert costs[-1] == pytest.approx(geometry.path_length(r.path))
    assert r.trace["stopped_by"] == "iterations"
    assert r.trace["iterations"] == r.trace["planned_iterations"]


def test_the_cpu_budget_stops_a_run_the_iteration_count_would_not(model4):
    r = ACOPlanner(**{**ACOPlanner.defaults, "iterations_per_second": 1e9}).plan(model4, seed=0, budget=0.05)
    assert r.trace["stopped_by"] == "budget" and r.trace["iterations"] < r.trace["planned_iterations"]


def test_same_seed_same_path(model4):
    p = ACOPlanner(**ACOPlanner.defaults)
    a, b, c = (p.plan(model4, seed=s, budget=0.2) for s in (3, 3, 4))
    np.testing.assert_array_equal(a.path, b.path)
    assert a.path.shape != c.path.shape or not np.array_equal(a.path, c.path)


def test_an_enclosed_goal_is_no_solution_without_a_proof():
    w = load_world(WORLDS / "classic" / "enclosed_goal.json")
    r = ACOPlanner(**ACOPlanner.defaults).plan(w, seed=0, budget=0.2)
    assert r.status == "no_solution" and r.proved is False and len(r.path) == 1


def test_an_unknown_heuristic_is_refused():
    from bench.planner import ParamError
    with pytest.raises(ParamError, match="heuristic"):
        ACOPlanner(**{**ACOPlanner.defaults, "heuristic": "dijkstra"})


def test_the_defaults_are_the_committed_tuning_procedures_choice():
    import json

    from tests.common import ROOT
    chosen = json.loads((ROOT / "docs" / "data" / "global_defaults.json").read_text())["planners"]["aco"]["chosen"]
    assert {k: ACOPlanner.defaults[k] for k in chosen} == chosen
