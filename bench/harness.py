"""The benchmark harness: every planner on every world for every seed, isolated, measured, stored.

Flow: an :class:`~bench.experiment.Experiment` is expanded into :class:`Task` values (one per
world x planner configuration x seed); an *executor* runs them and streams :class:`Outcome`
values back as they finish; the client (this process) turns each into a
:class:`~bench.record.RunRecord` and stores it at once. The executor seam is
``run(tasks) -> iterator of outcomes``: :class:`LocalExecutor` keeps ``jobs`` persistent worker
processes, each with a hard time limit per run (a planner that hangs is killed, one that
crashes its process is reported, and the worker is respawned); other executors (a Dask
cluster) plug in through :data:`EXECUTORS` by name (``bench run --executor NAME``). An executor
gets picklable :class:`Task` values that carry the world document, runs each with
:func:`execute_task` (``parse_world(task.world_doc)`` on the remote side), enforces
``task.time_limit``, and yields an :class:`Outcome` per task, a failure included.

Inside a worker, compute time is measured around ``plan()`` only (wall and CPU, the latter
including child processes such as the OMPL plugin's seeding child), so process start-up and
harness overhead never count as planning time. Metrics are computed from the returned path and
the world (:func:`bench.metrics.evaluate`), never taken from the planner.
"""

from __future__ import annotations

import gc
import hashlib
import json
import math
import multiprocessing
import os
import platform
import resource
import signal
import socket
import sys
import time
import traceback
import weakref
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime
from multiprocessing.connection import wait
from pathlib import Path
from typing import Any, NamedTuple, Protocol

import numpy as np

import bench
from bench import __version__
from bench.errors import NavbenchError as CLIError
from bench.experiment import Experiment, check_seeds
from bench.planner import ParamError, PlanResult, resolve_params
from bench.record import RunRecord, config_hash, jsonable
from bench.registry import Registry, default_registry
from bench.world import World, WorldError, load_world, parse_world, world_to_dict

__all__ = [
    "EXECUTORS",
    "OPTIMAL_PLANNER",
    "Executor",
    "ExperimentRun",
    "LocalExecutor",
    "Outcome",
    "Task",
    "execute_task",
    "make_executor",
    "max_jobs",
    "plan_isolated",
    "plan_tasks",
    "run_experiment",
    "time_limit_for",
]

OPTIMAL_PLANNER = "optimal"
# The exact optimum is computed once per world (cached by content hash) with at least this budget.
OPTIMAL_BUDGET = 30.0
# Hard limit per run: a multiple of the budget plus slack for imports, metrics and the OMPL
# plugin's fresh seeding process. A run past it is killed and stored as a timeout.
TIME_LIMIT_FACTOR = 2.0
TIME_LIMIT_SLACK = 10.0
# A worker that dies this many times before it can take a task means the pool itself is broken.
MAX_STARTUP_FAILURES = 3
# Address-space limit per run (RLIMIT_AS of the worker while it plans), so that a planner that
# allocates without bound gets a MemoryError in its own run instead of swapping the machine.
MEMORY_LIMIT = 2 * 1024**3
# Receiving and parsing a world in a worker before its run starts may take this long; the run's
# own hard limit starts after it, so a large world does not make results depend on --jobs.
SETUP_TIME_LIMIT = 600.0
# --jobs at most this many workers per CPU: more only adds start-up time and memory (a typo such
# as --jobs 10000 would otherwise spawn a worker per run)
JOBS_PER_CPU = 4
# How much of what a planner prints to stdout is kept in the run's trace (the rest is counted).
STDOUT_TAIL = 4000


def max_jobs() -> int:
    """The largest ``--jobs``: :data:`JOBS_PER_CPU` times this machine's CPU count."""
    return JOBS_PER_CPU * (os.cpu_count() or 1)


def time_limit_for(budget: float) -> float:
    return TIME_LIMIT_FACTOR * budget + TIME_LIMIT_SLACK


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


@dataclass(frozen=True)
class Task:
    """One run to do. ``world_doc`` may be None when the worker already holds that world."""

    index: int
    world_hash: str
    world_source: str
    planner: str
    params: Mapping[str, Any]
    seed: int
    budget: float
    time_limit: float
    world_doc: Mapping[str, Any] | None = None
    memory_limit: int | None = MEMORY_LIMIT  # bytes of address space while planning; None: no limit


@dataclass(frozen=True)
class Outcome:
    """A finished task: the worker's measurements (or the executor's account of its death)."""

    task: Task
    result: Mapping[str, Any]
    worker: str = ""


class Executor(Protocol):
    """Runs tasks somewhere and yields their outcomes as they finish, in any order.

    ``start(n)`` readies capacity for n tasks and returns once it can take them (so that start-up
    is not counted against any run); ``run`` calls it itself when needed."""

    def start(self, n_tasks: int) -> None: ...

    def run(self, tasks: Iterable[Task]) -> Iterator[Outcome]: ...

    def close(self) -> None: ...


# ------------------------------------------------------------------------------------------
# inside the worker


def _failure(status: str, message: str, **extra: Any) -> dict[str, Any]:
    out = {"status": status, "claimed_status": status, "message": message, "correct": False,
           "path": np.zeros((0, 2)), "path_points": 0, "trace": {}}
    out.update(extra)
    return out


def _plan_error(e: BaseException) -> tuple[str, dict]:
    tb = traceback.extract_tb(e.__traceback__)
    where = f" at {os.path.basename(tb[-1].filename)}:{tb[-1].lineno}" if tb else ""
    return (f"{type(e).__name__}: {e}{where}",
            {"traceback": "".join(traceback.format_exception(type(e), e, e.__traceback__))[-4000:]})


