"""`bench plan FILE --planner NAME`: plan once and print what the run defines (length and PI of a success)."""

from __future__ import annotations

import json

NAME = "plan"
HELP = "run one planner on one world and print its status, and the path length and PI of a success"
FORMATS = {"text": "a status line and, for a success, length, PI and time",
           "json": "the run as one JSON object on one line"}


def setup_arguments(parser) -> None:
    from bench.commands._common import add_format, add_output, add_set

    parser.add_argument("world", help="a navbench-world/1 JSON file")
    parser.add_argument("--planner", default="optimal", help="registered planner name (default: optimal)")
    parser.add_argument("--seed", type=int, default=1, help="the run's seed (default: 1)")
    parser.add_argument("--budget", type=float, default=1.0, metavar="SECONDS",
                        help="planning time budget in seconds (default: 1)")
    add_limit_arguments(parser)
    add_set(parser, bare=True)
    add_format(parser, FORMATS, "text")
    add_output(parser, "where the result goes")


def add_limit_arguments(parser) -> None:
    """--time-limit and --memory-limit, as for `bench run` (the run is made in a worker process)."""
    parser.add_argument("--time-limit", type=float, default=None, metavar="SECONDS",
                        help="hard limit before the worker is killed (default 2 x budget + 10)")
    parser.add_argument("--memory-limit", default="2G", metavar="SIZE",
                        help="address-space limit of the run, e.g. 512M or 4G ('none' for no limit)")


def limits(args) -> tuple[float, float | None, int | None]:
    """(budget, time limit, memory limit) from the arguments, each checked (one line, exit 2)."""
    from bench.commands.run import parse_size
    from bench.experiment import check_seconds

    budget = check_seconds(args.budget, "--budget")
    limit = check_seconds(args.time_limit, "--time-limit") if args.time_limit is not None else None
    return budget, limit, parse_size(args.memory_limit)


def run(args) -> int:
    import bench

    # the worker forks from this process when that is safe (bench.harness.LocalExecutor); else the
    # worker template imports beside this process's own imports and the world's loading
    if bench.fork_unsafe_reason():
        bench.template_context()
    from bench.commands._common import old_format, parse_set, text_output
    from bench.harness import plan_isolated
    from bench.record import jsonable
    from bench.world import load_world

    old_format(args, {"text": "text", "json": "json"})
    settings = parse_set(args.set, planner=args.planner).get(args.planner, {})
    if settings:  # a value the planner refuses is one line here, not an error run
        from bench.experiment import check_params
        from bench.registry import default_registry

        check_params(default_registry().get(args.planner), args.planner, settings)
    world = load_world(args.world)
    budget, limit, memory = limits(args)
    r = plan_isolated(world, args.planner, settings, seed=args.seed, budget=budget,
                      time_limit=limit, memory_limit=memory)
    m = {"world": world.name, "status": r["status"], "message": r.get("message", ""),
         "path_length": r.get("path_length"), "performance_index": r.get("performance_index"),
         "planning_time": r.get("planner_time"), "planner": args.planner, "seed": args.seed,
         "wall_time": r.get("planning_time"), "setup_time": r.get("setup_time")}
    with text_output(args.output) as out:
        if args.format == "json":
            out.write(json.dumps(jsonable(m)) + "\n")
        else:
            out.write("\n".join(text_lines(m, world.straight_distance)) + "\n")
    return 0


def text_lines(m: dict, straight_distance: float) -> list[str]:
    """The text result, with only what this status defines: a length and a PI belong to a
    success; a failed run shows how far it went, labelled partial, and only if it moved."""
    from bench.cli import terminal_text

    lines = [f"{terminal_text(m['world'])}  planner={terminal_text(m['planner'])}  status={m['status']}"
             + (f"  ({terminal_text(m['message'])})" if m["message"] else "")]
    ms = f"{m['wall_time'] * 1000:.1f} ms" if m["wall_time"] is not None else "-"
    length = m["path_length"]
    if m["status"] == "success" and length is not None:
        pi = m["performance_index"]
        lines.append(f"path length {length:.4f}   PI {'-' if pi is None else f'{pi:.4f}'}   "
                     f"straight distance {straight_distance:.4f}   planning time {ms}")
    else:
        partial = f"partial path length {length:.4f}   " if length else ""
        lines.append(f"{partial}straight distance {straight_distance:.4f}   planning time {ms}")
    return lines
