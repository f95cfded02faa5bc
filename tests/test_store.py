"""bench.store: versioned schema, exact round trips, resume keys, concurrent writers."""

from __future__ import annotations

import multiprocessing as mp
import sqlite3

import numpy as np
import pytest

from bench.record import RunRecord
from bench.store import (
    SCHEMA_VERSION,
    Store,
    StoreError,
    decode_path,
    encode_path,
    list_experiments,
    load_runs,
    load_runs_by_keys,
    load_worlds,
)


def record(seed=1, experiment="e1", **kw) -> RunRecord:
    base = {"world": "w", "planner": "p", "params": {"k1": 90.0}, "seed": seed, "status": "success",
            "correct": True, "world_hash": "wh", "planner_config_hash": "ch", "experiment": experiment,
            "path_length": 1.25, "planning_time": 0.5, "cpu_time": 0.4, "cusps": 0,
            "path": np.array([[0.0, 0.0], [1 / 3, 2 / 7], [np.pi, np.e]]),
            "trace": {"dummy_targets": [[1, 2]], "note": "x"}, "progress": ((0.1, 5.0), (0.2, None))}
    base.update(kw)
    return RunRecord(**base)


def test_a_run_round_trips_exactly(tmp_path):
    db = tmp_path / "r.sqlite"
    with Store(db) as s:
        s.add_world("wh", "w", "w.json", {"format": "navbench-world/1", "name": "w"})
        s.add_config("ch", "p", "1.0", {"k1": 90.0})
        s.add_experiment({"id": "e1", "name": "x", "created": "2026-01-01T00:00:00", "command": "bench run"})
        assert s.add_run(record()) is not None
    (r,) = load_runs(db)
    assert r["path"] == [[0.0, 0.0], [1 / 3, 2 / 7], [np.pi, np.e]]  # float64: exact
    assert r["trace"] == {"dummy_targets": [[1, 2]], "note": "x"}
    assert r["progress"] == [[0.1, 5.0], [0.2, None]]
    assert r["params"] == {"k1": 90.0} and r["correct"] is True and r["cusps"] == 0
    assert r["path_length"] == 1.25 and r["status"] == "success" and r["seed"] == 1
    assert load_worlds(db) == {"wh": {"format": "navbench-world/1", "name": "w"}}
    (e,) = list_experiments(db)
    assert e["id"] == "e1" and e["command"] == "bench run" and e["runs_stored"] == 1


def test_one_row_per_experiment_world_config_seed(tmp_path):
    db = tmp_path / "r.sqlite"
    with Store(db) as s:
        assert s.add_run(record()) is not None
        assert s.add_run(record()) is None  # the same run again: kept once
        s.add_run(record(seed=2))
        s.add_run(record(experiment="e2"))
        assert s.stored_keys() == {("wh", "ch", 1), ("wh", "ch", 2)}
    assert len(load_runs(db)) == 3 and len(load_runs(db, "e2")) == 1
    assert [r["seed"] for r in load_runs_by_keys(db, [("wh", "ch", 1), ("wh", "ch", 2)])] == [2, 1]


def test_reading_back_by_keys_takes_the_latest_run_per_key_under_the_conditions(tmp_path):
    # the same experiment stored many times (a user re-running it): one row per key comes back,
    # the latest under the given run conditions, and keys not asked for stay out
    db = tmp_path / "r.sqlite"
    with Store(db) as s:
        for i, cond in enumerate(["c1", "c1", "c2", "c1", "c2"]):
            s.add_run(record(experiment=f"e{i}", conditions=cond, path_length=float(i)))
        s.add_run(record(seed=3, experiment="e9", conditions="c1"))
    got = load_runs_by_keys(db, [("wh", "ch", 1)], conditions="c1")
    assert [(r["experiment"], r["path_length"]) for r in got] == [("e3", 3.0)]
    assert [r["experiment"] for r in load_runs_by_keys(db, [("wh", "ch", 1)], conditions="c2")] == ["e4"]
    assert [r["experiment"] for r in load_runs_by_keys(db, [("wh", "ch", 1)])] == ["e4"]
    assert [r["experiment"] for r in load_runs_by_keys(db, [("wh", "ch", 1), ("wh", "ch", 3)], "c1")] == ["e3", "e9"]
    assert load_runs_by_keys(db, [("wh", "ch", 1)], conditions="c3") == []


