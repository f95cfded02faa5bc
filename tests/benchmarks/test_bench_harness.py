"""Harness benchmarks: start-up of `bench run`, overhead per run beyond planning, --jobs 2, Dask.

Targets (issue 17, on an idle 2-core machine, medians): ``bench run worlds/model4.json
--planners dummy_target`` <= 0.35 s wall as a whole process; overhead beyond planning <= 2 ms per
run on a 600-run experiment of a real planner (dummy_target on model4); ``--jobs 2`` >= 1.8x
``--jobs 1`` on that experiment as a whole process; the Dask executor's shutdown <= 0.5 s. The
older trivial-path figures (noop planner: overhead, 40 CPU-bound runs: --jobs 2) stay as they were.
Run them timed with ``python -m pytest tests/benchmarks/test_bench_harness.py --benchmark-enable
-s``; the default test run executes each once, on fewer runs, as a correctness test (every run
stored, identical results). ``tools/startup_bench.py --before OTHER_CHECKOUT`` prints the same
figures side by side with another checkout.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest

from bench.experiment import Experiment, PlannerEntry
from bench.harness import Task, execute_task, run_experiment
from bench.world import parse_world
from tests.fault_planners import ROOT, registry
from tools.startup_bench import FLOOR, python_c  # the floor under start-up: one definition

# u_trap with the start and the goal moved above the trap: the test planners' straight line then
# passes 5.7 from the covers, so judging and clearance do the work of a typical successful run
# (a path through a cover costs more: the penetration depth is refined further)
WORLD_DOC = {**json.loads((ROOT / "worlds/classic/u_trap.json").read_text()),
             "name": "above_u_trap", "start": [5, 35, 0.0], "goal": [45, 35]}


def _world(folder: Path) -> str:
    path = folder / "above_u_trap.json"
    path.write_text(json.dumps(WORLD_DOC))
    return str(path)


def _timed_run(db: str, planner: PlannerEntry, n: int, jobs: int):
    """Run n seeds; wall time from the first dispatch to the last stored run (worker start-up
    excluded: it happens once per experiment, not per run)."""
    marks: dict[str, float] = {}
    exp = Experiment((_world(Path(db).parent),), (planner,), budget=5.0, n_seeds=n)

    def on_start(planned, to_run):
        marks["start"], marks["cpu_start"] = time.perf_counter(), time.process_time()

    def on_record(rec):
        marks["end"], marks["cpu_end"] = time.perf_counter(), time.process_time()

    run = run_experiment(exp, db, registry=registry("noop", "cpu"), jobs=jobs, on_start=on_start,
                         on_record=on_record)
    run.client_cpu = marks["cpu_end"] - marks["cpu_start"]
    return run, marks["end"] - marks["start"]


def _worker_cpu_per_run(n: int = 60) -> float:
    """CPU seconds a worker spends per run outside plan() (building the planner, judging and
    measuring the path), from execute_task in this process: CPU time does not depend on how busy
    the machine is, wall time does."""
    w = parse_world(WORLD_DOC, "above_u_trap")
    reg = registry("noop")
    classes: dict = {}
    task = Task(0, w.content_hash, "above_u_trap", "noop", {}, 1, 5.0, 60.0)
    execute_task(task, reg, w, classes)
    c0 = time.process_time()
    planning = sum(execute_task(task, reg, w, classes)["cpu_time"] for _ in range(n))
    return (time.process_time() - c0 - planning) / n


def test_harness_overhead_per_run(benchmark, tmp_path):
    n = 60
    noop = PlannerEntry("noop")

    def go():
        return _timed_run(str(tmp_path / f"o{time.monotonic_ns()}.sqlite"), noop, n, jobs=1)

    # noop is deterministic: give it n seeds explicitly
    noop = PlannerEntry("noop", seeds=tuple(range(1, n + 1)))
    run, wall = benchmark.pedantic(go, rounds=1, iterations=1)
    planning = sum(r.planning_time for r in run.records)
    overhead_ms = (wall - planning) / n * 1000
    client_cpu_ms = run.client_cpu / n * 1000
    worker_cpu_ms = _worker_cpu_per_run() * 1000
    benchmark.extra_info.update(overhead_ms_per_run=round(overhead_ms, 3), client_cpu_ms=round(client_cpu_ms, 3),
                                worker_cpu_ms=round(worker_cpu_ms, 3), load_average=os.getloadavg()[0])
    print(f"\nharness overhead: {overhead_ms:.2f} ms wall per run over {n} runs "
          f"(wall {wall:.3f} s, planning {planning * 1000:.1f} ms); CPU per run: client {client_cpu_ms:.2f} ms "
          f"(storing), worker {worker_cpu_ms:.2f} ms (judging and measuring); load average "
          f"{os.getloadavg()[0]:.1f}")
    assert len(run.records) == n and all(r.status == "success" for r in run.records)
    assert all(r.min_clearance == pytest.approx(35 - 28 - 0.8) for r in run.records)  # arm_top's top


def _kernel(iterations: int) -> float:
    """The CPU planner's work alone (tests.fault_planners.CPUPlanner), for the baseline."""
    import numpy as np

    x = np.arange(2000.0)
    return sum(float(np.sum(np.sqrt(x))) for _ in range(iterations))


