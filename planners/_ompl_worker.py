"""The OMPL side of the OMPL planners: exact cover checks, one seeded solve, and the child process.

OMPL's random generator is process-wide and takes a seed only before its first draw, so
every solve runs in a child process that seeds it first (:func:`run_job`). The child is
forked from the caller (a few milliseconds); if the caller's own process has already drawn
OMPL random numbers, the fork would inherit a started generator, so the job is re-run in a
fresh interpreter instead (``python -m planners._ompl_worker``, job and result pickled over
its standard input and output).

Everything a job needs is plain data (:func:`make_job`), so this module does not depend on
how the parent holds the world.
"""

from __future__ import annotations

import ctypes
import gc
import itertools
import math
import mmap
import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

__all__ = [
    "THREADED_PLANNERS",
    "ChildFailure",
    "CoverChecker",
    "geometric_planner_names",
    "make_job",
    "run_job",
    "solve",
]

# PRM::solve grows and expands the roadmap on a wall-clock schedule and looks for a solution
# in a second thread that also evaluates the termination condition and the goal. Python code
# there deadlocks (the solving thread joins that thread while holding the GIL), and no seed
# could reproduce the schedule, so these planners are driven by _roadmap_solve instead.
# The roadmap stops growing when the budget left would just pay for its query (OMPL's
# getPlannerData and the search here). That query is timed on this machine: once, on the roadmap
# as it is when it first holds QUERY_CALIBRATION_MILESTONES milestones, and scaled to the
# roadmap's edges (its work is per edge: getPlannerData's copy, times log n for its ordered map,
# the edge lists, the weights, the search; see _query_cpu_estimate). Until then, and on a
# budget too short to reach it, QUERY_COST_PER_MILESTONE CPU seconds a milestone stand in: the
# query's cost on a slower machine (1.4e-5 at 2,400 milestones to 2.4e-5 at 11,000 on u_trap and
# long_wall), 2-3 times its cost on a fast one (7.3e-6 to 1.1e-5), where a roadmap stopped by
# it alone used half its budget.
QUERY_COST_PER_MILESTONE = 2.5e-5
QUERY_CALIBRATION_MILESTONES = 1000
EDGE_RECOUNT = 1.25  # the roadmap's edges are counted again once its milestones grew this much
ROADMAP_CHUNK = 200  # termination checks per growing phase (half as many per expanding phase)
THREADED_PLANNERS = frozenset({"PRM", "PRMstar", "LazyPRM", "LazyPRMstar", "SPARS", "SPARStwo"})

PROGRESS_INTERVAL = 0.02  # seconds between samples of an anytime planner's best cost
# A child still using CPU gets up to this many times its timeout in wall seconds (a loaded
# machine slows it down; its budget is CPU seconds, so it must not be cut short for that).
STARVED_LIMIT = 10.0
_PR_SET_PDEATHSIG = 1
# A planner whose solve runs this long past the moment it should have stopped (its budget, or the
# termination condition's first "stop"), in CPU seconds of the child, ignores the termination
# condition (OMPL's AORRTC can loop in C++ without evaluating it): the parent stops it then,
# with a message saying so, instead of waiting for the hard limit. The grace is
# max(STOP_GRACE_MIN, STOP_GRACE_FRACTION x budget); a planner that honours the condition stops
# within one iteration (well under a millisecond here).
STOP_GRACE_MIN = 0.5
STOP_GRACE_FRACTION = 0.5
WATCH_INTERVAL = 0.1  # wall seconds between the parent's looks at a solving child
# The child's report to its watching parent, in a page shared across the fork: phase (0 before
# the solve, 1 in OMPL's solve, 2 after), then CPU seconds of the child: when the solve started,
# when it is due to stop (its budget), the last evaluation of the termination condition, and
# the first evaluation that said stop (0: none yet).
_WATCH_FORMAT = "<5d"
_watch_page: mmap.mmap | None = None  # set in a forked child; None in a fresh interpreter


def geometric_planner_names() -> list[str]:
    """The geometric planners these OMPL bindings expose (classes derived from ob.Planner)."""
    import ompl.base as ob
    import ompl.geometric as og

    return sorted(n for n in dir(og)
                  if isinstance(getattr(og, n), type) and issubclass(getattr(og, n), ob.Planner))


# Covers above which CoverChecker answers through a uniform grid of the cover boxes (below it the
# plain loop over all covers is faster than a grid look-up).
GRID_MIN = 32
# Grid cell edge as a fraction of the median cover box: finer cells give a segment fewer
# candidate covers, and with the block memo a query costs the same at any cell size.
GRID_CELL = 0.5
# At most this many cells per cover (plus a constant): a world of a few huge covers among tiny
# ones, or tiny covers in a huge world, gets coarser cells instead of mostly empty ones.
GRID_CELLS_PER_COVER = 16
# A segment whose box spans more cells than this along x or y is walked in pieces (see
# CoverChecker._walk_free) instead of looking at every cover in its box.
BLOCK_SPAN = 8
# Entries of the block memo before it is cleared (it holds tuples of rows already held, so this
# bounds its memory at a few tens of MB however many distinct blocks the queries touch).
BLOCK_MEMO_MAX = 1 << 18
# Chords per box-prefiltered run in CoverChecker.polyline_free.
POLYLINE_CHUNK = 64


def _first_blocker(rows, x0: float, y0: float, x1: float, y1: float,
                   lox: float, loy: float, hix: float, hiy: float, endpoint: bool):
    """The first of ``rows`` whose cover the segment (x0, y0)-(x1, y1), with bounding box (lox,
    loy, hix, hiy), enters, or that holds (x1, y1) strictly inside when ``endpoint``; None if
    there is none. Exact.

    A row is a cover's centre, its map to the unit circle and its box. In the unit-circle frame
    the segment stays a segment; it enters the open disc iff its point closest to the centre is
    inside, and a segment whose box misses the cover's box cannot. The end point gets the point
    test of :meth:`CoverChecker.point_free` (the same arithmetic; rounding can put a point a
    hair inside by that test while the segment's closest point is a hair outside), only for a
    cover the segment misses: one it enters decides anyway. The hot loop of every OMPL motion
    check, so everything is written out here, with no call per cover.
    """
    ex, ey = x1 - x0, y1 - y0
    for row in rows:
        cx, cy, ca, sa, cb, sb, bx0, by0, bx1, by1 = row
        if hix <= bx0 or lox >= bx1 or hiy <= by0 or loy >= by1:
            continue
        dx, dy = x0 - cx, y0 - cy
        ux, uy = dx * ca + dy * sa, -dx * sb + dy * cb
        vx, vy = ex * ca + ey * sa, -ex * sb + ey * cb
        vv = vx * vx + vy * vy
        t = -(ux * vx + uy * vy) / vv if vv > 0.0 else 0.0
        t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)  # noqa: FURB136 - min() is a call per cover
        px, py = ux + t * vx, uy + t * vy
        if px * px + py * py < 1.0:
            return row
        if endpoint and not (x1 <= bx0 or x1 >= bx1 or y1 <= by0 or y1 >= by1):
            dx, dy = x1 - cx, y1 - cy
            ux, uy = dx * ca + dy * sa, -dx * sb + dy * cb
            if ux * ux + uy * uy < 1.0:
                return row
    return None


