"""Constrained step planning: reach bounds, a nominal step, and the least violation when unreachable.

The thesis notes (end of 2.2.3.1) that with more ZMP design parameters the boundedness condition
becomes underdetermined. A real leg also cannot take every step the linear solve (2.33) returns.
This module plans case II steps (figure 2.10) in x and y jointly with

* bounds on the sagittal step Δx_i, on the lateral step magnitude |Δy_i| (the sign is fixed by
  the stance side: the ZMP moves toward the swing foot) and on the period T,
* a nominal (Δx, |Δy|, T) to stay close to (weighted least squares),
* exact boundedness x_u*(0) = x_c(0) + ẋ_c(0)/ω (2.33) in both axes when it is reachable, and
  otherwise the smallest violation, reported.

Fixed period: per axis a QP min Σ w (Δ_i - Δ_nom)² s.t. b·Δ = c, lo <= Δ <= hi (b from the
symbolic affine map), solved exactly through its one-dimensional dual (:func:`axis_qp`); with one
shared Δ for all steps it reduces to Δ = (c - a)/b if inside the bounds, else the nearest bound.
Free period: IPOPT (``casadi.nlpsol``) on the elastic problem

min  Σ w (z - z_nom)² + ρ Σ (s⁺ + s⁻)   s.t.  (x_u*(z) - target)/β = s⁺ - s⁻,  s >= 0,  bounds,

(an exact L1 penalty: the slacks vanish when the target is reachable), then the step lengths are
polished at the returned T with the exact fixed-period QP.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .boundedness import xu_star
from .com import BoundedCom
from .errors import (
    ConstrainedSolveError,
    InvalidParameterError,
    check_finite,
    check_int,
    check_range,
    check_side,
    check_vector,
)
from .lipm import Lipm
from .step_length import case2_model
from .zmp import PiecewiseZmp, case2_pieces

__all__ = ["AxisQpResult", "ConstrainedSolution", "axis_qp", "solve_constrained"]

_RHO = 100.0  # L1 penalty on the normalised boundedness violation (step-length units)


@dataclass(frozen=True)
class AxisQpResult:
    """Solution of :func:`axis_qp`."""

    x: np.ndarray
    """(k,) optimal variables."""
    residual: float
    """b·x - c at the solution (0 when feasible)."""
    feasible: bool
    multiplier: float
    """λ of the equality in the Lagrangian Σ w (x - x_nom)² - λ (b·x - c) (0 if infeasible)."""


def axis_qp(
    b: np.ndarray,
    c: float,
    nominal: np.ndarray,
    weights: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> AxisQpResult:
    """Exact solution of min Σ w_i (x_i - x_nom,i)² s.t. b·x = c, lower <= x <= upper.

    Stationarity gives x_i(λ) = clip(x_nom,i + λ b_i / (2 w_i), lower_i, upper_i); h(λ) = b·x(λ) is
    continuous, nondecreasing and piecewise linear, so the λ with h(λ) = c is found exactly between
    two sorted breakpoints. If c is outside [min, max] of b·x over the box, the box vertex with the
    least |b·x - c| is returned (``feasible`` False), the remaining freedom used to stay at the
    clipped nominal.
    """
    b = np.asarray(b, dtype=float)
    nom = np.asarray(nominal, dtype=float)
    w = np.asarray(weights, dtype=float)
    lo = np.asarray(lower, dtype=float)
    hi = np.asarray(upper, dtype=float)
    active = b != 0.0
    x_min = np.where(b > 0, lo, hi)
    x_max = np.where(b > 0, hi, lo)
    h_min, h_max = float(b @ x_min), float(b @ x_max)
    if c < h_min or c > h_max or not np.any(active):
        x = np.clip(nom, lo, hi)
        if np.any(active):
            x = np.where(active, x_min if c < h_min else x_max, x)
        return AxisQpResult(x, float(b @ x - c), False, 0.0)
    scale = np.where(active, b / (2.0 * w), 0.0)

    def x_of(lam: float) -> np.ndarray:
        return np.clip(nom + lam * scale, lo, hi)

    with np.errstate(divide="ignore", invalid="ignore"):
        bp = np.concatenate([(lo - nom)[active] / scale[active], (hi - nom)[active] / scale[active]])
    bp = np.sort(bp[np.isfinite(bp)])
    if bp.size == 0:
        bp = np.zeros(1)
    h = np.array([b @ x_of(lam) for lam in bp])
    k = int(np.searchsorted(h, c))
    if k == 0 or k >= bp.size:
        # Beyond the outermost breakpoint h is linear; its slope comes from the variables that stay
        # unclipped there (an infinite bound on their moving side).
        end = 0 if k == 0 else bp.size - 1
        towards_plus = k != 0
        moving_up = (scale > 0) == towards_plus
        free = active & np.where(moving_up, np.isinf(hi), np.isinf(lo))
        slope = float(b[free] @ scale[free])
        lam = bp[end] + ((c - h[end]) / slope if slope != 0.0 else 0.0)
    elif h[k] == h[k - 1]:
        lam = bp[k]
    else:
        lam = bp[k - 1] + (c - h[k - 1]) * (bp[k] - bp[k - 1]) / (h[k] - h[k - 1])
    x = x_of(float(lam))
    return AxisQpResult(x, float(b @ x - c), True, float(lam))


@functools.lru_cache(maxsize=16)
def _nlp(n_steps: int, per_step: bool) -> tuple[ca.Function, int]:
    """IPOPT solver of the free-period elastic problem, built once per (n_steps, per_step)."""
    k = n_steps if per_step else 1
    period = ca.SX.sym("T")
    dx = ca.SX.sym("dx", k)
    my = ca.SX.sym("my", k)
    slack = ca.SX.sym("s", 4)
    z = ca.vertcat(period, dx, my, slack)
    p = ca.SX.sym("p", 17)
    (r, omega, p0x, p0y, dsx, dsy, tx, ty, nom_dx, nom_my, nom_t, w_dx, w_my, w_t, sign, sc_x, sc_y) = (
        ca.vertsplit(p)
    )
    t_ss, t_ds = (1 - r) * period, r * period
    signs = [sign * (-1.0) ** i for i in range(n_steps)]

    def xu_axis(p0: ca.SX, ds: list[ca.SX], delta: list[ca.SX]) -> ca.SX:
        ends_ss, ends = [], []
        pos = p0
        for i in range(n_steps):
            ends_ss.append(pos + ds[i])
            pos = ends_ss[-1] + delta[i]
            ends.append(pos)
        return xu_star(case2_pieces([t_ss] * n_steps, [t_ds] * n_steps, p0, ends_ss, ends), omega)

    pick = (lambda v, i: v[i]) if per_step else (lambda v, i: v[0])
    xu_x = xu_axis(p0x, [dsx] * n_steps, [pick(dx, i) for i in range(n_steps)])
    xu_y = xu_axis(p0y, [s * dsy for s in signs], [signs[i] * pick(my, i) for i in range(n_steps)])
    g = ca.vertcat((xu_x - tx) / sc_x - slack[0] + slack[1], (xu_y - ty) / sc_y - slack[2] + slack[3])
    f = (
        w_dx * ca.sumsqr(dx - nom_dx)
        + w_my * ca.sumsqr(my - nom_my)
        + w_t * (period - nom_t) ** 2
        + _RHO * ca.sum1(slack)
    )
    opts = {
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.tol": 1e-12,
        "ipopt.bound_relax_factor": 0.0,
        "ipopt.max_iter": 200,
    }
    return ca.nlpsol(
        f"lipm_constrained_{n_steps}_{int(per_step)}", "ipopt", {"x": z, "p": p, "f": f, "g": g}, opts
    ), k


@dataclass(frozen=True)
class ConstrainedSolution:
    """Result of :func:`solve_constrained`. Times are absolute (the plan starts at ``t0``)."""

    period: float
    """Step period T [s]."""
    shifts: np.ndarray
    """(n, 2) signed double-support shifts (Δx_i, Δy_i) of every step [m]."""
    footholds: np.ndarray
    """(n, 2) ZMP at the end of every step (landing points) [m]."""
    target: np.ndarray
    """(2,) x_c(0) + ẋ_c(0)/ω in x and y [m]."""
    violation: np.ndarray
    """(2,) x_u*(0) of the plan minus the target [m]; zero when feasible."""
    feasible: bool
    """True when the boundedness condition holds exactly within the bounds."""
    method: str
    """"qp" (fixed period) or "ipopt" (free period)."""
    solver_status: str
    iterations: int
    t0: float
    zmp_trajectory: PiecewiseZmp
    com_trajectory: BoundedCom

    @property
    def step_length(self) -> tuple[float, float]:
        """(Δx, Δy) of the first step [m]."""
        return float(self.shifts[0, 0]), float(self.shifts[0, 1])

    def zmp(self, t: object, der: int = 0) -> np.ndarray:
        """ZMP [m] at absolute times t, (N, 2)."""
        return self.zmp_trajectory.evaluate(t, der)

    def com(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_c, ẋ_c, ẍ_c) at absolute times t, each (N, 2). Starts at com_pos; its initial velocity
        is the measured one when feasible, otherwise ω (x_u*(0) - x_c(0))."""
        return self.com_trajectory.evaluate(t)


