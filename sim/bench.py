"""``python -m sim bench [--quick]``: the thesis' walking scenarios as a scripted benchmark.

Runs every row of :func:`sim.scenarios.scenarios` (each scenario with the pseudo-inverse and the
QP, plus the long walks) on the sweep runner (:func:`sim.sweep.runner.run_sweep`: worker
processes, one core each; ``--workers``, default 2),
with a tqdm progress bar over the requested steps; prints a markdown table (scenario, controller,
steps completed / requested, fall, RMS errors, tick time, real-time factor, the thesis' outcome)
and writes every run's summary as JSON (``--json``, default ``walk_bench.json``).

The study rows of :func:`sim.studies.studies` (``push_map``, ``gait_grid``: many walks each) run
their walks on the same pool (``--workers``), are selected by ``--only`` and shortened by
``--quick`` like the scenarios; a second table gives ONE line per study and controller (its
figure, issue 11's target, the per-cell detail), the JSON's ``studies`` every walk's outcome.

Real-time factors are measured inside each worker (simulated time over the wall time of its
loop); with as many workers as cores each run has one core, as on a single-core robot computer.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time
from dataclasses import replace
from typing import Any

from sim.scenarios import Scenario, scenarios
from sim.studies import Study, controller_label, format_studies, studies

__all__ = ["format_studies", "format_table", "run_bench", "run_rows", "run_scenario"]


def run_scenario(scenario: Scenario) -> dict[str, Any]:
    """Run one scenario; its :meth:`~sim.walk.WalkReport.summary` plus the scenario's labels."""
    from sim.push import PushSimulation
    from sim.walk import WalkSimulation

    if scenario.push is not None:
        report = PushSimulation(scenario.params, scenario.push).run().report
    else:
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
    results, _, wall = run_rows(rows, [], workers, progress)
    return results, wall


def run_rows(
    rows: list[Scenario], studies: list[Study], workers: int = 2, progress: bool = True
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], float]:
    """Run the scenario ``rows`` and the walks of the study rows (:mod:`sim.studies`) together
    on one :func:`sim.sweep.runner.run_sweep` (``workers`` processes, longest walks first);
    returns (scenario results in row order, study results in study order, wall time [s]).

    A walk that raised or that the pool lost raises RuntimeError (no row is silently short). A
    walk that two rows share (the same run key) runs once."""
    from sim.sweep.runner import run_sweep, walk_summary
    from sim.sweep.spec import Run

    labels = ("scenario", "description", "thesis")
    scenario_runs = [
        Run(
            s.params,
            labels=dict(zip(labels, (s.name, s.description, s.thesis), strict=True)),
            index=i,
            push=s.push,
        )
        for i, s in enumerate(rows)
    ]
    study_runs = [st.runs() for st in studies]
    unique: dict[str, Run] = {}
    for run in [*scenario_runs, *(r for runs in study_runs for r in runs)]:
        unique.setdefault(run.key, run)
    runs = [replace(r, index=i) for i, r in enumerate(unique.values())]
    start = time.perf_counter()
    outcome = run_sweep(
        runs, workers=workers, progress=progress, spec={"name": "sim bench"}, step_records=True
    )
    if outcome.lost:
        raise RuntimeError(f"sim bench: walks lost by the worker pool: {'; '.join(outcome.lost)}")
    by_key = {row["key"]: row for row in outcome.rows}
    for row in outcome.rows:
        if row.get("status") != "ok":
            lab = row["labels"]
            what = f"scenario {lab['scenario']}" if "scenario" in lab else f"study {lab.get('study')}"
            raise RuntimeError(f"{what}: {row.get('error')}")
    results = []
    for run in scenario_runs:
        row = by_key[run.key]
        results.append({**walk_summary(row), **run.labels})
    study_results = []
    for st, st_runs in zip(studies, study_runs, strict=True):
        st_rows = [by_key[r.key] for r in st_runs]
        res = st.summarize(st_rows)
        res["worker_time"] = sum(r["timing"]["run_time"] for r in st_rows)
        study_results.append(res)
    return results, study_results, time.perf_counter() - start


def _mm(v: Any) -> str:
    return "-" if v is None else f"{1e3 * v:.1f}"


def _speed(v: Any) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.3f}"