class CoverChecker:
    """Exact point and segment tests against ellipse covers, fast enough for OMPL callbacks.

    OMPL asks about one state or one motion at a time, tens of thousands of times a second;
    :func:`bench.geometry.segment_entry` answers the same question for one segment in about
    65 us of numpy overhead, this scalar loop in about 2 us. The test is the same one: a
    segment enters an ellipse's interior when, in the ellipse's unit-circle frame, its
    closest point to the origin lies strictly inside the unit circle (touching is allowed).
    ``tests/test_ompl_planners.py`` checks it against ``bench.geometry`` on random segments,
    and every returned path is checked again with :func:`bench.geometry.first_collision`.

    ``inflate`` grows every ellipse by at least that distance (semi-axes scaled by
    1 + inflate / b, b the smaller semi-axis): used where a polyline stands for a curve that
    may bulge up to ``inflate`` beyond it.
    """

    def __init__(self, covers: list[tuple[float, float, float, float, float]],
                 bounds: tuple[float, float, float, float], inflate: float = 0.0):
        self.bounds = tuple(float(v) for v in bounds)
        self.inflate = float(inflate)
        rows = []
        for cx, cy, a, b, ang in covers:
            k = 1.0 + self.inflate / min(a, b)
            a, b = a * k, b * k
            c, s = math.cos(ang), math.sin(ang)
            hx, hy = math.hypot(a * c, b * s), math.hypot(a * s, b * c)
            rows.append((cx, cy, c / a, s / a, c / b, s / b, cx - hx, cy - hy, cx + hx, cy + hy))
        self._rows = rows
        arr = np.array(rows, dtype=float).reshape(-1, 10)
        self._cx, self._cy, self._ca, self._sa, self._cb, self._sb = arr[:, :6].T
        self._boxes = arr[:, 6:10]
        self._grid: list[list[int]] | None = None
        self._blocks: dict[tuple[int, int, int, int], tuple] = {}
        # The cover that blocked the last motion: RRT* checks a new state against its many
        # neighbours one after another, and the wall between them is mostly the same one.
        self._last_blocker: tuple | None = None
        if len(rows) > GRID_MIN:
            self._build_grid()

    def _build_grid(self) -> None:
        """A uniform grid over the covers' boxes: each cell lists the covers whose box meets it.

        A query box then looks only at the covers listed in the cells it spans: every cover
        whose box overlaps the query box is listed in a cell both span (floor is monotone), and
        the per-cover test is unchanged, so the answers are those of the loop over all covers.
        The cell is GRID_CELL of the median box size (coarser if that would make more than
        GRID_CELLS_PER_COVER cells per cover), so a cell holds O(1) covers at any density the
        generator makes, and a point query costs O(1).
        """
        b = self._boxes
        ext = np.maximum(b[:, 2] - b[:, 0], b[:, 3] - b[:, 1])
        self._ox, self._oy = float(b[:, 0].min()), float(b[:, 1].min())
        w, hgt = float(b[:, 2].max()) - self._ox, float(b[:, 3].max()) - self._oy
        # a floor relative to the covers, not an absolute length: a world at any scale gets a grid
        h = max(GRID_CELL * float(np.median(ext)), 1e-9 * float(ext.max()))
        limit = GRID_CELLS_PER_COVER * len(b) + 1024
        while True:
            i0 = np.floor((b[:, 0] - self._ox) / h).astype(np.int64)
            i1 = np.floor((b[:, 2] - self._ox) / h).astype(np.int64)
            j0 = np.floor((b[:, 1] - self._oy) / h).astype(np.int64)
            j1 = np.floor((b[:, 3] - self._oy) / h).astype(np.int64)
            cells = (int(i1.max()) + 1) * (int(j1.max()) + 1)
            listed = int(((i1 - i0 + 1) * (j1 - j0 + 1)).sum())
            if (cells <= limit and listed <= 4 * limit) or (w <= h and hgt <= h):
                break
            h *= 2.0  # too many cells, or huge covers listed in too many of them
        self._h = h
        self._nx, self._ny = int(i1.max()) + 1, int(j1.max()) + 1
        grid: list[list[int]] = [[] for _ in range(self._nx * self._ny)]
        for k in range(len(b)):
            for i in range(int(i0[k]), int(i1[k]) + 1):
                row = i * self._ny
                for j in range(int(j0[k]), int(j1[k]) + 1):
                    grid[row + j].append(k)
        self._grid = grid
        self._grid_rows = [tuple(self._rows[k] for k in cell) for cell in grid]

    def _cells(self, lox: float, loy: float, hix: float, hiy: float) -> tuple[int, int, int, int]:
        """The grid cells (i0, i1, j0, j1) a finite box spans, clipped to the grid (may be empty)."""
        # (x - ox) / h then floor, as the grid was built: one monotone map for covers and queries.
        h, ox, oy, floor = self._h, self._ox, self._oy, math.floor
        return (max(0, floor((lox - ox) / h)), min(self._nx - 1, floor((hix - ox) / h)),
                max(0, floor((loy - oy) / h)), min(self._ny - 1, floor((hiy - oy) / h)))

    def _block(self, i0: int, i1: int, j0: int, j1: int) -> tuple:
        """The rows listed in cells i0..i1 x j0..j1 (clipped to the grid), each once, in cover
        order; memoised under the unclipped key (RRT*'s segments fall in the same few thousand
        blocks again and again)."""
        key = (i0, i1, j0, j1)
        rows = self._blocks.get(key)
        if rows is None:
            i0, i1, j0, j1 = max(0, i0), min(self._nx - 1, i1), max(0, j0), min(self._ny - 1, j1)
            if i0 > i1 or j0 > j1:
                rows = ()
            elif i0 == i1 and j0 == j1:
                rows = self._grid_rows[i0 * self._ny + j0]
            else:
                grid, ny = self._grid, self._ny
                ks = sorted({k for i in range(i0, i1 + 1) for j in range(j0, j1 + 1) for k in grid[i * ny + j]})
                rows = tuple(self._rows[k] for k in ks)
            if len(self._blocks) >= BLOCK_MEMO_MAX:
                self._blocks.clear()
            self._blocks[key] = rows
        return rows

    def _candidates(self, lox: float, loy: float, hix: float, hiy: float):
        """The cover rows whose box may overlap the query box (all rows without a grid)."""
        if self._grid is None:
            return self._rows
        try:
            i0, i1, j0, j1 = self._cells(lox, loy, hix, hiy)
        except (OverflowError, ValueError):  # an infinite or NaN coordinate: every cover
            return self._rows
        if i0 > i1 or j0 > j1:
            return ()
        if i0 == i1 and j0 == j1:
            return self._grid_rows[i0 * self._ny + j0]
        return self._block(i0, i1, j0, j1)

    def in_bounds(self, x: float, y: float) -> bool:
        x0, y0, x1, y1 = self.bounds
        m = self.inflate
        return x0 + m <= x <= x1 - m and y0 + m <= y <= y1 - m

    def point_free(self, x: float, y: float) -> bool:
        """In the bounds and not strictly inside any cover."""
        if not self.in_bounds(x, y):
            return False
        for cx, cy, ca, sa, cb, sb, bx0, by0, bx1, by1 in self._candidates(x, y, x, y):
            if x <= bx0 or x >= bx1 or y <= by0 or y >= by1:
                continue
            dx, dy = x - cx, y - cy
            ux, uy = dx * ca + dy * sa, -dx * sb + dy * cb
            if ux * ux + uy * uy < 1.0:
                return False
        return True

    def segment_free(self, x0: float, y0: float, x1: float, y1: float) -> bool:
        """The segment does not enter any cover's interior (endpoints are not bounds-checked)."""
        return self.motion_free(x0, y0, x1, y1, endpoint=False)

    def motion_free(self, x0: float, y0: float, x1: float, y1: float, endpoint: bool = True) -> bool:
        """OMPL's motion check in one call: ``point_free(x1, y1) and segment_free(x0, y0, x1, y1)``
        (``segment_free`` alone with ``endpoint=False``).

        One look-up of the covers near the segment serves both tests (the segment's box holds
        the end point), and the cover that blocked the previous motion is tried first. The hot
        path of every OMPL motion check, hence one function with in_bounds and _cells inlined.
        """
        if endpoint:
            bx0, by0, bx1, by1 = self.bounds
            m = self.inflate
            if not (bx0 + m <= x1 <= bx1 - m and by0 + m <= y1 <= by1 - m):
                return False
        lox, hix = (x0, x1) if x0 < x1 else (x1, x0)
        loy, hiy = (y0, y1) if y0 < y1 else (y1, y0)
        rows = self._rows
        if self._grid is not None:
            try:  # the cells of the segment's box (as _cells, unclipped: _block clips)
                h, ox, oy, floor = self._h, self._ox, self._oy, math.floor
                key = (floor((lox - ox) / h), floor((hix - ox) / h), floor((loy - oy) / h), floor((hiy - oy) / h))
            except (OverflowError, ValueError):  # an infinite or NaN coordinate: every cover
                pass
            else:
                if key[1] - key[0] >= BLOCK_SPAN or key[3] - key[2] >= BLOCK_SPAN:
                    return self._walk_free(x0, y0, x1, y1, lox, loy, hix, hiy, endpoint)
                rows = self._blocks.get(key)
                if rows is None:
                    rows = self._block(*key)
        last = self._last_blocker
        # Any cover's test is exact, so trying one first changes how soon, never what, we answer.
        hit = _first_blocker(rows if last is None else (last, *rows),
                             x0, y0, x1, y1, lox, loy, hix, hiy, endpoint)
        if hit is None:
            return True
        self._last_blocker = hit
        return False

    def _walk_free(self, x0: float, y0: float, x1: float, y1: float,
                   lox: float, loy: float, hix: float, hiy: float, endpoint: bool) -> bool:
        """motion_free for a segment spanning many grid cells, walked from (x0, y0).

        The segment is cut into pieces about BLOCK_SPAN / 2 cells long; the covers listed in the
        cells under each piece's box (padded for rounding) get the same exact test against the
        whole segment, in order along it, each cover once, and the first one entered ends the
        walk. A cover that the segment enters is entered at a point of some piece, inside the
        cover's box, so it is listed under that piece (and the end point lies in the last
        piece): the answer is the full loop's, and a blocked segment costs only the covers up
        to its first blocker instead of all along its box.
        """
        ex, ey = x1 - x0, y1 - y0
        m = max(1, math.ceil(2.0 * math.hypot(ex, ey) / (BLOCK_SPAN * self._h)))
        pad = 1e-9 * (1.0 + max(abs(lox), abs(loy), abs(hix), abs(hiy)))
        seen: set[int] = set()
        for piece in range(m):
            ta, tb = piece / m, (piece + 1) / m
            ax, ay = x0 + ta * ex, y0 + ta * ey
            bx, by = (x1, y1) if piece == m - 1 else (x0 + tb * ex, y0 + tb * ey)
            i0, i1, j0, j1 = self._cells(min(ax, bx) - pad, min(ay, by) - pad, max(ax, bx) + pad, max(ay, by) + pad)
            if i0 > i1 or j0 > j1:
                continue
            fresh = [row for row in self._block(i0, i1, j0, j1) if id(row) not in seen]
            seen.update(map(id, fresh))
            hit = _first_blocker(fresh, x0, y0, x1, y1, lox, loy, hix, hiy, endpoint)
            if hit is not None:
                self._last_blocker = hit
                return False
        return True

    def polyline_free(self, pts: np.ndarray) -> bool:
        """A polyline (k, 2) stays in the bounds and out of every cover: vectorised over chords."""
        x0, y0, x1, y1 = self.bounds
        m = self.inflate
        if (pts[:, 0].min() < x0 + m or pts[:, 0].max() > x1 - m
                or pts[:, 1].min() < y0 + m or pts[:, 1].max() > y1 - m):
            return False
        if len(self._rows) == 0:
            return True
        # Only the covers whose box overlaps a run of chords' box can be entered by one of them:
        # the chords are taken POLYLINE_CHUNK at a time (a long curve's box would hold nearly
        # every cover), so the arrays have as many columns as covers near that run, not n,
        # and the first blocked run ends the check.
        for i in range(0, len(pts) - 1, POLYLINE_CHUNK):
            if not self._chords_free(pts[i : i + POLYLINE_CHUNK + 1]):
                return False
        return True

    def _chords_free(self, pts: np.ndarray) -> bool:
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        b = self._boxes
        near = np.flatnonzero((hi[0] > b[:, 0]) & (lo[0] < b[:, 2]) & (hi[1] > b[:, 1]) & (lo[1] < b[:, 3]))
        if len(near) == 0:
            return True
        cx, cy, ca, sa, cb, sb = (v[near] for v in (self._cx, self._cy, self._ca, self._sa, self._cb, self._sb))
        p0, p1 = pts[:-1], pts[1:]
        dx = p0[:, 0:1] - cx
        dy = p0[:, 1:2] - cy
        ex = (p1[:, 0] - p0[:, 0])[:, None]
        ey = (p1[:, 1] - p0[:, 1])[:, None]
        ux, uy = dx * ca + dy * sa, -dx * sb + dy * cb
        vx, vy = ex * ca + ey * sa, -ex * sb + ey * cb
        vv = vx * vx + vy * vy
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(vv > 0.0, -(ux * vx + uy * vy) / vv, 0.0)
        t = np.clip(t, 0.0, 1.0)
        px, py = ux + t * vx, uy + t * vy
        return not bool(np.any(px * px + py * py < 1.0))


