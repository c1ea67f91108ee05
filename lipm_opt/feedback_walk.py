"""A LIPM walk closed through :class:`lipm_opt.feedback.Replanner` (no robot): what continuous
replanning buys in the model itself, with every limit of :class:`SteppingLimits` in force.

The pendulum (2.9) is propagated exactly under the reference ZMP (the ideal ZMP tracking of a
perfect whole-body controller): on each polynomial piece p(s) the decoupled components (2.14)
follow x_u(s) = P_u(s) + (x_u(0) - P_u(0)) e^{ωs}, x_s(s) = P_s(s) + (x_s(0) - P_s(0)) e^{-ωs}
with P_u = p + p'/ω + p''/ω² + p'''/ω³ and P_s = p - p'/ω + p''/ω² - p'''/ω³.

Every step: single support, replanned every ``1 / rate`` s from the state (``rate`` None: once, at
the step's start, the thesis' per-step replan of 4.3.1.1), the swing foot following the last plan's
swing; at the planned touchdown the foot lands at the plan's landing and the double support of the
last plan runs (T_d = rT), then the next step starts on the landed foot. A push adds ``push_dv``
[m/s] to the CoM velocity at ``push_time``. The walk has fallen when |x_u - x_zmp| exceeds
``fall_distance`` (the capture point left the reach of the feet for good: it diverges
exponentially).

``python -m lipm_opt.feedback_walk [--steps N] [--max-push V] [--resolution DV] [--out FILE.json]``
scans pushes at mid single support of step 2 (every magnitude on the grid, not a bisection: the
outcome need not be monotone) in ±x and ±y for three replanning modes (once per step, 50 Hz with
the step time fixed, 50 Hz with the remaining time free) and prints the smallest push that fell
per direction and mode (the JSON also lists every outcome). Flags are checked before the scan
(one-line errors, exit status 2); the JSON is written atomically.
"""

from __future__ import annotations

import itertools
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .errors import InvalidParameterError, check_int, check_range
from .feedback import Replanner, SteppingLimits
from .io import CliParser, atomic_write_text, check_output_path
from .zmp import PiecewiseZmp

__all__ = ["LipmWalkResult", "main", "propagate", "push_scan", "simulate_walk"]


def propagate(zmp: PiecewiseZmp, omega: float, t0: float, t1: float, state: np.ndarray) -> np.ndarray:
    """Exact LIPM state (x, y, ẋ, ẏ) at t1 from ``state`` at t0 under ``zmp`` (module docstring)."""
    pos, vel = state[:2].astype(float), state[2:].astype(float)
    xu = pos + vel / omega
    xs = pos - vel / omega
    cuts = [t0, *[k for k in zmp.knots if t0 < k < t1], t1]
    w = omega
    for a, b in itertools.pairwise(cuts):
        mid = 0.5 * (a + b)  # the piece of [a, b]: derivatives from its interior, Taylor-shifted
        d = [zmp.evaluate(mid, k)[0] for k in range(4)]
        h0, h1 = a - mid, b - mid

        def at(h: float, d: list = d) -> list[np.ndarray]:
            p = d[0] + h * d[1] + 0.5 * h * h * d[2] + h**3 / 6.0 * d[3]
            p1 = d[1] + h * d[2] + 0.5 * h * h * d[3]
            p2 = d[2] + h * d[3]
            return [p, p1, p2, d[3]]

        pa, pb = at(h0), at(h1)
        pu_a = pa[0] + pa[1] / w + pa[2] / w**2 + pa[3] / w**3
        pu_b = pb[0] + pb[1] / w + pb[2] / w**2 + pb[3] / w**3
        ps_a = pa[0] - pa[1] / w + pa[2] / w**2 - pa[3] / w**3
        ps_b = pb[0] - pb[1] / w + pb[2] / w**2 - pb[3] / w**3
        dt = b - a
        xu = pu_b + (xu - pu_a) * math.exp(w * dt)
        xs = ps_b + (xs - ps_a) * math.exp(-w * dt)
    return np.concatenate([0.5 * (xu + xs), 0.5 * w * (xu - xs)])


