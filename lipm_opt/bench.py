"""Benchmark of the planner: ``python -m lipm_opt.bench [--calls N] [--out FILE.json]``.

``--calls`` is an integer in [1, 100000] (100000 takes a few minutes); ``--out`` is checked before
the run (a .json file in an existing, writable directory) and written atomically. The ``ok``
column judges the median and the 90th percentile against the target: ``yes`` both within it,
``p90 NO`` the median within and the p90 over, ``NO`` the median over.

Prints a table (median and 90th percentile per call, over at least 1000 calls after a warm-up
that builds the cached CasADi Functions) and writes the same figures as JSON. Targets (issue 2,
section 9): case II 2D replan <= 50 µs, case I all roots <= 1 ms, CoM at 1000 instants <= 200 µs.
The rows "C: ..." time the generated C planner (:mod:`lipm_opt.codegen`, issue 14: replan <= 2 µs,
case I all roots <= 50 µs, CoM at one instant <= 0.5 µs) in a C loop compiled with -O2.
If ``pydrake`` is importable its ``ZmpPlanner`` runs on the same ZMP for comparison; otherwise
that row is skipped with a note.
"""

from __future__ import annotations

import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence

import numpy as np

from .constrained import solve_constrained
from .errors import InvalidParameterError, check_int
from .feedback import Replanner, SteppingLimits, period_for_speed
from .io import CliParser, atomic_write_text, check_output_path
from .lipm import Lipm
from .period import case1_functions, solve_period
from .replan import GaitParameters, plan_step
from .step_length import _cached_model, solve_step_length

__all__ = ["MAX_CALLS", "main", "run"]

MAX_CALLS = 100_000
"""Most calls per case (the per-call samples are kept: 0.8 MB per row at the maximum)."""
_N_STATES = 1024
"""Random CoM states cycled through by the replan rows (not one per call)."""


def _time(fn: Callable[[int], object], calls: int, warmup: int = 20) -> dict[str, float]:
    for i in range(warmup):
        fn(i)
    samples = np.empty(calls)
    clock = time.perf_counter_ns
    for i in range(calls):
        t = clock()
        fn(i)
        samples[i] = clock() - t
    us = samples / 1e3
    return {
        "median_us": float(np.median(us)),
        "p90_us": float(np.percentile(us, 90)),
        "min_us": float(us.min()),
        "calls": calls,
    }


