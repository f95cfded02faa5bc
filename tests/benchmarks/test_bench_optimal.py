"""Timing of the exact planner: under 50 ms per plan on worlds/model4.json (7-10 covers), and its cost
growth on random worlds of fixed density (issue 17: 1,000 covers <= 1 s, 10,000 <= 10 s CPU).

Run timed with ``python -m pytest tests/benchmarks/test_bench_optimal.py --benchmark-enable
--benchmark-timer time.process_time -q`` (add ``-m slow`` for 100, 300 and 1,000 covers); the default run
(``--benchmark-disable``) plans each world once and checks the answer. The growth benchmarks time
three searches side by side on the same worlds: ``main`` (planners/optimal.py as committed on the
main branch, loaded from git; skipped without it), ``full_graph`` (that method kept in this
version) and ``lazy_astar`` (the lazy A*); on the squares also ``lazy_unbounded`` (the lazy A* with
``bound_slack=0``, without the length bound of optimal 2.2). Strips of 10,000 covers take more than a
minute: they are timed by ``python tools/scaling.py`` (reports/scaling/), not here.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bench import geometry
from bench.metrics import COLLISION_TOL, judge
from bench.world import load_world, parse_world
from planners.optimal import OptimalPlanner

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))


def _world(name: str):
    if name == "random_100":
        rng = np.random.default_rng(5)
        obs = [{"ellipse": {"center": [float(rng.uniform(5, 95)), float(rng.uniform(5, 95))],
                            "semi_axes": [float(rng.uniform(0.5, 2)), float(rng.uniform(0.3, 1.5))],
                            "angle": float(rng.uniform(0, np.pi))}} for _ in range(100)]
        return parse_world({"format": "navbench-world/1", "name": name, "bounds": [0, 0, 100, 100],
                            "start": [1, 1], "goal": [99, 99], "obstacles": obs})
    path = ROOT / "worlds" / f"{name}.json"
    if not path.exists():
        pytest.skip(f"{path.name} is not in this checkout yet")
    return load_world(path)


@pytest.mark.parametrize("name", ["model4", "classic/overlapping_cluster", "random_100"])
def test_bench_optimal(benchmark, name):
    world = _world(name)
    planner = OptimalPlanner()
    res = benchmark(planner.plan, world, 0, 10.0)
    assert res.status == "success"
    assert judge(world, res)[0] == "success"
    assert geometry.first_collision(res.path, world.covers, tol=COLLISION_TOL) is None
    benchmark.extra_info["optimal_length"] = res.trace["optimal_length"]
    benchmark.extra_info["nodes"] = res.trace["nodes"]
    benchmark.extra_info["covers"] = len(world.covers)


_MAIN = None


def _main_planner():
    """OptimalPlanner as committed on the main branch (the code before issue 17), or skip."""
    global _MAIN
    if _MAIN is None:
        try:
            src = subprocess.run(["git", "-C", str(ROOT), "show", "main:planners/optimal.py"], check=True,
                                 capture_output=True, text=True).stdout
        except (OSError, subprocess.CalledProcessError):
            pytest.skip("no main branch to compare with")
        path = Path(__import__("tempfile").mkdtemp()) / "optimal_main.py"
        path.write_text(src)
        spec = importlib.util.spec_from_file_location("optimal_main", path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        _MAIN = mod.OptimalPlanner
    return _MAIN()


def _planner(search: str):
    if search == "main":
        return _main_planner()
    if search == "lazy_unbounded":
        return OptimalPlanner(search="lazy_astar", bound_slack=0.0)
    return OptimalPlanner(search=search)


_SLOW = pytest.mark.slow
GROWTH = [pytest.param(s, n, "strip", marks=[_SLOW] if n >= 100 else [])
          for n in (25, 100, 300, 1000) for s in ("main", "full_graph", "lazy_astar")
          if not (n >= 1000 and s != "lazy_astar")]  # the whole graph at 1,000 covers: tools/scaling.py
# squares of the same density (tools/scaling.py's optimal_square): the route passes only some covers
GROWTH += [pytest.param(s, n, "square", marks=[_SLOW]) for n in (1000, 3000, 10_000)
           for s in ("lazy_unbounded", "lazy_astar") if not (n > 3000 and s == "lazy_unbounded")]


@pytest.mark.parametrize("search, n, family", GROWTH)
def test_bench_optimal_growth(benchmark, search, n, family):
    from scaling import make_world

    world = make_world(n, family)
    planner = _planner(search)
    res = benchmark.pedantic(planner.plan, args=(world, 0, 600.0), rounds=3 if n >= 300 else 5, iterations=1)
    assert res.status == "success"
    assert judge(world, res)[0] == "success"
    # every search finds the same optimum: checked against the lazy one
    if search != "lazy_astar":
        lazy = OptimalPlanner(search="lazy_astar").plan(world, 0, 600.0)
        assert lazy.trace["optimal_length"] == pytest.approx(res.trace["optimal_length"], rel=1e-9)
    benchmark.extra_info["covers"] = n
    benchmark.extra_info["family"] = family
    benchmark.extra_info["optimal_length"] = res.trace["optimal_length"]