@dataclass
class LipmWalkResult:
    """Outcome of :func:`simulate_walk`."""

    fell: bool
    """The capture point went ``fall_distance`` away from the ZMP."""
    fall_time: float
    """When it did [s] (nan if it did not)."""
    steps: int
    """Steps that landed."""
    landings: list[tuple[float, float]] = field(default_factory=list)
    """Landing points [m]."""
    periods: list[float] = field(default_factory=list)
    """Period of every landed step (single + double support) [s]."""
    replans: int = 0
    infeasible: int = 0
    """Replans that reported ``feasible`` False (the least-violation plan was used)."""


def simulate_walk(
    replanner: Replanner,
    steps: int,
    *,
    rate: float | None = 50.0,
    free_time: bool = False,
    push_dv: tuple[float, float] = (0.0, 0.0),
    push_step: int = 2,
    push_phase: float = 0.5,
    fall_distance: float = 0.5,
    start: tuple[np.ndarray, np.ndarray] | None = None,
) -> LipmWalkResult:
    """Walk ``steps`` steps of the replanner's gait from a steady start (module docstring).

    ``rate`` [Hz] in [1, 1000] or None; the push at ``push_phase`` in [0, 1) of the single support
    of step ``push_step`` (>= 0); ``fall_distance`` [m] > 0. ``start`` (CoM (x, y), velocity) at
    the first step's start with the left foot in stance at (0.1, 0.1) and the right at (-0.1, -0.1)
    defaults to the bounded state of the gait's nominal walk there (the thesis policy's plan).
    """
    if not isinstance(replanner, Replanner):
        raise InvalidParameterError("replanner", "a lipm_opt.feedback.Replanner", replanner)
    n_steps = check_int("steps", steps, 1, 1000)
    dt = None if rate is None else 1.0 / check_range("rate", rate, 1.0, 1000.0, unit="Hz")
    phase = check_range("push_phase", push_phase, 0.0, 1.0, high_open=True)
    check_int("push_step", push_step, 0)
    fall = check_range("fall_distance", fall_distance, 0.0, 100.0, low_open=True, unit="m")
    gait = replanner.gait
    w = gait.omega
    t_ss, t_ds = replanner.t_ss, replanner.t_ds
    stance, side = np.array([0.1, 0.1]), "left"
    swing = np.array([-0.1, -0.1, 0.0])
    if start is None:
        from .replan import GaitParameters, plan_step

        kw = {k: getattr(gait, k) for k in ("period", "double_support_ratio", "single_support_length",
              "com_height", "gravity", "step_length", "step_width", "n_preview")}  # fmt: skip
        nominal = plan_step(
            GaitParameters(**kw, velocity_policy="thesis"),
            (0.0, 0.05),
            (0.0, 0.0),
            stance,
            side,
            swing,
            0.0,
        )
        p, v, _ = nominal.com(0.0)
        state = np.concatenate([p[0], v[0]])
    else:
        state = np.concatenate([np.asarray(start[0], float), np.asarray(start[1], float)])
    out = LipmWalkResult(False, math.nan, 0)
    t = 0.0
    zmp_now = stance.copy()
    for k in range(n_steps):
        t_step = t
        elapsed = 0.0
        swing_v = np.zeros(3)
        swing_a = np.zeros(3)
        plan = None
        push_at = t_step + phase * t_ss if k == push_step else math.inf
        while True:
            remaining = t_ss - elapsed if plan is None else plan.touchdown - t
            if plan is None or dt is not None:
                plan = replanner.replan(
                    t, state[:2], state[2:], zmp_now, stance, side, max(remaining, 1e-3), elapsed,
                    swing, swing_v, swing_a, free_time=free_time,
                )  # fmt: skip
                out.replans += 1
                out.infeasible += not plan.feasible
            t_next = plan.touchdown if dt is None else min(t + dt, plan.touchdown)
            if t < push_at <= t_next:
                t_next = push_at
            state = propagate(plan.zmp_trajectory, w, t, t_next, state)
            if t_next == push_at:
                state[2:] += np.asarray(push_dv, dtype=float)
                push_at = math.inf
            p, v, a = plan.swing(t_next)
            swing, swing_v, swing_a = p[0], v[0], a[0]
            elapsed += t_next - t
            t = t_next
            zmp_now = plan.zmp(t)[0]
            if np.abs(state[:2] + state[2:] / w - zmp_now).max() > fall:
                out.fell, out.fall_time = True, t
                return out
            if t >= plan.touchdown - 1e-12:
                break
        # Touchdown: the double support of the last plan, then the next step on the landed foot.
        landing = plan.landing.copy()
        state = propagate(plan.zmp_trajectory, w, t, t + t_ds, state)
        t += t_ds
        out.steps += 1
        out.landings.append((float(landing[0]), float(landing[1])))
        out.periods.append(t - t_step)
        zmp_now = plan.zmp(t)[0]
        if np.abs(state[:2] + state[2:] / w - zmp_now).max() > fall:
            out.fell, out.fall_time = True, t
            return out
        swing = np.array([stance[0], stance[1], 0.0])
        stance, side = landing, ("right" if side == "left" else "left")
    return out


