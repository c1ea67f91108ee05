"""The walking controller of figure 4.8 as a simulator-free component.

``WalkingController(robot, params, initial_measurement).update(measurement) -> JointCommand``:
measurement in (joint encoders, IMU, foot wrenches, optionally the base's ground truth), joint
command out (position references and a stiffness scale per joint). See
:mod:`wbc_qp.walking.controller` for the data flow and :mod:`wbc_qp.walking.phases` for the
gait's states.
"""

from .controller import ControllerError, WalkingController
from .hold import HoldController
from .parameters import MAX_TURN_PER_STEP, SIDES, WalkingParameterError, WalkingParameters, check_number
from .phases import PHASE_NAMES, Phase
from .sensing import FootZmp, feet_zmp
from .support import polygon_margin, polygon_margins, rectangle_margins
from .types import ControllerStatus, JointCommand, Measurement, WalkingRobot

__all__ = [
    "MAX_TURN_PER_STEP",
    "PHASE_NAMES",
    "SIDES",
    "ControllerError",
    "ControllerStatus",
    "FootZmp",
    "HoldController",
    "JointCommand",
    "Measurement",
    "Phase",
    "WalkingController",
    "WalkingParameterError",
    "WalkingParameters",
    "WalkingRobot",
    "check_number",
    "feet_zmp",
    "polygon_margin",
    "polygon_margins",
    "rectangle_margins",
]
