"""``python -m sim <command>``: the simulation's command-line entry point.

Each subcommand lives in its own module, which exposes ``add_parser(subparsers)`` registering an
``argparse`` sub-parser whose ``func`` default takes the parsed namespace and returns the exit
code.  Adding a command is one line in :data:`SUBCOMMANDS`.

Exit codes (every subcommand): 0 done, 1 the robot fell, 2 bad input or an unusable output path,
checked before any simulation starts, with one ``error: ...`` line on stderr (:mod:`sim.cli`).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from lipm_opt.io import CliParser

#: Modules providing a subcommand each (``add_parser(subparsers)``), in help order.
SUBCOMMANDS: tuple[str, ...] = (
    "sim.stand",
    "sim.walk",
    "sim.bench",
    "sim.push",
    "sim.robots.cli",
    "sim.sweep.cli",
)


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every registered subcommand."""
    parser = CliParser(prog="python -m sim", description=__doc__.split("\n\n")[0])
    subparsers = parser.add_subparsers(
        dest="command", required=True, metavar="command", parser_class=CliParser
    )
    for name in SUBCOMMANDS:
        importlib.import_module(name).add_parser(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default: ``sys.argv[1:]``) and run the chosen subcommand."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # usage error (one stderr line, status 2) or --help (0)
        return int(exc.code or 0)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