MODES = {
    "per-step replan (4.3.1.1)": {"rate": None},
    "50 Hz, step time fixed": {"rate": 50.0},
    "50 Hz, remaining time free": {"rate": 50.0, "free_time": True},
}
DIRECTIONS = {"+x": (1.0, 0.0), "-x": (-1.0, 0.0), "+y": (0.0, 1.0), "-y": (0.0, -1.0)}


def push_scan(
    steps: int = 6,
    max_push: float = 1.0,
    resolution: float = 0.1,
    gait: object = None,
    limits: SteppingLimits | None = None,
) -> dict[str, object]:
    """Every push magnitude in (0, max_push] [m/s] on a ``resolution`` grid, per direction and
    mode (module docstring), on ``gait`` (default T = 0.8 s, r = 0.2) within ``limits`` (default
    :class:`SteppingLimits`).

    Returns {"outcomes": mode -> direction -> [(dv, survived)], "smallest_fall": mode ->
    direction -> dv or None (none fell)}.
    """
    from .replan import GaitParameters

    g = (
        gait
        if gait is not None
        else GaitParameters(n_preview=3, period=0.8, double_support_ratio=0.2, step_width=0.2)
    )
    rp = Replanner(g, limits if limits is not None else SteppingLimits())  # type: ignore[arg-type]
    mags = np.round(np.arange(1, round(max_push / resolution) + 1) * resolution, 10)
    outcomes: dict[str, dict[str, list[tuple[float, bool]]]] = {}
    smallest: dict[str, dict[str, float | None]] = {}
    for mode, kw in MODES.items():
        outcomes[mode], smallest[mode] = {}, {}
        for name, (ux, uy) in DIRECTIONS.items():
            runs = []
            for m in mags:
                res = simulate_walk(rp, steps, push_dv=(ux * m, uy * m), **kw)  # type: ignore[arg-type]
                runs.append((float(m), not res.fell))
            outcomes[mode][name] = runs
            falls = [m for m, ok in runs if not ok]
            smallest[mode][name] = falls[0] if falls else None
    return {"steps": steps, "resolution": resolution, "max_push": max_push, "outcomes": outcomes,
            "smallest_fall": smallest}  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point (module docstring)."""
    p = CliParser(prog="python -m lipm_opt.feedback_walk", description="LIPM push capture scan")
    p.add_argument("--steps", type=int, default=6, help="steps per walk, in [3, 50]")
    p.add_argument("--max-push", type=float, default=1.0, help="largest push [m/s], in (0, 5]")
    p.add_argument("--resolution", type=float, default=0.1, help="push grid [m/s], in [0.01, 1]")
    p.add_argument("--out", default=None, help="JSON output file (.json; checked before the scan)")
    try:
        args = p.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        check_int("--steps", args.steps, 3, 50)
        check_range("--max-push", args.max_push, 0.0, 5.0, low_open=True, unit="m/s")
        check_range("--resolution", args.resolution, 0.01, 1.0, unit="m/s")
        out = None if args.out is None else check_output_path(args.out, "--out", (".json",))
    except InvalidParameterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    result = push_scan(args.steps, args.max_push, args.resolution)
    smallest = result["smallest_fall"]
    assert isinstance(smallest, dict)
    head = f"{'mode':<28}" + "".join(f"{d:>8}" for d in DIRECTIONS)
    print("smallest push that fell [m/s] (mid single support, step 2; '-' none up to --max-push)")
    print(head)
    print("-" * len(head))
    for mode, row in smallest.items():
        cells = "".join(f"{'-' if v is None else f'{v:g}':>8}" for v in row.values())
        print(f"{mode:<28}{cells}")
    if out is not None:
        atomic_write_text(out, json.dumps(result, indent=2, allow_nan=False))
        print(f"written {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