def make_job(*, planner: str, space: str, bounds, start, goal, goal_radius: float, goal_tol: float,
             covers, seed: int, budget: float, iterations: int = 0, simplify: bool = False,
             turning_radius: float = 1.0, curve_step: float = 0.1, check_step: float = 0.5) -> dict:
    """A solve as plain, picklable data. ``space`` is "R2" or "dubins"; ``goal_tol`` is how far
    outside the goal disk a state still reaches it (the harness's own test, relative to the world)."""
    return {
        "planner": planner, "space": space,
        "bounds": [float(v) for v in bounds], "start": [float(v) for v in start],
        "goal": [float(v) for v in goal], "goal_radius": float(goal_radius),
        "goal_tol": float(goal_tol), "covers": [tuple(float(v) for v in c) for c in covers],
        "seed": int(seed), "ompl_seed": ompl_seed(seed), "budget": float(budget),
        "iterations": int(iterations), "simplify": bool(simplify),
        "turning_radius": float(turning_radius), "curve_step": float(curve_step),
        "check_step": float(check_step),
    }


def ompl_seed(seed: int) -> int:
    """navbench seed -> OMPL seed: OMPL wants a positive 32-bit value (0 means 'random')."""
    return 1 + int(seed) % (2**32 - 2)


# --------------------------------------------------------------------------- the solve


