"""LIPM boundedness planning with CasADi (thesis chapter 2, 4.3.1.1-4.3.1.2).

Public API::

    from lipm_opt import Lipm, solve_period, solve_step_length, plan_step, quintic_swing
    lip = Lipm(height=0.59)
    sol = solve_period(lip, v=0.5, double_support_ratio=0.25, single_support_length=0.1,
                       n_steps=4, com_pos=0.0, com_vel=1.0, zmp0=0.0)       # case I (2.31)
    sl = solve_step_length(lip, period=1.0, double_support_ratio=0.1, single_support_length=0.05,
                           n_steps=3, com_pos=0.0, com_vel=0.1, zmp0=0.0)    # case II (2.33)
    plan = plan_step(GaitParameters(velocity_policy="thesis"), com_pos=(0.0, 0.0),
                     com_vel=(0.0, 0.0), stance_zmp=(0.0, 0.1), stance_side="left",
                     swing_start=(0.0, -0.1, 0.0), t0=0.0)                    # 4.3.1.1-4.3.1.2

Inputs have physical ranges (:mod:`lipm_opt.errors`); plans obey ``GaitParameters.reach``.
"""

from .capture import CaptureAxis, capture_margins, push_capture_bound
from .com import BoundedCom
from .constrained import ConstrainedSolution, axis_qp, solve_constrained
from .errors import (
    ConstrainedSolveError,
    InvalidParameterError,
    NoFeasibleRootError,
    NoRootError,
    PlanningError,
)
from .feedback import FeedbackPlan, Replanner, SpeedProfile, SteppingLimits, period_for_speed
from .lipm import Lipm
from .period import PeriodSolution, solve_period
from .replan import GaitParameters, HeadingPlan, StepPlan, plan_in_heading, plan_step, plan_stop
from .step_length import Case2Model, StepLengthSolution, case2_model, solve_step_length
from .swing import SwingTrajectory, quintic_swing
from .zmp import PiecewiseZmp

__all__ = [
    "BoundedCom",
    "CaptureAxis",
    "Case2Model",
    "ConstrainedSolution",
    "ConstrainedSolveError",
    "FeedbackPlan",
    "GaitParameters",
    "HeadingPlan",
    "InvalidParameterError",
    "Lipm",
    "NoFeasibleRootError",
    "NoRootError",
    "PeriodSolution",
    "PiecewiseZmp",
    "PlanningError",
    "Replanner",
    "SpeedProfile",
    "StepLengthSolution",
    "StepPlan",
    "SteppingLimits",
    "SwingTrajectory",
    "axis_qp",
    "capture_margins",
    "case2_model",
    "period_for_speed",
    "plan_in_heading",
    "plan_step",
    "plan_stop",
    "push_capture_bound",
    "quintic_swing",
    "solve_constrained",
    "solve_period",
    "solve_step_length",
]