def execute_task(task: Task, registry: Registry, world: World, classes: dict | None = None) -> dict[str, Any]:
    """Build the planner, plan once with timing around ``plan()`` only, and evaluate the path."""
    from bench.metrics import evaluate

    classes = {} if classes is None else classes
    try:
        cls = classes.get(task.planner) or registry.get(task.planner)
        classes[task.planner] = cls
        planner = cls(**dict(task.params))
    except Exception as e:  # noqa: BLE001
        msg, trace = _plan_error(e)
        return _failure("error", f"cannot create planner {task.planner!r}: {msg}", trace=trace)
    started = _now()
    ch0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    c0 = time.process_time()
    t0 = time.perf_counter()
    try:
        result = planner.plan(world, seed=task.seed, budget=task.budget)
        raised = None
    except Exception as e:  # noqa: BLE001
        result, raised = None, e
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    ch1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu += (ch1.ru_utime - ch0.ru_utime) + (ch1.ru_stime - ch0.ru_stime)
    timing = {"planning_time": wall, "cpu_time": cpu, "started": started, "finished": _now()}
    if raised is not None:
        msg, trace = _plan_error(raised)
        # name the limit only where it was in force (a worker), not in an in-process executor
        if isinstance(raised, MemoryError) and task.memory_limit and \
                resource.getrlimit(resource.RLIMIT_AS)[0] == task.memory_limit:
            return _failure("error", f"memory limit of {_size(task.memory_limit)} exceeded: plan() raised {msg}",
                            trace=trace, **timing)
        return _failure("error", f"plan() raised {msg}", trace=trace, **timing)
    if not isinstance(result, PlanResult):
        return _failure("error", f"plan() returned {type(result).__name__}, not a PlanResult", **timing)
    try:
        out = evaluate(world, result, None, complete=bool(getattr(cls, "complete", False)))
    except Exception as e:  # noqa: BLE001 - a path so malformed that even judging it fails
        msg, trace = _plan_error(e)
        return _failure("error", f"cannot evaluate the returned path: {msg}", trace=trace, **timing)
    try:
        planner_time = float(result.planning_time)
        planner_time = planner_time if math.isfinite(planner_time) else None
    except (TypeError, ValueError):
        planner_time = None
    trace = result.trace if isinstance(result.trace, Mapping) else {"value": result.trace}
    out.update(timing, planner_time=planner_time, trace=jsonable(dict(trace)))
    return out


def _size(n: int) -> str:
    for unit, scale in (("GiB", 1024**3), ("MiB", 1024**2), ("KiB", 1024)):
        if n >= scale:
            return f"{n / scale:g} {unit}"
    return f"{n} bytes"


def _limit_memory(limit: int | None, unlimited: int) -> None:
    """Set this worker's soft address-space limit for the next run (``unlimited``: its own
    limit from before, restored when a task has none)."""
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    soft = unlimited if not limit else limit
    if hard != resource.RLIM_INFINITY and (soft == resource.RLIM_INFINITY or soft > hard):
        soft = hard
    try:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
    except (ValueError, OSError):
        pass  # already above it (the interpreter grew past the limit): the run goes on unlimited


class _StdoutCapture:
    """The worker's fd 1 redirected to a pipe drained by a thread, so that a planner's (or its
    native library's) prints neither reach the client's stdout (``--output json`` is one record
    a line) nor block the worker; the last :data:`STDOUT_TAIL` bytes of each run are kept.

    The pipe is read only under the lock, by the thread when it has data and by :meth:`take`
    itself, so whatever was written before ``take()`` is either in the pipe or already in the
    buffer when ``take()`` holds the lock: it reads the rest without waking the thread."""

    def __init__(self) -> None:
        import threading

        if sys.stdout is not None:
            sys.stdout.flush()
        r, w = os.pipe()
        os.dup2(w, 1)
        os.close(w)
        os.set_blocking(r, False)
        self._r = r
        self._lock = threading.Lock()
        self._buf = bytearray()
        self._total = 0
        self._closed = False
        threading.Thread(target=self._drain, name="navbench-stdout", daemon=True).start()

    def _read_available(self) -> None:
        """Move what the pipe holds into the buffer (the caller holds the lock)."""
        while not self._closed:
            try:
                chunk = os.read(self._r, 1 << 16)
            except BlockingIOError:
                return
            except OSError:
                self._closed = True
                return
            if not chunk:  # every writer gone
                self._closed = True
                return
            self._total += len(chunk)
            self._buf += chunk
            if len(self._buf) > 4 * STDOUT_TAIL:
                del self._buf[: len(self._buf) - 2 * STDOUT_TAIL]

    def _drain(self) -> None:
        import select

        poller = select.poll()
        poller.register(self._r, select.POLLIN)
        while not self._closed:
            try:
                poller.poll()  # (without the lock: take() may read meanwhile)
            except OSError:
                return
            with self._lock:
                self._read_available()

    def take(self) -> tuple[int, str]:
        """(bytes printed since the last call, their tail as text)."""
        try:
            if sys.stdout is not None:
                sys.stdout.flush()
        except (OSError, ValueError):
            pass
        with self._lock:
            self._read_available()
            buf, total = bytes(self._buf), self._total
            self._buf.clear()
            self._total = 0
        return total, buf[-STDOUT_TAIL:].decode("utf-8", "replace")


def _exit_with_parent(period: float = 1.0) -> None:
    """End this worker when the client dies (kill -9): a planner stuck in a loop would never
    read the closed pipe, so a watcher thread checks the parent instead."""
    import threading

    parent = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(period)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="navbench-parent-watch", daemon=True).start()