def _arc_sagitta(radius: float, step: float) -> float:
    """How far a circular arc of length ``step`` bulges beyond its chord."""
    return radius * (1.0 - math.cos(min(step / (2.0 * radius), math.pi / 2)))


def solve(job: dict) -> dict:
    """Run one seeded OMPL solve in *this* process. Seeds OMPL first: call in a fresh process."""
    import ompl.util as ou

    ou.RNG.setSeed(job["ompl_seed"])
    if ou.RNG.getSeed() != job["ompl_seed"]:
        return {"seed_applied": False}
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    import ompl.base as ob
    import ompl.geometric as og

    t_setup = time.perf_counter()
    dubins = job["space"] == "dubins"
    bx0, by0, bx1, by1 = job["bounds"]
    gx, gy = job["goal"]
    r_goal = job["goal_radius"]
    failure: list[str] = []  # the first exception raised inside an OMPL callback

    if dubins:
        space = ob.DubinsStateSpace(job["turning_radius"])
    else:
        space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, bx0)
    bounds.setHigh(0, bx1)
    bounds.setLow(1, by0)
    bounds.setHigh(1, by1)
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)

    if dubins:
        out_step, check_step = job["curve_step"], job["check_step"]
        # A Dubins curve is checked as the polyline through points `check_step` of arc length
        # apart and output through points `curve_step` apart. A curve of curvature <= 1/r
        # strays from a chord by at most the sagitta r (1 - cos(step / 2r)) of a circle
        # arc, so chords are tested against covers grown by both sagittas: the curve, and
        # the finer output polyline, then stay out of the true covers.
        margin = (_arc_sagitta(job["turning_radius"], check_step)
                  + _arc_sagitta(job["turning_radius"], out_step))
        checker = CoverChecker(job["covers"], job["bounds"], inflate=margin)
        work = space.allocState()

        def xy(s):
            return s.getX(), s.getY()

        def curve_points(s1, s2, step: float) -> np.ndarray:
            """States along the Dubins curve s1 -> s2, at most `step` of arc length apart."""
            n = max(1, math.ceil(space.distance(s1, s2) / step))
            out = np.empty((n + 1, 3))
            out[0] = s1.getX(), s1.getY(), s1.getYaw()
            for i in range(1, n):
                space.interpolate(s1, s2, i / n, work)
                out[i] = work.getX(), work.getY(), work.getYaw()
            out[n] = s2.getX(), s2.getY(), s2.getYaw()
            return out

        def motion_free(s1, s2) -> bool:
            n = max(1, math.ceil(space.distance(s1, s2) / check_step))
            if n <= POLYLINE_CHUNK:
                return checker.polyline_free(curve_points(s1, s2, check_step)[:, :2])
            # A long curve (across a big world) is made and checked a run of chords at a time,
            # the same points as curve_points: the first blocked run ends the check.
            prev = (s1.getX(), s1.getY())
            for i0 in range(0, n, POLYLINE_CHUNK):
                i1 = min(n, i0 + POLYLINE_CHUNK)
                run = np.empty((i1 - i0 + 1, 2))
                run[0] = prev
                for i in range(i0 + 1, i1 + 1):
                    if i == n:
                        run[i - i0] = s2.getX(), s2.getY()
                    else:
                        space.interpolate(s1, s2, i / n, work)
                        run[i - i0] = work.getX(), work.getY()
                if not checker.polyline_free(run):
                    return False
                prev = (run[-1, 0], run[-1, 1])
            return True

        def motion_valid(s1, s2) -> bool:
            return checker.point_free(s2.getX(), s2.getY()) and motion_free(s1, s2)
    else:
        checker = CoverChecker(job["covers"], job["bounds"])

        def xy(s):
            return s[0], s[1]

        motion_valid = None  # checkMotion calls checker.motion_free itself (one frame less)

    counts = {"state": 0, "motion": 0}  # state: the validity checker's calls (motions add theirs)
    planar_motion_free = checker.motion_free

    def state_valid(s) -> bool:
        counts["state"] += 1
        try:
            return checker.point_free(*xy(s))
        except Exception as e:  # noqa: BLE001 - an exception must not unwind through OMPL's C++ frames
            failure.append(f"state validity check: {type(e).__name__}: {e}")
            return False

    class CoverMotionValidator(ob.MotionValidator):
        """Exact: a motion is valid when its segment (or its Dubins curve) misses every cover."""

        def checkMotion(self, s1, s2, *last_valid) -> bool:
            counts["motion"] += 1  # and its end state, tested with it
            try:
                if motion_valid is None:  # the plane: the end state and the segment in one pass
                    return planar_motion_free(s1[0], s1[1], s2[0], s2[1])
                return motion_valid(s1, s2)
            except Exception as e:  # noqa: BLE001 (reported, never raised through OMPL or the fork)
                failure.append(f"motion check: {type(e).__name__}: {e}")
                return False

    si.setStateValidityChecker(state_valid)
    validator = CoverMotionValidator(si)
    si.setMotionValidator(validator)
    si.setup()

    ss = og.SimpleSetup(si)
    start = space.allocState()
    threaded = job["planner"] in THREADED_PLANNERS
    if dubins:
        start.setX(job["start"][0])
        start.setY(job["start"][1])
        start.setYaw(job["start"][2])
        ss.setStartState(start)
        goal = _dubins_goal_region(ob, si, gx, gy, r_goal, job["seed"])
        ss.setGoal(goal)
        goal_kind = "disk"
    else:
        start[0], start[1] = job["start"][0], job["start"][1]
        ss.setStartState(start)
        goal = _disk_goal_region(ob, si, gx, gy, r_goal, job["goal_tol"])
        ss.setGoal(goal)
        goal_kind = "disk"
    objective = ob.PathLengthOptimizationObjective(si)
    ss.setOptimizationObjective(objective)
    planner = getattr(og, job["planner"])(si)
    ss.setPlanner(planner)
    ss.setup()

    # The termination condition: the time budget, an optional iteration limit, and a place to
    # sample an anytime planner's best cost (OMPL evaluates it once per planner iteration).
    has_best_cost = hasattr(planner, "bestCost") and not threaded
    solver_thread = threading.get_ident()
    state = {"iterations": 0, "next_sample": 0.0}
    progress: list[list[float]] = []
    query_model: dict[str, Any] = {}  # a roadmap query's timing on this machine, once taken
    budget, max_iter = job["budget"], job["iterations"]
    # The budget is CPU time of this (single-threaded) solve: on an idle machine the same as
    # wall time, and on a loaded one it neither cuts a run short nor breaks a seed's
    # reproducibility. The parent's wall-clock timeout still stops a hung or starved solve.
    clock = time.process_time
    t_wall = time.perf_counter()
    t0 = clock()
    deadline = t0 + budget

    def sample(now: float) -> None:
        c = planner.bestCost().value()
        if math.isfinite(c) and (not progress or c != progress[-1][1]):
            progress.append([round(now - t0, 6), c])

    def should_stop() -> bool:
        now = clock()
        stop = _should_stop(now)
        if watched:
            _watch_report(1, t0, deadline, now, now if stop else 0.0)
        return stop

    def _should_stop(now: float) -> bool:
        if threading.get_ident() == solver_thread:
            state["iterations"] += 1
            if has_best_cost and now >= state["next_sample"]:
                state["next_sample"] = now + PROGRESS_INTERVAL
                try:
                    sample(now)
                except Exception as e:  # noqa: BLE001 (reported, never raised through OMPL or the fork)
                    failure.append(f"progress sample: {type(e).__name__}: {e}")
        if failure:
            return True
        if threaded:
            # Leave the roadmap query its time (OMPL's getPlannerData and the search here).
            now += _query_cpu_estimate(query_model, planner.milestoneCount())
        return now >= deadline or (max_iter > 0 and state["iterations"] >= max_iter)

    setup_time = t_wall - t_setup
    roadmap: dict[str, Any] = {}
    # The parent watches OMPL's own solve loop; the roadmap's query is navbench's, outside it.
    watched = _watch_page is not None and not threaded
    if threaded:
        status = _roadmap_solve(ob, og, si, ss, planner, should_stop, checker, start, goal, roadmap,
                                query_model)
    else:
        if watched:
            _watch_report(1, t0, deadline, t0, 0.0)
        status = ss.solve(ob.PlannerTerminationCondition(should_stop)).asString()
        if watched:
            _watch_report(2, t0, deadline, clock(), 0.0)
    solve_end = clock()
    solve_time = time.perf_counter() - t_wall
    solve_cpu_time = solve_end - t0
    if failure:
        return {"seed_applied": True, "error": failure[0]}
    if max_iter > 0 and state["iterations"] >= max_iter:
        stopped_by = "iterations"
    elif threaded or solve_end >= deadline:  # a roadmap grows until one of the two stops it
        stopped_by = "time"
    else:
        stopped_by = "planner"
    if has_best_cost:
        sample(solve_end)

    pdef = ss.getProblemDefinition()
    have_path = ss.haveSolutionPath()
    exact = bool(ss.haveExactSolutionPath())
    result: dict[str, Any] = {
        "seed_applied": True,
        "ompl_status": status,
        "exact": exact,
        "approximate": bool(have_path and not exact),
        "iterations": state["iterations"],
        "stopped_by": stopped_by,
        "setup_time": setup_time,
        "solve_time": solve_time,
        "solve_cpu_time": solve_cpu_time,
        "motion_checks": counts["motion"],
        "state_checks": counts["state"] + counts["motion"],
        "simplified": False,
        "simplify_time": 0.0,
        "cover_margin": margin if dubins else 0.0,
        "goal": goal_kind,
    }
    if roadmap:
        result["roadmap"] = roadmap
    if not have_path:
        result.update(path=np.array([job["start"][:3] if dubins else job["start"][:2]]),
                      progress=progress, ompl_cost=None, goal_distance=None)
        return _finish(result)

    path = ss.getSolutionPath()
    if not has_best_cost and exact:
        progress.append([round(solve_cpu_time, 6), path.cost(objective).value()])
    if job["simplify"]:
        ts = time.perf_counter()
        s_deadline = clock() + budget  # simplification gets its own budget; it converges in ms here
        simplifier = og.PathSimplifier(si, pdef.getGoal(), objective)
        simplifier.simplify(path, ob.PlannerTerminationCondition(lambda: clock() >= s_deadline))
        result["simplified"] = True
        result["simplify_time"] = time.perf_counter() - ts
        if failure:
            return {"seed_applied": True, "error": failure[0]}
    states = path.getStates()
    if dubins:
        pieces = [curve_points(a, b, out_step)[:-1] for a, b in itertools.pairwise(states)]
        last = states[-1]
        pieces.append(np.array([[last.getX(), last.getY(), last.getYaw()]]))
        pts = np.concatenate(pieces)
    else:
        pts = np.array([[s[0], s[1]] for s in states], dtype=float)
    result.update(path=pts, progress=progress, ompl_cost=path.cost(objective).value(),
                  goal_distance=float(math.dist(pts[-1, :2], (gx, gy))))
    if not exact:
        result["approximate_difference"] = float(pdef.getSolutionDifference())
    return _finish(result)


