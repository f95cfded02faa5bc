"""How the exact planner's lazy search is set: its first length bound (``bound_slack``).

    python tools/tune_bound_slack.py [--out docs/data/bound_slack.csv] [--repeats 3]

The setting is for speed only: every value gives the same optimum (tests/test_optimal.py checks
the lazy search against the whole graph with several of them). ``bound_slack`` is the first
round's length bound as a fraction of the straight distance to the goal disk (round k uses
``bound_slack * 4**k``; 0 is the search without a bound).

The worlds are not those the figures are quoted on (the scaling worlds use seed 1, the bundled
worlds are files): squares of the scaling density (tools/scaling.py's ``square`` family) with
seeds 2-4 at 300, 1,000 and 3,000 obstacles, strips of 300 and 1,000 with seed 2, and three of the
generator's kinds whose routes bend (cluttered, trap, wall) with 150 extra obstacles on an 80 x 80
world, seeds 11-12. Each (world, slack) is planned ``--repeats`` times (CPU seconds, median);
a setting's score is the geometric mean over worlds of its time over the best setting's time on
that world. The lowest score wins; the table and the winner are written to ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import math
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.generate import generate_world
from bench.world import parse_world
from planners import optimal
from tools.scaling import make_world

SLACKS = (0.0, 0.001, 0.003, 0.01, 0.03, 0.1)


def worlds():
    out = []
    for seed in (2, 3, 4):
        for n in (300, 1000, 3000):
            out.append((f"square n={n} seed={seed}", make_world(n, "square", seed)))
    for n in (300, 1000):
        out.append((f"strip n={n} seed=2", make_world(n, "strip", 2)))
    for kind in ("cluttered", "trap", "wall"):
        for seed in (11, 12):
            g = generate_world(kind, seed, 0, checker=None, obstacles=150, size=(80.0, 80.0))
            out.append((f"{kind} +150 seed={seed}", parse_world(g.doc, f"<{kind} {seed}>")))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "data" / "bound_slack.csv"))
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    settings = list(SLACKS)
    times: dict[tuple[str, float], float] = {}
    answers: dict[str, set] = {}
    ws = worlds()
    for name, w in ws:
        for slack in settings:
            planner = optimal.OptimalPlanner(search="lazy_astar", bound_slack=slack)
            cpu = []
            for _ in range(args.repeats):
                t = time.process_time()
                res = planner.plan(w, 0, 600.0)
                cpu.append(time.process_time() - t)
            length = res.trace.get("optimal_length")
            answers.setdefault(name, set()).add((res.status, None if length is None else round(length, 6)))
            times[name, slack] = statistics.median(cpu)
            print(f"{name:26s} slack {slack:<6g} {res.status:11s} "
                  f"cpu {times[name, slack]:7.3f} s rounds {res.trace.get('bound_rounds')}",
                  file=sys.stderr, flush=True)
        if len(answers[name]) != 1:
            print(f"{name}: settings disagree: {sorted(answers[name], key=str)}", file=sys.stderr)
            return 1
    score = {}
    for st in settings:
        score[st] = math.exp(statistics.fmean(math.log(times[n, st] / min(times[n, s] for s in settings))
                                              for n, _ in ws))
    best = min(settings, key=score.get)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as f:
        wr = csv.writer(f)
        wr.writerow(["world"] + [f"bound_slack={s:g}" for s in settings])
        for n, _ in ws:
            wr.writerow([n] + [f"{times[n, st]:.4f}" for st in settings])
        wr.writerow(["score (geometric mean of time / best)"] + [f"{score[st]:.3f}" for st in settings])
        wr.writerow([f"chosen: bound_slack={best:g}"])
    print(f"chosen: bound_slack={best:g} (score {score[best]:.3f}); no bound (slack 0) scores "
          f"{score[0.0]:.3f}; written {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
