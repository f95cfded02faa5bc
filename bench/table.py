"""Terminal output of the harness: the per-world result tables and the progress display.

Tables are pure functions of run records (dicts in the record vocabulary, or RunRecords), so
``bench run`` and ``bench results`` print the same thing from the same data.
"""

from __future__ import annotations

import math
import shutil
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import fields, is_dataclass
from typing import Any, TextIO, TypeVar

import numpy as np

from bench.errors import terminal_text

__all__ = ["COMPARABLE", "LEGEND", "RANKING_RULE", "Progress", "as_dict", "count", "format_table", "has_paper_rows",
           "legend", "outcome", "rank", "summarise", "tables", "terminal_text", "world_table"]

FAILURE_ORDER = ("collision", "local_minimum", "proved unreachable", "found nothing", "no_solution", "timeout",
                 "error", "success")
# The ranking rule (README, "Stars and ranking"): correct answers first; path quality decides only
# among planners whose share of correct runs is within COMPARABLE of the best planner's.
COMPARABLE = 0.05
RANKING_RULE = ("planners are ranked by their share of correct runs (success on a reachable world, a proved "
                "no_solution on an unreachable one); among those within 5 percentage points of the best "
                "share, by median optimality ratio (else median length); the exact optimum is the yardstick, "
                "listed first and not ranked on path quality")
_LEGEND_OURS = ("correct: success on a reachable world, proved no_solution on an unreachable one; length (IQR over "
                "seeds), PI = length / |goal - start|, chord PI = the paper's convention (chords between segment "
                "starts, the last to the goal point, / |goal - start|), opt ratio = length / shortest length: "
                "medians over successful runs; time, cpu: median planning time per run; ")
_LEGEND_PAPER = ("paper: the paper's reported figures, its length and PI in its own chord convention, its MATLAB "
                 "ODE45 time in MATLAB s (not comparable with ours), no opt ratio (our optimum is of our "
                 "reconstruction, not its world). ")
LEGEND = _LEGEND_OURS + _LEGEND_PAPER + "Order: " + RANKING_RULE  # with a paper row; see legend()


def legend(paper: bool) -> str:
    """The tables' legend; the "paper:" sentence only when a table has a paper row
    (:func:`has_paper_rows`)."""
    return _LEGEND_OURS + (_LEGEND_PAPER if paper else "") + "Order: " + RANKING_RULE


def count(n: int, noun: str, plural: str | None = None) -> str:
    """``n`` and the noun, singular for exactly one: "1 world", "3 worlds", "0 runs"."""
    return f"{n} {noun if n == 1 else plural or noun + 's'}"



T = TypeVar("T")


def outcome(r: Mapping[str, Any]) -> str:
    """A run's outcome for the failure columns: its status, with no_solution told apart into
    "proved unreachable" (a complete planner's proof) and "found nothing" (no path, no proof)."""
    if r.get("status") == "no_solution":
        return "proved unreachable" if r.get("proved") else "found nothing"
    return str(r.get("status"))


def rank(entries: Sequence[T], correct: Callable[[T], float], quality: Callable[[T], float | None],
         reference: Callable[[T], bool] = lambda e: False) -> tuple[list[T], list[T]]:
    """(order, band): the entries in ranking order, and those ranked on path quality.

    The band: the non-reference entries whose correct share is within COMPARABLE of the best
    one's (none when no entry is ever correct). Order: the reference first, then the band by
    quality (lower is better; unknown last), then everyone else by correct share. A zero in a
    failure column never ranks anyone."""
    ranked = [e for e in entries if not reference(e)]
    top = max((correct(e) for e in ranked), default=0.0)
    band = [e for e in ranked if top > 0 and correct(e) >= top - COMPARABLE - 1e-12]
    in_band = {id(e) for e in band}

    def key(e: T) -> tuple:
        q = quality(e)
        if reference(e):
            return (0, 0.0, 0.0)
        if id(e) in in_band:
            return (1, math.inf if q is None else q, -correct(e))
        return (2, -correct(e), math.inf if q is None else q)

    return sorted(entries, key=key), sorted(band, key=key)


HEADERS = ("planner", "runs", "correct", "length", "IQR", "PI", "chord PI", "opt ratio", "time ms", "cpu ms",
           "MATLAB s", "failures")


def as_dict(r: Any) -> Mapping[str, Any]:
    """A record as a mapping without copying its path (RunRecord or dict)."""
    if is_dataclass(r):
        return {f.name: getattr(r, f.name) for f in fields(r)}
    return r


