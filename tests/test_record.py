"""bench.record: the JSON text of a run record (json_line)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from bench.record import json_line, jsonable


def _floats(n: int = 20000) -> list[float]:
    rng = np.random.default_rng(7)
    x = rng.standard_normal(n) * 10.0 ** rng.integers(-30, 30, n)
    specials = [0.0, -0.0, 0.1, 1e-05, 1e-07, 1e16, 1e22, 5e-324, 1.7976931348623157e308, 2.0 ** 53 + 2]
    return specials + x.tolist()


def test_a_json_line_reads_back_as_the_same_floats_bit_for_bit():
    xs = _floats()
    back = json.loads(json_line(xs))
    assert back == xs
    assert [math.copysign(1.0, v) for v in back] == [math.copysign(1.0, v) for v in xs]  # -0.0 kept


def test_a_json_line_is_one_compact_line_of_the_plain_record():
    rec = {"world": "m\u00e9\nx", "seed": 3, "ok": True, "none": None, "path": [[0.5, 1.25], [2.0, -3.0]],
           "trace": {"nested": {"a": [1, 2.5]}}, "nan": float("nan"), "v": np.float64(1.5), "arr": np.arange(3)}
    text = json_line(jsonable(rec))
    assert "\n" not in text and ", " not in text and ": " not in text
    assert json.loads(text) == json.loads(json.dumps(jsonable(rec)))
    assert json.loads(text)["nan"] is None


def test_what_orjson_refuses_is_written_by_json_instead():
    big = {"count": 2 ** 70, "x": [0.1, 1e-07]}
    text = json_line(big)
    assert json.loads(text) == big and ", " not in text


def test_a_json_line_refuses_what_is_not_plain_json():
    # jsonable's output is plain; anything else is the caller's error, not a silent str()
    with pytest.raises(TypeError):
        json_line({"x": object()})
    with pytest.raises(TypeError):
        json_line({"k": {1, 2}})