def _bare_pool_speed_up(n: int, iterations: int) -> float:
    """The same work on a bare multiprocessing pool, 1 vs 2 processes, at the same moment: what
    the machine allows (on a busy shared machine far less than 2x), to read the harness's figure by."""
    import multiprocessing as mp

    times = {}
    for procs in (1, 2):
        with mp.get_context("spawn").Pool(procs) as pool:
            pool.map(_kernel, [1] * procs)
            t0 = time.perf_counter()
            pool.map(_kernel, [iterations] * n, chunksize=1)
            times[procs] = time.perf_counter() - t0
    return times[1] / times[2]


def test_jobs_2_speed_up_on_40_cpu_bound_runs(benchmark, tmp_path):
    cpu = PlannerEntry("cpu", {"iterations": 4000})  # about 40 ms of numpy work per run
    results = {}

    def go():
        for jobs in (1, 2):
            results[jobs] = _timed_run(str(tmp_path / f"j{jobs}-{time.monotonic_ns()}.sqlite"), cpu, 40, jobs)
        return results

    benchmark.pedantic(go, rounds=1, iterations=1)
    (r1, t1), (r2, t2) = results[1], results[2]
    speed_up = t1 / t2
    baseline = _bare_pool_speed_up(20, 4000)
    # planning seconds per wall second: 2.0 when both workers plan all the time, whatever the
    # machine's load does to each run's duration (the harness's own ceiling, not the machine's)
    concurrency = sum(r.planning_time for r in r2.records) / t2
    benchmark.extra_info.update(jobs1_s=round(t1, 3), jobs2_s=round(t2, 3), speed_up=round(speed_up, 3),
                                bare_pool_speed_up=round(baseline, 3), jobs2_concurrency=round(concurrency, 3),
                                cpus=os.cpu_count())
    print(f"\n--jobs 1: {t1:.3f} s   --jobs 2: {t2:.3f} s   speed-up {speed_up:.2f}x "
          f"(a bare multiprocessing pool on the same work just after: {baseline:.2f}x); with --jobs 2 "
          f"{concurrency:.2f} runs planning at a time on average; {os.cpu_count()} CPUs, load average "
          f"{os.getloadavg()[0]:.1f}")
    assert len(r1.records) == len(r2.records) == 40
    paths1 = {r.seed: [list(p) for p in r.path] for r in r1.records}
    paths2 = {r.seed: [list(p) for p in r.path] for r in r2.records}
    assert paths1 == paths2  # --jobs changes the speed, never the results


# -- real planners, whole processes (issue 17) ----------------------------------------------------

MODEL4 = str(ROOT / "worlds/model4.json")
REAL_RUNS = 600


def _bench_run(db: str, *extra: str) -> tuple[float, list[dict]]:
    """`bench run worlds/model4.json --planners dummy_target` as a whole process: (wall s, records)."""
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "bench", "run", MODEL4, "--planners", "dummy_target", "--db", db,
           "--output", "json", *extra]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=900, check=False)
    wall = time.perf_counter() - t0
    assert proc.returncode == 0, proc.stderr[-2000:]
    return wall, [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]


