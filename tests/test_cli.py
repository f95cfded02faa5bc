"""The `bench` command line: validate, show, planners, help; one line per bad file, no traceback."""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys

import pytest

from bench.cli import main
from tests.common import CLASSIC, ROOT, minimal_doc, mutate, write_world


def bench(*args: str, cwd=ROOT) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "bench", *args], capture_output=True, text=True, check=False,
                          cwd=cwd, env=env, timeout=120)


def test_help():
    r = bench("--help")
    assert r.returncode == 0 and "usage: bench" in r.stdout
    for command in ("worlds", "planners", "plan"):
        assert command in r.stdout


def test_no_command_prints_help_and_fails(capsys):
    assert main([]) == 2
    assert "usage: bench" in capsys.readouterr().out


def test_validate_bundled_classic_worlds():
    r = bench("worlds", "validate", *[str(p.relative_to(ROOT)) for p in CLASSIC])
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == len(CLASSIC)
    assert all(line.startswith("ok  worlds/classic/") for line in lines)
    assert "Traceback" not in r.stderr


def test_validate_bad_files_one_line_each(tmp_path):
    good = minimal_doc()
    bad = {
        "json.json": '{"format": "navbench-world/1",\n  "name": "x",,}',
        "nan.json": json.dumps(good).replace('"center": [10, 5]', '"center": [NaN, 5]'),
        "huge.json": json.dumps(good).replace('"radius": 0.5', '"radius": 1e999'),
        "axes.json": mutate(good, "obstacles[0].ellipse.semi_axes", [-1, 2]),
        "format.json": mutate(good, "format", "navbench-world/0"),
        "dup.json": mutate(good, "obstacles[2].id", "e"),
        "start.json": mutate(good, "start", [10, 5]),
        "key.json": mutate(good, "obstacles[1].circle.colour", "red"),
        "poly.json": mutate(good, "obstacles[2].polygon", [[0, 0], [1, 1], [2, 2]]),
        "list.json": [1, 2],
    }
    paths = [write_world(tmp_path, name, doc) for name, doc in bad.items()]
    ok = write_world(tmp_path, "ok.json", good)
    r = bench("worlds", "validate", *map(str, paths), str(ok), str(tmp_path / "missing.json"))
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    err = r.stderr.splitlines()
    assert len(err) == len(bad) + 1 + 1  # one per bad file, the missing file, the summary
    assert err[-1] == f"{len(bad) + 1} of {len(bad) + 2} world files are invalid"
    by_file = {line.split(": ")[0]: line for line in err[:-1]}
    assert set(by_file) == {str(p) for p in paths} | {str(tmp_path / "missing.json")}
    expect = {
        "json.json": "invalid JSON at line 2, column 15",
        "nan.json": "obstacles[0].ellipse.center: expected finite numbers, got [NaN, 5]",
        "huge.json": "obstacles[1].circle.radius: expected a finite number, got Infinity",
        "axes.json": "obstacles[0].ellipse.semi_axes: expected two positive numbers, got [-1, 2]",
        "format.json": "format: unsupported format",
        "dup.json": "obstacles[2].id: duplicate id 'e'",
        "start.json": "start: [10.0, 5.0] is inside the cover of obstacle 'e'",
        "key.json": "obstacles[1].circle.colour: unknown key",
        "poly.json": "obstacles[2].polygon: degenerate polygon",
        "list.json": "expected an object",
    }
    for name, words in expect.items():
        assert words in by_file[str(tmp_path / name)], by_file[str(tmp_path / name)]
    assert r.stdout.splitlines() == [f"ok  {ok}  (3 obstacles)"]


def test_validate_warns_but_passes(tmp_path):
    doc = minimal_doc(obstacles=[{"id": "c", "circle": {"center": [5, 5], "radius": 1}}], start=[3.3, 5])
    p = write_world(tmp_path, "near.json", doc)
    assert main(["worlds", "validate", str(p)]) == 0


def test_validate_folder_and_empty_folder(tmp_path, capsys):
    assert main(["worlds", "validate", str(tmp_path)]) == 2
    assert "no world files" in capsys.readouterr().err
    write_world(tmp_path, "a.json", minimal_doc())
    assert main(["worlds", "validate", str(tmp_path)]) == 0