def _roadmap_solve(ob, og, si, ss, planner, should_stop, checker, start, goal, timings: dict,
                   query_model: dict) -> str:
    """PRM and PRM*, reproducibly: OMPL builds the roadmap, the query runs here.

    OMPL's PRM::solve grows the roadmap for 2/3 of each period and expands it (random bounces
    from poorly connected milestones) for 1/3, on the wall clock, while a second thread looks
    for a solution: no seed can reproduce that, and Python callbacks there deadlock. Here
    the same grow/expand alternation runs through PRM's own ``growRoadmapPtc`` and
    ``expandRoadmapPtc`` on this thread, counted in termination checks (ROADMAP_CHUNK), and
    the query is PRM's: the start and the goal samples join the roadmap through the same
    connection strategy (the k nearest milestones, k = 10 for PRM and e (1 + 1/d) log n for
    PRM*, edges that pass the exact motion check) and the shortest roadmap path wins.

    After the first phase that leaves QUERY_CALIBRATION_MILESTONES milestones or more, the query
    runs once on that roadmap to time it (its answer is dropped: the final roadmap holds this
    one), and ``should_stop`` leaves the final query the time that timing predicts
    (``query_model``; see _query_cpu_estimate). Counted in milestones, that point is the same
    for the same seed and iterations, and the query draws no random number (the goal samples
    are drawn once, before it), so it changes no path.
    """
    probe = si.allocState()
    samples = []
    for _ in range(goal.maxSampleCount()):
        goal.sampleGoal(probe)
        samples.append((probe[0], probe[1]))
    query = [(start[0], start[1])] + [q for q in samples if checker.point_free(*q)]
    star = type(planner).__name__ == "PRMstar"
    grow = True
    while not should_stop():
        limit = ROADMAP_CHUNK if grow else ROADMAP_CHUNK // 2
        count = [0]

        def phase_done(limit=limit, count=count) -> bool:
            count[0] += 1
            return count[0] > limit or should_stop()

        phase = planner.growRoadmapPtc if grow else planner.expandRoadmapPtc
        phase(ob.PlannerTerminationCondition(phase_done))
        grow = not grow
        if not query_model and planner.milestoneCount() >= QUERY_CALIBRATION_MILESTONES:
            c_query = time.process_time()
            parts: dict[str, Any] = {}
            n, _ = _roadmap_query(ob, si, planner, checker, query, star, parts)
            edges = planner.edgeCount()
            query_model.update(milestones=n, edges=edges, cpu_time=time.process_time() - c_query,
                               planner_data_cpu=parts.get("planner_data_cpu", 0.0),
                               connect_cpu_time=parts.get("connect_cpu_time", 0.0), k=parts.get("connect_k", 10),
                               star=star)
            timings["query_calibration"] = dict(query_model)
            _count_edges(query_model, n, edges)
        elif query_model and planner.milestoneCount() >= EDGE_RECOUNT * query_model["counted"][0]:
            _count_edges(query_model, planner.milestoneCount(), planner.edgeCount())

    t_query, c_query = time.perf_counter(), time.process_time()
    timings["query_cpu_estimate"] = _query_cpu_estimate(query_model, planner.milestoneCount())
    n, chain = _roadmap_query(ob, si, planner, checker, query, star, timings)
    timings["milestones"] = n
    if chain is None:
        return "Timeout"
    path = og.PathGeometric(si)
    for x, y in chain:
        s = si.allocState()
        s[0], s[1] = x, y
        path.append(s)
    ss.getProblemDefinition().addSolutionPath(path)
    timings["query_time"] = time.perf_counter() - t_query
    timings["query_cpu_time"] = time.process_time() - c_query
    return "Exact solution"


