"""Whole-body cooperation control by QP (thesis 3.2, 4.2, 4.3.1.3-4.3.1.5).

Public API::

    from wbc_qp import WholeBodyController, WbcParameters, WbcTargets
    wbc = WholeBodyController(model, velocity_limits,           # QP (OSQP) by default
                              sole_frames={"left": ..., "right": ...}, base_frame=...)
    out = wbc.step(q, "left", targets)                          # out.q_ref -> position servos

plus the building blocks: :class:`Configuration`, stance-fixed Jacobians, tasks, limits, the
pseudo-inverse baseline, :class:`QpSolver`, :class:`ZmpConstraint`, :class:`Stabilizer`,
:class:`ZmpLowPass` and :class:`StanceAnkleCompensator`.
"""

from .configuration import Configuration, other_side, parse_support, stance_fixed_configuration
from .controller import WbcOutput, WbcParameters, WbcStats, WbcTargets, WholeBodyController
from .estimation import BaseStateEstimator, EstimatedState, EstimatorInputError, EstimatorParameters
from .exceptions import QpSolveError, SingularJacobianError, WbcInputError
from .jacobians import (
    StanceJacobians,
    StanceKinematics,
    double_support_nullspace,
    stance_jacobians,
    stance_jacobians_nullspace,
    thesis_com_jacobian,
    thesis_swing_jacobian,
    thesis_torso_angular_jacobian,
)
from .limits import Bounds, Constraint, JointLimits
from .pinv import damped_velocity, pinv_increment, pinv_velocity, pseudo_inverse
from .qp import OsqpSettings, QpProblem, QpResult, QpSolver, available_solvers
from .robot import RobotDescription, RobotDescriptionError, SoleFrame, load_description
from .stabilizer import Stabilizer, StabilizerGains, StanceAnkleCompensator, ZmpLowPass, lipm_error_poles
from .tasks import (
    ComStackTask,
    ComTask,
    FootStackTask,
    Objective,
    OrientationTask,
    PositionTask,
    PostureStackTask,
    StackTask,
    Task,
    TickContext,
    TorsoStackTask,
)
from .zmp_constraint import FootRectangle, ZmpConstraint, convex_hull, halfplanes

__all__ = [
    "BaseStateEstimator",
    "Bounds",
    "ComStackTask",
    "ComTask",
    "Configuration",
    "Constraint",
    "EstimatedState",
    "EstimatorInputError",
    "EstimatorParameters",
    "FootRectangle",
    "FootStackTask",
    "JointLimits",
    "Objective",
    "OrientationTask",
    "OsqpSettings",
    "PositionTask",
    "PostureStackTask",
    "QpProblem",
    "QpResult",
    "QpSolveError",
    "QpSolver",
    "RobotDescription",
    "RobotDescriptionError",
    "SingularJacobianError",
    "SoleFrame",
    "Stabilizer",
    "StabilizerGains",
    "StackTask",
    "StanceAnkleCompensator",
    "StanceJacobians",
    "StanceKinematics",
    "Task",
    "TickContext",
    "TorsoStackTask",
    "WbcInputError",
    "WbcOutput",
    "WbcParameters",
    "WbcStats",
    "WbcTargets",
    "WholeBodyController",
    "ZmpConstraint",
    "ZmpLowPass",
    "available_solvers",
    "convex_hull",
    "damped_velocity",
    "double_support_nullspace",
    "halfplanes",
    "lipm_error_poles",
    "load_description",
    "other_side",
    "parse_support",
    "pinv_increment",
    "pinv_velocity",
    "pseudo_inverse",
    "stance_fixed_configuration",
    "stance_jacobians",
    "stance_jacobians_nullspace",
    "thesis_com_jacobian",
    "thesis_swing_jacobian",
    "thesis_torso_angular_jacobian",
]
