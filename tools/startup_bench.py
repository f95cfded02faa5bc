"""Start-up and per-run overhead of `bench run`, optionally side by side with another checkout.

Measures, as whole processes (``python -m bench run``, wall seconds, medians over rounds):

- ``startup``: ``bench run worlds/model4.json --planners dummy_target`` into a database that
  already holds model4's exact optimum (what a user re-running a world waits for), and the same
  into a fresh database (the optimum is computed first); beside them, in the same rounds, the
  floor any such process stands on: ``python -c pass`` (the interpreter, site and the
  environment's .pth files), ``python -c "import numpy"``, and the worker template's own
  imports (``import numpy, bench.harness, bench.metrics`` from that checkout), which a worker
  waits for before it can plan;
- ``overhead``: a 600-run experiment (dummy_target on model4, seeds 1..600, ``--jobs 1``): wall
  time beyond planning per run, ``(wall(600 runs) - wall(1 run) - (sum of the 600 planning
  times - the 1 run's)) / 599``, i.e. without the one-off start-up;
- ``jobs``: the same experiment with ``--jobs 2`` against ``--jobs 1`` (speed-up of the whole
  process);
- ``table``: ``overhead`` and ``jobs`` again with bench run's default output (the table at the
  end, no JSON Lines: the planning times are read from the database), which spares the client
  formatting each run's JSON line (some 40 KB: the 475-point path and the trace);
- ``dask``: the Dask executor's ``close()`` after a run (seconds).

Usage::

    git worktree add /tmp/navbench-main main      # the code to compare with
    python tools/startup_bench.py --before /tmp/navbench-main [--rounds 5] [--only startup,dask] [--json rounds.json]

Each round runs "before" and "after" back to back, so that both see the same machine load;
the load average is printed with the figures. Without ``--before`` only this checkout is
measured.

``--bytecode`` measures both sides as a normal install runs, with the modules' compiled
bytecode cached (in a temporary ``PYTHONPYCACHEPREFIX``, so neither checkout is written to),
even where the environment sets ``PYTHONDONTWRITEBYTECODE`` (which makes every process of
every run compile navbench's sources again: the client, the worker template, each worker).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent
WORLD = "worlds/model4.json"
PLANNER = "dummy_target"
RUNS = 600
MEASURES = ("startup", "overhead", "jobs", "table", "dask")

DASK_CLOSE = """
import time
from bench.dask_executor import DaskExecutor
from bench.harness import Task
from bench.world import load_world, world_to_dict
from bench.registry import default_registry
w = load_world({world!r})
reg = default_registry()
params = reg.params({planner!r}, w)
ex = DaskExecutor(jobs=2, registry=reg)
task = Task(0, w.content_hash, w.source, {planner!r}, params, 1, 1.0, 12.0, world_to_dict(w))
assert [o.result["status"] for o in ex.run([task])] == ["success"]
t0 = time.perf_counter()
ex.close()
print(time.perf_counter() - t0)
"""


BYTECODE: dict[str, str] = {}  # with --bytecode: PYTHONPYCACHEPREFIX, the cache of compiled modules


def _env(checkout: Path) -> dict[str, str]:
    # the checkout first on the path: its bench/ and planners/ win over the installed ones
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(checkout), os.environ.get("PYTHONPATH")])))
    if BYTECODE:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env.update(BYTECODE)
    return env


def bench_run(checkout: Path, db: str, *extra: str, jsonl: bool = True) -> tuple[float, list[dict]]:
    """(wall seconds of the whole process, its run records: from its JSON Lines output, or with
    ``jsonl=False`` (the default table output) the planning times read from the database)."""
    cmd = [sys.executable, "-m", "bench", "run", WORLD, "--planners", PLANNER, "--db", db,
           *(["--output", "json"] if jsonl else []), *extra]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=checkout, env=_env(checkout), capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{checkout}: {' '.join(cmd[2:])} failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")
    if jsonl:
        return wall, [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    import sqlite3

    con = sqlite3.connect(db)
    try:
        rows = con.execute("SELECT planning_time FROM runs WHERE experiment = "
                           "(SELECT experiment FROM runs ORDER BY id DESC LIMIT 1)").fetchall()
    finally:
        con.close()
    return wall, [{"planning_time": t} for (t,) in rows]


FLOOR = {"python_c_pass_s": "pass", "python_import_numpy_s": "import numpy",
         "template_imports_s": "import numpy, bench.harness, bench.metrics"}


def python_c(checkout: Path, code: str) -> float:
    """Wall seconds of ``python -c CODE`` as a whole process, from the checkout."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], cwd=checkout, env=_env(checkout), capture_output=True,
                          text=True, check=False)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{checkout}: python -c {code!r} failed: {proc.stderr.strip()[-500:]}")
    return wall


def seeds(n: int) -> list[str]:
    return ["--seed", *map(str, range(1, n + 1))]


