"""The walking controller of figure 4.8 as a component: a measurement in, a joint command out.

:class:`WalkingController` needs no simulator. Each control tick, ``update(measurement)``:

1. **state**: the floating base from the plant's ground truth (``base_state="truth"``) or from
   the base-state estimator (IMU orientation and stance-leg odometry, ``"estimated"``); CoM
   position and velocity (Pinocchio); sole placements;
2. **ZMP** from the two feet's wrenches (2.1, :func:`~wbc_qp.walking.sensing.feet_zmp`),
   low-passed by :class:`~wbc_qp.ZmpLowPass` (4.17);
3. **phase** (:class:`~wbc_qp.walking.phases.Phase`): settle, start (double-support CoM shift
   over the first stance foot), single / double support of each step, stop step, hold;
4. **plan** (4.3.1.1-4.3.1.2), once per step at its start, from the measured CoM and stance foot:
   :func:`lipm_opt.plan_step` (``thesis`` or ``measured`` velocity policy), or one plan of all
   steps (``replan=False``, section 5.1); turning steps in the stance heading
   (:func:`lipm_opt.replan.plan_in_heading`); the stop step by :func:`lipm_opt.plan_stop`;
   with ``speed_profile`` each step's period by case I for the commanded speed
   (:meth:`WalkingController._speed_gait`); with ``feedback_rate`` (feedback stepping, issue 11)
   the step starts on the nominal (thesis) design and is replanned during its single support
   when the measured capture point leaves the ankle's dead zone (:meth:`WalkingController._replan`);
5. **stabilizer** (4.10, corrected sign; WALKING_NOTES 1): ``ẋ_c = ẋ_ref + k_x e_xc - k_zx e_zx``
   plus this project's CoM velocity damping ``k_v (ẋ_ref - ẋ_c)``;
6. **whole-body control** (4.12): :class:`~wbc_qp.WholeBodyController` (QP or pseudo-inverse),
   ``q_ref = q + q̇ δt`` with δt the gain time (a stiffness; WALKING_NOTES 2);
7. **feed-forward**: the servo offset τ/kp of the planned LIPM load (this project), the
   stance-ankle compensator (4.14), and the compliant swing ankle around touchdown (4.3.1.5) as a
   stiffness scale in the command.

Data flows one way: the controller reads its measurement and writes its command and its
:attr:`status`; nothing writes back into it. Double support: the base of the stance-fixed
kinematics is the foot that carried the single support before (the loaded one); the landed foot
is held at its touchdown placement (z = 0) by its task.
"""

from __future__ import annotations

import math
from dataclasses import fields, replace
from typing import Any

import numpy as np
import pinocchio as pin

from lipm_opt import GaitParameters, StepPlan, plan_step, plan_stop, quintic_swing
from lipm_opt.errors import MAX_POSITION, InvalidParameterError, PlanningError
from lipm_opt.feedback import Replanner, SpeedProfile, SteppingLimits, period_for_speed
from lipm_opt.reference import LipmReference, hold_reference, start_reference
from lipm_opt.replan import HeadingPlan, plan_in_heading

from ..controller import WbcTargets, WholeBodyController
from ..exceptions import WbcInputError
from ..stabilizer import Stabilizer, StabilizerGains, StanceAnkleCompensator, ZmpLowPass
from ..zmp_constraint import ZmpConstraint
from .parameters import (
    REACH_MARGIN,
    SIDES,
    WalkingParameterError,
    WalkingParameters,
    walk_reach,
)
from .phases import Phase
from .sensing import feet_zmp_floats
from .support import support_margins
from .types import ControllerStatus, JointCommand, Measurement, WalkingRobot

__all__ = ["ControllerError", "WalkingController"]

_GRAVITY = 9.81
_SUM = np.add.reduce  # (the ufunc's own reduce: ndarray.sum adds a Python-level wrapper)


class ControllerError(RuntimeError):
    """The control law could not produce a command (singular Jacobian, QP failure without
    fallback, non-finite measurement); a walk ends on it as a fall with this cause."""


#: The contact flags (left, right) of the status, by value (read-only arrays, shared).
_CONTACT = [[np.array((a, b)) for b in (False, True)] for a in (False, True)]
for _row in _CONTACT:
    for _flags in _row:
        _flags.flags.writeable = False


def _other(side: str) -> str:
    return "right" if side == "left" else "left"


