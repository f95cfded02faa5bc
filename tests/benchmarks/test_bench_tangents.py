"""Speed of the common-tangent search (bench.tangents) at the sizes the exact planner asks for.

The lazy A* of planners/optimal.py opens covers one at a time; each opening asks for the common
tangents of the cover with its ~128 nearest (sometimes 256 or 512) and then with ~70 candidates
(:func:`bench.tangents.sign_change_bitangents`, one ellipse repeated against many), and redoes
the pairs that are not disjoint with the full search (:func:`bench.tangents.bitangents`, mostly
one or two crossing pairs at a time). The covers are those of the scaling benchmark's random
world of 1,000 covers (tools/scaling.py: 4,000 x 40, seed 1).

    python -m pytest tests/benchmarks/test_bench_tangents.py --benchmark-enable \\
        --benchmark-timer time.process_time -q

The file uses only the public API, so the same file times another checkout:
copy it out of the tree and run it with ``PYTHONPATH=<checkout>`` (the before/after of a change).
The default run (``--benchmark-disable``) calls each once and checks the answer.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from bench import tangents
from bench.generate import generate_world
from bench.geometry import Ellipses
from bench.world import parse_world


@functools.lru_cache(maxsize=1)
def _covers() -> Ellipses:
    # tools/scaling.py's make_world(1000)
    g = generate_world("random", 1, 0, checker=None, obstacles=1000, size=(4000.0, 40.0))
    return parse_world(dict(g.doc, name="random_n1000"), "<random_n1000>").covers


def _one_against_nearest(m: int, cover: int = 500) -> tuple[Ellipses, Ellipses]:
    covers = _covers()
    d = np.hypot(*(covers.centers - covers.centers[cover]).T)
    near = np.argsort(d)[1:m + 1]
    return covers.take(np.full(m, cover)), covers.take(near)


def _incomplete_pairs(count: int) -> tuple[Ellipses, Ellipses]:
    """The first ``count`` pairs of near covers whose grid does not show four lines (crossing,
    nested, or so close that two roots share a grid interval): the pairs the planner hands to the
    full search."""
    covers = _covers()
    ii, jj = [], []
    for i in range(len(covers)):
        e1, e2 = _one_against_nearest(8, i)
        _, complete = tangents.sign_change_bitangents(e1, e2)
        d = np.hypot(*(covers.centers - covers.centers[i]).T)
        near = np.argsort(d)[1:9]
        ii += [i] * int(np.sum(~complete))
        jj += list(near[~complete])
        if len(ii) >= count:
            break
    return covers.take(ii[:count]), covers.take(jj[:count])


def _assert_tangent(bt: tangents.Bitangents, e1: Ellipses, e2: Ellipses) -> None:
    """Every line is a common tangent: the support functions agree at its normal."""
    a1, a2 = e1.take(bt.pair), e2.take(bt.pair)
    h1 = tangents.support_function(a1, bt.alpha)
    h2 = np.where(bt.kind == tangents.OUTER, tangents.support_function(a2, bt.alpha),
                  -tangents.support_function(a2, bt.alpha + np.pi))
    scale = np.max(np.abs(_covers().centers)) + np.max(_covers().semi_axes)
    assert np.all(np.abs(h1 - h2) <= 1e-9 * scale)


@pytest.mark.parametrize("m", [70, 128, 512])
def test_bench_sign_change_bitangents_one_against_nearest(benchmark, m):
    """The planner's call at each cover it opens."""
    e1, e2 = _one_against_nearest(m)
    bt, complete = benchmark(tangents.sign_change_bitangents, e1, e2)
    assert complete.sum() > m // 2
    # a complete (disjoint) pair has its two outer and two inner lines
    counts = np.bincount(bt.pair * 2 + bt.kind, minlength=2 * m).reshape(m, 2)
    assert np.all(counts[complete] == 2)
    _assert_tangent(bt, e1, e2)


@pytest.mark.parametrize("count", [1, 2, 64])
def test_bench_bitangents_incomplete_pairs(benchmark, count):
    """The full search (grid, dips between grid points, refinement) on pairs that cross, nest or
    nearly touch."""
    e1, e2 = _incomplete_pairs(count)
    assert len(e1) == count
    bt = benchmark(tangents.bitangents, e1, e2)
    outer, inner = np.bincount(bt.pair * 2 + bt.kind, minlength=2 * count).reshape(count, 2).T
    # crossing: 2 or 4 outer lines and no inner one; nested: none; disjoint: 2 and 2
    assert np.all(np.where(inner == 0, np.isin(outer, (0, 2, 4)), (outer == 2) & (inner == 2)))
    if count == 64:
        assert np.sum(inner == 0) > 32  # mostly crossing pairs
    _assert_tangent(bt, e1, e2)
