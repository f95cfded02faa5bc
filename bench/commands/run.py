"""`bench run WORLD_OR_FOLDER... | EXPERIMENT.toml`: every planner on every world for every seed."""

from __future__ import annotations

import os
import signal
import sys
import textwrap

NAME = "run"
HELP = "benchmark planners on worlds (or an experiment .toml) and store every run"


FORMATS = {"table": "progress on stderr, then a table per world, the legend and a summary",
           "jsonl": "JSON Lines: one run record per line as each run finishes, the summary on stderr"}


def setup_arguments(parser) -> None:
    from bench.commands._common import add_db, add_format, add_output, add_planners, add_set

    parser.add_argument("targets", nargs="+", metavar="WORLD_OR_FOLDER",
                        help="world files and folders, or one experiment .toml file")
    add_planners(parser, "planners to run (default: every registered planner; the ompl:<Planner> "
                         "family only when named)")
    seeds = parser.add_mutually_exclusive_group()
    seeds.add_argument("--seeds", type=int, default=None, metavar="N",
                       help="seeds 1..N for stochastic planners (default 10); deterministic ones run seed 1")
    seeds.add_argument("--seed", type=int, nargs="+", action="extend", default=None, metavar="S",
                       help="exactly these seeds, for every planner")
    parser.add_argument("--budget", type=float, default=None, metavar="SECONDS",
                        help="planning time budget per run (default: 1, or the experiment file's)")
    parser.add_argument("--time-limit", type=float, default=None, metavar="SECONDS",
                        help="hard limit per run before the worker is killed (default 2 x budget + 10)")
    parser.add_argument("--budget-iterations", type=int, default=None, metavar="N",
                        help="stop every planner with an `iterations` parameter (the OMPL ones) after N "
                             "iterations or at the budget: bit-identical reruns (default: the budget alone)")
    parser.add_argument("--memory-limit", default="2G", metavar="SIZE",
                        help="address-space limit per run, e.g. 512M or 4G; a run past it is an error "
                             "run (default 2G; 'none' for no limit)")
    parser.add_argument("--jobs", "-j", type=int, default=None, metavar="N",
                        help="worker processes (default: the number of CPUs)")
    add_db(parser)
    parser.add_argument("--resume", action="store_true",
                        help="skip runs already stored (same world, planner configuration and seed)")
    add_set(parser)
    parser.add_argument("--executor", default="local",
                        help="where runs execute (local: process pool, the default; dask: a Dask cluster)")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:8786",
                        help="with --executor dask: submit to this Dask scheduler (default: a local "
                             "cluster of --jobs workers on 127.0.0.1)")
    add_scheduler_trust_arguments(parser)
    add_format(parser, FORMATS, "table")
    add_output(parser, "where the table or the JSON Lines go")
    parser.add_argument("--report", default=None, metavar="PATH",
                        help="also write the HTML report of this experiment (as `bench report` would)")


def run(args) -> int:
    from bench.commands._common import database, old_format

    old_format(args, {"table": "table", "json": "jsonl"})
    if args.report == "-":  # stdout carries the table or the records; the report needs a file
        from bench.cli import CLIError

        raise CLIError("--report -: the report is a file here; give a PATH (`bench report -o -` writes to stdout)")
    if args.executor == "local" and not getattr(args, "scheduler", None):
        import bench

        # workers fork from this process when it is safe (see bench.harness.LocalExecutor); else
        # the worker template starts importing now, beside this process's own imports (numpy
        # first) and the worlds' loading, instead of after them
        if bench.fork_unsafe_reason():
            bench.template_context()
    registry, exp = build_experiment(args)
    db = database(args)

    def terminate(signum, frame):  # `kill` and `timeout` stop as cleanly as Ctrl-C
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        return _run(args, registry, exp, db)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run(args, registry, exp, db) -> int:
    from bench.commands._common import text_output
    from bench.table import Progress

    with text_output(args.output) as out:  # checked before any run starts
        return _run_to(args, registry, exp, db, Progress(sys.stderr), out)