def _drake_row(calls: int) -> dict[str, object]:
    """Drake's ZmpPlanner on our 4-step case II ZMP (exact as a C1 cubic Hermite spline), if present."""
    try:
        from pydrake.trajectories import PiecewisePolynomial  # type: ignore[import-not-found]

        try:
            from pydrake.planning import ZmpPlanner  # type: ignore[import-not-found]
        except ImportError:
            from pydrake.systems.controllers import ZmpPlanner  # type: ignore[import-not-found]
    except ImportError:
        return {
            "skipped": "pydrake is not importable; install the 'compare' extra to compare with Drake"
        }
    try:
        gait = GaitParameters(n_preview=4)
        plan = plan_step(gait, (0.0, 0.02), (0.2, -0.3), (0.0, 0.1), "left", (-0.2, -0.1, 0.0), 0.0)
        knots = plan.zmp_trajectory.knots
        values = plan.zmp_trajectory.evaluate(knots).T.copy()
        slopes = plan.zmp_trajectory.evaluate(knots, der=1).T.copy()
        zmp_d = PiecewisePolynomial.CubicHermite(knots, values, slopes)
        pos0, vel0, _ = plan.com(0.0)
        x0 = np.concatenate([pos0[0], vel0[0]])
        # Drake's nominal CoM is a polynomial defined over the ZMP knots only (it extrapolates,
        # diverging, past the last knot): compare on the planned horizon.
        t_eval = np.linspace(0.0, knots[-1], 1000)
        ours = plan.com(t_eval)[0]
        out: dict[str, object] = {}
        for label, r_weight in (("default R", None), ("R = 1e-8", 1e-8)):
            planner = ZmpPlanner()

            def solve(i: int, planner: object = planner, r_weight: float | None = r_weight) -> None:
                if r_weight is None:
                    planner.Plan(zmp_d, x0, gait.com_height, gait.gravity)  # type: ignore[attr-defined]
                else:
                    planner.Plan(  # type: ignore[attr-defined]
                        zmp_d, x0, gait.com_height, gait.gravity, np.eye(2), r_weight * np.eye(2)
                    )

            timing = _time(solve, max(calls // 10, 100), warmup=3)
            t = time.perf_counter()
            theirs = np.array([np.asarray(planner.get_nominal_com(tt)).reshape(-1) for tt in t_eval])
            sample_us = (time.perf_counter() - t) * 1e6
            out[label] = {
                **timing,
                "sample_1000_us": sample_us,
                "max_com_deviation_m": float(np.max(np.abs(theirs - ours))),
            }
        return {
            "drake": out,
            "median_us": out["default R"]["median_us"],
            "calls": out["default R"]["calls"],
        }
    except Exception as exc:  # a comparison must not break the benchmark
        return {"skipped": f"pydrake found but the comparison failed: {exc!r}"}


def _feedback_rows(calls: int, rng: np.random.Generator) -> dict[str, dict[str, object]]:
    """Mid-step replans (:mod:`lipm_opt.feedback`) from pushed states of a T = 0.8 s walk."""
    gait = GaitParameters(n_preview=3, period=0.8, double_support_ratio=0.2, step_width=0.2)
    nominal = plan_step(
        GaitParameters(
            n_preview=3, period=0.8, double_support_ratio=0.2, step_width=0.2, velocity_policy="thesis"
        ),
        (0.0, 0.05),
        (0.3, -0.1),
        (0.1, 0.1),
        "left",
        (-0.1, -0.1, 0.0),
        0.0,
    )
    rp = Replanner(gait, SteppingLimits())
    n_in = 256
    times = rng.uniform(0.05, 0.6, n_in)
    pushes = np.column_stack([rng.uniform(-0.3, 0.3, n_in), rng.uniform(-0.15, 0.15, n_in)])
    states = []
    for t, dv in zip(times, pushes, strict=True):
        p, v, _ = nominal.com(float(t))
        sp, sv, sa = nominal.swing(float(t))
        states.append(
            (float(t), p[0], v[0] + dv, nominal.zmp(float(t))[0], (0.1, 0.1), "left",
             gait.swing_duration - float(t), float(t), sp[0], sv[0], sa[0])
        )  # fmt: skip
    p3, _, _ = nominal.com(0.3)
    sp, sv, sa = nominal.swing(0.3)
    lateral = (0.3, p3[0], nominal.com(0.3)[1][0] + (0.0, 0.08), nominal.zmp(0.3)[0], (0.1, 0.1),
               "left", 0.34, 0.3, sp[0], sv[0], sa[0])  # fmt: skip
    rows: dict[str, dict[str, object]] = {
        "feedback mid-step replan, fixed time (case II), n=3": {
            **_time(lambda i: rp.replan(*states[i % n_in]), calls),
            "target_us": 1000.0,
        },
        "feedback 2-step lateral recovery, fixed time, n=3": _time(lambda i: rp.replan(*lateral), calls),
        "feedback stop-step replan, fixed time": _time(
            lambda i: rp.replan_stop(*states[i % n_in], current_landing=(0.3, -0.1)), calls
        ),
        "feedback mid-step replan, free time (51-point scan), n=3": _time(
            lambda i: rp.replan(*states[i % n_in], free_time=True), max(calls // 20, 50), warmup=3
        ),
    }
    lim = SteppingLimits(period_bounds=(0.4, 1.6), step_forward=0.6)
    gait1 = GaitParameters(n_preview=4, double_support_ratio=0.25, single_support_length=0.1)
    rows["speed command: period by case I, period_for_speed, n=4"] = _time(
        lambda i: period_for_speed(gait1, 0.5, lim, 0.0, 0.9 + 0.2 * (i % 100) / 100, 0.0), calls
    )
    return rows


def run(calls: int = 2000, seed: int = 0) -> dict[str, object]:
    """Run every case; returns the JSON-ready result dictionary."""
    calls = check_int("calls", calls, 1, MAX_CALLS)
    rng = np.random.default_rng(seed)
    n_in = _N_STATES
    states = {
        "com_pos": np.column_stack([rng.uniform(-0.02, 0.02, n_in), rng.uniform(-0.03, 0.03, n_in)]),
        "com_vel": np.column_stack([rng.uniform(0.15, 0.3, n_in), rng.uniform(-0.4, -0.2, n_in)]),
    }
    rows: dict[str, dict[str, object]] = {}

    for n in (3, 4):
        gait = GaitParameters(n_preview=n)

        def replan(i: int, gait: GaitParameters = gait) -> object:
            k = i % n_in
            return plan_step(
                gait,
                com_pos=states["com_pos"][k],
                com_vel=states["com_vel"][k],
                stance_zmp=(0.0, 0.1),
                stance_side="left",
                swing_start=(-0.2, -0.1, 0.0),
                t0=1.0,
            )

        rows[f"case II 2D replan, plan_step, n={n}"] = {**_time(replan, calls), "target_us": 50.0}

    gait_t = GaitParameters(n_preview=3, velocity_policy="thesis")
    rows["case II 2D replan, plan_step thesis policy, n=3"] = _time(
        lambda i: plan_step(gait_t, (0.0, 0.0), (0.2, -0.3), (0.0, 0.1), "left", (-0.2, -0.1, 0.0), 1.0),
        calls,
    )
    lip = Lipm(0.59)
    rows["case II 1D, solve_step_length, n=3"] = _time(
        lambda i: solve_step_length(
            lip,
            period=1.0,
            double_support_ratio=0.1,
            single_support_length=0.05,
            n_steps=3,
            com_pos=0.0,
            com_vel=float(states["com_vel"][i % n_in, 0]),
            zmp0=0.0,
        ),
        calls,
    )

    def case1(i: int) -> object:
        return solve_period(
            lip,
            v=0.5,
            double_support_ratio=0.25,
            single_support_length=0.1,
            n_steps=4,
            com_pos=0.0,
            com_vel=0.9 + 0.2 * (i % 100) / 100,
            zmp0=0.0,
        )

    sol = case1(0)
    rows["case I all roots + trajectories, solve_period, n=4"] = {
        **_time(case1, calls),
        "target_us": 1000.0,
        "roots": list(sol.roots),
    }

    plan = plan_step(
        GaitParameters(n_preview=3), (0.0, 0.0), (0.2, -0.3), (0.0, 0.1), "left", (-0.2, -0.1, 0.0), 1.0
    )
    ts = np.linspace(plan.t0, plan.end + 0.5, 1000)
    rows["CoM (pos, vel, acc) at 1000 instants, 2D"] = {
        **_time(lambda i: plan.com(ts), calls),
        "target_us": 200.0,
    }
    rows["ZMP at 1000 instants, 2D"] = _time(lambda i: plan.zmp(ts), calls)
    rows["swing foot at 1000 instants"] = _time(lambda i: plan.swing(ts), calls)
    rows["CoM at 1 instant (control tick)"] = _time(lambda i: plan.com(1.5), calls)

    cold = calls // 20 or 1

    def build_model(i: int) -> object:
        return _cached_model(3, 1.0 + 1e-6 * (i + 1) * np.pi, 0.1, lip.omega, False, 0.0)

    rows["cold cache: Case2Model for a new (T, r, omega), n=3"] = _time(build_model, cold, warmup=0)
    ipopt_calls = max(calls // 40, 20)
    rows["free-period constrained step, IPOPT, n=3"] = _time(
        lambda i: solve_constrained(
            lip,
            period=1.0,
            double_support_ratio=0.1,
            single_support_length=0.05,
            n_steps=3,
            com_pos=(0.0, 0.0),
            com_vel=(0.3 + 0.001 * (i % 50), -0.3),
            zmp0=(0.0, 0.1),
            step_length_bounds=(0.0, 0.3),
            step_width_bounds=(0.15, 0.3),
            period_bounds=(0.6, 1.4),
            nominal=(0.2, 0.2, 1.0),
        ),
        ipopt_calls,
        warmup=2,
    )
    rows.update(_feedback_rows(calls, rng))
    t = time.perf_counter()
    case1_functions.cache_clear()
    case1_functions(4)
    build_case1 = (time.perf_counter() - t) * 1e6
    rows["symbolic build: case I Functions, n=4 (once)"] = {"median_us": build_case1, "calls": 1}
    rows["Drake ZmpPlanner.Plan(), 4 steps"] = _drake_row(calls)
    # The generated C planner (issue 14), timed in a C loop compiled with -O2.
    from .codegen import c_bench_rows

    rows.update(c_bench_rows(calls))
    return {
        "benchmark": "lipm_opt",
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "calls": calls,
        "rows": rows,
    }


def _table(result: dict[str, object]) -> str:
    rows = result["rows"]
    assert isinstance(rows, dict)
    head = f"{'case':<56} {'median µs':>10} {'p90 µs':>10} {'target µs':>10} {'ok':>6} {'calls':>6}"
    lines = [head, "-" * len(head)]
    for name, row in rows.items():
        if "skipped" in row:
            lines.append(f"{name:<56} skipped: {row['skipped']}")
            continue
        target = row.get("target_us")
        p90 = row.get("p90_us", math.nan)
        if target is None:
            ok = ""
        elif row["median_us"] > target:
            ok = "NO"
        else:
            ok = "yes" if p90 <= target else "p90 NO"
        tgt = "" if target is None else f"{target:g}"
        med, p90s = (f"{v:.1f}" if not v < 10 else f"{v:.3g}" for v in (row["median_us"], p90))
        lines.append(f"{name:<56} {med:>10} {p90s:>10} {tgt:>10} {ok:>6} {row['calls']:>6}")
    lines.append(
        "ok: yes = median and p90 within the target; p90 NO = only the median; NO = median over"
    )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point."""
    p = CliParser(prog="python -m lipm_opt.bench", description="Benchmark of lipm_opt")
    p.add_argument(
        "--calls",
        type=int,
        default=2000,
        help=f"calls per case, in [1, {MAX_CALLS}] (>= 1000 for the report)",
    )
    p.add_argument(
        "--out",
        default="lipm_opt_bench.json",
        help="JSON output file (.json, its directory must exist; checked before the run)",
    )
    try:
        args = p.parse_args(argv)
    except SystemExit as exc:  # usage error (one line, status 2) or --help (0)
        return int(exc.code or 0)
    try:
        check_int("--calls", args.calls, 1, MAX_CALLS)
        out = check_output_path(args.out, "--out", (".json",))
    except InvalidParameterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    result = run(args.calls)
    print(_table(result))
    atomic_write_text(out, json.dumps(result, indent=2, allow_nan=False))
    print(f"\nwritten {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
