"""The per-tick whole-body cooperation controller (4.8, 4.12) — pseudo-inverse or QP.

One call per control tick::

    out = wbc.step(q, support, targets)      # q: measured Pinocchio configuration (19,)
    q_ref = out.q_ref                        # = q_joints + δq (4.12), to the position servos

**Formulation: 12 variables, the stance foot as base** (the thesis' formulation, section 3.2). The
variables are the joint velocities qdot; the floating base is eliminated through the stance-foot
constraint (:mod:`wbc_qp.jacobians`), so the fixed stance foot holds exactly (no equality left to
solver tolerance), joint limits are plain boxes on the variables, and the dense QP is 12 x 12 (an 18-
variable form with the stance foot as an equality gives the same solution at a larger cost).

**Tasks and rows** (4.13): CoM (3), swing foot position (3) and orientation (3), torso orientation (3)
— a square 12 x 12 stack. (4.12): the CoM x, y rows take the stabilizer's velocity command
(``targets.com_xy_velocity``); without it they use K_po (A.1), i.e. (4.8).

**Double support:** the ``double_support_base`` foot is the base; the other foot is held by the same
6 rows with the high ``hold_*_weight`` s (its feedback toward its target placement), as the
pseudo-inverse does (the 12-row stack with that foot's target held, the squat of 4.2). Earlier
versions held it by an equality ``J_foot q̇ = v_foot``: that QP is infeasible whenever the joint
limits cannot deliver the foot's velocity (61-65 OSQP failures per walk at the speed edge, issue 10)
and, with only 6 task rows left, ill-conditioned (the other 6 directions held by the damping alone,
condition number ~3e8, OSQP at its iteration cap). With no active limit and a square invertible
stack both give the same q̇.

**Always solvable, limits always hard** (issue 10): the only hard constraints are the joint bounds,
feasible by construction (:mod:`wbc_qp.limits`); tasks are weighted least squares; the ZMP
constraint and any other stack constraint are soft (one slack each) unless declared hard. Every QP
solution is projected onto the bounds and re-checked (:meth:`~wbc_qp.qp.QpSolver.solve`), and every
fallback (another solver, or the damped pseudo-inverse projected onto the bounds) obeys them too
and is counted in :class:`WbcStats`.

**Tasks as a list** (pink/mink shape): the controller stacks any list of
:class:`~wbc_qp.tasks.StackTask` (each fills its rows of J and v and gives its weights);
:meth:`WholeBodyController.default_tasks` is the thesis' stack. Priorities are soft levels (weights
scaled by ``priority_scale ** -level``).

**δt of (4.12)** is ``gain_time`` (default 8 ms), separate from the control period: with position
servos δq = qdot δt is the servo error and δt acts as a stiffness (K δt must stay < 2).

**Priorities by weights** (QP): CoM x, y highest, then CoM z and the swing foot position, then the
orientations; a damping μ |qdot|² keeps straight-knee postures well posed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dgesv as _dgesv

from .configuration import Configuration, other_side, parse_support
from .exceptions import (
    QpSolveError,
    SingularJacobianError,
    WbcInputError,
    check_finite_vector,
    check_positive,
    check_rotation,
)
from .jacobians import StanceKinematics
from .limits import VELOCITY_MODES, Bounds, JointLimits
from .pinv import damped_velocity
from .qp import OsqpSettings, QpProblem, QpResult, QpSolver, available_solvers
from .tasks import (
    ComStackTask,
    ComTask,
    FootStackTask,
    OrientationTask,
    PositionTask,
    StackTask,
    TickContext,
    TorsoStackTask,
)
from .zmp_constraint import ZmpConstraint

METHODS = ("qp", "pinv", "pinv_damped")
FALLBACKS = ("pinv", "raise")


def _vec3(values: tuple[float, ...]) -> np.ndarray:
    return np.asarray(values, dtype=float)


@dataclass(frozen=True)
class WbcParameters:
    """Gains and settings of the whole-body controller (SI units).

    Attributes:
        com_gain: K_po CoM rows (x, y, z) of (A.1) [1/s]; z is k_zc of (4.16).
        swing_position_gain: K_sw,po of (A.1)/(4.16) [1/s].
        swing_orientation_gain: K_sw,or of (A.1) [1/s].
        torso_orientation_gain: K_0,or of (A.1) [1/s].
        gain_time: δt of (4.12) [s]: δq = qdot δt. A stiffness with position servos (7-10 ms
            worked at 1 kHz); K δt < 2 is required for every gain K.
        control_period: time between calls [s] (ZMP prediction, reference-rate limit).
        com_xy_weight, com_z_weight, swing_position_weight, swing_orientation_weight,
        torso_orientation_weight: QP task weights (priorities), > 0.
        hold_position_weight, hold_orientation_weight: weights of the second foot's rows in double
            support (held where it stands), > 0.
        damping: μ of the QP/damped pseudo-inverse regularisation ``μ |qdot|²``, >= 0.
        priority_scale: weight factor between two priority levels of the stack, in (0, 1].
        position_margin: kept from the joint position limits [rad].
        velocity_mode: reading of the velocity limits, see :mod:`wbc_qp.limits`.
        velocity_limit_scale: factor on the model's velocity limits, > 0.
        double_support_base: foot used as the base in double support ("left"/"right").
        solver: QP solver name (qpsolvers), "osqp" by default.
        native_solver: native OSQP workspace / direct DAQP call (else qpsolvers), see :class:`QpSolver`.
        osqp: explicit OSQP settings.
        primal_tol, dual_tol: residual check of QP solutions (see :class:`~wbc_qp.qp.QpSolver`).
    """

    com_gain: tuple[float, float, float] = (150.0, 100.0, 75.0)
    swing_position_gain: tuple[float, float, float] = (140.0, 140.0, 140.0)
    swing_orientation_gain: tuple[float, float, float] = (90.0, 90.0, 75.0)
    torso_orientation_gain: tuple[float, float, float] = (55.0, 55.0, 55.0)
    gain_time: float = 0.008
    control_period: float = 0.001
    com_xy_weight: float = 1000.0
    com_z_weight: float = 100.0
    swing_position_weight: float = 100.0
    swing_orientation_weight: float = 10.0
    torso_orientation_weight: float = 10.0
    hold_position_weight: float = 1e4
    hold_orientation_weight: float = 1e3
    damping: float = 1e-6
    priority_scale: float = 1e-3
    position_margin: float = 0.0
    velocity_mode: str = "reference_rate"
    velocity_limit_scale: float = 1.0
    double_support_base: str = "left"
    solver: str = "osqp"
    native_solver: bool = True
    osqp: OsqpSettings = field(default_factory=OsqpSettings)
    primal_tol: float = 1e-5
    dual_tol: float = 1e-5

    def __post_init__(self) -> None:
        check_positive("gain_time", self.gain_time)
        check_positive("control_period", self.control_period)
        for name in (
            "com_xy_weight",
            "com_z_weight",
            "swing_position_weight",
            "swing_orientation_weight",
            "torso_orientation_weight",
            "hold_position_weight",
            "hold_orientation_weight",
            "velocity_limit_scale",
        ):
            check_positive(name, getattr(self, name))
        check_positive("damping", self.damping, allow_zero=True)
        if not (0.0 < float(self.priority_scale) <= 1.0):
            raise WbcInputError(f"priority_scale must be in (0, 1], got {self.priority_scale!r}")
        check_positive("position_margin", self.position_margin, allow_zero=True)
        kmax, kname = 0.0, ""
        for name in (
            "com_gain",
            "swing_position_gain",
            "swing_orientation_gain",
            "torso_orientation_gain",
        ):
            g = np.asarray(getattr(self, name), dtype=float)
            if g.shape != (3,) or not np.all(np.isfinite(g)) or np.any(g < 0.0):
                raise WbcInputError(
                    f"{name} must be 3 finite gains in [0, inf) [1/s], got {getattr(self, name)}"
                )
            if float(g.max()) > kmax:
                kmax, kname = float(g.max()), name
        if kmax * self.gain_time >= 2.0:
            raise WbcInputError(
                f"gain_time must be < 2 / max gain = {2.0 / kmax:.4f} s (the largest, {kname} "
                f"{kmax:g} 1/s; discrete P loop stability), got {self.gain_time}"
            )
        if self.velocity_mode not in VELOCITY_MODES:
            raise WbcInputError(
                f"velocity_mode must be one of {VELOCITY_MODES}, got {self.velocity_mode!r}"
            )
        if self.double_support_base not in ("left", "right"):
            raise WbcInputError(
                f"double_support_base must be 'left' or 'right', got {self.double_support_base!r}"
            )

    def task_weights(self) -> np.ndarray:
        """Weights (12,) of the rows CoM (3), swing position (3), swing orientation (3), torso (3)."""
        return np.concatenate(
            [
                [self.com_xy_weight, self.com_xy_weight, self.com_z_weight],
                np.full(3, self.swing_position_weight),
                np.full(3, self.swing_orientation_weight),
                np.full(3, self.torso_orientation_weight),
            ]
        )


@dataclass
class WbcTargets:
    """References of one tick, world frame (SI).

    Attributes:
        com_position: P_c,ref [m]; its x, y are used only without ``com_xy_velocity`` (4.8).
        left_foot_position, left_foot_rotation, right_foot_position, right_foot_rotation:
            sole references [m], [3x3]; the base (stance) foot's are ignored.
        torso_rotation: R_0,ref (4.6) [3x3].
        com_xy_velocity: stabilizer command (ẋ_c, ẏ_c) of (4.10) [m/s] or None.
        com_velocity: CoM feed-forward velocity [m/s] added to the command, or None.
        swing_velocity: swing-foot feed-forward twist (linear; angular) [m/s, rad/s] or None.
    """

    com_position: np.ndarray
    left_foot_position: np.ndarray
    left_foot_rotation: np.ndarray
    right_foot_position: np.ndarray
    right_foot_rotation: np.ndarray
    torso_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    com_xy_velocity: np.ndarray | None = None
    com_velocity: np.ndarray | None = None
    swing_velocity: np.ndarray | None = None

    @classmethod
    def hold(cls, config: Configuration) -> WbcTargets:
        """Targets equal to the current state of ``config`` (torso reference: its current rotation)."""
        return cls(
            com_position=config.com.copy(),
            left_foot_position=config.sole("left").translation.copy(),
            left_foot_rotation=config.sole("left").rotation.copy(),
            right_foot_position=config.sole("right").translation.copy(),
            right_foot_rotation=config.sole("right").rotation.copy(),
            torso_rotation=config.base_rotation.copy(),
        )

    def foot(self, side: str) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation) reference of a sole."""
        if side == "left":
            return self.left_foot_position, self.left_foot_rotation
        return self.right_foot_position, self.right_foot_rotation

    def __setattr__(self, name: str, value: object) -> None:
        """Every assignment is validated (the message names the field and its allowed values)."""
        object.__setattr__(self, name, _validate_target_field(name, value))

    def validate(self) -> None:
        """Re-validate all fields (after in-place edits of their arrays)."""
        for name in _TARGET_FIELDS:
            _validate_target_field(name, getattr(self, name))