def _run_to(args, registry, exp, db, progress, out) -> int:
    from bench.harness import run_experiment
    from bench.store import load_worlds
    from bench.table import has_paper_rows, legend, tables

    def on_record(rec) -> None:
        if args.format == "jsonl":
            out.write(rec.to_json_line() + "\n")
            out.flush()
        progress.update(rec)

    executor = args.executor
    if getattr(args, "scheduler", None):
        from bench.cli import CLIError

        if args.executor != "dask":
            raise CLIError(f"--scheduler {args.scheduler}: needs --executor dask")
        executor = dask_executor(args, registry)
    try:
        result = run_experiment(exp, db, registry=registry, jobs=args.jobs, executor=executor,
                                resume=args.resume, on_start=progress.start, on_record=on_record,
                                memory_limit=parse_size(getattr(args, "memory_limit", "2G")),
                                command=" ".join(["bench", *sys.argv[1:]]) if sys.argv else "bench run",
                                blobs=False)  # the table and the summary read scalars only
    except KeyboardInterrupt:
        progress.finish()
        print(f"bench: interrupted; {progress.done} runs finished and stored in {db}; "
              f"`bench run ... --resume` continues", file=sys.stderr)
        return 130
    progress.finish()
    failed = sum(not r.correct for r in result.records)
    n = len(result.records)
    elsewhere = (f", {result.elsewhere} left to another `bench run --resume` running the same experiment"
                 if result.elsewhere else "")
    summary = (f"{n} run{'s' * (n != 1)} ({result.executed} new, {result.skipped} already stored{elsewhere}), "
               f"{failed} failed; experiment {result.experiment} in {db}")
    if args.format == "table":
        worlds = load_worlds(db)
        out.write(tables(result.records, worlds) + "\n\n"
                  + textwrap.fill(legend(has_paper_rows(result.records, worlds)), width=100) + "\n"
                  + summary + "\n")
    else:
        print(summary, file=sys.stderr)
    if args.report:
        from bench.report import write_report

        print(f"wrote {write_report(db, args.report, experiment=result.experiment)}", file=sys.stderr)
    return 0


def add_scheduler_trust_arguments(parser) -> None:
    """TLS certificates for a ``tls://`` --scheduler, and the explicit opt-in for a remote one
    without TLS (see bench.dask_executor: a scheduler can run code in this process)."""
    parser.add_argument("--tls-ca-file", default=None, metavar="PEM",
                        help="with --scheduler tls://...: the CA certificate (else Dask's distributed.comm.tls config)")
    parser.add_argument("--tls-cert", default=None, metavar="PEM", help="with tls://: this client's certificate")
    parser.add_argument("--tls-key", default=None, metavar="PEM", help="with tls://: this client's private key")
    parser.add_argument("--insecure-scheduler", action="store_true",
                        help="allow a --scheduler on another machine without TLS (it and the network can "
                             "run code here; warns)")


def dask_executor(args, registry):
    """The DaskExecutor for ``--scheduler`` with its trust settings (checked on start)."""
    from bench.dask_executor import DaskExecutor, TLSFiles

    tls = TLSFiles(getattr(args, "tls_ca_file", None), getattr(args, "tls_cert", None),
                   getattr(args, "tls_key", None))
    return DaskExecutor(jobs=args.jobs, registry=registry, scheduler=args.scheduler, tls=tls,
                        insecure=getattr(args, "insecure_scheduler", False))


def parse_size(text: str) -> int | None:
    """``"2G"`` -> 2 GiB in bytes (K, M, G, T are powers of 1024; ``none`` or 0: no limit)."""
    from bench.cli import CLIError

    t = str(text).strip().upper().removesuffix("B").removesuffix("I")
    if t in ("NONE", "0", ""):
        return None
    scale = {"K": 1024, "M": 1024**2, "G": 1024**3, "T": 1024**4}.get(t[-1:], 1)
    try:
        value = float(t[:-1] if t[-1:] in "KMGT" else t)
    except ValueError:
        value = float("nan")
    if not (value > 0 and value * scale < 2**62):
        raise CLIError(f"--memory-limit {text}: expected a size such as 512M or 2G, or 'none'")
    return int(value * scale)