def _release_template() -> None:
    """In a worker: let go of the template's keep-alive pipe (a worker forked from the template
    holds it, and so does one forked from a client that has started a template). The template
    (multiprocessing's forkserver) lives while any holder of that pipe does; a worker holding it
    would keep the template, and so a worker of it (its parent does not change), alive after a
    kill -9 of the client. The client's own copy stays open."""
    try:
        from multiprocessing import forkserver

        fs = forkserver._forkserver
        if fs._forkserver_alive_fd is not None:
            os.close(fs._forkserver_alive_fd)
        fs._forkserver_alive_fd = fs._forkserver_pid = fs._forkserver_address = None
    except (ImportError, AttributeError, OSError):
        pass


def _worker_main(conn, registry: Registry, preload: list[str]) -> None:
    """A persistent worker: receive tasks, send results, until told to stop."""
    _release_template()
    # Ctrl-C is the client's to handle: it stops the pool and keeps what finished.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # a worker forked from the client must not run the client's handler (`bench run` turns SIGTERM
    # into a KeyboardInterrupt): SIGTERM ends a worker, as it ends one forked from the template
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    # nor keep a fault handler the client enabled in code (pytest does): a template's worker has one
    # only when the environment or -X asks for it, and the client relays the cause of a crash anyway
    import faulthandler

    if faulthandler.is_enabled() and not (os.environ.get("PYTHONFAULTHANDLER") or "faulthandler" in sys._xoptions):
        faulthandler.disable()
    # its own process group, so a timeout kills the planner's own children too (the OMPL plugin's)
    try:
        os.setpgid(0, 0)
    except OSError:
        pass
    _exit_with_parent()
    worlds: dict[str, World] = {}
    classes: dict[str, type] = {}
    unlimited = resource.getrlimit(resource.RLIMIT_AS)[0]
    try:
        capture = _StdoutCapture()
    except OSError:
        capture = None
    try:
        import bench.metrics  # noqa: F401  (imported before the first deadline starts)

        for name in preload:
            try:
                classes[name] = registry.get(name)
            except Exception:  # noqa: BLE001, S110 - reported per run, where the message reaches the user
                pass
        conn.send(("ready", os.getpid()))
        while True:
            try:
                task = conn.recv()
            except EOFError:
                break
            if task is None:
                break
            setup = None
            try:
                # set-up: the world parsed once per worker, before the run's clock starts (the
                # client restarts the hard limit on "started"), its time recorded as setup_time;
                # a task without the world (this worker holds it) has no set-up to wait for, and
                # the client starts its hard limit when it hands it over (_Worker._head_started)
                t_setup = time.perf_counter()
                if task.world_doc is not None:
                    worlds[task.world_hash] = parse_world(task.world_doc, task.world_source)
                setup = time.perf_counter() - t_setup
                if task.world_doc is not None:
                    conn.send(("started", task.index, setup))
                _limit_memory(getattr(task, "memory_limit", None), unlimited)
                try:
                    out = execute_task(task, registry, worlds[task.world_hash], classes)
                finally:
                    _limit_memory(None, unlimited)
            except Exception as e:  # noqa: BLE001
                msg, trace = _plan_error(e)
                out = _failure("error", f"harness error in the worker: {msg}", trace=trace)
            out["setup_time"] = setup
            if capture is not None:
                printed, tail = capture.take()
                if printed:  # what the planner printed, kept with its run instead of on the terminal
                    out["trace"] = {**(out.get("trace") or {}), "stdout_bytes": printed, "stdout_tail": tail}
            conn.send(("done", task.index, out))
    finally:
        # keep interpreter-exit noise of native bindings (nanobind leak reports) off the terminal
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 2)
        except OSError:
            pass


# ------------------------------------------------------------------------------------------
# the local process pool


def _death_message(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"the planner killed its worker process ({name})"
    return f"the planner's worker process exited with code {exitcode}"


class _Worker:
    def __init__(self, ctx, slot: int, registry: Registry, preload: list[str]):
        self.slot = slot
        self.conn, child = ctx.Pipe(duplex=True)
        # not a daemon: a daemonic process may not start children, and the OMPL plugin does
        self.proc = ctx.Process(target=_worker_main, args=(child, registry, preload),
                                name=f"navbench-worker-{slot}", daemon=False)
        self.proc.start()
        child.close()
        self.ready = False
        self.broken = False  # a send failed: the process is gone, waiting to be reaped
        # tasks sent and not yet finished, in the order the worker runs them: the head is running,
        # the next one waits in the pipe so that the worker never idles while the client stores
        self.queue: deque[Task] = deque()
        self.deadline = math.inf  # the head's
        self.sent_at = 0.0  # when the head started (as far as the client can tell)
        self.setting_up = False  # the head's world is still being received and parsed
        self.worlds: set[str] = set()
        self.with_world: set[int] = set()  # queued tasks sent with their world (those say "started")

    @property
    def task(self) -> Task | None:
        return self.queue[0] if self.queue else None

    def send(self, task: Task) -> bool:
        """Hand the worker a task; False when it has just died (its sentinel will say so)."""
        if self.broken:
            return False
        held = task.world_hash in self.worlds
        try:
            self.conn.send(replace(task, world_doc=None) if held else task)
        except (BrokenPipeError, ConnectionResetError, OSError):
            self.broken = True
            if self.proc.is_alive():  # dying anyway: make sure its sentinel fires
                self.proc.kill()
            return False
        self.worlds.add(task.world_hash)
        if not held and task.world_doc is not None:  # the worker parses it and says "started"
            self.with_world.add(task.index)
        self.queue.append(task)  # the full task: it may have to go to another worker
        if len(self.queue) == 1:
            self._head_started(time.monotonic())
        return True

    def _head_started(self, now: float) -> None:
        """The head is handed over now: a head sent with its world is limited by the set-up
        limit until the worker says "started"; one without starts its own hard limit now."""
        self.sent_at = now
        head = self.queue[0] if self.queue else None
        self.setting_up = head is not None and head.index in self.with_world
        self.deadline = math.inf if head is None else now + (SETUP_TIME_LIMIT if self.setting_up else head.time_limit)

    def started(self, index: int, now: float) -> None:
        """The head's world is parsed and its plan() starts: its hard limit starts now (set-up,
        which depends on which worker already holds the world, is limited on its own)."""
        if self.queue and self.queue[0].index == index:
            self.sent_at = now
            self.deadline = now + self.queue[0].time_limit
            self.setting_up = False
            self.with_world.discard(index)

    def finished(self, index: int) -> Task:
        """The head is done (the worker has already started the next one)."""
        task = self.queue.popleft()
        if task.index != index:
            raise RuntimeError(f"worker {self.slot} answered task {index}, expected {task.index}")
        self.with_world.discard(index)
        self._head_started(time.monotonic())
        return task

    def unfinished(self) -> list[Task]:
        """The tasks waiting behind the head, taken back (the worker is gone)."""
        rest = list(self.queue)[1:]
        self.queue.clear()
        self.with_world.clear()
        return rest

    def kill(self) -> None:
        # the worker leads its own process group: take the planner's children with it (the pid
        # cannot have been reused, the worker is not reaped yet)
        try:
            if os.getpgid(self.proc.pid) == self.proc.pid:
                os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError, TypeError):
            pass
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join(5)
        self.conn.close()

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except (OSError, ValueError):
            pass
        self.proc.join(2)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join(5)
        self.conn.close()