_TARGET_FIELDS: dict[str, tuple[str, int]] = {
    "com_position": ("vector", 3),
    "left_foot_position": ("vector", 3),
    "left_foot_rotation": ("rotation", 3),
    "right_foot_position": ("vector", 3),
    "right_foot_rotation": ("rotation", 3),
    "torso_rotation": ("rotation", 3),
    "com_xy_velocity": ("optional", 2),
    "com_velocity": ("optional", 3),
    "swing_velocity": ("optional", 6),
}


def _validate_target_field(name: str, value: object) -> object:
    kind, size = _TARGET_FIELDS.get(name, ("other", 0))
    if kind == "vector" or (kind == "optional" and value is not None):
        return check_finite_vector(name, value, size)
    if kind == "rotation":
        return check_rotation(name, value)
    return value


class WbcOutput(NamedTuple):
    """Result of one tick.

    Attributes:
        qdot: joint velocities [rad/s] (12,).
        dq: δq = qdot δt [rad] (4.12).
        q_ref: q_joints + δq [rad], the position-servo references.
        task_velocity: commanded task velocities v (12,) in stack order [m/s, rad/s].
        jacobian: the stance-fixed stack J (12 x 12) of (4.13) at this tick.
        method: "pinv", "pinv_damped", "qp/<solver>" or "pinv(fallback)".
        base_side: the foot used as base.
    """

    qdot: np.ndarray
    dq: np.ndarray
    q_ref: np.ndarray
    task_velocity: np.ndarray
    jacobian: np.ndarray
    method: str
    base_side: str

    @property
    def task_residual(self) -> float:
        """``|J qdot - v|_inf`` [m/s, rad/s]: 0 for an exact solve, > 0 where limits or damping act."""
        return float(np.abs(self.jacobian @ self.qdot - self.task_velocity).max())