def test_planners_lists_names():
    r = bench("planners")
    assert r.returncode == 0, r.stderr
    names = [line.split()[0] for line in r.stdout.splitlines() if line.strip()]
    for name in ("optimal", "dummy_target", "potential_field", "tangent_bug", "ompl_rrtstar",
                 "ompl:<Planner>"):
        assert name in names


def test_unknown_planner_is_one_line(tmp_path):
    r = bench("plan", "worlds/classic/empty.json", "--planner", "nope")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines() == [r.stderr.strip()]
    assert r.stderr.startswith("bench: unknown planner 'nope'; known planners: ")


@pytest.mark.parametrize("suffix", [".png", ".svg"])
def test_show_writes_a_figure(tmp_path, suffix, capsys):
    out = tmp_path / f"u_trap{suffix}"
    assert main(["worlds", "show", str(ROOT / "worlds/classic/u_trap.json"), "-o", str(out),
                 "--no-optimal"]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    data = out.read_bytes()
    if suffix == ".png":
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    else:
        text = data.decode()
        assert text.lstrip().startswith("<?xml") and "<svg" in text
        # the legend names what is drawn
        for label in ("obstacle", "cover", "start", "goal"):
            assert label in text


def test_show_bad_file_is_one_line(tmp_path):
    p = write_world(tmp_path, "bad.json", mutate(minimal_doc(), "goal", [100, 100]))
    r = bench("worlds", "show", str(p), "-o", str(tmp_path / "x.png"), "--no-optimal")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip() == f"{p}: goal: [100.0, 100.0] is outside the bounds [0.0, 0.0, 20.0, 10.0]"
    assert not (tmp_path / "x.png").exists()


# --- layering: the library's user-facing errors live in bench.errors, not in its command line

def test_the_library_does_not_import_its_command_line():
    code = ("import sys, bench.harness, bench.store, bench.experiment, bench.sweep, bench.report, bench.export; "
            "print(sorted(m for m in sys.modules if m == 'bench.cli' or m.startswith('bench.commands')))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120, check=False)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


def test_every_user_facing_error_is_a_navbench_error_the_cli_maps_to_exit_2(tmp_path, capsys):
    from bench import cli
    from bench.errors import NavbenchError
    from bench.experiment import ExperimentError
    from bench.export import ExportError
    from bench.store import StoreError
    from bench.sweep import SweepError

    assert cli.CLIError is NavbenchError  # the old name still works for existing imports
    for cls in (ExperimentError, ExportError, StoreError, SweepError):
        assert issubclass(cls, NavbenchError) and cls("x").exit_code == 2
    # a library caller catches the one base class
    from bench.store import find_experiment

    with pytest.raises(NavbenchError, match="no such results database"):
        find_experiment(tmp_path / "missing.sqlite", "latest")
    assert main(["results", "--db", str(tmp_path / "missing.sqlite")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("bench: ") and err.count("\n") == 1 and "missing.sqlite" in err


# --- one grammar for every subcommand (README "Command-line grammar"; a test per rule)

EMPTY = str(ROOT / "worlds/classic/empty.json")
SHARED = {"--planners", "--planner", "--set", "--format", "--output", "--db", "--experiment", "--budget"}


def subcommands() -> dict[str, argparse.ArgumentParser]:
    """Every leaf parser: ``{"run": ..., "worlds show": ...}``."""
    from bench.cli import build_parser

    out = {}

    def walk(parser, prefix):
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs:
            out[" ".join(prefix)] = parser
        for a in subs:
            for name, sp in a.choices.items():
                walk(sp, (*prefix, name))

    walk(build_parser(), ())
    return out


def option(parser: argparse.ArgumentParser, flag: str) -> argparse.Action | None:
    return next((a for a in parser._actions if flag in a.option_strings), None)


def with_flag(flag: str) -> list[str]:
    return [name for name, p in subcommands().items() if option(p, flag)]


def readme_grammar() -> tuple[list[str], dict[tuple[str, ...], set[str]]]:
    """The README's grammar table: (commands, {flags of a row: commands ticked})."""
    text = (ROOT / "README.md").read_text()
    block = text.split("<!-- grammar -->")[1].split("<!-- /grammar -->")[0]
    rows = [[c.strip() for c in line.strip().strip("|").split("|")] for line in block.strip().splitlines()]
    commands = [c.strip("`") for c in rows[0][2:]]
    table = {}
    for row in rows[2:]:
        flags = tuple(re.findall(r"(?<![\w-])(--?[a-z][a-z-]*)", row[0].split("`")[1]))
        table[flags] = {c for c, cell in zip(commands, row[2:], strict=True) if cell == "✓"}
    return commands, table


def test_readme_grammar_table_matches_every_parser():
    commands, table = readme_grammar()
    parsers = subcommands()
    assert set(commands) <= set(parsers)
    in_table = {f for flags in table for f in flags if f.startswith("--")}
    assert in_table == SHARED  # the table is the shared flags, each once
    for flags, ticked in table.items():
        for name, p in parsers.items():
            has = [option(p, f) is not None for f in flags]
            if name in ticked:  # a flag in the table exists in that parser, with every spelling shown
                assert all(has), (name, flags)
            else:  # and each shared flag a parser has is ticked in the table
                assert not any(has), (name, flags, "missing from README's grammar table")


@pytest.mark.parametrize("name", ["run", "report"])
def test_planners_takes_comma_lists_and_accumulates(name):
    p = subcommands()[name]
    pos = [EMPTY] if name == "run" else []
    args = p.parse_args([*pos, "--planners", "a,b", "--planners", "c", "--planners", " d , "])
    assert args.planners == ["a", "b", "c", "d"]
    assert p.parse_args(pos).planners == []


@pytest.mark.parametrize("name", with_flag("--planner"))
def test_planner_singular_names_exactly_one(name):
    p = subcommands()[name]
    assert option(p, "--planner").nargs is None and isinstance(option(p, "--planner"), argparse._StoreAction)
    assert name in ("plan", "sweep")


@pytest.mark.parametrize("name", with_flag("--set"))
def test_set_is_planner_dot_param_and_repeatable(name):
    from bench.commands._common import parse_set

    p = subcommands()[name]
    extra = {"run": [], "plan": [], "sweep": ["--planner", "x", "--grid", "a=1,2"]}[name]
    args = p.parse_args([EMPTY, *extra, "--set", "dummy_target.k1=60", "--set", "dummy_target.k2=0.4"])
    assert parse_set(args.set) == {"dummy_target": {"k1": "60", "k2": "0.4"}}


def test_set_param_value_alone_only_for_plans_one_planner():
    from bench.cli import CLIError
    from bench.commands._common import parse_set

    assert parse_set(["k1=60", "dummy_target.k2=0.4"], planner="dummy_target") == {
        "dummy_target": {"k1": "60", "k2": "0.4"}}
    with pytest.raises(CLIError, match="expected PLANNER.PARAM=VALUE, e.g."):
        parse_set(["k1=60"])
    with pytest.raises(CLIError, match="planner 'bug2' is not the one planned"):
        parse_set(["bug2.step=1"], planner="dummy_target")


@pytest.mark.parametrize("setting", ["potential_field.model=foo", "dummy_target.signs=sideways",
                                     "potential_field.nope=1", "tangent_bug.k1=1", "potential_field.zeta=-1"])
@pytest.mark.parametrize("command", ["run", "plan"])
def test_a_bad_set_is_refused_before_anything_is_stored(tmp_path, capsys, command, setting):
    planner = setting.split(".")[0]
    db = tmp_path / "r.sqlite"
    args = (["run", EMPTY, "--planners", "potential_field,dummy_target", "--db", str(db)] if command == "run"
            else ["plan", EMPTY, "--planner", planner])
    assert main([*args, "--set", setting]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("bench: ") and "\n" not in err and "Traceback" not in err
    words = {"model=foo": "potential_field.model: expected one of unicycle, holonomic, got 'foo'",
             "signs=sideways": "dummy_target.signs: expected one of consistent, printed, got 'sideways'",
             "nope=1": "potential_field: unknown parameter 'nope'",
             "k1=1": "tangent_bug" if command == "plan" else "planner 'tangent_bug' is not in this run",
             "zeta=-1": "potential_field.zeta: expected a positive number"}
    assert words[setting.split(".")[1]] in err, err
    assert not db.exists()


@pytest.mark.parametrize("name", with_flag("--format"))
def test_format_is_always_a_format_with_each_choice_explained(name):
    a = option(subcommands()[name], "--format")
    assert a.choices and "-f" in a.option_strings
    for choice in a.choices:
        assert f"{choice}: " in a.help, (name, choice)


@pytest.mark.parametrize("name", with_flag("--output"))
def test_output_is_always_a_path(name):
    a = option(subcommands()[name], "--output")
    assert a.choices is None and a.metavar in ("PATH", "DIR", "WORLD.json") and "-o" in a.option_strings


@pytest.mark.parametrize("name", with_flag("--db"))
def test_db_is_the_database_everywhere_with_one_default(name):
    from bench.commands._common import database
    from bench.store import DEFAULT_DB

    p = subcommands()[name]
    pos = {"run": [EMPTY], "sweep": [EMPTY, "--planner", "x", "--grid", "a=1,2"], "export": ["-f", "csv"]}.get(name, [])
    assert database(p.parse_args([*pos, "--db", "x.sqlite"])) == "x.sqlite"
    assert database(p.parse_args(pos)) == DEFAULT_DB == "results/navbench.sqlite"
    assert "results/navbench.sqlite" in option(p, "--db").help


def test_every_command_that_reads_a_database_takes_an_experiment():
    readers = {name for name, p in subcommands().items() if option(p, "--db") and not option(p, "--planner")
               and name != "run"}
    assert readers == set(with_flag("--experiment")) == {"results", "export", "report"}
    for name in readers:
        a = option(subcommands()[name], "--experiment")
        assert "-e" in a.option_strings and "latest" in a.help and "prefix" in a.help


@pytest.mark.parametrize("name", with_flag("--budget"))
def test_budget_shows_its_default_in_every_help(name):
    assert re.search(r"\(default: [0-9]", option(subcommands()[name], "--budget").help)


@pytest.fixture
def fault_cli(monkeypatch, capsys):
    """main() with the test planners registered; returns (rc, stdout, stderr)."""
    import bench.registry
    from tests.fault_planners import registry

    monkeypatch.setattr(bench.registry, "default_registry", lambda: registry(optimal=True))

    def call(*args):
        rc = main([str(a) for a in args])
        out = capsys.readouterr()
        return rc, out.out, out.err

    return call


@pytest.fixture(scope="module")
def two_experiments(tmp_path_factory):
    """Two experiments of the test planners on the empty world, both named "empty"."""
    from bench.experiment import Experiment, PlannerEntry
    from bench.harness import run_experiment
    from tests.fault_planners import registry

    db = tmp_path_factory.mktemp("grammar") / "r.sqlite"
    for planners in (("straight",), ("straight", "stuck")):
        exp = Experiment((EMPTY,), tuple(PlannerEntry(n) for n in planners), name="empty", budget=0.5)
        run_experiment(exp, str(db), registry=registry(optimal=True), jobs=1)
    return db


@pytest.mark.parametrize("ref", ["latest", "full", "prefix", "name"])
@pytest.mark.parametrize("command", ["results", "export", "report"])
def test_experiment_by_id_prefix_name_or_latest(two_experiments, fault_cli, tmp_path, command, ref):
    from bench.store import list_experiments

    first, second = list_experiments(two_experiments)
    value = {"latest": "latest", "full": second["id"], "prefix": second["id"][:-1], "name": "empty"}[ref]
    extra = {"results": [], "export": ["-f", "jsonl"], "report": ["-o", tmp_path / "r.html"]}[command]
    if ref == "name":  # both are named after the world: ambiguous, one line listing both
        rc, _, err = fault_cli(command, "--db", two_experiments, "-e", value, *extra)
        assert rc == 2 and err.count("\n") == 1 and "experiment name 'empty' is ambiguous" in err
        assert first["id"] in err and second["id"] in err
        return
    rc, out, err = fault_cli(command, "--db", two_experiments, "-e", value, *extra)
    assert rc == 0, err
    if command == "results":
        assert second["id"] in out and first["id"] not in out
    elif command == "export":
        recs = [json.loads(line) for line in out.splitlines()]
        assert len(recs) == 2 and {r["experiment"] for r in recs} == {second["id"]}
    else:
        assert second["id"] in (tmp_path / "r.html").read_text()


def test_run_streams_json_lines_and_the_old_output_json_still_works(tmp_path, fault_cli):
    db = tmp_path / "r.sqlite"
    rc, out, err = fault_cli("run", EMPTY, "--planners", "straight,stuck", "--db", db, "--format", "jsonl")
    assert rc == 0, err
    recs = [json.loads(line) for line in out.splitlines()]
    assert sorted(r["planner"] for r in recs) == ["straight", "stuck"] and "failed; experiment" in err
    rc, out2, err = fault_cli("run", EMPTY, "--planners", "straight", "--db", db, "--output", "json")
    assert rc == 0 and json.loads(out2)["planner"] == "straight"
    assert err.splitlines()[0] == "bench: --output json is deprecated; write --format jsonl"
    assert "failed; experiment" in err.splitlines()[-1]  # the summary stays last
    # -o PATH: the records into a file, nothing on stdout
    rc, out3, err = fault_cli("run", EMPTY, "--planners", "straight", "--db", db, "--format", "jsonl",
                              "-o", tmp_path / "runs.jsonl")
    assert rc == 0 and out3 == "" and json.loads((tmp_path / "runs.jsonl").read_text())["planner"] == "straight"


def test_plan_output_dash_is_stdout_and_a_path_is_a_file(tmp_path, capsys):
    assert main(["plan", EMPTY, "--format", "json", "-o", "-"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "success"
    assert main(["plan", EMPTY, "-o", str(tmp_path / "p.txt")]) == 0
    assert capsys.readouterr().out == "" and "status=success" in (tmp_path / "p.txt").read_text()


def test_report_and_show_write_to_stdout_with_dash(two_experiments):
    r = subprocess.run([sys.executable, "-m", "bench", "report", "--db", str(two_experiments), "-o", "-"],
                       capture_output=True, cwd=ROOT, timeout=120, check=False)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(b"<!DOCTYPE html>") and r.stdout.rstrip().endswith(b"</html>")
    r = subprocess.run([sys.executable, "-m", "bench", "worlds", "show", EMPTY, "--no-optimal", "-o", "-"],
                       capture_output=True, cwd=ROOT, timeout=120, check=False)
    assert r.returncode == 0 and r.stdout[:8] == b"\x89PNG\r\n\x1a\n" and b"wrote stdout" in r.stderr


# --- `bench plan` prints only what the run defines

def test_plan_prints_no_length_or_pi_for_a_failed_run():
    from bench.commands.plan import text_lines

    failed = {"world": "u_trap", "planner": "potential_field", "status": "local_minimum", "message": "stuck",
              "path_length": 21.172, "performance_index": 0.5293, "wall_time": 0.004}
    lines = text_lines(failed, 40.0)
    assert lines[1] == "partial path length 21.1720   straight distance 40.0000   planning time 4.0 ms"
    assert "PI" not in "\n".join(lines)
    ok = {**failed, "status": "success", "message": ""}
    assert text_lines(ok, 40.0)[1].startswith("path length 21.1720   PI 0.5293   ")


def test_plan_of_an_unreachable_world_prints_no_zero_length(capsys):
    assert main(["plan", str(ROOT / "worlds/classic/enclosed_goal.json"), "--planner", "optimal"]) == 0
    out = capsys.readouterr().out
    assert "status=no_solution" in out
    assert "0.0000" not in out and "path length" not in out and "PI" not in out.split("\n", 1)[1]


def test_generate_refuses_dash_rather_than_making_a_folder_named_dash(tmp_path, capsys):
    assert main(["worlds", "generate", "trap", "--count", "1", "-o", "-"]) == 2
    assert capsys.readouterr().err.strip() == "bench: -o -: worlds generate writes WORLD.json files into a folder; name one"
    assert not (ROOT / "-").exists()


def test_results_orders_planners_as_bench_run_did_not_as_workers_finished(tmp_path, capsys):
    """Two planners that tie (both failed every run) are listed in the experiment's order, as
    `bench run` printed them, although parallel workers stored the second one first."""
    from bench.record import RunRecord
    from bench.store import Store

    db = tmp_path / "r.sqlite"
    spec = {"planners": [{"name": "zeta_first", "label": ""}, {"name": "alpha_second", "label": ""}]}
    with Store(db) as s:
        s.add_experiment({"id": "e1", "name": "tie", "created": "2026-01-01T00:00:00", "budget": 1.0,
                          "runs_planned": 2, "spec": spec})
        for planner in ("alpha_second", "zeta_first"):  # completion order: the reverse of the experiment's
            s.add_run(RunRecord(world="w", planner=planner, params={}, seed=1, status="error", correct=False,
                                world_hash="wh", planner_config_hash=planner, experiment="e1", message="x"))
    assert main(["results", "--db", str(db)]) == 0
    rows = [line.split()[0] for line in capsys.readouterr().out.splitlines()
            if line.startswith(("zeta_first", "alpha_second"))]
    assert rows == ["zeta_first", "alpha_second"]


def test_run_report_dash_is_refused_because_stdout_carries_the_table(tmp_path, capsys):
    assert main(["run", EMPTY, "--planners", "optimal", "--db", str(tmp_path / "r.sqlite"), "--report", "-"]) == 2
    assert "--report -: the report is a file here" in capsys.readouterr().err
    assert not (tmp_path / "r.sqlite").exists() and not (ROOT / "-").exists()


@pytest.mark.parametrize(("extra", "unsafe", "early"), [([], "2 threads are running", True), ([], None, False),
                                                     (["--executor", "dask"], "2 threads are running", False)])
def test_bench_run_starts_the_worker_template_before_it_loads_anything(monkeypatch, tmp_path, extra, unsafe, early):
    # where workers cannot fork from the client itself, the template's imports then overlap the
    # client's own (numpy, the worlds) instead of following them; where they can, no template starts
    import bench
    import bench.commands.run as run_cmd
    from bench.cli import CLIError

    events = []
    monkeypatch.setattr(bench, "template_context", lambda *a, **k: events.append("template"))
    monkeypatch.setattr(bench, "fork_unsafe_reason", lambda *a, **k: unsafe)

    def build_experiment(args):
        events.append("build")
        raise CLIError("stop here")

    monkeypatch.setattr(run_cmd, "build_experiment", build_experiment)
    world = write_world(tmp_path, "w.json", minimal_doc())
    assert main(["run", str(world), "--planners", "dummy_target", "--db", str(tmp_path / "r.sqlite"), *extra]) == 2
    assert events == (["template", "build"] if early else ["build"])


@pytest.mark.parametrize(("unsafe", "early"), [("ompl is imported", True), (None, False)])
def test_bench_plan_starts_the_worker_template_before_it_loads_the_world(monkeypatch, tmp_path, unsafe, early):
    import bench
    import bench.harness
    from bench.cli import CLIError

    events = []
    monkeypatch.setattr(bench, "template_context", lambda *a, **k: events.append("template"))
    monkeypatch.setattr(bench, "fork_unsafe_reason", lambda *a, **k: unsafe)

    def plan_isolated(*args, **kwargs):
        events.append("plan")
        raise CLIError("stop here")

    monkeypatch.setattr(bench.harness, "plan_isolated", plan_isolated)
    world = write_world(tmp_path, "w.json", minimal_doc())
    assert main(["plan", str(world), "--planner", "dummy_target"]) == 2
    assert events == (["template", "plan"] if early else ["plan"])


def test_the_bench_program_exits_with_mains_code_and_loses_no_output(tmp_path):
    # `python -m bench` (and the console script, bench.cli:command_line) end without the last
    # garbage collections: what the command wrote must still all be there, and the exit code is main's
    db, out = tmp_path / "r.sqlite", tmp_path / "runs.jsonl"
    world = ROOT / "worlds/classic/empty.json"
    proc = subprocess.run([sys.executable, "-m", "bench", "run", str(world), "--planners", "optimal",
                           "--seed", "1", "2", "--db", str(db), "--format", "jsonl", "--output", str(out)],
                          cwd=ROOT, capture_output=True, text=True, check=False, timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = out.read_text().splitlines()
    assert [json.loads(line)["seed"] for line in lines] == [1, 2]
    assert {json.loads(line)["status"] for line in lines} == {"success"}
    assert "2 runs (2 new, 0 already stored), 0 failed" in proc.stderr
    bad = subprocess.run([sys.executable, "-m", "bench", "run", str(tmp_path / "missing.json"), "--db", str(db)],
                         cwd=ROOT, capture_output=True, text=True, check=False, timeout=120)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "missing.json" in bad.stderr


def test_the_console_script_is_command_line():
    import tomllib

    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"bench": "bench.cli:command_line"}
    assert (ROOT / "bench/__main__.py").read_text().count("command_line()") == 1
