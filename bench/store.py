"""The results database: SQLite with a versioned schema, one row per run, written as runs finish.

Tables: ``experiments``, ``planner_configs`` (name, version, parameters, hash), ``worlds``
(content hash and JSON), ``optimal`` (the exact optimum per world hash, a cache), ``runs``
(every metric of :class:`bench.record.RunRecord`), ``paths`` and ``traces`` (zlib-compressed
float64 / JSON blobs) and ``progress`` (anytime best cost over time). The database runs in WAL
mode with a busy timeout, and every write is its own ``BEGIN IMMEDIATE`` transaction, so an
interrupted run loses nothing already stored and two concurrent writers wait for each other
instead of failing with "database is locked".

Readers for reports: :func:`load_runs`, :func:`load_worlds`, :func:`list_experiments`, and
:func:`find_experiment` (an experiment by id, unique id prefix, name or ``latest``).
"""

from __future__ import annotations

import json
import os
import socket
import sqlite3
import time
import typing
import zlib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from bench.errors import NavbenchError as CLIError
from bench.record import SCALAR_FIELDS, RunRecord, json_line, jsonable, plain_types

__all__ = [
    "DEFAULT_DB",
    "SCHEMA_VERSION",
    "Store",
    "StoreError",
    "decode_path",
    "encode_path",
    "find_experiment",
    "in_run_order",
    "json_text",
    "list_experiments",
    "load_runs",
    "load_worlds",
]

SCHEMA_VERSION = 1
APPLICATION_ID = 0x4E564243  # "NVBC": marks the file as a navbench results database
DEFAULT_DB = "results/navbench.sqlite"
BUSY_TIMEOUT_S = 120.0


class StoreError(CLIError):
    """The results database cannot be used as it is; the message says what to do."""


def _sql_type(annotation: str) -> str:
    if annotation.startswith("float"):
        return "REAL"
    if annotation.startswith(("int", "bool")):
        return "INTEGER"
    return "TEXT"


_HINTS = typing.get_type_hints(RunRecord)
# run columns in the record's own order; identity first so that a human reading the table sees it
_RUN_COLUMNS = [(f.name, _sql_type(str(f.type))) for f in fields(RunRecord) if f.name in SCALAR_FIELDS]
_BOOL_COLUMNS = {f.name for f in fields(RunRecord) if _HINTS[f.name] is bool}