def test_reading_back_without_blobs_gives_the_same_scalars_and_empty_blobs(tmp_path):
    # what a table needs: every scalar field and the parameters as with blobs, no path, trace
    # or progress (the path, the trace and the progress rows are not read)
    db = tmp_path / "r.sqlite"
    with Store(db) as s:
        s.add_config("ch", "p", "1.0", {"k1": 90.0})
        for seed in (1, 2):
            s.add_run(record(seed=seed, path_length=float(seed)))
    keys = [("wh", "ch", 1), ("wh", "ch", 2)]
    full, light = load_runs_by_keys(db, keys), load_runs_by_keys(db, keys, blobs=False)
    assert len(full) == len(light) == 2
    for f, g in zip(full, light, strict=True):
        assert f["path"] and f["trace"] and f["progress"]
        assert (g["path"], g["trace"], g["progress"]) == ([], {}, [])
        blobs = ("path", "trace", "progress")
        assert {k: v for k, v in f.items() if k not in blobs} == {k: v for k, v in g.items() if k not in blobs}
        assert g["params"] == {"k1": 90.0}


def test_paths_are_stored_uncompressed_and_older_compressed_ones_still_read():
    import zlib

    p = np.cumsum(np.random.default_rng(3).random((475, 3)), axis=0)
    dims, n, blob = encode_path(p)
    assert (dims, n) == (3, 475) and len(blob) >= p.nbytes  # zlib's stored blocks: float64 barely compresses
    assert decode_path(dims, n, blob) == p.tolist()
    for level in (1, 6, 9):  # what databases written before hold
        assert decode_path(dims, n, zlib.compress(p.tobytes(), level)) == p.tolist()


def test_empty_and_nan_paths(tmp_path):
    assert decode_path(*encode_path(np.zeros((0, 2)))) == []
    assert decode_path(*encode_path([[0.0, 1.0], [np.nan, 2.0]])) == [[0.0, 1.0], [None, 2.0]]
    db = tmp_path / "r.sqlite"
    with Store(db) as s:
        s.add_run(record(path=(), status="error", correct=False))
    assert load_runs(db)[0]["path"] == []


def test_wal_mode_and_schema_version(tmp_path):
    db = tmp_path / "r.sqlite"
    Store(db).close()
    con = sqlite3.connect(db)
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert con.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    con.execute("PRAGMA user_version = 99")
    con.commit()
    con.close()
    with pytest.raises(StoreError, match="newer than this navbench reads"):
        Store(db)
    con = sqlite3.connect(db)
    con.execute("PRAGMA user_version = 0")
    con.commit()
    con.close()
    with pytest.raises(StoreError, match="start a new database with --db"):
        load_runs(db)


def test_foreign_files_are_refused_with_a_message(tmp_path):
    other = tmp_path / "other.sqlite"
    con = sqlite3.connect(other)
    con.execute("CREATE TABLE t (x)")
    con.commit()
    con.close()
    with pytest.raises(StoreError, match="not a navbench results database"):
        Store(other)
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"this is not sqlite at all" * 100)
    with pytest.raises(StoreError, match="not a navbench results database"):
        load_runs(junk)
    with pytest.raises(StoreError, match="no such results database"):
        load_runs(tmp_path / "missing.sqlite")


def _writer(db: str, offset: int, n: int) -> None:
    with Store(db) as s:
        for i in range(n):
            s.add_run(record(seed=offset + i))


def test_concurrent_writers_never_fail_with_database_is_locked(tmp_path):
    db = str(tmp_path / "r.sqlite")
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_writer, args=(db, k * 1000, 60)) for k in range(3)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
    assert [p.exitcode for p in procs] == [0, 0, 0]
    assert len(load_runs(db)) == 180


def _three_experiments(db) -> None:
    """e1 "alpha", e2 and e3 both "beta", created in that order; ids share the prefix "2026"."""
    with Store(db) as s:
        for i, (eid, name) in enumerate((("20260101T000000-aaaaaa", "alpha"), ("20260102T000000-bbbbbb", "beta"),
                                         ("20260103T000000-bbbbcc", "beta")), 1):
            s.add_experiment({"id": eid, "name": name, "created": f"2026-01-0{i}T00:00:00", "command": "bench run"})


