"""Exports of stored runs: CSV, JSON (an array), JSON Lines (the records of ``bench run --format jsonl``)
and OMPL benchmark logs.

The OMPL log follows the format that ``ompl_benchmark_statistics`` (ompl.tools.readBenchmarkLog)
reads into a Planner Arena database: one log per world (an OMPL "experiment" is one problem),
one block per planner configuration, one line per run. OMPL's status enum has no local minimum
and no collision, so those are extra boolean columns (``local_minimum``, ``collision``) and the
status says what OMPL would: a local minimum is an approximate solution, a collision an unknown
status, an error a crash, a no_solution an infeasible problem. The logs are of one navbench
experiment: the runs of two experiments (other budgets, other code) are never merged into one
OMPL experiment, whose seeds would then repeat.

The CSV, JSON and JSON Lines writers take a path or an open text stream (``sys.stdout``).
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import re
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

from bench import __version__
from bench.errors import NavbenchError
from bench.record import SCALAR_FIELDS, json_line, jsonable

__all__ = ["FORMATS", "OMPL_STATUS", "ExportError", "export_csv", "export_json", "export_jsonl", "export_ompl_logs",
           "neutralise_formula", "ompl_log", "ompl_log_paths"]

FORMATS = ("csv", "json", "jsonl", "ompl-log")


class ExportError(NavbenchError):
    """Runs that cannot be exported as asked (an OMPL log of several experiments, ...)."""


@contextlib.contextmanager
def _writing(target: str | Path | IO[str], newline: str | None = None) -> Iterator[IO[str]]:
    """``target`` itself when it is a stream (left open), else the file opened for writing."""
    if hasattr(target, "write"):
        yield target  # type: ignore[misc]
        return
    with open(target, "w", encoding="utf-8", newline=newline) as f:
        yield f

# ompl::base::PlannerStatus::StatusType, in its order (the enum line of a benchmark log)
OMPL_STATUS_NAMES = ("Unknown status", "Invalid start", "Invalid goal", "Unrecognized goal type", "Timeout",
                     "Approximate solution", "Exact solution", "Crashed", "Abort", "Infeasible")
OMPL_STATUS = {"success": 6, "local_minimum": 5, "timeout": 4, "error": 7, "no_solution": 9, "collision": 0}

# (column in the log, SQL type, how to get it from a record)
_OMPL_PROPERTIES: list[tuple[str, str, Any]] = [
    ("time", "REAL", lambda r: r["planning_time"]),
    ("cpu time", "REAL", lambda r: r["cpu_time"]),
    ("solved", "BOOLEAN", lambda r: r["status"] == "success"),
    ("approximate solution", "BOOLEAN", lambda r: r["status"] == "local_minimum"),
    ("correct solution", "BOOLEAN", lambda r: bool(r["correct"])),
    ("status", "ENUM", lambda r: OMPL_STATUS[r["status"]]),
    ("local minimum", "BOOLEAN", lambda r: r["status"] == "local_minimum"),
    ("collision", "BOOLEAN", lambda r: r["status"] == "collision"),
    ("solution length", "REAL", lambda r: r["path_length"]),
    ("solution clearance", "REAL", lambda r: r["min_clearance"]),
    ("solution mean clearance", "REAL", lambda r: r["mean_clearance"]),
    ("solution cover clearance", "REAL", lambda r: r["min_cover_clearance"]),
    ("solution smoothness", "REAL", lambda r: r["smoothness"]),
    ("solution total turning", "REAL", lambda r: r["total_turning"]),
    ("solution cusps", "INTEGER", lambda r: r["cusps"]),
    ("solution max curvature", "REAL", lambda r: r["max_curvature"]),
    ("performance index", "REAL", lambda r: r["performance_index"]),
    ("optimality ratio", "REAL", lambda r: r["optimality_ratio"]),
    ("seed", "INTEGER", lambda r: r["seed"]),
    ("dummy targets", "INTEGER", lambda r: r.get("dummy_targets")),
]


def export_json(records: Sequence[Mapping], path: str | Path | IO[str]) -> None:
    """A JSON array of run records (paths and traces included), one record per line."""
    with _writing(path) as f:
        f.write("[\n")
        f.writelines(json_line(jsonable(dict(r))) + (",\n" if i + 1 < len(records) else "\n") for i, r in enumerate(records))
        f.write("]\n")


def export_jsonl(records: Sequence[Mapping], path: str | Path | IO[str]) -> None:
    """JSON Lines: one run record (path and trace included) per line, as ``bench run --format jsonl``
    streams them, so that one reader takes both."""
    with _writing(path) as f:
        f.writelines(json_line(jsonable(dict(r))) + "\n" for r in records)


# OWASP's CSV-injection rule: a text cell starting with one of these is a formula to a spreadsheet
FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")


def neutralise_formula(text: str) -> str:
    """A text cell that a spreadsheet would run as a formula (``=cmd|...``), prefixed with a
    quote so that it shows as text (OWASP, "CSV Injection"); other text unchanged."""
    return "'" + text if text.startswith(FORMULA_STARTS) else text


def export_csv(records: Sequence[Mapping], path: str | Path | IO[str]) -> None:
    """One row per run: every scalar field, params as JSON (paths and traces are in the JSON export).
    Text cells that a spreadsheet would take for a formula are neutralised (numbers stay numbers)."""
    cols = ["id", *SCALAR_FIELDS, "params"]
    with _writing(path, newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in records:
            row = []
            for c in cols:
                v = r.get(c)
                if c == "params":
                    v = json.dumps(jsonable(v), sort_keys=True)
                elif isinstance(v, bool):
                    v = int(v)
                elif v is None or (isinstance(v, float) and not math.isfinite(v)):
                    v = ""
                if isinstance(v, str):
                    v = neutralise_formula(v)
                row.append(v)
            w.writerow(row)


def _value(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    return str(v)


def _one_line(s: str) -> str:
    return re.sub(r"\s+", " ", str(s)).strip()


def ompl_log(world_doc: Mapping, records: Sequence[Mapping], experiment: Mapping | None = None) -> str:
    """The OMPL benchmark log of one world's runs (every planner configuration as one planner)."""
    experiment = experiment or {}
    groups: dict[tuple[str, str], list[Mapping]] = {}
    for r in sorted(records, key=lambda r: (r["seed"], r["id"])):
        groups.setdefault((r.get("label") or r["planner"], r["planner_config_hash"]), []).append(r)
    labels = [label for label, _ in groups]
    # one OMPL planner per configuration; a label with several configurations gets its hash
    planners = {(label if labels.count(label) == 1 else f"{label}#{h[:6]}"): rs
                for (label, h), rs in groups.items()}
    counts = {len(rs) for rs in planners.values()}
    budgets = {r["budget"] for r in records if r.get("budget")}
    total = sum(r["planning_time"] or 0.0 for r in records)
    started = min((r["started"] for r in records if r.get("started")), default="")
    from bench.report import public_paths  # a shared log names no path of the machine that wrote it

    command = experiment.get("command")
    setup = {"world": world_doc, "experiment": experiment.get("id"),
             "command": public_paths(command) if command else command}
    lines = [
        f"navbench version {__version__}",
        f"Experiment {_one_line(world_doc.get('name', records[0]['world']))}",
        "1 experiment properties",
        f"world_hash VARCHAR(32) = {records[0]['world_hash']}",
        f"Running on {_one_line(records[0].get('host') or 'unknown')}",
        f"Starting at {started}",
        "<<<|", json.dumps(jsonable(setup), sort_keys=True), "|>>>",
        "<<<|", _one_line(experiment.get("cpu") or experiment.get("platform") or ""), "|>>>",
        f"{min(r['seed'] for r in records)} is the random seed",
        f"{max(budgets) if budgets else 0.0!r} seconds per run",
        "0 MB per run",
    ]
    if len(counts) == 1:
        lines.append(f"{counts.pop()} runs per planner")
    lines += [f"{total!r} seconds spent to collect the data",
              "1 enum types", "status|" + "|".join(OMPL_STATUS_NAMES),
              f"{len(planners)} planners"]
    for label, rs in planners.items():
        params = rs[0].get("params") or {}
        lines.append(_one_line(label))
        lines.append(f"{len(params) + 2} common properties")
        lines.append(f"planner = {rs[0]['planner']}")
        lines.append(f"version = {rs[0].get('planner_version') or ''}")
        lines += [f"{k} = {_one_line(json.dumps(jsonable(v)))}" for k, v in sorted(params.items())]
        lines.append(f"{len(_OMPL_PROPERTIES)} properties for each run")
        lines += [f"{name} {typ}" for name, typ, _ in _OMPL_PROPERTIES]
        lines.append(f"{len(rs)} runs")
        lines += ["".join(_value(get(r)) + "; " for _, _, get in _OMPL_PROPERTIES) for r in rs]
        if any(r.get("progress") for r in rs):
            lines += ["2 progress properties for each run", "time REAL", "best cost REAL", f"{len(rs)} runs"]
            for r in rs:
                seen: set[float] = set()
                samples = []
                for t, c in r.get("progress") or []:
                    if t in seen:  # the progress table's key is (run, time)
                        continue
                    seen.add(t)
                    samples.append(f"{_value(float(t))},{_value(c)},;")
                lines.append("".join(samples))
        lines.append(".")
    return "\n".join(lines) + "\n"