_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS experiments (
    id TEXT PRIMARY KEY, name TEXT, created TEXT, finished TEXT, state TEXT, command TEXT,
    spec_hash TEXT, spec TEXT, navbench_version TEXT, host TEXT, platform TEXT, python TEXT,
    cpu TEXT, budget REAL, time_limit REAL, jobs INTEGER, executor TEXT, runs_planned INTEGER
);
CREATE TABLE IF NOT EXISTS planner_configs (
    hash TEXT PRIMARY KEY, name TEXT NOT NULL, version TEXT, params TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS worlds (
    hash TEXT PRIMARY KEY, name TEXT NOT NULL, source TEXT, doc TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS optimal (
    world_hash TEXT PRIMARY KEY, planner_version TEXT, status TEXT, optimal_length REAL,
    planning_time REAL, message TEXT, computed TEXT
);
CREATE TABLE IF NOT EXISTS runs (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    {", ".join(f"{name} {typ}" for name, typ in _RUN_COLUMNS)},
    UNIQUE (experiment, world_hash, planner_config_hash, seed)
);
CREATE INDEX IF NOT EXISTS runs_key ON runs (world_hash, planner_config_hash, seed);
CREATE INDEX IF NOT EXISTS runs_experiment ON runs (experiment);
CREATE TABLE IF NOT EXISTS paths (
    run_id INTEGER PRIMARY KEY REFERENCES runs(id) ON DELETE CASCADE,
    dims INTEGER NOT NULL, points INTEGER NOT NULL, data BLOB NOT NULL
);
CREATE TABLE IF NOT EXISTS traces (
    run_id INTEGER PRIMARY KEY REFERENCES runs(id) ON DELETE CASCADE, data BLOB NOT NULL
);
CREATE TABLE IF NOT EXISTS claims (
    world_hash TEXT NOT NULL, planner_config_hash TEXT NOT NULL, seed INTEGER NOT NULL,
    conditions TEXT NOT NULL, owner TEXT NOT NULL, host TEXT, pid INTEGER, expires REAL,
    PRIMARY KEY (world_hash, planner_config_hash, seed, conditions)
);
CREATE TABLE IF NOT EXISTS progress (
    run_id INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE, time REAL NOT NULL,
    best_cost REAL, PRIMARY KEY (run_id, time)
);
"""


# zlib levels of the trace and the path blobs. Any level reads back the same (zlib.decompress); 1
# instead of 6 costs 1.5-6 % more bytes and a third to a half of the time (an 8 kB trace: 0.17 ->
# 0.07 ms), which the client pays for every run. A path's float64 coordinates barely compress (138
# stored paths: 12 % smaller at level 1, for 0.20-0.34 ms per 475-point path of 11 kB), so paths
# are stored at level 0, zlib's uncompressed blocks: 7 us, the same format for every reader.
BLOB_LEVEL = 1
PATH_LEVEL = 0


def encode_path(path: Any) -> tuple[int, int, bytes]:
    """(dims, points, blob): float64 little-endian, zlib-compressed (paths must round-trip exactly)."""
    p = np.asarray(path, dtype="<f8")
    if p.size == 0:
        return 2, 0, zlib.compress(b"")
    return int(p.shape[1]), int(p.shape[0]), zlib.compress(np.ascontiguousarray(p).tobytes(), PATH_LEVEL)


def json_text(x: Any) -> str:
    """``json_line(jsonable(x))``, without building the plain copy when ``x`` is plain already
    (as a run's trace from a worker is: the worker made it plain): the same text either way."""
    if plain_types(x):
        try:
            return json_line(x)
        except ValueError:  # a non-finite float beside an int beyond 64 bits: jsonable's turn
            pass
    return json_line(jsonable(x))


def decode_path(dims: int, points: int, blob: bytes) -> list[list[float]]:
    raw = zlib.decompress(blob)
    if not points:
        return []
    p = np.frombuffer(raw, dtype="<f8").reshape(points, dims)
    if np.isfinite(p).all():
        return p.tolist()
    return jsonable(p.tolist())  # a non-finite coordinate (an error run's path) reads as None


def _sqlite_error(path: str | Path, e: sqlite3.Error) -> StoreError:
    """One line naming the database and what is wrong with it (exit 1 for a failing disk)."""
    text = str(e)
    low = text.lower()
    if "locked" in low or "busy" in low:
        return StoreError(f"{path}: the database stayed locked by another process for more than "
                          f"{BUSY_TIMEOUT_S:g} s; nothing was lost, run the command again once it is done "
                          f"(or use another --db)")
    if "readonly" in low or "read-only" in low:
        return StoreError(f"{path}: the database is read-only here ({text}); make it writable or "
                          f"pass another --db")
    if "full" in low:
        return StoreError(f"{path}: disk full while writing the results database ({text}); "
                          f"what was stored before is kept", exit_code=1)
    if "i/o" in low:
        return StoreError(f"{path}: I/O error on the results database ({text})", exit_code=1)
    if "malformed" in low or "not a database" in low or "corrupt" in low:
        return StoreError(f"{path}: corrupt results database ({text}); restore it from a copy "
                          f"or pass another --db")
    if "unable to open" in low:
        return StoreError(f"{path}: cannot open the results database ({text})")
    return StoreError(f"{path}: results database error ({type(e).__name__}: {text})")


def _retrying(path: str | Path, fn: Callable[[], Any]) -> Any:
    """``fn()``, retried while SQLite says the database is locked or busy (a concurrent writer,
    WAL recovery or a schema being created: cases where its own busy handler gives up at once)
    until :data:`BUSY_TIMEOUT_S` has passed; then, and for every other SQLite error, one
    :class:`StoreError` line."""
    deadline = time.monotonic() + BUSY_TIMEOUT_S
    pause = 0.005
    while True:
        try:
            return fn()
        except sqlite3.OperationalError as e:
            low = str(e).lower()
            if ("locked" in low or "busy" in low) and time.monotonic() < deadline:
                time.sleep(min(pause, max(0.0, deadline - time.monotonic())))
                pause = min(0.5, pause * 2)
                continue
            raise _sqlite_error(path, e) from None
        except sqlite3.Error as e:
            raise _sqlite_error(path, e) from None


def _open(p: Path, create: bool) -> sqlite3.Connection:
    """A connection: read-write for a writer; for a reader, read-write when the folder allows
    the WAL side files, else read-only, else immutable (a read-only folder holding a database)."""
    timeout = BUSY_TIMEOUT_S
    if create:
        return sqlite3.connect(str(p), timeout=timeout, isolation_level=None)
    uri = p.resolve().as_uri()
    attempts = [f"{uri}?mode=rw", f"{uri}?mode=ro", f"{uri}?mode=ro&immutable=1"]
    if not os.access(p, os.W_OK) or not os.access(p.parent, os.W_OK):
        attempts = attempts[1:]
    last: sqlite3.Error | None = None
    for a in attempts:
        con = None
        try:
            con = sqlite3.connect(a, uri=True, timeout=timeout, isolation_level=None)
            con.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()  # touches the file (and WAL)
            return con
        except sqlite3.OperationalError as e:
            if con is not None:
                con.close()
            if "locked" in str(e).lower() or "busy" in str(e).lower():
                raise
            last = e  # cannot open or read this way (no -shm can be made): the next way
    assert last is not None
    raise last


def _connect(path: str | Path, create: bool) -> sqlite3.Connection:
    p = Path(path)
    if p.is_dir():
        raise StoreError(f"{path}: is a folder, not a results database file; pass --db FOLDER/NAME.sqlite")
    if not create and not p.exists():
        raise StoreError(f"{path}: no such results database (run `bench run ... --db {path}` first)")
    if not create and not p.is_file():
        raise StoreError(f"{path}: not a regular file, not a navbench results database")
    if create:
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
        except (FileExistsError, NotADirectoryError):
            raise StoreError(f"{path}: cannot create the database: {p.parent} (or a folder above it) "
                             f"is a file, not a folder") from None
        except OSError as e:
            raise StoreError(f"{path}: cannot create the folder {p.parent}: {e.strerror}") from None
        if p.exists() and not p.is_file():
            raise StoreError(f"{path}: not a regular file, cannot hold a results database")
        # SQLite writes its WAL files beside the database: a read-only folder cannot hold a writer's
        if not os.access(p.parent, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
            what = "the database" if p.exists() and not os.access(p, os.W_OK) else f"its folder {p.parent}"
            raise StoreError(f"{path}: the database is read-only here ({what} cannot be written); make it "
                             f"writable or pass another --db")
    try:
        con = _retrying(path, lambda: _open(p, create))
    except StoreError as e:
        if "corrupt" in str(e) or "cannot open" in str(e):
            raise StoreError(f"{path}: not a navbench results database, or corrupt ({str(e).split('(', 1)[-1]}") from None
        raise
    try:
        return _retrying(path, lambda: _prepare(con, path, create))
    except BaseException:
        con.close()
        raise


def _prepare(con: sqlite3.Connection, path: str | Path, create: bool) -> sqlite3.Connection:
    """Check the file's identity and version; create the schema (a writer, on an empty file)."""
    con.execute(f"PRAGMA busy_timeout = {int(BUSY_TIMEOUT_S * 1000)}")
    try:
        # one read transaction: a concurrent creator's schema and identity are seen together or
        # not at all (read one by one, its tables could appear with its application id still 0)
        con.execute("BEGIN")
        try:
            app_id = con.execute("PRAGMA application_id").fetchone()[0]
            version = con.execute("PRAGMA user_version").fetchone()[0]
            tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        finally:
            con.execute("COMMIT")
    except sqlite3.DatabaseError as e:
        if isinstance(e, sqlite3.OperationalError) and ("locked" in str(e) or "busy" in str(e)):
            raise
        raise StoreError(f"{path}: not a navbench results database ({e})") from None
    if tables and app_id != APPLICATION_ID:
        raise StoreError(f"{path}: an SQLite file but not a navbench results database; "
                         f"pass another --db")
    if tables and version != SCHEMA_VERSION:
        if version > SCHEMA_VERSION:
            raise StoreError(f"{path}: results schema version {version} is newer than this navbench "
                             f"reads ({SCHEMA_VERSION}); upgrade navbench to read it")
        raise StoreError(f"{path}: results schema version {version}, this navbench reads "
                         f"{SCHEMA_VERSION}; export it with the navbench that wrote it, or start a "
                         f"new database with --db NEW.sqlite")
    if not tables:
        if not create:
            raise StoreError(f"{path}: empty file, not a navbench results database")
        con.execute("PRAGMA journal_mode = WAL")
        # one script, one transaction: a concurrent creator waits, then IF NOT EXISTS is harmless
        try:
            con.executescript("BEGIN IMMEDIATE;" + _SCHEMA + f"PRAGMA application_id = {APPLICATION_ID};"
                              f"PRAGMA user_version = {SCHEMA_VERSION}; COMMIT;")
        except BaseException:
            if con.in_transaction:
                con.execute("ROLLBACK")
            raise
    elif create:
        con.execute("PRAGMA journal_mode = WAL")
    if create:
        _add_missing_columns(con)
    # NORMAL in WAL mode: a committed run survives a killed process (not a power cut, which is fine)
    con.execute("PRAGMA synchronous = NORMAL")
    con.execute("PRAGMA foreign_keys = ON")
    return con


_CLAIMS = _SCHEMA[_SCHEMA.index("CREATE TABLE IF NOT EXISTS claims"):].split(";")[0]


def _add_missing_columns(con: sqlite3.Connection) -> None:
    """A database written before a RunRecord field (or the claims table) existed gets its column
    (NULL in old runs), so that a newer navbench appends to it instead of failing on the first run."""
    have = {r[1] for r in con.execute("PRAGMA table_info(runs)")}
    missing = [(n, t) for n, t in _RUN_COLUMNS if n not in have]
    if not con.execute("SELECT 1 FROM sqlite_master WHERE name = 'claims'").fetchone():
        con.execute(_CLAIMS)
    if missing:
        con.execute("BEGIN IMMEDIATE")
        try:
            have = {r[1] for r in con.execute("PRAGMA table_info(runs)")}  # a concurrent writer's
            for n, t in missing:
                if n not in have:
                    con.execute(f"ALTER TABLE runs ADD COLUMN {n} {t}")
        except BaseException:
            con.execute("ROLLBACK")
            raise
        con.execute("COMMIT")


class Store:
    """A results database opened for writing (created if missing)."""

    def __init__(self, path: str | Path = DEFAULT_DB):
        self.path = str(path)
        self.con = _connect(path, create=True)

    def close(self) -> None:
        self.con.close()

    def __enter__(self) -> Store:  # noqa: PYI034
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _read(self, fn) -> Any:
        return _retrying(self.path, lambda: fn(self.con))

    def _write(self, fn) -> Any:
        """``fn(connection)`` in its own BEGIN IMMEDIATE transaction, retried while another
        writer holds the lock (up to :data:`BUSY_TIMEOUT_S`); any SQLite failure (a lock held
        past it, a full disk, a read-only file) is one :class:`StoreError` line, and what was
        committed before stays."""

        def attempt() -> Any:
            self.con.execute("BEGIN IMMEDIATE")
            try:
                out = fn(self.con)
            except BaseException:
                if self.con.in_transaction:
                    self.con.execute("ROLLBACK")
                raise
            try:
                self.con.execute("COMMIT")
            except BaseException:
                if self.con.in_transaction:
                    self.con.execute("ROLLBACK")
                raise
            return out

        return _retrying(self.path, attempt)

    # -- experiments -------------------------------------------------------------------
    def add_experiment(self, row: Mapping[str, Any]) -> None:
        cols = list(row)
        vals = [json.dumps(jsonable(v)) if isinstance(v, (dict, list)) else v for v in row.values()]
        self._write(lambda c: c.execute(
            f"INSERT OR REPLACE INTO experiments ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})",
            vals))

    def update_experiment(self, exp_id: str, **values: Any) -> None:
        sets = ", ".join(f"{k} = ?" for k in values)
        self._write(lambda c: c.execute(f"UPDATE experiments SET {sets} WHERE id = ?",
                                        [*values.values(), exp_id]))

    def latest_experiment(self, spec_hash: str) -> dict | None:
        row = self._read(lambda c: c.execute("SELECT id, runs_planned FROM experiments WHERE spec_hash = ? "
                                             "ORDER BY created DESC LIMIT 1", (spec_hash,)).fetchone())
        return {"id": row[0], "runs_planned": row[1]} if row else None

    # -- worlds, configurations, the optimum cache --------------------------------------
    def add_world(self, world_hash: str, name: str, source: str, doc: Mapping) -> None:
        self._write(lambda c: c.execute("INSERT OR IGNORE INTO worlds VALUES (?, ?, ?, ?)",
                                        (world_hash, name, source, json.dumps(doc, sort_keys=True))))

    def add_config(self, config_hash: str, name: str, version: str, params: Mapping) -> None:
        self._write(lambda c: c.execute(
            "INSERT OR IGNORE INTO planner_configs VALUES (?, ?, ?, ?)",
            (config_hash, name, version, json.dumps(jsonable(dict(params)), sort_keys=True))))

    def optimal(self, world_hash: str, planner_version: str) -> dict | None:
        """The cached optimum of a world (by content hash) from this version of `optimal`."""
        row = self._read(lambda c: c.execute("SELECT status, optimal_length, message FROM optimal "
                                             "WHERE world_hash = ? AND planner_version = ?",
                                             (world_hash, planner_version)).fetchone())
        return None if row is None else {"status": row[0], "optimal_length": row[1], "message": row[2]}

    def set_optimal(self, world_hash: str, planner_version: str, status: str, length: float | None,
                    planning_time: float | None, message: str, computed: str) -> None:
        self._write(lambda c: c.execute("INSERT OR REPLACE INTO optimal VALUES (?, ?, ?, ?, ?, ?, ?)",
                                        (world_hash, planner_version, status, length, planning_time,
                                         message, computed)))

    # -- runs ----------------------------------------------------------------------------
    def stored_keys(self, conditions: str | None = None) -> set[tuple[str, str, int]]:
        """Every stored (world hash, planner configuration hash, seed), with these run
        conditions (budget, limits, versions: see ``RunRecord.conditions``) when given."""
        if conditions is None:
            return self._read(lambda c: {tuple(r) for r in c.execute(
                "SELECT world_hash, planner_config_hash, seed FROM runs")})
        return self._read(lambda c: {tuple(r) for r in c.execute(
            "SELECT world_hash, planner_config_hash, seed FROM runs WHERE conditions = ?", (conditions,))})

    def claim_runs(self, keys: Iterable[tuple[str, str, int]], conditions: str, owner: str,
                   expires: float, experiment: Mapping[str, Any] | None = None,
                   spec_hash: str = "") -> tuple[str | None, set, set]:
        """For ``--resume``, in one transaction: the experiment to continue (the latest with
        ``spec_hash``, else ``experiment`` inserted), the keys already stored under these
        conditions, and the keys another live ``bench run`` has claimed; every other key is
        claimed for ``owner`` until ``expires`` (epoch seconds) or :meth:`release_claims`.
        So two identical ``--resume`` runs started at once share the work instead of both
        doing all of it. Returns (experiment id or None, stored keys, keys claimed elsewhere)."""
        keys = list(keys)
        host = socket.gethostname()

        def write(c: sqlite3.Connection) -> tuple[str | None, set, set]:
            now = time.time()
            for o, h, pid, exp in c.execute("SELECT DISTINCT owner, host, pid, expires FROM claims").fetchall():
                if exp < now or (h == host and not _alive(pid)):
                    c.execute("DELETE FROM claims WHERE owner = ?", (o,))
            exp_id = None
            if spec_hash:
                row = c.execute("SELECT id FROM experiments WHERE spec_hash = ? ORDER BY created DESC LIMIT 1",
                                (spec_hash,)).fetchone()
                exp_id = row[0] if row else None
            if exp_id is None and experiment is not None:
                cols = list(experiment)
                vals = [json.dumps(jsonable(v)) if isinstance(v, (dict, list)) else v for v in experiment.values()]
                c.execute(f"INSERT INTO experiments ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})", vals)
                exp_id = experiment["id"]
            stored = {tuple(r) for r in c.execute(
                "SELECT world_hash, planner_config_hash, seed FROM runs WHERE conditions = ?", (conditions,))}
            taken = {tuple(r) for r in c.execute(
                "SELECT world_hash, planner_config_hash, seed FROM claims WHERE conditions = ? AND owner != ?",
                (conditions, owner))}
            c.executemany("INSERT OR REPLACE INTO claims VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                          [(*k, conditions, owner, host, os.getpid(), expires)
                           for k in keys if k not in stored and k not in taken])
            return exp_id, stored & set(keys), taken & set(keys)

        return self._write(write)

    def release_claims(self, owner: str) -> None:
        """Drop what ``owner`` claimed and did not store (it stopped, finished or failed)."""
        self._write(lambda c: c.execute("DELETE FROM claims WHERE owner = ?", (owner,)))

    def add_run(self, rec: RunRecord) -> int | None:
        """Store one run with its path, trace and progress in one transaction; its row id
        (None when this experiment already holds that run)."""
        # the scalar columns only: the path and the trace go to their own tables below, so
        # converting them with the rest (rec.to_dict()) was a third of the client's time per run
        d = jsonable({name: getattr(rec, name) for name, _ in _RUN_COLUMNS})
        values = [d[name] for name, _ in _RUN_COLUMNS]
        cols = ", ".join(name for name, _ in _RUN_COLUMNS)

        def write(c: sqlite3.Connection) -> int | None:
            cur = c.execute(f"INSERT OR IGNORE INTO runs ({cols}) VALUES ({', '.join('?' * len(values))})",
                            values)
            c.execute("DELETE FROM claims WHERE world_hash = ? AND planner_config_hash = ? AND seed = ? "
                      "AND conditions = ?", (rec.world_hash, rec.planner_config_hash, rec.seed, rec.conditions))
            if cur.rowcount == 0:
                return None
            rid = cur.lastrowid
            dims, n, blob = encode_path(rec.path)
            c.execute("INSERT INTO paths VALUES (?, ?, ?, ?)", (rid, dims, n, blob))
            c.execute("INSERT INTO traces VALUES (?, ?)",
                      (rid, zlib.compress(json_text(dict(rec.trace)).encode(), BLOB_LEVEL)))
            if rec.progress:
                c.executemany("INSERT OR IGNORE INTO progress VALUES (?, ?, ?)",
                              [(rid, float(t), None if v is None else float(v)) for t, v in rec.progress])
            return rid

        return self._write(write)


def _records(con: sqlite3.Connection, where: str = "", args: Iterable = (), blobs: bool = True) -> list[dict]:
    """The runs selected by ``where``, each a dict of every field; with ``blobs=False`` without
    the path, trace and progress (read as empty): the scalar columns a table or a summary needs,
    without decoding some 20 KB per run."""
    cols = [name for name, _ in _RUN_COLUMNS]
    # A reader of a database written before a field existed (and that it may not migrate: a
    # read-only copy) reads that field as NULL, which the record takes as the field's default.
    have = {r[1] for r in con.execute("PRAGMA table_info(runs)")}
    selected = ", ".join(f"runs.{c}" if c in have else f"NULL AS {c}" for c in cols)
    blob_cols, blob_joins = (("paths.dims, paths.points, paths.data, traces.data",
                              "LEFT JOIN paths ON paths.run_id = runs.id LEFT JOIN traces ON traces.run_id = runs.id ")
                             if blobs else ("NULL, NULL, NULL, NULL", ""))
    q = (f"SELECT runs.id, {selected}, planner_configs.params, {blob_cols} FROM runs "
         f"LEFT JOIN planner_configs ON planner_configs.hash = runs.planner_config_hash "
         f"{blob_joins}{where} ORDER BY runs.id")
    progress: dict[int, list] = {}
    if blobs:
        for rid, t, v in con.execute(f"SELECT run_id, time, best_cost FROM progress WHERE run_id IN "
                                     f"(SELECT runs.id FROM runs {where}) ORDER BY run_id, time", list(args)):
            progress.setdefault(rid, []).append([t, v])
    out = []
    for row in con.execute(q, list(args)):
        rid = row[0]
        d: dict[str, Any] = {"id": rid}
        d.update(zip(cols, row[1 : 1 + len(cols)]))
        for b in _BOOL_COLUMNS:
            d[b] = bool(d[b])
        params, dims, n, pblob, tblob = row[1 + len(cols):]
        d["params"] = json.loads(params) if params else {}
        d["path"] = decode_path(dims, n, pblob) if pblob is not None else []
        d["trace"] = json.loads(zlib.decompress(tblob)) if tblob is not None else {}
        d["progress"] = progress.get(rid, [])
        out.append(d)
    return out


def _alive(pid: int | None) -> bool:
    """Whether process ``pid`` of this host still runs (a claim of a killed run is stale)."""
    if not pid:
        return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True
    return True


def _reading(db_path: str | Path, fn: Callable[[sqlite3.Connection], Any]) -> Any:
    """``fn(connection)`` on the database opened for reading, each SQLite failure one line."""
    con = _connect(db_path, create=False)
    try:
        return _retrying(db_path, lambda: fn(con))
    finally:
        con.close()


def load_runs(db_path: str | Path, experiment: str | None = None) -> list[dict]:
    """Every stored run (or one experiment's) as a record dict, path, trace and progress decoded."""
    if experiment is None:
        return _reading(db_path, _records)
    return _reading(db_path, lambda con: _records(con, "WHERE runs.experiment = ?", (experiment,)))


def load_runs_by_keys(db_path: str | Path, keys: Iterable[tuple[str, str, int]],
                      conditions: str | None = None, blobs: bool = True) -> list[dict]:
    """The stored runs with these (world hash, planner configuration hash, seed) keys, one per key
    (the latest stored, under these run ``conditions`` when given): what one experiment's table
    shows, including runs kept by --resume. ``blobs=False``: without path, trace and progress."""
    wanted = set(keys)
    if not wanted:
        return []
    worlds = sorted({k[0] for k in wanted})
    configs = sorted({k[1] for k in wanted})
    # the latest run per key, chosen in SQL, so that only those are read and decoded: a database
    # holding the same experiment run many times is read back as fast as one holding it once
    inner = (f"SELECT MAX(id) FROM runs WHERE world_hash IN ({', '.join('?' * len(worlds))}) "
             f"AND planner_config_hash IN ({', '.join('?' * len(configs))})")
    args = [*worlds, *configs]
    if conditions is not None:
        inner += " AND conditions = ?"
        args.append(conditions)
    where = f"WHERE runs.id IN ({inner} GROUP BY world_hash, planner_config_hash, seed)"
    rows = _reading(db_path, lambda con: _records(con, where, args, blobs))
    return [r for r in rows if (r["world_hash"], r["planner_config_hash"], r["seed"]) in wanted]


def load_worlds(db_path: str | Path) -> dict[str, dict]:
    """world content hash -> the world's JSON document, as stored with its runs."""
    return _reading(db_path, lambda con: {h: json.loads(doc) for h, doc in con.execute(
        "SELECT hash, doc FROM worlds")})


def load_optimal(db_path: str | Path) -> dict[str, dict]:
    """world content hash -> the cached optimum (status, optimal_length, planner_version)."""
    return _reading(db_path, lambda con: {
        h: {"planner_version": v, "status": s, "optimal_length": length}
        for h, v, s, length in con.execute("SELECT world_hash, planner_version, status, optimal_length FROM optimal")})


def list_experiments(db_path: str | Path) -> list[dict]:
    """Every experiment, oldest first: id, name, created, finished, state, command, navbench
    version, host, budget, runs planned and runs stored, ..."""

    def read(con: sqlite3.Connection) -> list[dict]:
        cur = con.execute("SELECT e.*, (SELECT COUNT(*) FROM runs WHERE runs.experiment = e.id) "
                          "AS runs_stored FROM experiments e ORDER BY created")
        names = [d[0] for d in cur.description]
        out = []
        for row in cur:
            d = dict(zip(names, row))
            d["spec"] = json.loads(d["spec"]) if d.get("spec") else {}
            out.append(d)
        return out

    return _reading(db_path, read)


def find_experiment(db_path: str | Path, ref: str) -> dict:
    """The one experiment that ``ref`` names: ``latest`` (the newest), its full id, its name, or
    a unique prefix of its id, tried in that order. No match, or a name or prefix shared by
    several experiments, is one :class:`StoreError` line listing the candidates."""
    exps = list_experiments(db_path)
    if not exps:
        raise StoreError(f"{db_path}: no experiments stored")
    if ref == "latest":
        return exps[-1]  # list_experiments is oldest first
    for hits, what in (([e for e in exps if e["id"] == ref], "id"),
                       ([e for e in exps if e["name"] == ref], "name"),
                       ([e for e in exps if str(e["id"]).startswith(ref)], "id prefix")):
        if len(hits) == 1:
            return hits[0]
        if hits:
            raise StoreError(f"{db_path}: experiment {what} {ref!r} is ambiguous: {len(hits)} experiments "
                             f"({_candidates(hits)}); give more of the id, or `latest`")
    raise StoreError(f"{db_path}: no experiment {ref!r} (experiments: {_candidates(exps)}; or `latest`)")


def _candidates(exps: list[dict], shown: int = 6) -> str:
    """``id name created, ...`` of the newest few, for a one-line message."""
    rows = [f"{e['id']} {e['name'] or '-'} {(e['created'] or '')[:19].replace('T', ' ')}".strip()
            for e in exps[-shown:]]
    more = f", and {len(exps) - shown} older" if len(exps) > shown else ""
    return ", ".join(rows) + more


def in_run_order(runs: list[dict], experiment: Mapping[str, Any]) -> list[dict]:
    """``runs`` of one experiment in the order ``bench run`` printed them: world by world (in the
    order the worlds were stored), planner configurations in the experiment's order, then seeds,
    so that ``bench results`` breaks ranking ties as ``bench run`` did (rows stored by parallel
    workers arrive in completion order)."""
    planners = (experiment.get("spec") or {}).get("planners") or []
    position = {}
    for i, p in enumerate(planners):
        position.setdefault(p.get("label") or p.get("name"), i)
    first: dict[str, int] = {}
    for r in sorted(runs, key=lambda r: r["id"]):
        first.setdefault(r["world_hash"], len(first))
    return sorted(runs, key=lambda r: (first[r["world_hash"]],
                                       position.get(r.get("label") or r["planner"], len(position)),
                                       r["seed"], r["id"]))