# The template's preload list and its start live in the package's __init__ (which imports
# nothing heavy), so that `bench run` starts it before the client imports numpy.
TEMPLATE_PRELOAD = bench.TEMPLATE_PRELOAD
_inherited_state = bench._inherited_state
# executors of this process: a template is replaced only while none of them has live workers
# (its workers end with it: they watch their parent, and do not keep it alive)
_executors: weakref.WeakSet = weakref.WeakSet()


def _template_context(start_method: str | None):
    """:func:`bench.template_context`, a running template kept while any executor of this
    process has live workers forked from it."""
    return bench.template_context(start_method, busy=any(ex.workers for ex in list(_executors)))


START_METHODS = ("auto", "fork", "template", "forkserver", "spawn")


class LocalExecutor:
    """``jobs`` persistent worker processes on this machine, each run under a hard time limit.

    Workers start from a process that has already imported navbench's core, so a worker, and a
    worker respawned after a crash or a kill, starts in milliseconds instead of re-importing
    everything. ``start_method``:

    * ``"auto"`` (None, the default): forked from this process itself when that is safe
      (:func:`bench.fork_unsafe_reason`: Linux, one thread, neither OMPL nor any registered
      planner's module imported here; checked again before each worker starts), else
      ``"template"``. `bench run` and `bench plan` are such processes: no second interpreter
      then imports everything again beside the client;
    * ``"fork"``: forked from this process, unchecked (the caller vouches for it);
    * ``"template"``: forked from the worker template (:func:`_template_context`, multiprocessing's
      forkserver with :data:`TEMPLATE_PRELOAD`), or spawned where the platform has no forkserver;
    * ``"forkserver"`` or ``"spawn"``: that multiprocessing context.

    ``start_method`` (the attribute) says which one the workers use now."""

    name = "local"

    def __init__(self, jobs: int | None = None, registry: Registry | None = None,
                 preload: Iterable[str] = (), start_method: str | None = None):
        if start_method is not None and start_method not in START_METHODS:
            raise ValueError(f"start_method {start_method!r}: expected one of {', '.join(START_METHODS)}")
        self.jobs = min(max(1, jobs or os.cpu_count() or 1), max_jobs())
        self.registry = registry or default_registry()
        self.preload = list(dict.fromkeys(preload))
        self._auto = start_method in (None, "auto")
        # a template starts importing now, while the client plans and opens the store
        self._choose("template" if self._auto and self._fork_unsafe() else "fork" if self._auto else start_method)
        self.workers: list[_Worker] = []
        self._slots = 0
        _executors.add(self)

    def _fork_unsafe(self) -> str | None:
        return bench.fork_unsafe_reason(self.registry.modules())

    def _choose(self, method: str) -> None:
        if method == "fork":
            import importlib

            # what a template would hold, imported here once instead of in each worker
            for name in TEMPLATE_PRELOAD:
                importlib.import_module(name)
            self.ctx = multiprocessing.get_context("fork")
        else:
            self.ctx = _template_context(None if method == "template" else method)
        self.start_method = method if method != "template" or self.ctx.get_start_method() == "forkserver" \
            else self.ctx.get_start_method()

    def _spawn(self) -> _Worker:
        if self._auto and self.start_method == "fork" and self._fork_unsafe():
            self._choose("template")  # a thread started, or a planner was imported, since
        self._slots += 1
        # A worker forked from this process inherits its objects: frozen at the fork (and thawed
        # here right after), they are not in any of the worker's garbage collections, whose first
        # full one would otherwise walk, and copy page by page, all of this process's heap (1.9 s
        # in a child of a process holding 3 million small lists: a notebook, or pytest after
        # hundreds of tests). CPython's gc.freeze() documentation recommends it before a fork.
        freeze = self.ctx.get_start_method() == "fork" and gc.get_freeze_count() == 0
        if freeze:
            gc.freeze()
        try:
            w = _Worker(self.ctx, self._slots, self.registry, self.preload)
        finally:
            if freeze:
                gc.unfreeze()
        self.workers.append(w)
        return w

    def prestart(self) -> None:
        """Fork one worker now, without waiting for it, when workers fork from this process: it
        imports its planners while the caller loads the worlds and opens the store (a template's
        worker would make the caller wait for the template's own imports, so not then)."""
        if self.start_method == "fork" and not self.workers:
            self._spawn()

    def start(self, n_tasks: int) -> None:
        """Spawn up to ``jobs`` workers and wait until each has imported what it needs."""
        while len(self.workers) < min(self.jobs, n_tasks):
            self._spawn()
        failures = 0
        while not all(w.ready for w in self.workers):
            waiting = [w for w in self.workers if not w.ready]
            ready = set(wait([w.conn for w in waiting] + [w.proc.sentinel for w in waiting], timeout=60))
            if not ready:
                raise CLIError("worker processes did not start within 60 s")
            for w in waiting:
                if w.conn in ready:
                    try:
                        msg = w.conn.recv()
                    except (EOFError, OSError):
                        msg = None
                    if msg and msg[0] == "ready":
                        w.ready = True
                        continue
                if w.conn in ready or w.proc.sentinel in ready:
                    w.kill()
                    self.workers.remove(w)
                    failures += 1
                    if failures >= MAX_STARTUP_FAILURES:
                        raise CLIError(f"worker processes die on start-up (exit code {w.proc.exitcode}); "
                                       f"run `bench plan` on one world to see the error")
                    self._spawn()

    def run(self, tasks: Iterable[Task]) -> Iterator[Outcome]:
        pending = deque(tasks)
        if not pending:
            return
        self.start(len(pending))
        startup_failures = 0
        busy = lambda: [w for w in self.workers if w.task is not None]
        while pending or busy():
            ready_workers = [w for w in self.workers if w.ready and not w.broken]
            for w in ready_workers:
                if not w.queue and pending:
                    task = pending.popleft()
                    if not w.send(task):
                        pending.appendleft(task)
            # one more each, but only while there is work for every worker: a task queued behind a
            # long run must not wait while another worker idles at the end
            for w in ready_workers:
                if len(w.queue) == 1 and len(pending) >= len(self.workers):
                    task = pending.popleft()
                    if not w.send(task):
                        pending.appendleft(task)
            timeout = max(0.0, min((w.deadline for w in self.workers), default=math.inf) - time.monotonic())
            waitables = [w.conn for w in self.workers] + [w.proc.sentinel for w in self.workers]
            ready = set(wait(waitables, timeout=None if timeout == math.inf else timeout))
            now = time.monotonic()
            for w in list(self.workers):
                msg = None
                dead = False
                if w.conn in ready:
                    try:
                        msg = w.conn.recv()
                    except (EOFError, OSError):
                        dead = True
                elif w.proc.sentinel in ready:
                    dead = True
                if msg is not None:
                    if msg[0] == "ready":
                        w.ready = True
                    elif msg[0] == "started":
                        w.started(msg[1], time.monotonic())
                    elif msg[0] == "done":
                        task = w.finished(msg[1])
                        yield Outcome(task, msg[2], worker=f"local:{w.slot}")
                    continue
                if dead:
                    w.proc.join(5)
                    self.workers.remove(w)
                    task = w.task
                    pending.extendleft(reversed(w.unfinished()))
                    w.kill()
                    if task is not None:
                        yield Outcome(task, _failure("error", _death_message(w.proc.exitcode),
                                                     planning_time=now - w.sent_at),
                                      worker=f"local:{w.slot}")
                    elif not w.ready:
                        startup_failures += 1
                        if startup_failures >= MAX_STARTUP_FAILURES:
                            raise CLIError(f"worker processes die on start-up (exit code {w.proc.exitcode})")
                    if pending and len(self.workers) < self.jobs:
                        self._spawn()
                    continue
                if w.task is not None and now >= w.deadline:
                    task = w.task
                    self.workers.remove(w)
                    pending.extendleft(reversed(w.unfinished()))
                    w.kill()
                    if w.setting_up:
                        failure = _failure("error", f"killed while receiving and parsing the world, after the "
                                                    f"set-up limit of {SETUP_TIME_LIMIT:g} s",
                                           setup_time=now - w.sent_at)
                    else:
                        failure = _failure("timeout", f"killed after the hard time limit of {task.time_limit:g} s "
                                                      f"(budget {task.budget:g} s)", planning_time=now - w.sent_at)
                    yield Outcome(task, failure, worker=f"local:{w.slot}")
                    if pending and len(self.workers) < self.jobs:
                        self._spawn()

    def close(self) -> None:
        for w in self.workers:
            if w.task is not None:
                w.kill()  # mid-plan: nothing to keep
            else:
                w.stop()
        self.workers.clear()


