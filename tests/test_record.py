"""bench.record: the JSON text of a run record (json_line, plain_types, RunRecord.to_json_line)."""

from __future__ import annotations

import collections
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from bench.record import RunRecord, json_line, jsonable, plain_types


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


def test_plain_types_are_exact_json_types_only():
    assert plain_types({"a": [1, 2.5, None, True, "s", (1.0, [2])], "b": {"c": []}})
    assert plain_types([]) and plain_types("s") and plain_types(None)
    for x in ({1: "a"}, {"a": np.float64(1.0)}, [np.int64(1)], {"a": {"b": [1, object()]}},
              collections.OrderedDict(a=1), {"a": Path("p")}, [["x", b"bytes"]]):
        assert not plain_types(x), x


def _record(**changes) -> RunRecord:
    base = {name: f.default for name, f in RunRecord.__dataclass_fields__.items()
            if f.default is not dataclasses.MISSING}
    base.update(world="model4", world_hash="h", planner="dummy_target", planner_config_hash="c", seed=1,
                status="success", path=np.array([[0.0, 1.0, 0.5], [2.0, 3.0, -0.25]]),
                trace={"n": 3, "xs": [0.1, 1e-07, float("nan")], "deep": {"k": [[1, 2], (3, 4)]}},
                params={"step": 0.1}, progress=((0.0, 1.5), (0.5, float("inf"))))
    base.update(changes)
    return RunRecord(**{k: v for k, v in base.items() if k in RunRecord.__dataclass_fields__})


@pytest.mark.parametrize("trace", [
    {"n": 3, "xs": [0.1, 1e-07, float("nan")], "deep": {"k": [[1, 2], (3, 4)]}},  # plain: the fast way
    {"np": np.float64(2.5), "arr": np.arange(3)},  # numpy inside: to_dict's way
    {"big": 2 ** 70, "x": [1.5]},  # beyond orjson
    {},
])
def test_a_records_json_line_is_that_of_its_plain_dict(trace):
    rec = _record(trace=trace)
    assert rec.to_json_line() == json_line(rec.to_dict())
    assert json.loads(rec.to_json_line()) == json.loads(json.dumps(rec.to_dict()))
    tupled = _record(trace=trace, path=((0.0, 1.0), (2.0, 3.0)))
    assert tupled.to_json_line() == json_line(tupled.to_dict())