def build_experiment(args):
    """The registry and the Experiment that the arguments describe (exit 2 on bad input)."""
    from dataclasses import replace

    from bench.cli import CLIError
    from bench.experiment import (
        SEED_MAX,
        Experiment,
        PlannerEntry,
        check_params,
        check_planners,
        check_seconds,
        check_seeds,
        load_experiment,
    )
    from bench.planner import ParamError
    from bench.registry import UnknownPlanner, default_registry
    from bench.world import world_files

    registry = default_registry()
    named = [n.strip() for item in args.planners for n in item.split(",") if n.strip()]
    tomls = [t for t in args.targets if t.endswith(".toml")]
    if tomls:
        if len(args.targets) != 1:
            raise CLIError("an experiment .toml file is given alone, without world files")
        exp = load_experiment(tomls[0])
        check_planners(exp, registry)
        if named:
            known = {e.label or e.name: e for e in exp.planners} | {e.name: e for e in exp.planners}
            for n in named:
                if n not in known:
                    raise CLIError(f"--planners {n!r}: not in {exp.source} "
                                   f"(it has: {', '.join(e.label or e.name for e in exp.planners)})")
            exp = replace(exp, planners=tuple(e for e in exp.planners if e.name in named or e.label in named))
    else:
        files = world_files(args.targets)
        if not files:
            raise CLIError(f"no world files in {' '.join(args.targets)}")
        if named:
            for n in named:
                registry.spec(n)  # UnknownPlanner lists the known names
            names = list(dict.fromkeys(named))
        else:
            names = []
            for n in registry.names():
                try:
                    registry.get(n)
                except Exception as e:  # noqa: BLE001 - a planner not installed here: say so, run the others
                    print(f"warning: planner {n!r} cannot be loaded ({type(e).__name__}: {e}); skipped",
                          file=sys.stderr)
                    continue
                names.append(n)
            if not names:
                raise CLIError("no planner can be loaded; see `bench planners`")
        stems = [f.stem for f in files]
        name = ", ".join(stems[:3]) + (f" and {len(stems) - 3} more" if len(stems) > 3 else "")
        exp = Experiment(tuple(str(f) for f in files), tuple(PlannerEntry(n) for n in names), name=name)
        check_planners(exp, registry)
    from bench.commands._common import parse_set

    settings = parse_set(args.set)
    entries = list(exp.planners)
    for planner, params in settings.items():
        hits = [i for i, e in enumerate(entries) if planner in (e.name, e.label)]
        if not hits:
            raise CLIError(f"--set {planner}.{next(iter(params))}=...: planner {planner!r} is not in this run "
                           f"(planners: {', '.join(e.label or e.name for e in entries)})")
        for i in hits:
            e = entries[i]
            merged = {**e.params, **params}
            try:
                check_params(registry.get(e.name), e.name, merged)  # built once: its own checks too
            except ParamError as err:
                raise CLIError(f"--set: {err}") from None
            except UnknownPlanner as err:
                raise CLIError(str(err)) from None
            entries[i] = replace(e, params=merged)
    exp = replace(exp, planners=tuple(entries))
    if args.budget is not None:
        exp = replace(exp, budget=check_seconds(args.budget, "--budget"))
    if args.time_limit is not None:
        exp = replace(exp, time_limit=check_seconds(args.time_limit, "--time-limit"))
    if args.budget_iterations is not None:
        if args.budget_iterations < 1:
            raise CLIError(f"--budget-iterations {args.budget_iterations}: expected at least 1")
        exp = replace(exp, budget_iterations=args.budget_iterations)
    if args.seeds is not None:
        if args.seeds < 1:
            raise CLIError(f"--seeds {args.seeds}: expected at least 1")
        if args.seeds > SEED_MAX:
            raise CLIError(f"--seeds {args.seeds}: seeds 1..N must stay in the seed range 0..{SEED_MAX}")
        exp = replace(exp, n_seeds=args.seeds, seeds=None,
                      planners=tuple(replace(e, seeds=None) for e in exp.planners))
    if args.seed:
        if len(set(args.seed)) != len(args.seed) or min(args.seed) < 0:
            raise CLIError(f"--seed {' '.join(map(str, args.seed))}: expected distinct non-negative seeds")
        check_seeds(args.seed, "--seed")
        exp = replace(exp, seeds=tuple(args.seed), planners=tuple(replace(e, seeds=None) for e in exp.planners))
    check_jobs(args.jobs)
    return registry, exp


def check_jobs(jobs: int | None) -> None:
    """``--jobs``: at least 1, at most :func:`bench.harness.max_jobs` (one line, exit 2)."""
    from bench.cli import CLIError
    from bench.harness import JOBS_PER_CPU, max_jobs

    if jobs is None:
        return
    if jobs < 1:
        raise CLIError(f"--jobs {jobs}: expected at least 1")
    if jobs > max_jobs():
        raise CLIError(f"--jobs {jobs}: at most {max_jobs()} ({JOBS_PER_CPU} per CPU, "
                       f"{os.cpu_count() or 1} CPUs here)")
