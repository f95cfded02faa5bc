"""navbench: a comparative benchmark suite for 2D mobile-robot path planning."""

__version__ = "0.1.0"

# The worker template of bench.harness's local executor lives here, in a module that imports
# nothing heavy, so that `bench run` can start it before the client imports numpy: the
# template's imports and the client's then run side by side on two cores.

# What every worker imports, loaded once in the template process that workers are forked from
# (multiprocessing's forkserver) instead of once per worker. Only navbench's core and numpy: a
# planner's module (a plugin's may crash or hang on import) is imported by each worker, where a
# failure is that worker's; scipy is imported where it is used, so a planner that does not need
# it does not wait for it.
TEMPLATE_PRELOAD = ("numpy", "bench.harness", "bench.metrics")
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


def template_context(start_method: str | None = None, busy: bool = False):
    """The multiprocessing context workers start from: ``forkserver`` with
    :data:`TEMPLATE_PRELOAD` where the platform has it, started now (it imports while the
    caller goes on), else ``spawn``. A running template whose environment or output files
    differ from this process's current ones is replaced, unless ``busy`` (an executor still has
    live workers forked from it). Never ``fork``: a worker must not inherit the client's OMPL
    generator or threads."""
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
