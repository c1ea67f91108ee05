"""What flows into and out of the walking controller: a measurement in, a joint command out.

The controller of figure 4.8 sees only what a real robot measures (:class:`Measurement`) and
sends only what a real robot's joint servos take (:class:`JointCommand`). What it knows of the
robot is one :class:`WalkingRobot`: the Pinocchio model, the sole frames and foot rectangles, the
servo gains and limits. Everything is SI; joint vectors are in the controller's joint order, the
order of the 12 leg joints in the Pinocchio model (:attr:`WalkingRobot.joint_names`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from lipm_opt.feedback import SteppingLimits

from ..configuration import SIDES
from ..exceptions import WbcInputError
from ..zmp_constraint import FootRectangle

__all__ = ["ControllerStatus", "JointCommand", "Measurement", "WalkingRobot"]


@dataclass
class Measurement:
    """One sample of a robot's sensors (SI units, world frame x forward, y left, z up).

    Attributes:
        t: time [s].
        q: joint positions (12,) [rad], controller joint order.
        v: joint velocities (12,) [rad/s].
        imu_orientation: base orientation, world-from-base unit quaternion (w, x, y, z).
        imu_angular_velocity: base angular velocity in the base frame (3,) [rad/s] (gyro).
        foot_wrenches: ground reaction on each foot (2, 6) (left, right), force [N] then moment
            about the sole frame origin [N m], both in the sole frame (a 6-axis F/T sensor at the
            sole, sign flipped to the ground's action on the foot).
        base_position: base origin in the world (3,) [m], when the plant provides it (simulation
            ground truth, motion capture); None on a robot without it.
        base_linear_velocity: base origin velocity in the world (3,) [m/s], or None.
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    imu_orientation: np.ndarray
    imu_angular_velocity: np.ndarray
    foot_wrenches: np.ndarray
    base_position: np.ndarray | None = None
    base_linear_velocity: np.ndarray | None = None


@dataclass
class JointCommand:
    """What the joint servos receive: position references and a stiffness scale per joint.

    Attributes:
        q_ref: joint position references (12,) [rad], controller joint order.
        stiffness_scale: factor (12,) [-] on each servo's nominal stiffness (1 = nominal; the
            compliant swing ankle around touchdown of 4.3.1.5 is a scale < 1).
    """

    q_ref: np.ndarray
    stiffness_scale: np.ndarray


@dataclass
class ControllerStatus:
    """What the controller did at its last tick, for monitors and recorders (read-only for them).

    Valid until the next :meth:`~wbc_qp.walking.WalkingController.update`. Positions [m],
    velocities [m/s], world frame.
    """

    t: float = 0.0
    phase: int = 0
    stance: str = "left"
    support: str = "double"
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    com_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    com_ref: np.ndarray = field(default_factory=lambda: np.zeros(2))
    com_velocity_ref: np.ndarray = field(default_factory=lambda: np.zeros(2))
    z_ref: float = 0.0
    zmp_ref: np.ndarray = field(default_factory=lambda: np.zeros(2))
    zmp_raw: np.ndarray = field(default_factory=lambda: np.zeros(2))
    zmp_filtered: np.ndarray = field(default_factory=lambda: np.zeros(2))
    contact: np.ndarray = field(default_factory=lambda: np.zeros(2, dtype=bool))
    swing_ref: np.ndarray | None = None
    #: Signed distance [m] of the raw / filtered ZMP to the support polygon's boundary (positive
    #: inside; -inf with no foot in contact).
    margin: float = math.inf
    margin_filtered: float = math.inf
    #: Base position [m] the controller used (ground truth or its estimate).
    base_position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    #: The controller computed this tick's command (False before the first tick and at the end).
    active: bool = False


@dataclass(frozen=True)
class WalkingRobot:
    """What the walking controller knows of a robot (built from a robot description).

    Attributes:
        model: Pinocchio model, free flyer first, then the 12 leg joints.
        sole_frames: Pinocchio frame of each sole ("left"/"right"); its z is the sole normal,
            its origin lies in the sole plane.
        feet: contact rectangle of each sole in its sole frame [m].
        base_frame: frame of the torso (link 0 of section 3.2.1).
        servo_kp: nominal servo stiffness (12,) [N m/rad], controller joint order.
        velocity_limits: joint velocity limits (12,) [rad/s].
        max_turn_per_step: largest heading change per step [rad] the hips allow.
        ankle_joints: indices (into the 12) of each leg's ankle pitch and roll joints (the
            last two joints above the sole), softened at landing (4.3.1.5).
        stepping_limits: reach, cross-over, swing-speed and timing bounds of feedback stepping
            (:func:`wbc_qp.walking.stepping.stepping_limits` of a description; None: defaults).
        swing_speed: the swing foot's speed scale [m/s]: leg length x the slower hip pitch's
            velocity limit (:func:`wbc_qp.walking.stepping.swing_speed`); the walk's swings
            cruise to stay within a fraction of it (``WalkingParameters.swing_cruise``). None:
            the thesis' quintic swing, whatever the gait.
    """

    model: pin.Model
    sole_frames: dict[str, str]
    feet: dict[str, FootRectangle]
    base_frame: str
    servo_kp: np.ndarray
    velocity_limits: np.ndarray
    max_turn_per_step: float
    ankle_joints: dict[str, np.ndarray] = field(default_factory=dict)
    stepping_limits: SteppingLimits | None = None
    swing_speed: float | None = None

    def __post_init__(self) -> None:
        m = self.model
        nj = m.nv - 6
        if nj != 12:
            raise WbcInputError(f"model must have 12 joints besides the free flyer, got {nj}")
        for name in ("servo_kp", "velocity_limits"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != (12,) or not np.isfinite(arr).all() or (arr <= 0.0).any():
                raise WbcInputError(f"{name} must be 12 finite values > 0, got {arr}")
            object.__setattr__(self, name, arr)
        for side in SIDES:
            if side not in self.sole_frames or not m.existFrame(self.sole_frames[side]):
                raise WbcInputError(f"sole_frames[{side!r}] must name a frame of the model")
            if side not in self.feet:
                raise WbcInputError(f"feet[{side!r}] (contact rectangle) is missing")
        if not self.ankle_joints:
            object.__setattr__(self, "ankle_joints", self._find_ankles())
        if self.swing_speed is not None:
            v = self.swing_speed
            if isinstance(v, bool) or not (isinstance(v, int | float) and 0.0 < v <= 100.0):
                raise WbcInputError(f"swing_speed must be None or a number in (0, 100] m/s, got {v!r}")
            object.__setattr__(self, "swing_speed", float(v))

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The 12 joints in the controller's (Pinocchio's) order."""
        return tuple(self.model.names[j] for j in range(2, self.model.njoints))

    def _find_ankles(self) -> dict[str, np.ndarray]:
        m = self.model
        out = {}
        for side in SIDES:
            fid = m.getFrameId(self.sole_frames[side])
            chain = [j for j in m.supports[m.frames[fid].parentJoint] if j > 1]
            out[side] = np.array([m.idx_vs[j] - 6 for j in chain[-2:]], dtype=np.intp)
        return out

    def foot_corners(self, side: str) -> np.ndarray:
        """Corners (4, 3) of a foot's contact rectangle in its sole frame [m], counter-clockwise
        from (+x, +y): the order :func:`~wbc_qp.walking.support.rectangle_margins` expects."""
        r = self.feet[side]
        return np.array(
            [
                [r.x_max, r.y_max, 0.0],
                [r.x_min, r.y_max, 0.0],
                [r.x_min, r.y_min, 0.0],
                [r.x_max, r.y_min, 0.0],
            ]
        )