def measure(checkout: Path, what: str, tmp: Path) -> dict[str, float]:
    tag = f"{what}-{time.monotonic_ns()}"
    if what == "startup":
        warm = str(tmp / f"{tag}-warm.sqlite")
        bench_run(checkout, warm)  # stores model4's optimum
        w_warm, _ = bench_run(checkout, warm)
        w_fresh, _ = bench_run(checkout, str(tmp / f"{tag}-fresh.sqlite"))
        return {"startup_cached_optimum_s": w_warm, "startup_fresh_db_s": w_fresh,
                **{k: python_c(checkout, code) for k, code in FLOOR.items()}}
    if what in ("overhead", "jobs", "table"):
        jsonl = what != "table"
        sfx = "" if jsonl else "_table"
        db = str(tmp / f"{tag}.sqlite")
        bench_run(checkout, db)  # the optimum, cached for the timed runs
        w1, r1 = bench_run(checkout, db, "--jobs", "1", "--seed", "1", jsonl=jsonl)
        wn, rn = bench_run(checkout, db, "--jobs", "1", *seeds(RUNS), jsonl=jsonl)
        assert len(rn) == RUNS, len(rn)
        planning_n = sum(r["planning_time"] for r in rn)
        out = {f"wall_600_jobs1{sfx}_s": wn, f"planning_600{sfx}_s": planning_n,
               f"overhead{sfx}_ms_per_run": 1000 * (wn - w1 - (planning_n - r1[0]["planning_time"])) / (RUNS - 1)}
        if what != "overhead":
            w2, r2 = bench_run(checkout, db, "--jobs", "2", *seeds(RUNS), jsonl=jsonl)
            assert len(r2) == RUNS
            out.update({f"wall_600_jobs2{sfx}_s": w2, f"jobs2{sfx}_speed_up": wn / w2})
        return out
    if what == "dask":
        code = DASK_CLOSE.format(world=WORLD, planner=PLANNER)
        proc = subprocess.run([sys.executable, "-c", code], cwd=checkout, env=_env(checkout),
                              capture_output=True, text=True, check=False, timeout=300)
        if proc.returncode != 0:
            raise SystemExit(f"{checkout}: the Dask measurement failed: {proc.stderr.strip()[-800:]}")
        return {"dask_close_s": float(proc.stdout.strip().splitlines()[-1])}
    raise ValueError(what)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--before", type=Path, default=None, help="another checkout to compare with")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--only", default=",".join(MEASURES), help=f"comma-separated subset of {','.join(MEASURES)}")
    parser.add_argument("--bytecode", action="store_true",
                        help="cache compiled bytecode (as an installed package has it), even under "
                             "PYTHONDONTWRITEBYTECODE")
    parser.add_argument("--json", type=Path, default=None,
                        help="also write every round's figures and load averages to this JSON file")
    args = parser.parse_args(argv)
    chosen = [m.strip() for m in args.only.split(",") if m.strip()]
    unknown = [m for m in chosen if m not in MEASURES]
    if unknown:
        parser.error(f"--only: unknown measure {unknown[0]!r} (known: {', '.join(MEASURES)})")
    if args.before is not None and not (args.before / "bench" / "harness.py").is_file():
        parser.error(f"--before {args.before}: not a navbench checkout (no bench/harness.py)")
    sides = {"after": HERE} | ({"before": args.before.resolve()} if args.before else {})
    figures: dict[str, dict[str, list[float]]] = {s: {} for s in sides}
    loads = []
    with tempfile.TemporaryDirectory(prefix="startup-bench-") as tmp:
        if args.bytecode:
            # the untimed first run of every measure compiles what the timed ones then load
            BYTECODE["PYTHONPYCACHEPREFIX"] = str(Path(tmp) / "pycache")
        for r in range(args.rounds):
            for what in chosen:
                for side in sorted(sides):  # "after" then "before", back to back
                    for k, v in measure(sides[side], what, Path(tmp)).items():
                        figures[side].setdefault(k, []).append(v)
                loads.append(os.getloadavg()[0])
            print(f"round {r + 1}/{args.rounds} done (load average {loads[-1]:.2f})", file=sys.stderr)
    keys = list(dict.fromkeys(k for s in figures.values() for k in s))
    if args.json is not None:
        args.json.write_text(json.dumps({"rounds": args.rounds, "load_averages": loads, "figures": figures,
                                         "bytecode": args.bytecode}, indent=1) + "\n")
    bytecode = "cached" if args.bytecode or not os.environ.get("PYTHONDONTWRITEBYTECODE") else "not written"
    print(f"medians over {args.rounds} rounds; load average {min(loads):.2f}..{max(loads):.2f} "
          f"(median {statistics.median(loads):.2f}), {os.cpu_count()} CPUs; bytecode {bytecode}")
    head = f"{'figure':28}" + "".join(f"{s:>12}" for s in sorted(sides, reverse=True))
    print(head + ("   after/before" if len(sides) == 2 else ""))
    for k in keys:
        meds = {s: statistics.median(figures[s][k]) for s in sides if k in figures[s]}
        row = f"{k:28}" + "".join(f"{meds.get(s, float('nan')):12.4f}" for s in sorted(sides, reverse=True))
        if len(meds) == 2 and meds["before"]:
            row += f"   {meds['after'] / meds['before']:.3f}"
        print(row)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
