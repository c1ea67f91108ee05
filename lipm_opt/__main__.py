"""Command line: ``python -m lipm_opt period ...`` (case I), ``python -m lipm_opt step ...`` (case II).

``python -m lipm_opt codegen --out DIR`` writes the planner as C (:mod:`lipm_opt.codegen`).

Both print a readable summary (with units), or strict JSON with ``--json``; ``--plot FILE`` (.png,
.pdf or .svg) draws figures 2.8/2.9 (period) or 4.9/4.10 (step). Exit codes: 0 done, 1 no
solution, 2 bad input or unusable output path (checked before any solve); errors on stderr, one
line, naming the flag.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence

from .codegen import add_parser as add_codegen_parser
from .codegen import run_cli as run_codegen
from .errors import (
    GRAVITY_RANGE,
    HEIGHT_RANGE,
    MAX_LENGTH,
    MAX_POSITION,
    MAX_STEPS,
    MAX_VELOCITY,
    PERIOD_RANGE,
    SEARCH_RANGE,
    InvalidParameterError,
    PlanningError,
)
from .io import CliParser, OutputPathError, check_output_path
from .lipm import Lipm
from .period import solve_period
from .replan import GaitParameters, plan_step, plan_stop

__all__ = ["main"]

PLOT_SUFFIXES = (".png", ".pdf", ".svg")

# API parameter name -> command-line flag, per subcommand (errors name the flag the user typed).
_PERIOD_FLAGS = {
    "height": "--height",
    "gravity": "--gravity",
    "v": "--v",
    "double_support_ratio": "--r",
    "single_support_length": "--ds",
    "n_steps": "--n",
    "com_pos": "--com-pos",
    "com_vel": "--com-vel",
    "zmp0": "--zmp0",
    "zmp_vel0": "--zmp-vel0",
    "period_min": "--t-min",
    "period_max": "--t-max",
    "search_range": "--search",
    "search_range[0]": "--search LO",
    "search_range[1]": "--search HI",
}
_STEP_FLAGS = {
    "height": "--height",
    "com_height": "--height",
    "gravity": "--gravity",
    "period": "--period",
    "double_support_ratio": "--r",
    "single_support_length": "--dss",
    "lateral_single_support_length": "--lateral-dss",
    "n_preview": "--n",
    "n_steps": "--n",
    "com_pos": "--com-pos",
    "com_vel": "--com-vel",
    "stance_zmp": "--zmp0",
    "stance_foot": "--zmp0",
    "swing_start": "--swing-start",
    "swing_height": "--swing-height",
    "step_length": "--step-length",
    "step_width": "--step-width",
    "thesis_offsets": "--thesis-offsets",
    "thesis_offsets[0]": "--thesis-offsets OX",
    "thesis_offsets[1]": "--thesis-offsets OY",
    "reach": "--reach",
    "reach[0]": "--reach X",
    "reach[1]": "--reach Y",
    "step_length_bounds": "--step-length-bounds",
    "step_length_bounds[0]": "--step-length-bounds LO",
    "step_length_bounds[1]": "--step-length-bounds HI",
    "step_width_bounds": "--step-width-bounds",
    "step_width_bounds[0]": "--step-width-bounds LO",
    "step_width_bounds[1]": "--step-width-bounds HI",
    "stop_step_length": "--step-length",
}

# Default foot positions per stance side: stance ZMP and swing start (the swing foot on the other side).
_STANCE_DEFAULTS = {
    "left": ((0.0, 0.1), (0.0, -0.1, 0.0)),
    "right": ((0.0, -0.1), (0.0, 0.1, 0.0)),
}


def _parser() -> CliParser:
    p = CliParser(prog="python -m lipm_opt", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=CliParser)
    h_rng = f"in [{HEIGHT_RANGE[0]:g}, {HEIGHT_RANGE[1]:g}]"
    g_rng = f"in [{GRAVITY_RANGE[0]:g}, {GRAVITY_RANGE[1]:g}]"
    pos = f"|.| <= {MAX_POSITION:g} m"
    vel = f"|.| <= {MAX_VELOCITY:g} m/s"
    length = f"|.| <= {MAX_LENGTH:g} m"

    per = sub.add_parser(
        "period",
        help="case I: solve the step period T at a walking speed (2.31)",
        description="Case I (2.31): every step period T in the search range, and the feasible one.",
    )
    per.add_argument("--height", type=float, default=0.59, help=f"CoM height h_0 [m], {h_rng}")
    per.add_argument("--gravity", type=float, default=9.81, help=f"g [m/s^2], {g_rng}")
    per.add_argument("--v", type=float, default=0.5, help=f"walking speed v [m/s], {vel}")
    per.add_argument("--r", type=float, default=0.25, help="double support ratio T_d / T, in (0, 1)")
    per.add_argument(
        "--ds", type=float, default=0.1, help=f"single-support ZMP travel d_s [m], {length}"
    )
    per.add_argument("--n", type=int, default=4, help=f"number of steps, in [1, {MAX_STEPS}]")
    per.add_argument("--com-pos", type=float, default=0.0, help=f"x_c(0) [m], {pos}")
    per.add_argument("--com-vel", type=float, default=1.0, help=f"initial CoM velocity [m/s], {vel}")
    per.add_argument("--zmp0", type=float, default=0.0, help=f"x_zmp(0) [m], {pos}")
    per.add_argument("--zmp-vel0", type=float, default=0.0, help=f"initial ZMP slope [m/s], {vel}")
    per.add_argument(
        "--t-min",
        type=float,
        default=None,
        help=f"feasible window lower end [s], in [0, {SEARCH_RANGE[1]:g}] (default: LO of --search)",
    )
    per.add_argument(
        "--t-max",
        type=float,
        default=2.0,
        help=f"feasible window upper end [s], in [T_MIN, {SEARCH_RANGE[1]:g}]",
    )
    per.add_argument(
        "--search",
        type=float,
        nargs=2,
        default=(0.05, 20.0),
        metavar=("LO", "HI"),
        help=f"period search range [s], {SEARCH_RANGE[0]:g} <= LO < HI <= {SEARCH_RANGE[1]:g}; the "
        f"floor {SEARCH_RANGE[0]:g} s is physical (below it the terms of (2.31) cancel and rounding "
        "noise crosses zero); every returned root has its residual checked",
    )
    per.add_argument("--json", action="store_true", help="print JSON")
    per.add_argument(
        "--plot",
        metavar="FILE",
        help="write figures 2.8 / 2.9 (.png, .pdf or .svg; the directory must exist)",
    )

    st = sub.add_parser(
        "step",
        help="case II: replan a step from the CoM state (4.3.1.1)",
        description="Case II (2.33, 4.3.1.1): replan a step; plans beyond --reach are clipped there "
        "and reported infeasible.",
    )
    st.add_argument("--height", type=float, default=0.59, help=f"CoM height h_0 [m], {h_rng}")
    st.add_argument("--gravity", type=float, default=9.81, help=f"g [m/s^2], {g_rng}")
    st.add_argument(
        "--period",
        type=float,
        default=1.0,
        help=f"step period T [s], in [{PERIOD_RANGE[0]:g}, {PERIOD_RANGE[1]:g}]",
    )
    st.add_argument(
        "--r",
        type=float,
        default=0.1,
        help="double support ratio r, in (0, 1) with a swing T(1 - r) >= 10 ms and a single-support "
        f"ZMP speed |d_ss| / (T(1 - r)) <= {MAX_VELOCITY:g} m/s",
    )
    st.add_argument(
        "--dss", type=float, default=0.05, help=f"single-support ZMP travel d_ss [m], {length}"
    )
    st.add_argument(
        "--lateral-dss", type=float, default=0.0, help=f"lateral single-support travel [m], {length}"
    )
    st.add_argument("--n", type=int, default=3, help=f"preview steps, in [1, {MAX_STEPS}]")
    st.add_argument(
        "--com-pos", type=float, nargs=2, default=(0.0, 0.0), metavar=("X", "Y"), help=f"CoM [m], {pos}"
    )
    st.add_argument(
        "--com-vel",
        type=float,
        nargs=2,
        default=(0.0, 0.0),
        metavar=("VX", "VY"),
        help=f"CoM velocity [m/s], {vel}",
    )
    st.add_argument(
        "--zmp0",
        type=float,
        nargs=2,
        default=None,
        metavar=("X", "Y"),
        help=f"stance ZMP [m], {pos} (default 0 0.1 for --stance left, 0 -0.1 for right)",
    )
    st.add_argument("--stance", choices=("left", "right"), default="left", help="stance foot")
    st.add_argument(
        "--swing-start",
        type=float,
        nargs=3,
        default=None,
        metavar=("X", "Y", "Z"),
        help=f"swing foot at t0 [m], {pos} (default 0 -0.1 0 for --stance left, 0 0.1 0 for right)",
    )
    st.add_argument(
        "--swing-height", type=float, default=0.05, help=f"swing apex h_sw [m], in [0, {MAX_LENGTH:g}]"
    )
    st.add_argument("--policy", choices=("thesis", "measured"), default="thesis", help="velocity policy")
    st.add_argument(
        "--step-length", type=float, default=0.2, help="desired Δx [m] (thesis policy), |.| <= reach X"
    )
    st.add_argument(
        "--step-width", type=float, default=0.2, help="desired |Δy| [m] (thesis policy), in [0, reach Y]"
    )
    st.add_argument(
        "--thesis-offsets",
        type=float,
        nargs=2,
        default=None,
        metavar=("OX", "OY"),
        help=f"literal (4.15) offsets [m], {length}",
    )
    st.add_argument(
        "--reach",
        type=float,
        nargs=2,
        default=(0.8, 0.6),
        metavar=("X", "Y"),
        help=f"reach [m]: |Δx| <= X, |Δy| <= Y for every planned step, each in (0, {MAX_LENGTH:g}] "
        "(default 0.8 0.6); a plan needing more is clipped and reported infeasible",
    )
    st.add_argument(
        "--step-length-bounds",
        type=float,
        nargs=2,
        default=None,
        metavar=("LO", "HI"),
        help="bounds on Δx [m], within ±reach X",
    )
    st.add_argument(
        "--step-width-bounds",
        type=float,
        nargs=2,
        default=None,
        metavar=("LO", "HI"),
        help="bounds on |Δy| [m], within [0, reach Y]",
    )
    st.add_argument("--stop", action="store_true", help="plan the final stopping step")
    st.add_argument("--json", action="store_true", help="print JSON")
    st.add_argument(
        "--plot",
        metavar="FILE",
        help="write figures 4.9 / 4.10 (.png, .pdf or .svg; the directory must exist)",
    )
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
        "root_residuals": list(sol.residuals),
        "rejected_candidates": sol.rejected,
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
    zmp_default, swing_default = _STANCE_DEFAULTS[args.stance]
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
        reach=tuple(args.reach),
        step_length_bounds=None if args.step_length_bounds is None else tuple(args.step_length_bounds),
        step_width_bounds=None if args.step_width_bounds is None else tuple(args.step_width_bounds),
    )
    stance_zmp = zmp_default if args.zmp0 is None else tuple(args.zmp0)
    swing_start = swing_default if args.swing_start is None else tuple(args.swing_start)
    kw = dict(
        com_pos=args.com_pos,
        com_vel=args.com_vel,
        stance_zmp=stance_zmp,
        stance_side=args.stance,
        swing_start=swing_start,
        t0=0.0,
    )
    if args.stop:
        plan = plan_stop(gait, **kw, stop_step_length=0.0)
    else:
        plan = plan_step(gait, **kw)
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


_UNITS = {
    "omega": "1/s",
    "target_xu": "m",
    "roots": "s",
    "root_residuals": "m",
    "period": "s",
    "step_length": "m",
    "double_support_time": "s",
    "final_zmp": "m",
    "landing": "m",
    "footholds": "m",
    "com_ref_velocity0": "m/s",
    "xu_target": "m",
    "violation": "m",
    "duration": "s",
    "swing_duration": "s",
}
"""Unit of each output value, shown in the summary (JSON keys carry none: SI throughout)."""


def _number(v: float) -> str:
    text = f"{v:.6g}"
    return "0" if float(text) == 0.0 else text  # no "-0"


def _summary(out: dict) -> str:
    lines = [f"lipm_opt: case {out['case']}"]
    for key, val in out.items():
        if key == "case":
            continue
        if isinstance(val, float):
            text = _number(val)
        elif isinstance(val, list) and val and isinstance(val[0], list):
            text = "[" + ", ".join("[" + ", ".join(_number(v) for v in row) + "]" for row in val) + "]"
        elif isinstance(val, list) and val and isinstance(val[0], float):
            text = "[" + ", ".join(_number(v) for v in val) + "]"
        else:
            text = str(val)
        label = f"{key} [{_UNITS[key]}]" if key in _UNITS else key
        lines.append(f"  {label:<26} {text}")
    return "\n".join(lines)


def _flag_message(exc: InvalidParameterError, flags: dict[str, str]) -> str:
    """The error in terms of the command line: the flag, the allowed range, the value given."""
    if isinstance(exc, OutputPathError):
        return str(exc)
    flag = flags.get(exc.name)
    if flag is None:
        return str(exc)
    value = exc.value
    if isinstance(value, tuple | list):
        shown = " ".join(_number(float(v)) if isinstance(v, float) else str(v) for v in value)
    elif isinstance(value, float) and math.isfinite(value):
        shown = repr(value)
    else:
        shown = str(value)
    return f"{flag} must be {exc.allowed}, got {shown}"


def _check_outputs(args: argparse.Namespace) -> None:
    if getattr(args, "plot", None):
        check_output_path(args.plot, "--plot", PLOT_SUFFIXES)


def _finite(obj: object) -> bool:
    if isinstance(obj, float):
        return math.isfinite(obj)
    if isinstance(obj, dict):
        return all(_finite(v) for v in obj.values())
    if isinstance(obj, list | tuple):
        return all(_finite(v) for v in obj)
    return True


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 done, 1 no solution, 2 bad input or output path)."""
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:  # usage error (one line, status 2) or --help (0)
        return int(exc.code or 0)
    flags = _PERIOD_FLAGS if args.command == "period" else _STEP_FLAGS
    try:
        _check_outputs(args)
        if args.command == "codegen":
            out = run_codegen(args)
        else:
            out = _period(args) if args.command == "period" else _step(args)
    except InvalidParameterError as exc:
        print(f"error: {_flag_message(exc, flags)}", file=sys.stderr)
        return 2
    except PlanningError as exc:
        print(f"no solution: {exc}", file=sys.stderr)
        return 1
    if not _finite(out):  # cannot happen within the input ranges; never print NaN as a result
        print("no solution: the result is not finite", file=sys.stderr)
        return 1
    print(json.dumps(out, indent=2, allow_nan=False) if args.json else _summary(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
