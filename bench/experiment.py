"""Experiments: which worlds, which planner configurations, which seeds, what budget.

An experiment comes from the ``bench run`` command line or from a TOML file
(``format = "navbench-experiment/1"``)::

    format = "navbench-experiment/1"
    name = "paper"
    worlds = ["../worlds/model1.json", "../worlds"]   # files or folders, relative to this file
    budget = 1.0          # seconds per run
    seeds = 10            # seeds 1..10 for stochastic planners, seed 1 for deterministic ones
    # seeds = [3, 7]      # or exactly these seeds for every planner
    # budget_iterations = 4000  # optional: every planner with an ``iterations`` parameter (the
    #                           # OMPL ones) stops after this many iterations: bit-identical reruns

    [[planners]]
    name = "dummy_target"
    label = "dummy_target (k1=90)"   # optional display name
    params = { k1 = 90 }              # over the defaults and the world's preset
    # seeds = [1, 2]                  # optional, this planner only

Every problem is one line naming the file and the key, e.g.
``experiments/x.toml: planners[1].params: expected a table, got 3``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bench.errors import NavbenchError as CLIError

__all__ = ["DEFAULT_SEEDS", "FORMAT", "SEED_MAX", "Experiment", "ExperimentError", "PlannerEntry",
           "check_params", "check_planners", "check_seconds", "check_seeds", "load_experiment"]

FORMAT = "navbench-experiment/1"
DEFAULT_SEEDS = 10  # seeds per stochastic planner unless told otherwise
DEFAULT_BUDGET = 1.0
# Seeds are whole numbers 0..SEED_MAX: every planner's own generator takes them as they are, with
# no wrap-around that would make two seeds the same sample (OMPL's seed is a positive 32-bit
# value, 1 + seed here; numpy's generators take any of them; SQLite stores them exactly).
SEED_MAX = 2**31 - 1


def check_seeds(seeds: Any, where: str) -> None:
    """Every seed a whole number in 0..SEED_MAX; one :class:`ExperimentError` line naming ``where``."""
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s <= SEED_MAX:
            raise ExperimentError(f"{where}: seed {s!r} is outside the seed range 0..{SEED_MAX}")


def check_seconds(value: Any, where: str) -> float:
    """A budget or time limit: a positive finite number of seconds (the same rule for the command
    line and experiment files); one :class:`ExperimentError` line naming ``where`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < float("inf"):
        if where.startswith("--"):  # a command-line option: named with its value, as typed
            raise ExperimentError(f"{where} {value:g}: expected a positive finite number of seconds")
        raise ExperimentError(f"{where}: expected a positive finite number of seconds, got {value!r}")
    return float(value)


TOP_KEYS = {"format", "name", "description", "worlds", "planners", "seeds", "budget", "time_limit",
            "budget_iterations"}
PLANNER_KEYS = {"name", "label", "params", "seeds"}


class ExperimentError(CLIError):
    """An experiment file is invalid: ``FILE: KEY: problem``."""


@dataclass(frozen=True)
class PlannerEntry:
    """One planner configuration of an experiment: a registry name and parameter overrides."""

    name: str
    params: Mapping[str, Any] = field(default_factory=dict)
    label: str = ""
    seeds: tuple[int, ...] | None = None


@dataclass(frozen=True)
class Experiment:
    """What to run. ``seeds`` (explicit, for every planner) wins over ``n_seeds`` (stochastic only)."""

    worlds: tuple[str, ...]
    planners: tuple[PlannerEntry, ...]
    name: str = ""
    description: str = ""
    budget: float = DEFAULT_BUDGET
    seeds: tuple[int, ...] | None = None
    n_seeds: int = DEFAULT_SEEDS
    time_limit: float | None = None
    source: str = ""
    # An iteration limit for every planner with an ``iterations`` parameter (None: the budget
    # alone): an iteration-terminated run gives the same path on every rerun.
    budget_iterations: int | None = None

    def seeds_for(self, entry: PlannerEntry, stochastic: bool) -> tuple[int, ...]:
        """A planner entry's seeds: its own, else the experiment's explicit list, else 1..n_seeds
        for a stochastic planner and seed 1 for a deterministic one (its result cannot depend on it)."""
        if entry.seeds is not None:
            return entry.seeds
        if self.seeds is not None:
            return self.seeds
        return tuple(range(1, (self.n_seeds if stochastic else 1) + 1))

    def to_dict(self) -> dict:
        return {"name": self.name, "description": self.description, "worlds": list(self.worlds),
                "planners": [{"name": p.name, "label": p.label, "params": dict(p.params),
                              "seeds": list(p.seeds) if p.seeds is not None else None}
                             for p in self.planners],
                "budget": self.budget, "seeds": list(self.seeds) if self.seeds is not None else None,
                "n_seeds": self.n_seeds, "time_limit": self.time_limit, "source": self.source,
                "budget_iterations": self.budget_iterations}


def _fail(source: str, key: str, problem: str):
    raise ExperimentError(f"{source}: {key}: {problem}" if key else f"{source}: {problem}")


def _seeds(v: Any, source: str, key: str) -> tuple[tuple[int, ...] | None, int | None]:
    """(explicit seeds, count): an int is a count, a list is explicit seeds."""
    if isinstance(v, bool):
        _fail(source, key, f"expected a number of seeds or a list of seeds, got {v!r}")
    if isinstance(v, int):
        if v < 1:
            _fail(source, key, f"expected at least 1 seed, got {v}")
        if v > SEED_MAX:
            _fail(source, key, f"{v} seeds: seeds 1..N must stay in the seed range 0..{SEED_MAX}")
        return None, v
    if isinstance(v, list) and v and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in v):
        if len(set(v)) != len(v):
            _fail(source, key, f"repeated seed in {v}")
        check_seeds(v, f"{source}: {key}")
        return tuple(v), None
    _fail(source, key, f"expected a number of seeds or a non-empty list of non-negative whole numbers, got {v!r}")


def _positive(v: Any, source: str, key: str) -> float:
    return check_seconds(v, f"{source}: {key}")


def parse_experiment(doc: Mapping[str, Any], source: str = "<experiment>") -> Experiment:
    """Validate a decoded TOML document. World paths are taken relative to the file's folder."""
    for k in doc:
        if k not in TOP_KEYS:
            _fail(source, k, f"unknown key (allowed: {', '.join(sorted(TOP_KEYS))})")
    if doc.get("format") != FORMAT:
        if "format" not in doc:
            _fail(source, "format", f'missing; add format = "{FORMAT}" at the top of the file')
        _fail(source, "format", f"unsupported format {doc['format']!r}; this navbench reads {FORMAT!r}")
    base = Path(source).parent
    worlds = doc.get("worlds")
    if not isinstance(worlds, list) or not worlds or not all(isinstance(w, str) and w for w in worlds):
        _fail(source, "worlds", f"expected a non-empty list of world files or folders, got {worlds!r}")
    from bench.world import world_files

    resolved = []
    for i, w in enumerate(worlds):
        p = Path(w) if Path(w).is_absolute() else base / w
        if not p.exists():
            _fail(source, f"worlds[{i}]", f"{w!r}: no such file or folder (paths are relative to {base}/)")
        found = world_files([p])
        if not found:
            _fail(source, f"worlds[{i}]", f"{w!r}: folder holds no world files")
        resolved.extend(str(f) for f in found)
    name = doc.get("name", Path(source).stem)
    if not isinstance(name, str):
        _fail(source, "name", f"expected a string, got {name!r}")
    desc = doc.get("description", "")
    if not isinstance(desc, str):
        _fail(source, "description", f"expected a string, got {desc!r}")
    budget = _positive(doc.get("budget", DEFAULT_BUDGET), source, "budget")
    time_limit = _positive(doc["time_limit"], source, "time_limit") if "time_limit" in doc else None
    seeds, n_seeds = _seeds(doc.get("seeds", DEFAULT_SEEDS), source, "seeds")
    budget_iterations = doc.get("budget_iterations")
    if budget_iterations is not None and (isinstance(budget_iterations, bool) or not isinstance(budget_iterations, int)
                                          or budget_iterations < 1):
        _fail(source, "budget_iterations", f"expected a positive whole number of iterations, got {budget_iterations!r}")
    planners_doc = doc.get("planners")
    if not isinstance(planners_doc, list) or not planners_doc:
        _fail(source, "planners", "expected at least one [[planners]] table")
    entries = []
    for i, pd in enumerate(planners_doc):
        key = f"planners[{i}]"
        if not isinstance(pd, dict):
            _fail(source, key, f"expected a table, got {pd!r}")
        for k in pd:
            if k not in PLANNER_KEYS:
                _fail(source, f"{key}.{k}", f"unknown key (allowed: {', '.join(sorted(PLANNER_KEYS))})")
        if not isinstance(pd.get("name"), str) or not pd["name"]:
            _fail(source, f"{key}.name", f"expected a planner name, got {pd.get('name')!r}")
        params = pd.get("params", {})
        if not isinstance(params, dict):
            _fail(source, f"{key}.params", f"expected a table of parameters, got {params!r}")
        label = pd.get("label", "")
        if not isinstance(label, str):
            _fail(source, f"{key}.label", f"expected a string, got {label!r}")
        own_seeds = None
        if "seeds" in pd:
            own, count = _seeds(pd["seeds"], source, f"{key}.seeds")
            own_seeds = own if own is not None else tuple(range(1, count + 1))
        entries.append(PlannerEntry(pd["name"], dict(params), label, own_seeds))
    labels = [e.label or e.name for e in entries]
    for i, lab in enumerate(labels):
        if labels.index(lab) != i:
            _fail(source, f"planners[{i}]", f"a second configuration of {lab!r} needs its own label")
    return Experiment(tuple(resolved), tuple(entries), name, desc, budget, seeds,
                      n_seeds or DEFAULT_SEEDS, time_limit, source, budget_iterations)


def load_experiment(path: str | Path) -> Experiment:
    """Read and validate an experiment TOML file; one-line :class:`ExperimentError` on a problem."""
    from bench.world import WorldError, read_text

    source = str(path)
    try:
        # the one reader of input files: regular files only, size-limited (a FIFO does not hang)
        text = read_text(path, what="experiment file")
    except WorldError as e:
        raise ExperimentError(str(e)) from None
    import tomllib  # here, not at the top: a `bench run WORLD.json` reads no TOML (7 ms of its start-up)

    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ExperimentError(f"{source}: invalid TOML: {e}") from None
    return parse_experiment(doc, source)


def check_params(cls: type, name: str, params: Mapping[str, Any]) -> dict:
    """``params`` resolved against planner class ``cls`` (known names, types, declared ranges)
    and then the planner built with them, so that a value only its constructor refuses
    (``potential_field.model=foo``, ``dummy_target.signs=sideways``) is refused here, before
    any run is stored, instead of becoming an error run. Raises
    :class:`bench.planner.ParamError` with the one-line reason; returns the resolved parameters."""
    from bench.planner import ParamError, resolve_params

    resolved = resolve_params(name, cls.defaults, params, ranges=getattr(cls, "ranges", None))
    try:
        cls(**resolved)
    except ParamError:
        raise
    except (ValueError, TypeError) as err:  # a constructor's own check, in its own words
        raise ParamError(f"{name}: {err}") from None
    except Exception as err:  # noqa: BLE001  a plugin whose constructor fails for any reason
        raise ParamError(f"{name}: cannot be built with {dict(params)!r}: {type(err).__name__}: {err}") from None
    return resolved


def check_planners(exp: Experiment, registry) -> None:
    """Every planner is known, every parameter valid and every planner buildable with its
    parameters, named by the file's key on failure."""
    from bench.planner import ParamError
    from bench.registry import UnknownPlanner

    for i, e in enumerate(exp.planners):
        where = f"{exp.source}: planners[{i}]" if exp.source else f"planner {e.name!r}"
        try:
            if not e.params:
                # The declared defaults, read without importing the planner (a test builds every
                # built-in with them); only given parameters need the planner built to be checked.
                registry.meta(e.name)
                continue
            cls = registry.get(e.name)
        except UnknownPlanner as err:
            raise ExperimentError(f"{where}.name: {err}") from None
        except Exception as err:  # noqa: BLE001  a plugin that cannot even be imported
            raise ExperimentError(f"{where}.name: planner {e.name!r} cannot be loaded: "
                                  f"{type(err).__name__}: {err}") from None
        try:
            check_params(cls, e.name, e.params)
        except ParamError as err:
            raise ExperimentError(f"{where}.params: {err}") from None
