"""Case II (2.2.3.2, 4.3.1.1): the double-support step length Δ that makes the CoM bounded.

Every step is a linear single support (the ZMP travels d_ss inside the stance foot, duration
T(1 - r)) then a cubic double support (the ZMP shifts by Δ to the next foot, duration rT), figure
2.10. The ZMP, and hence x_u*(0) (2.33, 4.9), is linear in the waypoints

θ = (x_zmp(t_0), d_ss,1 .. d_ss,n, Δ_1 .. Δ_n),

so x_u*(0) = g(T, r, ω) · θ. CasADi builds the layout and x_u* symbolically once per number of steps
and extracts g, the piece coefficients and the final value as Jacobians (exact: the expressions are
linear). For given (n, T, r, ω) the numbers are cached in a :class:`Case2Model`, together with the
linear map from (x_s(t_0), θ) to all the closed-form CoM data (:mod:`lipm_opt.com`); a replan is
then a division and two small matrix-vector products.

Two reductions of θ:

* ``uniform`` (sagittal x): every step has the same d_ss and Δ;
* ``alternating`` (lateral y): the ZMP goes back and forth between the feet, step i has
  (-1)^(i-1) d_ss and (-1)^(i-1) Δ (Δ is the signed shift of the first step).

A third layout, ``stop``, is a single step whose double support ends at the midpoint between the
stance foot F and the landing foot L (the ZMP and the CoM come to rest there):
θ = (x_zmp(t_0), d_ss, F, L), unknown L.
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
    MAX_LENGTH,
    MAX_POSITION,
    MAX_STEPS,
    MAX_VELOCITY,
    PERIOD_RANGE,
    InvalidParameterError,
    PlanningError,
    check_int,
    check_range,
    check_zmp_speed,
)
from .lipm import Lipm
from .zmp import PiecewiseZmp, case2_pieces

__all__ = ["Case2Model", "StepLengthSolution", "case2_functions", "case2_model", "solve_step_length"]


@functools.lru_cache(maxsize=32)
def case2_functions(n_steps: int, stop: bool = False) -> ca.Function:
    """Symbolic case II maps for ``n_steps`` (``stop``: one step ending between the feet).

    Returns ``f(T_ss, T_ds, ω) -> (durations, J_coeffs, J_final, g)`` with, for the waypoint vector
    θ, coefficients (column-major (4, 2n)) = J_coeffs θ, final ZMP = J_final θ, x_u*(0) = g θ.
    """
    t_ss, t_ds, omega = ca.SX.sym("T_ss"), ca.SX.sym("T_ds"), ca.SX.sym("omega")
    if stop:
        if n_steps != 1:
            raise ValueError("the stop layout has exactly one step")
        theta = ca.SX.sym("theta", 4)  # p0, d_ss, F, L
        ends_ss = [theta[0] + theta[1]]
        ends = [0.5 * (theta[2] + theta[3])]
    else:
        theta = ca.SX.sym("theta", 2 * n_steps + 1)  # p0, d_ss_i, delta_i
        ends_ss, ends = [], []
        p = theta[0]
        for i in range(n_steps):
            ends_ss.append(p + theta[1 + i])
            p = ends_ss[-1] + theta[1 + n_steps + i]
            ends.append(p)
    pieces = case2_pieces([t_ss] * n_steps, [t_ds] * n_steps, theta[0], ends_ss, ends)
    coeffs = ca.vec(ca.horzcat(*pieces.coeffs))
    xu0 = xu_star(pieces, omega)
    outputs = [
        ca.vertcat(*pieces.durations),
        ca.densify(ca.jacobian(coeffs, theta)),
        ca.densify(ca.jacobian(pieces.final, theta)),
        ca.densify(ca.jacobian(xu0, theta)),
    ]
    name = "case2_stop_maps" if stop else f"case2_maps_{n_steps}"
    return ca.Function(
        name, [t_ss, t_ds, omega], outputs, ["T_ss", "T_ds", "omega"], ["dur", "Jc", "Jf", "g"]
    )


@dataclass(frozen=True)
class _Reduction:
    xu_coeffs: np.ndarray
    """x_u*(0) = xu_coeffs · (p0, d_ss, Δ) (or (p0, d_ss, F, L) for the stop layout)."""
    com_map: np.ndarray
    """(rows, 1 + k): flattened (poly, gains) of the BoundedCom from (x_s(t_0), reduced θ)."""


class Case2Model:
    """Numeric case II data for one (n_steps, T, r, ω, layout), built once and cached.

    Use :func:`case2_model` to get one. ``offsets`` are the knot times relative to t_0 [s].
    """

    def __init__(
        self, n_steps: int, period: float, ratio: float, omega: float, stop: bool, transfer_time: float
    ) -> None:
        self.n_steps = n_steps
        self.period = period
        self.ratio = ratio
        self.omega = omega
        self.stop = stop
        t_ss = (1.0 - ratio) * period
        t_ds = transfer_time if stop else ratio * period
        self.single_support_time = t_ss
        self.double_support_time = t_ds
        dur, jc, jf, g = (
            np.array(o, dtype=float) for o in case2_functions(n_steps, stop)(t_ss, t_ds, omega)
        )
        self.durations = dur.reshape(-1)
        self.offsets = np.concatenate([[0.0], np.cumsum(self.durations)])
        self.n_theta = jc.shape[1]
        m = 2 * n_steps
        # Column-major (4, m) -> (m, 4) per θ component.
        self.coeff_map = jc.reshape(m, 4, self.n_theta)
        self.final_map = jf.reshape(-1)
        self.xu_grad = g.reshape(-1)
        self.durations_ext = np.concatenate([self.durations, [np.inf]])
        self._rows_poly = (m + 1) * 4 * 3
        self.alternating_signs = (-1.0) ** np.arange(n_steps)
        full = self._com_map_full()
        self.full_map = full
        if stop:
            self.reductions = {"stop": _Reduction(self.xu_grad.copy(), full)}
        else:
            self.reductions = {}
            for kind in ("uniform", "alternating"):
                red = self.reduction_matrix(kind)
                block = np.zeros((1 + self.n_theta, 4))
                block[0, 0] = 1.0
                block[1:, 1:] = red
                self.reductions[kind] = _Reduction(self.xu_grad @ red, full @ block)

    def reduction_matrix(self, kind: str) -> np.ndarray:
        """(n_theta, 3): θ = R (p0, d_ss, Δ) for the ``uniform`` or ``alternating`` reduction."""
        n = self.n_steps
        signs = np.ones(n) if kind == "uniform" else (-1.0) ** np.arange(n)
        red = np.zeros((self.n_theta, 3))
        red[0, 0] = 1.0
        red[1 : 1 + n, 1] = signs
        red[1 + n :, 2] = signs
        return red

    def zmp_coeffs(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """((m, 4) piece coefficients, final value) for a waypoint vector θ [m]."""
        return self.coeff_map @ theta, self.final_map @ theta

    def _com_map_full(self) -> np.ndarray:
        """Linear map (x_s0, θ) -> flattened (poly, gains), column by column from unit inputs."""
        cols = []
        knots = self.offsets
        for j in range(1 + self.n_theta):
            theta = np.zeros(self.n_theta)
            xs0 = 0.0
            if j == 0:
                xs0 = 1.0
            else:
                theta[j - 1] = 1.0
            coeffs, final = self.zmp_coeffs(theta)
            zmp = PiecewiseZmp(knots, coeffs[:, :, None], np.array([final]))
            com = BoundedCom.from_zmp(zmp, self.omega, stable0=xs0)
            cols.append(np.concatenate([com.poly.reshape(-1), com.gains.reshape(-1)]))
        return np.stack(cols, axis=1)

    def trajectories(
        self, t0: float, stable0: np.ndarray, reduced: np.ndarray, kinds: tuple[str, ...]
    ) -> tuple[PiecewiseZmp, BoundedCom]:
        """ZMP and CoM objects starting at absolute time t0 [s], one column per axis.

        ``stable0`` (dim,) initial x_s [m]; ``reduced`` (k, dim) reduced waypoints per axis;
        ``kinds`` the reduction of each axis.
        """
        dim = len(kinds)
        data = np.empty((self.full_map.shape[0], dim))
        for d, kind in enumerate(kinds):
            red = self.reductions[kind]
            data[:, d] = red.com_map @ np.concatenate([[stable0[d]], reduced[:, d]])
        return self._objects(t0, data)

    def trajectories_theta(
        self, t0: float, stable0: np.ndarray, theta: np.ndarray
    ) -> tuple[PiecewiseZmp, BoundedCom]:
        """ZMP and CoM objects from full waypoint vectors ``theta`` (n_theta, dim) per axis."""
        data = self.full_map[:, :1] * stable0[None, :] + self.full_map[:, 1:] @ theta
        return self._objects(t0, data)

    def _objects(self, t0: float, data: np.ndarray) -> tuple[PiecewiseZmp, BoundedCom]:
        dim = data.shape[1]
        m1 = 2 * self.n_steps + 1
        poly = data[: self._rows_poly].reshape(m1, 4, 3, dim)
        gains = data[self._rows_poly :].reshape(m1, 2, dim)
        knots = t0 + self.offsets
        zmp = PiecewiseZmp._from_arrays(knots, poly[:, :, 0, :])
        com = BoundedCom(knots, self.durations_ext, poly, gains, self.omega)
        return zmp, com


@functools.lru_cache(maxsize=128)
def _cached_model(
    n_steps: int, period: float, ratio: float, omega: float, stop: bool, transfer_time: float
) -> Case2Model:
    return Case2Model(n_steps, period, ratio, omega, stop, transfer_time)


def case2_model(
    n_steps: int,
    period: float,
    ratio: float,
    omega: float,
    *,
    stop: bool = False,
    transfer_time: float | None = None,
) -> Case2Model:
    """Cached :class:`Case2Model` (validated inputs; ``transfer_time`` only for the stop layout).

    ``n_steps`` in [1, 200] (:data:`lipm_opt.errors.MAX_STEPS`), ``period`` in [0.05, 10] s.
    """
    n = check_int("n_steps", n_steps, 1, 1 if stop else MAX_STEPS)
    period = check_range("period", period, *PERIOD_RANGE, unit="s")
    ratio = check_range("double_support_ratio", ratio, 0.0, 1.0, low_open=True, high_open=True)
    omega = check_range("omega", omega, 0.0, math.inf, low_open=True, unit="1/s")
    if stop:
        tt = ratio * period if transfer_time is None else transfer_time
        tt = check_range("transfer_time", tt, 0.0, PERIOD_RANGE[1], low_open=True, unit="s")
    else:
        tt = 0.0
    return _cached_model(n, period, ratio, omega, stop, tt)


def solve_affine(coeffs: np.ndarray, known: np.ndarray, target: float) -> float:
    """Solve coeffs · (known..., Δ) = target for the last unknown Δ (2.33): exact, no iteration."""
    slope = float(coeffs[-1])
    if abs(slope) < 1e-14:
        raise PlanningError(
            f"the boundedness map does not depend on the step length (slope {slope:.3g})"
        )
    return (target - float(coeffs[:-1] @ known)) / slope


@dataclass(frozen=True)
class StepLengthSolution:
    """Result of :func:`solve_step_length` (one axis). Times are absolute (the plan starts at t0)."""

    step_length: float
    """Δ of the first step [m]; in the lateral layout step i shifts by (-1)^(i-1) Δ."""
    shifts: np.ndarray
    """(n,) signed double-support shift of every step [m]."""
    footholds: np.ndarray
    """(n,) ZMP at the end of every step (the landing points, 4.3.1.2) [m]."""
    affine: tuple[float, float]
    """(α, β) with x_u*(0) = α + β Δ (2.33)."""
    target: float
    """x_c(0) + ẋ_c(0)/ω [m]."""
    t0: float
    zmp_trajectory: PiecewiseZmp
    com_trajectory: BoundedCom

    def zmp(self, t: object, der: int = 0) -> np.ndarray:
        """ZMP [m] (or its der-th derivative) at absolute times t, same shape as t."""
        return self.zmp_trajectory.evaluate(t, der)[:, 0].reshape(np.shape(t))

    def com(self, t: object) -> tuple[np.ndarray, np.ndarray]:
        """(x_c [m], ẋ_c [m/s]) at absolute times t, same shape as t."""
        pos, vel, _ = self.com_trajectory.evaluate(t)
        return pos[:, 0].reshape(np.shape(t)), vel[:, 0].reshape(np.shape(t))


def solve_step_length(
    lip: Lipm,
    period: float,
    double_support_ratio: float,
    single_support_length: float,
    n_steps: int,
    com_pos: float,
    com_vel: float,
    zmp0: float,
    *,
    lateral: bool = False,
    t0: float = 0.0,
) -> StepLengthSolution:
    """Solve case II (2.33, 4.9) for the step length Δ along one axis.

    Parameters
    ----------
    lip:
        The pendulum.
    period, double_support_ratio:
        Step period T [s] in [0.05, 10] and r = T_ds / T in (0, 1), small enough that the
        single-support ZMP speed |d_ss| / (T (1 - r)) is <= 10 m/s (r = 0.999999 gave Δ = -12467
        m; now an error).
    single_support_length:
        d_ss, ZMP travel inside the stance foot during single support [m] in [-1, 1] (alternating
        sign in the lateral layout, like Δ).
    n_steps:
        Number of planned steps, an integer in [1, 200] (the symbolic build grows as n²).
    com_pos, com_vel:
        Initial CoM position [m] in [-1000, 1000] and velocity [m/s] in [-10, 10].
    zmp0:
        Initial ZMP (the stance foot) [m] in [-1000, 1000].

    The solution is the exact root of the affine (2.33); it is not bounded by any reach (use
    :func:`lipm_opt.plan_step` for reach-bounded plans), but it is finite or a
    :class:`PlanningError` is raised.
    lateral:
        False: all steps shift by the same Δ (x). True: the ZMP alternates between the feet (y).
    t0:
        Absolute start time [s].
    """
    if not isinstance(lip, Lipm):
        raise InvalidParameterError("lip", "a lipm_opt.Lipm", lip)
    ds = check_range("single_support_length", single_support_length, -MAX_LENGTH, MAX_LENGTH, unit="m")
    x0 = check_range("com_pos", com_pos, -MAX_POSITION, MAX_POSITION, unit="m")
    xd0 = check_range("com_vel", com_vel, -MAX_VELOCITY, MAX_VELOCITY, unit="m/s")
    p0 = check_range("zmp0", zmp0, -MAX_POSITION, MAX_POSITION, unit="m")
    t0 = check_range("t0", t0, -1e9, 1e9, unit="s")
    model = case2_model(n_steps, period, double_support_ratio, lip.omega)
    check_zmp_speed(model.ratio, model.period, ds)
    kind = "alternating" if lateral else "uniform"
    red = model.reductions[kind]
    target = x0 + xd0 / lip.omega
    delta = solve_affine(red.xu_coeffs, np.array([p0, ds]), target)
    if not math.isfinite(delta):
        raise PlanningError(f"the step length of (2.33) is not finite ({delta}) for target {target:g} m")
    reduced = np.array([[p0], [ds], [delta]])
    zmp, com = model.trajectories(t0, np.array([x0 - xd0 / lip.omega]), reduced, (kind,))
    n = model.n_steps
    signs = np.ones(n) if not lateral else (-1.0) ** np.arange(n)
    footholds = p0 + np.cumsum(signs * (ds + delta))
    alpha = float(red.xu_coeffs[0] * p0 + red.xu_coeffs[1] * ds)
    return StepLengthSolution(
        step_length=delta,
        shifts=signs * delta,
        footholds=footholds,
        affine=(alpha, float(red.xu_coeffs[2])),
        target=target,
        t0=t0,
        zmp_trajectory=zmp,
        com_trajectory=com,
    )
