"""The robot's configuration seen by the controller: Pinocchio kinematics at one measured state.

Conventions (Pinocchio, world frame x forward, y left, z up, SI units):

* ``q`` (nq = 19): base position [m], base quaternion (x, y, z, w), 12 joint angles [rad];
* ``v`` (nv = 18): base linear and angular velocity in the base frame [m/s, rad/s], 12 joint
  velocities [rad/s]. The controller's variables are the 12 joint velocities only (section 3.2:
  the stance foot is the base of the kinematic chain).

:class:`Configuration` evaluates, once per control tick, forward kinematics, the world-frame joint
Jacobians and the CoM Jacobian (one ``computeJointJacobians`` + ``updateFramePlacements`` +
``jacobianCenterOfMass`` call each); everything else reads the cached data.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Literal

import numpy as np
import pinocchio as pin

from .exceptions import WbcInputError

Side = Literal["left", "right"]
SupportName = Literal["left", "right", "double"]
SIDES: tuple[Side, Side] = ("left", "right")
SUPPORTS: tuple[str, ...] = ("left", "right", "double")

#: Quaternion-norm tolerance for a measured configuration.
QUATERNION_TOL = 1e-6


def parse_support(support: str) -> str:
    """Return ``support`` if it is ``"left"``, ``"right"`` or ``"double"``, else raise."""
    if support not in SUPPORTS:
        raise WbcInputError(f"support must be one of {SUPPORTS}, got {support!r}")
    return support


def other_side(side: str) -> Side:
    """The opposite foot (``"left"`` <-> ``"right"``)."""
    if side == "left":
        return "right"
    if side == "right":
        return "left"
    raise WbcInputError(f"side must be 'left' or 'right', got {side!r}")


class Configuration:
    """Pinocchio model + data evaluated at a measured configuration ``q``.

    Args:
        model: Pinocchio model with a free-flyer root joint (nq = nv + 1) followed by the leg joints.
        sole_frames: frame name of each sole, ``{"left": ..., "right": ...}`` (the contact frame,
            world-aligned at zero posture; a robot description's ``pin_sole_frames``).
        base_frame: frame of the torso/base (link 0 of section 3.2.1; the description's
            ``base_frame``).
        q: optional initial configuration (nq,).
    """

    def __init__(
        self,
        model: pin.Model,
        sole_frames: Mapping[str, str],
        base_frame: str,
        q: np.ndarray | None = None,
    ) -> None:
        if model.njoints < 2 or model.joints[1].shortname() != "JointModelFreeFlyer":
            raise WbcInputError(
                "model must have a free-flyer root joint (pinocchio.JointModelFreeFlyer)"
            )
        if model.nq != model.nv + 1:
            raise WbcInputError(
                f"model must have nq = nv + 1 (one free flyer), got nq={model.nq}, nv={model.nv}"
            )
        self.model = model
        self.data = model.createData()
        self.nj: int = model.nv - 6
        if not isinstance(sole_frames, Mapping):
            raise WbcInputError(
                "sole_frames must map 'left' and 'right' to frame names of the model (a robot "
                f"description's pin_sole_frames), got {sole_frames!r}"
            )
        if not isinstance(base_frame, str):
            raise WbcInputError(f"base_frame must be a frame name of the model, got {base_frame!r}")
        names = dict(sole_frames)
        self.sole_frame: dict[str, int] = {}
        for side in SIDES:
            if side not in names or not model.existFrame(names[side]):
                raise WbcInputError(
                    f"sole_frames[{side!r}] must name a frame of the model, got {names.get(side)!r}"
                )
            self.sole_frame[side] = model.getFrameId(names[side])
        if not model.existFrame(base_frame):
            raise WbcInputError(f"base_frame must name a frame of the model, got {base_frame!r}")
        self.base_frame: int = model.getFrameId(base_frame)
        if model.frames[self.base_frame].parentJoint != 1:
            raise WbcInputError(f"base_frame {base_frame!r} must be attached to the free-flyer joint")
        # Joint-velocity indices (0..nj-1) of each leg: the joints that support the sole frame.
        self.leg_indices: dict[str, np.ndarray] = {}
        for side in SIDES:
            joint = model.frames[self.sole_frame[side]].parentJoint
            chain = [j for j in model.supports[joint] if j > 1]
            self.leg_indices[side] = np.array([model.idx_vs[j] - 6 for j in chain], dtype=int)
        self.lower: np.ndarray = np.array(model.lowerPositionLimit[7:], dtype=float)
        self.upper: np.ndarray = np.array(model.upperPositionLimit[7:], dtype=float)
        self.joint_names: list[str] = [model.names[j] for j in range(2, model.njoints)]
        self.q: np.ndarray = pin.neutral(model)
        self.com: np.ndarray = np.zeros(3)
        self.com_jacobian: np.ndarray = np.zeros((3, model.nv))
        #: World position [m] and rotation of each sole, and R_0 of the base, at the last update.
        self.sole_position: dict[str, np.ndarray] = {}
        self.sole_rotation: dict[str, np.ndarray] = {}
        self.base_rotation: np.ndarray = np.eye(3)
        self._q_key: bytes = b""
        pin.framesForwardKinematics(model, self.data, self.q)
        pin.centerOfMass(model, self.data, self.q)
        self.com = self.data.com[0]
        for side, fid in self.sole_frame.items():
            placement = self.data.oMf[fid]
            self.sole_position[side] = placement.translation
            self.sole_rotation[side] = placement.rotation
        self.base_rotation = self.data.oMf[self.base_frame].rotation
        self.update(self.q if q is None else q)

    # ------------------------------------------------------------------ evaluation
    def check_q(self, q: np.ndarray) -> np.ndarray:
        """Validate a configuration: numeric, shape (nq,), finite, unit base quaternion."""
        nq = self.model.nq
        if type(q) is np.ndarray and q.dtype == np.float64:
            arr = q
        else:
            try:
                arr = np.asarray(q, dtype=float)
            except (TypeError, ValueError) as exc:
                raise WbcInputError(
                    f"q must be a numeric array of shape ({nq},) (base position [m], quaternion "
                    f"x, y, z, w, joint angles [rad]), got {type(q).__name__} {str(q)[:40]!r}"
                ) from exc
        if arr.shape != (nq,):
            raise WbcInputError(f"q must have shape ({nq},), got {arr.shape}")
        quat = arr[3:7]
        norm2 = float(quat.dot(quat))
        if not math.isfinite(float(arr.dot(arr))):  # NaN/inf (or |q| > 1e154) propagate to the sum
            raise WbcInputError(f"q must be finite (no NaN/inf) with shape ({nq},), got {arr}")
        if abs(math.sqrt(norm2) - 1.0) > QUATERNION_TOL:
            raise WbcInputError(
                f"q[3:7] (base quaternion x, y, z, w) must have unit norm within {QUATERNION_TOL}, "
                f"got {math.sqrt(norm2)}"
            )
        return arr

    def update(self, q: np.ndarray) -> Configuration:
        """Evaluate kinematics, world joint Jacobians and the CoM Jacobian at ``q`` (nq,).

        A call with the configuration of the last call (bit for bit) keeps the cached kinematics:
        a loop that evaluates the state once and then calls the controller pays for it once.
        """
        key = None
        if type(q) is np.ndarray and q.dtype == np.float64 and q.shape == self.q.shape:
            key = q.tobytes()
            if key == self._q_key:  # these very values were checked and evaluated last time
                return self
        arr = self.check_q(q)
        if key is None or arr is not q:
            key = arr.tobytes()
            if key == self._q_key:
                return self
        self.q = arr.copy()
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, self.q)
        pin.updateFramePlacements(m, d)
        self.com_jacobian = pin.jacobianCenterOfMass(m, d, False)
        self._q_key = key
        # com, sole_position/rotation and base_rotation are views of Pinocchio's data (set once in
        # __init__): they follow every evaluation.
        return self

    # ------------------------------------------------------------------ queries
    @property
    def q_joints(self) -> np.ndarray:
        """The 12 joint angles [rad] (a view of ``q[7:]``)."""
        return self.q[7:]

    def placement(self, frame_id: int) -> pin.SE3:
        """World placement of a frame (from the last :meth:`update`)."""
        return self.data.oMf[frame_id]

    def sole(self, side: str) -> pin.SE3:
        """World placement of a sole frame."""
        return self.data.oMf[self.sole_frame[side]]

    def frame_jacobian(self, frame_id: int) -> np.ndarray:
        """6 x nv Jacobian (linear; angular) of a frame, world-aligned axes at the frame origin."""
        return pin.getFrameJacobian(self.model, self.data, frame_id, pin.LOCAL_WORLD_ALIGNED)

    @property
    def total_mass(self) -> float:
        """Robot mass M [kg] of (3.10)."""
        return float(self.data.mass[0])


def stance_fixed_configuration(
    model: pin.Model,
    q_joints: np.ndarray,
    side: str,
    sole_placement: pin.SE3,
    sole_frame: str | None = None,
    data: pin.Data | None = None,
) -> np.ndarray:
    """The configuration (nq,) with joints ``q_joints`` and the ``side`` sole at ``sole_placement``.

    This is the fixed-stance-foot assumption of section 3.2 made exact: the base placement follows
    from the joint angles, ``oMb = oMf * (bMf(q_joints))^-1``. Used to integrate joint velocities
    kinematically and as the reference for finite differences of the stance-fixed kinematics.
    """
    other_side(side)  # validates the name
    frame = model.getFrameId(sole_frame or f"{side}_sole")
    d = data if data is not None else model.createData()
    q = pin.neutral(model)
    q[7:] = q_joints
    pin.framesForwardKinematics(model, d, q)
    o_m_b = sole_placement * d.oMf[frame].inverse()
    q[:7] = pin.SE3ToXYZQUAT(o_m_b)
    return q
