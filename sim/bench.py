"""``python -m sim bench [--quick]``: the thesis' walking scenarios as a scripted benchmark.

Runs every row of :func:`sim.scenarios.scenarios` (each scenario with the pseudo-inverse and the
QP, plus the long walks) on the sweep runner (:func:`sim.sweep.runner.run_sweep`: worker
processes, one core each; ``--workers``, default 2),
with a tqdm progress bar over the requested steps; prints a markdown table (scenario, controller,
steps completed / requested, fall, RMS errors, tick time, real-time factor, the thesis' outcome)
and writes every run's summary as JSON (``--json``, default ``walk_bench.json``).

Real-time factors are measured inside each worker (simulated time over the wall time of its
loop); with as many workers as cores each run has one core, as on a single-core robot computer.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path
from typing import Any

from sim.scenarios import Scenario, scenarios

__all__ = ["format_table", "run_bench", "run_scenario"]


def run_scenario(scenario: Scenario) -> dict[str, Any]:
    """Run one scenario; its :meth:`~sim.walk.WalkReport.summary` plus the scenario's labels."""
    from sim.walk import WalkSimulation

    report = WalkSimulation(scenario.params).run()
    out = report.summary()
    out.update(scenario=scenario.name, description=scenario.description, thesis=scenario.thesis)
    return out


def run_bench(
    rows: list[Scenario], workers: int = 2, progress: bool = True
) -> tuple[list[dict[str, Any]], float]:
    """Run ``rows`` on the sweep runner (:func:`sim.sweep.runner.run_sweep`, ``workers``
    processes); returns (results in row order, wall time [s]). Each result is the walk's
    :meth:`~sim.walk.WalkReport.summary` plus the scenario's labels."""
    from sim.sweep.runner import run_sweep, walk_summary
    from sim.sweep.spec import Run

    labels = ("scenario", "description", "thesis")
    runs = [
        Run(s.params, labels=dict(zip(labels, (s.name, s.description, s.thesis), strict=True)), index=i)
        for i, s in enumerate(rows)
    ]
    start = time.perf_counter()
    outcome = run_sweep(
        runs, workers=workers, progress=progress, spec={"name": "sim bench"}, step_records=True
    )
    results = []
    for row in outcome.rows:
        if row.get("status") != "ok":
            raise RuntimeError(f"scenario {row['labels']['scenario']}: {row.get('error')}")
        results.append({**walk_summary(row), **row["labels"]})
    return results, time.perf_counter() - start


def _mm(v: Any) -> str:
    return "-" if v is None else f"{1e3 * v:.1f}"


def format_table(results: list[dict[str, Any]]) -> str:
    """Markdown table of the results."""
    head = (
        "| scenario | controller | steps | fell | CoM RMS xy [mm] | ZMP RMS xy [mm] | "
        "ZMP margin min [mm] | swing RMS [mm] | tick median / p90 [µs] | RTF | thesis |"
    )
    lines = [head, "|" + "---|" * 11]
    for r in results:
        p = r["parameters"]
        ctrl = p["controller"] + (f"/{p['qp_solver']}" if p["controller"] == "qp" else "")
        if r["fell"]:
            fell = f"yes, {r['fall_time']:.2f} s ({r['fall_cause'].split(':')[0]})"
        else:
            fell = "no" + (", stopped" if r["stopped"] else "")
        lines.append(
            f"| {r['description']} | {ctrl} | {r['steps_completed']} / {r['steps_requested']} | {fell} "
            f"| {_mm(r['com_rms_xy'])} | {_mm(r['zmp_rms_xy'])} | {_mm(r['zmp_margin_min'])} "
            f"| {_mm(r['swing_rms'])} | {r['tick_us_median']:.0f} / {r['tick_us_p90']:.0f} "
            f"| {r['real_time_factor']:.2f} | {r['thesis']} |"
        )
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    """Entry point of ``python -m sim bench``."""
    rows = scenarios(quick=args.quick)
    if args.only:
        rows = [r for r in rows if r.name in args.only]
        if not rows:
            print(f"error: --only must name scenarios of {sorted({r.name for r in scenarios()})}")
            return 2
    results, wall = run_bench(rows, workers=args.workers, progress=not args.no_progress)
    table = format_table(results)
    print(table)
    print(f"\n{len(results)} walks in {wall:.0f} s wall time with {args.workers} worker process(es)")
    out = {
        "command": "python -m sim bench" + (" --quick" if args.quick else ""),
        "quick": args.quick,
        "workers": args.workers,
        "wall_time": wall,
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count()},
        "table": table,
        "results": results,
    }
    path = Path(args.json)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1))
    print(f"json: {path}")
    return 0


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--workers must be an integer, got {text!r}") from exc
    if not 1 <= n <= 64:
        raise argparse.ArgumentTypeError(f"--workers must be in [1, 64], got {n}")
    return n


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``bench`` subcommand."""
    p = subparsers.add_parser(
        "bench",
        help="the thesis' walking scenarios (pinv and QP) and the 200-step walks; markdown + JSON",
        description=__doc__.split("\n\n")[0] if __doc__ else None,
    )
    p.add_argument("--quick", action="store_true", help="short walks (a few minutes in all)")
    p.add_argument("--workers", type=_workers, default=2, help="worker processes (2)")
    p.add_argument("--json", default="walk_bench.json", metavar="OUT", help="JSON output path")
    p.add_argument("--only", nargs="+", metavar="NAME", help="run only these scenarios")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=main)
