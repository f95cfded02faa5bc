"""The planner contract the harness relies on, as checks a planner author can run on a planner.

``check_planner(name)`` plans on every bundled world (or the given ones) and returns the list of
:class:`Finding` s, empty when the planner conforms; ``bench check-planner NAME`` prints one line
per finding and exits 1. ``tests/test_conformance.py`` runs the same checks on the built-ins.

The checks, per world (a planner that passes them is one the harness can judge fairly):

- protocol: the class declares ``name``, ``description``, ``stochastic``, ``defaults`` and
  ``version`` of the right types (:class:`bench.planner.Planner`), and builds from its defaults;
- result: ``plan()`` returns a :class:`~bench.planner.PlanResult` with a known status and an
  (N, 2) or (N, 3) path of at least one point, without raising; the harness's judge
  (:func:`bench.metrics.judge`) does not call it an error;
- start: the path starts at the world's start;
- collision: an independent check (shapely polygons inscribed in the covers, sharing no code
  with ``bench.geometry``) finds no entry into a cover nor a point outside the bounds, whatever
  status the planner claims, and the judge does not call it a collision;
- goal: a run judged a success ends inside the goal radius;
- unreachable: on a world whose goal is known to be unreachable (``"expected": "no_solution"``)
  the run is not a success;
- determinism: the same seed gives the same status and the identical path a second time; two runs
  that differ where a trace says the clock stopped it (``"reproducible": false``) are run again
  with :data:`RETRY_BUDGET_FACTOR` times the budget, and those two must agree.

Budgets: a planner with an ``iterations`` parameter (the OMPL ones) runs iteration-terminated
(:data:`ITERATIONS`, within :data:`ITERATION_BUDGET` seconds), as ``bench run --budget-iterations``
does, because an anytime run stopped by the clock cannot repeat itself; any other stochastic
planner gets :data:`BUDGET`, a deterministic one :data:`DETERMINISTIC_BUDGET` (it ends by itself).
The planner runs in this process: a planner that never returns stops the check (the harness,
unlike this, runs each plan in a worker it can kill).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bench import metrics
from bench.planner import STATUSES, PlanResult
from bench.world import World, load_world, world_files

__all__ = ["BUDGET", "CHECKS", "DETERMINISTIC_BUDGET", "ITERATIONS", "ITERATION_BUDGET", "SEED", "Finding",
           "bundled_worlds", "check_planner", "check_world", "independent_collision", "run_settings"]

CHECKS = ("protocol", "result", "start", "collision", "goal", "unreachable", "determinism")
SEED = 7
BUDGET = 0.25  # seconds: enough for the built-in sampling planners to find a first path here
ITERATIONS, ITERATION_BUDGET = 300, 5.0
DETERMINISTIC_BUDGET = 5.0
# The start and the goal are compared exactly up to rounding: 1e-9 on a world of diagonal 50
# (the bundled worlds' order), relative to the world's size so that any scale judges alike.
EXACT_RTOL = 2e-11
# An independent cover is the cover shrunk by this share of its smaller semi-axis, drawn as a
# POLYGON_SIDES-gon inscribed in it: a path that crosses it has entered the cover by more than
# rounding, and a path that grazes the cover (a tangent) does not.
SHRINK, POLYGON_SIDES = 1e-4, 720

_PROTOCOL = (("name", str), ("description", str), ("stochastic", bool), ("version", str))


RETRY_BUDGET_FACTOR = 10  # the determinism check's second try, for runs the clock stopped


def _reproducible(result: PlanResult) -> bool:
    """Whether the planner's trace does not say that the clock stopped the run."""
    return (result.trace or {}).get("reproducible", True) is not False


@dataclass(frozen=True)
class Finding:
    """One failed check: which planner, on which world, which check (one of CHECKS), and why."""

    planner: str
    world: str
    check: str
    message: str

    def __str__(self) -> str:
        return f"{self.planner} on {self.world}: {self.check}: {self.message}"