# name -> an executor class, or "module:Class" imported only when chosen (a Dask executor must not
# make dask a dependency of every run). Each is called as cls(jobs=, registry=, preload=).
EXECUTORS: dict[str, Callable[..., Executor] | str] = {"local": LocalExecutor,
                                                      "dask": "bench.dask_executor:DaskExecutor"}


def make_executor(name: str, jobs: int | None, registry: Registry, preload: Iterable[str] = ()) -> Executor:
    """The executor registered as ``name`` (``bench run --executor NAME``)."""
    if name not in EXECUTORS:
        raise CLIError(f"--executor {name!r}: unknown executor (known: {', '.join(EXECUTORS)})")
    factory = EXECUTORS[name]
    if isinstance(factory, str):
        import importlib

        module, _, attr = factory.partition(":")
        try:
            factory = getattr(importlib.import_module(module), attr)
        except ImportError as e:
            raise CLIError(f"--executor {name}: cannot import {factory} ({e})") from None
    return factory(jobs=jobs, registry=registry, preload=preload)


def plan_isolated(world: World, planner: str, params: Mapping[str, Any] | None = None, *, seed: int = 1,
                  budget: float = 1.0, time_limit: float | None = None,
                  memory_limit: int | None = MEMORY_LIMIT, registry: Registry | None = None) -> dict[str, Any]:
    """One run of one planner in a worker process under the harness's hard time and memory
    limits (what `bench plan` and `bench worlds show` print): the worker's result dict
    (judged status, message, path, metrics, timing; a killed run is a ``timeout``) with
    ``world``, ``planner`` and ``seed``. Parameters: defaults <- world preset <- ``params``."""
    registry = registry or default_registry()
    meta = registry.meta(planner)  # declared metadata: a built-in planner is not imported here
    resolved = resolve_params(planner, meta.defaults, world.presets.get(planner), params,
                              ranges=meta.ranges or None)
    check_seeds([seed], "--seed")
    task = Task(0, world.content_hash, world.source, planner, resolved, seed, budget,
                time_limit or time_limit_for(budget), world_to_dict(world), memory_limit)
    ex = LocalExecutor(jobs=1, registry=registry, preload=[planner])
    try:
        (outcome,) = list(ex.run([task]))
    finally:
        ex.close()
    out = dict(outcome.result)
    out.update(world=world.name, planner=planner, seed=seed)
    return out


