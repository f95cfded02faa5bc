"""Every registered planner on every bundled world: the contract the harness relies on, through
the public checks of bench.conformance (what `bench check-planner` runs on a plugin)."""

from __future__ import annotations

import numpy as np
import pytest

from bench import conformance
from bench.conformance import BUDGET, Finding, check_planner, check_world
from bench.planner import PlanResult
from bench.registry import Registry
from bench.world import load_world, parse_world
from tests import fault_planners
from tests.common import minimal_doc

WORLDS = conformance.bundled_worlds()
independent_collision = conformance.independent_collision  # tests/test_bug2.py and test_vff.py use it from here
PLANNERS = Registry(entry_points=False).names()


@pytest.fixture(scope="module")
def registry():
    return Registry(entry_points=False)


@pytest.mark.parametrize("world_file", WORLDS, ids=[p.stem for p in WORLDS])
@pytest.mark.parametrize("planner", PLANNERS)
def test_planner_contract(registry, planner, world_file):
    findings = check_world(planner, load_world(world_file), registry)
    assert findings == [], "\n".join(map(str, findings))


def test_every_bundled_world_is_covered():
    names = {p.stem for p in WORLDS}
    assert {"model1", "model2", "model3", "model4", "wall_following"} <= names
    assert {"empty", "u_trap", "long_wall", "narrow_corridor", "overlapping_cluster",
            "rotated_bar", "enclosed_goal"} <= names


# --- the checks themselves: each one fails on a planner that breaks it ----------------------

class Straight(fault_planners.StraightPlanner):
    name = "straight"


class Raise(fault_planners.RaisePlanner):
    name = "raise"


class WrongStart(fault_planners.WrongStartPlanner):
    name = "wrong_start"


class NotAResult(fault_planners.NotAResultPlanner):
    name = "not_a_result"


class Flaky(Straight):
    """A different path on every call, whatever the seed."""

    name = "flaky"
    calls = 0

    def plan(self, world, seed, budget):
        type(self).calls += 1
        return PlanResult(fault_planners.straight(world, 2 + type(self).calls), "success", 0.0)


class Teleport(Straight):
    """Claims no_solution with a path that leaves the bounds: the independent check sees it."""

    name = "teleport"

    def plan(self, world, seed, budget):
        p = fault_planners.straight(world)
        return PlanResult(np.vstack([p[:1], [[world.bounds[2] * 3, world.bounds[3] * 3]]]), "no_solution", 0.0)


class NoVersion(Straight):
    name = "no_version"
    version = None


class ClockStopped(Straight):
    """Like ACO or MPSO on a loaded machine: with the contract's budget the clock stops it first
    (a different path each call, trace "reproducible": false); with ten times the budget it ends
    on its iteration count, the same path for the same seed."""

    name = "clock_stopped"
    stochastic = True
    calls = 0

    def plan(self, world, seed, budget):
        type(self).calls += 1
        if budget < 2 * BUDGET:
            return PlanResult(fault_planners.straight(world, 2 + type(self).calls), "success", 0.0,
                              {"reproducible": False})
        return PlanResult(fault_planners.straight(world, 3), "success", 0.0, {"reproducible": True})


class ClockStoppedAlike(Straight):
    """Says the clock stopped every run, yet repeats itself (as ACO does on enclosed_goal)."""

    name = "clock_stopped_alike"
    stochastic = True

    def plan(self, world, seed, budget):
        return PlanResult(fault_planners.straight(world, 3), "success", 0.0, {"reproducible": False})


class AlwaysClockStopped(Flaky):
    """Says every run was stopped by the clock, whatever the budget."""

    name = "always_clock_stopped"
    stochastic = True

    def plan(self, world, seed, budget):
        r = super().plan(world, seed, budget)
        return PlanResult(r.path, r.status, 0.0, {"reproducible": False})


@pytest.fixture
def faulty():
    r = Registry(builtin=False, entry_points=False)
    for cls in (Straight, Raise, WrongStart, NotAResult, Flaky, Teleport, NoVersion, ClockStopped,
                ClockStoppedAlike, AlwaysClockStopped):
        r.register(cls.name, f"{__name__}:{cls.__name__}")
    return r


@pytest.fixture(scope="module")
def empty_world():
    return parse_world(minimal_doc(obstacles=[]))


@pytest.fixture(scope="module")
def walled_world():
    return parse_world(minimal_doc(obstacles=[{"id": "wall", "ellipse": {"center": [10, 5], "semi_axes": [0.5, 3],
                                                                             "angle": 0}}]))


def checks(findings: list[Finding]) -> list[str]:
    return [f.check for f in findings]


def test_a_conforming_planner_has_no_findings(faulty, empty_world):
    assert check_world("straight", empty_world, faulty) == []


