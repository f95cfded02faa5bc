"""OMPL's sampling-based planners as navbench planners: RRT*, PRM, any ompl.geometric planner by
name (``ompl:<Planner>``), and RRT* for a Dubins car.

Each plan() builds the problem through the ``ompl`` 2.x Python bindings: a 2D real-vector
state space with the world's bounds (or OMPL's Dubins state space), a validity checker on
the covers, an exact motion validator (a segment, or every chord of a Dubins curve, tested
against every cover ellipse: no resolution, so no thin cover is missed), the path-length
objective, the time budget and the seed. The solve runs in a child process seeded before
OMPL draws a random number (see :mod:`planners._ompl_worker`). The budget is counted in
CPU seconds of that single-threaded solve (wall seconds on an idle machine), so a busy
machine does not cut a run short; ``planning_time`` is still the wall time.

Goal: the goal disk (every state within goal_radius of the goal point), as the harness
judges success and as ``optimal`` measures the optimum; PRM and PRM* aim at the goal point
(see ``_ompl_worker.THREADED_PLANNERS``). Status: an exact OMPL solution is a success; an
approximate one is ``no_solution`` with its path returned; a crash of the solve is
``error`` and a solve that overruns its budget badly is killed and reported as ``timeout``.
A solve that stops evaluating its termination condition, or runs on after it said stop (OMPL's
AORRTC does), is killed soon after its budget, a ``timeout`` whose message says so; a solution
path that does not begin at the start (AORRTC's one-point path at the goal) is ``no_solution``
(``error`` if OMPL called it exact), the start alone as the path and OMPL's path in the trace.

Budget: one semantics for every planner, as OMPL's own benchmarks use it. The budget is CPU
seconds of the single-threaded solve, and an anytime planner (RRT*, PRM, BIT*, every
``ompl:<Planner>``) uses all of it: the termination condition is a Python callable evaluated
once per planner iteration that compares ``time.process_time()`` of the child process with the
budget (OMPL's ``timedPlannerTerminationCondition`` counts wall seconds, which a busy machine
would shorten). A first-solution planner (RRTConnect, RRT, KPIECE1, ...) or FMT (a fixed number
of samples) stops by itself earlier, and says so.

Reproducibility is recorded, not bought by stopping early: the seed fixes OMPL's random stream,
so a run that stops for a reason that does not depend on the clock gives the same path every
time (a first-solution planner, or any planner run with an explicit ``iterations`` limit that it
reaches before the budget: ``--budget-iterations N`` on ``bench run`` sets it on every OMPL
planner). A run stopped by the clock returns what it had after however many iterations the
machine managed. The trace says which case a run was (``stopped_by``: time, iterations or
planner; ``reproducible``), and a failure message says how the run stopped and after how long.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from bench import geometry, metrics
from bench.planner import ParamError, PlanResult, resolve_params
from bench.registry import UnknownPlanner
from bench.world import World
from planners import _ompl_worker as worker

__all__ = [
    "DubinsRRTstarPlanner",
    "OMPLPlanner",
    "PRMPlanner",
    "RRTstarPlanner",
    "available_planners",
    "geometric_planner",
]

VERSION = "1"
# The roadmap planners (worker.THREADED_PLANNERS): 2 since their roadmap stops growing by the
# query's cost timed on the machine, not by a fixed cost per milestone (a larger roadmap in the
# same budget: a stored run of version 1 is not the same run); 3 since that timing is scaled by
# the roadmap's edges instead of n log n and the query costs less (another roadmap again).
ROADMAP_VERSION = "3"
_DESCRIPTIONS = {
    "RRTstar": "RRT* (Karaman & Frazzoli 2011), asymptotically optimal",
    "InformedRRTstar": "Informed RRT* (Gammell et al. 2014): RRT* sampling the ellipse of improvement",
    "SORRTstar": "Sorted Informed RRT*",
    "BITstar": "Batch Informed Trees (Gammell et al. 2015)",
    "AORRTC": "Asymptotically optimal RRT-Connect",
    "PRM": "Probabilistic roadmap (Kavraki et al. 1996)",
    "PRMstar": "PRM* (Karaman & Frazzoli 2011), asymptotically optimal roadmap",
    "FMT": "Fast Marching Tree (Janson et al. 2015)",
    "BFMT": "Bidirectional Fast Marching Tree",
    "RRT": "RRT (LaValle 1998), first solution",
    "RRTConnect": "RRT-Connect (Kuffner & LaValle 2000), first solution",
    "KPIECE1": "KPIECE (Sucan & Kavraki 2009), first solution",
    "BKPIECE1": "Bidirectional KPIECE, first solution",
    "LBKPIECE1": "Lazy bidirectional KPIECE, first solution",
}


def available_planners() -> list[str]:
    """The OMPL geometric planners these bindings expose, usable as ``ompl:<name>``."""
    return worker.geometric_planner_names()


def _check_budget(budget: float) -> str | None:
    if not (isinstance(budget, (int, float)) and math.isfinite(budget) and budget > 0):
        return f"budget must be a positive number of seconds, got {budget!r}"
    return None


class OMPLPlanner:
    """Base of the OMPL planners: one OMPL geometric planner on the world's real-vector plane.

    Parameters:
        simplify: run OMPL's PathSimplifier on the solution (it gets its own time budget).
        iterations: 0 (the default): the budget alone stops the run. N > 0: stop after N
            planner iterations (termination-condition checks, one per iteration of RRT*,
            BIT*, ...; PRM's roadmap phases count theirs) or at the budget, whichever comes
            first: an iteration-terminated run is bit-identical for a seed.
    """

    name: ClassVar[str] = "ompl"
    description: ClassVar[str] = "an OMPL geometric planner"
    stochastic: ClassVar[bool] = True
    version: ClassVar[str] = VERSION
    ompl_planner: ClassVar[str] = "RRTstar"
    space: ClassVar[str] = "R2"
    defaults: ClassVar[Mapping[str, Any]] = {"simplify": False, "iterations": 0}
    ranges: ClassVar[Mapping[str, Any]] = {"iterations": (0, None)}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "version" not in cls.__dict__:  # the roadmap planners by one rule, named or ompl:NAME
            cls.version = ROADMAP_VERSION if cls.ompl_planner in worker.THREADED_PLANNERS else VERSION

    def __init__(self, **params: Any) -> None:
        self.params = resolve_params(self.name, self.defaults, params)
        if not self.params["iterations"] >= 0:
            raise ParamError(f"{self.name}.iterations: expected 0 (the budget alone) or a positive "
                             f"number of iterations, got {self.params['iterations']}")

    def _job(self, world: World, seed: int, budget: float) -> dict:
        covers = [(o.cover_center[0], o.cover_center[1], o.cover_semi_axes[0], o.cover_semi_axes[1],
                   o.cover_angle) for o in world.obstacles]
        return worker.make_job(
            planner=self.ompl_planner, space=self.space, bounds=world.bounds, start=world.start,
            goal=world.goal, goal_radius=world.goal_radius,
            goal_tol=metrics.GOAL_RTOL * world.scale,  # the harness's in_goal test
            covers=covers, seed=seed, budget=budget,
            iterations=self.params["iterations"],
            simplify=self.params["simplify"],
            turning_radius=self.params.get("turning_radius", 1.0),
            curve_step=self.params.get("curve_step", 0.1),
            check_step=self.params.get("check_step", 0.5),
        )

    def plan(self, world: World, seed: int, budget: float = 1.0) -> PlanResult:
        """Solve in a seeded child process; success only for an exact OMPL solution."""
        t0 = time.perf_counter()
        start = np.array([world.start[:3] if self.space == "dubins" else world.start[:2]], dtype=float)
        base_trace = {"ompl_planner": self.ompl_planner, "space": self.space,
                      "simplified": False, "exact": False, "progress": []}
        bad = _check_budget(budget)
        if bad:
            return PlanResult(start, "error", 0.0, base_trace, bad)
        job = self._job(world, seed, float(budget))
        try:
            r = worker.run_job(job)
        except worker.ChildFailure as e:
            return PlanResult(start, e.kind, time.perf_counter() - t0, base_trace, str(e))
        if "error" in r:
            return PlanResult(start, "error", time.perf_counter() - t0, base_trace,
                              f"OMPL {self.ompl_planner}: {r['error']}")
        path = np.asarray(r["path"], dtype=float)
        planning_time = r["setup_time"] + r["solve_time"] + r["simplify_time"]
        reproducible = r["stopped_by"] != "time"
        trace = {
            "ompl_planner": self.ompl_planner,
            "space": self.space,
            "exact": r["exact"],
            "approximate": r["approximate"],
            "progress": r["progress"],
            "simplified": r["simplified"],
            "ompl_status": r["ompl_status"],
            "ompl_cost": r["ompl_cost"],
            "ompl_seed": job["ompl_seed"],
            "iterations": r["iterations"],
            "stopped_by": r["stopped_by"],
            "reproducible": reproducible,
            "motion_checks": r["motion_checks"],
            "state_checks": r["state_checks"],
            "solve_time": r["solve_time"],
            "solve_cpu_time": r["solve_cpu_time"],
            "budget_clock": "cpu",
            "simplify_time": r["simplify_time"],
            "cpu_time": r["cpu_time"],
            "process": r["process"],
            "process_overhead": max(0.0, r["wall_time"] - planning_time),
            "cover_margin": r["cover_margin"],
            "goal": r["goal"],
            "settings": dict(self.params),
        }
        if "roadmap" in r:
            trace["roadmap"] = r["roadmap"]
        trace.update(self._extra_trace())
        # The motion validator is exact; a path that still enters a cover is a bug here, and is
        # reported as one rather than passed on as a planner result.
        hit = geometry.first_collision(path, world.covers, tol=0.0) if len(world.covers) else None
        if hit is not None:
            oid = world.obstacles[hit.cover].id
            return PlanResult(path, "error", planning_time, trace,
                              f"internal error: the OMPL path enters the cover of {oid!r} at "
                              f"({hit.point[0]:.4g}, {hit.point[1]:.4g}) despite the motion validator")
        how = _how_stopped(r, budget, self.params["iterations"])
        if math.dist(path[0, :2], world.start[:2]) > metrics.start_tol(world):
            return self._not_from_the_start(world, path, start, r, planning_time, trace, how)
        if r["exact"]:
            return PlanResult(path, "success", planning_time, trace)
        if r["approximate"]:
            msg = (f"OMPL {self.ompl_planner} found only an approximate solution (ends "
                   f"{r['goal_distance']:.3g} from the goal); {how}")
        else:
            msg = f"OMPL {self.ompl_planner} found no path; {how}"
        # A sampling planner that finds nothing proves nothing: no_solution with proved=False.
        return PlanResult(path, "no_solution", planning_time, trace, msg)

    def _extra_trace(self) -> dict:
        return {}

    def _not_from_the_start(self, world: World, path: np.ndarray, start: np.ndarray, r: Mapping[str, Any],
                            planning_time: float, trace: dict, how: str) -> PlanResult:
        """OMPL's solution path does not begin at the start state (AORRTC's approximate solution
        when it finds none: one state of its goal tree, at the goal). Said so, with OMPL's path
        in the trace and the start alone as the run's path: it is no path from the start."""
        trace.update(ompl_path_points=len(path), ompl_path_first=path[0].tolist())
        if len(path) == 1 and metrics.in_goal(world, path[0]):
            what = f"OMPL's {self.ompl_planner} returned a one-point path at the goal (no path from the start)"
        else:
            what = (f"OMPL's {self.ompl_planner} returned a path of {len(path)} points that does not begin "
                    f"at the start (it begins at ({path[0, 0]:.4g}, {path[0, 1]:.4g}))")
        if r["exact"]:  # OMPL called it exact: a planner bug, not a result
            return PlanResult(start, "error", planning_time, trace, f"{what}, and called it an exact solution; {how}")
        return PlanResult(start, "no_solution", planning_time, trace, f"{what}; {how}")