# ------------------------------------------------------------------------------------------
# the client: plan the experiment, run it, store every run as it finishes


@dataclass(frozen=True)
class _Config:
    planner: str
    label: str
    version: str
    params: Mapping[str, Any]
    hash: str
    seeds: tuple[int, ...]


@dataclass
class ExperimentRun:
    """What one ``run_experiment`` call did: its id, the runs (stored now or before) and counts."""

    experiment: str
    records: list[RunRecord] = field(default_factory=list)
    planned: int = 0
    skipped: int = 0
    executed: int = 0
    worlds: list[World] = field(default_factory=list)
    interrupted: bool = False
    # with --resume: runs left to another `bench run --resume` doing the same experiment right now
    elsewhere: int = 0


# Experiment fields that say *what* runs (worlds, configurations, seeds, names), not under which
# conditions; every other field (budget, time limit, an iteration limit, ...) changes results.
_WHAT_RUNS = frozenset({"name", "description", "worlds", "planners", "seeds", "n_seeds", "source"})


def run_conditions(exp: Experiment, memory_limit: int | None) -> str:
    """Hash of everything besides the world, the planner configuration (name, version,
    parameters: its own hash) and the seed that can change a run's result: the experiment's
    budget, limits and any other run setting, the effective hard time limit, the memory limit
    and the navbench version. ``--resume`` keeps a stored run only under the same conditions."""
    settings = {k: v for k, v in exp.to_dict().items() if k not in _WHAT_RUNS}
    doc = {"settings": settings, "time_limit": exp.time_limit or time_limit_for(exp.budget),
           "memory_limit": memory_limit, "navbench": __version__}
    text = json.dumps(jsonable(doc), sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _spec_hash(worlds: list[World], configs: dict[str, list[_Config]], conditions: str) -> str:
    doc = {"conditions": conditions,
           "runs": [[w.content_hash, c.hash, list(c.seeds)] for w in worlds for c in configs[w.content_hash]]}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]


def plan_tasks(exp: Experiment, registry: Registry) -> tuple[list[World], dict[str, list[_Config]]]:
    """Load the worlds and resolve every planner configuration per world (defaults <- world
    preset <- experiment parameters). Raises WorldError / ParamError / UnknownPlanner."""
    seen_paths: set[Path] = set()
    paths = []
    for p in exp.worlds:  # a file named twice (itself and in its folder) runs once
        if Path(p).resolve() not in seen_paths:
            seen_paths.add(Path(p).resolve())
            paths.append(p)
    worlds = [load_world(p) for p in paths]
    seen: dict[str, str] = {}
    for w in worlds:
        if w.content_hash in seen:
            raise CLIError(f"{w.source}: same world as {seen[w.content_hash]} (content hash {w.content_hash})")
        seen[w.content_hash] = w.source
    configs: dict[str, list[_Config]] = {}
    for w in worlds:
        cs = []
        for entry in exp.planners:
            # the declared metadata: the client does not import a built-in planner (and scipy with
            # it) to read its defaults, ranges, version and stochastic flag; the workers do
            meta = registry.meta(entry.name)
            preset = w.presets.get(entry.name)
            ranges = meta.ranges or None
            try:
                resolve_params(entry.name, meta.defaults, preset, ranges=ranges)
            except ParamError as e:  # the world file's preset is at fault, not the command line
                raise WorldError(w.source, f"presets.{entry.name}", str(e)) from None
            params = resolve_params(entry.name, meta.defaults, preset, entry.params, ranges=ranges)
            if exp.budget_iterations and "iterations" in meta.defaults and "iterations" not in entry.params:
                params["iterations"] = exp.budget_iterations  # --budget-iterations: reproducible runs
            version = meta.version
            stochastic = meta.stochastic
            seeds = exp.seeds_for(entry, stochastic)
            check_seeds(seeds, f"{exp.source or 'bench run'}: planner {entry.label or entry.name!r}")
            cfg = _Config(entry.name, entry.label or entry.name, version, params,
                          config_hash(entry.name, version, params), seeds)
            twin = next((c for c in cs if c.hash == cfg.hash), None)
            if twin is not None:
                raise CLIError(f"{exp.source or 'bench run'}: planners {twin.label!r} and {cfg.label!r} are the "
                               f"same configuration on {w.name} (same planner and parameters)")
            cs.append(cfg)
        configs[w.content_hash] = cs
    return worlds, configs


