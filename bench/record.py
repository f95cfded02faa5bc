"""The flat, frozen record of one run: (world, planner configuration, seed) and every metric.

One vocabulary everywhere: the field names below are the keys of ``bench run --output json``,
the columns of the results database, the keys of ``bench export --format json`` and what the
report reads. Fields are added freely; the core ones are never renamed.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

__all__ = ["BLOB_FIELDS", "SCALAR_FIELDS", "RunRecord", "config_hash", "jsonable"]


@dataclass(frozen=True)
class RunRecord:
    """One run. ``None`` means "not defined for this run" (no usable path, no obstacles, ...)."""

    # identity
    world: str
    planner: str
    params: Mapping[str, Any]
    seed: int
    status: str  # success, local_minimum, collision, timeout, no_solution, error (judged by the harness)
    message: str = ""
    label: str = ""  # the planner's display name in an experiment (defaults to the planner name)
    world_hash: str = ""
    planner_config_hash: str = ""
    planner_version: str = ""
    experiment: str = ""
    budget: float | None = None
    claimed_status: str = ""  # what the planner said before the harness judged it
    correct: bool = False  # success on a reachable world, proved no_solution on an unreachable one
    proved: bool = False  # a no_solution from a planner that declares itself complete and proves it
    expected: str = ""  # the ground truth judged against: the world's label, else the exact optimum's answer
    # path quality (from the path and the world, never from the planner)
    path_length: float | None = None
    performance_index: float | None = None  # path_length / |goal - start| (the paper's PI)
    # the paper's own convention (Tables I-IV): chords between the planner's segment starts, the
    # last to the goal point T; successful runs of planners whose trace reports segments
    chord_length: float | None = None
    chord_performance_index: float | None = None  # chord_length / |goal - start|
    optimality_ratio: float | None = None  # path_length / shortest length to the goal disk
    optimal_length: float | None = None
    min_clearance: float | None = None  # to the obstacle bodies, robot centre, along the resampled path
    mean_clearance: float | None = None  # arc-length-weighted
    min_cover_clearance: float | None = None  # to the safety ellipses (negative inside)
    mean_cover_clearance: float | None = None
    total_turning: float | None = None  # sum |wrapped heading change|, radians
    angle_over_length: float | None = None  # total_turning / path_length, rad per unit length
    cusps: int | None = None  # heading changes above pi/3
    max_curvature: float | None = None  # max over vertices of 2 |turn| / (a + b)
    smoothness: float | None = None  # ompl::geometric::PathGeometric::smoothness
    path_points: int = 0
    # compute time, measured around plan() inside the worker
    planning_time: float | None = None  # wall seconds
    cpu_time: float | None = None  # CPU seconds of the worker and its children during plan()
    planner_time: float | None = None  # the planner's own claim (PlanResult.planning_time)
    setup_time: float | None = None  # worker seconds to receive and parse the world before plan() (not limited)
    # planner-specific figures taken from the trace
    dummy_targets: int | None = None
    segments: int | None = None
    lyapunov_share: float | None = None
    # provenance
    navbench_version: str = ""
    host: str = ""
    worker: str = ""  # which executor slot ran it (results must not depend on it)
    started: str = ""  # ISO 8601 UTC
    finished: str = ""
    time_limit: float | None = None  # the hard limit per run, seconds
    memory_limit: int | None = None  # address-space limit per run, bytes (None: none)
    conditions: str = ""  # hash of what besides the configuration can change a result (--resume's key)
    # bulky parts (stored compressed, in their own tables)
    path: tuple = ()  # [[x, y], ...] or [[x, y, theta], ...]
    trace: Mapping[str, Any] = field(default_factory=dict)
    progress: tuple = ()  # anytime progress: [[time_s, best_cost], ...]

    def to_dict(self) -> dict[str, Any]:
        return self._plain(trace_as_is=False)

    def to_json_line(self) -> str:
        """``json_line(self.to_dict())``, the same text, without jsonable's walk of a trace that
        is plain already (a worker makes it so): orjson writes a non-finite float as null, as
        jsonable makes it None. 0.3 ms a run of model4/dummy_target's 600-point trace."""
        if type(self.trace) is dict and plain_types(self.trace):
            try:
                return json_line(self._plain(trace_as_is=True))
            except ValueError:  # a non-finite float beside an int beyond 64 bits: the general way
                pass
        return json_line(self.to_dict())

    def _plain(self, trace_as_is: bool) -> dict[str, Any]:
        # A shallow dict: jsonable builds new containers anyway, so deep-copying every field
        # first (dataclasses.asdict) only doubled the work; a numpy path becomes lists in one
        # tolist() call instead of one jsonable call per coordinate.
        skip = ("path", "trace") if trace_as_is else ("path",)
        d = {name: getattr(self, name) for name in _FIELD_NAMES if name not in skip}
        d["params"] = dict(self.params)
        d["progress"] = [list(p) for p in self.progress]
        plain = jsonable(d)
        if trace_as_is:
            plain["trace"] = self.trace
        path = self.path
        plain["path"] = jsonable(path) if isinstance(path, np.ndarray) else jsonable([list(p) for p in path])
        return {name: plain[name] for name in _FIELD_NAMES}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> RunRecord:
        names = {f.name for f in fields(cls)}
        kw = {k: v for k, v in d.items() if k in names}
        kw["path"] = tuple(tuple(p) for p in kw.get("path") or ())
        kw["progress"] = tuple(tuple(p) for p in kw.get("progress") or ())
        return cls(**kw)