def format_table(results: list[dict[str, Any]]) -> str:
    """Markdown table of the results."""
    head = (
        "| scenario | controller | steps | fell | CoM RMS xy [mm] | ZMP RMS xy [mm] | "
        "ZMP margin min [mm] | swing RMS [mm] | steady speed [m/s] | tick median / p90 [µs] | "
        "RTF | thesis |"
    )
    lines = [head, "|" + "---|" * 12]
    for r in results:
        p = r["parameters"]
        ctrl = controller_label(p)
        if r["fell"]:
            fell = f"yes, {r['fall_time']:.2f} s ({r['fall_cause'].split(':')[0]})"
        else:
            fell = "no" + (", stopped" if r["stopped"] else "")
        lines.append(
            f"| {r['description']} | {ctrl} | {r['steps_completed']} / {r['steps_requested']} | {fell} "
            f"| {_mm(r['com_rms_xy'])} | {_mm(r['zmp_rms_xy'])} | {_mm(r['zmp_margin_min'])} "
            f"| {_mm(r['swing_rms'])} | {_speed(r.get('steady_speed'))} "
            f"| {r['tick_us_median']:.0f} / {r['tick_us_p90']:.0f} "
            f"| {r['real_time_factor']:.2f} | {r['thesis']} |"
        )
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    """Entry point of ``python -m sim bench``: 0 done, 2 bad input or an unusable ``--json`` path
    (checked before any walk; one line on stderr)."""
    from lipm_opt.io import OutputPathError
    from sim.cli import CliInputError, check_json, fail, resolve_robot, write_json
    from sim.walk import WalkParameterError, flag_message, walk_parameters

    try:
        resolve_robot(args.robot)
        check_json(args.json)
        base = walk_parameters(args.robot)
        rows = scenarios(quick=args.quick, base=base)
        study_rows = studies(quick=args.quick, base=base)
    except (CliInputError, OutputPathError) as exc:
        return fail(exc)
    except WalkParameterError as exc:  # a scenario outside the robot's ranges
        return fail(f"--robot {args.robot}: {flag_message(exc)}")
    if args.only:
        known = sorted({r.name for r in rows} | {s.name for s in study_rows})
        unknown = [n for n in args.only if n not in known]
        if unknown:
            return fail(
                f"--only: unknown scenario(s) {', '.join(map(repr, unknown))} "
                f"(known: {', '.join(known)})"
            )
        rows = [r for r in rows if r.name in args.only]
        study_rows = [s for s in study_rows if s.name in args.only]
    results, study_results, wall = run_rows(
        rows, study_rows, workers=args.workers, progress=not args.no_progress
    )
    table = format_table(results) if results else ""
    study_table = format_studies(study_results) if study_results else ""
    print("\n\n".join(t for t in (table, study_table) if t))
    walks = len(results) + sum(len(st.runs()) for st in study_rows)
    studied = f" ({walks - len(results)} of them in {len(study_rows)} study rows)" if study_rows else ""
    print(f"\n{walks} walks{studied} in {wall:.0f} s wall time with {args.workers} worker process(es)")
    command = "python -m sim bench" + (" --quick" if args.quick else "")
    if args.robot != "legs":
        command += f" --robot {args.robot}"
    out = {
        "command": command,
        "quick": args.quick,
        "only": args.only,
        "robot": args.robot,
        "workers": args.workers,
        "wall_time": wall,
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count()},
        "table": table,
        "results": results,
        "study_table": study_table,
        "studies": study_results,
    }
    write_json(args.json, out)
    print(f"json: {args.json}")
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``bench`` subcommand."""
    from sim.cli import number_arg

    p = subparsers.add_parser(
        "bench",
        help="the thesis' walking scenarios (pinv and QP), the 200-step walks and the study rows "
        "(push map, gait grid); markdown + JSON",
        description=__doc__.split("\n\n")[0] if __doc__ else None,
    )
    p.add_argument(
        "--robot", default="legs", metavar="NAME|FILE",
        help="robot: a name of 'python -m sim robots' (legs, talos) or a description file; the "
        "scenarios start from its walk defaults (legs)",
    )  # fmt: skip
    p.add_argument("--quick", action="store_true", help="short walks (a few minutes in all)")
    p.add_argument(
        "--workers", type=number_arg(int, "--workers", 1, 64), default=2,
        help="worker processes, 1..64 (2)",
    )  # fmt: skip
    p.add_argument(
        "--json", default="walk_bench.json", metavar="OUT",
        help="JSON output path (.json), checked before the walks",
    )  # fmt: skip
    p.add_argument("--only", nargs="+", metavar="NAME", help="run only these scenarios or study rows")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=main)