def test_bench_run_start_up_on_one_real_run(benchmark, tmp_path):
    db = str(tmp_path / "startup.sqlite")
    _, (first,) = _bench_run(db)  # stores model4's exact optimum: what a re-run finds cached
    walls = []
    floors: dict[str, list[float]] = {k: [] for k in FLOOR}

    def go():
        wall, records = _bench_run(db)
        walls.append(wall)
        for k, code in FLOOR.items():  # in the same rounds, under the same load
            floors[k].append(python_c(ROOT, code))
        return records

    (rec,) = benchmark.pedantic(go, rounds=1 if benchmark.disabled else 5, iterations=1)
    median = sorted(walls)[len(walls) // 2]
    floor = {k: sorted(v)[len(v) // 2] for k, v in floors.items()}
    benchmark.extra_info.update(wall_s=round(median, 3), planning_ms=round(rec["planning_time"] * 1000, 2),
                                load_average=os.getloadavg()[0], **{k: round(v, 3) for k, v in floor.items()})
    print(f"\nbench run model4 dummy_target: {median:.3f} s wall (median of {len(walls)}), planning "
          f"{rec['planning_time'] * 1000:.1f} ms; in the same rounds python -c pass {floor['python_c_pass_s']:.3f} s, "
          f"import numpy {floor['python_import_numpy_s']:.3f} s, the template's imports "
          f"{floor['template_imports_s']:.3f} s; "
          f"load average {os.getloadavg()[0]:.1f}")
    assert all(len(v) == len(walls) for v in floors.values())
    assert rec["status"] == first["status"] == "success" and rec["path"] == first["path"]
    assert rec["optimality_ratio"] == first["optimality_ratio"] is not None  # the cached optimum


def test_overhead_and_jobs_2_on_600_real_runs(benchmark, tmp_path):
    """dummy_target on model4, seeds 1..n, as whole processes: overhead per run beyond planning
    (jobs 1, start-up taken out with a 1-run process) and the --jobs 2 speed-up."""
    n = 20 if benchmark.disabled else REAL_RUNS
    db = str(tmp_path / "real.sqlite")
    seeds = ["--seed", *map(str, range(1, n + 1))]
    _bench_run(db)  # the optimum, cached for the timed runs
    out = {}

    def go():
        out["w1"], out["r1"] = _bench_run(db, "--jobs", "1", "--seed", "1")
        out["wn"], out["rn"] = _bench_run(db, "--jobs", "1", *seeds)
        out["w2"], out["r2"] = _bench_run(db, "--jobs", "2", *seeds)
        return out

    benchmark.pedantic(go, rounds=1, iterations=1)
    planning = sum(r["planning_time"] for r in out["rn"])
    overhead_ms = 1000 * (out["wn"] - out["w1"] - (planning - out["r1"][0]["planning_time"])) / (n - 1)
    speed_up = out["wn"] / out["w2"]
    benchmark.extra_info.update(runs=n, overhead_ms_per_run=round(overhead_ms, 3), jobs1_s=round(out["wn"], 3),
                                jobs2_s=round(out["w2"], 3), speed_up=round(speed_up, 3),
                                load_average=os.getloadavg()[0])
    print(f"\n{n} runs of dummy_target on model4: --jobs 1 {out['wn']:.2f} s (planning {planning:.2f} s; "
          f"overhead {overhead_ms:.2f} ms per run), --jobs 2 {out['w2']:.2f} s: {speed_up:.2f}x; "
          f"load average {os.getloadavg()[0]:.1f}")
    assert len(out["rn"]) == len(out["r2"]) == n
    by_seed = {r["seed"]: (r["status"], r["path"]) for r in out["rn"]}
    assert by_seed == {r["seed"]: (r["status"], r["path"]) for r in out["r2"]}  # --jobs never changes results
    assert all(r["status"] == "success" for r in out["rn"])


def test_dask_shutdown_after_runs(benchmark):
    pytest.importorskip("distributed")
    from bench.dask_executor import DaskExecutor
    from bench.registry import default_registry
    from bench.world import load_world, world_to_dict

    w = load_world(MODEL4)
    reg = default_registry()
    params = reg.params("dummy_target", w)
    tasks = [Task(i, w.content_hash, w.source, "dummy_target", params, 1, 1.0, 12.0, world_to_dict(w))
             for i in range(2)]
    times = []

    def go():
        ex = DaskExecutor(jobs=2, registry=reg)
        try:
            statuses = [o.result["status"] for o in ex.run(tasks)]
        finally:
            t0 = time.perf_counter()
            ex.close()
            times.append(time.perf_counter() - t0)
        return statuses

    statuses = benchmark.pedantic(go, rounds=1 if benchmark.disabled else 3, iterations=1)
    median = sorted(times)[len(times) // 2]
    benchmark.extra_info.update(close_s=round(median, 3), load_average=os.getloadavg()[0])
    print(f"\nDask executor close() after its runs: {median:.3f} s (median of {len(times)}); load average "
          f"{os.getloadavg()[0]:.1f}")
    assert statuses == ["success", "success"]


def test_judging_a_dummy_target_run_on_model4(benchmark):
    """bench.metrics.evaluate on a real run's path (dummy_target on model4, 475 points): the
    largest part of the harness's work per run outside plan(), in the worker."""
    from bench.metrics import evaluate
    from bench.registry import default_registry
    from bench.world import load_world

    w = load_world(ROOT / "worlds/model4.json")
    result = default_registry().create("dummy_target", w).plan(w, seed=1, budget=5.0)
    out = benchmark(evaluate, w, result)
    benchmark.extra_info.update(path_points=len(result.path), load_average=os.getloadavg()[0])
    assert out["status"] == "success" and out["correct"]
    assert 0 < out["min_clearance"] < out["mean_clearance"] and 0 < out["min_cover_clearance"] < out["min_clearance"]
    assert out["chord_length"] is not None and out["path_length"] > out["chord_length"] * 0.9
