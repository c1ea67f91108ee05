"""``python -m sim robots``: list the registered robots with their derived numbers.

One row per robot: name, model source, total mass [kg], CoM height above the soles at home [m],
sole spacing [m], base height [m], and whether it is available (and why not: e.g. Talos needs
``pip install -e ".[robots]"``).  ``--json OUT`` also writes the rows (atomically).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

from sim.robots import list_robots


def format_rows(rows: list[dict[str, object]]) -> str:
    """The listing as a fixed-width table."""
    header = (
        f"{'robot':<8} {'source':<40} {'mass [kg]':>9} {'CoM z [m]':>9} {'soles [m]':>9} "
        f"{'base z [m]':>10}  available"
    )
    lines = [header, "-" * len(header)]
    for r in rows:
        if r["available"]:
            lines.append(
                f"{r['name']!s:<8} {r['source']!s:<40} {r['mass']:>9.2f} {r['com_height']:>9.3f} "
                f"{r['sole_spacing']:>9.3f} {r['base_height']:>10.3f}  yes"
            )
        else:
            lines.append(
                f"{r['name']!s:<8} {'-':<40} {'-':>9} {'-':>9} {'-':>9} {'-':>10}  no: {r['reason']}"
            )
    return "\n".join(lines)


def _write_json(path: Path, rows: list[dict[str, object]]) -> None:
    path = path.resolve()
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(rows, f, indent=2)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def main(args: argparse.Namespace) -> int:
    """Print the robot table; write ``--json``. Exit 2 (one stderr line) on a bad --json path."""
    if args.json is not None and not Path(args.json).resolve().parent.is_dir():
        print(f"--json: directory of {args.json!r} does not exist", file=sys.stderr)
        return 2
    rows = list_robots()
    print(format_rows(rows))
    if args.json is not None:
        _write_json(Path(args.json), rows)
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``robots`` subcommand."""
    p = subparsers.add_parser(
        "robots",
        help="list the registered robots: mass, CoM height, sole spacing, available or not",
        description=__doc__.split("\n\n")[0] if __doc__ else None,
    )
    p.add_argument("--json", metavar="OUT", default=None, help="also write the rows as JSON to OUT")
    p.set_defaults(func=main)
