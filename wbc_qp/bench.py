"""Benchmark of the whole-body controller per control tick (a scripted command, not a test).

Usage::

    python -m wbc_qp.bench [--ticks 2000] [--out wbc_qp_bench.json] [--solvers osqp daqp ...]
                           [--scenarios squat swing stress]

Kinematic scenarios on the bundled model (1 kHz, δt = dt = 1 ms, joints integrate q_ref, the
left sole fixed):

* ``squat`` — the squat of 4.2 in double support: CoM z = h0 + 2 cm sin(2πt/2 s), x, y held, both
  feet held (the pseudo-inverse keeps the right foot as a held "swing" task, as in the thesis);
* ``swing`` — single support on the left foot: CoM x, y follow a 1 cm, 1 Hz circle through the
  stabilizer-style velocity command of (4.12), z held, the right sole lifts 3 cm and moves 5 cm
  forward and back (1 Hz, with feed-forward velocity), torso upright;
* ``stress`` (not run by default) — issue 10's stress problem: from home, CoM target 0.3 m forward
  and 0.3 m down (out of reach), in double and single support, gain_time = 1 ms and 8 ms, every
  solver; rows report the worst position and velocity limit violation [rad, rad/s] against the
  model's limits and the fallbacks (``--ticks`` per run; 10^4 for the issue's figure).

Per method: median and 90th percentile of one :meth:`WholeBodyController.step` (kinematics, tasks,
solve, q_ref = q + δq) in µs; the per-tick tracking error ``max |J qdot - v| dt`` over the position
rows (CoM, second foot) [m] — how much of the commanded displacement one tick loses; the CoM
tracking error over the run [m]; the drift of the held/swing foot from its reference [m]; QP
fallbacks. If ``pin-pink`` is importable (extra ``compare``) pink runs the same squat with the
feet as equality constraints, on OSQP and DAQP.

Targets on the project's 2-core machine (issue 10): pseudo-inverse <= 40 µs, QP/daqp <= 60 µs,
QP/osqp <= 120 µs, each with a per-tick tracking error <= 1e-6 m.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .configuration import stance_fixed_configuration
from .controller import WbcParameters, WbcTargets, WholeBodyController
from .qp import available_solvers
from .robot import load_description

DT = 1e-3
TARGETS_US = {"pinv": 40.0, "qp/daqp": 60.0, "qp/osqp": 120.0}
#: Upper bound of --ticks: one run keeps one float per tick (8 bytes) and takes ~0.1-0.5 ms per tick
#: here, so 10^6 ticks is ~8 MB and a few minutes per row.
MAX_TICKS = 1_000_000


def bundled_description_path() -> Path:
    """The bundled legs' description file (``sim/robots/legs.toml``), located without importing
    ``sim`` (``find_spec`` of a top-level package runs none of its code)."""
    spec = importlib.util.find_spec("sim")
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError("the bundled robot description (package sim) is not installed")
    return Path(next(iter(spec.submodule_search_locations))) / "robots" / "legs.toml"


def bundled_frames() -> dict[str, Any]:
    """``sole_frames`` and ``base_frame`` of the bundled robot (its description), as keywords
    of :class:`~wbc_qp.WholeBodyController`."""
    desc = load_description(bundled_description_path())
    return {"sole_frames": desc.pin_sole_frames, "base_frame": desc.base_frame}


def load_model() -> tuple[pin.Model, np.ndarray, np.ndarray]:
    """The bundled model (from its robot description), its velocity limits and home posture."""
    desc = load_description(bundled_description_path())
    model = desc.build_pinocchio()
    names = [model.names[j] for j in range(2, model.njoints)]
    return model, np.array([desc.velocity_limits[n] for n in names]), desc.home_configuration(model)


Scenario = Callable[[int, WbcTargets, dict[str, np.ndarray]], None]


def squat_targets(k: int, t: WbcTargets, start: dict[str, np.ndarray]) -> None:
    """(4.4): CoM z sinusoid (A = 2 cm, T = 2 s), x, y at the start; feet where they stand."""
    t.com_position = start["com"] + np.array([0.0, 0.0, 0.02 * np.sin(np.pi * k * DT)])


def swing_targets(k: int, t: WbcTargets, start: dict[str, np.ndarray]) -> None:
    """Single support: CoM circle (1 cm, 1 Hz) by velocity command, right sole lift and stride."""
    w = 2.0 * np.pi
    s = k * DT
    ref = start["com"] + np.array([0.01 * np.sin(w * s), 0.01 * (1.0 - np.cos(w * s)), 0.0])
    dref = np.array([0.01 * w * np.cos(w * s), 0.01 * w * np.sin(w * s)])
    com = start["com_now"]
    t.com_position = ref
    t.com_xy_velocity = dref + np.array([150.0, 100.0]) * (ref[:2] - com[:2])
    lift = 0.5 * (1.0 - np.cos(w * s))
    t.right_foot_position = start["right"] + np.array([0.05 * np.sin(w * s), 0.0, 0.03 * lift])
    t.swing_velocity = np.array(
        [0.05 * w * np.cos(w * s), 0.0, 0.03 * 0.5 * w * np.sin(w * s), 0.0, 0.0, 0.0]
    )


SCENARIOS: dict[str, tuple[Scenario, str]] = {
    "squat": (squat_targets, "double"),
    "swing": (swing_targets, "left"),
}


def run_controller(
    model: pin.Model,
    vel: np.ndarray,
    q_home: np.ndarray,
    method: str,
    solver: str,
    native: bool,
    scenario: str,
    ticks: int,
) -> dict[str, Any]:
    """Run one method on one scenario; return timings and errors."""
    make_targets, support = SCENARIOS[scenario]
    params = WbcParameters(gain_time=DT, control_period=DT, solver=solver, native_solver=native)
    wbc = WholeBodyController(model, vel, params, method=method, **bundled_frames())
    cfg = wbc.config.update(q_home)
    t = WbcTargets.hold(cfg)
    start = {"com": cfg.com.copy(), "right": cfg.sole_position["right"].copy(), "com_now": cfg.com}
    sole = cfg.sole("left").copy()
    q = q_home.copy()
    times = np.empty(ticks)
    tick_err = com_err = foot_err = 0.0
    label = method
    for k in range(ticks):
        cfg.update(q)
        start["com_now"] = cfg.com.copy()
        make_targets(k, t, start)
        if k >= ticks // 10:  # after the start-up transient; references of this tick vs state
            com_err = max(com_err, float(np.abs(t.com_position - cfg.com).max()))
            foot_err = max(
                foot_err, float(np.abs(t.right_foot_position - cfg.sole_position["right"]).max())
            )
        t0 = time.perf_counter()
        out = wbc.step(q, support, t)
        times[k] = time.perf_counter() - t0
        label = out.method
        res = out.jacobian @ out.qdot - out.task_velocity
        tick_err = max(tick_err, float(np.abs(res[:6]).max()) * DT)
        q = stance_fixed_configuration(model, out.q_ref, "left", sole)
    us = times[ticks // 10 :] * 1e6  # skip warm-up ticks
    return {
        "scenario": scenario,
        "method": label if method != "qp" else f"qp/{wbc.qp.name}",
        "median_us": float(np.median(us)),
        "p90_us": float(np.percentile(us, 90)),
        "tick_error_m": tick_err,
        "com_error_m": com_err,
        "foot_error_m": foot_err,
        "fallbacks": wbc.stats.fallbacks,
        "ticks": ticks,
    }


def run_stress(
    model: pin.Model,
    vel: np.ndarray,
    q_home: np.ndarray,
    solver: str,
    native: bool,
    support: str,
    gain_time: float,
    ticks: int,
) -> dict[str, Any]:
    """Issue 10's stress problem; worst limit violations against the model's own limits."""
    params = WbcParameters(gain_time=gain_time, control_period=DT, solver=solver, native_solver=native)
    wbc = WholeBodyController(model, vel, params, **bundled_frames())
    cfg = wbc.config.update(q_home)
    t = WbcTargets.hold(cfg)
    t.com_position = t.com_position + np.array([0.3, 0.0, -0.3])
    sole = cfg.sole("left").copy()
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    q, prev = q_home.copy(), None
    pos = rate = -np.inf
    times = np.empty(ticks)
    for k in range(ticks):
        t0 = time.perf_counter()
        out = wbc.step(q, support, t)
        times[k] = time.perf_counter() - t0
        anchor = q[7:] if prev is None else prev
        pos = max(pos, float(np.max(np.r_[lo - out.q_ref, out.q_ref - hi])))
        rate = max(rate, float(np.max(np.abs(out.q_ref - anchor) / DT - vel)))
        prev = out.q_ref
        q = stance_fixed_configuration(model, out.q_ref, "left", sole)
    us = times[ticks // 10 :] * 1e6
    return {
        "scenario": f"stress/{support}/{gain_time * 1e3:g}ms",
        "method": f"qp/{wbc.qp.name}",
        "median_us": float(np.median(us)),
        "p90_us": float(np.percentile(us, 90)),
        "position_violation_rad": max(pos, 0.0),
        "velocity_violation_rad_s": max(rate, 0.0),
        "fallbacks": wbc.stats.fallbacks,
        "qp_failures": wbc.stats.qp_failures,
        "ticks": ticks,
    }


def format_stress(rows: list[dict[str, Any]]) -> str:
    """Plain-text table of the stress rows."""
    head = (
        f"{'scenario':<20} {'method':<22} {'median µs':>10} {'pos viol rad':>13} "
        f"{'vel viol rad/s':>15} {'fb':>3} {'fail':>4}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r['scenario']:<20} {r['method']:<22} {r['median_us']:>10.1f} "
            f"{r['position_violation_rad']:>13.1e} {r['velocity_violation_rad_s']:>15.1e} "
            f"{r['fallbacks']:>3d} {r['qp_failures']:>4d}"
        )
    return "\n".join(lines)


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same directory + os.replace."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def check_output_path(path: Path) -> str | None:
    """None if ``path`` can be written (atomically), else the reason."""
    if path.is_dir():
        return f"--out must be a file path, got the directory {str(path)!r}"
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        return f"--out directory {str(parent)!r} does not exist"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"--out directory {str(parent)!r} is not writable"
    return None


def run_pink(
    model: pin.Model, vel: np.ndarray, q_home: np.ndarray, solver: str, ticks: int
) -> dict[str, Any] | None:
    """Pink (if installed) on the squat: CoM + torso tasks, both feet as equality constraints."""
    try:
        import pink
        from pink.tasks import ComTask, FrameTask
    except ImportError:
        return None
    from .configuration import Configuration
    from .jacobians import StanceKinematics

    desc = load_description(bundled_description_path())
    base, soles = desc.base_frame, desc.pin_sole_frames
    m = model.copy()
    m.velocityLimit[6:] = vel
    data = m.createData()
    conf = pink.Configuration(m, data, q_home.copy())
    com_task = ComTask(cost=1.0, gain=75.0 * DT)
    torso = FrameTask(base, position_cost=0.0, orientation_cost=1.0, gain=55.0 * DT)
    feet = [
        FrameTask(soles[s], position_cost=1.0, orientation_cost=1.0, gain=140.0 * DT)
        for s in ("left", "right")
    ]
    torso.set_target(conf.get_transform_frame_to_world(base))
    for f, s in zip(feet, ("left", "right"), strict=True):
        f.set_target(conf.get_transform_frame_to_world(soles[s]))
    ours = Configuration(m, soles, base, q=q_home)
    kin = StanceKinematics(ours)
    c0 = ours.com.copy()
    right0 = ours.sole_position["right"].copy()
    sole = ours.sole("left").copy()
    q = q_home.copy()
    times = np.empty(ticks)
    tick_err = com_err = foot_err = 0.0
    for k in range(ticks):
        target = c0 + np.array([0.0, 0.0, 0.02 * np.sin(np.pi * k * DT)])
        ours.update(q)
        if k >= ticks // 10:
            com_err = max(com_err, float(np.abs(target - ours.com).max()))
            foot_err = max(foot_err, float(np.abs(ours.sole_position["right"] - right0).max()))
        t0 = time.perf_counter()
        conf.update(q)
        com_task.set_target(target)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # qpsolvers' dense-to-sparse conversion notice
            v = pink.solve_ik(
                conf, [com_task, torso], DT, solver=solver, constraints=feet, safety_break=False
            )
        q_ref = q[7:] + v[6:] * DT
        times[k] = time.perf_counter() - t0
        commanded = -com_task.gain * (ours.com - target)  # pink's CoM displacement command
        achieved = kin.compute("left").com @ v[6:] * DT
        tick_err = max(tick_err, float(np.abs(achieved - commanded).max()))
        q = stance_fixed_configuration(m, q_ref, "left", sole)
    us = times[ticks // 10 :] * 1e6
    return {
        "scenario": "squat",
        "method": f"pink/{solver}",
        "median_us": float(np.median(us)),
        "p90_us": float(np.percentile(us, 90)),
        "tick_error_m": tick_err,
        "com_error_m": com_err,
        "foot_error_m": foot_err,
        "fallbacks": 0,
        "ticks": ticks,
    }


def format_table(rows: list[dict[str, Any]]) -> str:
    """Plain-text table of the results."""
    head = (
        f"{'scenario':<8} {'method':<22} {'median µs':>10} {'p90 µs':>9} {'tick err m':>11} "
        f"{'CoM err m':>10} {'foot err m':>10} {'fb':>3}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r['scenario']:<8} {r['method']:<22} {r['median_us']:>10.1f} {r['p90_us']:>9.1f} "
            f"{r['tick_error_m']:>11.1e} {r['com_error_m']:>10.1e} {r['foot_error_m']:>10.1e} "
            f"{r['fallbacks']:>3d}"
        )
    return "\n".join(lines)


class _Parser(argparse.ArgumentParser):
    """argparse with the project's convention: exit 2 with one line on stderr, no usage dump."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def _ticks(text: str) -> int:
    try:
        value = int(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--ticks must be an integer, got {text!r}") from exc
    if not 20 <= value <= MAX_TICKS:
        raise argparse.ArgumentTypeError(f"--ticks must be in [20, {MAX_TICKS}] ticks, got {value}")
    return value


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m wbc_qp.bench``."""
    parser = _Parser(prog="python -m wbc_qp.bench", description=__doc__.split("\n")[0])
    parser.add_argument(
        "--ticks",
        type=_ticks,
        default=2000,
        help=f"control ticks per run, in [20, {MAX_TICKS}] (2000)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("wbc_qp_bench.json"),
        help="JSON output path, written atomically (checked before the run)",
    )
    parser.add_argument(
        "--solvers", nargs="+", default=["osqp", "daqp", "quadprog", "proxqp"], help="QP solvers to run"
    )
    parser.add_argument(
        "--scenarios",
        nargs="+",
        default=list(SCENARIOS),
        choices=[*SCENARIOS, "stress"],
        help="scenarios (default: squat swing; stress: issue 10's unreachable targets)",
    )
    args = parser.parse_args(argv)
    unknown = [s for s in args.solvers if s not in available_solvers()]
    if unknown:
        parser.error(f"--solvers must be among the installed {available_solvers()}, got {unknown}")
    reason = check_output_path(args.out)
    if reason:
        parser.error(reason)
    model, vel, q_home = load_model()
    runs: list[tuple[str, str, bool]] = [("pinv", "osqp", True), ("pinv_damped", "osqp", True)]
    for s in args.solvers:
        if s in ("osqp", "daqp"):
            runs += [("qp", s, True), ("qp", s, False)]
        else:
            runs.append(("qp", s, False))
    run_controller(model, vel, q_home, "qp", "osqp", True, "squat", 300)  # warm-up, discarded
    rows = []
    for scenario in (s for s in args.scenarios if s in SCENARIOS):
        for method, solver, native in runs:
            rows.append(run_controller(model, vel, q_home, method, solver, native, scenario, args.ticks))
    pink_note = "pin-pink not installed (pip install 'zmp-walk[compare]')"
    if "squat" in args.scenarios:
        for s in ("osqp", "daqp"):
            r = run_pink(model, vel, q_home, s, args.ticks) if s in available_solvers() else None
            if r is not None:
                rows.append(r)
                pink_note = "pink on the squat: CoM + torso tasks, feet as equality constraints"
    stress = []
    if "stress" in args.scenarios:
        for s in args.solvers:
            for support in ("double", "left"):
                for gain_time in (DT, 0.008):
                    native = s in ("osqp", "daqp")
                    stress.append(
                        run_stress(model, vel, q_home, s, native, support, gain_time, args.ticks)
                    )
    if rows:
        print(format_table(rows))
        print(pink_note)
    if stress:
        print(format_stress(stress))
    report = {
        "command": "python -m wbc_qp.bench " + " ".join(argv if argv is not None else sys.argv[1:]),
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "processor": platform.processor(),
        },
        "control_period_s": DT,
        "targets_us": TARGETS_US,
        "target_tick_error_m": 1e-6,
        "results": rows,
        "stress": stress,
        "note": pink_note,
    }
    write_atomic(args.out, json.dumps(report, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
