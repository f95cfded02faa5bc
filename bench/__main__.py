"""`python -m bench` is the `bench` command."""

from bench.cli import command_line

raise SystemExit(command_line())