def _query_cpu_estimate(model: dict, n: int) -> float:
    """CPU seconds a roadmap query of ``n`` milestones is expected to take on this machine, or
    QUERY_COST_PER_MILESTONE a milestone before the query was timed. Of the timed query, the
    exact checks of the start's and the goal samples' connections cost what the covers make them
    cost, whatever the roadmap's size: they scale with the connections tried (k: 10 for PRM,
    e (1 + 1/d) log n for PRM*). OMPL's copy of the roadmap (getPlannerData) looks
    up both ends of every edge in an ordered map of the vertices: it scales as edges x log n. The
    rest (the edge lists, the weights, the search) scales with the edges. (Scaled whole, a query
    whose checks are dear in a cluttered world was overestimated 4 times at 14,000 milestones,
    and the roadmap stopped at 0.57 of its budget; scaled as n log n, PRM's query was
    over-counted 1.3-1.5 times and PRM*'s, whose edges grow as n log n, under-counted 0.7-0.8
    times; scaled by the edges alone, both were under-counted some 10 %: getPlannerData's cost
    per edge grew 1.6-2 times from 1,000 to 45,000 milestones, the rest's fell 0.6-0.7 times.)"""
    if not model:
        return QUERY_COST_PER_MILESTONE * n
    per_try, per_copy, per_rest = model.get("coefficients") or _coefficients(model)
    n = max(n, 2)
    k = _connections(n, bool(model.get("star")))
    return per_try * k + n * k * (per_copy * math.log(n) + per_rest)


def _coefficients(model: dict) -> tuple[float, float, float]:
    """The estimate's constants, so that it is ``a k + n k (b ln n + c)`` at n milestones (it is
    evaluated at every termination check): ``a`` the connection checks' CPU per connection
    tried; ``b`` and ``c`` getPlannerData's and the rest's CPU per edge, per connection tried
    since the last count of the edges (``model["counted"]``: milestones, edges; taken again by
    _roadmap_solve once the roadmap has grown EDGE_RECOUNT times, since OMPL's edgeCount walks
    every edge: 0.2 ms at 10,000 milestones). Between counts the edges grow as the connections
    tried, n k(n): the edges per connection tried drift by 1-6 % from 1,000 to 45,000 milestones
    on open worlds and 15-38 % in a hard maze, where a denser roadmap's short tries succeed more."""
    star = bool(model.get("star"))
    connect = float(model.get("connect_cpu_time", 0.0))
    rest = max(model["cpu_time"] - connect, 0.0)
    copy = min(float(model.get("planner_data_cpu", 0.0)), rest)
    nc = max(int(model["milestones"]), 2)
    m, e = model.get("counted", (nc, model["edges"]))
    m = max(int(m), 2)
    edges_per_try = e / (m * _connections(m, star)) / max(int(model["edges"]), 1)
    return (connect / max(int(model.get("k", 10)), 1), copy * edges_per_try / math.log(nc),
            (rest - copy) * edges_per_try)


def _count_edges(model: dict, n: int, edges: int) -> None:
    """Record a count of the roadmap's edges and the estimate's constants from it."""
    model["counted"] = (n, edges)
    model["coefficients"] = _coefficients(model)


def _connections(n: int, star: bool) -> int:
    """The milestones a new one tries to connect to in a roadmap of ``n``: OMPL's KStrategy(10)
    for PRM, KStarStrategy's e (1 + 1/d) log n for PRM* (d = 2)."""
    return math.ceil(math.e * (1.0 + 1.0 / 2.0) * math.log(n)) if star else 10


_KEPT_ROADMAP: list = []  # the last query's PlannerData (see _roadmap_query)


def _roadmap_query(ob, si, planner, checker, query, star: bool, timings: dict):
    """The roadmap's shortest path from ``query[0]`` (the start) to any of ``query[1:]`` (the
    goal samples): ``(milestones, [(x, y), ...])``, or ``(milestones, None)`` without one."""
    t_query, c_query = time.perf_counter(), time.process_time()
    data = ob.PlannerData(si)
    planner.getPlannerData(data)
    # kept, not freed on return: freeing OMPL's copy of a large roadmap (35-50 ms at 23,000-44,000
    # milestones) is work the budget would pay for nothing in a child that ends with os._exit; one
    # copy at most is held (the next query's replaces it)
    _KEPT_ROADMAP[:] = [data]
    timings["planner_data"] = time.perf_counter() - t_query
    timings["planner_data_cpu"] = time.process_time() - c_query
    n = data.numVertices()
    if n == 0:
        return n, None
    vertex = data.getVertex
    pts = np.fromiter(itertools.chain.from_iterable((s[0], s[1]) for s in (vertex(i).getState() for i in range(n))),
                      dtype=float, count=2 * n).reshape(n, 2)
    edge_lists = [data.getEdges(i) for i in range(n)]
    counts = np.fromiter(map(len, edge_lists), dtype=int, count=n)
    rows = np.repeat(np.arange(n), counts)
    cols = np.fromiter(itertools.chain.from_iterable(edge_lists), dtype=int, count=int(counts.sum()))
    query_rows: list[int] = []
    query_cols: list[int] = []
    # Query milestones: node n is the start, n + 1 ... the goal samples.
    k = _connections(n + len(query), star)
    tries = []
    for qi, (qx, qy) in enumerate(query):
        d = np.hypot(pts[:, 0] - qx, pts[:, 1] - qy)
        near = np.argpartition(d, k)[:k] if n > k else np.arange(n)
        tries += [(qi, qx, qy, int(j)) for j in near[np.argsort(d[near])]]
    # The exact checks of the k connections a query milestone tries: their cost is the covers',
    # not the roadmap's (see _query_cpu_estimate).
    c_connect = time.process_time()
    for qi, qx, qy, j in tries:
        if checker.segment_free(qx, qy, pts[j, 0], pts[j, 1]):
            query_rows += [n + qi, j]
            query_cols += [j, n + qi]
    timings["connect_cpu_time"] = time.process_time() - c_connect
    timings["connect_k"] = k
    allp = np.vstack([pts, np.array(query)])
    rows_a = np.concatenate([rows, np.array(query_rows, dtype=int)])
    cols_a = np.concatenate([cols, np.array(query_cols, dtype=int)])
    x, y = allp[:, 0].copy(), allp[:, 1].copy()  # contiguous: the same differences, half the time
    w = np.hypot(x[rows_a] - x[cols_a], y[rows_a] - y[cols_a])
    w = np.maximum(w, 1e-300)  # a zero weight would read as "no edge"
    m = len(allp)
    graph = csr_matrix((w, (rows_a, cols_a)), shape=(m, m))
    dist, pred = dijkstra(graph, directed=False, indices=n, return_predecessors=True)
    goals = np.arange(n + 1, m)
    if len(goals) == 0 or not np.isfinite(dist[goals]).any():
        return n, None
    best = int(goals[np.argmin(dist[goals])])
    chain = [best]
    while chain[-1] != n:
        chain.append(int(pred[chain[-1]]))
    chain.reverse()
    return n, [tuple(allp[i]) for i in chain]


