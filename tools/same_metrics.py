"""Whether two checkouts judge runs bit for bit alike: every `metrics.evaluate` output and the
geometry the exact planner shares (signed_distance, closest_boundary_points,
nearest_cover_distance(s), any_inside, in_bounds, first_collision), compared as bytes.

    python tools/same_metrics.py paths /tmp/paths.pkl          # plan once, with either checkout
    PYTHONPATH=OTHER python tools/same_metrics.py eval /tmp/paths.pkl /tmp/before.pkl
    python tools/same_metrics.py eval /tmp/paths.pkl /tmp/after.pkl
    python tools/same_metrics.py compare /tmp/before.pkl /tmp/after.pkl

The paths come from several planners on the bundled worlds and from random walks (which
cross covers, leave the bounds, repeat points and turn back), so that every branch of the
judge is taken; each is evaluated twice, once as the planner claimed and once claiming success.
"""

from __future__ import annotations

import glob
import math
import pickle
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PLANNERS = ("dummy_target", "tangent_bug", "potential_field", "bug2", "vff", "optimal", "grid_astar")


def _worlds() -> list[str]:
    top = sorted(glob.glob(str(ROOT / "worlds" / "*.json")))
    classic = sorted(glob.glob(str(ROOT / "worlds" / "classic" / "*.json")))
    suites = sorted(glob.glob(str(ROOT / "worlds" / "suites" / "standard" / "*" / "*" / "*.json")))
    return [f for f in top if not f.endswith("schema.json")] + classic + suites[::8]


def make_paths(out: str) -> None:
    from bench.registry import default_registry
    from bench.world import load_world

    reg = default_registry()
    rng = np.random.default_rng(17)
    runs = []
    for f in _worlds():
        w = load_world(f)
        x0, y0, x1, y1 = w.bounds
        for name in PLANNERS if f.count("/suites/") == 0 else PLANNERS[:3]:
            r = reg.create(name, w).plan(w, seed=1, budget=1.0)
            runs.append((f, name, np.asarray(r.path, dtype=float), r.status, dict(r.trace), bool(r.proved)))
        for k in range(3):  # random walks from the start, some with repeated points
            n = int(rng.integers(2, 300))
            step = 0.02 * math.hypot(x1 - x0, y1 - y0) * rng.uniform(0.2, 3)
            walk = np.cumsum(rng.normal(0, step, (n, 2)), axis=0) + np.asarray(w.start[:2])
            walk[0] = w.start[:2]
            if k == 1 and n > 4:
                walk[n // 2] = walk[n // 2 - 1]
            segs = [[*walk[i], 0.0, 1.0] for i in sorted(set(rng.integers(0, n, 4).tolist()) | {0})]
            runs.append((f, f"walk{k}", walk, "timeout" if k == 2 else "success", {"segments": segs}, False))
    with open(out, "wb") as fh:
        pickle.dump(runs, fh)
    print(f"{len(runs)} paths on {len(_worlds())} worlds -> {out}")


def _plain(v):
    if isinstance(v, np.ndarray):
        return ("ndarray", v.dtype.str, v.shape, v.tobytes())
    if isinstance(v, float):
        return ("float", float(v).hex())
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def evaluate_all(paths: str, out: str) -> None:
    import bench
    from bench import geometry, metrics
    from bench.planner import PlanResult
    from bench.world import load_world

    with open(paths, "rb") as fh:
        runs = pickle.load(fh)
    res, worlds = {}, {}
    for i, (f, name, path, status, trace, proved) in enumerate(runs):
        w = worlds.setdefault(f, load_world(f))
        for claim in (status, "success"):
            r = PlanResult(path=path, status=claim, planning_time=0.0, trace=trace, proved=proved)
            res[(i, f, name, claim)] = _plain(metrics.evaluate(w, r, optimal_length=1.0, complete=True))
    rng = np.random.default_rng(23)
    for f, w in worlds.items():
        x0, y0, x1, y1 = w.bounds
        pts = np.column_stack([rng.uniform(x0 - 1, x1 + 1, 400), rng.uniform(y0 - 1, y1 + 1, 400)])
        if len(w.covers):
            pts[:20] = w.covers.centers[rng.integers(0, len(w.covers), 20)]  # centres: special points
        res[(f, "nearest")] = _plain(list(geometry.nearest_cover_distance(pts, w.covers)))
        res[(f, "nearest2")] = _plain([list(x) for x in geometry.nearest_cover_distances(
            [(pts[:150], w.covers), (pts[150:], w.body_ellipses)])])
        res[(f, "signed")] = _plain(geometry.signed_distance(pts[:100], w.covers))
        res[(f, "closest")] = _plain(geometry.closest_boundary_points(pts[:100], w.covers))
        res[(f, "any_inside")] = _plain(geometry.any_inside(pts, w.covers, tol=1e-9))
        res[(f, "in_bounds")] = _plain(geometry.in_bounds(pts, w.bounds, tol=1e-9))
        hit = geometry.first_collision(pts[:60], w.covers, tol=1e-9)
        res[(f, "first_collision")] = None if hit is None else _plain(list(hit.__dict__.values()))
    with open(out, "wb") as fh:
        pickle.dump(res, fh)
    print(f"{len(res)} outputs ({len(runs) * 2} evaluate) with {bench.__file__} -> {out}")


def compare(a: str, b: str) -> int:
    with open(a, "rb") as fh:
        ra = pickle.load(fh)
    with open(b, "rb") as fh:
        rb = pickle.load(fh)
    bad = [k for k in ra if ra[k] != rb.get(k)] + [k for k in rb if k not in ra]
    for k in bad[:20]:
        va, vb = ra.get(k), rb.get(k)
        diff = [f for f in va if va[f] != vb.get(f)] if isinstance(va, dict) and isinstance(vb, dict) else ""
        print("differs:", k, diff)
    print(f"{len(ra)} outputs compared, {len(bad)} differ")
    return 1 if bad else 0


if __name__ == "__main__":
    cmd, *args = sys.argv[1:]
    if cmd == "paths":
        make_paths(*args)
    elif cmd == "eval":
        evaluate_all(*args)
    elif cmd == "compare":
        sys.exit(compare(*args))
    else:
        sys.exit(__doc__)