def _rz(yaw: float) -> np.ndarray:
    """Rotation about the world z axis by ``yaw`` [rad]."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _gait_kwargs(g: GaitParameters) -> dict[str, Any]:
    return {f.name: getattr(g, f.name) for f in fields(g)}


class WalkingController:
    """Figure 4.8 from measurement to joint command (see the module docstring).

    Args:
        robot: what the controller knows of the robot.
        params: the walk's parameters.
        initial: the measurement at the start (standing in the home posture, both feet down);
            it fixes the home CoM height and the feet's placements.
    """

    def __init__(self, robot: WalkingRobot, params: WalkingParameters, initial: Measurement) -> None:
        if not isinstance(params, WalkingParameters):
            raise WalkingParameterError(f"params must be WalkingParameters, got {type(params).__name__}")
        p = self.params = params
        self.robot = robot
        if abs(p.turn_per_step) > robot.max_turn_per_step + 1e-12:
            raise WalkingParameterError(
                f"turn_per_step must be in [-{robot.max_turn_per_step:.4f}, "
                f"{robot.max_turn_per_step:.4f}] rad for this robot (hip yaw range), "
                f"got {p.turn_per_step!r}"
            )
        m = self.model = robot.model
        self._sole_id = [m.getFrameId(robot.sole_frames[s]) for s in SIDES]
        self._corners_local = np.stack([robot.foot_corners(s) for s in SIDES])  # (2, 4, 3)
        self.lowpass = ZmpLowPass(p.zmp_cutoff, p.control_rate)
        self.stabilizer_law = Stabilizer(StabilizerGains(p.k_x, p.k_y, p.k_zx, p.k_zy))
        zc = (
            ZmpConstraint(robot.feet, weight=1e4, linear_weight=10.0, horizon=0.1)
            if p.zmp_constraint
            else None
        )
        self.wbc = WholeBodyController(
            m,
            robot.velocity_limits,
            p.wbc_parameters(),
            method=p.controller,
            zmp_constraint=zc,
            sole_frames=dict(robot.sole_frames),
            base_frame=robot.base_frame,
        )
        self.compensator = StanceAnkleCompensator(self.wbc.config, p.compensator_gain)
        #: The one kinematics of a tick (the WBC's): the controller's CoM, soles and the WBC's
        #: Jacobians come from one evaluation.
        self._config = self.wbc.config
        self._corners_list = self._corners_local[:, :, :2].tolist()  # (2, 4, 2), z = 0
        self._kp = robot.servo_kp.copy()
        self._scale = np.ones(12)
        self._inv_kp = 1.0 / self._kp
        self._soft = {"left": False, "right": False}
        self._mass = float(pin.computeTotalMass(m))
        self._touchdown_fraction = p.touchdown_fraction
        self._force = np.array([0.0, 0.0, self._mass * _GRAVITY])
        self._force_xy = self._force[0:2]  # (a view)
        self._wrench = np.zeros(6)
        self._estimator: Any = None
        if p.base_state == "estimated":
            from ..estimation import BaseStateEstimator, EstimatorParameters

            self._estimator = BaseStateEstimator(
                m,
                dict(robot.sole_frames),
                EstimatorParameters(angular_velocity_source=p.base_angular_velocity, ground_height=0.0),
            )

        # Initial state: the home posture, both feet down.
        self._ds_base = p.first_stance
        q, v = self._state(initial, "double", initialise=True)
        com, _ = self._kinematics(q, v)
        self.lowpass.reset(com[:2])
        self.com_home = com.copy()
        start = math.hypot(float(com[0]), float(com[1]))
        if start + walk_reach(p) > MAX_POSITION - REACH_MARGIN:
            raise WalkingParameterError(
                f"steps {p.steps} from a CoM {start:.1f} m from the world origin would plan beyond "
                f"the planner's ±{MAX_POSITION:g} m range (walk reach {walk_reach(p):.1f} m): "
                "start nearer the origin or walk fewer steps"
            )
        self.z_home = float(com[2])
        self.z_ref = self.z_home
        self.z_walk = self.z_home + p.com_height_offset
        self.omega = math.sqrt(_GRAVITY / self.z_walk)
        #: Lateral distance of the soles in the home posture [m] (the default step width).
        self.sole_spacing = self._sole_spacing()
        w = p.step_width if p.step_width is not None else round(self.sole_spacing, 4)
        #: The step width Δy of the walk [m].
        self.step_width = w
        self.walk_gait = p.gait(self.z_walk, step_width=w, swing_speed=robot.swing_speed)
        self.stop_gait = replace(
            p.gait(self.z_walk, p.stop_policy, step_width=w, swing_speed=robot.swing_speed),
            period=p.stop_period,
        )
        cfg = self.wbc.config.update(q)
        self.targets = WbcTargets.hold(cfg)
        self.targets.torso_rotation = np.eye(3)
        self.targets.left_foot_rotation = np.eye(3)
        self.targets.right_foot_rotation = np.eye(3)
        self.targets.com_xy_velocity = np.zeros(2) if p.stabilizer else None
        self.targets.swing_velocity = np.zeros(6)
        self._zmp_hold = com[:2].copy()
        self._feet_hold = {s: cfg.sole_position[s].copy() for s in SIDES}
        #: Height [m] of the soles in the home posture (the ground the walk starts on).
        self.sole_z_home = 0.5 * float(cfg.sole_position["left"][2] + cfg.sole_position["right"][2])
        if not p.ground_adaptation:  # the thesis' level ground z = 0
            for s in SIDES:
                self._feet_hold[s][2] = 0.0
        # Unknown ground (ground_adaptation): the step's planning gaits (landing at the stance
        # foot's height), the CoM height ramp (z from, z to, t0 [s], duration [s]) and the late
        # touchdown's descent (the swing foot lowered past its planned landing).
        self._gaits = (self.walk_gait, self.stop_gait)
        self._z_ramp: tuple[float, float, float, float] | None = None
        self._descending = False
        self._touchdown_z = 0.0  # the landed foot's held height at its touchdown [m]
        self._lowered = False  # the landed foot's hold lowered since it last bore load
        #: Whether each foot's held pose was last set resting flat (measured, _settle_landed).
        self._flat = {s: False for s in SIDES}
        #: The swing foot's tilt: its start rotation and the rotation vector to its landing tilt.
        self._swing_tilt: tuple[np.ndarray, np.ndarray] | None = None
        #: Ground normal (world, unit) under each foot that the stance-ankle compensator aims the
        #: sole at: None the vertical; with ground_adaptation the landed foot's settled normal.
        self._ground_normal: dict[str, tuple[float, float, float] | None] = {s: None for s in SIDES}

        self.phase = Phase.SETTLE
        self.reference: LipmReference | StepPlan | HeadingPlan = hold_reference(com[:2], 0.0, self.omega)
        #: Steps planned in the stance heading (turn_per_step != 0).
        self.turning = p.turn_per_step != 0.0
        #: Commanded heading (yaw) [rad] of each foot: the frame of each step's plan (turning).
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
        self.steps_completed = 0
        self.stopped = False
        self.finished = False
        #: One record per planned step (plan and touchdown), in order.
        self.step_records: list[dict[str, Any]] = []
        # Feedback stepping (beyond the thesis): the current step replanned during its single
        # support at ``feedback_rate`` from the measured CoM (lipm_opt.feedback.Replanner).
        self._replanner: Replanner | None = None
        self._replan_every = math.inf
        self._next_replan = math.inf
        self.step_end = math.inf
        self._stance_zmp = np.zeros(2)
        #: Replans made / replans whose plan could not meet the boundedness condition in bounds.
        self.replans = 0
        self.replans_infeasible = 0
        #: Replans solved again with the step time free because their fixed-time plan was
        #: infeasible (``feedback_free_time="infeasible"``; counted in ``replans`` once).
        self.retimed_replans = 0
        #: Touchdown replans (on the landed foot) / those the later steps could not make up.
        self.touchdown_replans = 0
        self.touchdown_replans_infeasible = 0
        #: Single supports in which the stance foot was released onto a ground edge under its
        #: sole (ground_adaptation, _release_on_edge), and the index of the last such step.
        self.edge_releases = 0
        self._edge_released = -1
        #: Feedback checks of the capture point (replans are made only outside the dead zone).
        self.replan_checks = 0
        #: Dead zone (x, y) [m] of the capture-point error per stance foot (see _replan).
        self._deadband = {
            s: (
                p.feedback_deadband * 0.5 * (robot.feet[s].x_max - robot.feet[s].x_min),
                p.feedback_deadband * 0.5 * (robot.feet[s].y_max - robot.feet[s].y_min),
            )
            for s in SIDES
        }
        if p.feedback_rate > 0.0:
            limits = robot.stepping_limits if robot.stepping_limits is not None else SteppingLimits()
            # the free-time replans' step periods: feedback_period_range times the nominal
            # period, within the robot's bounds
            (lo, hi), period = limits.period_bounds, self.walk_gait.period
            f_lo, f_hi = p.feedback_period_range
            lo, hi = max(lo, f_lo * period), min(hi, f_hi * period)
            if lo > hi:
                raise WalkingParameterError(
                    f"feedback_period_range {p.feedback_period_range} times the period {period:g} s "
                    f"misses the robot's step periods {limits.period_bounds} s"
                )
            limits = replace(limits, period_bounds=(lo, hi))
            self._replanner = Replanner(self.walk_gait, limits)
            self._nominal_gait = p.gait(
                self.z_walk, "thesis", step_width=w, swing_speed=robot.swing_speed
            )
            self._replan_every = 1.0 / p.feedback_rate
        #: Speed commands (issue 11): each walking step's period by case I for the commanded speed.
        self.speed_profile = SpeedProfile(p.speed_profile) if p.speed_profile is not None else None
        if self.speed_profile is not None:
            base = robot.stepping_limits if robot.stepping_limits is not None else SteppingLimits()
            self._speed_limits = replace(base, period_bounds=p.speed_period_bounds)
        self.walk_start_x: float | None = None
        self.status = ControllerStatus(stance=self.stance)
        self._command = JointCommand(cfg.q[7:].copy(), self._scale.copy())
        self._scale_out = self._command.stiffness_scale  # replaced (not edited) when it changes

    # ------------------------------------------------------------------ state and kinematics
    def _state(
        self, meas: Measurement, support: str, initialise: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio (q, v) of the measurement: base from truth or from the estimator."""
        quat = meas.imu_orientation
        w, x, y, z = quat.tolist() if type(quat) is np.ndarray else (float(c) for c in quat)
        joints_q = np.asarray(meas.q, dtype=float)
        joints_v = np.asarray(meas.v, dtype=float)
        if self._estimator is not None and not initialise:
            est = self._estimator.update(
                meas.t, joints_q, joints_v, meas.imu_orientation, meas.imu_angular_velocity, support
            )
            return est.q, est.v
        if meas.base_position is None or meas.base_linear_velocity is None:
            raise ControllerError(
                "base_state 'truth' needs base_position and base_linear_velocity in the measurement"
            )
        q = np.empty(self.model.nq)
        q[0:3] = meas.base_position
        q[3:7] = (x, y, z, w)
        q[7:] = joints_q
        v = np.empty(self.model.nv)
        # World-frame base velocity into the base frame (Pinocchio's free-flyer convention):
        # R^T u, the rotation by the conjugate quaternion, in plain floats.
        ux, uy, uz = np.asarray(meas.base_linear_velocity, dtype=float).tolist()
        x, y, z = -x, -y, -z
        tx, ty, tz = 2.0 * (y * uz - z * uy), 2.0 * (z * ux - x * uz), 2.0 * (x * uy - y * ux)
        v[0:3] = (
            ux + w * tx + (y * tz - z * ty),
            uy + w * ty + (z * tx - x * tz),
            uz + w * tz + (x * ty - y * tx),
        )
        v[3:6] = meas.imu_angular_velocity
        v[6:] = joints_v
        if initialise and self._estimator is not None:
            self._estimator.reset(q, v)
        return q, v

    def _kinematics(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """CoM position and velocity [m, m/s] at (q, v); the sole placements updated.

        One evaluation for the tick: the WBC's :class:`~wbc_qp.configuration.Configuration`
        (kinematics, joint and CoM Jacobians), which its ``step`` then finds cached; the CoM
        velocity is ``J_c v``. The CoM is a view of the kinematics (valid until the next tick).
        """
        cfg = self._config.update(q)
        return cfg.com, cfg.com_jacobian.dot(v)  # (ndarray.dot: cheaper than @ at this size)

    def _sole_spacing(self) -> float:
        """|lateral distance| [m] of the soles in the frame of their mean heading."""
        left, right = self._sole(0), self._sole(1)
        fwd = left.rotation[:2, 0] + right.rotation[:2, 0]
        fwd /= np.linalg.norm(fwd)
        d = left.translation[:2] - right.translation[:2]
        return abs(float(-fwd[1] * d[0] + fwd[0] * d[1]))

    def _sole(self, i: int) -> pin.SE3:
        return self._config.data.oMf[self._sole_id[i]]

    def _feet_corners(self, i: int) -> np.ndarray:
        """World xy (4, 2) of foot ``i``'s contact rectangle corners."""
        return np.array(self._corners_xy(i))

    def _corners_xy(self, i: int, sole: tuple[list, list] | None = None) -> list[tuple[float, float]]:
        """World xy of foot ``i``'s contact rectangle corners, plain floats (4 x 2); ``sole``:
        its (rotation, position) as nested lists when already read (:meth:`_soles_floats`)."""
        if sole is None:
            side = SIDES[i]
            cfg = self._config
            sole = (cfg.sole_rotation[side].tolist(), cfg.sole_position[side].tolist())
        ((r00, r01, _), (r10, r11, _), _), (tx, ty, _) = sole
        return [(r00 * cx + r01 * cy + tx, r10 * cx + r11 * cy + ty) for cx, cy in self._corners_list[i]]

    def _soles_floats(self) -> tuple[tuple[list, list], tuple[list, list]]:
        """(rotation 3 x 3, position 3) of each sole (left, right) as nested lists of floats,
        at the last kinematics."""
        r, p = self._config.sole_rotation, self._config.sole_position
        return (r["left"].tolist(), p["left"].tolist()), (r["right"].tolist(), p["right"].tolist())

    # ------------------------------------------------------------------ stiffness
    def _soften(self, side: str, soft: bool) -> None:
        """Compliant swing ankle (4.3.1.5): the ankle servos at ``landing_ankle_kp``."""
        if self._soft[side] == soft:
            return
        j = self.robot.ankle_joints[side]
        if soft:
            self._scale[j] = self.params.landing_ankle_kp / self._kp[j]
        else:
            self._scale[j] = 1.0
        kp = self._kp[j] * self._scale[j]
        self._inv_kp[j] = np.where(kp > 0.0, 1.0 / np.maximum(kp, 1e-300), 0.0)
        self._soft[side] = soft
        self._scale_out = self._scale.copy()

    def load_offset(self, support: str, zmp_ref: np.ndarray, com_acc: np.ndarray | None) -> np.ndarray:
        """Servo offset τ/kp [rad] (12,) holding the planned load, at the controller's last
        kinematics (call after :meth:`update` or ``wbc.step``).

        The thesis' joint servos are PID (integral action); position servos without it sag under
        load. With the contact force f = M (ẍ_c,ref - g) (LIPM: horizontal ẍ_ref, or 0 for the
        static gravity load only) the joints hold, quasi-statically, τ = J_c^T f - Σ J_i^T F_i
        (the generalized force of a uniform field is J_c^T of its resultant). The sole wrenches
        F_i = w_i (f, (c - p_w) x f), Σ w_i = 1, p_w = Σ w_i p_i, balance the base rows; their
        centre of pressure is the LIPM ZMP of the reference. In double support w follows the
        reference ZMP's position between the feet.
        """
        cfg = self.wbc.config
        f = self._force
        if com_acc is None:
            f[0] = f[1] = 0.0
        else:
            np.multiply(com_acc, self._mass, out=self._force_xy)
        if support != "double":
            # One foot: τ = J_c^T f with J_c the stance-fixed CoM Jacobian (3.19) just evaluated.
            tau = f.dot(self.wbc.last_jacobian[0:3])
            tau *= self._inv_kp
            return tau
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

    @property
    def servo_stiffness(self) -> np.ndarray:
        """The servo stiffness (12,) [N m/rad] the last command asks for."""
        return self._kp * self._scale

    # ------------------------------------------------------------------ phases
    def _begin_start(self, com: np.ndarray) -> None:
        p = self.params
        i = SIDES.index(self.stance)
        stance_xy = self._sole(i).translation[:2].copy()
        swing_xyz = self._sole(1 - i).translation.copy()
        # The first step's thesis design (its x_u target depends on the stance foot only).
        dry = plan_step(
            p.gait(
                self.z_walk, "thesis", step_width=self.step_width, swing_speed=self.robot.swing_speed
            ),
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
        self.phase = Phase.START

    def _begin_step(self, t: float, com: np.ndarray, vcom: np.ndarray) -> None:
        p = self.params
        if self.speed_profile is not None and self.step_records:
            prev = self.step_records[-1]  # its measured speed: CoM x advance over its duration
            prev["measured_speed"] = (float(com[0]) - prev["com"][0]) / max(t - prev["t0"], 1e-9)
        if self.step_index >= 0:
            self.stance = _other(self.stance)
        self.step_index += 1
        k = self.step_index
        i_st = SIDES.index(self.stance)
        stance_sole = self._sole(i_st).translation
        stance_xy, stance_z = stance_sole[:2].copy(), float(stance_sole[2])
        swing_xyz = self._sole(1 - i_st).translation.copy()
        #: Planned landing height [m] and apex above it [m] of this step's swing (level ground:
        #: 0 and ``swing_height``; ground adaptation: below), also for the feedback replans'
        #: retargeted swings.
        self._land_z, self._swing_h = 0.0, p.swing_height
        if p.ground_adaptation:
            # Unknown ground: plan low, detect high. The swing plans to land on the lower of
            # the level the walk started on and the stance sole's height, with its apex
            # swing_height above the higher of the stance sole and its own start: a ground
            # higher than planned is met early and taken by force, a lower one is not hovered
            # over at the stance height (a foot held flat there over a step-down's edge tipped
            # Talos over its toe).
            self._land_z = min(stance_z, self.sole_z_home)
            self._swing_h = max(stance_z, float(swing_xyz[2])) - self._land_z + p.swing_height
            self._gaits = (self._landing_gait(self.walk_gait), self._landing_gait(self.stop_gait))
        land_z, swing_h = self._land_z, self._swing_h
        if p.ground_adaptation and not self.turning:
            # the swing foot turns from its tilt to the stance foot's held one once that rested
            # flat on a slope within ground_slope_limit (the ground ahead is unknown: its best
            # guess is the ground under the stance foot, as for the height)
            # (a stance foot left on an edge, or settled across one beyond the slope limit,
            # keeps the swing's tilt; the rotations are read only when the tilt is used)
            if self._flat[self.stance]:
                r1 = getattr(self.targets, f"{self.stance}_foot_rotation")
                if r1[2, 2] >= math.cos(p.ground_slope_limit):
                    r0 = getattr(self.targets, f"{_other(self.stance)}_foot_rotation").copy()
                    self._swing_tilt = (r0, pin.log3(r0.T @ r1))
        if p.ground_adaptation and p.constant_height:
            z_to = self.z_walk + (stance_z - self.sole_z_home)
            self._z_ramp = (self.z_ref, z_to, t, p.swing_duration)
        else:
            self.z_ref = self.z_walk if p.constant_height else float(com[2])
        walk_gait, stop_gait = self._gaits
        is_stop = p.stop and k >= p.steps
        plan: Any
        speed_cmd: Any = None
        if is_stop:
            fwd = (
                p.single_support_length + p.step_length
                if p.stop_step_length is None
                else p.stop_step_length
            )
            if self.turning:
                plan = self._plan_turned(t, com, vcom, stance_xy, swing_xyz, stop_fwd=fwd)
            else:
                plan = plan_stop(
                    stop_gait,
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
            self.phase = Phase.STOP_SINGLE
        elif p.replan or self.master_plan is None:
            gait = walk_gait
            if self.speed_profile is not None:
                speed_cmd, gait = self._speed_gait(t, com, vcom, stance_xy)
                if p.ground_adaptation:
                    gait = self._landing_gait(gait)
            if not p.replan:
                gait = GaitParameters(**{**_gait_kwargs(gait), "n_preview": max(p.steps, 1)})
            if self.turning:
                plan = self._plan_turned(t, com, vcom, stance_xy, swing_xyz)
            else:
                if self._replanner is not None:
                    # Feedback stepping: the step starts on the nominal design (the thesis
                    # policy); the measurement enters through the capture point's error outside
                    # the ankle's dead zone, by the replan of this same tick (see _replan).
                    gait = self._nominal_gait
                    if p.ground_adaptation:  # (the walking gait's swing, above)
                        gait = self._landing_gait(gait)
                plan = plan_step(gait, com[:2], vcom[:2], stance_xy, self.stance, swing_xyz, t)
            if not p.replan:
                self.master_plan = plan
            self.reference = plan
            self.swing = plan.swing_trajectory
            self.phase = Phase.SINGLE
        else:
            plan = self.master_plan
            self.reference = plan
            landing = plan.footholds[k]
            self.swing = quintic_swing(
                swing_xyz, landing, t, p.swing_duration, swing_h, landing_height=land_z,
                cruise=self.walk_gait.cruise_for(swing_xyz, landing, p.swing_duration),
            )  # fmt: skip
            self.phase = Phase.SINGLE
        self.step_t0 = t
        #: Whether the swing foot has left the ground in this single support (its sensed normal
        #: force at most ``contact_threshold``): an early touchdown needs it (a foot that has not
        #: lifted yet, e.g. one still loaded after a push toward it, has not touched down).
        self._lifted = False
        self.touchdown_time = t + (self.swing.duration if self.swing is not None else p.swing_duration)
        #: End of the current step (its double support) [s].
        self.step_end = t + self.reference.duration
        self._stance_zmp = stance_xy
        self._next_replan = t if self.phase == Phase.SINGLE and self._replanner else math.inf
        if self.walk_start_x is None:
            self.walk_start_x = float(com[0])
        shift = (
            plan.step_length
            if (p.replan or k == 0 or is_stop)
            else tuple(plan.shifts[min(k, len(plan.shifts) - 1)])
        )
        record: dict[str, Any] = {
            "index": k,
            "t0": t,
            "stance": self.stance,
            "stop": is_stop,
            "stance_foot": stance_xy.tolist(),
            "com": com[:2].tolist(),
            "com_vel": vcom[:2].tolist(),
            "step_length": [float(shift[0]), float(shift[1])],
            "planned_landing": [float(v) for v in self.swing.landing[:2]],
            "swing_cruise": float(getattr(self.swing, "cruise", 0.0)),
            "feasible": bool(getattr(plan, "feasible", True)),
            "landing": None,
            "touchdown": None,
        }
        if self.speed_profile is not None and not is_stop and speed_cmd is not None:
            record["commanded_speed"] = speed_cmd.speed
            record["period"] = float(self.reference.duration)
            record["period_exact"] = bool(speed_cmd.exact)
        if self.turning:
            record["heading"] = self.heading[self.stance]
            record["landing_yaw"] = self.heading[_other(self.stance)]
        self.step_records.append(record)

    def _landing_gait(self, gait: GaitParameters) -> GaitParameters:
        """``gait`` with this step's planned landing height and swing apex (:meth:`_begin_step`;
        ground adaptation)."""
        return replace(gait, landing_height=self._land_z, swing_height=self._swing_h)

    def _speed_gait(
        self, t: float, com: np.ndarray, vcom: np.ndarray, stance_xy: np.ndarray
    ) -> tuple[Any, GaitParameters]:
        """The commanded speed's step: its period T by case I (2.31) from the CoM and the stance
        ZMP now (:func:`lipm_opt.feedback.period_for_speed`, within the stepping limits' period
        bounds, rounded to 10 ms so that the planner's cached maps stay few) and the gait of the
        step, foot advance d = vT (Δx = vT - d_ss), planned by the thesis policy."""
        assert self.speed_profile is not None
        g = self.walk_gait
        v = self.speed_profile.speed(t - self.t_first_step)
        cmd = period_for_speed(
            g, v, self._speed_limits, float(com[0]), float(vcom[0]), float(stance_xy[0])
        )
        lo, hi = self._speed_limits.period_bounds
        period = min(max(round(cmd.period, 2), lo), hi)
        dx = cmd.speed * period - g.single_support_length
        kw = {**_gait_kwargs(g), "period": period, "step_length": dx, "velocity_policy": "thesis"}
        return cmd, GaitParameters(**kw)

    def _warped_swing_time(self, t: float) -> float:
        """Ground adaptation: the swing's clock for x and y, run faster by 1 /
        ``landing_xy_fraction`` so that the foot is over its landing point at that fraction of
        the swing and comes down vertically [s]."""
        t0s = self.swing.t0
        return t0s + min((t - t0s) / self.params.landing_xy_fraction, self.swing.duration)

    def _feedback_state(
        self, t: float, com: np.ndarray, vcom: np.ndarray, measured_position: bool = True
    ) -> tuple[tuple[float, float], tuple[float, float], bool]:
        """The CoM state (x, y) [m], (ẋ, ẏ) [m/s] a feedback replan starts from, and whether the
        measured capture point has left the dead zone (:meth:`_replan`).

        The unstable component x_u = x_c + ẋ_c/ω is the reference's moved by the part of the
        error e = x_u,measured - x_u,ref outside the dead zone; the stabilizer keeps the error
        inside it. With ``measured_position`` (the mid-step replans) the position is the
        measured CoM's (the stabilizer's position error is reset, its velocity error is at most
        ω times the dead zone); else (the touchdown replans) the reference's, continuous, its
        velocity jumping by ω times the excess. (From the measured position at touchdown too,
        Talos fell over an unknown 2 cm step-up with feedback stepping, in step 14; from the
        reference's position mid-step too, the legs lost the gait-grid cell T 0.5 s, r 0.1.)"""
        c_ref, cv_ref, _ = self.reference.com(t)
        (rx, ry), (rvx, rvy) = c_ref[0].tolist(), cv_ref[0].tolist()
        w = self.omega
        (mx, my, _), (mvx, mvy, _) = com.tolist(), vcom.tolist()
        # the ankle's reach on the capture point over the remaining single support (_replan)
        reach = 1.0 - math.exp(-w * max(self.touchdown_time - t, 0.0))
        dx, dy = self._deadband[self.stance]
        dx, dy = dx * reach, dy * reach
        if measured_position and self._stance_tilted():
            dx = dy = 0.0
        ux, uy = rx + rvx / w, ry + rvy / w
        ex, ey = mx + mvx / w - ux, my + mvy / w - uy
        ex = math.copysign(max(abs(ex) - dx, 0.0), ex)
        ey = math.copysign(max(abs(ey) - dy, 0.0), ey)
        outside = ex != 0.0 or ey != 0.0
        if measured_position:
            return (mx, my), (w * (ux + ex - mx), w * (uy + ey - my)), outside
        return (rx, ry), (rvx + w * ex, rvy + w * ey), outside

    def _stance_tilted(self) -> bool:
        """Whether the stance sole is tilted from its held ground normal by more than
        ``feedback_tilt_trigger`` [rad] (0: never): the foot rotates about an edge of its
        support, the ankle has no reach left. With ``ground_adaptation`` only once the foot has
        settled flat (:meth:`_settle_landed`): before that its held normal is not the ground's
        (a sole landed across an edge of unknown ground is tilted, resting on that edge)."""
        lim = self.params.feedback_tilt_trigger
        if lim <= 0.0:
            return False
        if self.params.ground_adaptation and not self._flat[self.stance]:
            return False  # unknown ground, the foot not yet settled flat: no normal to judge by
        i = SIDES.index(self.stance)
        zx, zy, zz = self._sole(i).rotation[:, 2].tolist()
        normal = self._ground_normal[self.stance]
        nx, ny, nz = (0.0, 0.0, 1.0) if normal is None else normal
        return zx * nx + zy * ny + zz * nz < math.cos(lim)

    def _replan(self, t: float, com: np.ndarray, vcom: np.ndarray) -> None:
        """Feedback stepping: the rest of the current step replanned when the measured capture
        point leaves the dead zone that the stance ankle handles (the landing, and with
        ``feedback_free_time`` True the touchdown time; the swing retargeted from its reference's
        position, velocity and acceleration now). With ``feedback_free_time="infeasible"`` the
        touchdown time stays unless the fixed-time plan is infeasible, that is, no landing
        within the stepping limits meets the boundedness condition (2.16); that replan is solved
        again with the time free and counted (:attr:`retimed_replans`).

        The stabilizer (4.10) tracks the reference CoM by moving the ZMP inside the stance foot
        (the ankle strategy). A ZMP offset δ held over the remaining single support τ moves the
        unstable component x_u*(t) of (2.16) by δ (1 - e^{-ωτ}), while the landing moves it by
        about e^{-ωτ} times its shift: early in a step the ankle is the strong actuator (at
        τ = 0.9 s a 1 cm capture-point error costs a 1 cm ZMP offset or a 0.4 m longer step).
        So the dead zone per axis is ±``feedback_deadband`` x the stance foot's half-extent x
        (1 - e^{-ωτ}): the errors the ankle can absorb before touchdown; inside it no replan is
        made (the plan, consistent with the boundedness condition, stays), outside it the part
        beyond the dead zone goes to the footholds. The replan starts from the measured CoM
        position with x_u at the reference's moved by that part (:meth:`_feedback_state`; not
        from the raw measured velocity, which would pass the measurement's ringing, amplified
        by the step gain, to the landing). The dead zone assumes the ankle's full reach: while the
        stance sole is tilted beyond ``feedback_tilt_trigger`` from its ground normal
        (:meth:`_stance_tilted`; the foot rotates about an edge, its centre of pressure pinned
        there) the ankle has none, and the whole error goes to the footholds. Beyond the
        thesis."""
        assert self._replanner is not None
        self._next_replan += self._replan_every
        remaining = self.touchdown_time - t
        if remaining <= self._replanner.limits.min_remaining_time:
            return  # too close to touchdown: the landing stays
        self.replan_checks += 1
        pos, vel, outside = self._feedback_state(t, com, vcom)
        if not outside:
            return
        sp, sv, sa = self.swing.evaluate(t)
        if self.params.ground_adaptation:
            # The commanded xy run on the swing's warped clock (_warped_swing_time): retarget from
            # that state, in that clock's units, so that the new swing, warped alike, continues
            # the command (z runs on real time).
            wp, wv, wa = self.swing.evaluate(self._warped_swing_time(t))
            sp, sv, sa = sp.copy(), sv.copy(), sa.copy()
            sp[0, :2], sv[0, :2], sa[0, :2] = wp[0, :2], wv[0, :2], wa[0, :2]
        args = (
            t, pos, vel, self.reference.zmp(t)[0], self._stance_zmp, self.stance, remaining,
            t - self.step_t0, sp[0], sv[0], sa[0],
        )  # fmt: skip
        free = self.params.feedback_free_time
        kw = {"landing_height": self._land_z, "swing_height": self._swing_h}
        plan = self._replanner.replan(*args, free_time=free is True, **kw)
        retimed = free == "infeasible" and not plan.feasible
        if retimed:  # the fixed-time plan cannot capture the state: solve it with τ free
            plan = self._replanner.replan(*args, free_time=True, **kw)
            self.retimed_replans += 1
        self.replans += 1
        if not plan.feasible:
            self.replans_infeasible += 1
        self.reference = plan
        self.swing = plan.swing_trajectory
        self.touchdown_time = plan.touchdown
        self.step_end = self.step_t0 + plan.period
        rec = self.step_records[-1]
        rec["replans"] = rec.get("replans", 0) + 1
        if retimed:
            rec["retimed_replans"] = rec.get("retimed_replans", 0) + 1
        rec["replanned_landing"] = [float(v) for v in plan.landing[:2]]
        rec["feasible"] = bool(rec["feasible"] and plan.feasible)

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
        swing = _other(self.stance)
        land = psi if stop_fwd is not None else psi + self.params.turn_per_step
        yaw = (self.heading[swing], land)
        if stop_fwd is None:
            plan = plan_in_heading(
                psi, self._gaits[0], com[:2], vcom[:2], stance_xy, self.stance, swing_xyz, t,
                swing_yaw=yaw,
            )  # fmt: skip
        else:
            plan = plan_in_heading(
                psi, self._gaits[1], com[:2], vcom[:2], stance_xy, self.stance, swing_xyz, t,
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

    def _begin_double(self, t: float, com: np.ndarray, vcom: np.ndarray) -> None:
        self._ds_base = self.stance
        self._descending = False
        if self._swing_tilt is not None:  # the tilt reached, whatever the touchdown time
            r0, w = self._swing_tilt
            setattr(self.targets, f"{_other(self.stance)}_foot_rotation", r0 @ pin.exp3(w))
            self._swing_tilt = None
        adapt = self.params.ground_adaptation
        for i, s in enumerate(SIDES):
            self._feet_hold[s] = self._sole(i).translation.copy()
            if not adapt:
                self._feet_hold[s][2] = 0.0
        if adapt and not self.turning:  # the landed foot keeps its commanded tilt until settled
            landed = _other(self.stance)
            rot = getattr(self.targets, f"{landed}_foot_rotation")
            nx, ny, nz = rot[:, 2].tolist()
            self._ground_normal[landed] = (nx, ny, nz)
        self._touchdown_z = float(self._feet_hold[_other(self.stance)][2])
        self._lowered = False
        self._flat[_other(self.stance)] = False
        rec = self.step_records[-1]
        rec["landing"] = self._feet_hold[_other(self.stance)][:2].tolist()
        # where the swing was sent at touchdown (its planned or last replanned landing) [m]
        rec["landing_target"] = [float(v) for v in self.swing.landing[:2]]
        rec["touchdown"] = t - self.step_t0
        if self._replanner is not None and self.phase == Phase.SINGLE and not self.turning:
            self._replan_landed(t, com, vcom, self._feet_hold[_other(self.stance)])
        self.phase = Phase.STOP_DOUBLE if self.phase == Phase.STOP_SINGLE else Phase.DOUBLE

    def _replan_landed(self, t: float, com: np.ndarray, vcom: np.ndarray, landed: np.ndarray) -> None:
        """Feedback stepping at touchdown: the double support and the later steps replanned on
        the landing where the foot is (not where it was planned: an early touchdown, or a swing
        that did not reach its retargeted landing), from the reference state moved by the capture
        point's error outside the dead zone (:meth:`_feedback_state`; at touchdown the dead zone
        is empty, the ankle's reach is spent). Without it the reference ZMP of the double
        support travels to the planned landing, and the stabilizer drives the CoM after a foot
        that is not there. The step keeps its planned end: after an early touchdown the ZMP
        stays on the stance foot's travel until the planned touchdown, then moves to the landed
        foot over r T. A landing the later steps cannot make up is a plan with its violation
        reported (the step record's ``landed_replan`` False, counted), whose reference CoM is
        the bounded one: the stabilizer then drives the CoM toward it while the ZMP spans both
        feet."""
        assert self._replanner is not None
        pos, vel, _ = self._feedback_state(t, com, vcom, measured_position=False)
        lx, ly, lz = landed.tolist()
        plan = self._replanner.replan(
            t, pos, vel, self.reference.zmp(t)[0], self._stance_zmp, self.stance,
            max(self.touchdown_time - t, 1e-3), t - self.step_t0, (lx, ly, lz),
            landing_height=lz, landing=(lx, ly),
        )  # fmt: skip
        self.reference = plan
        self.step_end = self.step_t0 + plan.period
        self.touchdown_replans += 1
        if not plan.feasible:
            self.touchdown_replans_infeasible += 1
        rec = self.step_records[-1]
        rec["landed_replan"] = bool(plan.feasible)

    def _settle_landed(self, meas: Measurement) -> None:
        """Unknown ground: the landed foot's held pose settles onto the ground during the double
        support (beyond the thesis; the compensator (4.14) aims the sole at the held normal).

        * Unloaded (normal force at most ``contact_threshold``: the foot bounced, or touched down
          on its heel or toe above the sole plane): its held height is lowered at
          ``touchdown_descent_speed``, at most ``touchdown_max_descent`` below its touchdown,
          and held at its measured height once it bears load again.
        * Loaded, centre of pressure near an edge (beyond ``landing_cop_band``, 70 % by default,
          of the sole's half-length or half-width: the foot rests on that edge): a CoP
          admittance tilts the held rotation,
          ``landing_cop_rate`` [rad/(m s)] times the CoP's distance beyond that band.
        * Loaded (normal force at least ``touchdown_force``), CoP inside that band: the foot
          rests flat on the ground (a sole touching it along an edge only has its CoP on that
          edge, whatever the load), so its measured rotation and height are the ground's; they
          become the held pose. (The rotation measured at the first contact is not: it carries
          the swing's pitch error, 2-4 deg on Talos at 0.3 m steps, which held as the ground's
          tilt leaned the robot about its next stance ankle.) A ground edge under the sole,
          the CoP pinned on it inside the band, is not told apart here: the foot is taken as
          resting flat, and :meth:`_release_on_edge` lets it turn in the single support."""
        side = _other(self.stance)
        i = SIDES.index(side)
        w = meas.foot_wrenches[i]
        fz = float(w[2])
        p = self.params
        if fz <= p.contact_threshold:
            # the foot has left the ground again (it bounced, or its touchdown was on an edge
            # above the sole plane): keep lowering it, as a late touchdown, until it bears load
            hold = self._feet_hold[side]
            if self._touchdown_z - hold[2] < p.touchdown_max_descent:
                hold[2] -= p.touchdown_descent_speed / p.control_rate
                self._lowered = True
            return
        if self._lowered:  # back on the ground: held where it is, not pressed further down
            self._feet_hold[side][2] = float(self._sole(i).translation[2])
            self._lowered = False
        ex, ey = self._cop_beyond_band(side, w)
        k = p.landing_cop_rate
        name = "left_foot_rotation" if side == "left" else "right_foot_rotation"
        if ex == 0.0 and ey == 0.0:
            if fz >= p.touchdown_force:
                self._feet_hold[side][2] = float(self._sole(i).translation[2])
                rot = self._sole(i).rotation.copy()
                setattr(self.targets, name, rot)
                nx, ny, nz = rot[:, 2].tolist()
                self._ground_normal[side] = (nx, ny, nz)
                self._flat[side] = True
            return
        if k == 0.0:
            return
        self._flat[side] = False
        dt = 1.0 / p.control_rate
        d_pitch, d_roll = -k * ex * dt, k * ey * dt
        rot = getattr(self.targets, name) @ pin.rpy.rpyToMatrix(d_roll, d_pitch, 0.0)
        setattr(self.targets, name, rot)
        nx, ny, nz = rot[:, 2].tolist()
        self._ground_normal[side] = (nx, ny, nz)

    def _cop_beyond_band(self, side: str, wrench: np.ndarray) -> tuple[float, float]:
        """How far [m] (signed, sole frame x and y) the centre of pressure of ``side``'s sole
        wrench (normal force above ``contact_threshold``) lies beyond ``landing_cop_band``
        times the sole's half-length and half-width from its centre; (0, 0) inside."""
        fz = float(wrench[2])
        lx, ly = -float(wrench[4]) / fz, float(wrench[3]) / fz
        r = self.robot.feet[side]
        cx, cy = 0.5 * (r.x_max + r.x_min), 0.5 * (r.y_max + r.y_min)
        hx, hy = 0.5 * (r.x_max - r.x_min), 0.5 * (r.y_max - r.y_min)
        band = self.params.landing_cop_band
        ex = max(abs(lx - cx) - band * hx, 0.0) * math.copysign(1.0, lx - cx)
        ey = max(abs(ly - cy) - band * hy, 0.0) * math.copysign(1.0, ly - cy)
        return ex, ey

    def _release_on_edge(self, meas: Measurement, rotation: list[list[float]]) -> None:
        """Unknown ground, single support: a loaded stance foot (normal force above
        ``touchdown_force``) whose measured sole has tilted more than ``edge_release_tilt``
        from its held ground normal while its centre of pressure lies inside
        ``landing_cop_band`` pivots on a ground edge under its sole (a foot flat on the ground
        can only roll about its own edge, its CoP then on that edge). From then on, for the rest
        of the step and while the CoP stays inside the band, the held normal that the
        stance-ankle compensator (4.14) aims the sole at is the measured one: the ankle lets the
        foot turn onto the lower ground beyond the edge (heel down across a step-up's edge, toe
        down across a step-down's), where held flat the robot turned about the edge instead
        (beyond the thesis). The step record's ``edge_release`` marks such a step. ``rotation``:
        the stance sole's measured rotation as nested lists (:meth:`_soles_floats` of the tick)."""
        side = self.stance
        i = SIDES.index(side)
        w = meas.foot_wrenches[i]
        fz = float(w[2])
        p = self.params
        if fz <= p.touchdown_force:
            return
        if self._cop_beyond_band(side, w) != (0.0, 0.0):
            return  # the CoP on (near) the sole's own edge: the compensator holds the foot
        zx, zy, zz = rotation[0][2], rotation[1][2], rotation[2][2]
        if self._edge_released != self.step_index:
            normal = self._ground_normal[side]
            nx, ny, nz = (0.0, 0.0, 1.0) if normal is None else normal
            if zx * nx + zy * ny + zz * nz >= math.cos(p.edge_release_tilt):
                return
            self._edge_released = self.step_index
            self.edge_releases += 1
            self.step_records[-1]["edge_release"] = True
        self._ground_normal[side] = (zx, zy, zz)

    def _finish(self) -> JointCommand:
        self.phase = Phase.ENDED
        self.finished = True
        self.status.active = False
        return self._command

    def _advance_phase(self, t: float, com: np.ndarray, vcom: np.ndarray, normal: np.ndarray) -> bool:
        """Phase transitions of this tick (module docstring of :mod:`.phases`); False when the
        walk has just ended."""
        p = self.params
        ph = self.phase
        if ph == Phase.SETTLE and t >= self.t_start - 1e-9:
            self._begin_start(com)
        elif ph == Phase.START and t >= self.t_first_step - 1e-9:
            if p.steps == 0 and not p.stop:
                return False
            self._begin_step(t, com, vcom)
        elif ph.single_support:
            s = t - self.step_t0
            swing_side = 1 - SIDES.index(self.stance)
            fz_swing = float(normal[swing_side])
            if fz_swing <= p.contact_threshold:
                self._lifted = True
            early = (
                p.touchdown_detection
                and self._lifted
                and s >= self._touchdown_fraction * (self.touchdown_time - self.step_t0)
                and fz_swing > p.touchdown_force
            )
            if t >= self.touchdown_time - 1e-9 or early:
                late = t - self.touchdown_time
                if (
                    p.ground_adaptation
                    and float(normal[swing_side]) <= p.touchdown_force
                    and p.touchdown_descent_speed * late < p.touchdown_max_descent
                ):
                    self._descending = True  # no ground yet: keep lowering the foot
                else:
                    self._begin_double(t, com, vcom)
        if self.phase.double_support_of_step and t >= self.step_end - 1e-9:
            if self.phase == Phase.DOUBLE:
                self.steps_completed += 1
                if p.stop or self.step_index + 1 < p.steps:
                    self._begin_step(t, com, vcom)
                else:
                    return False
            else:
                self.stopped = True
                self.phase = Phase.HOLD
                self.end_time = t + p.hold_time
        return not (self.phase == Phase.HOLD and t >= self.end_time - 1e-9)

    # ------------------------------------------------------------------ control tick
    def update(self, meas: Measurement) -> JointCommand:
        """One control tick: the joint command for ``meas`` (see the module docstring).

        After the walk has ended (:attr:`finished`) the last command is returned unchanged.
        Raises :class:`ControllerError` when no command can be computed.
        """
        if self.finished:
            return self._command
        p = self.params
        t = float(meas.t)
        support_now = "double" if not self.phase.single_support else self.stance
        try:
            q, v = self._state(meas, support_now)
        except WbcInputError as exc:
            raise ControllerError(f"measurement: {exc}") from exc
        if not math.isfinite(float(_SUM(q)) + float(_SUM(v))):
            raise ControllerError("measurement: non-finite state")
        com, vcom = self._kinematics(q, v)
        # the soles' placements as plain floats, once (the ZMP and the support corners)
        soles = self._soles_floats()
        fz_l, fz_r, c_left, c_right, zx, zy = feet_zmp_floats(
            np.asarray(meas.foot_wrenches, dtype=float).tolist(),
            (soles[0][0], soles[1][0]),
            (soles[0][1], soles[1][1]),
            p.contact_threshold,
        )
        contact = _CONTACT[c_left][c_right]
        if c_left or c_right:
            zmp_raw = np.array((zx, zy))
            self._zmp_hold = zmp_raw
        else:  # no foot loaded: the ZMP is undefined; the filter holds its last input
            zmp_raw = self._zmp_hold
            zx, zy = zmp_raw.tolist()
        fx, fy = self.lowpass.update_xy(zx, zy)
        zmp_f = np.array((fx, fy))

        try:
            if not self._advance_phase(t, com, vcom, (fz_l, fz_r)):
                return self._finish()
            if self.phase == Phase.SINGLE and t >= self._next_replan - 1e-9:
                self._replan(t, com, vcom)
        except (InvalidParameterError, PlanningError) as exc:  # e.g. the planner's range
            raise ControllerError(f"planner: {exc}") from exc

        # --- references
        ref = self.reference
        c_ref, cv_ref, c_acc = ref.com(t)
        p_ref = ref.zmp(t)[0]
        c_ref, cv_ref, c_acc = c_ref[0], cv_ref[0], c_acc[0]
        tg = self.targets
        tg.com_position[0:2] = c_ref
        if self.phase == Phase.START and p.com_height_offset:
            u = min(max((t - self.t_start) / p.start_duration, 0.0), 1.0)
            self.z_ref = self.z_home + p.com_height_offset * u * u * (3.0 - 2.0 * u)
        if self._z_ramp is not None:  # the CoM height follows the support (ground_adaptation)
            z0, z1, tz, dz = self._z_ramp
            u = min(max((t - tz) / dz, 0.0), 1.0)
            self.z_ref = z0 + (z1 - z0) * u * u * (3.0 - 2.0 * u)
        tg.com_position[2] = self.z_ref
        if p.stabilizer:  # (plain floats)
            (rx, ry), (cx, cy, _) = cv_ref.tolist(), com.tolist()
            ax, ay = self.stabilizer_law.command_xy(
                c_ref.tolist(), (rx, ry), p_ref.tolist(), (cx, cy), (fx, fy)
            )
            if p.com_damping:
                mx, my, _ = vcom.tolist()
                kv = p.com_damping
                ax, ay = ax + kv * (rx - mx), ay + kv * (ry - my)
            tg.com_xy_velocity[:] = (ax, ay)
        ph = self.phase
        swing_pos = None
        if ph.single_support:
            support = self.stance
            swing_name = _other(support)
            sp, sv, _ = self.swing.evaluate(t)
            swing_pos = sp[0]
            if p.ground_adaptation and not self.turning:
                # Unknown ground: the foot reaches its landing xy at landing_xy_fraction of the
                # swing and comes down vertically, so a higher ground is met above the landing
                # point, not at the edge of a step (the xy quintic run faster by 1 / fraction).
                f = p.landing_xy_fraction
                t0s = self.swing.t0
                spw, svw, _ = self.swing.evaluate(self._warped_swing_time(t))
                swing_pos = swing_pos.copy()
                swing_pos[:2] = spw[0, :2]
                sv = sv.copy()
                sv[0, :2] = svw[0, :2] / f if t - t0s < f * self.swing.duration else 0.0
            if self._swing_tilt is not None:  # over the swing's horizontal motion
                r0, w = self._swing_tilt
                f = p.landing_xy_fraction * self.swing.duration
                u = min(max((t - self.swing.t0) / f, 0.0), 1.0)
                setattr(tg, f"{swing_name}_foot_rotation", r0 @ pin.exp3(w * (u * u * (3.0 - 2.0 * u))))
            if self._descending:  # late touchdown: straight down from the planned landing
                v_down = p.touchdown_descent_speed
                swing_pos = swing_pos.copy()
                swing_pos[2] -= v_down * (t - self.touchdown_time)
                sv = sv.copy()
                sv[0, 2] = -v_down
            if p.ground_adaptation and p.edge_release_tilt > 0.0 and not self.turning:
                self._release_on_edge(meas, soles[SIDES.index(support)][0])
            (tg.right_foot_position if swing_name == "right" else tg.left_foot_position)[:] = swing_pos
            tg.swing_velocity[0:3] = sv[0]
            self._soften(swing_name, t >= self.touchdown_time - p.landing_lead)
            if self.turning:
                self._turn_targets(t, swing_name)
        else:
            support = "double"
            if p.ground_adaptation and ph.double_support_of_step and not self.turning:
                self._settle_landed(meas)
            tg.left_foot_position[:] = self._feet_hold["left"]
            tg.right_foot_position[:] = self._feet_hold["right"]
            tg.swing_velocity[0:3] = 0.0
            if self.turning:
                self._turn_targets(t, None)
            if ph.double_support_of_step:
                self._soften(_other(self.stance), t < self.touchdown_time + p.landing_lag)
            else:
                self._soften("left", False)
                self._soften("right", False)

        # --- whole-body control (4.12) and the stance-ankle compensator (4.14)
        try:
            out = self.wbc.step(q, support, tg, base=self._ds_base)
        except Exception as exc:  # singular Jacobian, QP failure without fallback, bad targets
            raise ControllerError(f"{type(exc).__name__}: {exc}") from exc
        # Servo biases (load torque / kp, ankle correction), not motion of the reference: the
        # WBC keeps its own q + q̇ δt as the anchor of its reference-rate limit.
        q_ref = out.q_ref
        if p.load_feedforward != "none":
            acc = c_acc if p.load_feedforward == "lipm" else None
            q_ref = q_ref + self.load_offset(support, p_ref, acc)
        if p.ankle_compensator:  # (in plain floats; the WBC's own reference stays untouched)
            n = self._ground_normal
            qr = q_ref.tolist()
            for side in ("left", "right") if support == "double" else (support,):
                i5, d5, i6, d6 = self.compensator.increments(side, n[side])
                qr[i5] += d5
                qr[i6] += d6
            q_ref = np.array(qr)
        # The stiffness scale is shared between commands until it changes (a new array then).
        self._command = JointCommand(q_ref, self._scale_out)

        # --- support margins of the raw and filtered ZMP
        margin, margin_f = support_margins(  # (corners of the feet in contact only)
            (
                self._corners_xy(0, soles[0]) if c_left else [],
                self._corners_xy(1, soles[1]) if c_right else [],
            ),
            (c_left, c_right),
            [[zx, zy], [fx, fy]],
        )

        st = self.status
        st.t, st.phase, st.stance, st.support = t, int(self.phase), self.stance, support
        st.com, st.com_velocity = com, vcom
        st.com_ref, st.com_velocity_ref, st.z_ref = c_ref, cv_ref, self.z_ref
        st.zmp_ref, st.zmp_raw, st.zmp_filtered = p_ref, zmp_raw, zmp_f
        st.contact, st.swing_ref = contact, swing_pos
        st.margin, st.margin_filtered = margin, margin_f
        st.base_position = q[0:3]
        st.active = True
        return self._command