class Optimum(NamedTuple):
    """The exact optimum of a world: its length (None unless reachable) and the answer of
    ``optimal`` (success, no_solution, or a failure that leaves the ground truth unknown)."""

    length: float | None
    status: str | None


def _record(world: World, cfg: _Config, task: Task, out: Outcome, exp_id: str, host: str,
            optimum: Optimum | None, conditions: str = "") -> RunRecord:
    from bench.metrics import expected_answer, is_correct

    r = dict(out.result)
    optimal_length = optimum.length if optimum else None
    # The judge's ground truth: the world's label, else the exact optimum's answer.
    expected = expected_answer(world, optimum.status if optimum else None)
    r["proved"] = bool(r.get("proved"))
    r["correct"] = is_correct(world, str(r.get("status")), r["proved"], expected)
    r["expected"] = expected or ""
    length = r.get("path_length")
    ratio = length / optimal_length if (r.get("status") == "success" and length is not None
                                        and optimal_length) else None
    names = set(RunRecord.__dataclass_fields__)
    kw = {k: v for k, v in r.items() if k in names}
    path = r.get("path")
    kw["path"] = np.asarray(path, dtype=float) if path is not None and len(path) else ()
    kw["progress"] = tuple(tuple(p) for p in r.get("progress") or ())
    if not kw.get("finished"):  # a run the executor ended (timeout, dead worker)
        kw["finished"] = _now()
    kw.update(world=world.name, planner=cfg.planner, label=cfg.label, params=dict(cfg.params),
              seed=task.seed, world_hash=world.content_hash, planner_config_hash=cfg.hash,
              planner_version=cfg.version, experiment=exp_id, budget=task.budget,
              optimal_length=optimal_length, optimality_ratio=ratio, navbench_version=__version__,
              host=host, worker=out.worker, time_limit=task.time_limit, memory_limit=task.memory_limit,
              conditions=conditions)
    return RunRecord(**kw)


# reference answers worth caching: a length, or the goal unreachable; a failure is asked again
_DEFINITE = ("success", "no_solution")


def _optimal_lengths(worlds: list[World], registry: Registry, store, executor: Executor,
                     budget: float, memory_limit: int | None = MEMORY_LIMIT) -> dict[str, Optimum | None]:
    """The exact optimum of each world: the shortest path length to its goal disk (from the
    `optimal` planner's trace) and optimal's answer, the judge's ground truth for a world
    without ``expected``; computed once per world content hash and cached in the store."""
    out: dict[str, Optimum | None] = {}
    if OPTIMAL_PLANNER not in registry:
        return {w.content_hash: None for w in worlds}
    try:
        version = registry.meta(OPTIMAL_PLANNER).version
    except Exception:  # noqa: BLE001 - not installed or broken: ratios stay empty, the runs go on
        return {w.content_hash: None for w in worlds}
    tasks, by_hash = [], {}
    for i, w in enumerate(worlds):
        cached = store.optimal(w.content_hash, version)
        if cached is not None and cached["status"] in _DEFINITE:
            out[w.content_hash] = Optimum(cached["optimal_length"], cached["status"])
            continue
        b = max(budget, OPTIMAL_BUDGET)
        tasks.append(Task(i, w.content_hash, w.source, OPTIMAL_PLANNER,
                          registry.params(OPTIMAL_PLANNER, w), 1, b, time_limit_for(b), world_to_dict(w),
                          memory_limit))
        by_hash[w.content_hash] = w
    for o in executor.run(tasks):
        r = o.result
        length = None
        if r.get("status") == "success":
            length = (r.get("trace") or {}).get("optimal_length", r.get("path_length"))
            length = float(length) if length is not None and math.isfinite(float(length)) else None
        out[o.task.world_hash] = Optimum(length, r.get("status"))
        if r.get("status") not in _DEFINITE:  # a timeout, a memory limit, a crash: ask again next time
            continue
        store.set_optimal(o.task.world_hash, version, r.get("status"), length, r.get("planning_time"),
                          r.get("message", ""), _now())
    return out


def platform_text() -> str:
    """``platform.platform()``, on Linux without the ``uname -p`` subprocess it starts for the
    processor field (10-15 ms of every `bench run` here, before its first run is sent): the same
    text wherever that field is empty or the machine's name, as on every Linux we know of."""
    u = os.uname()
    if u.sysname != "Linux":
        return platform.platform()
    try:
        libc = "".join(os.confstr("CS_GNU_LIBC_VERSION").split())  # "glibc 2.36" -> "glibc2.36"
    except (AttributeError, ValueError, OSError, TypeError):
        return platform.platform()
    return "-".join(filter(None, (u.sysname, u.release, u.machine, "with", libc))) if libc else \
        "-".join(filter(None, (u.sysname, u.release, u.machine)))


def cpu_text() -> str:
    """The experiment's ``cpu``: ``platform.processor()`` or else the machine; on Linux the machine
    (what ``uname -p`` gives there, or "unknown", which ``platform.processor()`` reads as empty)."""
    u = os.uname()
    return u.machine if u.sysname == "Linux" else (platform.processor() or platform.machine())


def _quietly(fn: Callable[[], Any]) -> None:
    """Book-keeping on the way out of a failure: the failure, not a second one, is reported."""
    try:
        fn()
    except Exception:  # noqa: BLE001, S110
        pass