def _finish(result: dict) -> dict:
    import resource

    ru = resource.getrusage(resource.RUSAGE_SELF)
    result["cpu_time"] = ru.ru_utime + ru.ru_stime
    return result


GOAL_SAMPLES = 32  # goal states on the goal circle offered to the planners (see below)


def _disk_goal_region(ob, si, gx: float, gy: float, radius: float, tol: float):
    """The goal disk in the plane: every state within ``radius`` of the goal point satisfies it.

    The harness counts a path as a success when it ends in this disk, and the exact optimum
    (``optimal``) is the shortest path to the disk, which ends on its boundary circle. So
    goal samples are GOAL_SAMPLES points evenly spaced on that circle (a finite set, as
    OMPL's informed samplers and BIT* need: they take ``maxSampleCount`` goal states as
    foci); a path ending at the nearest of them is at most about r (pi / 32)^2 / 2 longer
    than one ending at the best point of the circle, and any tree state inside the disk
    counts as reaching the goal too.
    """
    phis = [2.0 * math.pi * k / GOAL_SAMPLES for k in range(GOAL_SAMPLES)]
    # A hair inside the circle, so that rounding never puts a goal sample outside the disk.
    rr = radius * (1.0 - 1e-12)
    points = [(gx + rr * math.cos(p), gy + rr * math.sin(p)) for p in phis]

    class GoalDisk(ob.GoalSampleableRegion):
        def __init__(self):
            super().__init__(si)
            self.setThreshold(tol)
            self._next = 0

        def distanceGoal(self, s) -> float:
            return max(0.0, math.hypot(s[0] - gx, s[1] - gy) - radius)

        def sampleGoal(self, s) -> None:
            x, y = points[self._next % GOAL_SAMPLES]
            self._next += 1
            s[0], s[1] = x, y

        def maxSampleCount(self) -> int:
            return GOAL_SAMPLES

    return GoalDisk()


def _dubins_goal_region(ob, si, gx: float, gy: float, radius: float, seed: int):
    """The goal disk of a Dubins car: any state within ``radius`` of the goal, any heading.

    A sampleable region (RRT* biases some samples towards it; PRM and FMT need one): goal
    samples are uniform in the disk with a uniform heading, from a generator seeded by the
    run's seed, so a seeded run stays reproducible.
    """
    rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, 0x0D0B1A5])

    class GoalDisk(ob.GoalSampleableRegion):
        def __init__(self):
            super().__init__(si)
            self.setThreshold(radius)

        def distanceGoal(self, s) -> float:
            return math.hypot(s.getX() - gx, s.getY() - gy)

        def sampleGoal(self, s) -> None:
            r = radius * math.sqrt(rng.random())
            phi = 2.0 * math.pi * rng.random()
            s.setX(gx + r * math.cos(phi))
            s.setY(gy + r * math.sin(phi))
            s.setYaw(2.0 * math.pi * rng.random() - math.pi)

        def maxSampleCount(self) -> int:
            return 1 << 20

    return GoalDisk()


# --------------------------------------------------------------------------- the child process


def _watch_report(phase: int, started: float, due: float, evaluated: float, said_stop: float) -> None:
    """Write the solve's progress to the page the parent reads (said_stop is kept once set)."""
    page = _watch_page
    old = struct.unpack_from(_WATCH_FORMAT, page, 0)
    if old[4] > 0.0:
        said_stop = old[4]
    struct.pack_into(_WATCH_FORMAT, page, 0, float(phase), started, due, evaluated, said_stop)


def _ignored_stop(page: mmap.mmap, pid: int, planner: str, budget: float) -> str | None:
    """Why the child's solve should be stopped now, or None: it ran past its stop by more than
    the grace (see STOP_GRACE_MIN) in CPU seconds, without evaluating the termination condition
    or after the condition said stop."""
    phase, started, due, evaluated, said_stop = struct.unpack_from(_WATCH_FORMAT, page, 0)
    if phase != 1.0:
        return None
    cpu = _child_cpu(pid)
    if cpu is None:
        return None
    stop_at = said_stop if said_stop > 0.0 else due
    grace = max(STOP_GRACE_MIN, STOP_GRACE_FRACTION * budget)
    if cpu < stop_at + grace:
        return None
    killed = f"its process was killed after {cpu - started:.3g} s CPU of solving"
    if said_stop > 0.0:
        return (f"OMPL's {planner} ignored its termination condition: the condition said stop "
                f"{said_stop - started:.3g} s CPU into the solve and the planner ran on; {killed}")
    return (f"OMPL's {planner} stopped evaluating its termination condition "
            f"{evaluated - started:.3g} s CPU into the solve and ran past its {budget:g} s CPU budget "
            f"without it; {killed}")


class _StopIgnored(Exception):
    """Raised in the parent while reading a child that ignores its termination condition."""


class ChildFailure(RuntimeError):
    """The child process died, hung, or could not run the job; ``kind`` is a run status."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


def _set_parent_death_signal() -> None:
    """Have the kernel SIGKILL this process when its parent dies (Linux; a no-op elsewhere)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def _stderr_lines(f) -> list[str]:
    """What the child wrote to its stderr, nanobind's leak reports dropped."""
    try:
        f.seek(0)
        text = f.read().decode("utf-8", "replace")
    except OSError:
        return []
    return [ln.strip() for ln in text.splitlines()
            if ln.strip() and "leaked" not in ln and "nanobind" not in ln and "refleaks" not in ln]


def _stderr_tail(f) -> str:
    return " | ".join(_stderr_lines(f)[-4:])


