"""navbench: a comparative benchmark suite for 2D mobile-robot path planning."""

__version__ = "0.1.0"

# How bench.harness's local executor starts workers lives here, in a module that imports nothing
# heavy: forked from the client itself where that is safe (fork_unsafe_reason), else from a worker
# template that `bench run` can start before the client imports numpy, so that the template's
# imports and the client's run side by side on two cores.

# What every worker imports, loaded once in the template process that workers are forked from
# (multiprocessing's forkserver) instead of once per worker. Only navbench's core and numpy: a
# planner's module (a plugin's may crash or hang on import) is imported by each worker, where a
# failure is that worker's; scipy is imported where it is used, so a planner that does not need
# it does not wait for it. numpy.ma: numpy imports it on the first np.unique (some 10 ms here),
# which would otherwise be charged to the planning time of a worker's first run.
TEMPLATE_PRELOAD = ("numpy", "numpy.ma", "bench.harness", "bench.metrics")
_template_started_with: list = []  # the (environment, stdout, stderr) the running template inherited
_old_templates: list[int] = []  # replaced templates not yet reaped


def _inherited_state() -> tuple:
    """What a forked worker inherits from the template rather than from the client at the time
    it starts: the environment and the files behind fds 1 and 2 (sys.path, the working folder
    and the main module are sent with each worker)."""
    import os

    fds = []
    for fd in (1, 2):
        try:
            st = os.fstat(fd)
            fds.append((st.st_dev, st.st_ino))
        except OSError:
            fds.append(None)
    return (dict(os.environ), *fds)


# Modules whose process-wide state a worker must not inherit: OMPL's generator can be seeded only
# before its first use, so a worker forked after the client used it could not be seeded.
FORK_UNSAFE_MODULES = ("ompl",)


def fork_unsafe_reason(modules=()) -> str | None:
    """Why workers must not be forked from this process itself, or None when they may be: on
    Linux, with no second thread (a fork copies a lock another thread may hold) and none of
    :data:`FORK_UNSAFE_MODULES` or ``modules`` (the planners' own modules: a plugin may have started
    native threads or opened what a copy must not share) imported. Such a process has imported
    what a worker needs (numpy, navbench's core), so a worker forked from it starts at once, without
    the template's second interpreter and its imports; the template is the fallback."""
    import multiprocessing as mp
    import sys
    import threading

    if not sys.platform.startswith("linux") or "fork" not in mp.get_all_start_methods():
        return f"fork is not safe on {sys.platform}"
    if threading.active_count() > 1:
        return f"{threading.active_count()} threads are running"
    for name in (*FORK_UNSAFE_MODULES, *modules):
        if name in sys.modules:
            return f"{name} is imported"
    return None


def template_context(start_method: str | None = None, busy: bool = False):
    """The multiprocessing context workers start from: ``forkserver`` with
    :data:`TEMPLATE_PRELOAD` where the platform has it, started now (it imports while the
    caller goes on), else ``spawn``. A running template whose environment or output files
    differ from this process's current ones is replaced, unless ``busy`` (an executor still has
    live workers forked from it). The template, not the caller, is what workers are forked
    from: a caller that may hold threads or OMPL's generator (:func:`fork_unsafe_reason`) must
    not be copied into a worker."""
    import multiprocessing as mp
    import os

    method = start_method or ("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
    ctx = mp.get_context(method)
    if method != "forkserver":
        return ctx
    state = _inherited_state()
    try:
        from multiprocessing import forkserver

        fs = forkserver._forkserver
        with fs._lock:
            if fs._forkserver_pid is not None and _template_started_with != [state] and not busy:
                # closing its keep-alive pipe ends the old template (reaped below, later)
                os.close(fs._forkserver_alive_fd)
                _old_templates.append(fs._forkserver_pid)
                fs._forkserver_alive_fd = fs._forkserver_pid = fs._forkserver_address = None
        for pid in list(_old_templates):
            try:
                if os.waitpid(pid, os.WNOHANG)[0]:
                    _old_templates.remove(pid)
            except ChildProcessError:
                _old_templates.remove(pid)
        # not "__main__" (multiprocessing's default): `python -m bench`'s main module runs the
        # command when imported; each worker sets up the main module as spawn did
        ctx.set_forkserver_preload(list(TEMPLATE_PRELOAD))
        started = fs._forkserver_pid is None
        fs.ensure_running()  # returns at once; the template imports while the caller goes on
        if started or not _template_started_with:
            _template_started_with[:] = [state]
    except (ImportError, AttributeError, OSError, ValueError):
        return mp.get_context("spawn")
    return ctx