def _slug(s: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", s).strip("_") or "world"


def _by_world(records: Sequence[Mapping]) -> dict[str, list[Mapping]]:
    experiments = sorted({str(r.get("experiment")) for r in records})
    if len(experiments) > 1:
        raise ExportError(f"OMPL logs are of one experiment; these runs are of {len(experiments)} "
                          f"({', '.join(experiments[:4])}{', ...' if len(experiments) > 4 else ''}): "
                          "choose one (bench export -e REF)")
    by_world: dict[str, list[Mapping]] = {}
    for r in records:
        by_world.setdefault(r["world_hash"], []).append(r)
    return by_world


def ompl_log_paths(records: Sequence[Mapping], worlds: Mapping[str, Mapping], path: str | Path) -> dict[str, Path]:
    """world hash -> the log file for it: ``path`` itself for one world, else
    ``STEM.WORLD-HASH6.log`` beside ``path`` (``HASH6``: the first six hex digits of the world's
    content hash, so two worlds of one name do not overwrite each other)."""
    by_world = _by_world(records)
    path = Path(path)
    out = {}
    for wh, rs in by_world.items():
        name = (worlds.get(wh) or {}).get("name", rs[0]["world"])
        out[wh] = path if len(by_world) == 1 else path.with_name(
            f"{path.stem}.{_slug(str(name))}-{wh[:6]}{path.suffix or '.log'}")
    return out


def export_ompl_logs(records: Sequence[Mapping], worlds: Mapping[str, Mapping], path: str | Path,
                     experiments: Mapping[str, Mapping] | None = None) -> list[Path]:
    """One OMPL log per world of one experiment, named by :func:`ompl_log_paths`; runs of
    several experiments are an :class:`ExportError` (their seeds would merge)."""
    by_world = _by_world(records)
    targets = ompl_log_paths(records, worlds, path)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    out = []
    experiments = experiments or {}
    for wh, rs in by_world.items():
        doc = worlds.get(wh) or {"name": rs[0]["world"]}
        targets[wh].write_text(ompl_log(doc, rs, experiments.get(rs[0].get("experiment"))), encoding="utf-8")
        out.append(targets[wh])
    return out