class RRTstarPlanner(OMPLPlanner):
    """RRT* with OMPL's default settings, using the whole budget (or ``iterations``)."""

    name = "ompl_rrtstar"
    description = "OMPL RRT*, exact cover checks, path length, the whole budget"
    ompl_planner = "RRTstar"


class PRMPlanner(OMPLPlanner):
    """PRM with OMPL's default settings, its roadmap grown reproducibly (see _ompl_worker)."""

    name = "ompl_prm"
    description = "OMPL PRM roadmap, exact cover checks, shortest roadmap path, the whole budget"
    ompl_planner = "PRM"


class DubinsRRTstarPlanner(OMPLPlanner):
    """RRT* on OMPL's Dubins state space: forward-only paths of bounded curvature.

    Parameters (besides simplify, iterations):
        turning_radius: the car's minimum turning radius, world units.
        curve_step: arc length between output points along each Dubins curve.
        check_step: arc length between the points at which a motion is checked. Chords are
            tested exactly against covers grown by the sagittas of both steps,
            r (1 - cos(step / 2r)) each (0.032 for r = 1), so the true curve and the output
            polyline both stay out of the covers; the trace gives it as ``cover_margin``.

    The goal is the goal disk, any heading: OMPL's GoalSampleableRegion with the distance
    to the goal point as distanceGoal and goal_radius as its threshold; goal samples are
    uniform in the disk with a uniform heading. The start heading is world.start[2].
    The path is N x 3 (x, y, heading).
    """

    name = "ompl_rrtstar_dubins"
    description = "OMPL RRT* on the Dubins state space (forward, bounded curvature), goal disk"
    ompl_planner = "RRTstar"
    space = "dubins"
    defaults: ClassVar[Mapping[str, Any]] = {"simplify": False, "iterations": 0, "turning_radius": 1.0,
                                            "curve_step": 0.1, "check_step": 0.5}
    ranges: ClassVar[Mapping[str, Any]] = {"iterations": (0, None), "turning_radius": (0.0, None),
                                          "curve_step": (0.0, None), "check_step": (0.0, None)}

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        for key in ("turning_radius", "curve_step", "check_step"):
            if not self.params[key] > 0:
                raise ParamError(f"{self.name}.{key}: expected a positive number, got {self.params[key]}")

    def _extra_trace(self) -> dict:
        return {"turning_radius": self.params["turning_radius"]}