_FIELD_NAMES = tuple(f.name for f in fields(RunRecord))
BLOB_FIELDS = ("params", "path", "trace", "progress")
SCALAR_FIELDS = tuple(f.name for f in fields(RunRecord) if f.name not in BLOB_FIELDS)


def jsonable(x: Any) -> Any:
    """Plain JSON values: numpy scalars and arrays to Python, non-finite floats to None."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, (str, int, bool)) or x is None:
        return x
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray) and (x.dtype.kind in "biu" or (x.dtype.kind == "f" and np.isfinite(x).all())):
        return x.tolist()  # already plain: Python ints, bools or finite floats
    tolist = getattr(x, "tolist", None)  # numpy scalars and arrays
    if tolist is not None:
        return jsonable(tolist())
    return str(x)


_SCALARS = frozenset({str, int, float, bool, type(None)})


def plain_types(x: Any) -> bool:
    """Whether ``x`` is made of dicts with str keys, lists, tuples and str, int, float, bool and
    None only (those exact types): then its JSON and ``jsonable(x)``'s are the same values
    wherever a writer takes it at all (non-finite floats aside, which jsonable makes None)."""
    if type(x) is dict:
        for k, v in x.items():
            if type(k) is not str or (type(v) not in _SCALARS and not plain_types(v)):
                return False
        return True
    if type(x) is list or type(x) is tuple:
        # a list of numbers (most of a trace) by its set of element types, one C-level pass
        return set(map(type, x)) <= _SCALARS or all(type(v) in _SCALARS or plain_types(v) for v in x)
    return type(x) in _SCALARS


def json_line(x: Any) -> str:
    """The JSON text of ``jsonable``'s output ``x`` on one line, as `bench run --output json`
    streams each run and `bench export -f jsonl` writes it: orjson's compact text (floats
    shortest round-trip, as Python's repr, exponents as ``1e-7``), which formats a 475-point
    path some 20 times faster than json.dumps (0.48 ms of the client's 0.71 ms per run). What
    orjson refuses (an int beyond 64 bits) is json.dumps's, compact too."""
    import orjson

    try:
        return orjson.dumps(x).decode()
    except TypeError:
        return json.dumps(x, separators=(",", ":"), allow_nan=False)


def _finite_or_named(x: Any) -> Any:
    """Non-finite floats as the strings "inf", "-inf", "nan", so that they stay distinct in a hash."""
    if isinstance(x, float) and not math.isfinite(x):
        return repr(x)
    if isinstance(x, Mapping):
        return {k: _finite_or_named(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite_or_named(v) for v in x]
    return x


def config_hash(planner: str, version: str, params: Mapping[str, Any]) -> str:
    """Content hash of a planner configuration: name, version and resolved parameters."""
    doc = json.dumps({"planner": planner, "version": version, "params": jsonable(_finite_or_named(dict(params)))},
                     sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(doc.encode()).hexdigest()[:16]
