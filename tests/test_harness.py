"""bench.harness and `bench run`: isolation of every failure kind, storing, resume, the CLI."""

from __future__ import annotations

import gc
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest

from bench import harness
from bench.experiment import Experiment, PlannerEntry
from bench.harness import LocalExecutor, Task, execute_task, run_experiment
from bench.store import list_experiments, load_runs
from bench.world import load_world, world_to_dict
from tests.fault_planners import ROOT, registry

EMPTY = str(ROOT / "worlds/classic/empty.json")
U_TRAP = str(ROOT / "worlds/classic/u_trap.json")
FAULTS = ["straight", "raise", "hang", "abort", "exit", "nan", "wrong_start", "short", "not_a_result",
          "stuck", "no_solution", "anytime"]


def bench(*args: str, **kw) -> subprocess.CompletedProcess:
    """The real command line in a subprocess, with the test planners registered."""
    return subprocess.run([sys.executable, "-m", "tests.fault_planners", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=120, check=False, **kw)


@pytest.fixture
def cli(monkeypatch, capsys):
    """The real command line in this process (faster), with the test planners registered."""
    import bench.registry
    from bench.cli import main

    monkeypatch.setattr(bench.registry, "default_registry", lambda: registry(optimal=True))

    def call(*args: str) -> subprocess.CompletedProcess:
        rc = main(list(args))
        out = capsys.readouterr()
        return subprocess.CompletedProcess(args, rc, out.out, out.err)

    return call


@pytest.fixture(scope="module")
def faults(tmp_path_factory):
    """One experiment with every kind of failure on the empty world, on two workers."""
    db = tmp_path_factory.mktemp("faults") / "runs.sqlite"
    exp = Experiment((EMPTY,), tuple(PlannerEntry(n) for n in FAULTS), budget=0.2, n_seeds=2, time_limit=1.5)
    run = run_experiment(exp, str(db), registry=registry(optimal=True), jobs=2)
    return db, run, {(r.planner, r.seed): r for r in run.records}


def test_every_planner_and_seed_becomes_one_stored_run(faults):
    db, run, by = faults
    assert run.planned == run.executed == len(run.records) == len(FAULTS) + 1  # anytime is stochastic: 2 seeds
    assert sorted(by) == sorted([(n, 1) for n in FAULTS] + [("anytime", 2)])
    assert len(load_runs(db)) == run.planned
    (e,) = list_experiments(db)
    assert e["state"] == "completed" and e["runs_stored"] == run.planned


@pytest.mark.parametrize("planner, status, words", [
    ("raise", "error", "RuntimeError: planner bug on purpose"),
    ("hang", "timeout", "hard time limit of 1.5 s"),
    ("abort", "error", "SIGABRT"),
    ("exit", "error", "exited with code 3"),
    ("nan", "error", "non-finite"),
    ("wrong_start", "error", "not at the start"),
    ("short", "no_solution", "outside goal_radius"),
    ("not_a_result", "error", "not a PlanResult"),
    ("stuck", "local_minimum", "stuck on purpose"),
    ("no_solution", "no_solution", ""),
])
def test_each_failure_kind_is_stored_with_its_message(faults, planner, status, words):
    r = faults[2][(planner, 1)]
    assert r.status == status and words in r.message and r.correct is False


def test_a_successful_run_has_harness_metrics_and_timing(faults):
    r = faults[2][("straight", 1)]
    assert r.status == "success" and r.correct and r.claimed_status == "success"
    assert r.path_length == pytest.approx(40.0) and r.performance_index == pytest.approx(1.0)
    # the fake optimum is the straight line to the goal disk's edge: 40 - 0.5
    assert r.optimal_length == pytest.approx(39.5) and r.optimality_ratio == pytest.approx(40 / 39.5)
    assert r.min_clearance is None  # the empty world has no obstacles
    assert 0 <= r.planning_time < 0.5 and r.cpu_time is not None
    assert r.segments == 1 and r.dummy_targets == 0 and r.navbench_version and r.host and r.started
    assert len(r.path) == 2 and r.world_hash and r.planner_config_hash


def test_anytime_progress_and_trace_figures_are_stored(faults):
    db, _, by = faults
    r = by[("anytime", 1)]
    assert r.lyapunov_share == 0.25 and [list(p) for p in r.progress] == [[0.01, 60.0], [0.02, 48.0], [0.03, 40.0]]
    stored = next(x for x in load_runs(db) if x["planner"] == "anytime" and x["seed"] == 1)
    assert stored["progress"] == [[0.01, 60.0], [0.02, 48.0], [0.03, 40.0]]


def test_a_collision_is_judged_by_the_harness_not_the_planner(tmp_path):
    exp = Experiment((U_TRAP,), (PlannerEntry("straight"),), budget=0.2)
    (r,) = run_experiment(exp, str(tmp_path / "r.sqlite"), registry=registry("straight"), jobs=1).records
    assert r.status == "collision" and r.claimed_status == "success" and "'back'" in r.message
    assert r.min_cover_clearance < 0 and r.optimality_ratio is None


def test_results_do_not_depend_on_jobs(tmp_path):
    exp = Experiment((EMPTY,), (PlannerEntry("cpu", {"iterations": 10}),), budget=0.5, n_seeds=6)
    runs = {}
    for jobs in (1, 3):
        recs = run_experiment(exp, str(tmp_path / f"j{jobs}.sqlite"), registry=registry("cpu"), jobs=jobs).records
        runs[jobs] = {r.seed: [list(p) for p in r.path] for r in recs}
    assert runs[1] == runs[3] and len(runs[1]) == 6
    assert len({json.dumps(p) for p in runs[1].values()}) == 6  # each seed its own generator


def test_records_without_blobs_are_the_records_without_their_path_trace_and_progress(tmp_path):
    # bench run's table reads the experiment's records back without path, trace and progress;
    # every other field is what the full read gives (a --resume run, stored before, included)
    exp = Experiment((EMPTY,), (PlannerEntry("cpu", {"iterations": 10}),), budget=0.5, n_seeds=3)
    db = str(tmp_path / "r.sqlite")
    full = run_experiment(exp, db, registry=registry("cpu"), jobs=1).records
    light = run_experiment(exp, db, registry=registry("cpu"), jobs=1, resume=True, blobs=False).records
    assert len(full) == len(light) == 3 and all(len(r.path) and r.trace for r in full)
    for f, g in zip(full, light, strict=True):
        assert (g.path, g.trace, g.progress) == ((), {}, ())
        assert replace(f, path=(), trace={}, progress=()) == g


def test_execute_task_times_plan_only():
    w = load_world(EMPTY)
    t = Task(0, w.content_hash, EMPTY, "slow", {"delay": 0.05}, 1, 1.0, 10.0)
    out = execute_task(t, registry("slow"), w)
    assert out["status"] == "success" and 0.05 <= out["planning_time"] < 0.5
    assert out["cpu_time"] < 0.04  # sleeping is wall time, not CPU time


def test_the_executor_respawns_after_a_killed_worker():
    w = load_world(EMPTY)
    doc = world_to_dict(w)
    tasks = [Task(i, w.content_hash, EMPTY, name, {}, 1, 0.2, 1.0, doc)
             for i, name in enumerate(["abort", "straight", "hang", "straight"])]
    ex = LocalExecutor(jobs=1, registry=registry())
    try:
        outs = sorted(ex.run(tasks), key=lambda o: o.task.index)
    finally:
        ex.close()
    assert [o.result["status"] for o in outs] == ["error", "success", "timeout", "success"]
    assert not ex.workers


@pytest.mark.parametrize("method", ["fork", "template"])
def test_runs_of_a_world_the_worker_holds_get_their_hard_limit_not_the_set_up_one(monkeypatch, method):
    # only a task sent with its world says "started" (after parsing it); the others start their
    # hard limit when handed over: neither killed at the set-up limit nor left without a limit
    monkeypatch.setattr(harness, "SETUP_TIME_LIMIT", 1.0)
    w = load_world(EMPTY)
    doc = world_to_dict(w)
    tasks = [Task(i, w.content_hash, EMPTY, name, params, 1, 0.2, 2.5, doc)
             for i, (name, params) in enumerate([("slow", {"delay": 1.2}), ("slow", {"delay": 1.2}), ("hang", {})])]
    ex = LocalExecutor(jobs=1, registry=registry(), start_method=method)
    try:
        outs = sorted(ex.run(tasks), key=lambda o: o.task.index)
    finally:
        ex.close()
    assert [o.result["status"] for o in outs] == ["success"] * 2 + ["timeout"], [o.result["message"] for o in outs]
    assert "hard time limit of 2.5 s" in outs[2].result["message"]


def test_a_timeout_also_kills_the_planners_child_processes(tmp_path):
    w = load_world(EMPTY)
    pid_file = tmp_path / "child.pid"
    task = Task(0, w.content_hash, EMPTY, "hang_child", {"pid_file": str(pid_file)}, 1, 0.2, 1.0, world_to_dict(w))
    ex = LocalExecutor(jobs=1, registry=registry("hang_child"))
    try:
        (o,) = list(ex.run([task]))
    finally:
        ex.close()
    assert o.result["status"] == "timeout"
    pid = int(pid_file.read_text())
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            break
        stat = Path(f"/proc/{pid}/stat")
        if stat.exists() and stat.read_text().rsplit(")", 1)[1].split()[0] == "Z":
            break  # killed, waiting for its (orphaned) reaping
        time.sleep(0.1)
    else:
        os.kill(pid, signal.SIGKILL)
        pytest.fail("the planner's child process survived the timeout")


def test_resume_after_kill_9_gives_every_run_once(tmp_path):
    db = tmp_path / "r.sqlite"
    args = ["run", EMPTY, "--planners", "slow", "--seeds", "12", "--set", "slow.delay=0.15", "--jobs", "1",
            "--db", str(db), "--output", "json"]
    proc = subprocess.Popen([sys.executable, "-m", "tests.fault_planners", *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        for _ in range(3):  # wait for three finished runs, then kill the client mid-way
            assert proc.stdout.readline()
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    first = load_runs(db)
    assert 3 <= len(first) < 12
    out = bench(*args[:-2], "--resume")
    assert out.returncode == 0, out.stderr
    assert f"resuming: {len(first)} of 12 runs already stored" in out.stderr
    runs = load_runs(db)
    keys = [(r["world_hash"], r["planner_config_hash"], r["seed"]) for r in runs]
    assert len(keys) == len(set(keys)) == 12 and sorted(r["seed"] for r in runs) == list(range(1, 13))
    assert {r["id"]: r for r in runs if r["id"] in {f["id"] for f in first}}.keys() == {f["id"] for f in first}
    assert "12 runs (" in out.stdout and f"{12 - len(first)} new" in out.stdout


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_stops_cleanly_and_keeps_what_finished(tmp_path, sig):
    db = tmp_path / "r.sqlite"
    # As from a terminal: a shell running the suite in the background (`cmd &`, nohup) makes its
    # children ignore SIGINT, and Python then installs no KeyboardInterrupt handler at all; with a
    # handler here (not SIG_IGN) the child starts with SIGINT at its default, as from a terminal.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        proc = subprocess.Popen([sys.executable, "-m", "tests.fault_planners", "run", EMPTY, "--planners", "slow",
                                 "--seeds", "40", "--set", "slow.delay=0.1", "--jobs", "2", "--db", str(db),
                                 "--output", "json"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
    finally:
        signal.signal(signal.SIGINT, previous)
    for _ in range(2):
        assert proc.stdout.readline()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "--resume" in err and "Traceback" not in err
    (e,) = list_experiments(db)
    assert e["state"] == "interrupted" and 2 <= e["runs_stored"] < 40


def test_two_concurrent_bench_runs_share_one_database(tmp_path):
    db = tmp_path / "r.sqlite"
    cmd = [sys.executable, "-m", "tests.fault_planners", "run", EMPTY, "--planners", "anytime", "--seeds", "15",
           "--jobs", "1", "--db", str(db)]
    procs = [subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    results = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [err for _, err in results]
    assert len(load_runs(db)) == 30 and len(list_experiments(db)) == 2


def test_json_output_is_one_record_per_run_with_the_path(tmp_path):
    out = bench("run", EMPTY, "--planners", "straight,stuck", "--db", str(tmp_path / "r.sqlite"), "--output", "json")
    assert out.returncode == 0, out.stderr
    recs = [json.loads(line) for line in out.stdout.splitlines()]
    assert sorted(r["planner"] for r in recs) == ["straight", "stuck"]
    for key in ("world", "planner", "params", "seed", "status", "message", "path_length", "performance_index",
                "optimality_ratio", "planning_time", "cpu_time", "min_clearance", "mean_clearance", "path",
                "trace", "correct", "world_hash", "planner_config_hash", "planner_version", "experiment"):
        assert all(key in r for r in recs), key
    straight = next(r for r in recs if r["planner"] == "straight")
    assert straight["path"] == [[5.0, 20.0], [45.0, 20.0]]
    assert "1 failed" in out.stderr


def test_table_output_shows_failures_by_kind_and_the_papers_row(tmp_path, cli):
    doc = json.loads(Path(EMPTY).read_text())
    doc["reference"] = {"path_length": 41.5, "performance_index": 1.04, "time_s": 3.9}
    world = tmp_path / "with_reference.json"
    world.write_text(json.dumps(doc))
    out = cli("run", str(world), "--planners", "straight,raise,anytime", "--seeds", "3",
                "--db", str(tmp_path / "r.sqlite"))
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith("empty  (optimal length 39.5000)")
    row = {ln.split()[0]: ln.split() for ln in lines[3:] if ln.strip() and not ln.startswith("-")}
    assert row["straight"][1:9] == ["1", "1/1", "40.000", "-", "1.000", "-", "1.013", row["straight"][8]]
    assert row["raise"][-2:] == ["error", "1"] and row["anytime"][1:3] == ["3", "3/3"]
    paper = next(ln for ln in lines if ln.startswith("paper"))
    # the paper's PI in the chord convention's column, no opt ratio, its MATLAB time in its own column
    assert paper.split()[1:] == ["-", "-", "41.500", "-", "-", "1.040", "-", "-", "-", "3.90", "(reported)"]
    assert "failed; experiment" in out.stdout


def test_the_optimum_is_computed_once_per_world_and_cached(tmp_path, cli):
    db = tmp_path / "r.sqlite"
    for _ in range(2):
        assert cli("run", EMPTY, "--planners", "straight", "--db", str(db)).returncode == 0
    con = sqlite3.connect(db)
    ((n,),) = con.execute("SELECT COUNT(*) FROM optimal").fetchall()
    assert n == 1
    assert all(r["optimal_length"] == 39.5 for r in load_runs(db))


@pytest.mark.parametrize("args, words", [
    (["run", EMPTY, "--planners", "nope"], "unknown planner 'nope'"),
    (["run", EMPTY, "--planners", "cpu", "--set", "cpu.bogus=1"], "unknown parameter 'bogus'"),
    (["run", EMPTY, "--planners", "cpu", "--set", "cpu.iterations=many"], "expected a number"),
    (["run", EMPTY, "--planners", "cpu", "--set", "iterations=3"], "expected PLANNER.PARAM=VALUE"),
    (["run", EMPTY, "--planners", "cpu", "--set", "straight.x=3"], "planner 'straight' is not in this run"),
    (["run", "worlds/nowhere.json", "--planners", "cpu"], "worlds/nowhere.json: no such file"),
    (["run", EMPTY, "--planners", "cpu", "--budget", "0"], "--budget 0"),
    (["results", "missing.sqlite"], "no such results database"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, cli, args, words):
    out = cli(*args, "--db", str(tmp_path / "r.sqlite")) if args[0] == "run" else cli(*args)
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert words in out.stderr and len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr


def test_bench_results_prints_the_stored_tables(tmp_path, cli):
    db = str(tmp_path / "r.sqlite")
    assert cli("run", EMPTY, U_TRAP, "--planners", "straight", "--db", db).returncode == 0
    out = cli("results", db)
    assert out.returncode == 0, out.stderr
    assert "completed" in out.stdout and "2/2" in out.stdout
    assert "\nempty  (optimal length 39.5000)" in out.stdout and "\nu_trap" in out.stdout
    assert "collision 1" in out.stdout


def test_run_with_report_writes_the_experiments_html_report(tmp_path, cli):
    db, html = str(tmp_path / "r.sqlite"), tmp_path / "out" / "r.html"
    out = cli("run", EMPTY, U_TRAP, "--planners", "straight", "--db", db, "--report", str(html))
    assert out.returncode == 0, out.stderr
    assert f"wrote {html}" in out.stderr
    text = html.read_text()
    assert "<html" in text.lower() and "straight" in text
    assert ">u_trap<" in text or "u_trap" in text.split("<body", 1)[1]


def _children(pid: int) -> list[int]:
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            kids.append(int(stat.parent.name))
    return kids


@pytest.mark.skipif(not Path("/proc").exists(), reason="needs /proc")
def test_workers_do_not_outlive_a_killed_client(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "tests.fault_planners", "run", EMPTY, "--planners", "hang",
                             "--time-limit", "60", "--jobs", "1", "--db", str(tmp_path / "r.sqlite")],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr.readline().strip() == "1 run"  # printed once the workers are ready
        workers = _children(proc.pid)
        assert workers
        time.sleep(1.0)  # the worker is inside plan() now, not waiting on the pipe
    finally:
        proc.kill()
        proc.wait(10)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(Path(f"/proc/{w}").exists() and
                                              "Z" not in Path(f"/proc/{w}/stat").read_text().rsplit(")", 1)[1][:3]
                                              for w in workers if Path(f"/proc/{w}").exists()):
        time.sleep(0.2)
    alive = [w for w in workers if Path(f"/proc/{w}").exists()
             and Path(f"/proc/{w}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"]
    assert not alive, f"worker processes {alive} outlived their client"


def test_an_unknown_executor_is_one_line_and_exit_2(tmp_path, cli):
    out = cli("run", EMPTY, "--planners", "straight", "--executor", "cluster", "--db", str(tmp_path / "r.sqlite"))
    assert out.returncode == 2 and "unknown executor (known: local" in out.stderr


def test_an_executor_is_found_by_name_lazily(tmp_path, monkeypatch):
    from bench import harness

    monkeypatch.setitem(harness.EXECUTORS, "inline", "tests.test_harness:InlineExecutor")
    exp = Experiment((EMPTY,), (PlannerEntry("straight"), PlannerEntry("stuck")), budget=0.2)
    run = run_experiment(exp, str(tmp_path / "r.sqlite"), registry=registry("straight", "stuck"), executor="inline")
    assert sorted(r.status for r in run.records) == ["local_minimum", "success"]
    assert {r.worker for r in run.records} == {"inline"}


class InlineExecutor:
    """An executor in this process (no isolation): the seam a remote executor implements."""

    name = "inline"

    def __init__(self, jobs, registry, preload):
        self.registry = registry

    def start(self, n_tasks):
        pass

    def run(self, tasks):
        from bench.harness import Outcome
        from bench.world import parse_world

        for t in tasks:
            yield Outcome(t, execute_task(t, self.registry, parse_world(t.world_doc, t.world_source)), "inline")

    def close(self):
        pass


def test_the_progress_bar_counts_runs_and_failures(monkeypatch):
    import io

    from bench.record import RunRecord
    from bench.table import Progress

    monkeypatch.setattr("shutil.get_terminal_size", lambda fallback=None: os.terminal_size((200, 24)))
    out = io.StringIO()
    p = Progress(out, tty=True, width=10)
    p.start(5, 4)  # one already stored
    ok = RunRecord("w", "a", {}, 1, "success", correct=True, path_length=1.0, planning_time=0.1)
    bad = RunRecord("w", "b", {}, 2, "collision", correct=False, path_length=1.0, planning_time=0.1)
    for r in (ok, bad):
        p.update(r)
    p.finish()
    text = out.getvalue()
    assert "resuming: 1 of 5 runs already stored, 4 to run" in text
    assert "[#####.....] 2/4 runs  1 failed  ETA " in text and text.endswith("\r\x1b[K")
    plain = io.StringIO()
    q = Progress(plain, tty=False)
    q.start(1, 1)
    q.update(bad.__class__(**{**bad.__dict__, "message": "hit 'o1'"}))
    assert plain.getvalue() == "1 run\n[1/1] w b seed 2: collision  length 1.000  0.100 s  (hit 'o1')\n"


def test_table_summaries_are_medians_over_successful_runs():
    from bench.record import RunRecord
    from bench.table import summarise

    runs = [RunRecord("w", "p", {}, s, "success", correct=True, world_hash="h", path_length=L,
                      performance_index=L / 10, optimality_ratio=L / 9, planning_time=t, cpu_time=t / 2)
            for s, L, t in ((1, 10.0, 0.1), (2, 12.0, 0.2), (3, 14.0, 0.3), (4, 20.0, 0.4))]
    runs.append(RunRecord("w", "p", {}, 5, "collision", correct=False, world_hash="h", path_length=1.0,
                          performance_index=0.1, planning_time=0.5, cpu_time=0.25))
    (s,) = summarise(runs)
    assert (s["runs"], s["correct"], s["successes"]) == (5, 4, 4)
    assert s["length"] == 13.0 and s["length_iqr"] == pytest.approx(15.5 - 11.5)  # numpy's linear quartiles
    assert s["performance_index"] == pytest.approx(1.3) and s["optimality_ratio"] == pytest.approx(13 / 9)
    assert s["planning_time"] == pytest.approx(0.3) and s["cpu_time"] == pytest.approx(0.15)  # all five runs
    assert s["failures"] == {"collision": 1}


def test_table_medians_equal_numpys_without_importing_numpy_ma():
    import numpy as np

    from bench.table import _median

    rng = np.random.default_rng(4)
    for n in [1, 2, 3, 4, 7, 10, 600, 601]:
        xs = list(rng.normal(0, 1e3, n)) + [None, float("nan"), float("inf")]
        assert _median(xs) == float(np.median([x for x in xs if x is not None and np.isfinite(x)]))
        ints = [int(v) for v in rng.integers(-50, 50, n)]
        assert _median(ints) == float(np.median(ints))
    assert _median([None, float("nan")]) is None
    # a one-run table: numpy.ma's import was 30-50 ms of a one-run `bench run`
    code = ("import sys; from bench.table import _median; _median([1.0, 2.0]); "
            "print('numpy.ma' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "False"


# -- judging from ground truth ----------------------------------------------------------------


def test_an_enclosed_world_without_expected_is_judged_from_the_exact_optimum(tmp_path):
    """The label removed, the judge takes the ground truth from `optimal`: its no_solution is a
    proof, tangent_bug's closed loop is one too; a sampling planner's no_solution is not."""
    from bench.registry import default_registry

    doc = json.loads(Path(ROOT / "worlds/classic/enclosed_goal.json").read_text())
    assert doc.pop("expected") == "no_solution"
    doc["name"] = "enclosed_unlabelled"
    unlabelled = tmp_path / "enclosed_unlabelled.json"
    unlabelled.write_text(json.dumps(doc))
    names = ("optimal", "tangent_bug", "dummy_target", "ompl_rrtstar")
    runs = {}
    for world in (unlabelled, ROOT / "worlds/classic/enclosed_goal.json"):
        exp = Experiment((str(world),), tuple(PlannerEntry(n) for n in names), budget=0.5, n_seeds=1)
        run = run_experiment(exp, str(tmp_path / "runs.sqlite"), registry=default_registry(), jobs=1)
        runs[world.stem] = {r.planner: r for r in run.records}
    got = runs["enclosed_unlabelled"]
    assert all(r.expected == "no_solution" for r in got.values())
    assert got["optimal"].status == "no_solution" and got["optimal"].proved and got["optimal"].correct
    tb = got["tangent_bug"]  # its boundary loop closes without a leave point: a proof
    assert tb.status == "no_solution" and tb.proved and tb.correct, tb.message
    rrt = got["ompl_rrtstar"]
    assert rrt.status == "no_solution" and not rrt.proved and not rrt.correct  # found nothing
    assert not got["dummy_target"].correct
    # the same verdicts as with the label
    labelled = runs["enclosed_goal"]
    assert {n: (r.status, r.proved, r.correct) for n, r in got.items()} == \
           {n: (r.status, r.proved, r.correct) for n, r in labelled.items()}
    stored = load_runs(str(tmp_path / "runs.sqlite"))
    assert {(r["planner"], r["proved"], r["correct"]) for r in stored if r["world"] == "enclosed_unlabelled"} == \
           {(n, r.proved, r.correct) for n, r in got.items()}


def test_a_reachable_world_is_judged_from_the_optimum_too(tmp_path):
    from bench.registry import default_registry

    exp = Experiment((EMPTY,), (PlannerEntry("optimal"), PlannerEntry("dummy_target")), budget=0.5, n_seeds=1)
    run = run_experiment(exp, str(tmp_path / "runs.sqlite"), registry=default_registry(), jobs=1)
    assert [(r.planner, r.expected, r.correct, r.proved) for r in run.records] == \
           [("optimal", "success", True, False), ("dummy_target", "success", True, False)]


def test_an_old_database_gets_the_new_columns(tmp_path):
    """The additive migration: a runs table without ``proved`` and ``expected`` gains them."""
    db = tmp_path / "old.sqlite"
    exp = Experiment((EMPTY,), (PlannerEntry("straight"),), budget=0.2, n_seeds=1)
    run_experiment(exp, str(db), registry=registry("straight"), jobs=1)
    con = sqlite3.connect(db)
    con.execute("ALTER TABLE runs DROP COLUMN proved")
    con.execute("ALTER TABLE runs DROP COLUMN expected")
    con.commit()
    con.close()
    assert [r["proved"] for r in load_runs(str(db))] == [False]
    run_experiment(Experiment((EMPTY,), (PlannerEntry("straight"),), budget=0.2, seeds=(7,)), str(db),
                   registry=registry("straight"), jobs=1)
    assert sorted(r["seed"] for r in load_runs(str(db))) == [1, 7]


class EnvironmentPlanner:
    """Straight to the goal, with the value of NAVBENCH_TEST_MARK in its worker in the trace."""

    description = "test planner"
    stochastic = False
    defaults: dict = {}  # noqa: RUF012

    def __init__(self, **params):
        self.params = params

    def plan(self, world, seed, budget):
        from bench.planner import PlanResult
        from tests.fault_planners import straight

        return PlanResult(straight(world), "success", 0.0, trace={
            "mark": os.environ.get("NAVBENCH_TEST_MARK"), "pid": os.getpid(), "parent": os.getppid(),
            "sigterm_default": signal.getsignal(signal.SIGTERM) == signal.SIG_DFL,
            "faulthandler": __import__("faulthandler").is_enabled(), "numpy_ma": "numpy.ma" in sys.modules,
            "frozen": __import__("gc").get_freeze_count()})


def _marks(n: int = 1) -> list[dict]:
    from bench.registry import Registry

    reg = Registry(builtin=False, entry_points=False)
    reg.register("env", "tests.test_harness:EnvironmentPlanner", origin="tests")
    w = load_world(EMPTY)
    ex = LocalExecutor(jobs=1, registry=reg, start_method="template")
    try:
        tasks = [Task(i, w.content_hash, EMPTY, "env", {}, 1, 1.0, 20.0, world_to_dict(w)) for i in range(n)]
        return [o.result["trace"] for o in ex.run(tasks)]
    finally:
        ex.close()


def test_workers_are_forked_from_one_template_and_see_the_current_environment(monkeypatch):
    # forked from the template: two executors' workers share a parent that is not this process
    monkeypatch.setenv("NAVBENCH_TEST_MARK", "first")
    (a,), (b,) = _marks(), _marks()
    assert a["mark"] == b["mark"] == "first"
    assert a["parent"] == b["parent"] != os.getpid() and a["pid"] != b["pid"]
    # a fork inherits the template's environment, not the client's: a change means a new template
    monkeypatch.setenv("NAVBENCH_TEST_MARK", "second")
    (c,) = _marks()
    assert c["mark"] == "second" and c["parent"] != a["parent"]


@pytest.mark.parametrize("method", ["template", "fork"])
def test_a_worker_respawned_after_a_crash_is_forked_from_the_same_template(method):
    w = load_world(EMPTY)
    doc = world_to_dict(w)
    reg = registry("abort", "hang")
    reg.register("env", "tests.test_harness:EnvironmentPlanner", origin="tests")
    tasks = [Task(i, w.content_hash, EMPTY, name, {}, 1, 0.2, 1.0 if name == "hang" else 20.0, doc)
             for i, name in enumerate(["env", "abort", "env", "hang", "env"])]
    ex = LocalExecutor(jobs=1, registry=reg, start_method=method)
    assert ex.start_method == method
    try:
        outs = sorted(ex.run(tasks), key=lambda o: o.task.index)
    finally:
        ex.close()
    assert [o.result["status"] for o in outs] == ["success", "error", "success", "timeout", "success"]
    assert "SIGABRT" in outs[1].result["message"]  # the parent relays the real cause of death
    first, mid, last = (outs[i].result["trace"] for i in (0, 2, 4))
    assert len({first["pid"], mid["pid"], last["pid"]}) == 3 and first["parent"] == mid["parent"] == last["parent"]
    # a template's workers are its children; workers forked from the client are the client's
    assert (first["parent"] == os.getpid()) == (method == "fork")
    assert first["sigterm_default"] and last["sigterm_default"]
    # pytest enabled a fault handler in this process: a worker keeps none, whichever way it started
    if not os.environ.get("PYTHONFAULTHANDLER"):
        assert not first["faulthandler"] and not last["faulthandler"]
    # a worker forked from the client keeps what it inherited out of its garbage collections
    # (frozen at the fork); the client itself is thawed again
    assert (first["frozen"] > 0 and last["frozen"] > 0) == (method == "fork")
    assert gc.get_freeze_count() == 0


FORK_PROBE = """
import json, os, signal, sys, threading, types
from bench.harness import LocalExecutor, Task
from bench.registry import Registry
from bench.world import load_world, world_to_dict

reg = Registry(builtin=False, entry_points=False)
reg.register("env", "tests.test_harness:EnvironmentPlanner", origin="tests")
w = load_world(sys.argv[1])
signal.signal(signal.SIGTERM, lambda *a: None)  # as `bench run` does: a worker must not keep it
out = {}

def probe(case):
    ex = LocalExecutor(jobs=1, registry=reg)
    try:
        (o,) = ex.run([Task(0, w.content_hash, sys.argv[1], "env", {}, 1, 1.0, 20.0, world_to_dict(w))])
        t = o.result["trace"]
        # numpy.ma (imported by numpy on the first np.unique) is there before a worker's first
        # run, not imported inside its planning time, whichever way the worker started
        out[case] = [ex.start_method, t["parent"] == os.getpid(), t["sigterm_default"], t["numpy_ma"]]
    finally:
        ex.close()

probe("clean")
sys.modules["ompl"] = types.ModuleType("ompl")
probe("ompl")
del sys.modules["ompl"]
stop = threading.Event()
th = threading.Thread(target=stop.wait)
th.start()
probe("thread")
stop.set()
th.join()
probe("clean again")
import tests.test_harness  # the planner's own module, imported in the client
probe("planner module")
print(json.dumps(out))
"""


def test_workers_fork_from_the_client_only_when_it_holds_nothing_a_worker_must_not_copy():
    proc = subprocess.run([sys.executable, "-c", FORK_PROBE, EMPTY], cwd=ROOT, capture_output=True, text=True, check=False,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out == {"clean": ["fork", True, True, True], "ompl": ["template", False, True, True],
                   "thread": ["template", False, True, True], "clean again": ["fork", True, True, True],
                   "planner module": ["template", False, True, True]}


def test_fork_unsafe_reason_names_what_makes_a_fork_unsafe(monkeypatch):
    import threading
    import types

    import bench

    monkeypatch.setattr(threading, "active_count", lambda: 1)
    monkeypatch.delitem(sys.modules, "ompl", raising=False)
    assert bench.fork_unsafe_reason() is None
    assert bench.fork_unsafe_reason([__name__]) == f"{__name__} is imported"
    assert bench.fork_unsafe_reason(["not.a.module.anyone.imported"]) is None
    monkeypatch.setitem(sys.modules, "ompl", types.ModuleType("ompl"))
    assert bench.fork_unsafe_reason() == "ompl is imported"
    monkeypatch.delitem(sys.modules, "ompl")
    monkeypatch.setattr(threading, "active_count", lambda: 3)
    assert bench.fork_unsafe_reason() == "3 threads are running"
    monkeypatch.setattr(sys, "platform", "darwin")
    assert bench.fork_unsafe_reason() == "fork is not safe on darwin"


@pytest.mark.parametrize(("method", "early"), [("fork", 1), ("template", 0)])
def test_prestart_forks_one_worker_early_only_from_the_client(method, early):
    # run_experiment calls prestart() before it loads the worlds: a worker forked from the client
    # imports its planners meanwhile; a template's would make the client wait for the template
    w = load_world(EMPTY)
    ex = LocalExecutor(jobs=2, registry=registry("straight"), start_method=method)
    try:
        ex.prestart()
        assert len(ex.workers) == early
        ex.prestart()  # once
        assert len(ex.workers) == early
        tasks = [Task(i, w.content_hash, EMPTY, "straight", {}, i, 1.0, 20.0, world_to_dict(w)) for i in range(3)]
        outs = list(ex.run(tasks))
    finally:
        ex.close()
    assert sorted(o.task.index for o in outs) == [0, 1, 2] and {o.result["status"] for o in outs} == {"success"}
    assert not ex.workers


def test_an_unknown_start_method_is_refused():
    with pytest.raises(ValueError, match="start_method 'vfork'"):
        LocalExecutor(jobs=1, registry=registry("straight"), start_method="vfork")


def test_a_new_template_never_ends_another_executors_live_workers(monkeypatch):
    from bench.registry import Registry

    reg = Registry(builtin=False, entry_points=False)
    reg.register("env", "tests.test_harness:EnvironmentPlanner", origin="tests")
    w = load_world(EMPTY)
    tasks = [Task(i, w.content_hash, EMPTY, "env", {}, 1, 1.0, 20.0, world_to_dict(w)) for i in range(3)]
    monkeypatch.setenv("NAVBENCH_TEST_MARK", "one")
    first = LocalExecutor(jobs=1, registry=reg, start_method="template")
    try:
        (a,) = [o.result for o in first.run(tasks[:1])]
        monkeypatch.setenv("NAVBENCH_TEST_MARK", "two")
        second = LocalExecutor(jobs=1, registry=reg, start_method="template")  # first still has a live worker on the template
        try:
            (c,) = [o.result for o in second.run(tasks[2:])]
            time.sleep(1.5)  # longer than a worker's parent-watch period
            (b,) = [o.result for o in first.run(tasks[1:2])]
        finally:
            second.close()
    finally:
        first.close()
    assert a["status"] == b["status"] == c["status"] == "success"
    assert a["trace"]["pid"] == b["trace"]["pid"]  # the first executor's worker lived on


PLATFORM_PROBE = """
import json, platform, subprocess
real = subprocess.Popen
def refuse(*a, **k):
    raise AssertionError("a subprocess was started")
subprocess.Popen = refuse  # a fresh interpreter: platform's caches are empty
from bench.harness import cpu_text, platform_text
got = [platform_text(), cpu_text()]
subprocess.Popen = real
print(json.dumps([got, [platform.platform(), platform.processor() or platform.machine()]]))
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the subprocess-free path is Linux's")
def test_the_experiments_platform_and_cpu_are_platforms_own_text_without_its_subprocess():
    # platform.platform() and platform.processor() run `uname -p` (10-15 ms of each bench run)
    proc = subprocess.run([sys.executable, "-c", PLATFORM_PROBE], cwd=ROOT, capture_output=True, text=True,
                          check=False, timeout=60)
    assert proc.returncode == 0, proc.stderr
    got, want = json.loads(proc.stdout)
    assert got == want


CAPTURE_PROBE = """
import json, os, sys, threading
from bench.harness import _StdoutCapture
cap = _StdoutCapture()
out = []
os.write(1, b"a" * 10)
print("print", end="")  # Python's buffer is flushed by take()
out.append(cap.take())
out.append(cap.take())  # nothing since
# more than the pipe holds, from another thread: the drain thread keeps the writer going
t = threading.Thread(target=lambda: os.write(1, b"x" * 300_000 + b"tail"))
t.start()
t.join()
out.append(cap.take())
for i in range(200):  # each take() returns exactly what came since the one before
    os.write(1, str(i).encode())
    got = cap.take()
    assert got == (len(str(i)), str(i)), (i, got)
sys.stderr.write(json.dumps(out))
"""


def test_a_workers_stdout_capture_returns_exactly_what_was_printed_since_the_last_take():
    proc = subprocess.run([sys.executable, "-c", CAPTURE_PROBE], cwd=ROOT, capture_output=True, text=True,
                          check=False, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == ""  # fd 1 went to the capture
    first, empty, big = json.loads(proc.stderr)
    assert first == [15, "aaaaaaaaaaprint"] and empty == [0, ""]
    assert big[0] == 300_004 and big[1].endswith("xtail") and len(big[1]) == 4000
