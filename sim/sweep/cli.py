"""``python -m sim sweep``: run a sweep spec, or tabulate and plot a results file.

::

    python -m sim sweep SPEC.toml [--workers N] [--dask local|ADDRESS] [--out RESULTS.jsonl]
                                  [--plots DIR] [--table OUT.md|OUT.csv] [--by KEY,...] [--dry-run]
    python -m sim sweep --report RESULTS.jsonl [--plots DIR] [--table OUT] [--by KEY,...]

Every input (the spec and all its runs, the flags, the output paths, the Dask scheduler) is
checked before the first walk: a bad one is ONE line on stderr and exit status 2. Exit status 0
when every run of the spec has a row without error, 1 if a run raised (an error row) or was lost
(a worker died; re-run the same command to resume), 130 when interrupted (Ctrl-C; the rows
written so far are kept). Falls are results, not errors.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any, NoReturn

from lipm_opt.io import OutputPathError, check_output_path

__all__ = ["add_parser", "main"]


class _Bad(Exception):
    """A command-line error (one line, exit 2)."""


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise _Bad(f"--workers must be an integer in [1, 64], got {text!r}") from None
    if not 1 <= n <= 64:
        raise _Bad(f"--workers must be an integer in [1, 64], got {text!r}")
    return n


def _dask(text: str | None) -> str | None:
    from sim.cli import CliInputError, check_dask

    try:
        return check_dask(text)
    except CliInputError as exc:
        raise _Bad(str(exc)) from None


def _plots_dir(text: str | None) -> Path | None:
    if text is None:
        return None
    p = Path(text)
    if p.exists() and not p.is_dir():
        raise _Bad(f"--plots {text}: exists and is not a directory")
    parent = p if p.exists() else p.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise _Bad(f"--plots {text}: the directory {str(parent)!r} does not exist or is not writable")
    return p


def _report(rows: list[dict[str, Any]], args: argparse.Namespace, by: list[str] | None) -> None:
    from sim.sweep.report import format_markdown, group_rows, write_plots, write_table

    header, table = group_rows(rows, by)
    print(format_markdown(header, table))
    if args.table is not None:
        print(f"table: {write_table(args.table, header, table)}")
    if args.plots is not None:
        for f in write_plots(rows, args.plots):
            print(f"plot: {f}")


def _run(args: argparse.Namespace) -> int:
    from sim.sweep.errors import SweepError
    from sim.sweep.runner import ResultsFile, run_sweep
    from sim.sweep.spec import load_spec

    workers = _workers(args.workers)
    dask = _dask(args.dask)
    by = args.by.split(",") if args.by else None
    plots = _plots_dir(args.plots)
    try:
        if args.table is not None:
            check_output_path(args.table, "--table", (".md", ".csv"))
        if args.report is not None:
            if args.spec is not None:
                raise _Bad("give either SPEC (run a sweep) or --report RESULTS (read one), not both")
            if args.dask is not None or args.out is not None or args.dry_run:
                raise _Bad("--report reads a results file; --dask, --out and --dry-run run a sweep")
            path = Path(args.report)
            if not path.is_file():
                raise _Bad(f"--report {args.report}: no such file")
            results = ResultsFile(path, "--report")
            rows = results.read()
            if not rows:
                raise _Bad(f"--report {args.report}: no rows")
            from sim.sweep.report import group_rows

            group_rows(rows, by)  # checks --by before anything is written
            args.plots = plots
            _report(rows, args, by)
            hashes = sorted({r.get("spec", {}).get("hash", "?") for r in rows})
            torn = f"; {results.dropped} torn last line ignored" if results.dropped else ""
            print(f"{len(rows)} rows from {len(hashes)} spec(s) ({', '.join(hashes)}){torn}")
            return 0
        if args.spec is None:
            raise _Bad("give a SPEC.toml to run, or --report RESULTS.jsonl")
        spec = load_spec(args.spec)
        runs = spec.runs()
        out = Path(args.out) if args.out is not None else Path(Path(args.spec).stem + ".jsonl")
        check_output_path(out, "--out", (".jsonl",))
        if by is not None:
            for k in by:
                if k not in spec.axes and (spec.random is None or k not in spec.random.axes):
                    raise _Bad(
                        f"--by {k}: not an axis of the spec; axes: {', '.join(spec.axes) or 'none'}"
                    )
        if args.dry_run:
            print(f"{spec.name}: {len(runs)} runs, spec hash {spec.hash}, results {out}")
            for r in runs[:5]:
                print(f"  run {r.index} key {r.key}: {r.axes} {r.sample or ''}")
            return 0
        outcome = run_sweep(runs, workers, dask, out, progress=not args.no_progress, spec=spec.meta)
    except (SweepError, OutputPathError) as exc:
        raise _Bad(str(exc)) from None
    args.plots = plots
    _report(outcome.rows, args, by)
    engine = "the local pool" if dask is None else f"Dask ({dask})"
    rate = f", {outcome.walks_per_minute:.1f} walks/min" if outcome.ran else ""
    print(
        f"\n{spec.name}: {len(outcome.rows)} / {len(runs)} runs in {out} ({outcome.ran} run now, "
        f"{outcome.skipped} already there) in {outcome.wall_time:.0f} s on {engine} with {workers} "
        f"workers{rate}; {outcome.errors} error rows, {len(outcome.lost)} lost"
        + (f", {outcome.dropped_lines} torn line dropped" if outcome.dropped_lines else "")
    )
    for msg in outcome.lost[:5]:
        print(f"  lost: {msg}")
    return 0 if not outcome.lost and all(r["status"] == "ok" for r in outcome.rows) else 1


def main(args: argparse.Namespace) -> int:
    """Entry point of ``python -m sim sweep`` (exit codes in the module docstring)."""
    try:
        return _run(args)
    except _Bad as exc:
        print(f"error: sweep: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sweep: interrupted; the rows written so far are kept: run the same command to resume",
              file=sys.stderr)  # fmt: skip
        return 130


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``sweep`` subcommand."""
    p = subparsers.add_parser(
        "sweep",
        help="robustness studies: a TOML spec of axes (walk parameters, pushes, plant "
        "perturbations) run on a local pool or Dask, resumable JSON Lines results, tables, plots",
        description=__doc__.split("\n\n")[0] if __doc__ else None,
    )
    p.add_argument("spec", nargs="?", metavar="SPEC.toml", help="the sweep specification")
    p.add_argument("--workers", default="2", metavar="N", help="worker processes (2)")
    p.add_argument(
        "--dask", default=None, metavar="local|ADDRESS",
        help="run on Dask: 'local' starts a LocalCluster of N workers, ADDRESS (tcp://HOST:PORT) "
        "uses a running scheduler (needs pip install -e '.[dask]')",
    )  # fmt: skip
    p.add_argument("--out", default=None, metavar="RESULTS.jsonl",
                   help="results file, appended as runs finish and resumed (default: SPEC's name "
                   "with .jsonl, in the current directory)")  # fmt: skip
    p.add_argument("--report", default=None, metavar="RESULTS.jsonl",
                   help="tabulate (and plot) a results file without running anything")  # fmt: skip
    p.add_argument("--plots", default=None, metavar="DIR", help="write survival maps and RMS plots")
    p.add_argument("--table", default=None, metavar="OUT", help="write the table (.md or .csv)")
    p.add_argument("--by", default=None, metavar="KEY,...", help="group the table by these axes")
    p.add_argument("--dry-run", action="store_true", help="validate the spec, count the runs, exit")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.error = _one_line_error  # type: ignore[method-assign]
    p.set_defaults(func=main)


def _one_line_error(message: str) -> NoReturn:
    print(f"error: sweep: {message} (see --help)", file=sys.stderr)
    raise SystemExit(2)