def test_each_check_fails_on_its_fault(faulty, empty_world, walled_world):
    assert checks(check_world("raise", empty_world, faulty)) == ["result"]
    assert "planner bug on purpose" in check_world("raise", empty_world, faulty)[0].message
    assert checks(check_world("not_a_result", empty_world, faulty)) == ["result"]
    # a path that does not start at the start is judged an error by the harness
    assert checks(check_world("wrong_start", empty_world, faulty)) == ["result"]
    # straight through the wall: the independent check names the cover, whatever was claimed
    (f,) = check_world("straight", walled_world, faulty)
    assert (f.check, f.world) == ("collision", walled_world.name) and "'wall'" in f.message
    assert checks(check_world("teleport", empty_world, faulty)) == ["collision"]
    assert checks(check_world("flaky", empty_world, faulty)) == ["determinism"]
    assert checks(check_world("no_version", empty_world, faulty)) == ["protocol"]


def test_a_run_the_clock_stopped_is_checked_again_with_a_larger_budget(faulty, empty_world):
    assert check_world("clock_stopped", empty_world, faulty) == []
    assert check_world("clock_stopped_alike", empty_world, faulty) == []
    (f,) = check_world("always_clock_stopped", empty_world, faulty)
    assert f.check == "determinism" and "'reproducible': false" in f.message


def test_unreachable_goal_claimed_reached(faulty):
    world = parse_world(minimal_doc(obstacles=[], expected="no_solution"))  # a wrong label, as a test of the check
    assert checks(check_world("straight", world, faulty)) == ["unreachable"]


def test_check_planner_on_files_and_values(faulty, empty_world, tmp_path):
    from tests.common import write_world

    path = write_world(tmp_path, "w.json", minimal_doc(obstacles=[]))
    assert check_planner("straight", [path, empty_world], faulty) == []
    with pytest.raises(ValueError, match="no world"):
        check_planner("straight", [], faulty)
    f = check_world("raise", empty_world, faulty)[0]
    assert str(f) == f"raise on {empty_world.name}: result: {f.message}"


def test_check_planner_command(faulty, monkeypatch, tmp_path, capsys):
    from bench import registry as registry_mod
    from bench.cli import main
    from tests.common import write_world

    monkeypatch.setattr(registry_mod, "default_registry", lambda: faulty)
    walled = minimal_doc(obstacles=[{"id": "wall", "ellipse": {"center": [10, 5], "semi_axes": [0.5, 3], "angle": 0}}])
    empty = write_world(tmp_path, "empty.json", minimal_doc(name="empty", obstacles=[]))
    write_world(tmp_path, "walled.json", minimal_doc(name="walled", **{k: v for k, v in walled.items() if k != "name"}))
    assert main(["check-planner", "straight", "--worlds", str(empty)]) == 0
    out = capsys.readouterr()
    assert out.out == "" and out.err == "straight: passes every check on 1 world\n"
    assert main(["check-planner", "straight", "--worlds", str(tmp_path)]) == 1
    out = capsys.readouterr()
    (line,) = out.out.splitlines()  # one line per failed check, on stdout; the summary on stderr
    assert line.startswith("straight on walled: collision: the path enters the cover of 'wall'")
    assert out.err == "straight: 1 failed check on 2 worlds\n"
    assert main(["check-planner", "nope", "--worlds", str(empty)]) == 2
    assert capsys.readouterr().err.startswith("bench: unknown planner 'nope'")
    assert main(["check-planner", "straight", "--worlds", str(tmp_path / "missing")]) == 2


def test_the_worked_example_of_plugins_md_conforms(tmp_path, monkeypatch):
    """docs/PLUGINS.md's complete example planner, run from the page's text: it passes every check."""
    import re
    import sys
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "PLUGINS.md").read_text(encoding="utf-8")
    code = re.search(r'```python\n("""StraightOrStop.*?)```', doc, re.DOTALL).group(1)
    module = f"plugins_md_example_{tmp_path.name.replace('-', '_')}"
    (tmp_path / f"{module}.py").write_text(code, encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    r = Registry(builtin=False, entry_points=False)
    r.register("straight_or_stop", f"{module}:StraightOrStop")
    try:
        assert check_planner("straight_or_stop", WORLDS, r) == []
        # it answers as the page says: straight through an empty world, stopped before the U trap
        by_stem = {p.stem: p for p in WORLDS}
        assert r.create("straight_or_stop").plan(load_world(by_stem["empty"]), 1, 1.0).status == "success"
        stuck = r.create("straight_or_stop").plan(load_world(by_stem["u_trap"]), 1, 1.0)
        assert stuck.status == "local_minimum" and "in the way" in stuck.message
    finally:
        sys.modules.pop(module, None)
