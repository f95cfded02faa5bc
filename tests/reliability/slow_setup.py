"""A planner whose import makes the worker's world parsing slow (for the set-up-time test).

Importing this module in a worker (the worker preloads a planner class before it takes a task)
wraps ``bench.harness.parse_world`` there with a sleep of :data:`SETUP_DELAY` seconds, so a
world takes that long to set up whatever the machine's load; the planner itself answers at once.
Imported anywhere else (the test reads SETUP_DELAY) it changes nothing: wrapped in the test
process, every worker later forked from it would inherit the sleep.
"""

from __future__ import annotations

import multiprocessing
import time

import bench.harness
from bench.planner import PlanResult
from tests import fault_planners

SETUP_DELAY = 4.0
_parse = bench.harness.parse_world


def _slow_parse(doc, source="<world>"):
    time.sleep(SETUP_DELAY)
    return _parse(doc, source)


if multiprocessing.current_process().name.startswith("navbench-worker-"):
    bench.harness.parse_world = _slow_parse


class QuickPlanner(fault_planners._Base):
    """The straight line to the goal, at once."""

    def plan(self, world, seed, budget):
        return PlanResult(fault_planners.straight(world), "success", 0.0)
