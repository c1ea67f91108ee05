"""``python -m sim <command>``: the simulation's command-line entry point.

Each subcommand lives in its own module, which exposes ``add_parser(subparsers)`` registering an
``argparse`` sub-parser whose ``func`` default takes the parsed namespace and returns the exit
code.  Adding a command is one line in :data:`SUBCOMMANDS`.
"""

from __future__ import annotations

import argparse
import importlib
import sys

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
    parser = argparse.ArgumentParser(prog="python -m sim", description=__doc__.split("\n\n")[0])
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="command")
    for name in SUBCOMMANDS:
        importlib.import_module(name).add_parser(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` (default: ``sys.argv[1:]``) and run the chosen subcommand."""
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
