"""The closed walking loop of figure 4.8 in MuJoCo (thesis 4.3, 5.1-5.2) and ``python -m sim walk``.

One run: stand in ``home``, shift the CoM over the first stance foot in double support, take
``steps`` steps, stop with both feet down and the CoM at rest between them. Per control tick
(default 1 kHz; the thesis ran 150 Hz; physics 1 ms):

1. **measure**: base state and joints from MuJoCo (:class:`sim.state.StateMap`), CoM position and
   velocity (Pinocchio), the force-torque ZMP (2.1) of :class:`sim.sensors.FootForceTorque`
   (optionally with seeded noise) low-passed by :class:`wbc_qp.ZmpLowPass` (4.17);
2. **replan** (4.3.1.1-4.3.1.2), once per step at its start, from the measured CoM (x, y) and the
   measured stance foot: :func:`lipm_opt.plan_step` (``thesis`` or ``measured`` velocity policy)
   gives the ZMP, the CoM and the quintic swing trajectory of the step; without replanning one
   plan of all the steps is made at the first step (section 5.1);
3. **stabilize** (4.10, corrected sign; WALKING_NOTES 1): ``ẋ_c = ẋ_ref + k_x e_xc - k_zx e_zx``,
   plus (this project, ``com_damping`` k_v, default 20) ``k_v (ẋ_ref - ẋ_c,measured)``;
4. **whole-body control** (4.12): :class:`wbc_qp.WholeBodyController` by QP or pseudo-inverse,
   ``q_ref = q + q̇ δt`` with δt the gain time (8 ms, a stiffness; WALKING_NOTES 2); CoM z to a
   constant reference (default; WALKING_NOTES 3) or to the height measured at each step start
   (the thesis' setting, ``constant_height=False``); swing foot to its quintic (velocity as
   feed-forward); feet flat and torso upright (4.5, 4.6);
5. **implementation notes** (4.3.1.5): stance-ankle compensator (4.14) added to q_ref, and the
   swing ankle made compliant around touchdown (its servo gain lowered:
   ``actuator_gainprm[:, 0] = kp``, ``actuator_biasprm[:, 1] = -kp``).

**Two additions of this project** (both can be switched off to run the thesis' controller,
see :data:`sim.scenarios.THESIS`). (a) With MuJoCo's P position servos, ``kp (q_ref - q) =
kp δt q̇`` is a torque, not a velocity: the whole-body mode is a spring (kp δt K) with only the
joint damping, which rings at about 2 Hz. The velocity term ``k_v (ẋ_ref - ẋ_c)`` damps it.
(b) ``load_feedforward``: the servo offset τ/kp that holds the planned load, the joint torques of
the LIPM contact wrench (force M (ẍ_ref - g), centre of pressure at the reference ZMP), as the
``home`` keyframe's ctrl holds gravity; the thesis' servos had no integral action to speak of
(table A.1: I = 1 against P = 3000). Together they bring the CoM error from about 11 mm to 3 mm
RMS and keep the measured ZMP off the foot edges.

**Double support.** The base of the stance-fixed kinematics is the foot that carried the single
support before (the loaded one); the landed foot is held at its touchdown placement by its task.
With a fixed base foot instead, the unloaded landed foot slid 3 cm per step.

**Phases.** ``settle`` (hold ``home``), ``start`` (double support: a LIPM reference that starts at
rest and reaches, at the first step's start, the ZMP on the first stance foot and the unstable
component x_u = x_c + ẋ_c/ω that the first step's plan is bounded for; the CoM moves about 3 cm
toward the stance foot), then each step: single support (the swing foot follows its quintic) and
double support (from the planned touchdown, or earlier when the force-torque sensor of the swing
foot reports contact after ``touchdown_min_fraction`` of the swing), then the stop step
(:func:`lipm_opt.plan_stop`: the last foot lands a normal step ahead and the ZMP ends midway
between the feet) and a final ``hold``.

**Turning** (beyond the thesis; its future work asks for it): ``turn_per_step`` ψ_t [rad]. Each
step is planned in the frame of the stance foot's commanded heading ψ_k = k ψ_t
(:func:`lipm_opt.replan.plan_in_heading`: the measured CoM and the stance ZMP rotated by
R_z(-ψ_k), :func:`lipm_opt.plan_step` unchanged, the ZMP, CoM, swing and footholds rotated
back), so Δx runs along the stance foot and Δy across it; the swing foot yaws from its heading
to ψ_k + ψ_t (quintic of table 4.4, its rate as angular feed-forward), the held feet keep their
headings and the torso yaw reference is the mean of the feet headings. The stop step lands
parallel to the stance foot. |ψ_t| <= 20° (hip yaw). ψ_t = 0 is the straight walk, bit for bit.

**Falls** end the run (never an exception): the base below ``fall_base_height``, a geom other
than the feet touching the floor, the filtered ZMP outside the support polygon (convex hull of
the foot boxes in contact) for longer than ``zmp_grace_time``, a non-finite state, or a
controller error (e.g. a singular Jacobian of the pseudo-inverse).

Public API::

    from sim.walk import WalkParameters, run_walk
    report = run_walk(WalkParameters(steps=10, controller="qp"))
    turn = run_walk(WalkParameters(steps=9, turn_per_step=math.radians(10)))  # 90° left
    print(report.format())          # readable summary
    report.summary()                # dict with the JSON fields
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin

from lipm_opt import GaitParameters, StepPlan, plan_step, plan_stop, quintic_swing
from lipm_opt.com import BoundedCom
from lipm_opt.replan import HeadingPlan, plan_in_heading
from lipm_opt.zmp import PiecewiseZmp
from sim.robot import load_mujoco, load_pinocchio, velocity_limit_vector
from sim.sensors import FootForceTorque, FootSensorParams
from sim.state import StateMap
from wbc_qp import (
    FootRectangle,
    Stabilizer,
    StabilizerGains,
    StanceAnkleCompensator,
    WbcParameters,
    WbcTargets,
    WholeBodyController,
    ZmpConstraint,
    ZmpLowPass,
    available_solvers,
)

__all__ = [
    "MAX_TURN_PER_STEP",
    "PHASES",
    "LipmReference",
    "WalkParameterError",
    "WalkParameters",
    "WalkReport",
    "WalkSimulation",
    "polygon_margin",
    "polygon_margins",
    "rectangle_margins",
    "run_walk",
    "start_reference",
]

SIDES = ("left", "right")
#: Phase codes of the log, in order.
PHASES = ("settle", "start", "single", "double", "stop_single", "stop_double", "hold", "ended")
_SETTLE, _START, _SINGLE, _DOUBLE, _STOP_SINGLE, _STOP_DOUBLE, _HOLD, _ENDED = range(8)


#: Largest |turn_per_step| [rad] (20°): the swing foot yaws ±ψ_t about the stance heading and the
#: hips about half of it (measured ±10.1° at 20°/step), inside the model's hip-yaw range
#: (-45°, 30°) with room to spare; larger turns are untested.
MAX_TURN_PER_STEP = math.radians(20.0)


class WalkParameterError(ValueError):
    """A walk parameter is out of its allowed range; the message names it and the range."""


def _check(
    name: str, value: float, low: float, high: float, unit: str = "", *, open_low: bool = False
) -> None:
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = math.nan
    ok = math.isfinite(x) and (x > low if open_low else x >= low) and x <= high
    if not ok or isinstance(value, bool):
        lb = "(" if open_low else "["
        u = f" {unit}" if unit else ""
        raise WalkParameterError(
            f"{name} must be a finite number in {lb}{low:g}, {high:g}]{u}, got {value!r}"
        )


@dataclass(frozen=True)
class WalkParameters:
    """Everything a walk needs, SI units (gait of tables 4.1/4.5, gains of table 4.6 and (4.16)).

    Gait
        ``steps`` walking steps (>= 0) then a stop step; ``period`` T [s]; ``double_support_ratio``
        r; ``single_support_length`` d_ss [m]; ``step_length`` desired Δx, the double-support ZMP
        shift [m] (the foot advances d_ss + Δx per step); ``step_width`` desired |Δy| [m] (near the
        hip spacing, 0.15 m here); ``swing_height`` h_sw [m] (table 4.4); ``first_stance`` side;
        ``velocity_policy`` ``"thesis"`` (4.15, offsets derived from the desired step) or
        ``"measured"``; ``n_preview`` planned steps; ``step_length_bounds``,
        ``step_width_bounds`` optional (lower, upper) reach bounds on Δx, |Δy| [m] (the planner
        takes the nearest bound when the bounded step lies outside).
    Turning (beyond the thesis, its future work)
        ``turn_per_step`` ψ_t [rad], |ψ_t| <= 20° (:data:`MAX_TURN_PER_STEP`, the hip yaw range):
        every walking step is planned in the frame of the stance foot's commanded heading
        (:func:`lipm_opt.replan.plan_in_heading`; Δx along it, Δy across it) and the swing foot
        lands yawed ψ_t further, its yaw following the quintic of table 4.4; the torso yaw
        reference is the mean of the feet headings. The stop step lands parallel to the stance
        foot. 0 (default) is the straight walk, unchanged. Positive turns left.
    Control
        ``controller`` ``"qp"`` | ``"pinv"``; ``qp_solver`` (qpsolvers name); ``qp_damping`` μ of
        the QP's ``μ |q̇|²`` (regularises near-singular postures); ``zmp_constraint`` (QP: the
        LIPM ZMP predicted from the one-tick change of the CoM velocity inside the support
        polygon, :class:`wbc_qp.ZmpConstraint`; a hard constraint that, at 1 ms, leaves the
        stabilizer's CoM command little room: off by default, a 4-step walk with it fell in
        step 2); ``stabilizer`` (False: the CoM by the WBC's P law, 4.8);
        ``replan`` (False: one plan of all steps at the first step, section 5.1);
        ``constant_height`` (True: z_c,ref = CoM height in ``home`` plus ``com_height_offset``
        [m], reached during the start; False: reset to the measured height at every step start,
        the thesis' 30-step setting, which ratchets); ``control_rate`` [Hz]; ``gain_time`` δt of
        (4.12) [s]; ``zmp_cutoff`` of (4.17) [Hz]; ``k_x``, ``k_y``, ``k_zx``, ``k_zy`` [1/s]
        (table 4.6, corrected sign); ``com_damping`` k_v [-] of the added CoM velocity term;
        ``load_feedforward`` ``"lipm"`` (servo offset for the LIPM contact wrench), ``"gravity"``
        (static gravity only) or ``"none"`` (the thesis' plain q + δq).
    Implementation notes (4.3.1.5)
        ``ankle_compensator``, ``compensator_gain`` (4.14); ``landing_ankle_kp`` [N m/rad] of the
        swing ankle from ``landing_lead`` [s] before the planned touchdown to ``landing_lag`` [s]
        after it; ``touchdown_detection``: double support starts early when the swing foot's
        sensed normal force exceeds ``touchdown_force`` [N] after ``touchdown_min_fraction`` of
        the swing (a threshold well above the sensor noise).
    Start / stop
        ``settle_time`` [s] in ``home``; ``start_duration`` [s] of the double-support CoM shift,
        the last ``start_transfer`` [s] of which moves the ZMP onto the stance foot; ``stop`` (the
        stop step and ``hold_time`` [s] standing afterwards); ``stop_policy``;
        ``stop_step_length`` [m] forward landing of the stop step (default d_ss + Δx).
    Sensing and falls
        ``ft_force_noise`` [N], ``ft_torque_noise`` [N m] (Gaussian, ``seed``);
        ``fall_base_height`` [m]; ``zmp_grace_time`` [s]; ``log_rate`` [Hz] of the recorded series.
    """

    steps: int = 10
    period: float = 1.0
    double_support_ratio: float = 0.1
    single_support_length: float = 0.05
    step_length: float = 0.2
    step_width: float = 0.15
    swing_height: float = 0.05
    first_stance: str = "left"
    velocity_policy: str = "thesis"
    n_preview: int = 3
    turn_per_step: float = 0.0
    step_length_bounds: tuple[float, float] | None = None
    step_width_bounds: tuple[float, float] | None = None
    controller: str = "qp"
    qp_solver: str = "osqp"
    stabilizer: bool = True
    replan: bool = True
    constant_height: bool = True
    control_rate: float = 1000.0
    gain_time: float = 0.008
    zmp_cutoff: float = 5.0
    k_x: float = 150.0
    k_y: float = 100.0
    k_zx: float = 5.0
    k_zy: float = 10.0
    zmp_constraint: bool = False
    qp_damping: float = 1e-2
    com_damping: float = 20.0
    com_height_offset: float = 0.0
    load_feedforward: str = "lipm"
    ankle_compensator: bool = True
    compensator_gain: float = 1.0
    landing_ankle_kp: float = 300.0
    landing_lead: float = 0.05
    landing_lag: float = 0.03
    touchdown_detection: bool = True
    touchdown_min_fraction: float = 0.7
    touchdown_force: float = 50.0
    settle_time: float = 0.3
    start_duration: float = 1.0
    start_transfer: float = 0.3
    stop: bool = True
    hold_time: float = 1.0
    stop_policy: str = "thesis"
    stop_step_length: float | None = None
    ft_force_noise: float = 0.0
    ft_torque_noise: float = 0.0
    seed: int = 0
    fall_base_height: float = 0.5
    zmp_grace_time: float = 0.2
    log_rate: float = 100.0

    def __post_init__(self) -> None:
        if (
            not isinstance(self.steps, int)
            or isinstance(self.steps, bool)
            or not 0 <= self.steps <= 100000
        ):
            raise WalkParameterError(f"steps must be an integer in [0, 100000], got {self.steps!r}")
        if not isinstance(self.n_preview, int) or not 1 <= self.n_preview <= 50:
            raise WalkParameterError(f"n_preview must be an integer in [1, 50], got {self.n_preview!r}")
        _check("period", self.period, 0.2, 5.0, "s")
        _check("double_support_ratio", self.double_support_ratio, 0.0, 0.9, open_low=True)
        _check("single_support_length", self.single_support_length, -0.1, 0.15, "m")
        _check("step_length", self.step_length, -0.3, 0.6, "m")
        _check("step_width", self.step_width, 0.0, 0.4, "m")
        _check("swing_height", self.swing_height, 0.0, 0.2, "m", open_low=True)
        _check("turn_per_step", self.turn_per_step, -MAX_TURN_PER_STEP, MAX_TURN_PER_STEP, "rad")
        if self.turn_per_step != 0.0 and not self.replan:
            raise WalkParameterError(
                "turn_per_step must be 0 when replan is False (the one-shot plan is straight), "
                f"got {self.turn_per_step!r}"
            )
        _check("control_rate", self.control_rate, 50.0, 1000.0, "Hz")
        _check("gain_time", self.gain_time, 0.0, 0.05, "s", open_low=True)
        _check("zmp_cutoff", self.zmp_cutoff, 0.0, 0.45 * self.control_rate, "Hz", open_low=True)
        for name in ("k_x", "k_y", "k_zx", "k_zy"):
            _check(name, getattr(self, name), 0.0, 1000.0, "1/s", open_low=True)
        if not (self.k_x > self.k_zx and self.k_y > self.k_zy):
            raise WalkParameterError(
                f"stabilizer gains need k_x > k_zx > 0 and k_y > k_zy > 0 [1/s], got k_x={self.k_x}, "
                f"k_zx={self.k_zx}, k_y={self.k_y}, k_zy={self.k_zy}"
            )
        _check("com_damping", self.com_damping, 0.0, 100.0)
        _check("qp_damping", self.qp_damping, 0.0, 1.0)
        _check("com_height_offset", self.com_height_offset, -0.15, 0.1, "m")
        _check("compensator_gain", self.compensator_gain, 0.0, 1.0, open_low=True)
        _check("landing_ankle_kp", self.landing_ankle_kp, 0.0, 3000.0, "N m/rad")
        _check("landing_lead", self.landing_lead, 0.0, 1.0, "s")
        _check("landing_lag", self.landing_lag, 0.0, 1.0, "s")
        _check("touchdown_min_fraction", self.touchdown_min_fraction, 0.0, 1.0)
        _check("touchdown_force", self.touchdown_force, 0.0, 1000.0, "N")
        _check("settle_time", self.settle_time, 0.0, 10.0, "s")
        _check("start_duration", self.start_duration, 0.2, 10.0, "s")
        _check("start_transfer", self.start_transfer, 0.0, self.start_duration, "s", open_low=True)
        _check("hold_time", self.hold_time, 0.0, 30.0, "s")
        if self.stop_step_length is not None:
            _check("stop_step_length", self.stop_step_length, -0.3, 0.6, "m")
        _check("ft_force_noise", self.ft_force_noise, 0.0, 100.0, "N")
        _check("ft_torque_noise", self.ft_torque_noise, 0.0, 10.0, "N m")
        _check("fall_base_height", self.fall_base_height, 0.0, 0.75, "m", open_low=True)
        _check("zmp_grace_time", self.zmp_grace_time, 0.0, 5.0, "s")
        _check("log_rate", self.log_rate, 1.0, self.control_rate, "Hz")
        for name, allowed in (
            ("first_stance", SIDES),
            ("velocity_policy", ("thesis", "measured")),
            ("stop_policy", ("thesis", "measured")),
            ("controller", ("qp", "pinv")),
            ("load_feedforward", ("lipm", "gravity", "none")),
        ):
            if getattr(self, name) not in allowed:
                raise WalkParameterError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")
        if self.controller == "qp" and self.qp_solver not in available_solvers():
            raise WalkParameterError(
                f"qp_solver must be one of the installed solvers {available_solvers()}, "
                f"got {self.qp_solver!r}"
            )
        if self.zmp_constraint and self.controller != "qp":
            raise WalkParameterError("zmp_constraint must be False unless controller is 'qp'")
        for name in ("step_length_bounds", "step_width_bounds"):
            b = getattr(self, name)
            if b is not None:
                ok = isinstance(b, tuple | list) and len(b) == 2
                if not ok or not all(math.isfinite(v) for v in b) or not (b[0] <= b[1]):
                    raise WalkParameterError(
                        f"{name} must be None or a pair (lower, upper) of finite numbers with "
                        f"lower <= upper [m], got {b!r}"
                    )
                object.__setattr__(self, name, (float(b[0]), float(b[1])))
        if self.step_width_bounds is not None and self.step_width_bounds[0] < 0.0:
            raise WalkParameterError(
                f"step_width_bounds must have lower >= 0 [m], got {self.step_width_bounds!r}"
            )
        if not isinstance(self.seed, int) or isinstance(self.seed, bool):
            raise WalkParameterError(f"seed must be an integer, got {self.seed!r}")
        try:
            self.wbc_parameters()
        except ValueError as exc:  # e.g. gain_time: K δt < 2 for every WBC gain K
            raise WalkParameterError(str(exc)) from exc

    def gait(self, com_height: float, policy: str | None = None) -> GaitParameters:
        """The planner's gait for a LIPM of height ``com_height`` [m] (landing on z = 0)."""
        return GaitParameters(
            period=self.period,
            double_support_ratio=self.double_support_ratio,
            single_support_length=self.single_support_length,
            swing_height=self.swing_height,
            n_preview=self.n_preview,
            com_height=com_height,
            step_length=self.step_length,
            step_width=self.step_width,
            velocity_policy=policy or self.velocity_policy,
            landing_height=0.0,
            step_length_bounds=self.step_length_bounds,
            step_width_bounds=self.step_width_bounds,
        )

    def wbc_parameters(self) -> WbcParameters:
        """Gains and settings of the whole-body controller at this control rate."""
        return WbcParameters(
            gain_time=self.gain_time,
            control_period=1.0 / self.control_rate,
            solver=self.qp_solver,
            damping=self.qp_damping,
        )

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a JSON-ready dict."""
        return asdict(self)

    @property
    def swing_duration(self) -> float:
        """T (1 - r) [s]."""
        return self.period * (1.0 - self.double_support_ratio)


# ---------------------------------------------------------------------------------- references
class LipmReference:
    """A ZMP and its LIPM CoM queried by absolute time (same interface as :class:`lipm_opt.StepPlan`)."""

    __slots__ = ("com_trajectory", "end", "zmp_trajectory")

    def __init__(self, zmp: PiecewiseZmp, com: BoundedCom) -> None:
        self.zmp_trajectory = zmp
        self.com_trajectory = com
        self.end = zmp.end

    def zmp(self, t: object) -> np.ndarray:
        """ZMP (N, 2) [m]."""
        return self.zmp_trajectory.evaluate(t)

    def com(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CoM position [m], velocity [m/s], acceleration [m/s²], each (N, 2)."""
        return self.com_trajectory.evaluate(t)


def hold_reference(com_xy: np.ndarray, t0: float, omega: float) -> LipmReference:
    """CoM and ZMP at rest at ``com_xy`` [m] from ``t0`` [s]."""
    c = np.asarray(com_xy, dtype=float)
    zmp = PiecewiseZmp(np.array([t0, t0 + 1.0]), np.array([[c, [0, 0], [0, 0], [0, 0]]]), c)
    return LipmReference(zmp, BoundedCom.from_zmp(zmp, omega, com_pos=c, com_vel=np.zeros(2)))


def start_reference(
    com_xy: np.ndarray,
    stance_xy: np.ndarray,
    xu_target: np.ndarray,
    t_start: float,
    duration: float,
    transfer: float,
    omega: float,
) -> LipmReference:
    """Gait initiation in double support: from rest at ``com_xy`` to the first step's state.

    The ZMP holds a level P for ``duration - transfer`` then moves (cubic, zero end slopes) onto
    the first stance foot ``stance_xy`` [m]; at ``t_start + duration`` the unstable component
    x_u = x_c + ẋ_c/ω (2.12) equals ``xu_target`` [m], the value the first step's plan is bounded
    for (4.9), and the CoM starts at rest (x_u = x_s = ``com_xy``). x_u(t_start) of the bounded
    solution (2.16, held value ``xu_target`` after the end) is affine in P, so P is solved exactly.
    """
    c0 = np.asarray(com_xy, dtype=float)
    s = np.asarray(stance_xy, dtype=float)
    x_end = np.asarray(xu_target, dtype=float)
    hold = duration - transfer
    knots = np.array([t_start, t_start + hold, t_start + duration]) if hold > 1e-9 else None

    def build(level: np.ndarray) -> PiecewiseZmp:
        d = s - level
        cubic = [level, np.zeros(2), 3.0 * d / transfer**2, -2.0 * d / transfer**3]
        if knots is None:
            return PiecewiseZmp(np.array([t_start, t_start + duration]), np.array([cubic]), x_end)
        flat = [level, np.zeros(2), np.zeros(2), np.zeros(2)]
        return PiecewiseZmp(knots, np.array([flat, cubic]), x_end)

    u0 = BoundedCom.from_zmp(build(np.zeros(2)), omega).unstable(t_start)[0]
    u1 = BoundedCom.from_zmp(build(np.ones(2)), omega).unstable(t_start)[0]
    level = (c0 - u0) / (u1 - u0)
    zmp = build(level)
    return LipmReference(zmp, BoundedCom.from_zmp(zmp, omega, com_pos=c0, com_vel=np.zeros(2)))


# ------------------------------------------------------------------------------ support polygon
_PAIRS = {k: np.triu_indices(k, 1) for k in (2, 3, 4, 8)}


def polygon_margins(points: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """Signed distances [m] of ``queries`` (m, 2) to the boundary of the convex hull of ``points``.

    Positive inside (distance to the nearest edge), negative outside (minus the distance to the
    hull), ``-inf`` for no points. With the support function h(u) = max_s u·s of the points, the
    margin is min over unit u of h(u) - u·q: inside, the minimum is at an outward edge normal of
    the hull, and every hull edge joins two of the points, so the normals of all point pairs
    contain it (other directions give larger values); outside, it is at the direction from the
    nearest hull point to q, an edge normal or a vertex-to-q direction, which are added for the
    queries found outside. Exact, vectorised, no hull construction.
    """
    pts = np.asarray(points, dtype=float)
    q = np.asarray(queries, dtype=float).reshape(-1, 2)
    k = pts.shape[0]
    if k == 0:
        return np.full(q.shape[0], -math.inf)
    if k == 1:
        return -np.sqrt(((q - pts[0]) ** 2).sum(axis=1))
    i, j = _PAIRS[k] if k in _PAIRS else np.triu_indices(k, 1)
    e = pts[j] - pts[i]
    n = np.empty((2 * e.shape[0], 2))
    n[: e.shape[0], 0] = e[:, 1]
    n[: e.shape[0], 1] = -e[:, 0]
    n[: e.shape[0]] /= np.maximum(np.sqrt((e * e).sum(axis=1)), 1e-15)[:, None]
    n[e.shape[0] :] = -n[: e.shape[0]]
    h = (pts @ n.T).max(axis=0)
    out = (h[:, None] - n @ q.T).min(axis=0)
    for r in np.flatnonzero(out < 0.0):
        rel = q[r] - pts
        dist = np.sqrt((rel * rel).sum(axis=1))
        far = dist > 1e-15
        if not far.all():  # q is one of the points: on the boundary
            out[r] = 0.0
            continue
        u = rel / dist[:, None]
        out[r] = min(out[r], float(((pts @ u.T).max(axis=0) - u @ q[r]).min()))
    return out


def rectangle_margins(corners: np.ndarray, queries: np.ndarray) -> list[float]:
    """:func:`polygon_margins` for a rectangle given by its corners (4, 2) in the order
    (+x, +y), (-x, +y), (-x, -y), (+x, -y) of its own axes (the single-support foot box).

    In the rectangle's frame, inside: min(a - |u|, b - |v|); outside: minus the distance
    hypot(max(|u| - a, 0), max(|v| - b, 0)). Plain floats: the common case of every tick.
    """
    (x0, y0), (x1, y1), (x2, y2), _ = corners.tolist()
    ax, ay = x0 - x1, y0 - y1  # 2a along the box x axis
    bx, by = x1 - x2, y1 - y2  # 2b along the box y axis
    la, lb = math.hypot(ax, ay), math.hypot(bx, by)
    ax, ay, bx, by = ax / la, ay / la, bx / lb, by / lb
    cx, cy = 0.5 * (x0 + x2), 0.5 * (y0 + y2)
    a, b = 0.5 * la, 0.5 * lb
    out = []
    for qx, qy in queries.tolist():
        u = abs(ax * (qx - cx) + ay * (qy - cy)) - a
        v = abs(bx * (qx - cx) + by * (qy - cy)) - b
        if u <= 0.0 and v <= 0.0:
            out.append(-max(u, v))
        else:
            out.append(-math.hypot(max(u, 0.0), max(v, 0.0)))
    return out


def polygon_margin(points: np.ndarray, p: np.ndarray) -> float:
    """:func:`polygon_margins` of one point ``p`` (2,) [m]."""
    return float(polygon_margins(points, np.asarray(p, dtype=float).reshape(1, 2))[0])


# ------------------------------------------------------------------------------------- report
@dataclass
class WalkReport:
    """Outcome of a walk (SI units); :meth:`summary` gives the JSON fields."""

    params: WalkParameters
    steps_completed: int = 0
    stopped: bool = False
    fell: bool = False
    fall_time: float | None = None
    fall_cause: str | None = None
    sim_time: float = 0.0
    wall_time: float = 0.0
    metrics: dict[str, Any] = field(default_factory=dict)
    steps: list[dict[str, Any]] = field(default_factory=list)
    log: dict[str, np.ndarray] = field(default_factory=dict)
    foot_half_size: tuple[float, float] | None = None
    foot_offset: dict[str, tuple[float, float]] | None = None

    @property
    def real_time_factor(self) -> float:
        """Simulated over wall-clock time of the loop."""
        return self.sim_time / self.wall_time if self.wall_time > 0.0 else math.nan

    def summary(self) -> dict[str, Any]:
        """The JSON fields (issue 5) and the parameters; NaN/inf become None."""
        out: dict[str, Any] = {
            "steps_requested": self.params.steps,
            "steps_completed": self.steps_completed,
            "stopped": self.stopped,
            "fell": self.fell,
            "fall_time": self.fall_time,
            "fall_cause": self.fall_cause,
        }
        out.update(self.metrics)
        out.update(
            sim_time=self.sim_time,
            wall_time=self.wall_time,
            real_time_factor=self.real_time_factor,
            parameters=self.params.to_dict(),
            step_records=self.steps,
        )
        return _jsonable(out)

    def format(self) -> str:
        """A readable summary."""
        p, m = self.params, self.metrics
        mm = 1e3

        def f(key: str, scale: float = 1.0, fmt: str = ".2f") -> str:
            v = m.get(key)
            return "n/a" if v is None or not math.isfinite(v) else format(v * scale, fmt)

        status = (
            f"FELL at t = {self.fall_time:.3f} s ({self.fall_cause})"
            if self.fell
            else ("stopped, standing" if self.stopped else "completed")
        )
        rows = [
            f"walk: {p.controller}{'/' + p.qp_solver if p.controller == 'qp' else ''}, "
            f"T = {p.period:g} s, r = {p.double_support_ratio:g}, d_ss = {p.single_support_length:g} m, "
            f"Δx = {p.step_length:g} m, policy {p.velocity_policy}, "
            f"stabilizer {'on' if p.stabilizer else 'off'}, replan {'on' if p.replan else 'off'}, "
            f"z_ref {'constant' if p.constant_height else 'reset per step'}, {p.control_rate:g} Hz",
            f"  steps                {self.steps_completed} / {p.steps} completed; {status}",
            f"  distance             {f('distance', 1.0, '.3f')} m forward, mean speed "
            f"{f('mean_speed', 1.0, '.3f')} m/s, mean step {f('mean_step_length', 1.0, '.3f')} m",
            f"  CoM RMS error        xy {f('com_rms_xy', mm)} mm, z {f('com_rms_z', mm)} mm",
            f"  ZMP RMS error        xy {f('zmp_rms_xy', mm)} mm (filtered), "
            f"raw {f('zmp_rms_xy_raw', mm)} mm",
            f"  ZMP margin min       {f('zmp_margin_min', mm)} mm (raw F/T), "
            f"{f('zmp_margin_min_filtered', mm)} mm (filtered)",
            f"  swing RMS error      {f('swing_rms', mm)} mm",
            f"  tick                 median {f('tick_us_median', 1.0, '.0f')} µs, "
            f"p90 {f('tick_us_p90', 1.0, '.0f')} µs; QP fallbacks {m.get('qp_fallbacks', 0)}",
        ]
        if p.turn_per_step != 0.0 and "final_feet_yaw" in m:
            cl, cr = (math.degrees(v) for v in m["commanded_feet_yaw"])
            rows.append(
                f"  turn                 {math.degrees(p.turn_per_step):g}°/step; feet commanded "
                f"{cl:.1f}° / {cr:.1f}° (left / right), measured within "
                f"{math.degrees(m['final_yaw_error']):.2f}°; CoM path {m['path_length']:.3f} m"
            )
        if self.stopped:
            rows.append(
                f"  final                CoM {f('final_com_offset', mm)} mm from the feet midpoint, "
                f"speed {f('final_com_speed', mm)} mm/s"
            )
        rows.append(
            f"  time                 {self.sim_time:.2f} s simulated in {self.wall_time:.2f} s "
            f"(real-time factor {self.real_time_factor:.2f})"
        )
        return "\n".join(rows)


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, np.bool_ | bool):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        v = float(x)
        return v if math.isfinite(v) else None
    return x


# --------------------------------------------------------------------------------- simulation
class _Fall(Exception):
    """Internal: ends the run with a cause (never escapes :meth:`WalkSimulation.step`)."""


class WalkSimulation:
    """The MuJoCo model, the controller of figure 4.8 and the run's bookkeeping.

    Call :meth:`step` (one physics step, the controller when a tick is due) until it returns
    False, or :meth:`run`. :meth:`report` gives the outcome at any time.
    """

    def __init__(
        self, params: WalkParameters | None = None, model: mujoco.MjModel | None = None
    ) -> None:
        self.params = p = params or WalkParameters()
        self.model = m = model if model is not None else load_mujoco()
        self.data = d = mujoco.MjData(m)
        key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
        if key < 0:
            raise WalkParameterError("model: no keyframe named 'home'")
        mujoco.mj_resetDataKeyframe(m, d, key)
        mujoco.mj_forward(m, d)
        self.dt = float(m.opt.timestep)
        self.pin_model = load_pinocchio()
        self.state_map = StateMap(m, self.pin_model)
        self._com_data = self.pin_model.createData()
        self.sensors = FootForceTorque(
            m,
            FootSensorParams(
                force_noise_std=p.ft_force_noise, torque_noise_std=p.ft_torque_noise, seed=p.seed
            ),
        )
        self.lowpass = ZmpLowPass(p.zmp_cutoff, p.control_rate)
        self.lowpass.reset(d.subtree_com[0, :2])
        self.stabilizer_law = Stabilizer(StabilizerGains(p.k_x, p.k_y, p.k_zx, p.k_zy))
        feet = self._foot_rectangles()
        # soft (slack) LIPM-ZMP constraint with a 0.1 s horizon (wbc_qp.ZmpConstraint, issue 10)
        zc = (
            ZmpConstraint(feet, weight=1e4, linear_weight=10.0, horizon=0.1)
            if p.zmp_constraint
            else None
        )
        self.wbc = WholeBodyController(
            self.pin_model,
            velocity_limit_vector(self.pin_model),
            p.wbc_parameters(),
            method=p.controller,
            zmp_constraint=zc,
        )
        self.compensator = StanceAnkleCompensator(self.wbc.config, p.compensator_gain)
        # The base foot of the double support is the foot that carried the single support
        # before it (the loaded one); the landed foot is held by its task (see _begin_double).
        # Before the first step: the first stance foot, which the CoM shifts over.
        self._ds_base = p.first_stance
        # Geoms: the feet (for the support polygon and the allowed contacts).
        self._foot_geom = np.array(
            [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{s}_foot") for s in SIDES], dtype=np.intp
        )
        self._allowed = np.zeros(m.ngeom, dtype=bool)
        self._allowed[self._foot_geom] = True
        floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        self._allowed[floor] = True
        size = m.geom_size[self._foot_geom]
        signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)  # counter-clockwise
        self._corners_local = np.stack(
            [np.column_stack([signs * size[i, :2], np.full(4, -size[i, 2])]) for i in range(2)]
        )  # (2, 4, 3) bottom face of each foot box, in the geom frame
        self._sole_site = np.array(
            [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{s}_sole_site") for s in SIDES],
            dtype=np.intp,
        )
        self._base_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "base")
        # Swing-ankle actuators (compliance at landing) and their nominal gains.
        self._ankle_act = {
            s: np.array(
                [
                    mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{s}_ankle_{j}")
                    for j in ("pitch", "roll")
                ],
                dtype=np.intp,
            )
            for s in SIDES
        }
        self._kp_nominal = {s: m.actuator_gainprm[a, 0].copy() for s, a in self._ankle_act.items()}
        self._soft: dict[str, bool] = {"left": False, "right": False}
        self._kp_joint = self.state_map.joints_from_ctrl(m.actuator_gainprm[:, 0].copy())
        self._inv_kp = np.where(self._kp_joint > 0.0, 1.0 / np.maximum(self._kp_joint, 1e-12), 0.0)
        self._ankle_joint = {
            s: np.array([self.state_map.joint_names.index(f"{s}_ankle_{j}") for j in ("pitch", "roll")])
            for s in SIDES
        }
        self._mass = float(pin.computeTotalMass(self.pin_model))
        self._force = np.array([0.0, 0.0, self._mass * 9.81])
        self._wrench = np.zeros(6)

        # Initial measurements.
        q, v = self.state_map.read(d)
        com, _ = self._com(q, v)
        self.com_home = com.copy()
        self.z_home = float(com[2])
        self.z_ref = self.z_home
        self.z_walk = self.z_home + p.com_height_offset
        self.omega = math.sqrt(9.81 / self.z_walk)
        self.walk_gait = p.gait(self.z_walk)
        self.stop_gait = p.gait(self.z_walk, p.stop_policy)
        cfg = self.wbc.config.update(q)
        self.targets = WbcTargets.hold(cfg)
        self.targets.torso_rotation = np.eye(3)
        self.targets.left_foot_rotation = np.eye(3)
        self.targets.right_foot_rotation = np.eye(3)
        self.targets.com_xy_velocity = np.zeros(2) if p.stabilizer else None
        self.targets.swing_velocity = np.zeros(6)
        self._zmp_hold = com[:2].copy()
        self._queries = np.zeros((2, 2))
        self._feet_hold = {s: cfg.sole_position[s].copy() for s in SIDES}
        for s in SIDES:
            self._feet_hold[s][2] = 0.0

        # Phase state.
        self.phase = _SETTLE
        self.reference: LipmReference | StepPlan | HeadingPlan = hold_reference(com[:2], 0.0, self.omega)
        # Turning: commanded heading (yaw) [rad] of each foot, the frame of each step's plan.
        self._turning = p.turn_per_step != 0.0
        self.heading = {"left": 0.0, "right": 0.0}
        self.swing: Any = None
        self.stance = p.first_stance
        self.step_index = -1
        self.step_t0 = 0.0
        self.touchdown_time = math.inf
        self.master_plan: StepPlan | None = None
        self.t_start = p.settle_time
        self.t_first_step = p.settle_time + p.start_duration
        self.end_time = math.inf
        self._next_tick = 0.0
        self._tick_count = 0
        self._ticks = 0
        self._tick_ns = np.zeros(self._expected_ticks() + 16, dtype=np.int64)
        self._zmp_outside_since: float | None = None
        self.fell = False
        self.fall_time: float | None = None
        self.fall_cause: str | None = None
        self.steps_completed = 0
        self.stopped = False
        self.finished = False
        self.step_records: list[dict[str, Any]] = []
        self._acc = [0.0] * 7  # sums: com xy², com z², zmp f², zmp raw², n, swing², n_swing
        self._margin_min = math.inf
        self._flight_ticks = 0
        self._margin_min_f = math.inf
        self._walk_start_x: float | None = None
        self._log_every = max(1, round(p.control_rate / p.log_rate))
        self._contact_check_every = max(1, round(p.control_rate / 200.0))  # every 5 ms
        self._log_init()
        self.wall_time = 0.0

    # ------------------------------------------------------------------ helpers
    def _expected_ticks(self) -> int:
        p = self.params
        total = p.settle_time + p.start_duration + p.steps * p.period
        if p.stop:
            total += p.period + p.hold_time
        return math.ceil(total * p.control_rate) + 2

    def _foot_rectangles(self) -> dict[str, FootRectangle]:
        m = self.model
        out = {}
        for s in SIDES:
            g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{s}_foot")
            pos, size = m.geom_pos[g], m.geom_size[g]
            out[s] = FootRectangle(
                pos[0] - size[0], pos[0] + size[0], pos[1] - size[1], pos[1] + size[1]
            )
        return out

    def _com(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cd = self._com_data
        pin.centerOfMass(self.pin_model, cd, q, v)
        return cd.com[0], cd.vcom[0]

    def _log_init(self) -> None:
        n = self._expected_ticks() // self._log_every + 2
        cols = {
            "t": 1, "phase": 1, "stance": 1, "com": 3, "com_ref": 3, "com_vel": 2, "com_vel_ref": 2,
            "zmp": 2, "zmp_raw": 2, "zmp_ref": 2, "swing": 3, "swing_ref": 3, "stance_foot": 3,
            "stance_yaw": 1, "feet": 6, "contact": 2, "margin": 1, "margin_filtered": 1, "base_z": 1,
        }  # fmt: skip
        self._log = {k: np.full((n, c), np.nan) for k, c in cols.items()}
        self._log_n = 0

    def _soften(self, side: str, soft: bool) -> None:
        if self._soft[side] == soft:
            return
        a = self._ankle_act[side]
        kp = np.full(2, self.params.landing_ankle_kp) if soft else self._kp_nominal[side]
        self.model.actuator_gainprm[a, 0] = kp
        self.model.actuator_biasprm[a, 1] = -kp
        j = self._ankle_joint[side]
        self._inv_kp[j] = 1.0 / kp if kp[0] > 0.0 else 0.0
        self._soft[side] = soft

    def _load_offset(self, support: str, zmp_ref: np.ndarray, com_acc: np.ndarray | None) -> np.ndarray:
        """Servo offset τ/kp [rad] holding the planned load (the ``home`` ctrl's idea, per tick).

        The thesis' joint servos are PID (integral action); MuJoCo's are P and sag under load.
        With the contact force f = M (ẍ_c,ref - g) (LIPM: horizontal ẍ_ref, or 0 for the static
        gravity load only) the joints hold, quasi-statically, τ = J_c^T f - Σ J_i^T F_i (the
        generalized force of a uniform field is J_c^T of its resultant: g(q) = -M J_c^T g). The
        sole wrenches F_i = w_i (f, (c - p_w) x f), Σ w_i = 1, p_w = Σ w_i p_i, balance the base
        rows; their centre of pressure is the LIPM ZMP c - z_c ẍ_c/g of the reference. In double
        support w follows the reference ZMP's position between the feet.
        """
        cfg = self.wbc.config
        f = self._force
        if com_acc is None:
            f[0] = f[1] = 0.0
        else:
            f[0], f[1] = self._mass * com_acc[0], self._mass * com_acc[1]
        if support != "double":
            # One foot: τ = J_c^T f with J_c the stance-fixed CoM Jacobian (3.19) that the
            # controller has just evaluated (the wrench F = J_f,b^-T J_c,b^T f is implicit).
            return (self.wbc.last_jacobian[0:3].T @ f) * self._inv_kp
        pl, pr = cfg.sole_position["left"], cfg.sole_position["right"]
        e = pl[:2] - pr[:2]
        alpha = min(max(float((zmp_ref - pr[:2]) @ e / (e @ e)), 0.0), 1.0)
        p_w = alpha * pl + (1.0 - alpha) * pr
        (rx, ry, rz), (fx, fy, fz) = (cfg.com - p_w).tolist(), f.tolist()
        wrench = self._wrench
        wrench[0:3] = f
        wrench[3:6] = (ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx)
        tau = cfg.com_jacobian[:, 6:].T @ f
        for side, w in (("left", alpha), ("right", 1.0 - alpha)):
            if w > 0.0:
                tau -= w * (cfg.frame_jacobian(cfg.sole_frame[side])[:, 6:].T @ wrench)
        return tau * self._inv_kp

    def _foot_corners(self) -> np.ndarray:
        """World xy of the bottom corners of both foot boxes, (2, 4, 2)."""
        d = self.data
        r = d.geom_xmat[self._foot_geom].reshape(2, 3, 3)
        pos = d.geom_xpos[self._foot_geom][:, None, :]
        w = np.matmul(self._corners_local, r.transpose(0, 2, 1)) + pos
        return w[:, :, :2]

    def _one_foot_corners(self, i: int) -> np.ndarray:
        """World xy of the bottom corners of foot box ``i`` (0 left, 1 right), (4, 2)."""
        d = self.data
        g = self._foot_geom[i]
        r = d.geom_xmat[g].reshape(3, 3)
        return self._corners_local[i] @ r[:2].T + d.geom_xpos[g, :2]

    # ------------------------------------------------------------------ phases
    def _begin_start(self, com: np.ndarray) -> None:
        p = self.params
        stance_xy = self.data.site_xpos[self._sole_site[SIDES.index(self.stance)], :2].copy()
        swing_xyz = self.data.site_xpos[self._sole_site[1 - SIDES.index(self.stance)]].copy()
        # The first step's thesis design (its x_u target depends on the stance foot only).
        dry = plan_step(
            p.gait(self.z_walk, "thesis"),
            com[:2],
            (0.0, 0.0),
            stance_xy,
            self.stance,
            swing_xyz,
            self.t_first_step,
        )
        self.reference = start_reference(
            com[:2],
            stance_xy,
            dry.xu_target,
            self.t_start,
            p.start_duration,
            p.start_transfer,
            self.omega,
        )
        self.phase = _START

    def _begin_step(self, t: float, com: np.ndarray, vcom: np.ndarray) -> None:
        p = self.params
        d = self.data
        if self.step_index >= 0:
            self.stance = "right" if self.stance == "left" else "left"
        self.step_index += 1
        k = self.step_index
        i_st = SIDES.index(self.stance)
        stance_xy = d.site_xpos[self._sole_site[i_st], :2].copy()
        swing_xyz = d.site_xpos[self._sole_site[1 - i_st]].copy()
        self.z_ref = self.z_walk if p.constant_height else float(com[2])
        is_stop = p.stop and k >= p.steps
        if is_stop:
            fwd = (
                p.single_support_length + p.step_length
                if p.stop_step_length is None
                else p.stop_step_length
            )
            if self._turning:
                plan = self._plan_turned(t, com, vcom, stance_xy, swing_xyz, stop_fwd=fwd)
            else:
                plan = plan_stop(
                    self.stop_gait,
                    com[:2],
                    vcom[:2],
                    stance_xy,
                    self.stance,
                    swing_xyz,
                    t,
                    stance_foot=stance_xy,
                    stop_step_length=fwd,
                )
            self.reference = plan
            self.swing = plan.swing_trajectory
            self.phase = _STOP_SINGLE
        elif p.replan or self.master_plan is None:
            gait = self.walk_gait
            if not p.replan:
                gait = GaitParameters(**{**_gait_kwargs(gait), "n_preview": max(p.steps, 1)})
            if self._turning:
                plan = self._plan_turned(t, com, vcom, stance_xy, swing_xyz)
            else:
                plan = plan_step(gait, com[:2], vcom[:2], stance_xy, self.stance, swing_xyz, t)
            if not p.replan:
                self.master_plan = plan
            self.reference = plan
            self.swing = plan.swing_trajectory
            self.phase = _SINGLE
        else:
            plan = self.master_plan
            self.reference = plan
            self.swing = quintic_swing(
                swing_xyz, plan.footholds[k], t, p.swing_duration, p.swing_height, landing_height=0.0
            )
            self.phase = _SINGLE
        self.step_t0 = t
        self.touchdown_time = t + (self.swing.duration if self.swing is not None else p.swing_duration)
        if self._walk_start_x is None:
            self._walk_start_x = float(com[0])
        shift = (
            plan.step_length
            if (p.replan or k == 0 or is_stop)
            else tuple(plan.shifts[min(k, len(plan.shifts) - 1)])
        )
        self.step_records.append(
            {
                "index": k,
                "t0": t,
                "stance": self.stance,
                "stop": is_stop,
                "stance_foot": stance_xy.tolist(),
                "com": com[:2].tolist(),
                "com_vel": vcom[:2].tolist(),
                "step_length": [float(shift[0]), float(shift[1])],
                "planned_landing": [float(v) for v in self.swing.landing[:2]],
                "feasible": bool(getattr(plan, "feasible", True)),
                "landing": None,
                "touchdown": None,
            }
        )
        if self._turning:
            self.step_records[-1]["heading"] = self.heading[self.stance]
            self.step_records[-1]["landing_yaw"] = self.heading[self._swing_side()]

    def _swing_side(self) -> str:
        return "right" if self.stance == "left" else "left"

    def _plan_turned(
        self,
        t: float,
        com: np.ndarray,
        vcom: np.ndarray,
        stance_xy: np.ndarray,
        swing_xyz: np.ndarray,
        stop_fwd: float | None = None,
    ) -> HeadingPlan:
        """The step (or the stop step) planned in the stance foot's commanded heading; the swing
        foot yaws from its heading to the stance heading + ψ_t (stop: to the stance heading)."""
        psi = self.heading[self.stance]
        swing = self._swing_side()
        land = psi if stop_fwd is not None else psi + self.params.turn_per_step
        yaw = (self.heading[swing], land)
        if stop_fwd is None:
            plan = plan_in_heading(
                psi, self.walk_gait, com[:2], vcom[:2], stance_xy, self.stance, swing_xyz, t,
                swing_yaw=yaw,
            )  # fmt: skip
        else:
            plan = plan_in_heading(
                psi, self.stop_gait, com[:2], vcom[:2], stance_xy, self.stance, swing_xyz, t,
                swing_yaw=yaw, stop=True, stance_foot=stance_xy, stop_step_length=stop_fwd,
            )  # fmt: skip
        self.heading[swing] = land
        return plan

    def _turn_targets(self, t: float, swing_name: str | None) -> None:
        """Feet and torso yaw references of a turning walk (world rotations about z)."""
        tg = self.targets
        h = dict(self.heading)
        if swing_name is not None:
            yaw, rate, _ = self.swing.yaw(t)
            h[swing_name] = float(yaw[0])
            tg.swing_velocity[5] = float(rate[0])
        else:
            tg.swing_velocity[5] = 0.0
        tg.left_foot_rotation = _rz(h["left"])
        tg.right_foot_rotation = _rz(h["right"])
        tg.torso_rotation = _rz(0.5 * (h["left"] + h["right"]))

    def _begin_double(self, t: float) -> None:
        d = self.data
        self._ds_base = self.stance
        for i, s in enumerate(SIDES):
            self._feet_hold[s] = d.site_xpos[self._sole_site[i]].copy()
            self._feet_hold[s][2] = 0.0
        rec = self.step_records[-1]
        rec["landing"] = self._feet_hold[("right" if self.stance == "left" else "left")][:2].tolist()
        rec["touchdown"] = t - self.step_t0
        self.phase = _STOP_DOUBLE if self.phase == _STOP_SINGLE else _DOUBLE

    # ------------------------------------------------------------------ control tick
    def _tick(self) -> None:
        p = self.params
        d = self.data
        t = float(d.time)
        q, v = self.state_map.read(d)
        if not math.isfinite(float(q.sum()) + float(v.sum())):
            raise _Fall("simulation_unstable: non-finite state")
        if d.xpos[self._base_body, 2] < p.fall_base_height:
            raise _Fall("base_height")
        if self._ticks % self._contact_check_every == 0:
            self._check_contacts()
        com, vcom = self._com(q, v)
        reading = self.sensors.read(d)
        contact = reading.in_contact
        c_left, c_right = contact.tolist()
        if c_left or c_right:
            zmp_raw = reading.zmp[:2]
            self._zmp_hold = zmp_raw
        else:  # no foot loaded: the ZMP is undefined; the filter holds its last input
            zmp_raw = self._zmp_hold
        zmp_f = self.lowpass.update(zmp_raw)

        # --- phase machine
        ph = self.phase
        if ph == _SETTLE and t >= self.t_start - 1e-9:
            self._begin_start(com)
        elif ph == _START and t >= self.t_first_step - 1e-9:
            if p.steps == 0 and not p.stop:
                self._finish(t)
                return
            self._begin_step(t, com, vcom)
        elif ph in (_SINGLE, _STOP_SINGLE):
            s = t - self.step_t0
            swing_side = 1 - SIDES.index(self.stance)
            early = (
                p.touchdown_detection
                and s >= p.touchdown_min_fraction * self.swing.duration
                and float(reading.normal_force[swing_side]) > p.touchdown_force
            )
            if t >= self.touchdown_time - 1e-9 or early:
                self._begin_double(t)
        if self.phase in (_DOUBLE, _STOP_DOUBLE) and t >= self.step_t0 + self.reference.duration - 1e-9:
            if self.phase == _DOUBLE:
                self.steps_completed += 1
                if p.stop or self.step_index + 1 < p.steps:
                    self._begin_step(t, com, vcom)
                else:
                    self._finish(t)
                    return
            else:
                self.stopped = True
                self.phase = _HOLD
                self.end_time = t + p.hold_time
        if self.phase == _HOLD and t >= self.end_time - 1e-9:
            self._finish(t)
            return

        # --- references
        ref = self.reference
        c_ref, cv_ref, c_acc = ref.com(t)
        p_ref = ref.zmp(t)[0]
        c_ref, cv_ref, c_acc = c_ref[0], cv_ref[0], c_acc[0]
        tg = self.targets
        tg.com_position[0] = c_ref[0]
        tg.com_position[1] = c_ref[1]
        if self.phase == _START and p.com_height_offset:
            u = min(max((t - self.t_start) / p.start_duration, 0.0), 1.0)
            self.z_ref = self.z_home + p.com_height_offset * u * u * (3.0 - 2.0 * u)
        tg.com_position[2] = self.z_ref
        if p.stabilizer:
            cmd = self.stabilizer_law.command(c_ref, cv_ref, p_ref, com[:2], zmp_f)
            if p.com_damping:
                cmd = cmd + p.com_damping * (cv_ref - vcom[:2])
            tg.com_xy_velocity[:] = cmd
        ph = self.phase
        swing_pos = None
        if ph in (_SINGLE, _STOP_SINGLE):
            support = self.stance
            swing_name = "right" if support == "left" else "left"
            sp, sv, _ = self.swing.evaluate(t)
            swing_pos = sp[0]
            (tg.right_foot_position if swing_name == "right" else tg.left_foot_position)[:] = swing_pos
            tg.swing_velocity[0:3] = sv[0]
            # Compliant swing ankle around the planned touchdown (4.3.1.5).
            self._soften(swing_name, t >= self.touchdown_time - p.landing_lead)
            if self._turning:
                self._turn_targets(t, swing_name)
        else:
            support = "double"
            tg.left_foot_position[:] = self._feet_hold["left"]
            tg.right_foot_position[:] = self._feet_hold["right"]
            tg.swing_velocity[0:3] = 0.0
            if self._turning:
                self._turn_targets(t, None)
            if ph in (_DOUBLE, _STOP_DOUBLE):
                landed = "right" if self.stance == "left" else "left"
                self._soften(landed, t < self.touchdown_time + p.landing_lag)
            else:
                self._soften("left", False)
                self._soften("right", False)

        # --- whole-body control (4.12) and the stance-ankle compensator (4.14)
        try:
            out = self.wbc.step(q, support, tg, base=self._ds_base)
        except Exception as exc:  # singular Jacobian, QP failure without fallback, bad targets
            raise _Fall(f"controller_error: {type(exc).__name__}: {exc}") from exc
        # The offsets below are servo biases (load torque / kp, ankle correction), not motion of
        # the reference: the controller keeps its own q + q̇ δt as the anchor of its
        # reference-rate limit (wbc_qp.WholeBodyController.previous_reference).
        q_ref = out.q_ref
        if p.load_feedforward != "none":
            acc = c_acc if p.load_feedforward == "lipm" else None
            q_ref = q_ref + self._load_offset(support, p_ref, acc)
        if p.ankle_compensator:
            if support == "double":
                q_ref = (
                    q_ref
                    + self.compensator.compensation("left")
                    + self.compensator.compensation("right")
                )
            else:
                q_ref = q_ref + self.compensator.compensation(support)
        d.ctrl[:] = self.state_map.ctrl_from_joints(q_ref)

        # --- measurements of the run and fall checks
        self._queries[0] = zmp_raw
        self._queries[1] = zmp_f
        if c_left and c_right:
            corners = self._foot_corners().reshape(8, 2)
            margin, margin_f = polygon_margins(corners, self._queries).tolist()
        elif c_left or c_right:
            box = self._one_foot_corners(0 if c_left else 1)  # see _corners_local for the order
            margin, margin_f = rectangle_margins(box, self._queries)
        else:
            margin = margin_f = -math.inf
        if self.phase in (_SINGLE, _DOUBLE):
            a = self._acc
            cx, cy, cz = com.tolist()
            rx, ry = c_ref.tolist()
            px, py = p_ref.tolist()
            fx, fy = zmp_f.tolist()
            zx, zy = zmp_raw.tolist()
            a[0] += (cx - rx) ** 2 + (cy - ry) ** 2
            a[1] += (cz - self.z_ref) ** 2
            a[2] += (fx - px) ** 2 + (fy - py) ** 2
            a[3] += (zx - px) ** 2 + (zy - py) ** 2
            a[4] += 1
            if swing_pos is not None:
                es = d.site_xpos[self._sole_site[1 - SIDES.index(self.stance)]] - swing_pos
                a[5] += float(es @ es)
                a[6] += 1
        if self.phase >= _START:
            if c_left or c_right:  # no foot loaded: the ZMP is undefined (counted apart)
                self._margin_min = min(self._margin_min, margin)
                self._margin_min_f = min(self._margin_min_f, margin_f)
            else:
                self._flight_ticks += 1
        if margin_f < 0.0:
            if self._zmp_outside_since is None:
                self._zmp_outside_since = t
            elif t - self._zmp_outside_since > p.zmp_grace_time:
                raise _Fall("zmp_outside_support")
        else:
            self._zmp_outside_since = None
        if self._ticks % self._log_every == 0:
            self._record(
                t, com, vcom, c_ref, cv_ref, zmp_f, zmp_raw, p_ref, swing_pos, contact, margin, margin_f
            )
        self._ticks += 1

    def _record(
        self,
        t: float,
        com: np.ndarray,
        vcom: np.ndarray,
        c_ref: np.ndarray,
        cv_ref: np.ndarray,
        zmp_f: np.ndarray,
        zmp_raw: np.ndarray,
        p_ref: np.ndarray,
        swing_ref: np.ndarray | None,
        contact: np.ndarray,
        margin: float,
        margin_f: float,
    ) -> None:
        i = self._log_n
        lg = self._log
        if i >= lg["t"].shape[0]:
            return
        d = self.data
        i_st = SIDES.index(self.stance)
        sites = d.site_xpos[self._sole_site]
        lg["t"][i, 0] = t
        lg["phase"][i, 0] = self.phase
        lg["stance"][i, 0] = i_st
        lg["com"][i] = com
        lg["com_ref"][i, :2] = c_ref
        lg["com_ref"][i, 2] = self.z_ref
        lg["com_vel"][i] = vcom[:2]
        lg["com_vel_ref"][i] = cv_ref
        lg["zmp"][i] = zmp_f
        lg["zmp_raw"][i] = zmp_raw
        lg["zmp_ref"][i] = p_ref
        lg["swing"][i] = sites[1 - i_st]
        if swing_ref is not None:
            lg["swing_ref"][i] = swing_ref
        lg["stance_foot"][i] = sites[i_st]
        xm = d.site_xmat[self._sole_site[i_st]]
        lg["stance_yaw"][i, 0] = math.atan2(xm[3], xm[0])
        lg["feet"][i] = sites.reshape(-1)
        lg["contact"][i] = contact
        lg["margin"][i, 0] = margin
        lg["margin_filtered"][i, 0] = margin_f
        lg["base_z"][i, 0] = d.xpos[self._base_body, 2]
        self._log_n = i + 1

    def _finish(self, t: float) -> None:
        self.phase = _ENDED
        self.finished = True

    def _check_contacts(self) -> None:
        """A geom other than the feet touching the floor ends the run (MuJoCo contact list)."""
        d = self.data
        n = d.ncon
        if n:
            geoms = d.contact.geom
            ok = self._allowed[geoms]
            if not ok.all():
                bad = geoms[~ok.all(axis=1)][0]
                names = [mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, int(g)) for g in bad]
                other = [nm for nm, a in zip(names, self._allowed[bad], strict=True) if not a]
                raise _Fall(f"link_contact: {other[0] if other else names[0]}")

    # ------------------------------------------------------------------ loop
    def _timed_tick(self) -> None:
        """One control tick, timed; schedules the next one (tick k is due at k / rate)."""
        i = self._ticks
        t0 = time.perf_counter_ns()
        self._tick()
        if i < self._tick_ns.shape[0]:
            self._tick_ns[i] = time.perf_counter_ns() - t0
        self._tick_count += 1
        self._next_tick = self._tick_count / self.params.control_rate

    def _fall(self, exc: _Fall) -> None:
        self.fell = True
        self.fall_time = float(self.data.time)
        self.fall_cause = str(exc)

    def step(self) -> bool:
        """One physics step, with a control tick when one is due; False once the run has ended.

        After the end (fall or finish) the physics keeps stepping with the last commands (for the
        viewer) but nothing is measured.
        """
        d = self.data
        if self.finished or self.fell:
            mujoco.mj_step(self.model, d)
            return False
        try:
            if d.time >= self._next_tick - 1e-9:
                self._timed_tick()
                if self.finished:
                    return False
            mujoco.mj_step(self.model, d)
        except _Fall as exc:
            self._fall(exc)
            return False
        return True

    def _run_loop(self) -> None:
        """:meth:`step` until the end, without the per-step bookkeeping (the plain run)."""
        m, d = self.model, self.data
        mj_step = mujoco.mj_step
        tick = self._timed_tick
        try:
            while not self.finished:
                if d.time >= self._next_tick - 1e-9:
                    tick()
                    if self.finished:
                        break
                mj_step(m, d)
        except _Fall as exc:
            self._fall(exc)

    def run(self, viewer: bool = False, video: str | None = None) -> WalkReport:
        """Run to the end (or the fall); optionally in the viewer or recording ``video``."""
        total = self._expected_ticks() / self.params.control_rate + 1.0
        start = time.perf_counter()
        if viewer:
            from sim.render import run_viewer

            run_viewer(self.model, self.data, self.step, total)
        elif video is not None:
            from sim.render import VideoRecorder

            with VideoRecorder(self.model, video) as rec:
                rec.capture(self.data)
                while self.step():
                    rec.capture(self.data)
                for _ in range(500):  # show the end (the stance or the fall)
                    self.step()
                    rec.capture(self.data)
        elif not (self.finished or self.fell):
            self._run_loop()
        self.wall_time = time.perf_counter() - start
        return self.report()

    # ------------------------------------------------------------------ report
    def report(self) -> WalkReport:
        """The outcome so far."""
        p = self.params
        a = self._acc
        n = a[4]
        ticks = self._tick_ns[: min(self._ticks, self._tick_ns.shape[0])]
        us = ticks / 1e3
        metrics: dict[str, Any] = {
            "com_rms_xy": math.sqrt(a[0] / n) if n else math.nan,
            "com_rms_z": math.sqrt(a[1] / n) if n else math.nan,
            "zmp_rms_xy": math.sqrt(a[2] / n) if n else math.nan,
            "zmp_rms_xy_raw": math.sqrt(a[3] / n) if n else math.nan,
            "zmp_margin_min": self._margin_min,
            "zmp_margin_min_filtered": self._margin_min_f,
            "no_contact_ticks": self._flight_ticks,
            "swing_rms": math.sqrt(a[5] / a[6]) if a[6] else math.nan,
            "tick_us_median": float(np.median(us)) if us.size else math.nan,
            "tick_us_p90": float(np.percentile(us, 90)) if us.size else math.nan,
            "ticks": int(self._ticks),
            "qp_fallbacks": int(self.wbc.stats.fallbacks),
            "qp_failures": int(self.wbc.stats.qp_failures),
        }
        com = self.data.subtree_com[0]
        if self._walk_start_x is not None:
            dist = float(com[0]) - self._walk_start_x
            walk_time = max(float(self.data.time) - self.t_first_step, 1e-9)
            metrics["distance"] = dist
            metrics["mean_speed"] = dist / walk_time
        lengths = [r["step_length"][0] for r in self.step_records if not r["stop"]]
        metrics["mean_step_length"] = (
            float(np.mean(lengths)) + p.single_support_length if lengths else math.nan
        )
        if self._turning:
            xm = self.data.site_xmat[self._sole_site]
            yaws = [math.atan2(r[3], r[0]) for r in xm]
            metrics["final_feet_yaw"] = yaws
            metrics["commanded_feet_yaw"] = [self.heading[s] for s in SIDES]
            err = [
                (y - self.heading[s] + math.pi) % (2.0 * math.pi) - math.pi
                for y, s in zip(yaws, SIDES, strict=True)
            ]
            metrics["final_yaw_error"] = max(abs(e) for e in err)
            pts = [r["com"] for r in self.step_records] + [com[:2].tolist()]
            metrics["path_length"] = float(np.linalg.norm(np.diff(np.array(pts), axis=0), axis=1).sum())
        if self.stopped:
            feet = self.data.site_xpos[self._sole_site, :2]
            mid = feet.mean(axis=0)
            q, v = self.state_map.read(self.data)
            _, vcom = self._com(q, v)
            metrics["final_com_offset"] = float(np.linalg.norm(com[:2] - mid))
            metrics["final_com_speed"] = float(np.linalg.norm(vcom[:2]))
        log = {k: v[: self._log_n].copy() for k, v in self._log.items()}
        return WalkReport(
            params=p,
            steps_completed=self.steps_completed,
            stopped=self.stopped,
            fell=self.fell,
            fall_time=self.fall_time,
            fall_cause=self.fall_cause,
            sim_time=float(self.data.time),
            wall_time=self.wall_time,
            metrics=metrics,
            steps=self.step_records,
            log=log,
            foot_half_size=(
                float(self.model.geom_size[self._foot_geom[0], 0]),
                float(self.model.geom_size[self._foot_geom[0], 1]),
            ),
            foot_offset={
                s: (float(self.model.geom_pos[g, 0]), float(self.model.geom_pos[g, 1]))
                for s, g in zip(SIDES, self._foot_geom, strict=True)
            },
        )


def _rz(yaw: float) -> np.ndarray:
    """Rotation about the world z axis by ``yaw`` [rad]."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _gait_kwargs(g: GaitParameters) -> dict[str, Any]:
    return {f.name: getattr(g, f.name) for f in fields(g)}


def run_walk(
    params: WalkParameters | None = None, viewer: bool = False, video: str | None = None
) -> WalkReport:
    """Build a :class:`WalkSimulation` and run it to the end."""
    return WalkSimulation(params).run(viewer=viewer, video=video)


# ---------------------------------------------------------------------------------------- CLI
def number_arg(kind: type, name: str) -> Any:
    """An argparse ``type`` that converts to ``kind`` and names the option in its error."""

    def parse(text: str) -> Any:
        try:
            return kind(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"{name} must be a {kind.__name__}, got {text!r}") from exc

    return parse


def parameters_from_args(args: argparse.Namespace) -> WalkParameters:
    """The :class:`WalkParameters` of parsed ``walk`` arguments (raises WalkParameterError)."""
    kw: dict[str, Any] = {
        "controller": args.controller,
        "qp_solver": args.qp_solver,
        "steps": args.steps,
        "period": args.period,
        "double_support_ratio": args.double_support_ratio,
        "single_support_length": args.single_support_length,
        "step_length": args.step_length,
        "step_width": args.step_width,
        "swing_height": args.swing_height,
        "stabilizer": not args.no_stabilizer,
        "replan": not args.no_replan,
        "constant_height": args.constant_height,
        "velocity_policy": args.velocity_policy,
        "control_rate": args.control_rate,
        "gain_time": args.gain_time,
        "seed": args.seed,
        "ft_force_noise": args.ft_noise,
        "ft_torque_noise": args.ft_torque_noise,
        "zmp_constraint": args.zmp_constraint,
        "load_feedforward": args.load_feedforward,
        "stop": not args.no_stop,
    }
    if args.turn:
        kw["turn_per_step"] = math.radians(args.turn)
    return WalkParameters(**kw)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The walk options (shared with ``sim bench`` for its overrides)."""
    d = WalkParameters()
    p.add_argument("--controller", choices=("qp", "pinv"), default=d.controller, help="WBC (default qp)")
    p.add_argument("--qp-solver", default=d.qp_solver, metavar="NAME", help="qpsolvers name (osqp)")
    p.add_argument(
        "--steps", type=number_arg(int, "--steps"), default=d.steps, help="walking steps (10)"
    )
    p.add_argument("--period", type=number_arg(float, "--period"), default=d.period, help="T [s] (1.0)")
    p.add_argument(
        "--double-support-ratio", type=number_arg(float, "--double-support-ratio"),
        default=d.double_support_ratio, metavar="R", help="r = T_ds / T (0.1)",
    )  # fmt: skip
    p.add_argument(
        "--single-support-length", type=number_arg(float, "--single-support-length"),
        default=d.single_support_length, metavar="D", help="d_ss [m] (0.05)",
    )  # fmt: skip
    p.add_argument(
        "--step-length", type=number_arg(float, "--step-length"), default=d.step_length, metavar="DX",
        help="desired double-support ZMP shift Δx [m] (0.2); the foot advances d_ss + Δx",
    )  # fmt: skip
    p.add_argument(
        "--step-width", type=number_arg(float, "--step-width"), default=d.step_width, metavar="DY",
        help="lateral ZMP shift |Δy| [m] (0.15, the hip spacing)",
    )  # fmt: skip
    p.add_argument(
        "--swing-height", type=number_arg(float, "--swing-height"), default=d.swing_height,
        metavar="H", help="swing apex h_sw [m] (0.05)",
    )  # fmt: skip
    p.add_argument(
        "--turn", type=number_arg(float, "--turn"), default=0.0, metavar="DEG_PER_STEP",
        help="heading change per step [deg], |.| <= 20, positive left (0: straight)",
    )  # fmt: skip
    p.add_argument("--no-stabilizer", action="store_true", help="CoM by the WBC's P law (4.8) only")
    p.add_argument("--no-replan", action="store_true", help="plan all steps once (section 5.1)")
    p.add_argument(
        "--constant-height", action=argparse.BooleanOptionalAction, default=d.constant_height,
        help="z_c,ref constant (default); --no-constant-height resets it to the measured CoM "
        "height at each step start, the thesis' 30-step setting (ratchets)",
    )  # fmt: skip
    p.add_argument(
        "--velocity-policy", choices=("thesis", "measured"), default=d.velocity_policy,
        help="initial CoM velocity of each replanned reference (thesis: 4.15, derived offsets)",
    )  # fmt: skip
    p.add_argument(
        "--control-rate", type=number_arg(float, "--control-rate"), default=d.control_rate,
        metavar="HZ", help="control rate [Hz] (1000; the thesis ran 150)",
    )  # fmt: skip
    p.add_argument(
        "--gain-time", type=number_arg(float, "--gain-time"), default=d.gain_time, metavar="S",
        help="δt of (4.12) [s] (0.008)",
    )  # fmt: skip
    p.add_argument("--seed", type=number_arg(int, "--seed"), default=d.seed, help="noise seed (0)")
    p.add_argument(
        "--ft-noise", type=number_arg(float, "--ft-noise"), default=0.0, metavar="N",
        help="force-torque force noise std [N] (0)",
    )  # fmt: skip
    p.add_argument(
        "--ft-torque-noise", type=number_arg(float, "--ft-torque-noise"), default=0.0, metavar="NM",
        help="force-torque torque noise std [N m] (0)",
    )  # fmt: skip
    p.add_argument("--zmp-constraint", action="store_true", help="QP: LIPM ZMP inside the support")
    p.add_argument(
        "--load-feedforward", choices=("lipm", "gravity", "none"), default=d.load_feedforward,
        help="servo offset τ/kp for the planned load: LIPM contact wrench (default), static "
        "gravity only, or none (the thesis' plain q + δq)",
    )  # fmt: skip
    p.add_argument("--no-stop", action="store_true", help="end after the last step, no stop step")


def main(args: argparse.Namespace) -> int:
    """``python -m sim walk``: 0 if the walk ended without a fall, 1 after a fall, 2 on bad input."""
    try:
        params = parameters_from_args(args)
    except WalkParameterError as exc:
        print(f"error: {exc}")
        return 2
    from sim.render import RenderUnavailableError

    try:
        report = WalkSimulation(params).run(viewer=args.viewer, video=args.video)
    except RenderUnavailableError as exc:
        print(f"error: {exc}")
        return 2
    print(report.format())
    if args.json is not None:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(report.summary(), indent=1))
        print(f"  json                 {path}")
    if args.plots is not None:
        from sim.plots import write_plots

        for f in write_plots(report, args.plots):
            print(f"  plot                 {f}")
    if args.video is not None:
        print(f"  video                {args.video}")
    return 1 if report.fell else 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``walk`` subcommand."""
    p = subparsers.add_parser(
        "walk",
        help="walk in MuJoCo: start, N replanned steps, stop (figure 4.8); print the summary",
        description=__doc__.split("\n\n")[0] if __doc__ else None,
    )
    add_arguments(p)
    p.add_argument("--json", metavar="OUT", default=None, help="write the report as JSON")
    p.add_argument("--plots", metavar="DIR", default=None, help="write figures 4.11-4.14, 5.1-5.4")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--viewer", action="store_true", help="show the walk in mujoco.viewer")
    out.add_argument("--video", metavar="OUT", default=None, help="record to OUT (.mp4 or .gif)")
    p.set_defaults(func=main)