def _bounds(name: str, value: tuple[float, float] | None, low: float) -> tuple[float, float]:
    if value is None:
        return (-math.inf, math.inf) if low == -math.inf else (low, math.inf)
    if len(value) != 2:
        raise InvalidParameterError(name, "a pair (lower, upper) with lower <= upper", value)
    lo = check_range(f"{name}[0]", value[0], low, math.inf)
    hi = check_range(f"{name}[1]", value[1], lo, math.inf)
    return lo, hi


def solve_constrained(
    lip: Lipm,
    *,
    period: float,
    double_support_ratio: float,
    single_support_length: float,
    n_steps: int,
    com_pos: object,
    com_vel: object,
    zmp0: object,
    stance_side: str = "left",
    lateral_single_support_length: float = 0.0,
    step_length_bounds: tuple[float, float] | None = None,
    step_width_bounds: tuple[float, float] | None = None,
    period_bounds: tuple[float, float] | None = None,
    nominal: tuple[float, float, float] | None = None,
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0),
    per_step: bool = False,
    feasibility_tol: float = 1e-9,
    t0: float = 0.0,
) -> ConstrainedSolution:
    """Plan n case II steps in x and y under reach bounds, close to a nominal step.

    Parameters
    ----------
    lip:
        The pendulum.
    period, double_support_ratio, single_support_length:
        Gait T [s] (the start point and nominal when ``period_bounds`` is given), r in (0, 1), d_ss [m].
    n_steps:
        Number of planned steps n >= 1.
    com_pos, com_vel, zmp0:
        (x, y) CoM position [m], velocity [m/s] and initial ZMP (stance foot) [m].
    stance_side:
        ``"left"`` or ``"right"``: the foot on the ground during the first step; the first lateral
        shift is toward the other foot (negative y with the left foot in stance).
    lateral_single_support_length:
        Lateral ZMP travel in single support [m], positive toward the swing side (alternating).
    step_length_bounds:
        (lower, upper) on every Δx_i [m] (default unbounded).
    step_width_bounds:
        (lower, upper) on every |Δy_i| [m], lower >= 0 (default [0, inf)).
    period_bounds:
        (lower, upper) on T [s]; None keeps T fixed (exact QP, no iteration). Given: IPOPT.
    nominal:
        (Δx, |Δy|, T) to stay close to [m, m, s]; default: the unbounded equal-step solution (2.33)
        at T = ``period``. It only matters when the problem is underdetermined (``per_step`` or a
        free T).
    weights:
        (w_Δx, w_Δy, w_T) >= 0 of the squared deviations from the nominal (w_Δx, w_Δy > 0).
    per_step:
        False: one Δx and one |Δy| shared by all steps (the thesis layout). True: one per step.
    feasibility_tol:
        |x_u*(0) - target| [m] up to which the plan counts as feasible (the fixed-period QP is
        exact to rounding; IPOPT's period carries its own tolerance).
    t0:
        Absolute start time [s].
    """
    if not isinstance(lip, Lipm):
        raise InvalidParameterError("lip", "a lipm_opt.Lipm", lip)
    n = check_int("n_steps", n_steps, 1)
    t_nom = check_range("period", period, 0.0, math.inf, low_open=True, unit="s")
    r = check_range(
        "double_support_ratio", double_support_ratio, 0.0, 1.0, low_open=True, high_open=True
    )
    dsx = check_finite("single_support_length", single_support_length)
    dsy = check_finite("lateral_single_support_length", lateral_single_support_length)
    pos = check_vector("com_pos", com_pos, 2)
    vel = check_vector("com_vel", com_vel, 2)
    p0 = check_vector("zmp0", zmp0, 2)
    sign = float(check_side("stance_side", stance_side))
    t0 = check_finite("t0", t0)
    bx = _bounds("step_length_bounds", step_length_bounds, -math.inf)
    by = _bounds("step_width_bounds", step_width_bounds, 0.0)
    if len(weights) != 3:
        raise InvalidParameterError("weights", "three non-negative numbers (w_dx, w_dy, w_T)", weights)
    w_dx = check_range("weights[0]", weights[0], 0.0, math.inf, low_open=True)
    w_my = check_range("weights[1]", weights[1], 0.0, math.inf, low_open=True)
    w_t = check_range("weights[2]", weights[2], 0.0, math.inf)
    omega = lip.omega
    target = pos + vel / omega
    if nominal is None:
        base = case2_model(n, t_nom, r, omega)
        ux, uy = base.reductions["uniform"].xu_coeffs, base.reductions["alternating"].xu_coeffs
        nx = (target[0] - ux[0] * p0[0] - ux[1] * dsx) / ux[2]
        ny = (target[1] - uy[0] * p0[1] - uy[1] * sign * dsy) / uy[2]
        nominal = (nx, abs(ny), t_nom)
    if len(nominal) != 3:
        raise InvalidParameterError("nominal", "three numbers (dx [m], |dy| [m], T [s])", nominal)
    nom_dx = check_finite("nominal[0]", nominal[0])
    nom_my = check_finite("nominal[1]", nominal[1])
    nom_t = check_range("nominal[2]", nominal[2], 0.0, math.inf, low_open=True, unit="s")
    per_step = bool(per_step)
    feas_tol = check_range("feasibility_tol", feasibility_tol, 0.0, math.inf, unit="m")

    status, iterations, method = "exact", 0, "qp"
    if period_bounds is not None:
        tb = _bounds("period_bounds", period_bounds, 0.0)
        if tb[0] <= 0.0:
            raise InvalidParameterError("period_bounds[0]", "a finite number in (0, upper] s", tb[0])
        if not math.isfinite(tb[1]):
            raise InvalidParameterError("period_bounds[1]", "a finite number in [lower, inf) s", tb[1])
        t_start = min(max(t_nom, tb[0]), tb[1])
        ref = case2_model(n, t_start, r, omega)
        sc_x = abs(float(ref.reductions["uniform"].xu_coeffs[2])) or 1.0
        sc_y = abs(float(ref.reductions["alternating"].xu_coeffs[2])) or 1.0
        solver, k = _nlp(n, per_step)
        x0 = np.concatenate(
            [
                [t_start],
                np.full(k, np.clip(nom_dx, *bx)),
                np.full(k, np.clip(nom_my, *by)),
                np.full(4, 1e-3),
            ]
        )
        lbx = np.concatenate([[tb[0]], np.full(k, bx[0]), np.full(k, by[0]), np.zeros(4)])
        ubx = np.concatenate([[tb[1]], np.full(k, bx[1]), np.full(k, by[1]), np.full(4, np.inf)])
        params = [r, omega, p0[0], p0[1], dsx, dsy, target[0], target[1], nom_dx, nom_my, nom_t]
        params += [w_dx, w_my, w_t, sign, sc_x, sc_y]
        sol = solver(x0=x0, p=params, lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        iterations = int(stats.get("iter_count", -1))
        if status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
            raise ConstrainedSolveError(status, iterations, x0.tolist(), "free-period constrained step")
        t_sol = float(np.clip(float(sol["x"][0]), tb[0], tb[1]))
        method = "ipopt"
    else:
        t_sol = t_nom

    model = case2_model(n, t_sol, r, omega)
    grad = model.xu_grad  # over (p0, ds_1..n, delta_1..n)
    alt = (-1.0) ** np.arange(n)
    signs_y = sign * alt
    ds_x = np.full(n, dsx)
    ds_y = signs_y * dsy
    c_x = target[0] - grad[0] * p0[0] - grad[1 : 1 + n] @ ds_x
    c_y = target[1] - grad[0] * p0[1] - grad[1 : 1 + n] @ ds_y
    b = grad[1 + n :]
    if per_step:
        qx = axis_qp(b, c_x, np.full(n, nom_dx), np.full(n, w_dx), np.full(n, bx[0]), np.full(n, bx[1]))
        qy = axis_qp(
            b * signs_y, c_y, np.full(n, nom_my), np.full(n, w_my), np.full(n, by[0]), np.full(n, by[1])
        )
        dx_all, my_all = qx.x, qy.x
    else:
        qx = axis_qp(np.array([b.sum()]), c_x, [nom_dx], [w_dx], [bx[0]], [bx[1]])
        qy = axis_qp(np.array([b @ signs_y]), c_y, [nom_my], [w_my], [by[0]], [by[1]])
        dx_all, my_all = np.full(n, qx.x[0]), np.full(n, qy.x[0])
    dy_all = signs_y * my_all
    theta = np.zeros((model.n_theta, 2))
    theta[0] = p0
    theta[1 : 1 + n, 0] = ds_x
    theta[1 : 1 + n, 1] = ds_y
    theta[1 + n :, 0] = dx_all
    theta[1 + n :, 1] = dy_all
    xu_plan = grad @ theta
    violation = xu_plan - target
    stable0 = 2.0 * pos - xu_plan  # the plan starts at the measured position
    zmp, com = model.trajectories_theta(t0, stable0, theta)
    shifts = np.column_stack([dx_all, dy_all])
    footholds = p0 + np.cumsum(np.column_stack([ds_x, ds_y]) + shifts, axis=0)
    return ConstrainedSolution(
        period=t_sol,
        shifts=shifts,
        footholds=footholds,
        target=target,
        violation=violation,
        feasible=bool(np.all(np.abs(violation) <= feas_tol)),
        method=method,
        solver_status=status,
        iterations=iterations,
        t0=t0,
        zmp_trajectory=zmp,
        com_trajectory=com,
    )