def run_experiment(exp: Experiment, db: str = "results/navbench.sqlite", *, registry: Registry | None = None,
                   jobs: int | None = None, executor: str | Executor = "local", resume: bool = False,
                   on_start: Callable[[int, int], None] | None = None,
                   on_record: Callable[[RunRecord], None] | None = None,
                   command: str = "", memory_limit: int | None = MEMORY_LIMIT,
                   blobs: bool = True) -> ExperimentRun:
    """Run an experiment into the database ``db``; each run is stored as it finishes.

    ``on_start(planned, to_run)`` is called once the plan is known, ``on_record(record)`` after
    each run is stored. ``memory_limit`` (bytes, None for none) caps each run's address space.
    The result's records are read back from the database at the end; ``blobs=False`` reads
    them without their path, trace and progress (empty), which is all a table needs.
    Ctrl-C stops the pool and keeps what finished (``interrupted`` is set and
    KeyboardInterrupt is re-raised after the experiment is marked interrupted).
    """
    from bench.store import Store, load_runs_by_keys

    registry = registry or default_registry()
    # the executor first: a local one forks its first worker now (or starts its worker template),
    # which imports while the worlds load and the planners' parameters resolve here
    ex = make_executor(executor, jobs, registry, list(dict.fromkeys(e.name for e in exp.planners))) \
        if isinstance(executor, str) else executor
    try:
        if hasattr(ex, "prestart"):
            ex.prestart()
        worlds, configs = plan_tasks(exp, registry)
        host = socket.gethostname()
        store = Store(db)
    except BaseException:
        if isinstance(executor, str):
            _quietly(ex.close)
        raise
    conditions = run_conditions(exp, memory_limit)
    spec_hash = _spec_hash(worlds, configs, conditions)
    all_keys = [(w.content_hash, c.hash, s) for w in worlds for c in configs[w.content_hash] for s in c.seeds]
    limit = exp.time_limit or time_limit_for(exp.budget)
    new_id = datetime.now(UTC).strftime("%Y%m%dT%H%M%S") + "-" + os.urandom(3).hex()
    experiment_row = {
        "id": new_id, "name": exp.name, "created": _now(), "state": "running", "command": command,
        "spec_hash": spec_hash, "spec": exp.to_dict(), "navbench_version": __version__, "host": host,
        "platform": platform_text(), "python": platform.python_version(),
        "cpu": cpu_text(), "budget": exp.budget,
        "time_limit": limit, "jobs": getattr(ex, "jobs", jobs), "executor": getattr(ex, "name", str(executor)),
        "runs_planned": len(all_keys)}
    owner = f"{host}:{os.getpid()}:{new_id}"
    done: set = set()
    elsewhere: set = set()
    claimed = False
    exp_id: str | None = None
    run = ExperimentRun(new_id, planned=len(all_keys), worlds=worlds)
    try:
        for w in worlds:
            store.add_world(w.content_hash, w.name, w.source, world_to_dict(w))
            for c in configs[w.content_hash]:
                store.add_config(c.hash, c.planner, c.version, c.params)
        if resume:
            # one transaction: the experiment to continue, what is stored under these conditions,
            # what a concurrent identical --resume has taken; the rest is claimed for this run
            jobs_n = max(1, getattr(ex, "jobs", jobs) or 1)
            expires = time.time() + 3600.0 + limit * (len(all_keys) / jobs_n + 2)
            exp_id, done, elsewhere = store.claim_runs(all_keys, conditions, owner, expires,
                                                        experiment_row, spec_hash)
            claimed = True
            if exp_id != new_id:
                store.update_experiment(exp_id, state="running", finished=None)
        else:
            exp_id = new_id
            store.add_experiment(experiment_row)
        run.experiment, run.elsewhere = exp_id, len(elsewhere)
        optimal = _optimal_lengths(worlds, registry, store, ex, exp.budget, memory_limit)
        tasks, context = [], {}
        for w in worlds:
            doc = world_to_dict(w)
            for c in configs[w.content_hash]:
                for s in c.seeds:
                    if (w.content_hash, c.hash, s) in done:
                        run.skipped += 1
                        continue
                    if (w.content_hash, c.hash, s) in elsewhere:
                        continue
                    t = Task(len(tasks), w.content_hash, w.source, c.planner, c.params, s,
                             exp.budget, limit, doc, memory_limit)
                    tasks.append(t)
                    context[t.index] = (w, c)
        if tasks and hasattr(ex, "start"):
            ex.start(len(tasks))
        if on_start:
            on_start(run.planned, len(tasks))
        for o in ex.run(tasks):
            w, c = context[o.task.index]
            rec = _record(w, c, o.task, o, exp_id, host, optimal.get(w.content_hash), conditions)
            store.add_run(rec)
            run.executed += 1
            if on_record:
                on_record(rec)
        store.update_experiment(exp_id, state="completed", finished=_now())
    except KeyboardInterrupt:
        run.interrupted = True
        ex.close()
        if exp_id is not None:
            store.update_experiment(exp_id, state="interrupted", finished=_now())
        raise
    except BaseException:
        ex.close()
        if exp_id is not None:
            _quietly(lambda: store.update_experiment(exp_id, state="failed", finished=_now()))
        raise
    finally:
        ex.close()
        if claimed:
            _quietly(lambda: store.release_claims(owner))
        order = {k: i for i, k in enumerate(all_keys)}
        try:
            stored = load_runs_by_keys(db, all_keys, conditions, blobs=blobs)
        except CLIError:
            if sys.exc_info()[0] is None:
                raise
            stored = []  # on the way out of a failure: that failure is the one to report
        stored.sort(key=lambda r: order[(r["world_hash"], r["planner_config_hash"], r["seed"])])
        run.records = [RunRecord.from_dict(r) for r in stored]
        store.close()
    return run
