"""Command line: ``python -m lipm_opt period ...`` (case I), ``python -m lipm_opt step ...`` (case II).

``python -m lipm_opt codegen --out DIR`` writes the planner as C (:mod:`lipm_opt.codegen`).

Both print a readable summary, or JSON with ``--json``; ``--plot FILE.png`` draws figures 2.8/2.9
(period) or 4.9/4.10 (step).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

import numpy as np

from .codegen import add_parser as add_codegen_parser
from .codegen import run_cli as run_codegen
from .errors import InvalidParameterError, PlanningError
from .lipm import Lipm
from .period import solve_period
from .replan import GaitParameters, plan_step, plan_stop

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m lipm_opt", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    per = sub.add_parser("period", help="case I: solve the step period T at a walking speed (2.31)")
    per.add_argument("--height", type=float, default=0.59, help="CoM height h_0 [m]")
    per.add_argument("--gravity", type=float, default=9.81, help="g [m/s^2]")
    per.add_argument("--v", type=float, default=0.5, help="walking speed v [m/s]")
    per.add_argument("--r", type=float, default=0.25, help="double support ratio T_d / T")
    per.add_argument("--ds", type=float, default=0.1, help="single-support ZMP travel d_s [m]")
    per.add_argument("--n", type=int, default=4, help="number of steps")
    per.add_argument("--com-pos", type=float, default=0.0, help="x_c(0) [m]")
    per.add_argument("--com-vel", type=float, default=1.0, help="initial CoM velocity [m/s]")
    per.add_argument("--zmp0", type=float, default=0.0, help="x_zmp(0) [m]")
    per.add_argument("--zmp-vel0", type=float, default=0.0, help="initial ZMP slope [m/s]")
    per.add_argument("--t-min", type=float, default=None, help="feasible window lower end [s]")
    per.add_argument("--t-max", type=float, default=2.0, help="feasible window upper end [s]")
    per.add_argument("--search", type=float, nargs=2, default=(0.05, 20.0), metavar=("LO", "HI"))
    per.add_argument("--json", action="store_true", help="print JSON")
    per.add_argument("--plot", metavar="FILE.png", help="write figures 2.8 / 2.9")

    st = sub.add_parser("step", help="case II: replan a step from the CoM state (4.3.1.1)")
    st.add_argument("--height", type=float, default=0.59, help="CoM height h_0 [m]")
    st.add_argument("--gravity", type=float, default=9.81, help="g [m/s^2]")
    st.add_argument("--period", type=float, default=1.0, help="step period T [s]")
    st.add_argument("--r", type=float, default=0.1, help="double support ratio r")
    st.add_argument("--dss", type=float, default=0.05, help="single-support ZMP travel d_ss [m]")
    st.add_argument("--lateral-dss", type=float, default=0.0, help="lateral single-support travel [m]")
    st.add_argument("--n", type=int, default=3, help="preview steps")
    st.add_argument("--com-pos", type=float, nargs=2, default=(0.0, 0.0), metavar=("X", "Y"))
    st.add_argument("--com-vel", type=float, nargs=2, default=(0.0, 0.0), metavar=("VX", "VY"))
    st.add_argument("--zmp0", type=float, nargs=2, default=(0.0, 0.1), metavar=("X", "Y"))
    st.add_argument("--stance", choices=("left", "right"), default="left", help="stance foot")
    st.add_argument(
        "--swing-start", type=float, nargs=3, default=(0.0, -0.1, 0.0), metavar=("X", "Y", "Z")
    )
    st.add_argument("--swing-height", type=float, default=0.05, help="swing apex h_sw [m]")
    st.add_argument("--policy", choices=("thesis", "measured"), default="thesis", help="velocity policy")
    st.add_argument("--step-length", type=float, default=0.2, help="desired dx [m] (thesis policy)")
    st.add_argument("--step-width", type=float, default=0.2, help="desired |dy| [m] (thesis policy)")
    st.add_argument(
        "--thesis-offsets",
        type=float,
        nargs=2,
        default=None,
        metavar=("OX", "OY"),
        help="literal (4.15)",
    )
    st.add_argument("--stop", action="store_true", help="plan the final stopping step")
    st.add_argument("--json", action="store_true", help="print JSON")
    st.add_argument("--plot", metavar="FILE.png", help="write figures 4.9 / 4.10")
    add_codegen_parser(sub)
    return p


def _period(args: argparse.Namespace) -> dict:
    lip = Lipm(args.height, args.gravity)
    sol = solve_period(
        lip,
        v=args.v,
        double_support_ratio=args.r,
        single_support_length=args.ds,
        n_steps=args.n,
        com_pos=args.com_pos,
        com_vel=args.com_vel,
        zmp0=args.zmp0,
        zmp_vel0=args.zmp_vel0,
        period_min=args.t_min,
        period_max=args.t_max,
        search_range=tuple(args.search),
    )
    out = {
        "case": "I (unknown step period, 2.2.3.1)",
        "omega": lip.omega,
        "target_xu": sol.target,
        "roots": list(sol.roots),
        "period": sol.period,
        "step_length": sol.step_length,
        "double_support_time": sol.double_support_time,
        "final_zmp": float(sol.zmp_trajectory.final[0]),
    }
    if args.plot:
        from .plots import plot_period

        out["plot"] = str(plot_period(sol, tuple(args.search), args.plot))
    return out


def _step(args: argparse.Namespace) -> dict:
    gait = GaitParameters(
        period=args.period,
        double_support_ratio=args.r,
        single_support_length=args.dss,
        lateral_single_support_length=args.lateral_dss,
        swing_height=args.swing_height,
        n_preview=args.n,
        com_height=args.height,
        gravity=args.gravity,
        step_length=args.step_length,
        step_width=args.step_width,
        velocity_policy=args.policy,
        thesis_offsets=None if args.thesis_offsets is None else tuple(args.thesis_offsets),
    )
    planner = plan_stop if args.stop else plan_step
    plan = planner(
        gait,
        com_pos=args.com_pos,
        com_vel=args.com_vel,
        stance_zmp=args.zmp0,
        stance_side=args.stance,
        swing_start=args.swing_start,
        t0=0.0,
    )
    out = {
        "case": "II (unknown step length, 2.2.3.2, 4.3.1.1)" + (", stop" if args.stop else ""),
        "policy": plan.policy,
        "omega": gait.omega,
        "step_length": list(plan.step_length),
        "landing": plan.landing.tolist(),
        "footholds": plan.footholds.tolist(),
        "stance_sides": list(plan.stance_sides),
        "com_ref_velocity0": plan.com_ref_velocity0.tolist(),
        "xu_target": plan.xu_target.tolist(),
        "feasible": plan.feasible,
        "violation": plan.violation.tolist(),
        "duration": plan.duration,
        "swing_duration": plan.swing_duration,
        "final_zmp": plan.zmp_trajectory.final.tolist(),
    }
    if args.plot:
        from .plots import plot_step

        out["plot"] = str(plot_step(plan, args.plot))
    return out


def _summary(out: dict) -> str:
    lines = [f"lipm_opt: case {out['case']}"]
    for key, val in out.items():
        if key == "case":
            continue
        if isinstance(val, float):
            text = f"{val:.6g}"
        elif isinstance(val, list):
            text = np.array2string(np.asarray(val), precision=5, suppress_small=True, separator=", ")
        else:
            text = str(val)
        lines.append(f"  {key:<20} {text}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 ok, 1 no solution, 2 bad input)."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "codegen":
            out = run_codegen(args)
        else:
            out = _period(args) if args.command == "period" else _step(args)
    except InvalidParameterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except PlanningError as exc:
        print(f"no solution: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(out, indent=2) if args.json else _summary(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