def bundled_worlds(root: Path | None = None) -> list[Path]:
    """The worlds the contract runs on: worlds/*.json and worlds/classic/ of the checkout (the
    world files are not part of an installed wheel: pass your own to :func:`check_planner`)."""
    root = root or Path(__file__).resolve().parents[1] / "worlds"
    if not root.is_dir():
        return []
    return world_files([p for p in sorted(root.glob("*.json")) if p.name != "schema.json"]
                       + ([root / "classic"] if (root / "classic").is_dir() else []))


def independent_collision(world: World, path: np.ndarray) -> str | None:
    """The id of a cover the polyline enters, "bounds" if it leaves the bounds, else None: a
    check that shares no code with bench.geometry's segment test (shapely polygons)."""
    import shapely

    line = shapely.LineString(path[:, :2]) if len(path) > 1 else shapely.Point(path[0, :2])
    phi = np.linspace(0, 2 * np.pi, POLYGON_SIDES, endpoint=False)
    s = 1.0 - SHRINK
    for o in world.obstacles:
        (cx, cy), (a, b), ang = o.cover_center, o.cover_semi_axes, o.cover_angle
        lx, ly = a * s * np.cos(phi), b * s * np.sin(phi)
        poly = shapely.Polygon(np.c_[cx + lx * math.cos(ang) - ly * math.sin(ang),
                                     cy + lx * math.sin(ang) + ly * math.cos(ang)])
        if line.intersects(poly) and not line.touches(poly):
            return o.id
    x0, y0, x1, y1 = world.bounds
    margin = metrics.collision_tol(world)
    if not shapely.box(x0 - margin, y0 - margin, x1 + margin, y1 + margin).covers(line):
        return "bounds"
    return None


def _protocol_problems(cls: type) -> list[str]:
    problems = []
    for attr, kind in _PROTOCOL:
        value = getattr(cls, attr, None)
        if not isinstance(value, kind):
            problems.append(f"class attribute {attr!r} must be a {kind.__name__}, got {value!r}")
    defaults = getattr(cls, "defaults", None)
    if not (hasattr(defaults, "keys") and all(isinstance(k, str) for k in defaults)):
        problems.append(f"class attribute 'defaults' must map parameter names to values, got {defaults!r}")
    if not callable(getattr(cls, "plan", None)):
        problems.append("the class has no plan(world, seed, budget) method")
    return problems


def run_settings(cls: type) -> tuple[dict | None, float]:
    """The parameter overrides and the budget (seconds) the contract runs ``cls`` with."""
    defaults = getattr(cls, "defaults", {}) or {}
    if "iterations" in defaults:
        return {"iterations": ITERATIONS}, ITERATION_BUDGET
    return None, BUDGET if getattr(cls, "stochastic", False) else DETERMINISTIC_BUDGET


