"""Timing of the unreachability proof on dense walled-off worlds of 400 covers (target <= 50 ms CPU).

Side by side, in one run (CPU time):

    python -m pytest tests/benchmarks/test_bench_freespace.py --benchmark-enable \\
        --benchmark-timer time.process_time --benchmark-group-by param:world -q

- ``proof``: :func:`bench.freespace.prove`, the whole verdict;
- ``optimal``: the optimal planner as shipped (the proof at the top of ``plan()``);
- ``search``: the optimal planner's search alone (``prove_unreachable = False``), the cost of
  "unreachable" without the proof (the lazy A* search here, at 400 covers);
- ``main``: ``planners/optimal.py`` as committed on the ``main`` branch (``git show``), imported
  under another name: the before of this change (skipped where git or main is not at hand). Until
  the lazy search was merged that was the full graph, 13-15 s per world.

``test_bench_proof_overhead_on_sparse_worlds`` times what the proof costs the planner on sparse
reachable worlds of 1,000 and 10,000 covers, where it proves nothing (``main``: main's
``bench/freespace.py``); ``test_bench_proof_overrun_past_its_deadline`` how far past its deadline
the proof returns on a dense 10,000-cover world.

The default run (``--benchmark-disable``) checks each world's verdict once and skips the
multi-second ``search`` and ``main`` variants and the 10,000-cover world.
"""

from __future__ import annotations

import functools
import importlib.util
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from bench import freespace
from bench.generate import generate_worlds
from bench.world import parse_world
from planners.optimal import OptimalPlanner

ROOT = Path(__file__).resolve().parents[2]
WORLDS = ["random400_s7_0", "random400_s7_1", "random400_s7_2"]


@functools.cache
def _docs() -> tuple[dict, ...]:
    # The generator's random kind with 400 covers on its 50 x 40 box: every draw walls the goal off.
    return tuple(generate_worlds("random", len(WORLDS), 7, checker=None, obstacles=400))


def _main_optimal(tmp_path_factory):
    try:
        src = subprocess.run(["git", "show", "main:planners/optimal.py"], cwd=ROOT, capture_output=True,
                             text=True, check=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        pytest.skip("main's planners/optimal.py is not at hand (git show main:... failed)")
    path = tmp_path_factory.mktemp("main") / "optimal_main.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("optimal_main", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["optimal_main"] = mod
    spec.loader.exec_module(mod)
    return mod.OptimalPlanner


@pytest.mark.parametrize("world", WORLDS)
@pytest.mark.parametrize("variant", ["proof", "optimal", "search", "main"])
def test_bench_unreachable(benchmark, tmp_path_factory, world, variant):
    w = parse_world(_docs()[WORLDS.index(world)])
    if variant in ("search", "main") and benchmark.disabled:
        pytest.skip("seconds per plan: timed only with --benchmark-enable")
    if variant == "proof":
        res = benchmark(freespace.prove, w)
        assert res.reachable is False and res.by == "inscribed"
        benchmark.extra_info["rounds"] = res.rounds
        return
    cls = _main_optimal(tmp_path_factory) if variant == "main" else OptimalPlanner
    planner = cls()
    if variant == "search":
        planner.prove_unreachable = False
    run = (lambda: planner.plan(w, 0, 120.0))
    rounds = 1 if benchmark.disabled else 3 if variant in ("search", "main") else 9
    res = benchmark.pedantic(run, rounds=rounds, iterations=1)
    assert res.status == "no_solution" and res.proved
    benchmark.extra_info["covers"] = len(w.covers)


def _main_freespace(tmp_path_factory):
    """``bench/freespace.py`` as committed on ``main``, imported under another name."""
    try:
        src = subprocess.run(["git", "show", "main:bench/freespace.py"], cwd=ROOT, capture_output=True,
                             text=True, check=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        pytest.skip("main's bench/freespace.py is not at hand (git show main:... failed)")
    path = tmp_path_factory.mktemp("main") / "freespace_main.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("freespace_main", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["freespace_main"] = mod
    spec.loader.exec_module(mod)
    return mod


@functools.cache
def _sparse(covers: int):
    return parse_world(generate_worlds("random", 1, 3, checker=None, obstacles=covers,
                                       size=(50 * covers / 25, 40))[0])


@pytest.mark.parametrize("world", ["sparse1000", "sparse10000"])
@pytest.mark.parametrize("variant", ["proof", "main"])
def test_bench_proof_overhead_on_sparse_worlds(benchmark, tmp_path_factory, world, variant):
    """What the proof at the top of ``OptimalPlanner.plan()`` costs where it cannot help: random
    worlds at the density of the suite's medium level (25 covers per 50 x 40), the box stretched;
    ``main``: main's ``bench/freespace.py``, the before of this change."""
    covers = int(world.removeprefix("sparse"))
    if (covers > 1000 or variant == "main") and benchmark.disabled:
        pytest.skip("timed only with --benchmark-enable")
    w = _sparse(covers)
    mod = _main_freespace(tmp_path_factory) if variant == "main" else freespace
    res = benchmark(mod.prove, w, None, freespace.MAX_ROUNDS, True)
    assert res.reachable is None and res.by == "not separated"
    benchmark.extra_info["covers"] = covers


def _dense_walled_off(covers: int):
    """The random kind's 400-per-50x40 density on a box ``covers / 400`` times its area (bodies of
    the kind's sizes, the generator's draws, start and goal kept clear): the goal is walled off."""
    rng = np.random.default_rng(0)
    W, H = 50.0 * math.sqrt(covers / 400), 40.0 * math.sqrt(covers / 400)
    s, g = (2.5, H / 2), (W - 2.5, H / 2)
    obstacles = []
    while len(obstacles) < covers:
        c = rng.uniform((0.0, 0.0), (W, H))
        a = rng.uniform(0.5, 2.5)
        if min(math.dist(c, s), math.dist(c, g)) < a + 0.5 + 1.2:
            continue
        obstacles.append({"ellipse": {"center": [float(c[0]), float(c[1])],
                                      "semi_axes": [float(a), float(a * rng.uniform(0.2, 1.0))],
                                      "angle": float(rng.uniform(0.0, math.pi))}})
    return parse_world({"format": "navbench-world/1", "name": f"dense{covers}", "bounds": [0.0, 0.0, W, H],
                        "start": list(s), "goal": list(g), "goal_radius": 0.5, "robot_radius": 0.3,
                        "safety": 0.5, "obstacles": obstacles})


@pytest.mark.parametrize("world", ["dense10000"])
@pytest.mark.parametrize("budget", [0.05, 0.2])
def test_bench_proof_overrun_past_its_deadline(benchmark, world, budget):
    """How far past ``deadline = start + budget`` the proof returns on a dense walled-off world of
    10,000 covers, whose whole proof takes about 1 s: ``extra_info["overrun_s"]`` (wall) is the
    longest of the rounds; the answer is undecided, never a guess."""
    if benchmark.disabled:
        pytest.skip("a 10,000-cover world: timed only with --benchmark-enable")
    w = _dense_walled_off(int(world.removeprefix("dense")))
    overruns = []

    def run():
        t0 = time.perf_counter()
        res = freespace.prove(w, None, freespace.MAX_ROUNDS, True, deadline=t0 + budget)
        overruns.append(time.perf_counter() - t0 - budget)
        return res

    res = benchmark.pedantic(run, rounds=5, iterations=1)
    assert res.reachable is None and res.by == "deadline", res
    benchmark.extra_info["overrun_s"] = max(overruns)
    benchmark.extra_info["overrun_median_s"] = sorted(overruns)[len(overruns) // 2]