def _how_stopped(r: Mapping[str, Any], budget: float, limit: int = 0) -> str:
    """How a solve actually ended, and after how long: the clause of a failure message."""
    cpu, n = r["solve_cpu_time"], r["iterations"]
    if r["stopped_by"] == "iterations":
        # (a planner may evaluate the condition again after it said stop: AORRTC's outer loop does)
        return f"stopped by its limit of {limit or n:,} iterations after {cpu:.3g} s CPU of the {budget:g} s budget"
    if r["stopped_by"] == "time":
        return f"stopped by the {budget:g} s CPU budget after {n:,} iterations"
    return f"the planner stopped by itself after {cpu:.3g} s CPU of the {budget:g} s budget ({n:,} iterations)"


def geometric_planner(planner: str) -> type[OMPLPlanner]:
    """Any OMPL geometric planner by name, with OMPL's default settings (ompl:RRTConnect, ...)."""
    names = available_planners()
    if planner not in names:
        raise UnknownPlanner(f"unknown OMPL planner {planner!r}; available: ompl:" + ", ompl:".join(names))
    doc = _DESCRIPTIONS.get(planner, f"OMPL {planner}")
    return type(f"OMPL_{planner}", (OMPLPlanner,), {
        "__doc__": f"OMPL {planner} with its default settings.",
        "__module__": __name__,
        "name": f"ompl:{planner}",
        "description": f"{doc}; exact cover checks, path length objective",
        "ompl_planner": planner,
    })
