"""Per-step replanning (4.3.1.1, 4.3.1.2): the step, the ZMP, the CoM and the swing foot.

At the start of every step, from the measured CoM (x, y) position and velocity and the current
stance ZMP, case II (:mod:`lipm_opt.step_length`) gives the step lengths (Δx, Δy) of n preview
steps whose ZMP keeps the CoM bounded; the landing point of a step is the planned ZMP at its end
(4.3.1.2) and the first step's swing foot follows the quintics of tables 4.3 and 4.4.

Velocity policies (the initial CoM velocity of the reference):

* ``"measured"``: the measured velocity, true feedback; the reference starts at the measured
  position and velocity and the step absorbs the error.
* ``"thesis"`` (4.15): the reference starts at the measured position only, with a designed
  velocity ẋ_ref = ω (x_zmp(t_0) - x_c(t_0) + o). The offset o is a step-length knob (a gain of
  about 1/β ≈ 50 with the thesis gait), so by default it is derived from the desired step length:
  o = x_u*(0; Δ_desired) - x_zmp(t_0) through the affine map (2.33), and the step is exactly the
  desired one for any T, r, d_ss, h. ``GaitParameters.thesis_offsets = (0.0175, 0.0043)`` uses the
  literal offsets of (4.15) instead (x forward; y toward the swing side), which give Δx ≈ 0.19 m,
  Δy ≈ 0.21 m only at T = 1 s, r = 0.1, d_ss = 0.05 m, h = 0.59 m.

Reach rule (what a user should expect): a plan never puts a foot out of reach. Every planned
double-support shift obeys |Δx| <= ``GaitParameters.reach[0]`` (0.8 m by default) and |Δy| <=
``reach[1]`` (0.6 m), and the optional ``step_length_bounds`` / ``step_width_bounds`` inside that.
The equal-step solution is kept if inside them; otherwise the nearest bound is taken and the
remaining boundedness violation is reported in ``StepPlan.violation`` with ``StepPlan.feasible``
False (the state cannot be caught within reach); the reference then starts at the measured
position with velocity ω (x_u*(0) - x_c(0)). Example: from rest with the CoM at the origin, the
stance ZMP 0.1 m to its left and ``GaitParameters()`` (measured policy), the unbounded solution is
a 4.87 m sideways step; the plan now lands 0.6 m to the side and says ``feasible=False``. From rest
the ``thesis`` policy plans the desired step (0.2 m, 0.2 m), feasible. Inputs have physical ranges
(:mod:`lipm_opt.errors`: positions within 1 km, velocities within 10 m/s, per-step lengths within
1 m) and every output is finite or a typed error is raised. With ``period_bounds`` the period is
free too and the step comes from :func:`lipm_opt.constrained.solve_constrained` (IPOPT, milliseconds).

:func:`plan_stop` ends a walk: one last step whose double support takes the ZMP to the midpoint
between the stance foot and the landed foot, where it stays; the CoM converges there at rest.

Turning (beyond the thesis): :func:`plan_in_heading` plans a step (or the stop step) in the frame
yawed by the stance foot's heading ψ and returns a :class:`HeadingPlan`, queried in the world
like a StepPlan; the LIPM is isotropic, so the world plan is the straight plan rotated by R_z(ψ).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .com import BoundedCom
from .constrained import solve_constrained
from .errors import (
    GRAVITY_RANGE,
    HEIGHT_RANGE,
    MAX_LENGTH,
    MAX_POSITION,
    MAX_STEPS,
    MAX_VELOCITY,
    PERIOD_RANGE,
    InvalidParameterError,
    PlanningError,
    check_finite,
    check_int,
    check_range,
    check_side,
    check_vector,
    check_zmp_speed,
)
from .lipm import Lipm
from .step_length import _cached_model, case2_model, solve_affine
from .swing import MAX_CRUISE, SwingTrajectory, _make_swing, cruise_for_speed, quintic_swing
from .zmp import PiecewiseZmp

__all__ = [
    "GaitParameters",
    "HeadingPlan",
    "HeadingSwing",
    "StepPlan",
    "plan_in_heading",
    "plan_step",
    "plan_stop",
]

VelocityPolicy = Literal["measured", "thesis"]
_SIDES = ("left", "right")


def _pair(
    name: str, value: tuple[float, float] | None, low: float, high: float = math.inf, unit: str = "m"
) -> tuple[float, float] | None:
    if value is None:
        return None
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise InvalidParameterError(name, "a pair (lower, upper) with lower <= upper", value) from None
    lo = check_range(f"{name}[0]", lo, low, high, unit=unit)
    hi = check_range(f"{name}[1]", hi, lo, high, unit=unit)
    return lo, hi


@dataclass(frozen=True)
class GaitParameters:
    """Gait of the replanner (tables 4.1, 4.5; 4.3.1.2), SI units.

    The desired step (``step_length``, ``step_width``) is what the ``thesis`` policy plans exactly;
    it is also the nominal of the constrained variants. Every field has a physical range (stated
    per field); ``reach`` bounds every planned step (module docstring, "Reach rule").
    """

    period: float = 1.0
    """Step period T [s], in [0.05, 10]."""
    double_support_ratio: float = 0.1
    """r = T_ds / T, in (0, 1), with the single-support ZMP speed |d_ss| / (T (1 - r)) <= 10 m/s."""
    single_support_length: float = 0.05
    """d_ss, forward ZMP travel inside the stance foot during single support [m], in [-1, 1]."""
    lateral_single_support_length: float = 0.0
    """Lateral ZMP travel in single support [m], positive toward the swing side, in [-1, 1]."""
    swing_height: float = 0.05
    """Swing apex h_sw above the landing height [m], in [0, 1] (table 4.4)."""
    swing_cruise: float = 0.0
    """Fraction of the swing at constant horizontal speed [-], in [0, 0.9]
    (:mod:`lipm_opt.swing`'s cruise variant; 0: the thesis' quintic). Used when
    ``swing_speed_limit`` is None."""
    swing_speed_limit: float | None = None
    """Peak horizontal swing-foot speed [m/s] in (0, 10], or None: each swing's cruise fraction is
    then :func:`lipm_opt.swing.cruise_for_speed` of its distance and duration (the quintic while
    that stays within the limit)."""
    n_preview: int = 3
    """Number of planned steps n, in [1, 200] (only the first is executed)."""
    com_height: float = 0.59
    """LIPM height h_0 [m], in [0.01, 10]."""
    gravity: float = 9.81
    """g [m/s²], in [0.1, 100]."""
    step_length: float = 0.2
    """Desired Δx, the double-support ZMP shift forward [m] (thesis policy, nominal), within
    ±reach[0]."""
    step_width: float = 0.2
    """Desired |Δy|, the lateral ZMP shift between the feet [m] (thesis policy, nominal), in
    [0, reach[1]]."""
    velocity_policy: VelocityPolicy = "measured"
    """"measured" (feedback) or "thesis" (designed initial velocity, 4.15)."""
    thesis_offsets: tuple[float, float] | None = None
    """Literal (4.15) offsets (o_x, o_y) [m], e.g. (0.0175, 0.0043), each in [-1, 1]; None
    derives them."""
    step_length_bounds: tuple[float, float] | None = None
    """(lower, upper) on Δx [m], within ±reach[0]."""
    step_width_bounds: tuple[float, float] | None = None
    """(lower, upper) on |Δy| [m], within [0, reach[1]]."""
    period_bounds: tuple[float, float] | None = None
    """(lower, upper) on T [s] within [0.05, 10]: makes the period a free variable (IPOPT, slow)."""
    stop_transfer_time: float | None = None
    """Duration of the final ZMP transfer of :func:`plan_stop` [s] in (0, 10] (default rT)."""
    landing_height: float | None = None
    """Swing landing z [m] in [-10, 10]; None lands at the swing start height (flat ground)."""
    reach: tuple[float, float] = (0.8, 0.6)
    """(forward, lateral) reach [m]: |Δx| <= reach[0], |Δy| <= reach[1] for every planned step;
    each in (0, 1]. A plan that needs more is clipped there and reported infeasible."""

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        try:
            rx, ry = self.reach
        except (TypeError, ValueError):
            raise InvalidParameterError(
                "reach", f"a pair (forward, lateral) in (0, {MAX_LENGTH:g}] m", self.reach
            ) from None
        rx = check_range("reach[0]", rx, 0.0, MAX_LENGTH, low_open=True, unit="m")
        ry = check_range("reach[1]", ry, 0.0, MAX_LENGTH, low_open=True, unit="m")
        set_(self, "reach", (rx, ry))
        set_(self, "period", check_range("period", self.period, *PERIOD_RANGE, unit="s"))
        set_(
            self,
            "double_support_ratio",
            check_range(
                "double_support_ratio",
                self.double_support_ratio,
                0.0,
                1.0,
                low_open=True,
                high_open=True,
            ),
        )
        set_(
            self,
            "single_support_length",
            check_range(
                "single_support_length", self.single_support_length, -MAX_LENGTH, MAX_LENGTH, unit="m"
            ),
        )
        set_(
            self,
            "lateral_single_support_length",
            check_range(
                "lateral_single_support_length",
                self.lateral_single_support_length,
                -MAX_LENGTH,
                MAX_LENGTH,
                unit="m",
            ),
        )
        for travel in (self.single_support_length, self.lateral_single_support_length):
            check_zmp_speed(self.double_support_ratio, self.period, travel)
        if self.period * (1.0 - self.double_support_ratio) < 0.01:
            raise InvalidParameterError(
                "double_support_ratio",
                f"at most 1 - 0.01 s / T = {1.0 - 0.01 / self.period:.6g} (a swing of >= 10 ms)",
                self.double_support_ratio,
            )
        set_(
            self,
            "swing_height",
            check_range("swing_height", self.swing_height, 0.0, MAX_LENGTH, unit="m"),
        )
        set_(
            self,
            "swing_cruise",
            check_range("swing_cruise", self.swing_cruise, 0.0, MAX_CRUISE, unit="-"),
        )
        if self.swing_speed_limit is not None:
            set_(
                self,
                "swing_speed_limit",
                check_range(
                    "swing_speed_limit", self.swing_speed_limit, 0.0, MAX_VELOCITY, low_open=True,
                    unit="m/s",
                ),
            )  # fmt: skip
        set_(self, "n_preview", check_int("n_preview", self.n_preview, 1, MAX_STEPS))
        set_(self, "com_height", check_range("com_height", self.com_height, *HEIGHT_RANGE, unit="m"))
        set_(self, "gravity", check_range("gravity", self.gravity, *GRAVITY_RANGE, unit="m/s^2"))
        set_(self, "step_length", check_range("step_length", self.step_length, -rx, rx, unit="m"))
        set_(self, "step_width", check_range("step_width", self.step_width, 0.0, ry, unit="m"))
        if self.velocity_policy not in ("measured", "thesis"):
            raise InvalidParameterError(
                "velocity_policy", "'measured' or 'thesis'", self.velocity_policy
            )
        if self.thesis_offsets is not None:
            try:
                ox, oy = self.thesis_offsets
            except (TypeError, ValueError):
                raise InvalidParameterError(
                    "thesis_offsets", "None or a pair (o_x, o_y) [m]", self.thesis_offsets
                ) from None
            set_(
                self,
                "thesis_offsets",
                (
                    check_range("thesis_offsets[0]", ox, -MAX_LENGTH, MAX_LENGTH, unit="m"),
                    check_range("thesis_offsets[1]", oy, -MAX_LENGTH, MAX_LENGTH, unit="m"),
                ),
            )
        bx = _pair("step_length_bounds", self.step_length_bounds, -rx, rx)
        by = _pair("step_width_bounds", self.step_width_bounds, 0.0, ry)
        set_(self, "step_length_bounds", bx)
        set_(self, "step_width_bounds", by)
        # Effective clip intervals of Δx and sign * Δy: the user's bounds, else the reach.
        set_(self, "_bounds_x", bx if bx is not None else (-rx, rx))
        set_(self, "_bounds_y", by if by is not None else (-ry, ry))
        pb = _pair("period_bounds", self.period_bounds, PERIOD_RANGE[0], PERIOD_RANGE[1], "s")
        set_(self, "period_bounds", pb)
        if self.stop_transfer_time is not None:
            set_(
                self,
                "stop_transfer_time",
                check_range(
                    "stop_transfer_time",
                    self.stop_transfer_time,
                    0.0,
                    PERIOD_RANGE[1],
                    low_open=True,
                    unit="s",
                ),
            )
        if self.landing_height is not None:
            set_(self, "landing_height", check_range("landing_height", self.landing_height, -10.0, 10.0))
        set_(self, "_lip", Lipm(self.com_height, self.gravity))

    @property
    def lip(self) -> Lipm:
        """The pendulum of this gait."""
        return self._lip  # type: ignore[attr-defined]

    @property
    def omega(self) -> float:
        """ω = sqrt(g / h_0) [1/s]."""
        return self._lip.omega  # type: ignore[attr-defined]

    def cruise_for(self, start: object, landing: object, duration: float | None = None) -> float:
        """Cruise fraction [-] of a swing from ``start`` to ``landing`` (x, y [m]; more entries
        are ignored) in ``duration`` [s] (default T(1 - r)): ``swing_cruise``, or with a
        ``swing_speed_limit`` :func:`lipm_opt.swing.cruise_for_speed` of its distance."""
        if self.swing_speed_limit is None:
            return self.swing_cruise
        a = np.asarray(start, dtype=float).reshape(-1)
        b = np.asarray(landing, dtype=float).reshape(-1)
        dist = math.hypot(float(b[0] - a[0]), float(b[1] - a[1]))
        dur = self.swing_duration if duration is None else duration
        return cruise_for_speed(dist, dur, self.swing_speed_limit)

    @property
    def swing_duration(self) -> float:
        """T (1 - r) [s]."""
        return self.period * (1.0 - self.double_support_ratio)


class StepPlan:
    """One replanned step and its preview, queried by absolute time (world frame, SI units).

    Attributes: ``t0`` [s]; ``duration`` T [s]; ``swing_duration`` T(1 - r) [s]; ``step_length``
    (Δx, Δy) of the first step [m]; ``shifts`` (n, 2) of all steps; ``landing`` (2,) landing point of
    the first step [m]; ``footholds`` (n, 2) landing points of the preview steps [m];
    ``stance_sides`` stance foot of every preview step; ``com_ref_velocity0`` (2,) initial
    velocity of the reference [m/s]; ``xu_target`` (2,) x_u the plan was solved for [m];
    ``violation`` (2,) x_u*(0) minus that target [m] (0 when ``feasible``); ``policy``;
    ``is_stop``; ``zmp_trajectory``, ``com_trajectory``, ``swing_trajectory``.
    """

    __slots__ = (
        "com_ref_velocity0",
        "com_trajectory",
        "duration",
        "feasible",
        "footholds",
        "is_stop",
        "landing",
        "policy",
        "shifts",
        "stance_sides",
        "step_length",
        "swing_duration",
        "swing_trajectory",
        "t0",
        "violation",
        "xu_target",
        "zmp_trajectory",
    )

    def __init__(
        self,
        t0: float,
        duration: float,
        swing_duration: float,
        shifts: np.ndarray,
        footholds: np.ndarray,
        stance_sides: tuple[str, ...],
        com_ref_velocity0: np.ndarray,
        xu_target: np.ndarray,
        violation: np.ndarray,
        feasible: bool,
        policy: str,
        is_stop: bool,
        zmp: PiecewiseZmp,
        com: BoundedCom,
        swing: SwingTrajectory,
    ) -> None:
        self.t0 = t0
        self.duration = duration
        self.swing_duration = swing_duration
        self.shifts = shifts
        self.step_length = (float(shifts[0, 0]), float(shifts[0, 1]))
        self.footholds = footholds
        self.landing = footholds[0]
        self.stance_sides = stance_sides
        self.com_ref_velocity0 = com_ref_velocity0
        self.xu_target = xu_target
        self.violation = violation
        self.feasible = feasible
        self.policy = policy
        self.is_stop = is_stop
        self.zmp_trajectory = zmp
        self.com_trajectory = com
        self.swing_trajectory = swing

    @property
    def end(self) -> float:
        """End of the preview [s]; afterwards the ZMP holds its final value."""
        return self.zmp_trajectory.end

    def zmp(self, t: object) -> np.ndarray:
        """Reference ZMP [m] at absolute times t >= t0, (N, 2)."""
        return self.zmp_trajectory.evaluate(t)

    def com(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference CoM (position [m], velocity [m/s], acceleration [m/s²]) at times t, each (N, 2).

        After the preview the ZMP holds its final value and this is still the exact LIPM solution:
        x_u stays at the final ZMP and the CoM converges to it (2.23), velocity decaying to 0."""
        return self.com_trajectory.evaluate(t)

    def swing(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """First step's swing foot (position, velocity, acceleration) at times t, each (N, 3)."""
        return self.swing_trajectory.evaluate(t)

    def swing_yaw(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """First step's swing foot (yaw [rad], rate, acceleration) at times t, each (N,)."""
        return self.swing_trajectory.yaw(t)

    def __repr__(self) -> str:
        return (
            f"StepPlan(t0={self.t0:.4g}, T={self.duration:.4g}, step_length=({self.step_length[0]:.4f}, "
            f"{self.step_length[1]:.4f}), landing=({self.landing[0]:.4f}, {self.landing[1]:.4f}), "
            f"policy={self.policy!r}, feasible={self.feasible}, stop={self.is_stop})"
        )


def _clip_report(value: float, bounds: tuple[float, float] | None, sign: float = 1.0) -> float:
    """Nearest value to ``value`` with sign * value in bounds (no change when inside or unbounded)."""
    if bounds is None:
        return value
    return sign * min(max(sign * value, bounds[0]), bounds[1])


def _inputs(
    com_pos: object,
    com_vel: object,
    stance_zmp: object,
    stance_side: str,
    swing_start: object,
    t0: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray, float]:
    pos = check_vector("com_pos", com_pos, 2, MAX_POSITION, "m")
    vel = check_vector("com_vel", com_vel, 2, MAX_VELOCITY, "m/s")
    p0 = check_vector("stance_zmp", stance_zmp, 2, MAX_POSITION, "m")
    sign = float(check_side("stance_side", stance_side))
    start = check_vector("swing_start", swing_start, 3, MAX_POSITION, "m")
    return pos, vel, p0, sign, start, check_range("t0", t0, -1e9, 1e9, unit="s")


def plan_step(
    gait: GaitParameters,
    com_pos: object,
    com_vel: object,
    stance_zmp: object,
    stance_side: str,
    swing_start: object,
    t0: float,
    *,
    swing_yaw: tuple[float, float] | None = None,
) -> StepPlan:
    """Replan the next step at absolute time t0 (4.3.1.1, 4.3.1.2).

    Parameters
    ----------
    gait:
        Gait parameters.
    com_pos, com_vel:
        Measured CoM (x, y) position [m] and velocity [m/s], world frame.
    stance_zmp:
        (x, y) ZMP at t0: the stance foot position (4.15) [m].
    stance_side:
        ``"left"`` or ``"right"``, the foot on the ground during this step; with the left foot in
        stance the ZMP next moves right (Δy < 0).
    swing_start:
        (x, y, z) of the swing foot at t0 [m].
    t0:
        Absolute start time of the step [s].
    swing_yaw:
        (start, landing) yaw of the swing foot [rad]; default no rotation (0, 0).
    """
    if not isinstance(gait, GaitParameters):
        raise InvalidParameterError("gait", "a lipm_opt.GaitParameters", gait)
    x, y = _floats("com_pos", com_pos, 2, MAX_POSITION, "m")
    vx, vy = _floats("com_vel", com_vel, 2, MAX_VELOCITY, "m/s")
    p0x, p0y = _floats("stance_zmp", stance_zmp, 2, MAX_POSITION, "m")
    sign = float(check_side("stance_side", stance_side))
    start = _floats("swing_start", swing_start, 3, MAX_POSITION, "m")
    t0 = check_range("t0", t0, -1e9, 1e9, unit="s")
    if gait.period_bounds is not None:
        return _plan_free_period(
            gait,
            np.array([x, y]),
            np.array([vx, vy]),
            np.array([p0x, p0y]),
            sign,
            np.array(start),
            t0,
            swing_yaw,
        )
    omega = gait.omega
    n = gait.n_preview
    dsx = gait.single_support_length
    dsy = sign * gait.lateral_single_support_length
    model = _cached_model(n, gait.period, gait.double_support_ratio, omega, False, 0.0)
    cx = model.reductions["uniform"].xu_coeffs
    cy = model.reductions["alternating"].xu_coeffs
    cx0, cx1, cx2 = float(cx[0]), float(cx[1]), float(cx[2])
    cy0, cy1, cy2 = float(cy[0]), float(cy[1]), float(cy[2])
    if gait.velocity_policy == "measured":
        tx, ty = x + vx / omega, y + vy / omega
    elif gait.thesis_offsets is None:
        tx = cx0 * p0x + cx1 * dsx + cx2 * gait.step_length
        ty = cy0 * p0y + cy1 * dsy + cy2 * (sign * gait.step_width)
    else:
        tx = p0x + gait.thesis_offsets[0]
        ty = p0y + sign * gait.thesis_offsets[1]
    # The affine boundedness map (2.33), solved exactly for the step lengths.
    dx = (tx - cx0 * p0x - cx1 * dsx) / cx2
    dy = (ty - cy0 * p0y - cy1 * dsy) / cy2
    dx = _clip_report(dx, gait._bounds_x)  # type: ignore[attr-defined]
    dy = _clip_report(dy, gait._bounds_y, sign)  # type: ignore[attr-defined]
    xu_x = cx0 * p0x + cx1 * dsx + cx2 * dx
    xu_y = cy0 * p0y + cy1 * dsy + cy2 * dy
    viol_x, viol_y = xu_x - tx, xu_y - ty
    tol = 1e-12 * (1.0 + abs(tx) + abs(ty))
    feasible = abs(viol_x) <= tol and abs(viol_y) <= tol
    if gait.velocity_policy == "measured" and feasible:
        vrx, vry = vx, vy
    else:
        vrx, vry = omega * (xu_x - x), omega * (xu_y - y)
    if not math.isfinite(dx + dy + vrx + vry + tx + ty):
        raise PlanningError(f"the step plan is not finite (Δ = ({dx}, {dy}) m)")
    ux = model.reductions["uniform"].com_map
    uy = model.reductions["alternating"].com_map
    data = np.empty((ux.shape[0], 2))
    data[:, 0] = ux @ np.array([x - vrx / omega, p0x, dsx, dx])
    data[:, 1] = uy @ np.array([y - vry / omega, p0y, dsy, dy])
    zmp, com = model._objects(t0, data)
    alt = model.alternating_signs
    shifts = np.empty((n, 2))
    shifts[:, 0] = dx
    shifts[:, 1] = alt * dy
    steps = np.empty((n, 2))
    steps[:, 0] = dsx + dx
    steps[:, 1] = alt * (dsy + dy)
    footholds = np.cumsum(steps, axis=0)
    footholds[:, 0] += p0x
    footholds[:, 1] += p0y
    swing = _swing_fast(gait, start, footholds[0], t0, swing_yaw)
    return StepPlan(
        t0,
        gait.period,
        gait.swing_duration,
        shifts,
        footholds,
        _sides(stance_side, n),
        np.array([vrx, vry]),
        np.array([tx, ty]),
        np.array([viol_x, viol_y]),
        feasible,
        gait.velocity_policy,
        False,
        zmp,
        com,
        swing,
    )


_NOT_NUMBERS = (str, bytes, bool, np.bool_)
_NUMBER_TYPES = frozenset({float, int, np.float64, np.int64, np.int32})


def _floats_error(name: str, value: object, size: int, bound: float, unit: str) -> InvalidParameterError:
    allowed = f"a sequence of {size} finite numbers"
    if math.isfinite(bound):
        allowed += f" in [-{bound:g}, {bound:g}]" + (f" {unit}" if unit else "")
    return InvalidParameterError(name, allowed, value)


def _floats(
    name: str, value: object, size: int, bound: float = math.inf, unit: str = ""
) -> tuple[float, ...]:
    """Fast check of a short vector: ``size`` finite numbers (not bool, not str) with |v| <= bound."""
    try:
        if isinstance(value, _NOT_NUMBERS):
            raise TypeError
        out = tuple(map(float, value))  # type: ignore[call-overload]
        if not set(map(type, value)) <= _NUMBER_TYPES:  # type: ignore[call-overload]
            # Other types: numbers unless bool / str (e.g. np.float32, np.int16).
            if any(isinstance(v, _NOT_NUMBERS) for v in value):  # type: ignore[attr-defined]
                raise TypeError
    except (TypeError, ValueError):
        raise _floats_error(name, value, size, bound, unit) from None
    # sum() is NaN / inf if any entry is (or if they overflow, which the bound rejects anyway).
    if len(out) != size or not math.isfinite(sum(out)) or max(out) > bound or min(out) < -bound:
        raise _floats_error(name, value, size, bound, unit)
    return out


def _swing_fast(
    gait: GaitParameters,
    start: tuple[float, ...],
    landing: np.ndarray,
    t0: float,
    yaw: tuple[float, float] | None,
) -> SwingTrajectory:
    if yaw is None:
        y0 = y1 = 0.0
    else:
        y0, y1 = _floats("swing_yaw", yaw, 2)
    z1 = start[2] if gait.landing_height is None else gait.landing_height
    zero = np.zeros(3)
    return _make_swing(
        np.array(start), landing, z1, z1 + gait.swing_height, t0, gait.swing_duration, zero, zero,
        y0, y1, gait.cruise_for(start, landing),
    )  # fmt: skip


def _sides(first: str, n: int) -> tuple[str, ...]:
    i = _SIDES.index(first)
    return tuple(_SIDES[(i + k) % 2] for k in range(n))


def _swing(
    gait: GaitParameters,
    start: np.ndarray,
    landing: np.ndarray,
    t0: float,
    yaw: tuple[float, float] | None,
) -> SwingTrajectory:
    y0, y1 = (0.0, 0.0) if yaw is None else yaw
    return quintic_swing(
        start,
        landing,
        t0,
        gait.swing_duration,
        gait.swing_height,
        start_yaw=y0,
        landing_yaw=y1,
        landing_height=gait.landing_height,
        cruise=gait.cruise_for(start, landing),
    )


def _plan_free_period(
    gait: GaitParameters,
    pos: np.ndarray,
    vel: np.ndarray,
    p0: np.ndarray,
    sign: float,
    start: np.ndarray,
    t0: float,
    swing_yaw: tuple[float, float] | None,
) -> StepPlan:
    """plan_step with the period free in ``gait.period_bounds`` (IPOPT)."""
    omega = gait.omega
    side = "left" if sign < 0 else "right"
    if gait.velocity_policy == "measured":
        vel_target = vel
    else:
        # The designed velocity of the thesis policy at the nominal period.
        model = case2_model(gait.n_preview, gait.period, gait.double_support_ratio, omega)
        cx = model.reductions["uniform"].xu_coeffs
        cy = model.reductions["alternating"].xu_coeffs
        dsy = sign * gait.lateral_single_support_length
        if gait.thesis_offsets is None:
            tx = cx[0] * p0[0] + cx[1] * gait.single_support_length + cx[2] * gait.step_length
            ty = cy[0] * p0[1] + cy[1] * dsy + cy[2] * sign * gait.step_width
        else:
            tx = p0[0] + gait.thesis_offsets[0]
            ty = p0[1] + sign * gait.thesis_offsets[1]
        vel_target = omega * (np.array([tx, ty]) - pos)
    sol = solve_constrained(
        gait.lip,
        period=gait.period,
        double_support_ratio=gait.double_support_ratio,
        single_support_length=gait.single_support_length,
        n_steps=gait.n_preview,
        com_pos=pos,
        com_vel=vel_target,
        zmp0=p0,
        stance_side=side,
        lateral_single_support_length=gait.lateral_single_support_length,
        step_length_bounds=gait._bounds_x,  # type: ignore[attr-defined]
        step_width_bounds=gait.step_width_bounds,
        period_bounds=gait.period_bounds,
        nominal=(gait.step_length, gait.step_width, gait.period),
        t0=t0,
    )
    vref = vel_target if sol.feasible else omega * (sol.target + sol.violation - pos)
    swing_duration = sol.period * (1.0 - gait.double_support_ratio)
    y0, y1 = (0.0, 0.0) if swing_yaw is None else swing_yaw
    swing = quintic_swing(
        start,
        sol.footholds[0],
        t0,
        swing_duration,
        gait.swing_height,
        start_yaw=y0,
        landing_yaw=y1,
        landing_height=gait.landing_height,
        cruise=gait.cruise_for(start, sol.footholds[0], swing_duration),
    )
    return StepPlan(
        t0,
        sol.period,
        swing_duration,
        sol.shifts,
        sol.footholds,
        _sides(side, gait.n_preview),
        np.asarray(vref, dtype=float),
        sol.target,
        sol.violation,
        sol.feasible,
        gait.velocity_policy,
        False,
        sol.zmp_trajectory,
        sol.com_trajectory,
        swing,
    )


def plan_stop(
    gait: GaitParameters,
    com_pos: object,
    com_vel: object,
    stance_zmp: object,
    stance_side: str,
    swing_start: object,
    t0: float,
    *,
    stance_foot: object | None = None,
    stop_step_length: float = 0.0,
    swing_yaw: tuple[float, float] | None = None,
) -> StepPlan:
    """Plan the last step of a walk: the CoM comes to rest midway between the feet.

    One case II step: single support (the ZMP travels d_ss in the stance foot, the swing foot
    lands at L) then a transfer of ``gait.stop_transfer_time`` (default rT) that takes the ZMP,
    with zero final slope, to the midpoint (F + L)/2 of the stance foot F and the landed foot; the
    ZMP stays there, x_u = (F + L)/2 afterwards and the CoM converges to it with vanishing velocity.
    L solves the boundedness condition (2.33), which is affine in L.

    ``stance_foot`` (x, y) F [m] defaults to ``stance_zmp``. Under the ``thesis`` policy the
    designed landing is F + (``stop_step_length``, ∓ ``gait.step_width``) (feet side by side by
    default); under ``measured`` L follows from the measured CoM. ``StepPlan.step_length`` reports
    L - (x_zmp(t_0) + d_ss) like a normal step, and the bounds of ``gait`` apply to it.
    """
    if not isinstance(gait, GaitParameters):
        raise InvalidParameterError("gait", "a lipm_opt.GaitParameters", gait)
    pos, vel, p0, sign, start, t0 = _inputs(com_pos, com_vel, stance_zmp, stance_side, swing_start, t0)
    foot = p0 if stance_foot is None else check_vector("stance_foot", stance_foot, 2, MAX_POSITION, "m")
    fwd = check_range("stop_step_length", stop_step_length, -gait.reach[0], gait.reach[0], unit="m")
    omega = gait.omega
    model = case2_model(
        1,
        gait.period,
        gait.double_support_ratio,
        omega,
        stop=True,
        transfer_time=gait.stop_transfer_time,
    )
    c = model.reductions["stop"].xu_coeffs  # (p0, d_ss, F, L)
    ds = np.array([gait.single_support_length, sign * gait.lateral_single_support_length])
    if gait.velocity_policy == "measured":
        target = pos + vel / omega
    else:
        l_des = foot + np.array([fwd, sign * gait.step_width])
        target = c[0] * p0 + c[1] * ds + c[2] * foot + c[3] * l_des
    landing = np.array([solve_affine(c, np.array([p0[d], ds[d], foot[d]]), target[d]) for d in range(2)])
    delta = landing - p0 - ds
    delta[0] = _clip_report(float(delta[0]), gait._bounds_x)  # type: ignore[attr-defined]
    delta[1] = _clip_report(float(delta[1]), gait._bounds_y, sign)  # type: ignore[attr-defined]
    landing = p0 + ds + delta
    xu_plan = c[0] * p0 + c[1] * ds + c[2] * foot + c[3] * landing
    violation = xu_plan - target
    feasible = bool(np.all(np.abs(violation) <= 1e-12 * (1.0 + np.abs(target).sum())))
    if not np.isfinite(np.concatenate([landing, target, xu_plan])).all():
        raise PlanningError(f"the stop plan is not finite (landing {landing.tolist()} m)")
    vref = vel if (gait.velocity_policy == "measured" and feasible) else omega * (xu_plan - pos)
    theta = np.stack([p0, ds, foot, landing])  # (4, 2)
    zmp, com = model.trajectories_theta(t0, pos - vref / omega, theta)
    swing = _swing(gait, start, landing, t0, swing_yaw)
    return StepPlan(
        t0,
        float(model.offsets[-1]),
        gait.swing_duration,
        delta[None, :],
        landing[None, :],
        (stance_side,),
        vref,
        target,
        violation,
        feasible,
        gait.velocity_policy,
        True,
        zmp,
        com,
        swing,
    )


# ----------------------------------------------------------------------------- turning (heading)
def _rotate_xy(a: np.ndarray, c: float, s: float) -> np.ndarray:
    """Rotate the leading two columns of ``a`` (..., >= 2) by the yaw (c, s) = (cos ψ, sin ψ)."""
    out = np.array(a, dtype=float, copy=True)
    x, y = a[..., 0], a[..., 1]
    out[..., 0] = c * x - s * y
    out[..., 1] = s * x + c * y
    return out


class HeadingSwing:
    """A :class:`lipm_opt.swing.SwingTrajectory` planned in a frame yawed by ``heading`` [rad],
    queried in the world frame (same interface): x, y rotated by R_z(heading), z unchanged, yaw
    plus ``heading``."""

    __slots__ = ("_c", "_s", "heading", "landing", "landing_yaw", "local", "start")

    def __init__(self, local: SwingTrajectory, heading: float) -> None:
        self.local = local
        self.heading = heading
        self._c, self._s = math.cos(heading), math.sin(heading)
        self.start = _rotate_xy(local.start, self._c, self._s)
        self.landing = _rotate_xy(local.landing, self._c, self._s)
        self.landing_yaw = local.landing_yaw + heading

    @property
    def t0(self) -> float:
        """Start time [s]."""
        return self.local.t0

    @property
    def duration(self) -> float:
        """Swing duration T(1 - r) [s]."""
        return self.local.duration

    @property
    def cruise(self) -> float:
        return self.local.cruise

    @property
    def touchdown(self) -> float:
        """Absolute touchdown time [s]."""
        return self.local.touchdown

    def evaluate(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World (position [m], velocity [m/s], acceleration [m/s²]) at times t, each (N, 3)."""
        c, s = self._c, self._s
        p, v, a = self.local.evaluate(t)
        return _rotate_xy(p, c, s), _rotate_xy(v, c, s), _rotate_xy(a, c, s)

    def yaw(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World yaw [rad], yaw rate [rad/s], yaw acceleration [rad/s²] at times t, each (N,)."""
        y, dy, ddy = self.local.yaw(t)
        return y + self.heading, dy, ddy

    def __call__(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.evaluate(t)


class HeadingPlan:
    """A :class:`StepPlan` solved in the frame yawed by ``heading`` ψ [rad] about the world z axis
    (the stance foot's heading), queried in the world frame like a StepPlan.

    The LIPM (2.9) is isotropic and the boundedness map (2.33) acts per axis of the plan frame, so
    the plan of the rotated inputs, rotated back by R_z(ψ), is the bounded solution in the world:
    positions, velocities, accelerations, the ZMP and the footholds rotate by R_z(ψ); the
    swing-foot yaw gains ψ. ``step_length``, ``shifts``, ``violation`` stay in the plan frame
    (forward, lateral of the stance heading); ``local`` is the plan-frame StepPlan.
    """

    __slots__ = (
        "_c",
        "_s",
        "com_ref_velocity0",
        "footholds",
        "heading",
        "landing",
        "local",
        "swing_trajectory",
        "xu_target",
    )

    def __init__(self, local: StepPlan, heading: float) -> None:
        self.local = local
        self.heading = heading
        c, s = math.cos(heading), math.sin(heading)
        self._c, self._s = c, s
        self.footholds = _rotate_xy(local.footholds, c, s)
        self.landing = self.footholds[0]
        self.com_ref_velocity0 = _rotate_xy(local.com_ref_velocity0, c, s)
        self.xu_target = _rotate_xy(local.xu_target, c, s)
        self.swing_trajectory = HeadingSwing(local.swing_trajectory, heading)

    def __getattr__(self, name: str) -> object:
        # Plan-frame scalars and per-step data: t0, duration, swing_duration, step_length,
        # shifts, stance_sides, violation, feasible, policy, is_stop, end, zmp_trajectory, ...
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self.local, name)

    def zmp(self, t: object) -> np.ndarray:
        """World reference ZMP [m] at absolute times t, (N, 2)."""
        return _rotate_xy(self.local.zmp(t), self._c, self._s)

    def com(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World reference CoM (position [m], velocity [m/s], acceleration [m/s²]), each (N, 2)."""
        c, s = self._c, self._s
        p, v, a = self.local.com(t)
        return _rotate_xy(p, c, s), _rotate_xy(v, c, s), _rotate_xy(a, c, s)

    def swing(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World swing foot (position, velocity, acceleration) at times t, each (N, 3)."""
        return self.swing_trajectory.evaluate(t)

    def swing_yaw(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World swing-foot (yaw [rad], rate, acceleration) at times t, each (N,)."""
        return self.swing_trajectory.yaw(t)

    def __repr__(self) -> str:
        return f"HeadingPlan(heading={self.heading:.4g}, local={self.local!r})"


def plan_in_heading(
    heading: float,
    gait: GaitParameters,
    com_pos: object,
    com_vel: object,
    stance_zmp: object,
    stance_side: str,
    swing_start: object,
    t0: float,
    *,
    swing_yaw: tuple[float, float] | None = None,
    stop: bool = False,
    stance_foot: object | None = None,
    stop_step_length: float = 0.0,
) -> HeadingPlan:
    """:func:`plan_step` (or :func:`plan_stop` with ``stop``) in the frame of heading ψ [rad].

    The measured CoM position [m] and velocity [m/s], the stance ZMP, the stance foot and the
    swing start (world frame) are rotated by R_z(-ψ) into the plan frame, planned unchanged
    (4.3.1.1, 4.3.1.2: the step length Δx runs along ψ, the width Δy across it), and rotated back
    (:class:`HeadingPlan`). ``swing_yaw`` (start, landing) is in world yaw [rad] (default: both
    ψ). ψ = 0 gives the straight plan rotated by the identity.
    """
    psi = check_finite("heading", heading)
    c, s = math.cos(psi), math.sin(psi)

    def local(name: str, value: object, size: int) -> np.ndarray:
        return _rotate_xy(np.array(_floats(name, value, size)), c, -s)

    y0, y1 = (psi, psi) if swing_yaw is None else _floats("swing_yaw", swing_yaw, 2)
    args = (
        gait,
        local("com_pos", com_pos, 2),
        local("com_vel", com_vel, 2),
        local("stance_zmp", stance_zmp, 2),
        stance_side,
        local("swing_start", swing_start, 3),
        t0,
    )
    yaw = (y0 - psi, y1 - psi)
    if stop:
        foot = None if stance_foot is None else local("stance_foot", stance_foot, 2)
        plan = plan_stop(*args, stance_foot=foot, stop_step_length=stop_step_length, swing_yaw=yaw)
    else:
        plan = plan_step(*args, swing_yaw=yaw)
    return HeadingPlan(plan, psi)