@dataclass
class WbcStats:
    """Counters over the controller's life.

    Attributes:
        ticks: calls of :meth:`WholeBodyController.step`.
        qp_solves: QPs attempted (a fallback solver's included).
        qp_failures: primary-solver failures.
        fallbacks: ticks not served by the primary solver (= fallback_solver + fallback_projected).
        fallback_solver: ticks served by the fallback QP solver.
        fallback_projected: ticks served by the damped pseudo-inverse projected onto the limits.
        slack_ticks: ticks where a soft constraint was violated (slack > 1e-9).
        max_slack: largest slack seen [unit of the constraint, m for the ZMP].
        last_error: message of the last failure.
    """

    ticks: int = 0
    qp_solves: int = 0
    qp_failures: int = 0
    fallbacks: int = 0
    fallback_solver: int = 0
    fallback_projected: int = 0
    slack_ticks: int = 0
    max_slack: float = 0.0
    last_error: str = ""


class WholeBodyController:
    """Whole-body cooperation control: pseudo-inverse (3.33, 4.12) or QP (module docstring).

    Args:
        model: Pinocchio model (free flyer + 12 leg joints).
        velocity_limits: joint velocity limits [rad/s] (12,), e.g.
            ``sim.robot.velocity_limit_vector(model)``.
        params: gains and settings.
        method: "qp" (default), "pinv" (plain inverse of the thesis' square stack) or
            "pinv_damped" (damped weighted least squares of the whole stack).
        zmp_constraint: optional :class:`~wbc_qp.zmp_constraint.ZmpConstraint` (QP only), appended
            to ``constraints``.
        fallback: on a QP failure: "pinv" (damped pseudo-inverse projected onto the joint limits),
            the name of another installed QP solver (tried first, then the projected pseudo-inverse),
            or "raise" (re-raise :class:`~wbc_qp.exceptions.QpSolveError`). Every fallback is
            counted in :attr:`stats` and obeys the same limits.
        sole_frames, base_frame: frame names, see :class:`~wbc_qp.configuration.Configuration`.
        tasks: the task stack (:class:`~wbc_qp.tasks.StackTask` list); None: the thesis' 12 rows
            (CoM, other foot, torso) of :meth:`default_tasks`. "pinv" needs a square stack.
        constraints: extra stack constraints (objects with ``rows``, ``weight``, ``linear_weight``
            and ``compute(ctx) -> Constraint``, like :class:`ZmpConstraint`), QP only; soft ones get
            a slack variable each.
    """

    def __init__(
        self,
        model: pin.Model,
        velocity_limits: np.ndarray,
        params: WbcParameters | None = None,
        method: str = "qp",
        zmp_constraint: ZmpConstraint | None = None,
        fallback: str = "pinv",
        *,
        sole_frames: Mapping[str, str],
        base_frame: str,
        tasks: Sequence[StackTask] | None = None,
        constraints: Sequence[Any] | None = None,
    ) -> None:
        if method not in METHODS:
            raise WbcInputError(f"method must be one of {METHODS}, got {method!r}")
        if fallback not in FALLBACKS and fallback not in available_solvers():
            raise WbcInputError(
                f"fallback must be one of {FALLBACKS} or an installed QP solver "
                f"{available_solvers()}, got {fallback!r}"
            )
        cons = list(constraints or [])
        if zmp_constraint is not None:
            cons.append(zmp_constraint)
        if cons and method != "qp":
            raise WbcInputError("zmp_constraint / constraints need method='qp'")
        self.params = p = params or WbcParameters()
        self.method, self.fallback = method, fallback
        self.config = Configuration(model, sole_frames, base_frame)
        nj = self.config.nj
        vel = np.asarray(velocity_limits, dtype=float)
        if vel.shape != (nj,):
            raise WbcInputError(f"velocity_limits must have shape ({nj},), got {vel.shape}")
        self.limits = JointLimits(
            self.config.lower,
            self.config.upper,
            vel * p.velocity_limit_scale,
            p.position_margin,
            p.velocity_mode,
        )
        self.kinematics = StanceKinematics(self.config)
        self.tasks: list[StackTask] = list(self.default_tasks(p) if tasks is None else tasks)
        if not self.tasks or not all(isinstance(t, StackTask) for t in self.tasks):
            raise WbcInputError("tasks must be a non-empty sequence of wbc_qp.StackTask")
        self._slices: list[slice] = []
        r = 0
        for t in self.tasks:
            self._slices.append(slice(r, r + t.dim))
            r += t.dim
        self.rows = r
        # Tasks whose rows are exactly the stance-fixed stack (4.13), in its order, with their
        # own fill: J needs no copy (see _stack).
        self._stance_layout = [getattr(type(t), "stance_rows", None) for t in self.tasks] == [
            slice(0, 3),
            slice(3, 9),
            slice(9, 12),
        ] and all(
            type(t).fill is base.fill and type(t).fill_velocity is base.fill_velocity
            for t, base in zip(self.tasks, (ComStackTask, FootStackTask, TorsoStackTask), strict=False)
        )
        if method == "pinv" and r != nj:
            raise WbcInputError(f"method 'pinv' needs a square stack of {nj} rows, got {r} rows")
        scale = p.priority_scale
        self._stack_weights = {
            key: np.concatenate([t.weights(key) * scale**t.priority for t in self.tasks])
            for key in ("left", "double")
        }
        # Compatibility: the thesis' tasks by name (when the default stack is used).
        by_name = {t.name: t for t in self.tasks}
        self.com_task = by_name["com"].task if "com" in by_name else ComTask(p.com_gain)
        foot = by_name.get("foot")
        self.swing_position_task = foot.position if foot else PositionTask(p.swing_position_gain)
        self.swing_orientation_task = (
            foot.orientation if foot else OrientationTask(p.swing_orientation_gain)
        )
        self.torso_task = (
            by_name["torso"].task if "torso" in by_name else OrientationTask(p.torso_orientation_gain)
        )
        #: row weights of the stack in single support (double support: the foot rows hold).
        self.weights = self._stack_weights["left"]
        self.constraints = cons
        self.zmp_constraint = zmp_constraint
        self.qp = QpSolver(p.solver, p.osqp, p.native_solver, p.primal_tol, p.dual_tol)
        self._qp_label = f"qp/{self.qp.name}"
        self.fallback_qp = (
            QpSolver(fallback, p.osqp, True, p.primal_tol, p.dual_tol)
            if fallback not in FALLBACKS
            else None
        )
        self.stats = WbcStats()
        self.previous_reference: np.ndarray | None = None
        #: CoM velocity (x, y) commanded at the last tick [m/s] (tracked with a ZMP constraint);
        #: zero (at rest) after a reset. The caller may set it (e.g. measured) before the first tick.
        self.previous_com_velocity: np.ndarray = np.zeros(2)
        self.last_jacobian = np.zeros((r, nj))
        self.last_qp: QpResult | None = None
        self.last_problem: QpProblem | None = None
        #: slack of each soft constraint at the last tick [its unit, m for the ZMP].
        self.last_slack: np.ndarray = np.zeros(sum(1 for c in cons if c.weight is not None))
        self._build_qp_layout()

    @staticmethod
    def default_tasks(params: WbcParameters) -> list[StackTask]:
        """The thesis' 12-row stack (4.13) with the gains and weights of ``params``.

        CoM (3), the non-base foot (position 3, orientation 3: swing tracking, or held in double
        support with the hold weights) and the torso orientation (3). Append e.g. a
        :class:`~wbc_qp.tasks.PostureStackTask` for a whole-body posture.
        """
        p = params
        tasks: list[StackTask] = [
            ComStackTask(p.com_gain, (p.com_xy_weight, p.com_xy_weight, p.com_z_weight)),
            FootStackTask(
                p.swing_position_gain,
                p.swing_orientation_gain,
                (p.swing_position_weight, p.swing_orientation_weight),
                (p.hold_position_weight, p.hold_orientation_weight),
            ),
            TorsoStackTask(p.torso_orientation_gain, p.torso_orientation_weight),
        ]
        return tasks

    def _build_qp_layout(self) -> None:
        """Preallocate the QP (variables: q̇ and one slack per soft constraint)."""
        nj = self.config.nj
        soft = [c for c in self.constraints if c.weight is not None]
        self._n_var = n = nj + len(soft)
        m_g = sum(int(c.rows) for c in self.constraints)
        self._g = np.zeros((m_g, n)) if m_g else None
        self._hg = np.zeros(m_g) if m_g else None
        self._cons_rows: list[slice] = []
        self._slack_rows: list[tuple[int, np.ndarray]] = []
        r, k = 0, nj
        for c in self.constraints:
            sl = slice(r, r + int(c.rows))
            self._cons_rows.append(sl)
            if c.weight is not None:
                self._g[sl, k] = -1.0
                self._slack_rows.append((k, np.arange(sl.start, sl.stop)))
                k += 1
            r = sl.stop
        self._slack_weight = np.array([c.weight for c in soft], dtype=float)
        self._slack_linear = np.array([c.linear_weight for c in soft], dtype=float)
        self._lower = np.zeros(n)
        self._upper = np.full(n, np.inf)
        self._damping_eye = self.params.damping * np.eye(nj)

    def reset(self) -> None:
        """Forget the previous reference and warm starts; the previous CoM velocity becomes zero."""
        self.previous_reference = None
        self.previous_com_velocity = np.zeros(2)
        self.qp.reset()
        if self.fallback_qp is not None:
            self.fallback_qp.reset()

    # ------------------------------------------------------------------ per tick
    def _context(self, targets: WbcTargets, support: str, base: str) -> TickContext:
        stance = self.kinematics.compute(base)
        return TickContext(
            self.config,
            support,
            base,
            other_side(base),
            stance,
            targets,
            self.params.control_period,
            self.previous_com_velocity,
        )

    def _stack(self, ctx: TickContext) -> tuple[np.ndarray, np.ndarray]:
        """The stacked Jacobian (rows x nj) and commanded velocity (rows,) of the task list."""
        v = np.empty(self.rows)
        if self._stance_layout:
            # The thesis' stack in its own order: J is the stance-fixed stack itself (a new array
            # each tick), only the velocities are filled.
            for t, sl in zip(self.tasks, self._slices, strict=True):
                t.fill_velocity(ctx, v[sl])
            return ctx.stance.stacked, v
        j = np.empty((self.rows, self.config.nj))
        for t, sl in zip(self.tasks, self._slices, strict=True):
            t.fill(ctx, j[sl], v[sl])
        return j, v

    def task_velocities(self, targets: WbcTargets, base: str) -> np.ndarray:
        """Commanded stack velocity v of (4.8)/(4.12) at the current configuration."""
        return self._stack(self._context(targets, base, base))[1]

    def step(
        self, q: np.ndarray, support: str, targets: WbcTargets, *, base: str | None = None
    ) -> WbcOutput:
        """One control tick: kinematics, tasks, solve, integrate (4.12).

        Args:
            q: measured configuration (nq,) in Pinocchio's convention.
            support: "left", "right" (single support on that foot) or "double".
            targets: references of this tick.
            base: in double support, the foot taken as the fixed base ("left"/"right"); None uses
                ``params.double_support_base``. A walk passes the foot that carried the preceding
                single support, so that the just-landed foot is the one held by its task.
                Ignored in single support (the stance foot is the base).

        The returned ``q_ref`` is kept as :attr:`previous_reference`, the anchor of the
        ``"reference_rate"`` velocity limit at the next tick; if the caller changes the reference it
        sends (e.g. adds the stance-ankle compensation of (4.14)), it should store that value there.

        Raises:
            WbcInputError: bad ``q`` (shape, non-numeric, non-finite), ``support``, ``base`` or
                ``targets``.
            QpSolveError: QP failure with ``fallback="raise"``.
        """
        parse_support(support)
        if not isinstance(targets, WbcTargets):
            raise WbcInputError(f"targets must be a WbcTargets, got {type(targets).__name__}")
        p = self.params
        cfg = self.config.update(q)
        if support == "double":
            base = p.double_support_base if base is None else base
            if base not in ("left", "right"):
                raise WbcInputError(f"base must be 'left', 'right' or None, got {base!r}")
        else:
            base = support
        ctx = self._context(targets, support, base)
        j, v = self._stack(ctx)
        self.last_jacobian = j
        if not math.isfinite(float(v.dot(v))):  # NaN/inf propagate to the sum
            raise WbcInputError("targets must be finite: the task velocity (4.12) has NaN/inf entries")
        self.stats.ticks += 1
        w = self._stack_weights["double" if support == "double" else "left"]
        if self.method == "qp":
            bounds = self.limits.bounds(
                cfg.q[7:], p.gain_time, p.control_period, self.previous_reference
            )
            try:
                qdot = self._solve_qp(self.qp, j, v, w, bounds, ctx)
                label = self._qp_label
            except QpSolveError as exc:
                self.stats.qp_failures += 1
                self.stats.last_error = str(exc)
                if self.fallback == "raise":
                    raise
                self.stats.fallbacks += 1
                qdot, label = self._fallback(j, v, w, bounds, ctx)
        elif self.method == "pinv":
            # LAPACK's LU solve directly (np.linalg.solve's wrapper costs more than the 12 x 12 LU)
            _, _, qdot, info = _dgesv(j, v)
            if info != 0:
                raise SingularJacobianError(
                    f"stacked task Jacobian (4.13) is singular (LAPACK dgesv info {info})", j.copy(), 0.0
                )
            label = "pinv"
        else:
            qdot = damped_velocity(j, v, p.damping, w)
            label = "pinv_damped"
        dq = qdot * p.gain_time
        q_ref = cfg.q[7:] + dq
        self.previous_reference = q_ref
        if self.constraints:
            self.previous_com_velocity = ctx.stance.com[0:2] @ qdot
        return WbcOutput(qdot, dq, q_ref, v, j, label, base)

    def _fallback(
        self, j: np.ndarray, v: np.ndarray, w: np.ndarray, bounds: Bounds, ctx: TickContext
    ) -> tuple[np.ndarray, str]:
        """A counted fallback that obeys the same joint limits (see ``fallback``)."""
        if self.fallback_qp is not None:
            try:
                qdot = self._solve_qp(self.fallback_qp, j, v, w, bounds, ctx)
                self.stats.fallback_solver += 1
                return qdot, f"qp/{self.fallback_qp.name}(fallback)"
            except QpSolveError as exc:
                self.stats.last_error = str(exc)
        qdot = damped_velocity(j, v, max(self.params.damping, 1e-9), w)
        np.clip(qdot, bounds.lower, bounds.upper, out=qdot)  # the limits stay hard
        self.stats.fallback_projected += 1
        return qdot, "pinv(fallback)"

    def _solve_qp(
        self,
        solver: QpSolver,
        j: np.ndarray,
        v: np.ndarray,
        w: np.ndarray,
        bounds: Bounds,
        ctx: TickContext,
    ) -> np.ndarray:
        p = self.params
        nj, n = self.config.nj, self._n_var
        jw = j.T * w
        hq = jw.dot(j)  # (ndarray.dot: cheaper than @ at this size, the same products)
        if p.damping:
            hq += self._damping_eye  # μ I (one call; the zeros leave the rest unchanged)
        cq = jw.dot(v)
        np.negative(cq, out=cq)
        g = hg = None
        if self.constraints:
            g, hg = self._g, self._hg
            for c, sl in zip(self.constraints, self._cons_rows, strict=True):
                gc, hc = c.compute(ctx)
                g[sl, :nj] = gc
                hg[sl] = hc
        if n == nj:
            h_mat, c_vec, lo, up = hq, cq, bounds.lower, bounds.upper
        else:
            h_mat = np.zeros((n, n))
            h_mat[:nj, :nj] = hq
            h_mat.flat[nj * (n + 1) :: n + 1] = self._slack_weight
            c_vec = np.concatenate([cq, self._slack_linear])
            lo, up = self._lower.copy(), self._upper.copy()
            lo[:nj], up[:nj] = bounds.lower, bounds.upper
        self.stats.qp_solves += 1
        self.last_problem = QpProblem(h_mat, c_vec, g, hg, None, None, lo, up)
        res = solver.solve(self.last_problem, self._slack_rows)
        self.last_qp = res
        if n == nj:
            return res.x
        self.last_slack = res.x[nj:].copy()
        self.stats.max_slack = max(self.stats.max_slack, float(self.last_slack.max()))
        if float(self.last_slack.max()) > 1e-9:
            self.stats.slack_ticks += 1
        return res.x[:nj]