def _child_cpu(pid: int) -> float | None:
    """CPU seconds (user + system) a child process has used so far, from /proc; None elsewhere."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def _read_message(fd: int, deadline: float, extend=None, watch=None) -> bytes | None:
    """Read one length-prefixed message from ``fd`` until ``deadline``; None on EOF first.

    ``extend()``, called when the deadline passes, gives a later deadline or None (time out).
    ``watch()``, called every WATCH_INTERVAL while waiting, gives None or the message of a
    :class:`_StopIgnored` to raise."""
    buf = bytearray()
    while True:
        remaining = deadline - time.monotonic()
        if remaining <= 0 and extend is not None:
            later = extend()
            if later is not None:
                deadline, remaining = later, later - time.monotonic()
        if remaining <= 0:
            raise TimeoutError
        ready, _, _ = select.select([fd], [], [], remaining if watch is None else min(remaining, WATCH_INTERVAL))
        if not ready:
            why = watch() if watch is not None else None
            if why is not None:
                raise _StopIgnored(why)
            continue  # the deadline has passed (extend it or time out, above), or a look at the child
        chunk = os.read(fd, 1 << 16)
        if not chunk:
            break
        buf += chunk
    if len(buf) < 8:
        return None
    (n,) = struct.unpack("<Q", buf[:8])
    return bytes(buf[8:8 + n]) if len(buf) >= 8 + n else None


def _describe_exit(status: int) -> str:
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        try:
            name = signal.Signals(sig).name
        except ValueError:
            name = f"signal {sig}"
        return f"killed by {name}"
    return f"exit code {os.WEXITSTATUS(status)}"


def _run_forked(job: dict, timeout: float) -> dict:
    global _watch_page
    page = mmap.mmap(-1, struct.calcsize(_WATCH_FORMAT))  # anonymous and shared with the child
    read_fd, write_fd = os.pipe()
    err = tempfile.TemporaryFile()  # noqa: SIM115 (closed in the finally below)
    parent = os.getpid()
    pid = os.fork()
    if pid == 0:  # the child: never returns
        code = 0
        try:
            os.close(read_fd)
            _set_parent_death_signal()
            if os.getppid() != parent:  # the parent died before the death signal was armed
                os._exit(1)
            # OMPL logs and the bindings' exit-time leak reports go to fd 2: keep them (and any
            # crash report) in a file the parent reads only when something went wrong.
            os.dup2(err.fileno(), 2)
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)
            import faulthandler

            # A crash or a hang leaves a Python traceback on fd 2 for the parent's message;
            # the watchdog ends a hung child itself shortly before the parent would kill it.
            faulthandler.enable(file=err, all_threads=True)
            faulthandler.dump_traceback_later(max(1.0, STARVED_LIMIT * timeout - 1.0), exit=True, file=err)
            _watch_page = page
            # The objects inherited from the parent (its modules, the world) live as long as
            # this child: frozen, a full garbage collection during the solve need not walk them.
            gc.freeze()
            try:
                payload = pickle.dumps(solve(job), protocol=pickle.HIGHEST_PROTOCOL)
            except BaseException as e:  # noqa: BLE001 - report, do not raise into the parent's stack
                payload = pickle.dumps({"seed_applied": True, "error": f"{type(e).__name__}: {e}"})
            data = struct.pack("<Q", len(payload)) + payload
            view = memoryview(data)
            while view:
                view = view[os.write(write_fd, view):]
        except BaseException:  # noqa: BLE001 (reported, never raised through OMPL or the fork)
            code = 1
        finally:
            os._exit(code)  # skip interpreter teardown: no atexit, no leak reports
    os.close(write_fd)
    t0 = time.monotonic()
    used = [0.0]

    def still_working() -> float | None:
        """The budget is CPU time: a child that a busy machine starves of CPU (it is still using
        some, but less than ``timeout`` CPU seconds so far) gets more wall time, up to
        STARVED_LIMIT x timeout; one that uses none (a hang) or too much is stopped."""
        cpu = _child_cpu(pid)
        now = time.monotonic()
        if cpu is None or cpu >= timeout or cpu <= used[0] or now - t0 >= STARVED_LIMIT * timeout:
            return None
        used[0] = cpu
        return now + max(1.0, timeout / 4)

    def ignored_stop() -> str | None:
        return _ignored_stop(page, pid, job["planner"], job["budget"])

    try:
        try:
            data = _read_message(read_fd, t0 + timeout, still_working, ignored_stop)
        except _StopIgnored as e:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            raise ChildFailure("timeout", str(e)) from None
        except TimeoutError:
            os.kill(pid, signal.SIGABRT)  # faulthandler writes the child's stack to its stderr file
            try:
                _read_message(read_fd, time.monotonic() + 1.0)
            except TimeoutError:
                pass
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            tail = _stderr_tail(err)
            raise ChildFailure("timeout", f"the OMPL solve did not return within {timeout:.3g} s "
                                          f"({time.monotonic() - t0:.3g} s wall, {used[0]:.3g} s CPU); "
                                          "its process was killed" + (f": {tail}" if tail else "")) from None
        _, status = os.waitpid(pid, 0)
        if data is None:
            tail = _stderr_tail(err)
            if any(ln.startswith("Timeout (") for ln in _stderr_lines(err)):
                raise ChildFailure("timeout", f"the OMPL solve did not return within {timeout:.3g} s "
                                              f"and was stopped: {tail}")
            raise ChildFailure("error", f"the OMPL solve crashed ({_describe_exit(status)})"
                                        + (f": {tail}" if tail else ""))
        return pickle.loads(data)
    except BaseException:
        # Interrupted (Ctrl-C, a harness timeout): never leave the child behind.
        try:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
        except (ProcessLookupError, ChildProcessError):
            pass
        raise
    finally:
        os.close(read_fd)
        err.close()
        page.close()


def _run_fresh_interpreter(job: dict, timeout: float) -> dict:
    """The slow path: a new interpreter, for a caller whose OMPL generator has already started."""
    cmd = [sys.executable, "-m", "planners._ompl_worker"]
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")])))
    with tempfile.TemporaryFile() as err:
        try:
            proc = subprocess.run(cmd, input=pickle.dumps(job), stdout=subprocess.PIPE, stderr=err,
                                  timeout=timeout, env=env, check=False)
        except subprocess.TimeoutExpired:
            raise ChildFailure("timeout", f"the OMPL solve did not return within {timeout:.3g} s; "
                                          "its process was killed") from None
        if proc.returncode != 0 or not proc.stdout:
            status = -proc.returncode if proc.returncode < 0 else proc.returncode
            what = (f"killed by {signal.Signals(status).name}" if proc.returncode < 0
                    else f"exit code {proc.returncode}")
            tail = _stderr_tail(err)
            raise ChildFailure("error", f"the OMPL solve crashed ({what})" + (f": {tail}" if tail else ""))
        return pickle.loads(proc.stdout)


def run_job(job: dict, timeout: float | None = None) -> dict:
    """Run ``job`` in a child process seeded before any OMPL random draw; the result dict.

    Raises :class:`ChildFailure` when the child crashes (kind "error") or hangs past
    ``timeout`` seconds (kind "timeout"; default: twice the budget plus 10 s).
    """
    if timeout is None:
        timeout = 2.0 * job["budget"] + 10.0
    # Loading the bindings here (which draws no random number) spares every child the import.
    import ompl.base
    import ompl.geometric
    import ompl.util  # noqa: F401  (imported for the children's sake)

    t0 = time.perf_counter()
    result = _run_forked(job, timeout)
    result["process"] = "fork"
    if not result.get("seed_applied", False):
        result = _run_fresh_interpreter(job, timeout)
        result["process"] = "fresh interpreter"
        if not result.get("seed_applied", False):
            raise ChildFailure("error", "could not seed OMPL's random generator in a fresh process")
    result["wall_time"] = time.perf_counter() - t0
    return result


def _main() -> int:
    """``python -m planners._ompl_worker``: read a pickled job on stdin, write the result."""
    job = pickle.load(sys.stdin.buffer)
    _set_parent_death_signal()
    out = sys.stdout.buffer
    sys.stdout = sys.stderr  # nothing but the result may reach the pipe
    try:
        result = solve(job)
    except Exception as e:  # noqa: BLE001 (reported, never raised through OMPL or the fork)
        result = {"seed_applied": True, "error": f"{type(e).__name__}: {e}"}
    out.write(pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL))
    out.flush()
    os._exit(0)


if __name__ == "__main__":
    sys.exit(_main())