def _median(xs: Sequence[float]) -> float | None:
    # np.median's value (the middle one, or the mean of the two middle ones) without its first
    # call's import of numpy.ma, 30-50 ms of a one-run `bench run`
    xs = sorted(x for x in xs if x is not None and math.isfinite(x))
    if not xs:
        return None
    m = len(xs) // 2
    return float(xs[m]) if len(xs) % 2 else float((float(xs[m - 1]) + float(xs[m])) / 2)


def _iqr(xs: Sequence[float]) -> float | None:
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    if len(xs) < 2:
        return None
    q1, q3 = np.percentile(xs, [25, 75])
    return float(q3 - q1)


def _fmt(x: float | None, digits: int = 3) -> str:
    if x is None:
        return "-"
    return f"{x:.{digits}f}"


def summarise(records: Iterable[Any]) -> list[dict[str, Any]]:
    """One summary per (world, planner label), in first-seen order: counts, medians over the
    successful runs for length, PI and optimality ratio, medians over all runs for time."""
    groups: dict[tuple[str, str], list[Mapping]] = {}
    for r in map(as_dict, records):
        groups.setdefault((r["world_hash"] or r["world"], r.get("label") or r["planner"]), []).append(r)
    out = []
    for (wh, label), rs in groups.items():
        ok = [r for r in rs if r["status"] == "success"]
        failures: dict[str, int] = {}
        for r in rs:
            if not r["correct"]:
                failures[outcome(r)] = failures.get(outcome(r), 0) + 1
        out.append({
            "world": rs[0]["world"], "world_hash": wh, "label": label, "planner": rs[0]["planner"],
            "runs": len(rs), "correct": sum(bool(r["correct"]) for r in rs), "successes": len(ok),
            "length": _median([r["path_length"] for r in ok]), "length_iqr": _iqr([r["path_length"] for r in ok]),
            "performance_index": _median([r["performance_index"] for r in ok]),
            "chord_performance_index": _median([r.get("chord_performance_index") for r in ok]),
            "optimality_ratio": _median([r["optimality_ratio"] for r in ok]),
            "planning_time": _median([r["planning_time"] for r in rs]),
            "cpu_time": _median([r["cpu_time"] for r in rs]),
            "failures": {k: failures[k] for k in FAILURE_ORDER if k in failures},
            "optimal_length": next((r["optimal_length"] for r in rs if r.get("optimal_length")), None),
            "expected": next((r["expected"] for r in rs if r.get("expected")), None),
        })
    return out


def format_table(headers: Sequence[str], rows: Sequence[Sequence[str]], right: Iterable[int] = ()) -> str:
    """A plain aligned text table (numbers right-aligned in the columns ``right``)."""
    right = set(right)
    widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) if rows else len(str(h))
              for i, h in enumerate(headers)]
    def line(cells):
        return "  ".join(str(c).rjust(w) if i in right else str(c).ljust(w)
                         for i, (c, w) in enumerate(zip(cells, widths))).rstrip()
    return "\n".join([line(headers), line(["-" * w for w in widths]), *map(line, rows)])


def _reference_entries(reference: Mapping[str, Any]) -> list[tuple[str, Mapping[str, Any]]]:
    entries = []
    if any(k in reference for k in ("path_length", "performance_index", "time_s")):
        entries.append(("paper", reference))
    for k, v in reference.items():
        if isinstance(v, Mapping) and any(x in v for x in ("path_length", "performance_index", "time_s")):
            entries.append((f"paper: {k}", v))
    return entries


def has_paper_rows(records: Iterable[Any], world_docs: Mapping[str, Mapping] | None = None) -> bool:
    """Whether :func:`tables` of these records shows a paper row (a world with the paper's figures)."""
    docs = world_docs or {}
    hashes = {as_dict(r)["world_hash"] for r in records}
    return any(_reference_entries((docs.get(h) or {}).get("reference") or {}) for h in hashes)


def _reference_rows(reference: Mapping[str, Any]) -> list[list[str]]:
    """The paper's own figures: top-level (path_length, performance_index, time_s) or keyed by planner.

    The paper's length and PI are sums of chords to the target (its Tables I-IV), so they go in
    the chord convention's place; there is no opt ratio (our optimum is that of our
    reconstruction, not of the paper's unpublished world) and the MATLAB time has its own column."""
    rows = []
    for label, ref in _reference_entries(reference):
        t = ref.get("time_s")
        rows.append([label, "-", "-", _fmt(ref.get("path_length")), "-", "-", _fmt(ref.get("performance_index")),
                     "-", "-", "-", _fmt(t, 2) if isinstance(t, (int, float)) else "-", "(reported)"])
    return rows