def test_an_experiment_is_found_by_id_prefix_name_or_latest(tmp_path):
    from bench.store import find_experiment

    db = tmp_path / "r.sqlite"
    _three_experiments(db)
    assert find_experiment(db, "latest")["id"] == "20260103T000000-bbbbcc"
    assert find_experiment(db, "20260102T000000-bbbbbb")["name"] == "beta"  # the full id
    assert find_experiment(db, "alpha")["id"] == "20260101T000000-aaaaaa"  # a unique name
    assert find_experiment(db, "20260102")["id"] == "20260102T000000-bbbbbb"  # a unique prefix
    assert find_experiment(db, "20260103T000000-bbbbc")["id"] == "20260103T000000-bbbbcc"


@pytest.mark.parametrize(("ref", "words"), [
    ("beta", ["experiment name 'beta' is ambiguous: 2 experiments", "20260102T000000-bbbbbb",
              "20260103T000000-bbbbcc", "`latest`"]),
    ("2026", ["experiment id prefix '2026' is ambiguous: 3 experiments", "20260101T000000-aaaaaa"]),
    ("gamma", ["no experiment 'gamma' (experiments: ", "alpha", "or `latest`"]),
])
def test_an_ambiguous_or_unknown_experiment_is_one_line_listing_candidates(tmp_path, ref, words):
    from bench.store import find_experiment

    db = tmp_path / "r.sqlite"
    _three_experiments(db)
    with pytest.raises(StoreError) as e:
        find_experiment(db, ref)
    text = str(e.value)
    assert "\n" not in text and text.startswith(f"{db}: ")
    for w in words:
        assert w in text, text


def test_an_empty_database_has_no_latest_experiment(tmp_path):
    from bench.store import find_experiment

    db = tmp_path / "r.sqlite"
    Store(db).close()
    with pytest.raises(StoreError, match="no experiments stored"):
        find_experiment(db, "latest")


def test_runs_come_back_in_the_order_bench_run_printed_them():
    from bench.store import in_run_order

    spec = {"planners": [{"name": "b", "label": ""}, {"name": "a", "label": "a fast"}, {"name": "a", "label": ""}]}
    # completion order of parallel workers (ids), not the experiment's order
    runs = [{"id": i, "world_hash": w, "planner": p, "label": lab, "seed": s}
            for i, (w, p, lab, s) in enumerate([("w1", "a", "", 2), ("w1", "a", "a fast", 1), ("w2", "b", "", 1),
                                                ("w1", "b", "", 1), ("w1", "a", "", 1)])]
    got = [(r["world_hash"], r["label"] or r["planner"], r["seed"]) for r in in_run_order(runs, {"spec": spec})]
    assert got == [("w1", "b", 1), ("w1", "a fast", 1), ("w1", "a", 1), ("w1", "a", 2), ("w2", "b", 1)]


def test_json_text_is_the_text_of_the_plain_copy():
    import collections
    import json

    from bench.record import json_line, jsonable
    from bench.store import json_text

    cases = [
        {"a": [1.5, 2, None, True, "s"], "b": {"c": [[1.0, 2.0], (3.0, 4.0)]}},  # plain: the fast path
        {"nan": float("nan"), "inf": [float("-inf")]},  # non-finite: None
        {"np": np.float32(0.1), "i": np.int64(3), "arr": np.arange(3.0), "b": np.bool_(True)},
        {True: 1, None: 2, 1.5: 3, 2: 4},  # keys json.dumps would spell otherwise (true, null)
        {"nested": [{"k": {False: 0}}]},
        collections.OrderedDict([(1, "x")]),
        {"f64": np.float64(2.5), "t": (1, (2, {"x": np.nan}))},
        {"plain nan": [1.0, float("nan")], "big": 2 ** 70},  # orjson refuses the int, json the nan
        {"when": __import__("datetime").date(2026, 12, 24)},  # orjson would spell it otherwise
        [],
        "text",
    ]
    for x in cases:
        assert json_text(x) == json_line(jsonable(x)), x
        assert json.loads(json_text(x)) == json.loads(json.dumps(jsonable(x))), x


def test_a_trace_round_trips_through_the_store_as_its_plain_copy(tmp_path):
    db = tmp_path / "t.sqlite"
    trace = {"a": [1.0, np.float64(2.5), float("nan")], "d": {True: np.int64(7)}, "s": "x"}
    with Store(db) as s:
        s.add_run(record(trace=trace))
    (got,) = load_runs(db)
    assert got["trace"] == {"a": [1.0, 2.5, None], "d": {"True": 7}, "s": "x"}
