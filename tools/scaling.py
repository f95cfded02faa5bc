"""How planning cost grows with the number of obstacles: each planner on random worlds of 10 to 10^4.

    python tools/scaling.py [--sizes 10 100 1000 10000] [--budget 2] [--jobs 2] [--out reports/scaling]
        [--optimal-sizes 10 30 100 300 1000 3000 10000] [--optimal-budget 300] [--full-graph-max 1000]

Worlds come from :mod:`bench.generate` (kind ``random``, seed 1, no reachability check: the
exact check itself would be the slowest planner at 10^4). The world is a strip 40 high and
``4 n`` long (at least 40), so obstacles keep their size (the generator scales them with the
shorter side) and their density stays that of a sparse field (one per 160 square units) while
their number grows; start and goal sit at the strip's two ends, so a route is about 4 n long.
In a strip the exact planner's A* must open nearly every cover (the route runs past all of
them), its worst case; ``optimal_square`` runs the same search on squares of the same density
(side sqrt(160 n), the random kind's obstacles at the same size, start and goal at the middles of
two opposite sides), where a route is about sqrt(160 n) long and the search opens only the covers
near it.

Each run goes through the harness's local executor (a hard time limit per run, CPU time around
``plan()`` only). Three costs are fitted, as log-log least-squares slopes over n >= 100:

* ``cpu_s``: CPU seconds per run (runs the planner did not stop at its budget);
* ``cpu_per_unit``: CPU seconds per unit of path actually travelled;
* ``cpu_per_step``: CPU seconds per step, a step read from the planner's trace
  (:data:`STEP_KEYS`: a simulated second of the dummy-target planner, a field evaluation, a
  sensor reading, an OMPL motion check). Constant (exponent ~0) or logarithmic growth is what
  a spatial index (shapely STRtree, scipy cKDTree) gives; an exponent near 1 means every step
  looks at every cover.

A run that the planner stopped at its budget still counts for the per-unit and per-step
costs. The exact optimum has no steps; it is timed on its own sizes (``--optimal-sizes``) with its
own budget and limit (``--optimal-budget``, ``--optimal-time-limit``), twice: ``optimal`` is the
lazy A* search (``search=lazy_astar``), ``optimal_full_graph`` the previous whole-graph method
(``search=full_graph``, up to ``--full-graph-max`` covers), side by side in one run. The OMPL
planners run to their whole budget (issue 13), so their CPU per run is the budget, not a cost
that grows with n: no per-run exponent is fitted or drawn for them (``exponents.csv`` says so in
its ``note``); their per-unit and per-step costs still are. A run killed at the hard time limit is a result: it is written with its
status, and the fits use only the sizes below it. Writes ``scaling.csv``, ``scaling.png``, ``scaling.svg``
and ``exponents.csv`` under ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench import geometry
from bench.generate import CLEARANCE_RADII, COMMON, EDGE_MARGIN, _random_ellipses, generate_world
from bench.harness import LocalExecutor, Task, time_limit_for
from bench.registry import Registry
from bench.world import parse_world, world_to_dict

PLANNERS = ("dummy_target", "potential_field", "tangent_bug", "optimal", "optimal_full_graph", "optimal_square",
            "ompl_rrtstar", "ompl_prm", "ompl_rrtstar_dubins")
SIZES = (10, 100, 1000, 10000)
OPTIMAL_SIZES = (10, 30, 100, 300, 1000, 3000, 10000)
# label -> (registered planner, parameter overrides, world family): the two searches of the exact
# planner on the strips, and the lazy one on squares of the same density
VARIANTS = {"optimal": ("optimal", {"search": "lazy_astar"}, "strip"),
            "optimal_full_graph": ("optimal", {"search": "full_graph"}, "strip"),
            "optimal_square": ("optimal", {"search": "lazy_astar"}, "square")}
RUNS_TO_BUDGET = ("ompl_rrtstar", "ompl_prm", "ompl_rrtstar_dubins")
HEIGHT = 40.0
LENGTH_PER_OBSTACLE = 4.0
AREA_PER_OBSTACLE = HEIGHT * LENGTH_PER_OBSTACLE  # the strips' density, kept by the squares
ROBOT_RADIUS, SAFETY = COMMON["robot_radius"], COMMON["safety"]  # the generator's defaults
SEED = 1
# What one step of each planner is, from its trace: its cost per step is CPU / steps.
STEP_KEYS = {"dummy_target": "sim_time", "potential_field": "field_evaluations",
             "tangent_bug": "sensor_readings", "ompl_rrtstar": "motion_checks", "ompl_prm": "motion_checks",
             "ompl_rrtstar_dubins": "motion_checks"}


def make_world(n: int, family: str = "strip", seed: int = SEED):
    """The scaling world of ``n`` obstacles: a 40-high strip (``strip``) or a square (``square``), both
    of one obstacle per AREA_PER_OBSTACLE square units, with the random kind's obstacles at the scale
    of its 40-high default."""
    if family == "strip":
        size = (max(HEIGHT, LENGTH_PER_OBSTACLE * n), HEIGHT)
        g = generate_world("random", seed, 0, checker=None, obstacles=n, size=size)
        doc = dict(g.doc, name=f"random_n{n}")
        return parse_world(doc, f"<scaling n={n}>")
    if family != "square":
        raise ValueError(f"unknown world family {family!r}")
    # The generator scales its obstacles with the world's shorter side, which would keep their
    # number per area but not their size; so the square's obstacles are drawn here with the random
    # kind's own sampler at scale 1 (semi-major 0.5-2.5, minor/major 0.2-1, uniform rotation).
    side = max(HEIGHT, math.sqrt(AREA_PER_OBSTACLE * n))
    rng = np.random.default_rng([seed, n])
    start, goal = (EDGE_MARGIN, side / 2), (side - EDGE_MARGIN, side / 2)
    bodies = _random_ellipses(rng, n, (0.0, 0.0, side, side), (0.5, 2.5), (0.2, 1.0), [start, goal],
                              SAFETY, CLEARANCE_RADII * ROBOT_RADIUS)
    doc = {"format": "navbench-world/1", "name": f"random_square_n{n}",
           "description": f"{n} random ellipses on a {side:.1f} square (tools/scaling.py, family square, seed {seed})",
           "bounds": [0.0, 0.0, side, side], "start": [start[0], start[1], 0.0], "goal": list(goal),
           "goal_radius": COMMON["goal_radius"], "robot_radius": ROBOT_RADIUS, "safety": SAFETY,
           "obstacles": [{"id": f"o{k}", "ellipse": {"center": [b[0], b[1]], "semi_axes": [b[2], b[3]], "angle": b[4]}}
                         for k, b in enumerate(bodies)]}
    return parse_world(doc, f"<scaling square n={n}>")


def slope(ns, ys) -> float | None:
    pts = [(math.log(n), math.log(y)) for n, y in zip(ns, ys, strict=True) if n >= 100 and y and y > 0]
    if len(pts) < 2:
        return None
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("--planners", nargs="+", default=list(PLANNERS))
    ap.add_argument("--budget", type=float, default=2.0, help="planning budget per run, seconds")
    ap.add_argument("--time-limit", type=float, default=20.0, help="hard limit per run, seconds")
    ap.add_argument("--optimal-sizes", type=int, nargs="+", default=list(OPTIMAL_SIZES))
    ap.add_argument("--optimal-budget", type=float, default=300.0, help="budget of the exact planner's runs")
    ap.add_argument("--optimal-time-limit", type=float, default=360.0)
    ap.add_argument("--full-graph-max", type=int, default=1000,
                    help="largest world the previous (whole-graph) search is run on")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "reports" / "scaling"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.monotonic()
    registry = Registry(entry_points=False)
    worlds = {}

    def sizes_of(p):
        if p == "optimal_full_graph":
            return [n for n in args.optimal_sizes if n <= args.full_graph_max]
        return args.optimal_sizes if p in VARIANTS else args.sizes

    def family_of(p):
        return VARIANTS[p][2] if p in VARIANTS else "strip"

    all_sizes = sorted({n for p in args.planners for n in sizes_of(p)})
    for fam, n in sorted({(family_of(p), n) for p in args.planners for n in sizes_of(p)}):
        t0 = time.perf_counter()
        worlds[fam, n] = make_world(n, fam)
        w = worlds[fam, n]
        print(f"world {fam} n={n}: {w.bounds[2]:g} x {w.bounds[3]:g}, "
              f"generated in {time.perf_counter() - t0:.2f} s", file=sys.stderr)
    tasks, meta = [], {}
    # the largest worlds first, so that the long runs overlap instead of ending the script
    for n in sorted(all_sizes, reverse=True):
        for p in args.planners:
            if n not in sizes_of(p):
                continue
            w = worlds[family_of(p), n]
            name, overrides, _ = VARIANTS.get(p, (p, None, None))
            budget, limit = ((args.optimal_budget, args.optimal_time_limit) if p in VARIANTS
                             else (args.budget, args.time_limit))
            t = Task(len(tasks), w.content_hash, w.source, name, registry.params(name, w, overrides), 1, budget,
                     limit or time_limit_for(budget), world_to_dict(w))
            tasks.append(t)
            meta[t.index] = (n, p)
    rows = []
    ex = LocalExecutor(jobs=args.jobs, registry=registry,
                       preload=sorted({VARIANTS.get(p, (p,))[0] for p in args.planners}))
    try:
        for o in ex.run(tasks):
            n, p = meta[o.task.index]
            r = o.result
            path = np.asarray(r.get("path") if r.get("path") is not None else np.zeros((0, 2)), float)
            travelled = geometry.path_length(path[:, :2]) if len(path) > 1 else 0.0
            cpu = r.get("cpu_time")
            steps = (r.get("trace") or {}).get(STEP_KEYS.get(p, ""), None)
            steps = float(steps) if isinstance(steps, (int, float)) and steps > 0 else None
            row = {"planner": p, "obstacles": n, "status": r.get("status"), "cpu_s": cpu,
                   "wall_s": r.get("planning_time"), "travelled": round(travelled, 3),
                   "cpu_per_unit": (cpu / travelled) if cpu and travelled > 0 else None,
                   "steps": steps, "step": STEP_KEYS.get(p, ""),
                   "cpu_per_step": (cpu / steps) if cpu and steps else None,
                   "message": (r.get("message") or "")[:120]}
            rows.append(row)
            print(f"{p:20s} n={n:6d} {row['status']:13s} cpu {cpu if cpu is not None else float('nan'):8.3f} s "
                  f"travelled {travelled:9.1f}", file=sys.stderr)
    finally:
        ex.close()
    rows.sort(key=lambda r: (args.planners.index(r["planner"]), r["obstacles"]))
    fields = ["planner", "obstacles", "status", "cpu_s", "wall_s", "travelled", "cpu_per_unit", "step", "steps",
              "cpu_per_step", "message"]
    with open(out / "scaling.csv", "w", newline="") as f:
        wr = csv.DictWriter(f, fields)
        wr.writeheader()
        for r in rows:
            wr.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    exps = []
    for p in args.planners:
        # a run the planner itself stopped at its budget still tells its cost per step, not per run
        returned = [r for r in rows if r["planner"] == p and r["cpu_s"]]
        whole = [r for r in returned if r["status"] != "timeout"]
        timed_out = [f"{r['obstacles']}{'' if r['cpu_s'] else ' (killed)'}" for r in rows
                     if r["planner"] == p and r["status"] == "timeout"]
        to_budget = p in RUNS_TO_BUDGET
        exps.append({"planner": p,
                     "cpu_exponent": None if to_budget else slope([r["obstacles"] for r in whole],
                                                                  [r["cpu_s"] for r in whole]),
                     "per_unit_exponent": slope([r["obstacles"] for r in returned], [r["cpu_per_unit"] for r in returned]),
                     "per_step_exponent": slope([r["obstacles"] for r in returned], [r["cpu_per_step"] for r in returned]),
                     "timed_out_at": ", ".join(timed_out),
                     "note": (f"runs to its whole budget ({args.budget:g} s): CPU per run is the budget, "
                              "not a cost growing with n" if to_budget else
                              f"exact; search={VARIANTS[p][1]['search']} on {VARIANTS[p][2]}s, budget {args.optimal_budget:g} s"
                              if p in VARIANTS else "")})
    with open(out / "exponents.csv", "w", newline="") as f:
        wr = csv.DictWriter(f, ["planner", "cpu_exponent", "per_unit_exponent", "per_step_exponent", "timed_out_at",
                                "note"])
        wr.writeheader()
        for e in exps:
            wr.writerow({k: (f"{v:.3f}" if isinstance(v, float) else ("" if v is None else v)) for k, v in e.items()})
    plot(rows, exps, out, args)
    print(f"{'planner':20s} {'per run':>8s} {'per unit':>8s} {'per step':>8s}  timed out at n   (exponents of n)")
    for e in exps:
        f = lambda v: "-" if v is None else f"{v:.2f}"
        print(f"{e['planner']:20s} {f(e['cpu_exponent']):>8s} {f(e['per_unit_exponent']):>8s} "
              f"{f(e['per_step_exponent']):>8s}  {e['timed_out_at'] or '-'}")
    print(f"wrote {out}/scaling.csv, exponents.csv, scaling.png, scaling.svg in "
          f"{time.monotonic() - t_start:.0f} s", file=sys.stderr)
    return 0


def plot(rows, exps, out: Path, args) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    slopes = {e["planner"]: e for e in exps}
    for p in args.planners:
        for ax, key, ek in ((axes[0], "cpu_s", "cpu_exponent"), (axes[1], "cpu_per_unit", "per_unit_exponent"),
                            (axes[2], "cpu_per_step", "per_step_exponent")):
            if key == "cpu_s" and p in RUNS_TO_BUDGET:
                continue  # its CPU per run is its budget (see the module docstring)
            pts = [(r["obstacles"], r[key]) for r in rows if r["planner"] == p and r[key]
                   and (key != "cpu_s" or r["status"] != "timeout")]
            if not pts:
                continue
            k = slopes[p][ek]
            (line,) = ax.loglog([x for x, _ in pts], [y for _, y in pts], "o-",
                                label=f"{p} (n^{k:.2f})" if k is not None else p)
            if key == "cpu_s":  # a run killed at the limit has no CPU figure: drawn at its wall time
                for r in rows:
                    if r["planner"] == p and r["status"] == "timeout" and r["wall_s"]:
                        ax.plot([r["obstacles"]], [r["wall_s"]], "x", color=line.get_color(), markersize=10)
    axes[0].set(xlabel="obstacles n", ylabel="CPU s per run",
                title="cost per run (OMPL planners not drawn: they run to their whole budget)")
    axes[0].title.set_fontsize(8)
    axes[1].set(xlabel="obstacles n", ylabel="CPU s per unit of path travelled",
                title="cost per unit travelled")
    axes[2].set(xlabel="obstacles n", ylabel="CPU s per step", title="cost per step (trace: sim s, field "
                "evaluations, sensor readings, motion checks)")
    axes[2].title.set_fontsize(8)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"random worlds 40 x 4n (optimal_square: squares of the same density), seed {SEED}; budget {args.budget:g} s, limit {args.time_limit:g} s "
                 f"(optimal: {args.optimal_budget:g} s, {args.optimal_time_limit:g} s; x = timed out); "
                 "exponents fitted over n >= 100", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "scaling.png", dpi=110)
    fig.savefig(out / "scaling.svg")
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