def check_world(name: str, world: World, registry=None, seed: int = SEED) -> list[Finding]:
    """The contract's checks of planner ``name`` on one world; [] when it conforms."""
    from bench.registry import default_registry

    registry = registry or default_registry()
    found: list[Finding] = []

    def fail(check: str, message: str) -> list[Finding]:
        found.append(Finding(name, world.name, check, message))
        return found

    cls = registry.get(name)
    for problem in _protocol_problems(cls):
        fail("protocol", problem)
    params, budget = run_settings(cls)

    def plan_once(budget: float = budget) -> PlanResult | str:
        try:
            planner = registry.create(name, world, params)
        except Exception as e:  # noqa: BLE001 - a plugin's bug is a finding, not a crash of the check
            return f"cannot be built from its defaults: {type(e).__name__}: {e}"
        try:
            result = planner.plan(world, seed=seed, budget=budget)
        except Exception as e:  # noqa: BLE001
            return f"plan() raised {type(e).__name__}: {e}"
        if not isinstance(result, PlanResult):
            return f"plan() returned {type(result).__name__}, not a bench.planner.PlanResult"
        return result

    first = plan_once()
    if isinstance(first, str):
        return fail("protocol" if first.startswith("cannot be built") else "result", first)
    if first.status not in STATUSES:  # PlanResult refuses it, unless built around its checks
        return fail("result", f"unknown status {first.status!r}")
    path = np.asarray(first.path, dtype=float)
    status, message = metrics.judge(world, first)
    if status == "error":
        return fail("result", f"judged an error: {message}")
    if path.ndim != 2 or path.shape[1] not in (2, 3) or len(path) < 1:
        return fail("result", f"the path must be (N, 2) or (N, 3) with N >= 1, got shape {path.shape}")
    tol = EXACT_RTOL * world.scale
    if math.dist(path[0, :2], world.start[:2]) > tol:
        fail("start", f"the path starts at ({path[0, 0]:.6g}, {path[0, 1]:.6g}), not at the start "
                      f"({world.start[0]:.6g}, {world.start[1]:.6g})")
    hit = independent_collision(world, path)
    if hit is not None:
        fail("collision", f"the path {'leaves the bounds' if hit == 'bounds' else f'enters the cover of {hit!r}'} "
                          f"(claimed {first.status})")
    elif status == "collision":
        fail("collision", message)
    if status == "success" and math.dist(path[-1, :2], world.goal) > world.goal_radius + tol:
        fail("goal", f"judged a success but ends {math.dist(path[-1, :2], world.goal):.6g} from the goal "
                     f"(goal_radius {world.goal_radius:g})")
    if world.expected == "no_solution" and status == "success":
        fail("unreachable", "claims to reach a goal that is known to be unreachable")
    second = plan_once()
    if isinstance(second, str):
        return fail("determinism", f"second run with the same seed: {second}")

    def same(a: PlanResult, b: PlanResult) -> bool:
        pa, pb = np.asarray(a.path, dtype=float), np.asarray(b.path, dtype=float)
        return a.status == b.status and pa.shape == pb.shape and np.array_equal(pa, pb)

    if not same(first, second) and not (_reproducible(first) and _reproducible(second)):
        # A run its planner says the clock stopped (trace "reproducible": False, e.g. a loaded
        # machine made it reach its CPU budget before its iteration count) need not repeat
        # itself: both runs again with RETRY_BUDGET_FACTOR times the budget, to compare those.
        budget_retry = budget * RETRY_BUDGET_FACTOR
        first, second = plan_once(budget_retry), plan_once(budget_retry)
        for run in (first, second):
            if isinstance(run, str):
                return fail("determinism", f"run with the same seed and a {budget_retry:g} s budget: {run}")
        if not same(first, second):
            stopped = "" if _reproducible(first) and _reproducible(second) else (
                f"; its trace says the clock stopped a run of {budget_retry:g} s ('reproducible': false)")
            return fail("determinism", f"same seed, different {'status' if first.status != second.status else 'path'}"
                                       f" with the budget {budget_retry:g} s too{stopped}")
        return found
    again = np.asarray(second.path, dtype=float)
    if second.status != first.status:
        fail("determinism", f"same seed, different status: {first.status} then {second.status}")
    elif again.shape != path.shape or not np.array_equal(again, path):
        fail("determinism", "same seed, different path "
                            f"({len(path)} then {len(again)} points)")
    return found


def check_planner(name: str, worlds: Iterable[str | Path | World] | None = None, registry=None,
                  seed: int = SEED) -> list[Finding]:
    """Every check of the contract, for planner ``name`` on ``worlds`` (world files, folders of
    them, or World values; default: :func:`bundled_worlds`). Returns the findings, [] when the
    planner conforms. Raises UnknownPlanner / PlannerLoadError for a name that cannot be used,
    WorldError for a bad world file, ValueError when there is no world to check on."""
    from bench.registry import default_registry

    registry = registry or default_registry()
    registry.get(name)  # an unknown or broken planner is the caller's error, not a finding
    if worlds is None:
        items: list[str | Path | World] = list(bundled_worlds())
    else:
        items = list(worlds)
    loaded: list[World] = []
    for w in items:
        loaded += [w] if isinstance(w, World) else [load_world(p) for p in world_files([w])]
    if not loaded:
        raise ValueError("no world to check the planner on: pass world files")
    return [f for w in loaded for f in check_world(name, w, registry, seed)]
