"""Feedback stepping: replan the landing and the remaining step time during single support.

At any instant t of a single support (not only at the step's start, 4.3.1.1), from the measured
CoM (x, y) position and velocity, the boundedness condition (2.16)

x_c(t) + ẋ_c(t)/ω = x_u*(t) = ω ∫_t^∞ e^{-ω(τ' - t)} x_zmp(τ') dτ'

is solved for the footholds of n steps whose ZMP starts at the current reference ZMP. The ZMP
layout is that of case II (figure 2.10) with a first single-support piece shortened to the
remaining time τ: linear from the current ZMP z(t) to the end e_1 = p_0 + d_ss of the travel in
the stance foot, then the cubic double support (T_d = rT) to f_1 = e_1 + Δ_1, then n - 1 full
steps. x_u*(t) is affine in the waypoints θ = (z(t), p_0, d_ss,1..n, Δ_1..n) for every τ (2.33);
CasADi builds the map symbolically once per n (:func:`midstep_functions`) and a replan calls it
through its memory buffers (:class:`lipm_opt._fast.BufferedFunction`), and the closed-form CoM
(:class:`lipm_opt.com.BoundedCom`) comes from the same call as a linear map of (x_s(t), θ), so a
fixed-τ replan is a few small vector operations, no iteration (about 0.1 ms with the ZMP, CoM and
swing objects; ``python -m lipm_opt.bench``).

Bounds (:class:`SteppingLimits`, foot to foot, per step): forward step in [-back, fwd], lateral
width toward the swing side in [min_width, max_width] (no cross-over: the swing foot never lands
closer than ``min_width`` to the stance foot), and for the first landing a per-axis mean swing
speed |f_1 - w(t)| <= v_sw τ from the current swing position w(t); the step period
T = elapsed + τ + T_d in [T_min, T_max].

Layouts, tried in order (:meth:`Replanner.replan`):

1. ``uniform`` (the thesis layout, one Δx and one |Δy| for all steps): the exact root of the
   affine map, kept when every step is within the bounds;
2. recovery over k = 1, 2, ... n steps (n-step capturability from the boundedness condition): the
   first k steps free, the later ones at the nominal step (``GaitParameters.step_length`` /
   ``step_width``), the least squared deviation from the nominal subject to exact boundedness and
   the bounds (:func:`lipm_opt.constrained.axis_qp`, exact); the smallest feasible k is taken.
   A lateral push toward the stance leg is the typical k = 2 case: the swing foot lands at the
   minimum width (no cross-over) and the next step goes wide.
3. if even k = n cannot satisfy the condition, the plan with the least violation is returned with
   ``feasible`` False and the violation reported (never a silent clip).

With ``free_time`` the remaining time τ is a variable too (the mid-step analogue of case I, 2.31,
and of the joint constrained problem of :mod:`lipm_opt.constrained`, thesis 6.2): τ minimises
ρ |violation| / β + w_T (τ - τ_nom)² + w_x mean (Δx_i - Δx_nom)² + w_y mean (|Δy_i| - Δy_nom)²
over [τ_lo, τ_hi] by a scan of 24 points (one mapped CasADi call) then three scans of 9 points
over the two cells around the best point so far (the cost is discontinuous where the layout
changes, so no local descent); every evaluation is the exact fixed-τ solve above (vectorised
over the scan, the k >= 2 recoveries one by one), and the chosen τ is the best point of the scans
(resolution (τ_hi - τ_lo) / 1472). τ_lo = max(``min_remaining_time``, T_min - elapsed - T_d),
τ_hi = T_max - elapsed - T_d; once the planned remaining time is at or below
``min_remaining_time`` the touchdown time is kept (else each tick could postpone it).

The swing foot is retargeted (:class:`RetargetedSwing`): x, y and yaw one quintic from the current
position, velocity and acceleration to the new landing at rest at t + τ; z a quintic to the apex
(landing height + h_sw) at the middle of the (new) swing if the foot is in the first half, then
down to the landing height, else directly down. Position, velocity and acceleration are continuous
at the replan instant.

Speed commands: :func:`period_for_speed` chooses a step's period by case I (2.31, d = vT) within
[T_min, T_max]; :class:`SpeedProfile` holds time:speed pairs and is queried by time.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ._fast import BufferedFunction
from .boundedness import xu_star
from .com import BoundedCom
from .constrained import axis_qp
from .errors import (
    MAX_LENGTH,
    MAX_POSITION,
    MAX_VELOCITY,
    PERIOD_RANGE,
    InvalidParameterError,
    NoFeasibleRootError,
    NoRootError,
    PlanningError,
    check_finite,
    check_range,
    check_side,
)
from .period import PeriodSolution, case1_functions, solve_period
from .replan import GaitParameters, _floats
from .zmp import PiecewiseZmp, SymbolicPieces, case2_pieces

__all__ = [
    "FeedbackPlan",
    "MidStopFunctions",
    "Replanner",
    "RetargetedSwing",
    "SpeedProfile",
    "SpeedStep",
    "SteppingLimits",
    "midstep_functions",
    "midstop_functions",
    "period_for_speed",
    "retarget_swing",
]

_RHO = 100.0  # L1 penalty on the boundedness violation (step-length units) in the free-time cost
_N_GRID = 24  # first τ scan of the free-time solve
_N_ZOOM = 9  # points of each zoomed scan over the two cells around the best point so far
_N_LEVELS = 3  # zoomed scans: the final spacing is the first one / 4³
#: The stop step's resting ZMP stays in the band [b, 1 - b] of the way from the stance foot to
#: the landing, per axis (:meth:`Replanner.replan_stop`): off the feet's centre lines.
_REST_BAND = 0.25


# ----------------------------------------------------------------------------------- the limits
@dataclass(frozen=True)
class SteppingLimits:
    """Reach, cross-over, swing-speed and timing bounds of a step (SI, foot to foot).

    A step is the vector from the stance foot (the ZMP origin p_0 of the step) to the landing
    point f_1 (the ZMP at the end of the step, 4.3.1.2); later steps from the previous landing.
    """

    step_forward: float = 0.4
    """Largest forward step [m], in (0, 1]."""
    step_backward: float = 0.2
    """Largest backward step [m], in [0, 1]."""
    min_width: float = 0.1
    """Smallest lateral distance between the feet toward the swing side [m], in [0, max_width]:
    no cross-over (the feet do not collide)."""
    max_width: float = 0.4
    """Largest lateral distance between the feet [m], in (0, 1]."""
    max_swing_speed: float = 2.0
    """Per-axis mean horizontal swing speed [m/s] in (0, 10]: |f_1 - w(t)| <= v_sw τ on x and y,
    w(t) the swing foot at the replan instant, τ the remaining swing time."""
    period_bounds: tuple[float, float] = (0.3, 2.0)
    """(T_min, T_max) [s] of the step period elapsed + τ + T_d, within [0.05, 10]."""
    min_remaining_time: float = 0.05
    """Smallest remaining swing time τ a free-time replan may choose [s], in (0, 10]; once the
    planned remaining time is at or below it, the touchdown time is kept (fixed-time replan),
    so that the landing cannot be postponed tick after tick."""

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(
            self,
            "step_forward",
            check_range("step_forward", self.step_forward, 0.0, MAX_LENGTH, low_open=True, unit="m"),
        )
        set_(
            self,
            "step_backward",
            check_range("step_backward", self.step_backward, 0.0, MAX_LENGTH, unit="m"),
        )
        set_(
            self,
            "max_width",
            check_range("max_width", self.max_width, 0.0, MAX_LENGTH, low_open=True, unit="m"),
        )
        set_(
            self,
            "min_width",
            check_range("min_width", self.min_width, 0.0, self.max_width, unit="m"),
        )
        set_(
            self,
            "max_swing_speed",
            check_range(
                "max_swing_speed", self.max_swing_speed, 0.0, MAX_VELOCITY, low_open=True, unit="m/s"
            ),
        )
        try:
            lo, hi = self.period_bounds
        except (TypeError, ValueError):
            raise InvalidParameterError(
                "period_bounds",
                "a pair (T_min, T_max) with T_min <= T_max in [0.05, 10] s",
                self.period_bounds,
            ) from None
        lo = check_range("period_bounds[0]", lo, *PERIOD_RANGE, unit="s")
        hi = check_range("period_bounds[1]", hi, lo, PERIOD_RANGE[1], unit="s")
        set_(self, "period_bounds", (lo, hi))
        set_(
            self,
            "min_remaining_time",
            check_range(
                "min_remaining_time",
                self.min_remaining_time,
                0.0,
                PERIOD_RANGE[1],
                low_open=True,
                unit="s",
            ),
        )

    @classmethod
    def from_geometry(
        cls,
        *,
        leg_length: float,
        hip_height: float,
        hip_spacing: float,
        foot_width: float,
        max_swing_speed: float = 2.0,
        period_bounds: tuple[float, float] = (0.3, 2.0),
        margin: float = 0.8,
        clearance: float = 0.02,
    ) -> SteppingLimits:
        """Limits from the leg geometry (a robot description's numbers; no robot is imported).

        With the hip at ``hip_height`` [m] above the sole and a ``leg_length`` [m] (hip to sole
        fully stretched), a foot reaches ρ = margin sqrt(L² - h²) horizontally from its hip. The
        two hips are ``hip_spacing`` [m] apart, so a step reaches 2ρ forward (feet at ±ρ under
        the hips), ρ backward, and the width spans [foot_width + clearance, hip_spacing + 2ρ]
        (capped at 1 m): feet never closer than their width plus ``clearance`` [m] (no
        cross-over). ``margin`` in (0, 1].
        """
        leg = check_range("leg_length", leg_length, 0.0, 10.0, low_open=True, unit="m")
        hip = check_range("hip_height", hip_height, 0.0, leg, low_open=True, unit="m")
        spacing = check_range("hip_spacing", hip_spacing, 0.0, MAX_LENGTH, unit="m")
        width = check_range("foot_width", foot_width, 0.0, MAX_LENGTH, unit="m")
        m = check_range("margin", margin, 0.0, 1.0, low_open=True)
        gap = check_range("clearance", clearance, 0.0, MAX_LENGTH, unit="m")
        rho = m * math.sqrt(max(leg * leg - hip * hip, 0.0))
        if rho <= 0.0:
            raise InvalidParameterError(
                "hip_height",
                f"below leg_length = {leg:g} m (a stretched leg reaches nothing)",
                hip_height,
            )
        max_w = min(spacing + 2.0 * rho, MAX_LENGTH)
        return cls(
            step_forward=min(2.0 * rho, MAX_LENGTH),
            step_backward=min(rho, MAX_LENGTH),
            min_width=min(width + gap, max_w),
            max_width=max_w,
            max_swing_speed=max_swing_speed,
            period_bounds=period_bounds,
        )


# ------------------------------------------------------------------------ symbolic mid-step map
@dataclass(frozen=True)
class MidStepFunctions:
    """Cached CasADi maps of the mid-step layout for one number of steps n."""

    n_steps: int
    maps: BufferedFunction
    """(τ, T_ss, T_d, ω) -> (durations (2n,), M ((2n + 1) 14, 2n + 3), g (2n + 2,)): the closed-form
    CoM data (poly, gains) of :class:`lipm_opt.com.BoundedCom` = M (x_s(t), θ), row-major."""
    gain: BufferedFunction
    """(τ, T_ss, T_d, ω) -> g: x_u*(t) = g · θ."""
    grid: BufferedFunction
    """The gain mapped over a grid of _N_GRID values of τ (the other inputs shared)."""
    zoom: BufferedFunction
    """The same over _N_ZOOM values."""


def _com_data(pieces: SymbolicPieces, omega: ca.SX, xs0: ca.SX) -> ca.SX:
    """The data of :meth:`lipm_opt.com.BoundedCom.from_zmp` (2.14, 2.17, 2.21) as one expression.

    Row-major (m + 1, 4, 3) poly (ZMP, P_u, P_s coefficients per power; the hold piece last) then
    (m + 1, 2) gains (K_u, K_s); x_u backward from the held final ZMP, x_s forward from ``xs0``.
    """
    m = len(pieces.coeffs)
    pu, ps = [], []
    for c in pieces.coeffs:
        pu.append([sum(math.factorial(k + j) / math.factorial(k) * c[k + j] / omega**j
                       for j in range(4 - k)) for k in range(4)])  # fmt: skip
        ps.append([sum((-1) ** j * math.factorial(k + j) / math.factorial(k) * c[k + j] / omega**j
                       for j in range(4 - k)) for k in range(4)])  # fmt: skip

    def at(poly: list[ca.SX], d: ca.SX) -> ca.SX:
        return poly[0] + d * (poly[1] + d * (poly[2] + d * poly[3]))

    xu = [None] * (m + 1)
    xu[m] = pieces.final
    for k in range(m - 1, -1, -1):
        d = pieces.durations[k]
        xu[k] = pu[k][0] + ca.exp(-omega * d) * (xu[k + 1] - at(pu[k], d))
    xs = [xs0]
    for k in range(m):
        d = pieces.durations[k]
        xs.append(at(ps[k], d) + ca.exp(-omega * d) * (xs[k] - ps[k][0]))
    rows: list[ca.SX] = []
    for k in range(m):
        for j in range(4):
            rows += [pieces.coeffs[k][j], pu[k][j], ps[k][j]]
    rows += [pieces.final] * 3 + [0.0] * 9
    for k in range(m):
        rows += [xu[k + 1] - at(pu[k], pieces.durations[k]), xs[k] - ps[k][0]]
    rows += [0.0, xs[m] - pieces.final]
    return ca.vertcat(*rows)


@functools.lru_cache(maxsize=32)
def midstep_functions(n_steps: int) -> MidStepFunctions:
    """Symbolic mid-step maps (module docstring) for ``n_steps`` in [1, 20], built once.

    θ = (z(t), p_0, d_ss,1..n, Δ_1..n); the first single support lasts τ, later ones T_ss.
    """
    if isinstance(n_steps, bool) or not isinstance(n_steps, int) or not 1 <= n_steps <= 20:
        raise InvalidParameterError("n_steps", "an integer in [1, 20]", n_steps)
    n = n_steps
    tau, t_ss, t_ds, omega = (ca.SX.sym(s) for s in ("tau", "T_ss", "T_ds", "omega"))
    theta = ca.SX.sym("theta", 2 * n + 2)
    xs0 = ca.SX.sym("xs0")
    pos = theta[1]
    ends_ss, ends = [], []
    for i in range(n):
        ends_ss.append(pos + theta[2 + i])
        pos = ends_ss[-1] + theta[2 + n + i]
        ends.append(pos)
    pieces = case2_pieces([tau] + [t_ss] * (n - 1), [t_ds] * n, theta[0], ends_ss, ends)
    g = ca.densify(ca.jacobian(xu_star(pieces, omega), theta))
    data = _com_data(pieces, omega, xs0)
    args = [tau, t_ss, t_ds, omega]
    maps = ca.Function(
        f"midstep_maps_{n}",
        args,
        [
            ca.vertcat(*pieces.durations),
            ca.densify(ca.jacobian(data, ca.vertcat(xs0, theta))),
            g,
        ],
        {"cse": True},
    )
    gain = ca.Function(f"midstep_gain_{n}", args, [g], {"cse": True})
    grid = gain.map(_N_GRID, [False, True, True, True], [False])
    zoom = gain.map(_N_ZOOM, [False, True, True, True], [False])
    return MidStepFunctions(
        n, BufferedFunction(maps), BufferedFunction(gain), BufferedFunction(grid), BufferedFunction(zoom)
    )


@dataclass(frozen=True)
class MidStopFunctions:
    """Cached CasADi map of the mid-step stop layout (:meth:`Replanner.replan_stop`)."""

    maps: BufferedFunction
    """(τ, T_tr, ω) -> (durations (2,), M (3 * 14, 5), g (4,)): the closed-form CoM data of
    :class:`lipm_opt.com.BoundedCom` = M (x_s(t), θ) and x_u*(t) = g · θ, θ = (z(t), p_0, d_ss,
    p_f) with p_f the final (resting) ZMP."""


@functools.lru_cache(maxsize=1)
def midstop_functions() -> MidStopFunctions:
    """Symbolic mid-step map of the stop step (:func:`lipm_opt.plan_stop`'s layout from an instant
    of its single support), built once: the ZMP linear from z(t) to p_0 + d_ss over the remaining
    τ, then the transfer (T_tr, zero final slope) to the final ZMP p_f, held there."""
    tau, t_tr, omega = (ca.SX.sym(s) for s in ("tau", "T_tr", "omega"))
    theta = ca.SX.sym("theta", 4)  # z(t), p0, d_ss, p_f
    xs0 = ca.SX.sym("xs0")
    pieces = case2_pieces([tau], [t_tr], theta[0], [theta[1] + theta[2]], [theta[3]])
    g = ca.densify(ca.jacobian(xu_star(pieces, omega), theta))
    data = _com_data(pieces, omega, xs0)
    maps = ca.Function(
        "midstop_maps",
        [tau, t_tr, omega],
        [
            ca.vertcat(*pieces.durations),
            ca.densify(ca.jacobian(data, ca.vertcat(xs0, theta))),
            g,
        ],
        {"cse": True},
    )
    return MidStopFunctions(BufferedFunction(maps))


# ---------------------------------------------------------------------------- the retargeted swing
def _quintic(p0: float, v0: float, a0: float, p1: float, d: float) -> tuple[float, ...]:
    """Coefficients (ascending powers of s in [0, d]) from (p0, v0, a0) to (p1, 0, 0)."""
    dp = p1 - p0
    c3 = (20.0 * dp - 12.0 * v0 * d - 3.0 * a0 * d * d) / (2.0 * d**3)
    c4 = (-30.0 * dp + 16.0 * v0 * d + 3.0 * a0 * d * d) / (2.0 * d**4)
    c5 = (12.0 * dp - 6.0 * v0 * d - a0 * d * d) / (2.0 * d**5)
    return (p0, v0, 0.5 * a0, c3, c4, c5)


def _poly_eval(c: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Value, first and second derivative of the quintic(s) ``c`` (6, N) at s (N,)."""
    p = ((((c[5] * s + c[4]) * s + c[3]) * s + c[2]) * s + c[1]) * s + c[0]
    v = (((5.0 * c[5] * s + 4.0 * c[4]) * s + 3.0 * c[3]) * s + 2.0 * c[2]) * s + c[1]
    a = ((20.0 * c[5] * s + 12.0 * c[4]) * s + 6.0 * c[3]) * s + 2.0 * c[2]
    return p, v, a


class RetargetedSwing:
    """Swing foot from a mid-swing state to a new landing, same interface as
    :class:`lipm_opt.swing.SwingTrajectory` (``t0`` is the replan instant, ``duration`` τ).

    x, y, yaw: one quintic each over [t0, t0 + τ]; z: one or two quintics (apex at ``apex_time``).
    Before t0 it raises (like every trajectory here); after touchdown it holds the landing.
    """

    __slots__ = (
        "_cxy",
        "_cz",
        "_z_split",
        "apex_time",
        "duration",
        "landing",
        "landing_yaw",
        "start",
        "t0",
    )

    def __init__(
        self,
        t0: float,
        duration: float,
        start: np.ndarray,
        landing: np.ndarray,
        landing_yaw: float,
        cxy: np.ndarray,
        cz: np.ndarray,
        z_split: float,
    ) -> None:
        self.t0 = t0
        self.duration = duration
        self.start = start
        self.landing = landing
        self.landing_yaw = landing_yaw
        self._cxy = cxy  # (6, 3): x, y, yaw over [0, τ]
        self._cz = cz  # (6, 2): z before / after z_split (local time of each piece)
        self._z_split = z_split  # local time of the apex (0 when there is a single z piece)
        self.apex_time = t0 + z_split if z_split > 0.0 else math.nan

    @property
    def touchdown(self) -> float:
        """Absolute touchdown time t0 + τ [s]."""
        return self.t0 + self.duration

    def _local(self, t: object) -> np.ndarray:
        tt = np.asarray(t, dtype=float).reshape(-1)
        if tt.size and (not np.all(np.isfinite(tt)) or tt.min() < self.t0 - 1e-9):
            raise InvalidParameterError("t", f"finite times >= {self.t0:.9g} s (the replan instant)", t)
        return np.clip(tt - self.t0, 0.0, self.duration)

    def _all(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        s = self._local(t)
        n = s.shape[0]
        pos, vel, acc = (np.empty((n, 4)) for _ in range(3))
        for j, col in enumerate((0, 1, 3)):
            p, v, a = _poly_eval(self._cxy[:, j : j + 1], s)
            pos[:, col], vel[:, col], acc[:, col] = p, v, a
        second = s > self._z_split
        sz = np.where(second, s - self._z_split, s)
        cz = np.where(second[None, :], self._cz[:, 1:2], self._cz[:, 0:1])
        pos[:, 2], vel[:, 2], acc[:, 2] = _poly_eval(cz, sz)
        done = s >= self.duration  # hold the landing at rest
        if done.any():
            vel[done] = 0.0
            acc[done] = 0.0
        return s, pos, vel, acc

    def evaluate(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position [m], velocity [m/s], acceleration [m/s²]) at absolute times t, each (N, 3)."""
        _, p, v, a = self._all(t)
        return p[:, :3], v[:, :3], a[:, :3]

    def yaw(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(yaw [rad], rate [rad/s], acceleration [rad/s²]) at absolute times t, each (N,)."""
        _, p, v, a = self._all(t)
        return p[:, 3], v[:, 3], a[:, 3]

    def __call__(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.evaluate(t)


def retarget_swing(
    t0: float,
    remaining: float,
    elapsed: float,
    position: object,
    velocity: object,
    acceleration: object,
    landing: object,
    landing_height: float,
    swing_height: float,
    *,
    yaw: tuple[float, float, float] = (0.0, 0.0, 0.0),
    landing_yaw: float | None = None,
) -> RetargetedSwing:
    """Swing from the current (x, y, z) ``position`` [m], ``velocity`` [m/s], ``acceleration``
    [m/s²] at t0 [s] to ``landing`` (x, y) [m] at ``landing_height`` [m], at rest, at t0 +
    ``remaining`` [s] (in [1e-3, 10]).

    ``elapsed`` [s] >= 0 is the time since lift-off: while elapsed < (elapsed + remaining) / 2
    (first half of the new swing) z rises to the apex ``landing_height + swing_height`` (at rest)
    at the new mid-swing, then lands (table 4.4); later it goes straight down. ``yaw`` is the
    current (yaw [rad], rate [rad/s], acceleration [rad/s²]); ``landing_yaw`` [rad] defaults to
    the current yaw.
    """
    t0 = check_range("t0", t0, -1e9, 1e9, unit="s")
    tau = check_range("remaining", remaining, 1e-3, PERIOD_RANGE[1], unit="s")
    el = check_range("elapsed", elapsed, 0.0, PERIOD_RANGE[1], unit="s")
    p = _floats("position", position, 3, MAX_POSITION, "m")
    v = _floats("velocity", velocity, 3, MAX_VELOCITY, "m/s")
    a = _floats("acceleration", acceleration, 3, 1e4, "m/s^2")
    land = _floats("landing", landing, 2, MAX_POSITION, "m")
    z1 = check_range("landing_height", landing_height, -10.0, 10.0, unit="m")
    h = check_range("swing_height", swing_height, 0.0, MAX_LENGTH, unit="m")
    y0, yd0, ydd0 = _floats("yaw", yaw, 3, 1e4)
    y1 = y0 if landing_yaw is None else check_finite("landing_yaw", landing_yaw)
    return _retarget(t0, tau, el, p, v, a, land, z1, h, (y0, yd0, ydd0), y1)


def _retarget(
    t0: float,
    tau: float,
    elapsed: float,
    p: Sequence[float],
    v: Sequence[float],
    a: Sequence[float],
    land: Sequence[float],
    z1: float,
    h: float,
    yaw: Sequence[float],
    y1: float,
) -> RetargetedSwing:
    cxy = np.empty((6, 3))
    cxy[:, 0] = _quintic(p[0], v[0], a[0], land[0], tau)
    cxy[:, 1] = _quintic(p[1], v[1], a[1], land[1], tau)
    cxy[:, 2] = _quintic(yaw[0], yaw[1], yaw[2], y1, tau)
    cz = np.zeros((6, 2))
    to_apex = 0.5 * (elapsed + tau) - elapsed
    if to_apex > 1e-3:
        apex = z1 + h
        cz[:, 0] = _quintic(p[2], v[2], a[2], apex, to_apex)
        cz[:, 1] = _quintic(apex, 0.0, 0.0, z1, tau - to_apex)
        split = to_apex
    else:
        cz[:, 0] = _quintic(p[2], v[2], a[2], z1, tau)
        cz[:, 1] = cz[:, 0]  # a single z piece: split 0, every s > 0 reads column 1 (= column 0)
        split = 0.0
    return RetargetedSwing(
        t0, tau, np.array(p, dtype=float), np.array([land[0], land[1], z1]), y1, cxy, cz, split
    )


# ------------------------------------------------------------------------------------ the plan
class FeedbackPlan:
    """A mid-step replan (:meth:`Replanner.replan`), queried like a :class:`lipm_opt.StepPlan`.

    Attributes: ``t0`` replan instant [s]; ``remaining`` τ [s]; ``touchdown`` t0 + τ [s];
    ``period`` elapsed + τ + T_d of the current step [s]; ``shifts`` (n, 2) signed double-support
    shifts (Δx_i, Δy_i) [m]; ``footholds`` (n, 2) landing points [m] (``landing`` the first);
    ``steps`` (n, 2) foot-to-foot steps [m]; ``xu_target`` x_c + ẋ_c/ω [m]; ``violation`` (2,)
    x_u*(t0) of the plan minus the target [m]; ``feasible``; ``recovery_steps`` per axis (x, y):
    0 for the uniform thesis layout, k for a k-step recovery (module docstring); ``swing_ok``
    False when the swing-speed bound could not be met together with the reach bounds (the reach
    won: the landing is outside the swing-speed box); ``timing_ok``: with a free time, False when
    no τ >= ``min_remaining_time`` keeps the period <= T_max (τ is then ``min_remaining_time``);
    with a fixed time, whether the given τ puts the period inside [T_min, T_max] (reported only);
    ``com_ref_velocity0`` (2,) the reference CoM velocity at t0 (the measured one when feasible,
    else ω (x_u*(t0) - x_c(t0))).
    """

    __slots__ = (
        "com_ref_velocity0",
        "com_trajectory",
        "feasible",
        "footholds",
        "free_time",
        "landing",
        "period",
        "recovery_steps",
        "remaining",
        "shifts",
        "stance_sides",
        "steps",
        "swing_ok",
        "swing_trajectory",
        "t0",
        "timing_ok",
        "violation",
        "xu_target",
        "zmp_trajectory",
    )

    def __init__(self, **kw: object) -> None:
        for k, v in kw.items():
            object.__setattr__(self, k, v)

    @property
    def touchdown(self) -> float:
        """Planned touchdown t0 + τ [s]."""
        return self.t0 + self.remaining  # type: ignore[operator]

    @property
    def end(self) -> float:
        """End of the preview [s]; afterwards the ZMP holds its final value."""
        return self.zmp_trajectory.end  # type: ignore[attr-defined]

    def zmp(self, t: object) -> np.ndarray:
        """Reference ZMP [m] at absolute times t >= t0, (N, 2)."""
        return self.zmp_trajectory.evaluate(t)  # type: ignore[attr-defined]

    def com(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference CoM (position [m], velocity [m/s], acceleration [m/s²]) at times t, each (N, 2)."""
        return self.com_trajectory.evaluate(t)  # type: ignore[attr-defined]

    def swing(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Swing foot (position, velocity, acceleration) at times t, each (N, 3)."""
        return self.swing_trajectory.evaluate(t)  # type: ignore[attr-defined]

    def __repr__(self) -> str:
        return (
            f"FeedbackPlan(t0={self.t0:.4g}, remaining={self.remaining:.4g}, landing=("
            f"{self.landing[0]:.4f}, {self.landing[1]:.4f}), feasible={self.feasible}, "  # type: ignore[index]
            f"recovery_steps={self.recovery_steps})"
        )


@dataclass
class _AxisSolution:
    x: np.ndarray
    residual: float
    feasible: bool
    recovery: int


def _solve_axis(
    b: np.ndarray, c: float, lo: np.ndarray, hi: np.ndarray, nominal: float
) -> _AxisSolution:
    """Uniform layout, else k-step recovery for k = 1..n (module docstring).

    For each k the later steps sit at the (clipped) nominal; the k free steps are feasible iff the
    remainder c' = c - Σ_{i>=k} b_i x_i lies in [Σ min(b lo, b hi), Σ max(b lo, b hi)] over the free
    ones; k = 1 is then c'/b_1, larger k the exact QP :func:`lipm_opt.constrained.axis_qp`. When no
    k is feasible, the box vertex of the n free steps nearest to c (the least violation) is kept.
    """
    n = b.shape[0]
    bl = b.tolist()
    lol, hil = lo.tolist(), hi.tolist()
    sb = sum(bl)
    if sb != 0.0:
        u = c / sb
        if max(lol) <= u <= min(hil):
            return _AxisSolution(np.full(n, u), 0.0, True, 0)
    fixed = [min(max(nominal, lol[i]), hil[i]) for i in range(n)]
    low = [min(bl[i] * lol[i], bl[i] * hil[i]) for i in range(n)]
    high = [max(bl[i] * lol[i], bl[i] * hil[i]) for i in range(n)]
    for k in range(1, n + 1):
        rest = c - sum(bl[i] * fixed[i] for i in range(k, n))
        if not sum(low[:k]) <= rest <= sum(high[:k]):
            continue
        if k == 1:
            x = np.array([rest / bl[0], *fixed[1:]])
            return _AxisSolution(x, float(b @ x - c), True, 1)
        lo_k = np.array(lol[:k] + fixed[k:])
        hi_k = np.array(hil[:k] + fixed[k:])
        res = axis_qp(b, c, np.full(n, nominal), np.ones(n), lo_k, hi_k)
        if res.feasible:
            return _AxisSolution(res.x, res.residual, True, k)
    x = np.where(b > 0, hi, lo) if c > sum(high) else np.where(b > 0, lo, hi)
    return _AxisSolution(x, float(b @ x - c), False, n)


def _reach_box(lo: float, hi: float, slo: float, shi: float) -> tuple[float, float, bool]:
    """The reachable interval [lo, hi] of a first landing within the swing-speed box [slo, shi]
    (per axis, m), and True; where the two miss each other the reach wins: its end nearer the
    swing box, and False (reported as ``swing_ok``)."""
    nlo, nhi = max(lo, slo), min(hi, shi)
    if nlo <= nhi:
        return nlo, nhi, True
    end = hi if shi > hi else lo
    return end, end, False


def _state_inputs(
    t: float,
    com_pos: object,
    com_vel: object,
    zmp: object,
    stance_zmp: object,
    stance_side: str,
    remaining: float,
    elapsed: float,
) -> tuple[float, tuple[float, ...], tuple[float, ...], tuple[float, ...], tuple[float, ...],
           float, float, float]:  # fmt: skip
    """The validated CoM state, ZMPs, side sign and times of a replan (:meth:`Replanner.replan`)."""
    return (
        check_range("t", t, -1e9, 1e9, unit="s"),
        _floats("com_pos", com_pos, 2, MAX_POSITION, "m"),
        _floats("com_vel", com_vel, 2, MAX_VELOCITY, "m/s"),
        _floats("zmp", zmp, 2, MAX_POSITION, "m"),
        _floats("stance_zmp", stance_zmp, 2, MAX_POSITION, "m"),
        float(check_side("stance_side", stance_side)),
        check_range("remaining", remaining, 1e-3, PERIOD_RANGE[1], unit="s"),
        check_range("elapsed", elapsed, 0.0, PERIOD_RANGE[1], unit="s"),
    )


def _trajectories(
    t: float, dur: np.ndarray, jm: np.ndarray, inputs: np.ndarray, omega: float, footholds: np.ndarray
) -> tuple[PiecewiseZmp, BoundedCom]:
    """The reference ZMP and bounded CoM from the CasADi map ``jm`` of (x_s(t), θ) (rows of
    ``inputs``, one column per axis) to the closed-form CoM data of :func:`_com_data`."""
    m1 = dur.size + 1
    data = jm.reshape(inputs.shape[0], 14 * m1).T @ inputs
    if not np.isfinite(data).all() or not np.isfinite(footholds).all():
        raise PlanningError(f"the feedback plan is not finite (footholds {footholds.tolist()} m)")
    rows_poly = 12 * m1
    poly = data[:rows_poly].reshape(m1, 4, 3, 2)
    gains = data[rows_poly:].reshape(m1, 2, 2)
    knots = t + np.concatenate([[0.0], np.cumsum(dur)])
    zmp = PiecewiseZmp._from_arrays(knots, np.ascontiguousarray(poly[:, :, 0, :]))
    return zmp, BoundedCom(knots, np.concatenate([dur, [np.inf]]), poly, gains, omega)


class Replanner:
    """Continuous replanning of the current step (module docstring).

    ``gait`` gives T (the nominal period of the later steps and of τ_nom), r (T_d = rT), d_ss and
    its lateral part, the swing apex, the number of planned steps n (``n_preview``, 1..20, the
    most recovery steps), the pendulum, and the nominal step (``step_length``, ``step_width``)
    that recovery plans return to. ``limits`` bounds every step. ``weights`` (w_T [1/s²], w_x,
    w_y [1/m²]) >= 0 weigh the free-time cost.
    """

    def __init__(
        self,
        gait: GaitParameters,
        limits: SteppingLimits | None = None,
        weights: tuple[float, float, float] = (1.0, 1.0, 1.0),
    ) -> None:
        if not isinstance(gait, GaitParameters):
            raise InvalidParameterError("gait", "a lipm_opt.GaitParameters", gait)
        limits = SteppingLimits() if limits is None else limits
        if not isinstance(limits, SteppingLimits):
            raise InvalidParameterError("limits", "a lipm_opt.feedback.SteppingLimits", limits)
        if gait.n_preview > 20:
            raise InvalidParameterError(
                "gait.n_preview", "an integer in [1, 20] for replanning", gait.n_preview
            )
        try:
            wt, wx, wy = weights
        except (TypeError, ValueError):
            raise InvalidParameterError(
                "weights", "three numbers (w_T, w_x, w_y) >= 0", weights
            ) from None
        self.weights = (
            check_range("weights[0]", wt, 0.0, 1e9),
            check_range("weights[1]", wx, 0.0, 1e9),
            check_range("weights[2]", wy, 0.0, 1e9),
        )
        self.gait = gait
        self.limits = limits
        self.n = gait.n_preview
        self.omega = gait.omega
        self.t_ds = gait.double_support_ratio * gait.period
        self.t_ss = gait.period - self.t_ds
        self._fns = midstep_functions(self.n)
        alt = (-1.0) ** np.arange(self.n)
        self._alt = alt
        dsx, dsl = gait.single_support_length, gait.lateral_single_support_length
        lim = limits
        self._lo_x = np.full(self.n, -lim.step_backward - dsx)
        self._hi_x = np.full(self.n, lim.step_forward - dsx)
        self._lo_y = np.full(self.n, lim.min_width - dsl)
        self._hi_y = np.full(self.n, lim.max_width - dsl)
        nom_x = min(max(gait.step_length, self._lo_x[0]), self._hi_x[0])
        nom_y = min(max(gait.step_width, self._lo_y[0]), self._hi_y[0])
        self._nominal = (nom_x, nom_y)
        for fn in (self._fns.maps, self._fns.gain, self._fns.grid, self._fns.zoom):
            fn.inputs[1][:] = self.t_ss
            fn.inputs[2][:] = self.t_ds
            fn.inputs[3][:] = self.omega

    # -------------------------------------------------------------------------------- solving
    def _solve(self, g: np.ndarray, tau: float, ctx: tuple) -> tuple[_AxisSolution, _AxisSolution, bool]:
        """Exact fixed-τ solve for the gain vector g (2n + 2,) of x_u*(t) = g · θ."""
        tx, ty, zx, zy, p0x, p0y, sign, wx, wy, pin_ = ctx
        n = self.n
        gait = self.gait
        b = g[2 + n :]
        gds = g[2 : 2 + n]
        s = sign * self._alt
        dsx = gait.single_support_length
        dsl = gait.lateral_single_support_length
        c_x = tx - g[0] * zx - g[1] * p0x - dsx * float(gds.sum())
        c_y = ty - g[0] * zy - g[1] * p0y - dsl * float(gds @ s)
        # Per-step bounds; the first landing also within the swing-speed box.
        reach = self.limits.max_swing_speed * tau
        lo_x, hi_x = self._lo_x.copy(), self._hi_x.copy()
        lo_y, hi_y = self._lo_y.copy(), self._hi_y.copy()
        sw_lo_x, sw_hi_x = wx - reach - p0x - dsx, wx + reach - p0x - dsx
        a1, a2 = sign * (wy - reach - p0y) - dsl, sign * (wy + reach - p0y) - dsl
        sw_lo_y, sw_hi_y = min(a1, a2), max(a1, a2)
        swing_ok = True
        for lo, hi, slo, shi in ((lo_x, hi_x, sw_lo_x, sw_hi_x), (lo_y, hi_y, sw_lo_y, sw_hi_y)):
            lo[0], hi[0], ok = _reach_box(lo[0], hi[0], slo, shi)
            swing_ok = swing_ok and ok
        if pin_ is not None:  # a known landing: the first step is where the foot is
            lo_x[0] = hi_x[0] = pin_[0]
            lo_y[0] = hi_y[0] = pin_[1]
            swing_ok = True
        sx = _solve_axis(b, c_x, lo_x, hi_x, self._nominal[0])
        sy = _solve_axis(b * s, c_y, lo_y, hi_y, self._nominal[1])
        return sx, sy, swing_ok

    def _cost(
        self, tau: float, tau_nom: float, sx: _AxisSolution, sy: _AxisSolution, beta: float
    ) -> float:
        wt, wx, wy = self.weights
        viol = (abs(sx.residual) + abs(sy.residual)) / beta
        ex = sx.x - self._nominal[0]
        ey = sy.x - self._nominal[1]
        dev_x = float(ex @ ex) / self.n
        dev_y = float(ey @ ey) / self.n
        return _RHO * viol + wt * (tau - tau_nom) ** 2 + wx * dev_x + wy * dev_y

    def _gain(self, tau: float) -> np.ndarray:
        fn = self._fns.gain
        fn.inputs[0][0] = tau
        return fn()[0].copy()

    def replan(
        self,
        t: float,
        com_pos: object,
        com_vel: object,
        zmp: object,
        stance_zmp: object,
        stance_side: str,
        remaining: float,
        elapsed: float,
        swing_pos: object,
        swing_vel: object = (0.0, 0.0, 0.0),
        swing_acc: object = (0.0, 0.0, 0.0),
        *,
        landing_height: float = 0.0,
        swing_yaw: tuple[float, float, float] = (0.0, 0.0, 0.0),
        landing_yaw: float | None = None,
        free_time: bool = False,
        landing: object | None = None,
        swing_height: float | None = None,
    ) -> FeedbackPlan:
        """Replan the current step at absolute time ``t`` [s] of its single support.

        Parameters
        ----------
        com_pos, com_vel:
            Measured (or estimated) CoM (x, y) [m], [m/s], world frame.
        zmp:
            (x, y) reference ZMP at t [m] (where the current single-support piece is).
        stance_zmp:
            (x, y) ZMP origin p_0 of the stance foot [m]: the travel ends at p_0 + d_ss.
        stance_side:
            ``"left"`` or ``"right"`` (the swing foot lands on the other side, y < p_0 for left).
        remaining:
            τ: the remaining single-support time [s] in [1e-3, 10] (the nominal when free).
        elapsed:
            Time since lift-off [s] in [0, 10].
        swing_pos, swing_vel, swing_acc:
            Swing foot (x, y, z) [m], [m/s], [m/s²] now (the retargeted swing starts there).
        landing_height:
            z of the landing [m] in [-10, 10].
        swing_yaw, landing_yaw:
            Current swing-foot (yaw [rad], rate, acceleration); landing yaw (default: current).
        free_time:
            False: τ = ``remaining`` (case II path). True: τ free (module docstring).
        landing:
            (x, y) [m] of a first landing that is already known (the swing foot touched down
            there): the first step is pinned to it, whatever the reach bounds, and the later
            steps take up the boundedness condition (the k >= 2 recoveries); fixed τ only.
        swing_height:
            Apex of the retargeted swing above ``landing_height`` [m] in [0, 10] (default the
            gait's ``swing_height``; :func:`retarget_swing`).
        """
        lim = self.limits
        t, (x, y), (vx, vy), (zx, zy), (p0x, p0y), sign, tau_nom, el = _state_inputs(
            t, com_pos, com_vel, zmp, stance_zmp, stance_side, remaining, elapsed
        )
        wpos, wvel, wacc, z1, h, yaw, y1 = self._swing_inputs(
            swing_pos, swing_vel, swing_acc, landing_height, swing_height, swing_yaw, landing_yaw
        )
        omega = self.omega
        tx, ty = x + vx / omega, y + vy / omega
        pin_ = None
        if landing is not None:
            if free_time:
                raise InvalidParameterError("free_time", "False with a known landing", free_time)
            lx, ly = _floats("landing", landing, 2, MAX_POSITION, "m")
            gait = self.gait
            pin_ = (
                lx - p0x - gait.single_support_length,
                sign * (ly - p0y) - gait.lateral_single_support_length,
            )
        ctx = (tx, ty, zx, zy, p0x, p0y, sign, wpos[0], wpos[1], pin_)
        t_min, t_max = lim.period_bounds
        if free_time and tau_nom <= lim.min_remaining_time:
            free_time = False  # too close to touchdown to retime: the landing time stays
        if not free_time:
            tau = tau_nom
            g = self._gain(tau)
            sx, sy, swing_ok = self._solve(g, tau, ctx)
            timing_ok = t_min - 1e-12 <= el + tau + self.t_ds <= t_max + 1e-12  # reported only
        else:
            lo = max(lim.min_remaining_time, t_min - el - self.t_ds)
            hi = t_max - el - self.t_ds
            timing_ok = hi >= lo  # else T_max is already out of reach: land as soon as allowed
            hi = max(hi, lo)
            tau, g, sx, sy, swing_ok = self._free_time(lo, hi, tau_nom, ctx)
        return self._build(t, tau, el, g, sx, sy, swing_ok, timing_ok, bool(free_time), ctx,
                           (x, y, vx, vy), stance_side, wpos, wvel, wacc, z1, h, yaw, y1)  # fmt: skip

    def _swing_inputs(
        self,
        swing_pos: object,
        swing_vel: object,
        swing_acc: object,
        landing_height: float,
        swing_height: float | None,
        swing_yaw: object,
        landing_yaw: float | None,
    ) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...], float, float,
               tuple[float, ...], float]:  # fmt: skip
        """The validated swing state, landing height, apex and yaws of a replan."""
        wpos = _floats("swing_pos", swing_pos, 3, MAX_POSITION, "m")
        wvel = _floats("swing_vel", swing_vel, 3, MAX_VELOCITY, "m/s")
        wacc = _floats("swing_acc", swing_acc, 3, 1e4, "m/s^2")
        z1 = check_range("landing_height", landing_height, -10.0, 10.0, unit="m")
        h = self.gait.swing_height if swing_height is None else swing_height
        h = check_range("swing_height", h, 0.0, MAX_LENGTH, unit="m")
        yaw = _floats("swing_yaw", swing_yaw, 3, 1e4)
        y1 = yaw[0] if landing_yaw is None else check_finite("landing_yaw", landing_yaw)
        return wpos, wvel, wacc, z1, h, yaw, y1

    def replan_stop(
        self,
        t: float,
        com_pos: object,
        com_vel: object,
        zmp: object,
        stance_zmp: object,
        stance_side: str,
        remaining: float,
        elapsed: float,
        swing_pos: object,
        swing_vel: object = (0.0, 0.0, 0.0),
        swing_acc: object = (0.0, 0.0, 0.0),
        *,
        stance_foot: object | None = None,
        landing_height: float = 0.0,
        swing_yaw: tuple[float, float, float] = (0.0, 0.0, 0.0),
        landing_yaw: float | None = None,
        landing: object | None = None,
        current_landing: object | None = None,
        swing_height: float | None = None,
    ) -> FeedbackPlan:
        """Replan the stop step (:func:`lipm_opt.plan_stop`) at absolute time ``t`` [s] of its
        single support: the landing L and the ZMP p_f over which the CoM comes to rest.

        The layout is plan_stop's from the instant t (:func:`midstop_functions`): the ZMP linear
        from the current reference ZMP z(t) to p_0 + d_ss over the remaining τ, then the transfer
        (``gait.stop_transfer_time``, default rT) to p_f, held. The boundedness condition (2.16)
        x_u*(t) = x_c(t) + ẋ_c(t)/ω is affine in p_f per axis, x_u*(t) = g_z z(t) + g_p p_0 +
        g_d d_ss + g_f p_f, so the p_f that brings the CoM to rest is one division. As in
        plan_stop the CoM comes to rest between the feet: per axis, the resting ZMP p_f lies in
        the band [b, 1 - b] (b = 1/4) of the way from the stance foot F to the landing L. The
        landing is the ``current_landing`` (the swing's target) when p_f falls in its band, else
        the nearest L whose band holds p_f (without ``current_landing``: L = 2 p_f - F, the CoM
        midway, plan_stop's rule), so that a capture-point error moves the landing by 4/3 of
        its share of p_f at most, not by twice it. L is then kept within the limits (forward /
        backward reach, width in [min_width, max_width] toward the swing side: no cross-over)
        and the swing-speed box |L - w(t)| <= v_sw τ (the reach wins where they miss each other,
        ``swing_ok`` False). A p_f that the band of the bounded L cannot hold (e.g. a lateral push
        toward the stance leg beyond what the minimum width allows) makes the plan infeasible
        with its violation reported, p_f at the band's edge, and its reference CoM the bounded
        one (as in :meth:`replan`). The remaining time is fixed (the stop step keeps its
        touchdown time). Beyond the thesis, which plans the stop step once.

        Arguments as in :meth:`replan`; ``stance_foot`` (x, y) F [m] defaults to ``stance_zmp``;
        ``current_landing`` (x, y) [m] is the swing's current target; ``landing`` (x, y) [m] pins L
        where the foot touched down (the transfer and the rest are replanned on it).
        ``footholds`` is L (1, 2); the plan's ZMP ends at p_f (``plan.zmp(plan.end)``).
        """
        lim, gait, omega = self.limits, self.gait, self.omega
        t, (x, y), (vx, vy), (zx, zy), (p0x, p0y), sign, tau, el = _state_inputs(
            t, com_pos, com_vel, zmp, stance_zmp, stance_side, remaining, elapsed
        )
        wpos, wvel, wacc, z1, h, yaw, y1 = self._swing_inputs(
            swing_pos, swing_vel, swing_acc, landing_height, swing_height, swing_yaw, landing_yaw
        )
        fx, fy = (p0x, p0y) if stance_foot is None else _floats(
            "stance_foot", stance_foot, 2, MAX_POSITION, "m"
        )  # fmt: skip
        t_tr = (
            gait.double_support_ratio * gait.period
            if gait.stop_transfer_time is None
            else gait.stop_transfer_time
        )
        fn = midstop_functions().maps
        fn.inputs[0][0] = tau
        fn.inputs[1][0] = t_tr
        fn.inputs[2][0] = omega
        dur, jm, g = (o.copy() for o in fn())
        gz, gp, gd, gf = g.reshape(-1).tolist()
        ds = (gait.single_support_length, sign * gait.lateral_single_support_length)
        target = (x + vx / omega, y + vy / omega)
        foot = (fx, fy)
        # the resting ZMP that meets (2.16) exactly, per axis
        need = [
            (target[i] - gz * z - gp * p - gd * d) / gf
            for i, (z, p, d) in enumerate(((zx, p0x, ds[0]), (zy, p0y, ds[1])))
        ]
        reach = lim.max_swing_speed * tau
        # the swing side is sign (2.33's first lateral shift): L_y = p_0,y + sign w, w the width
        widths = sorted((p0y + sign * lim.min_width, p0y + sign * lim.max_width))
        boxes = ((p0x - lim.step_backward, p0x + lim.step_forward), tuple(widths))
        swing_ok = True
        b = _REST_BAND
        if landing is not None:
            land = list(_floats("landing", landing, 2, MAX_POSITION, "m"))
        else:
            if current_landing is None:  # plan_stop's rule: the CoM rests midway
                land = [2.0 * need[0] - foot[0], 2.0 * need[1] - foot[1]]
            else:
                land = list(_floats("current_landing", current_landing, 2, MAX_POSITION, "m"))
            for i in range(2):
                # the step s = L - F nearest to the current one with the need in the band
                # [b s, (1 - b) s] between the feet
                u = need[i] - foot[i]
                s_lo, s_hi = sorted((u / (1.0 - b), u / b))
                step = min(max(land[i] - foot[i], s_lo), s_hi)
                lo, hi, ok = _reach_box(*boxes[i], wpos[i] - reach, wpos[i] + reach)
                swing_ok = swing_ok and ok
                land[i] = min(max(foot[i] + step, lo), hi)
        # the resting ZMP in the band between the feet nearest to the need
        rest = [0.0, 0.0]
        for i in range(2):
            s_i = land[i] - foot[i]
            a_i, b_i = sorted((b * s_i, (1.0 - b) * s_i))
            rest[i] = foot[i] + min(max(need[i] - foot[i], a_i), b_i)
        violation = np.array([gf * (rest[0] - need[0]), gf * (rest[1] - need[1])])
        scale = 1e-12 * (1.0 + abs(target[0]) + abs(target[1]))
        feasible = bool(np.all(np.abs(violation) <= scale))
        tgt = np.array(target)
        vref = np.array([vx, vy]) if feasible else omega * (tgt + violation - np.array([x, y]))
        inputs = np.array([(x - vref[0] / omega, y - vref[1] / omega), (zx, zy), (p0x, p0y), ds, rest])
        lnd = np.array(land)
        footholds = lnd[None, :]
        zmp_tr, com = _trajectories(t, dur.reshape(-1), jm, inputs, omega, footholds)
        swing = _retarget(t, tau, el, wpos, wvel, wacc, lnd, z1, h, yaw, y1)
        t_min, t_max = lim.period_bounds
        period = el + tau + t_tr
        step = lnd - np.array([p0x, p0y])
        return FeedbackPlan(
            t0=t,
            remaining=tau,
            period=period,
            shifts=(step - np.array(ds))[None, :],
            footholds=footholds,
            landing=lnd,
            steps=step[None, :],
            stance_sides=(stance_side,),
            xu_target=tgt,
            violation=violation,
            feasible=feasible,
            recovery_steps=(0, 0),
            swing_ok=swing_ok,
            timing_ok=t_min - 1e-12 <= period <= t_max + 1e-12,
            free_time=False,
            com_ref_velocity0=vref,
            zmp_trajectory=zmp_tr,
            com_trajectory=com,
            swing_trajectory=swing,
        )

    def _batch_axis(
        self, b: np.ndarray, c: np.ndarray, lo: np.ndarray, hi: np.ndarray, nominal: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`_solve_axis` for a batch of rows (N, n), except the k >= 2 recoveries.

        Returns (x (N, n), residual (N,), exact (N,)): ``exact`` False marks the rows whose first
        feasible layout is a k >= 2 recovery (their x is a placeholder; they take the exact QP).
        """
        n = b.shape[1]
        u = c / b.sum(axis=1)
        uniform = (lo.max(axis=1) <= u) & (u <= hi.min(axis=1))
        fixed = np.clip(nominal, lo, hi)
        bl, bh = b * lo, b * hi
        low, high = np.minimum(bl, bh), np.maximum(bl, bh)
        x = np.repeat(u[:, None], n, axis=1)
        done = uniform.copy()
        exact = np.ones(u.shape[0], dtype=bool)
        for k in range(1, n + 1):
            rest = c - (b[:, k:] * fixed[:, k:]).sum(axis=1)
            feas = ~done & (low[:, :k].sum(axis=1) <= rest) & (rest <= high[:, :k].sum(axis=1))
            if k == 1:
                x[feas] = fixed[feas]
                x[feas, 0] = rest[feas] / b[feas, 0]
            else:
                exact &= ~feas
            done |= feas
        none = ~done
        if none.any():
            top = c > high.sum(axis=1)
            vertex = np.where(top[:, None], np.where(b > 0, hi, lo), np.where(b > 0, lo, hi))
            x[none] = vertex[none]
        residual = np.where(uniform, 0.0, (b * x).sum(axis=1) - c)
        return x, residual, exact

    def _batch_costs(
        self, taus: np.ndarray, gains: np.ndarray, tau_nom: float, ctx: tuple
    ) -> tuple[np.ndarray, np.ndarray]:
        """The free-time cost of :meth:`_cost` for a batch of τ (``exact`` False: recompute)."""
        tx, ty, zx, zy, p0x, p0y, sign, wx, wy, _ = ctx
        n, gait = self.n, self.gait
        b = gains[:, 2 + n :]
        gds = gains[:, 2 : 2 + n]
        s = sign * self._alt
        dsx, dsl = gait.single_support_length, gait.lateral_single_support_length
        c_x = tx - gains[:, 0] * zx - gains[:, 1] * p0x - dsx * gds.sum(axis=1)
        c_y = ty - gains[:, 0] * zy - gains[:, 1] * p0y - dsl * (gds @ s)
        reach = self.limits.max_swing_speed * taus
        rows = taus.shape[0]
        bounds = []
        for lo1, hi1, slo, shi in (
            (self._lo_x, self._hi_x, wx - reach - p0x - dsx, wx + reach - p0x - dsx),
            (self._lo_y, self._hi_y, *np.sort([sign * (wy - reach - p0y) - dsl,
                                               sign * (wy + reach - p0y) - dsl], axis=0)),
        ):  # fmt: skip
            lo = np.repeat(lo1[None, :], rows, axis=0)
            hi = np.repeat(hi1[None, :], rows, axis=0)
            nlo, nhi = np.maximum(lo[:, 0], slo), np.minimum(hi[:, 0], shi)
            empty = nlo > nhi
            pick = np.where(shi > hi[:, 0], hi[:, 0], lo[:, 0])
            lo[:, 0] = np.where(empty, pick, nlo)
            hi[:, 0] = np.where(empty, pick, nhi)
            bounds.append((lo, hi))
        x_x, r_x, e_x = self._batch_axis(b, c_x, *bounds[0], self._nominal[0])
        x_y, r_y, e_y = self._batch_axis(b * s, c_y, *bounds[1], self._nominal[1])
        beta = np.abs(b.sum(axis=1))
        beta[beta == 0.0] = 1.0
        wt, wxw, wyw = self.weights
        cost = (
            _RHO * (np.abs(r_x) + np.abs(r_y)) / beta
            + wt * (taus - tau_nom) ** 2
            + wxw * ((x_x - self._nominal[0]) ** 2).mean(axis=1)
            + wyw * ((x_y - self._nominal[1]) ** 2).mean(axis=1)
        )
        return cost, e_x & e_y

    def _free_time(
        self, lo: float, hi: float, tau_nom: float, ctx: tuple
    ) -> tuple[float, np.ndarray, _AxisSolution, _AxisSolution, bool]:
        def evaluate(tau: float, g: np.ndarray) -> tuple[float, tuple]:
            sx, sy, ok = self._solve(g, tau, ctx)
            beta = abs(float(g[2 + self.n :].sum())) or 1.0
            return self._cost(tau, tau_nom, sx, sy, beta), (tau, g, sx, sy, ok)

        if hi - lo < 1e-9:
            g = self._gain(lo)
            return evaluate(lo, g)[1]
        best = None
        fn, count, a, b = self._fns.grid, _N_GRID, lo, hi
        for _ in range(_N_LEVELS + 1):
            taus = np.linspace(a, b, count)
            fn.inputs[0][:] = taus
            gains = fn()[0].reshape(count, -1).copy()
            costs, exact = self._batch_costs(taus, gains, tau_nom, ctx)
            # Rows with a final batch cost: only the best needs its solution; the k >= 2
            # recovery rows take the exact QP one by one.
            rows = np.nonzero(~exact)[0].tolist()
            if exact.any():
                rows.append(int(np.argmin(np.where(exact, costs, np.inf))))
            for i in rows:
                cand = evaluate(float(taus[i]), gains[i])
                if best is None or cand[0] < best[0]:
                    best = cand
            cell = (b - a) / (count - 1)
            centre = best[1][0]
            a, b = max(lo, centre - cell), min(hi, centre + cell)
            fn, count = self._fns.zoom, _N_ZOOM
        assert best is not None
        return best[1]

    def _build(
        self,
        t: float,
        tau: float,
        elapsed: float,
        g: np.ndarray,
        sx: _AxisSolution,
        sy: _AxisSolution,
        swing_ok: bool,
        timing_ok: bool,
        free_time: bool,
        ctx: tuple,
        state: tuple[float, float, float, float],
        stance_side: str,
        wpos: Sequence[float],
        wvel: Sequence[float],
        wacc: Sequence[float],
        z1: float,
        h: float,
        yaw: Sequence[float],
        y1: float,
    ) -> FeedbackPlan:
        tx, ty, zx, zy, p0x, p0y, sign, _, _, _ = ctx
        n, gait, omega = self.n, self.gait, self.omega
        s = sign * self._alt
        shifts = np.column_stack([sx.x, s * sy.x])
        ds = np.column_stack(
            [np.full(n, gait.single_support_length), s * gait.lateral_single_support_length]
        )
        steps = ds + shifts
        footholds = np.array([p0x, p0y]) + np.cumsum(steps, axis=0)
        violation = np.array([sx.residual, sy.residual])
        feasible = sx.feasible and sy.feasible
        fn = self._fns.maps
        fn.inputs[0][0] = tau
        dur, jm, _ = fn()
        n_theta = 2 * n + 2
        x, y, vx, vy = state
        target = np.array([tx, ty])
        if feasible:
            vref = np.array([vx, vy])
        else:
            vref = omega * (target + violation - np.array([x, y]))
        inputs = np.empty((n_theta + 1, 2))
        inputs[0] = (x - vref[0] / omega, y - vref[1] / omega)  # x_s(t)
        inputs[1] = (zx, zy)
        inputs[2] = (p0x, p0y)
        inputs[3 : 3 + n] = ds
        inputs[3 + n :] = shifts
        zmp, com = _trajectories(t, dur, jm, inputs, omega, footholds)
        swing = _retarget(t, tau, elapsed, wpos, wvel, wacc, footholds[0], z1, h, yaw, y1)
        first = 0 if stance_side == "left" else 1
        sides = tuple(("left", "right")[(first + k) % 2] for k in range(n))
        return FeedbackPlan(
            t0=t,
            remaining=tau,
            period=elapsed + tau + self.t_ds,
            shifts=shifts,
            footholds=footholds,
            landing=footholds[0],
            steps=steps,
            stance_sides=sides,
            xu_target=target,
            violation=violation,
            feasible=feasible,
            recovery_steps=(sx.recovery, sy.recovery),
            swing_ok=swing_ok,
            timing_ok=timing_ok,
            free_time=free_time,
            com_ref_velocity0=vref,
            zmp_trajectory=zmp,
            com_trajectory=com,
            swing_trajectory=swing,
        )


# --------------------------------------------------------------------------------- speed commands
@dataclass(frozen=True)
class SpeedStep:
    """Result of :func:`period_for_speed`."""

    speed: float
    """Commanded speed v [m/s]."""
    period: float
    """Chosen step period T [s]."""
    step_length: float
    """d = v T [m] (2.24)."""
    exact: bool
    """True when T is a root of (2.31) in [T_min, T_max] (with |d| within the forward reach);
    False: no such root, T minimises |x_u*(0, T) - target| on a 240-point grid of the window
    (reported)."""
    residual: float
    """x_u*(0, T) - target at the chosen T [m]."""
    roots: tuple[float, ...]
    """All roots of (2.31) in the search range [s] (empty when none)."""
    plan: PeriodSolution | None = None
    """The case I ZMP and CoM of the chosen root (:func:`lipm_opt.solve_period`) when ``exact``
    and not a stop request; None otherwise."""


def period_for_speed(
    gait: GaitParameters,
    speed: float,
    limits: SteppingLimits,
    com_pos: float,
    com_vel: float,
    zmp0: float,
    *,
    zmp_vel0: float = 0.0,
    min_speed: float = 0.02,
) -> SpeedStep:
    """A step's period for the commanded sagittal ``speed`` [m/s] by case I (2.31), d = vT.

    From the CoM position [m] and velocity [m/s] and the ZMP [m] (and its slope [m/s]) at the
    start of the step (the case I layout starts with the double support, r = gait's), the
    smallest root T of x_u*(0, T) = x_c + ẋ_c/ω in [T_min, T_max] of ``limits`` whose step
    |vT| <= ``limits.step_forward`` is returned (``exact``). Without one the period in that window
    with the least |residual| is returned, ``exact`` False. Below ``min_speed`` [m/s] (>= 0) the
    speed counts as a stop request: T = gait.period, d = 0, ``exact`` True and the residual of
    that layout reported.
    """
    if not isinstance(gait, GaitParameters):
        raise InvalidParameterError("gait", "a lipm_opt.GaitParameters", gait)
    if not isinstance(limits, SteppingLimits):
        raise InvalidParameterError("limits", "a lipm_opt.feedback.SteppingLimits", limits)
    v = check_range("speed", speed, -MAX_VELOCITY, MAX_VELOCITY, unit="m/s")
    vmin = check_range("min_speed", min_speed, 0.0, MAX_VELOCITY, unit="m/s")
    x0 = check_range("com_pos", com_pos, -MAX_POSITION, MAX_POSITION, unit="m")
    xd0 = check_range("com_vel", com_vel, -MAX_VELOCITY, MAX_VELOCITY, unit="m/s")
    p0 = check_range("zmp0", zmp0, -MAX_POSITION, MAX_POSITION, unit="m")
    pv0 = check_range("zmp_vel0", zmp_vel0, -MAX_VELOCITY, MAX_VELOCITY, unit="m/s")
    t_min, t_max = limits.period_bounds
    r, ds, n = gait.double_support_ratio, gait.single_support_length, gait.n_preview
    target = x0 + xd0 / gait.omega
    fns = case1_functions(n)

    def residual(period: float, vv: float) -> float:
        fns.scalar.inputs[0][0] = period
        fns.scalar.inputs[1][:] = (vv, r, ds, gait.omega, p0, pv0)
        return float(fns.scalar()[0][0]) - target

    if abs(v) < vmin:
        return SpeedStep(v, gait.period, 0.0, True, residual(gait.period, 0.0), ())
    if abs(v) * t_min > limits.step_forward:
        t_hi = t_min
    else:
        t_hi = min(t_max, limits.step_forward / abs(v))
    roots: tuple[float, ...] = ()
    try:
        sol = solve_period(
            gait.lip, v, r, ds, n, x0, xd0, p0, zmp_vel0=pv0, period_min=t_min, period_max=t_hi,
            search_range=(0.05, 20.0),
        )  # fmt: skip
        return SpeedStep(v, sol.period, v * sol.period, True, residual(sol.period, v), sol.roots, sol)
    except NoFeasibleRootError as exc:
        roots = exc.roots
    except NoRootError:
        roots = ()
    grid = np.linspace(t_min, t_hi, fns.n_grid)  # one mapped CasADi call
    fns.grid.inputs[0][:] = grid
    fns.grid.inputs[1][:] = (v, r, ds, gait.omega, p0, pv0)
    res = fns.grid()[0] - target
    i = int(np.argmin(np.abs(res)))
    return SpeedStep(v, float(grid[i]), v * float(grid[i]), False, float(res[i]), roots)


class SpeedProfile:
    """A commanded speed over time: (time [s], speed [m/s]) pairs, linear in between, held outside.

    Times strictly increasing, finite, >= 0; speeds in [-10, 10] m/s. :meth:`parse` reads the CLI
    form ``"0:0,2:0.5,6:0.1,8:0"`` (its errors name the flag).
    """

    __slots__ = ("speeds", "times")

    def __init__(self, points: Sequence[tuple[float, float]], name: str = "points") -> None:
        try:
            pts = [(float(a), float(b)) for a, b in points]
        except (TypeError, ValueError):
            raise InvalidParameterError(
                name, "a sequence of (time [s], speed [m/s]) pairs", points
            ) from None
        if not pts:
            raise InvalidParameterError(name, "at least one (time [s], speed [m/s]) pair", points)
        times = np.array([p[0] for p in pts])
        speeds = np.array([p[1] for p in pts])
        if not np.all(np.isfinite(times)) or times[0] < 0.0 or np.any(np.diff(times) <= 0.0):
            raise InvalidParameterError(name, "times [s] finite, >= 0 and strictly increasing", points)
        if not np.all(np.isfinite(speeds)) or np.abs(speeds).max() > MAX_VELOCITY:
            raise InvalidParameterError(
                name, f"speeds in [-{MAX_VELOCITY:g}, {MAX_VELOCITY:g}] m/s", points
            )
        self.times = times
        self.speeds = speeds

    @classmethod
    def parse(cls, text: str, name: str = "--speed-profile") -> SpeedProfile:
        """``"t0:v0,t1:v1,..."`` (times [s], speeds [m/s]) -> a profile; errors name ``name``."""
        allowed = "comma-separated time:speed pairs [s:m/s], e.g. 0:0,2:0.5,6:0.1,8:0"
        if not isinstance(text, str) or not text.strip():
            raise InvalidParameterError(name, allowed, text)
        pts = []
        for item in text.split(","):
            parts = item.split(":")
            if len(parts) != 2:
                raise InvalidParameterError(name, allowed, text)
            try:
                pts.append((float(parts[0]), float(parts[1])))
            except ValueError:
                raise InvalidParameterError(name, allowed, text) from None
        return cls(pts, name)

    def speed(self, t: float) -> float:
        """Commanded speed [m/s] at time t [s] (finite)."""
        tt = check_finite("t", t)
        return float(np.interp(tt, self.times, self.speeds))

    def __call__(self, t: float) -> float:
        return self.speed(t)

    @property
    def end(self) -> float:
        """Time of the last pair [s]; the last speed holds afterwards."""
        return float(self.times[-1])
