"""Case I (2.2.3.1): the step period T that makes the CoM bounded at a given walking speed.

With d = vT (2.24), T_d = rT and the cubic/linear ZMP (2.25 to 2.28), the boundedness condition
(2.31)

x_u*(0, x_zmp(t, T)) = x_c(0) + ẋ_c(0) / ω

is nonlinear in T. x_u*(0, T) is a CasADi expression (built once per number of steps through the
integral modules 2.30, :mod:`lipm_opt.boundedness`), and so are its first and second derivatives.
All roots in the search range are found by a scan on a geometric grid (one mapped CasADi call),
then safeguarded Newton steps with the CasADi derivative inside each bracket; an extremum between
two grid points (the derivative changes sign) is located the same way on the derivative, so two
close roots or a tangent root are not missed. The feasible period is the smallest root inside
[T_min, T_max] (the thesis keeps the root below about 2 s, figure 2.8).

Only roots are returned: the residual of (2.31) is evaluated at each candidate and a candidate
whose |residual| exceeds 1e-9 (1 + |target|) m is dropped and counted
(``PeriodSolution.rejected``). The search range has a physical floor of 10 ms
(:data:`lipm_opt.errors.SEARCH_RANGE`): below it the terms of x_u*(0, T) cancel and the scan saw
about 15 spurious sign changes near T = 0 (``--search 1e-6 20`` returned T = 1.0e-6 s with a
residual of -0.245 m).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ._fast import BufferedFunction
from .boundedness import xu_star
from .com import BoundedCom
from .errors import (
    MAX_LENGTH,
    MAX_POSITION,
    MAX_STEPS,
    MAX_VELOCITY,
    SEARCH_RANGE,
    InvalidParameterError,
    NoFeasibleRootError,
    NoRootError,
    PlanningError,
    check_int,
    check_range,
)
from .lipm import Lipm
from .zmp import PiecewiseZmp, case1_pieces

__all__ = ["PeriodSolution", "case1_functions", "solve_period"]

_N_PARAMS = 6  # v, r, d_s, omega, zmp0, zmp_vel0


@dataclass(frozen=True)
class Case1Functions:
    """Cached CasADi Functions of case I for one number of steps."""

    xu: ca.Function
    """(T, p) -> (x_u*(0), d x_u*/dT, d² x_u*/dT²), p = (v, r, d_s, ω, x_zmp(0), ẋ_zmp(0))."""
    layout: ca.Function
    """(T, p) -> (durations (2n,), coefficients (4, 2n), final ZMP)."""
    scalar: BufferedFunction
    grid: BufferedFunction
    n_grid: int


@functools.lru_cache(maxsize=32)
def case1_functions(n_steps: int, n_grid: int = 240) -> Case1Functions:
    """Build (once per ``n_steps`` and grid size) the symbolic case I functions."""
    period = ca.SX.sym("T")
    p = ca.SX.sym("p", _N_PARAMS)
    pieces = case1_pieces(n_steps, period, p[1], p[0], p[2], p[4], p[5])
    xu = xu_star(pieces, p[3])
    dxu = ca.jacobian(xu, period)
    d2xu = ca.jacobian(dxu, period)
    opts = {"cse": True}
    f = ca.Function(
        "case1_xu_star", [period, p], [xu, dxu, d2xu], ["T", "p"], ["xu", "dxu", "d2xu"], opts
    )
    f_scan = ca.Function("case1_scan", [period, p], [xu, dxu], ["T", "p"], ["xu", "dxu"], opts)
    layout = ca.Function(
        "case1_layout",
        [period, p],
        [ca.vertcat(*pieces.durations), ca.horzcat(*pieces.coeffs), pieces.final],
        ["T", "p"],
        ["durations", "coeffs", "final"],
    )
    grid = f_scan.map(n_grid, [False, True], [False, False])
    return Case1Functions(f, layout, BufferedFunction(f), BufferedFunction(grid), n_grid)


def _safe_newton(
    fun: Callable[[float], tuple[float, float]],
    lo: float,
    hi: float,
    f_lo: float,
    f_hi: float,
    tol: float,
    max_iter: int = 100,
) -> float:
    """Root of fun in [lo, hi], f_lo * f_hi <= 0: Newton steps, bisection when they leave the bracket."""
    if f_lo == 0.0:
        return lo
    if f_hi == 0.0:
        return hi
    x = lo - f_lo * (hi - lo) / (f_hi - f_lo)  # secant start
    for _ in range(max_iter):
        fx, dfx = fun(x)
        if abs(fx) <= tol:
            return x
        if (fx < 0.0) == (f_lo < 0.0):
            lo, f_lo = x, fx
        else:
            hi, f_hi = x, fx
        if hi - lo <= 1e-15 * max(1.0, abs(x)):
            return x
        step = x - fx / dfx if dfx != 0.0 else math.nan
        x = step if lo < step < hi else 0.5 * (lo + hi)
    return x


@dataclass(frozen=True)
class PeriodSolution:
    """Result of :func:`solve_period`. Times are absolute (the plan starts at ``t0``)."""

    roots: tuple[float, ...]
    """All roots T [s] of (2.31) in the search range, ascending."""
    period: float
    """The feasible root: the smallest one in [period_min, period_max] [s]."""
    step_length: float
    """d = v T [m] (2.24)."""
    double_support_time: float
    """T_d = r T [s]."""
    target: float
    """x_c(0) + ẋ_c(0)/ω, the value x_u*(0) must take [m]."""
    residuals: tuple[float, ...]
    """x_u*(0, T) - target at each root [m] (each |.| <= 1e-9 (1 + |target|))."""
    rejected: int
    """Candidates (scan brackets) dropped because their residual failed that check."""
    t0: float
    """Start time [s]."""
    zmp_trajectory: PiecewiseZmp
    com_trajectory: BoundedCom
    _curve: Callable[[np.ndarray], np.ndarray]

    def zmp(self, t: object, der: int = 0) -> np.ndarray:
        """ZMP [m] (or its der-th derivative) at absolute times t, same shape as t (2.28)."""
        return self.zmp_trajectory.evaluate(t, der)[:, 0].reshape(np.shape(t))

    def com(self, t: object) -> tuple[np.ndarray, np.ndarray]:
        """(x_c [m], ẋ_c [m/s]) at absolute times t, same shape as t (2.22)."""
        pos, vel, _ = self.com_trajectory.evaluate(t)
        return pos[:, 0].reshape(np.shape(t)), vel[:, 0].reshape(np.shape(t))

    def xu_star_curve(self, periods: object) -> np.ndarray:
        """x_u*(0, T) [m] for an array of periods T [s] (the curve of figure 2.8)."""
        return self._curve(np.asarray(periods, dtype=float))


def solve_period(
    lip: Lipm,
    v: float,
    double_support_ratio: float,
    single_support_length: float,
    n_steps: int,
    com_pos: float,
    com_vel: float,
    zmp0: float,
    *,
    zmp_vel0: float = 0.0,
    period_min: float | None = None,
    period_max: float = 2.0,
    search_range: tuple[float, float] = (0.05, 20.0),
    t0: float = 0.0,
) -> PeriodSolution:
    """Solve case I (2.31) for the step period T at walking speed v.

    Parameters
    ----------
    lip:
        The pendulum (height, gravity).
    v:
        Walking speed [m/s] in [-10, 10]; every step advances the ZMP by d = vT (2.24).
    double_support_ratio:
        r = T_d / T in (0, 1).
    single_support_length:
        d_s, ZMP travel during the single support [m] (2.25), in [-1, 1].
    n_steps:
        Number of planned steps, an integer in [1, 200].
    com_pos, com_vel:
        Initial CoM x_c(0) [m] in [-1000, 1000] and ẋ_c(0) [m/s] in [-10, 10].
    zmp0, zmp_vel0:
        Initial ZMP x_zmp(0) [m] in [-1000, 1000] and its slope [m/s] in [-10, 10] (2.6).
    period_min, period_max:
        Feasible window for the returned period [s] (default: the search minimum, and 2 s), within
        [0, 100] s.
    search_range:
        (T_lo, T_hi) [s] in which all roots are returned, 0.01 <= T_lo < T_hi <= 100 (the floor:
        module docstring).
    t0:
        Absolute start time of the plan [s].

    Raises
    ------
    NoRootError
        No root in the search range; states the largest reachable x_u*(0) and where.
    NoFeasibleRootError
        Roots exist, none in [period_min, period_max].
    """
    if not isinstance(lip, Lipm):
        raise InvalidParameterError("lip", "a lipm_opt.Lipm", lip)
    v = check_range("v", v, -MAX_VELOCITY, MAX_VELOCITY, unit="m/s")
    r = check_range(
        "double_support_ratio", double_support_ratio, 0.0, 1.0, low_open=True, high_open=True
    )
    ds = check_range("single_support_length", single_support_length, -MAX_LENGTH, MAX_LENGTH, unit="m")
    n = check_int("n_steps", n_steps, 1, MAX_STEPS)
    x0 = check_range("com_pos", com_pos, -MAX_POSITION, MAX_POSITION, unit="m")
    xd0 = check_range("com_vel", com_vel, -MAX_VELOCITY, MAX_VELOCITY, unit="m/s")
    p0 = check_range("zmp0", zmp0, -MAX_POSITION, MAX_POSITION, unit="m")
    pv0 = check_range("zmp_vel0", zmp_vel0, -MAX_VELOCITY, MAX_VELOCITY, unit="m/s")
    t0 = check_range("t0", t0, -1e9, 1e9, unit="s")
    try:
        n_range = len(search_range)
    except TypeError:
        n_range = -1
    s_lo, s_hi = SEARCH_RANGE
    if n_range != 2:
        raise InvalidParameterError(
            "search_range",
            f"a pair (T_lo, T_hi) with {s_lo:g} <= T_lo < T_hi <= {s_hi:g} s",
            search_range,
        )
    lo = check_range("search_range[0]", search_range[0], s_lo, s_hi, high_open=True, unit="s")
    hi = check_range("search_range[1]", search_range[1], lo, s_hi, low_open=True, unit="s")
    tmin = lo if period_min is None else check_range("period_min", period_min, 0.0, s_hi, unit="s")
    tmax = check_range("period_max", period_max, tmin, s_hi, low_open=True, unit="s")

    fns = case1_functions(n)
    params = np.array([v, r, ds, lip.omega, p0, pv0])
    target = x0 + xd0 / lip.omega
    scale = 1e-13 * (1.0 + abs(target) + abs(v) + abs(ds) + abs(p0))

    grid_fn = fns.grid
    grid = np.geomspace(lo, hi, fns.n_grid)
    grid_fn.inputs[0][:] = grid
    grid_fn.inputs[1][:] = params
    xu_grid, dxu_grid = (o.copy() for o in grid_fn())
    if not (np.isfinite(xu_grid).all() and np.isfinite(dxu_grid).all()):
        raise PlanningError(
            f"x_u*(0, T) of (2.31) is not finite on the search range [{lo:g}, {hi:g}] s "
            f"(omega = {lip.omega:.6g} 1/s): narrow the search range"
        )
    res = xu_grid - target

    scalar = fns.scalar
    scalar.inputs[1][:] = params
    arg = scalar.inputs[0]
    out = scalar.outputs

    def f_res(t: float) -> tuple[float, float]:
        arg[0] = t
        scalar()
        return out[0][0] - target, out[1][0]

    def f_der(t: float) -> tuple[float, float]:
        arg[0] = t
        scalar()
        return out[1][0], out[2][0]

    roots: list[float] = []
    sign_change = np.nonzero(res[:-1] * res[1:] <= 0.0)[0]
    extremum = np.nonzero((dxu_grid[:-1] * dxu_grid[1:] < 0.0) & (res[:-1] * res[1:] > 0.0))[0]
    for i in sorted({*sign_change.tolist(), *extremum.tolist()}):
        a, b = grid[i], grid[i + 1]
        if res[i] * res[i + 1] <= 0.0:
            if res[i + 1] == 0.0 and i + 1 < grid.size - 1:
                continue  # counted in the next interval
            roots.append(_safe_newton(f_res, a, b, res[i], res[i + 1], scale))
            continue
        te = _safe_newton(f_der, a, b, dxu_grid[i], dxu_grid[i + 1], 1e-14)
        re, _ = f_res(te)
        if abs(re) <= 1e3 * scale:
            roots.append(te)  # tangent (double) root
        elif re * res[i] < 0.0:
            roots.append(_safe_newton(f_res, a, te, res[i], re, scale))
            roots.append(_safe_newton(f_res, te, b, re, res[i + 1], scale))
    # Only roots: the residual of (2.31) is checked at each candidate (a sign change of a
    # rounding-noise curve, or a bisection that stalled, is not a root).
    accept = 1e-9 * (1.0 + abs(target))
    checked = [(t, f_res(t)[0]) for t in roots]
    kept = [(t, rt) for t, rt in checked if math.isfinite(rt) and abs(rt) <= accept]
    rejected = len(checked) - len(kept)
    kept.sort()
    roots = [t for t, _ in kept]
    residuals = tuple(float(rt) for _, rt in kept)

    if not roots:
        i_max, i_min = int(np.argmax(xu_grid)), int(np.argmin(xu_grid))

        def refine(i: int) -> tuple[float, float]:
            if 0 < i < grid.size - 1:
                j = i - 1 if dxu_grid[i - 1] * dxu_grid[i] <= 0.0 else i
                if dxu_grid[j] * dxu_grid[j + 1] <= 0.0:
                    te = _safe_newton(f_der, grid[j], grid[j + 1], dxu_grid[j], dxu_grid[j + 1], 1e-14)
                    return te, f_res(te)[0] + target
            return float(grid[i]), float(xu_grid[i])

        t_max, v_max = refine(i_max)
        t_min, v_min = refine(i_min)
        raise NoRootError(target, (lo, hi), v_max, t_max, v_min, t_min)
    feasible = [t for t in roots if tmin <= t <= tmax]
    if not feasible:
        raise NoFeasibleRootError(roots, tmin, tmax)
    period = feasible[0]

    durations, coeffs, final = (np.array(o, dtype=float) for o in fns.layout(period, params))
    knots = t0 + np.concatenate([[0.0], np.cumsum(durations.reshape(-1))])
    zmp = PiecewiseZmp(knots, coeffs.T[:, :, None], final.reshape(1))
    com = BoundedCom.from_zmp(zmp, lip.omega, com_pos=x0, com_vel=xd0)

    def curve(periods: np.ndarray, _params: np.ndarray = params) -> np.ndarray:
        flat = periods.reshape(-1)
        vals = np.array([float(fns.xu(t, _params)[0]) for t in flat])
        return vals.reshape(periods.shape)

    return PeriodSolution(
        roots=tuple(roots),
        period=period,
        step_length=v * period,
        double_support_time=r * period,
        target=target,
        residuals=residuals,
        rejected=rejected,
        t0=t0,
        zmp_trajectory=zmp,
        com_trajectory=com,
        _curve=curve,
    )
