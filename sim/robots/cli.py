"""``python -m sim robots``: list the registered robots with their derived numbers.

One row per robot: name, model source, total mass [kg], CoM height above the soles at home [m],
sole spacing [m], base height [m], and whether it is available (and why not: e.g. Talos needs
``pip install -e ".[robots]"``).  ``--json OUT`` also writes the rows (atomically).
"""

from __future__ import annotations

import argparse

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


def main(args: argparse.Namespace) -> int:
    """Print the robot table; write ``--json``. Exit 2 (one stderr line) on a bad --json path,
    checked before the robots are loaded."""
    from lipm_opt.io import OutputPathError
    from sim.cli import check_json, fail, write_json

    if args.json is not None:
        try:
            check_json(args.json)
        except OutputPathError as exc:
            return fail(exc)
    rows = list_robots()
    print(format_rows(rows))
    if args.json is not None:
        write_json(args.json, rows)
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