def world_table(summaries: Sequence[Mapping[str, Any]], world_doc: Mapping[str, Any] | None = None) -> str:
    """One world's table: planners as rows, the paper's reported figures as extra rows."""
    rows = []
    order, _ = rank(summaries, lambda s: s["correct"] / s["runs"] if s["runs"] else 0.0,
                    lambda s: s["optimality_ratio"] if s["optimality_ratio"] is not None else s["length"],
                    lambda s: s["planner"] == "optimal")
    for s in order:
        fails = ", ".join(f"{k} {v}" for k, v in s["failures"].items()) or "-"
        rows.append([terminal_text(s["label"]), str(s["runs"]), f"{s['correct']}/{s['runs']}", _fmt(s["length"]),
                     _fmt(s["length_iqr"]), _fmt(s["performance_index"]), _fmt(s.get("chord_performance_index")),
                     _fmt(s["optimality_ratio"]),
                     _fmt(None if s["planning_time"] is None else s["planning_time"] * 1000, 1),
                     _fmt(None if s["cpu_time"] is None else s["cpu_time"] * 1000, 1), "-", fails])
    world = summaries[0]["world"] if summaries else "?"
    opt = next((s["optimal_length"] for s in summaries if s["optimal_length"]), None)
    ref = (world_doc or {}).get("reference") or {}
    rows.extend(_reference_rows(ref))
    title = terminal_text(world) + (f"  (optimal length {opt:.4f})" if opt else "")
    if world_doc and world_doc.get("expected") == "no_solution":
        title += "  (expected: no_solution)"
    elif any(s.get("expected") == "no_solution" for s in summaries):
        title += "  (expected: no_solution, proved by the exact optimum)"
    return title + "\n" + format_table(HEADERS, rows, right=range(1, 11))


def tables(records: Iterable[Any], world_docs: Mapping[str, Mapping] | None = None) -> str:
    """A table per world, in the order the worlds first appear."""
    by_world: dict[str, list] = {}
    for s in summarise(records):
        by_world.setdefault(s["world_hash"], []).append(s)
    world_docs = world_docs or {}
    return "\n\n".join(world_table(ss, world_docs.get(wh)) for wh, ss in by_world.items())


class Progress:
    """Runs done, failures so far and ETA: a redrawn bar on a terminal, plain lines otherwise."""

    def __init__(self, stream: TextIO | None = None, tty: bool | None = None, width: int = 28):
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.width = width
        self.total = self.done = self.failed = self.skipped = 0
        self.t0 = time.monotonic()
        self._drawn = False

    def start(self, planned: int, to_run: int) -> None:
        self.total, self.skipped = to_run, planned - to_run
        self.t0 = time.monotonic()
        if self.skipped:
            self._line(f"resuming: {self.skipped} of {count(planned, 'run')} already stored, {to_run} to run")
        elif not self.tty:
            self._line(count(to_run, "run"))

    def _line(self, text: str) -> None:
        if self._drawn:
            self.stream.write("\r\x1b[K")
            self._drawn = False
        self.stream.write(text + "\n")
        self.stream.flush()

    def eta(self) -> str:
        if not self.done:
            return "--:--"
        left = (time.monotonic() - self.t0) / self.done * (self.total - self.done)
        m, s = divmod(round(left), 60)
        return f"{m // 60}:{m % 60:02d}:{s:02d}" if m >= 60 else f"{m}:{s:02d}"

    def update(self, rec: Any) -> None:
        r = as_dict(rec)
        self.done += 1
        if not r["correct"]:
            self.failed += 1
        if self.tty:
            frac = self.done / self.total if self.total else 1.0
            bar = "#" * int(frac * self.width) + "." * (self.width - int(frac * self.width))
            text = (f"[{bar}] {self.done}/{count(self.total, 'run')}  {self.failed} failed  ETA {self.eta()}  "
                    f"{terminal_text(r['world'])} {terminal_text(r.get('label') or r['planner'])} #{r['seed']}")
            columns = shutil.get_terminal_size((100, 24)).columns
            self.stream.write("\r\x1b[K" + text[: max(10, columns - 1)])  # a wrapped line cannot be redrawn
            self.stream.flush()
            self._drawn = True
        else:
            length = f"  length {r['path_length']:.3f}" if r["path_length"] is not None else ""
            t = r["planning_time"]
            self._line(f"[{self.done}/{self.total}] {terminal_text(r['world'])} "
                       f"{terminal_text(r.get('label') or r['planner'])} seed {r['seed']}: "
                       f"{r['status']}{length}" + (f"  {t:.3f} s" if t is not None else "")
                       + (f"  ({terminal_text(r['message'])})" if r["status"] not in ("success",) and r["message"]
                          else ""))

    def finish(self) -> None:
        if self._drawn:
            self.stream.write("\r\x1b[K")
            self._drawn = False
        self.stream.flush()
