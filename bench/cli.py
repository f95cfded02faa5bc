"""The `bench` command line: thin commands discovered from bench/commands/*.py.

Each command module defines NAME, HELP, ``setup_arguments(parser)`` and ``run(args) -> int``,
and calls one library function (asv's layout). Expected failures (a bad world file, an
unknown planner, a bad parameter: a :class:`bench.errors.NavbenchError` or one of the loader's
own errors) print one line on stderr and exit 2, never a traceback. The flags the commands
share are defined once in bench/commands/_common.py (README, "Command-line grammar").
"""

from __future__ import annotations

import argparse
import errno
import importlib
import pkgutil
import sys
from collections.abc import Iterator
from contextlib import contextmanager

from bench import __version__
from bench.errors import NavbenchError, terminal_text

# The user-facing error base class lives in bench.errors so that the library never imports its
# own command line; CLIError stays as its old name for existing imports.
CLIError = NavbenchError


# errno values that mean the disk or the device failed, not that the user named a bad path
_IO_FAILURES = {errno.ENOSPC, errno.EIO, errno.EDQUOT, errno.EROFS} if hasattr(errno, "EDQUOT") else \
    {errno.ENOSPC, errno.EIO, errno.EROFS}


def os_error(path: object, e: OSError, doing: str = "cannot write") -> CLIError:
    """One line naming ``path`` and the problem of an OSError; exit 1 for a real I/O failure
    (full disk, device error), 2 for a path that cannot be used (a folder, missing, read-only)."""
    what = e.strerror or type(e).__name__
    if isinstance(e, IsADirectoryError):
        what = "is a folder, expected a file"
    elif isinstance(e, FileNotFoundError):
        what = "its folder does not exist" if doing == "cannot write" else "no such file"
    elif isinstance(e, NotADirectoryError):
        what = "a part of the path is a file, not a folder"
    code = 1 if e.errno in _IO_FAILURES and e.errno != errno.EROFS else 2
    return CLIError(f"{path}: {doing}: {what}", exit_code=code)


def check_output(path: object) -> None:
    """An output path that can be written: not a folder, not in a kernel file system (/proc,
    /sys), in a folder that exists (a device such as /dev/stdout is fine). One line, exit 2."""
    import os
    from pathlib import Path

    p = Path(str(path))
    if p.is_dir():
        raise CLIError(f"{path}: is a folder, expected an output file")
    if p.is_char_device() or p.is_fifo() or p.is_socket():
        return  # /dev/stdout (a pipe or a terminal), /dev/null: the stream is the output
    parts = Path(os.path.abspath(p)).parts
    if len(parts) > 1 and parts[1] in ("proc", "sys"):
        raise CLIError(f"{path}: in the kernel's /{parts[1]} file system, not an output file")
    if not p.parent.is_dir():
        what = "is a file, not a folder" if p.parent.exists() else "does not exist"
        raise CLIError(f"{path}: cannot write: the folder {p.parent} {what}")


@contextmanager
def output_file(path: object) -> Iterator[None]:
    """:func:`check_output` first, then an OSError while writing ``path`` as one
    :class:`CLIError` line naming it (exit 1 for a full disk or a device error)."""
    check_output(path)
    try:
        yield
    except OSError as e:
        raise os_error(path, e) from None


def _expected_errors() -> tuple[type[BaseException], ...]:
    from bench.planner import ParamError
    from bench.registry import PlannerLoadError, UnknownPlanner
    from bench.world import WorldError

    return (NavbenchError, WorldError, ParamError, UnknownPlanner, PlannerLoadError)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command, or of ``command`` alone when it names one (so that
    ``bench run`` does not import the modules, and their imports, of the other commands)."""
    import bench.commands as pkg

    parser = argparse.ArgumentParser(prog="bench", description="navbench: compare 2D path planners honestly.")
    parser.add_argument("--version", action="version", version=f"navbench {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    infos = sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name)
    if any(info.name == command for info in infos):  # each command's module is named as the command
        infos = [info for info in infos if info.name == command]
    for info in infos:
        if info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"bench.commands.{info.name}")
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP)
        mod.setup_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else argv
    parser = build_parser(words[0] if words and not words[0].startswith("-") else None)
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        code = int(args._run(args) or 0)
        for note in getattr(args, "_deprecated", []):  # after the output: an error stays one line
            print(f"bench: {note}", file=sys.stderr)
        return code
    except _expected_errors() as e:
        from bench.world import WorldError

        # A WorldError already starts with the file's name; the others get the program's.
        print(terminal_text(e) if isinstance(e, WorldError) else f"bench: {terminal_text(e)}", file=sys.stderr)
        return getattr(e, "exit_code", 2)
    except BrokenPipeError:
        return 0
    except OSError as e:
        # an I/O failure the command did not name itself (a full disk while printing, ...)
        where = e.filename if e.filename is not None else "output"
        err = os_error(where, e, "I/O error")
        print(f"bench: {terminal_text(err)}", file=sys.stderr)
        return err.exit_code
    except KeyboardInterrupt:
        print("bench: interrupted", file=sys.stderr)
        return 130


def command_line() -> int:
    """The `bench` program (the console script and `python -m bench`): :func:`main`, then an exit
    without the interpreter's last garbage collections over everything the command imported and
    built (``gc.freeze()``: some 40 ms of a short command on this machine). atexit handlers, the
    flushing and closing of files and the other finalizers still run; only cyclic garbage left at
    exit is not collected, which Python does not promise to finalize anyway."""
    import gc

    code = main()
    gc.freeze()
    return code


if __name__ == "__main__":
    raise SystemExit(command_line())
