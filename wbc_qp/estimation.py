"""Floating-base state estimation a real robot can run: IMU orientation + stance-leg odometry.

The controller of figure 4.8 needs the base pose and twist; a simulator gives them, a robot does
not. :class:`BaseStateEstimator` rebuilds them each control tick from what a robot measures: the
joint positions and velocities, an IMU on the base (orientation quaternion, angular velocity) and
which foot carries the robot (from the gait phase or the foot force sensors).

**Orientation.** ``R`` (world from base) is the IMU quaternion (``yaw_source="imu"``), or its
roll and pitch with the yaw taken from the stance-foot kinematics (``yaw_source="kinematic"``):
``R = Rz(δ) R_imu`` with ``δ = yaw(R_anchor R_bf^T) - yaw(R_imu)`` (ZYX yaw, ``R_bf`` the sole's
rotation in the base frame). ``Rz(δ)`` leaves the gravity direction ``R^T e_z`` of the IMU
untouched, so roll and pitch stay the IMU's, and the heading follows the stance sole, which does
not turn while it is loaded. This is drift-free as long as the foot does not slip in yaw, and is
the choice for an IMU without magnetometer, whose yaw integrates the gyro bias. Integrating the
yaw from the gyro is not offered: it drifts with the bias by construction.

**Position (leg odometry).** The stance sole is fixed in the world at its *anchor*, the pose it
had in the estimate when it became a support foot. With ``p_bf`` the sole position in the base
frame from the joint kinematics (forward kinematics with the base at the identity),

    p_base = p_anchor - R p_bf,

i.e. ``oMb = oMa (bMf)^-1`` with the rotation replaced by ``R`` (only the anchor's position and,
for the kinematic yaw, its yaw are used). In double support (``double_support="average"``) the
estimate is the mean of both feet's ``p_anchor - R p_bf`` (and of both yaw offsets); with
``"previous"`` the foot of the preceding single support stays the only reference (both feet
averaged before the first single support).

**Switching feet.** Whenever the set of reference feet changes (touchdown, lift-off), the pose is
first estimated with the *old* set from the new measurements, then every foot of the new set is
re-anchored at its pose in that estimate, ``oMa = oMb bMf``. The estimate is therefore
continuous across the switch (to round-off): odometry errors accumulate as a random walk of the
anchors, they never jump.

**Velocity.** The stance sole's velocity constraint of (3.14)-(3.16), ``J_f v = 0``, expressed in
the base frame (Pinocchio's free-flyer convention: ``v[0:3]`` the base-origin velocity and
``v[3:6]`` its angular velocity, both in base axes)::

    ω_kin = -J_ω,f q̇            (second row of (3.16), the sole does not turn)
    v_b   = -ω × p_bf - J_P,f q̇   (first row of (3.16), the sole does not move)

with ``J_P,f``, ``J_ω,f`` the sole Jacobian w.r.t. the joints in base axes. ``ω`` is the gyro
minus its estimated bias (``angular_velocity_source="gyro"``) or ``ω_kin`` (``"kinematic"``). In
double support both feet's solutions are averaged (both modes). Optionally the base twist is
low-passed, ``y += α (x - y)``, ``α = Δt / (τ_v + Δt)``. The gyro bias estimate, when enabled, is
the same first-order low-pass of ``gyro - ω_kin`` with time constant ``τ_b``.

The thesis runs on Gazebo's ground truth and has no estimator; this module is beyond it.
Conventions: SI units, world x forward, y left, z up; quaternions of the IMU ``(w, x, y, z)``
world-from-base (the IMU frame is the base frame: mount it so, or rotate its readings first);
the estimated ``q`` uses Pinocchio's ``(x, y, z, w)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .exceptions import WbcInputError

__all__ = [
    "BaseStateEstimator",
    "EstimatedState",
    "EstimatorInputError",
    "EstimatorParameters",
]

_SIDES: tuple[str, str] = ("left", "right")
_STANCES: tuple[str, str, str] = ("left", "right", "double")


class EstimatorInputError(WbcInputError):
    """A parameter or measurement of the base-state estimator is out of range (message names it)."""


@dataclass(frozen=True)
class EstimatorParameters:
    """Parameters of :class:`BaseStateEstimator` (see the module docstring for the method).

    Attributes:
        velocity_time_constant: τ_v [s] of the first-order low-pass on the base twist, in
            [0, 10]; 0 passes the raw stance-constraint velocity through.
        yaw_source: ``"imu"`` (the IMU quaternion as is) or ``"kinematic"`` (roll and pitch from
            the IMU, yaw from the stance sole's anchor).
        angular_velocity_source: ``"gyro"`` (the gyro minus the bias estimate) or
            ``"kinematic"`` (``ω_kin = -J_ω,f q̇`` of the stance sole, no gyro).
        double_support: ``"average"`` (both soles are references in double support) or
            ``"previous"`` (the foot of the preceding single support stays the reference).
        gyro_bias_estimation: estimate the gyro bias [rad/s] as the low-pass of
            ``gyro - ω_kin`` (assumes the stance sole does not turn).
        gyro_bias_time_constant: τ_b [s] of that low-pass, in (0, 1000].
        quaternion_tolerance: accepted deviation of the IMU quaternion's norm from 1 [-], in
            (0, 0.1]; a quaternion within it is normalised, outside it raises.
        ground_height: None (default: a foot is anchored where the estimate puts it), or the
            height [m] of a known flat, level ground: each newly anchored sole is placed on it
            (height set, roll and pitch removed, its x, y and yaw kept), which removes the
            vertical drift of leg odometry on compliant contact (about 0.35 mm per step on the
            bundled robot in MuJoCo) but is wrong on unknown terrain.

    The defaults were chosen on the bundled robot's MuJoCo walk (exact IMU, 6 steps): in double
    support ``"previous"`` ends 2.9 mm off with a 3.1 mm/s velocity RMS error, ``"average"``
    4.0 mm and 6.0 mm/s (the landing sole still settles into the compliant contact while the
    loaded one stays put); a 5 ms twist low-pass doubled the velocity error (its lag misses the
    touchdown transients); the kinematic angular velocity gave 45 mm/s (the soles rock
    slightly), so the gyro is the default.
    """

    velocity_time_constant: float = 0.0
    yaw_source: str = "imu"
    angular_velocity_source: str = "gyro"
    double_support: str = "previous"
    gyro_bias_estimation: bool = False
    gyro_bias_time_constant: float = 2.0
    quaternion_tolerance: float = 1e-3
    ground_height: float | None = None

    def __post_init__(self) -> None:
        _in_range("velocity_time_constant", self.velocity_time_constant, 0.0, 10.0, "s", True)
        _in_range("gyro_bias_time_constant", self.gyro_bias_time_constant, 0.0, 1000.0, "s", False)
        _in_range("quaternion_tolerance", self.quaternion_tolerance, 0.0, 0.1, "-", False)
        if self.ground_height is not None:
            _in_range("ground_height", self.ground_height, -100.0, 100.0, "m", True)
        for name, allowed in (
            ("yaw_source", ("imu", "kinematic")),
            ("angular_velocity_source", ("gyro", "kinematic")),
            ("double_support", ("average", "previous")),
        ):
            value = getattr(self, name)
            if value not in allowed:
                raise EstimatorInputError(f"{name} must be one of {allowed}, got {value!r}")
        if not isinstance(self.gyro_bias_estimation, bool):
            raise EstimatorInputError(
                f"gyro_bias_estimation must be a bool, got {self.gyro_bias_estimation!r}"
            )


def _in_range(name: str, value: float, lo: float, hi: float, unit: str, closed_lo: bool) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value >= lo if closed_lo else value > lo) and value <= hi
    if not ok:
        rng = f"{'[' if closed_lo else '('}{lo:g}, {hi:g}]"
        raise EstimatorInputError(f"{name} must be in {rng} [{unit}], got {value!r}")


class EstimatedState(NamedTuple):
    """One estimate of the floating-base state.

    Attributes:
        q: configuration (nq,): base position [m], base quaternion ``(x, y, z, w)``, joints [rad].
        v: velocity (nv,): base linear [m/s] and angular [rad/s] velocity in the base frame,
            joint velocities [rad/s] (Pinocchio's free-flyer convention).
        stance_anchor: world pose of the reference sole: the stance sole in single support; in
            double support the sole of the preceding single support (the left one before any).
        anchors: world pose of every sole used for this estimate, by side.
        gyro_bias: the gyro bias estimate [rad/s] (3,), zeros unless estimated.
    """

    q: np.ndarray
    v: np.ndarray
    stance_anchor: pin.SE3
    anchors: dict[str, pin.SE3]
    gyro_bias: np.ndarray


def _yaw(r: np.ndarray) -> float:
    """ZYX yaw [rad] of a rotation matrix, ``atan2(R10, R00)``."""
    return math.atan2(r[1, 0], r[0, 0])


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _wrap(angle: float) -> float:
    """``angle`` wrapped to [-π, π) [rad]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


class BaseStateEstimator:
    """Base pose and twist from joint encoders, an IMU and the stance foot (module docstring).

    Args:
        model: the controller's Pinocchio model, free flyer first, then the 1-dof joints.
        sole_frames: frame name of each sole, ``{"left": ..., "right": ...}``.
        params: :class:`EstimatorParameters` (defaults if ``None``).

    Call :meth:`reset` with a known state (e.g. ``home``, both feet on the ground), then
    :meth:`update` every control tick. One update costs one ``computeJointJacobians`` and two
    frame Jacobians of the legs (tens of microseconds).
    """

    def __init__(
        self,
        model: pin.Model,
        sole_frames: dict[str, str],
        params: EstimatorParameters | None = None,
    ) -> None:
        if model.njoints < 2 or model.joints[1].shortname() != "JointModelFreeFlyer":
            raise EstimatorInputError("model must have a free-flyer root joint (JointModelFreeFlyer)")
        if model.nq != model.nv + 1:
            raise EstimatorInputError(
                f"model must have nq = nv + 1 (one free flyer, 1-dof joints), "
                f"got nq={model.nq}, nv={model.nv}"
            )
        if params is not None and not isinstance(params, EstimatorParameters):
            raise EstimatorInputError(f"params must be EstimatorParameters, got {type(params).__name__}")
        self.params = params or EstimatorParameters()
        self.model = model
        self.data = model.createData()
        self.nj = model.nv - 6
        self._frame: dict[str, int] = {}
        for side in _SIDES:
            name = sole_frames.get(side) if isinstance(sole_frames, dict) else None
            if name is None or not model.existFrame(name):
                raise EstimatorInputError(
                    f"sole_frames[{side!r}] must name a frame of the model, got {name!r}"
                )
            self._frame[side] = model.getFrameId(name)
        self._q_local = pin.neutral(model)  # base at the identity: kinematics in base axes
        self._anchors: dict[str, pin.SE3] = {}
        self._feet: tuple[str, ...] = ()
        self._last_single: str | None = None
        self._t: float | None = None
        self._twist = np.zeros(6)
        self._bias = np.zeros(3)
        self._filter_ready = False
        self._jac: dict[str, np.ndarray] = {}
        self._ready = False

    # ------------------------------------------------------------------ state
    @property
    def gyro_bias(self) -> np.ndarray:
        """The gyro bias estimate [rad/s] (a copy)."""
        return self._bias.copy()

    def reset(
        self, q_full: np.ndarray, v_full: np.ndarray | None = None, t: float | None = None
    ) -> None:
        """Start from a known state: both soles are anchored at their poses in ``q_full``.

        Args:
            q_full: configuration (nq,), Pinocchio order, base quaternion ``(x, y, z, w)``.
            v_full: velocity (nv,) (Pinocchio convention) that initialises the twist filter;
                ``None``: the first update's raw velocity does.
            t: time [s] of ``q_full``; ``None``: the first update sets the clock (no filtering
                nor bias update at that update).
        """
        q = self._vector("q_full", q_full, self.model.nq)
        quat = q[3:7]
        if abs(float(np.sqrt(quat @ quat)) - 1.0) > self.params.quaternion_tolerance:
            raise EstimatorInputError(
                f"q_full[3:7] (base quaternion x, y, z, w) must have unit norm within "
                f"{self.params.quaternion_tolerance}"
            )
        q = q.copy()
        q[3:7] = quat / np.linalg.norm(quat)
        if t is not None and not math.isfinite(float(t)):
            raise EstimatorInputError(f"t must be a finite time [s], got {t!r}")
        o_m_b = pin.XYZQUATToSE3(q[:7])
        local = self._kinematics(q[7:], jacobians=False)
        self._anchors = {side: o_m_b * local[side] for side in _SIDES}
        self._feet = _SIDES
        self._last_single = None
        self._t = None if t is None else float(t)
        self._filter_ready = v_full is not None
        if v_full is not None:
            self._twist = self._vector("v_full", v_full, self.model.nv)[:6].copy()
        else:
            self._twist = np.zeros(6)
        self._bias = np.zeros(3)
        self._ready = True

    # ------------------------------------------------------------------ update
    def update(
        self,
        t: float,
        q_joints: np.ndarray,
        v_joints: np.ndarray,
        imu_quaternion_wxyz: np.ndarray,
        imu_gyro: np.ndarray,
        stance: str,
    ) -> EstimatedState:
        """Estimate the base state at time ``t`` [s] from one tick of measurements.

        Args:
            t: time [s], increasing from one update to the next.
            q_joints: joint angles [rad] (nv - 6,), Pinocchio joint order.
            v_joints: joint velocities [rad/s] (nv - 6,).
            imu_quaternion_wxyz: base orientation, world from base, ``(w, x, y, z)``, unit norm
                within ``quaternion_tolerance``.
            imu_gyro: base angular velocity [rad/s] in the base frame (3,).
            stance: ``"left"``, ``"right"`` or ``"double"``: the foot (feet) on the ground.

        Returns:
            :class:`EstimatedState`.
        """
        if not self._ready:
            raise EstimatorInputError("update called before reset: give the initial state first")
        if stance not in _STANCES:
            raise EstimatorInputError(f"stance must be one of {_STANCES}, got {stance!r}")
        t = float(t)
        if not math.isfinite(t) or (self._t is not None and not t > self._t):
            raise EstimatorInputError(
                f"t must be finite and > the previous update's time {self._t} [s], got {t!r}"
            )
        qj = self._vector("q_joints", q_joints, self.nj)
        vj = self._vector("v_joints", v_joints, self.nj)
        gyro = self._vector("imu_gyro", imu_gyro, 3)
        wxyz = self._vector("imu_quaternion_wxyz", imu_quaternion_wxyz, 4)
        norm = float(np.sqrt(wxyz @ wxyz))
        if abs(norm - 1.0) > self.params.quaternion_tolerance:
            raise EstimatorInputError(
                f"imu_quaternion_wxyz must have unit norm within "
                f"{self.params.quaternion_tolerance}, got norm {norm:.6g}"
            )
        w, x, y, z = (wxyz / norm).tolist()
        r_imu = pin.Quaternion(w, x, y, z).toRotationMatrix()
        local = self._kinematics(qj, jacobians=True)

        # Reference feet of this tick; on a change, re-anchor them from the old set's estimate.
        if stance != "double":
            feet: tuple[str, ...] = (stance,)
        elif self.params.double_support == "previous" and self._last_single is not None:
            feet = (self._last_single,)
        else:
            feet = _SIDES
        rot, pos = self._pose(self._feet, r_imu, local)
        if feet != self._feet:
            o_m_b = pin.SE3(rot, pos)
            for side in feet:
                self._anchors[side] = self._on_ground(o_m_b * local[side])
            self._feet = feet
        if stance != "double":
            self._last_single = stance

        # Velocity: stance-sole constraint (3.16) in base axes, averaged over the reference feet.
        omega_kin = np.zeros(3)
        jac = self._jac
        for side in feet:
            omega_kin -= jac[side][3:6, 6:] @ vj
        omega_kin /= len(feet)
        dt = None if self._t is None else t - self._t
        p = self.params
        if p.gyro_bias_estimation and dt is not None:
            beta = dt / (p.gyro_bias_time_constant + dt)
            self._bias += beta * ((gyro - omega_kin) - self._bias)
        omega = gyro - self._bias if p.angular_velocity_source == "gyro" else omega_kin
        lin = np.zeros(3)
        wx, wy, wz = omega.tolist()
        for side in feet:
            px, py, pz = local[side].translation.tolist()
            lin -= (wy * pz - wz * py, wz * px - wx * pz, wx * py - wy * px)  # ω × p_bf
            lin -= jac[side][0:3, 6:] @ vj
        lin /= len(feet)
        raw = np.concatenate([lin, omega])
        if dt is None or not self._filter_ready:
            self._twist = raw
            self._filter_ready = True
        elif p.velocity_time_constant > 0.0:
            alpha = dt / (p.velocity_time_constant + dt)
            self._twist = self._twist + alpha * (raw - self._twist)
        else:
            self._twist = raw
        self._t = t

        q = np.empty(self.model.nq)
        q[0:3] = pos
        if p.yaw_source == "imu":
            q[3:7] = (x, y, z, w)
        else:
            q[3:7] = pin.Quaternion(rot).coeffs()
        q[7:] = qj
        v = np.empty(self.model.nv)
        v[0:6] = self._twist
        v[6:] = vj
        ref = feet[0] if len(feet) == 1 else (self._last_single or "left")
        anchors = {side: self._anchors[side].copy() for side in feet}
        return EstimatedState(q, v, self._anchors[ref].copy(), anchors, self._bias.copy())

    # ------------------------------------------------------------------ helpers
    def _on_ground(self, anchor: pin.SE3) -> pin.SE3:
        """``anchor`` placed on the known level ground (``params.ground_height``), if any."""
        h = self.params.ground_height
        if h is None:
            return anchor
        r = anchor.rotation
        yaw = math.atan2(r[1, 0], r[0, 0])
        t = anchor.translation.copy()
        t[2] = h
        return pin.SE3(_rot_z(yaw), t)

    def _vector(self, name: str, value: np.ndarray, size: int) -> np.ndarray:
        arr = value if type(value) is np.ndarray and value.dtype == np.float64 else None
        if arr is None:
            arr = np.asarray(value, dtype=float)
        if arr.shape != (size,):
            raise EstimatorInputError(f"{name} must have shape ({size},), got {arr.shape}")
        if not math.isfinite(float(arr.sum())):  # NaN or inf in any entry
            raise EstimatorInputError(f"{name} must be finite (no NaN/inf)")
        return arr

    def _kinematics(self, q_joints: np.ndarray, jacobians: bool) -> dict[str, pin.SE3]:
        """Sole poses in the base frame (base at the identity); caches the base-axes Jacobians."""
        m, d = self.model, self.data
        q = self._q_local
        q[7:] = q_joints
        if jacobians:
            pin.computeJointJacobians(m, d, q)
            pin.updateFramePlacements(m, d)
            self._jac = {
                side: pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED)
                for side, fid in self._frame.items()
            }
        else:
            pin.framesForwardKinematics(m, d, q)
        return {side: d.oMf[fid].copy() for side, fid in self._frame.items()}

    def _pose(
        self, feet: tuple[str, ...], r_imu: np.ndarray, local: dict[str, pin.SE3]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Base rotation and position from the anchors of ``feet`` (module docstring)."""
        rot = r_imu
        if self.params.yaw_source == "kinematic":
            yaw_imu = _yaw(r_imu)
            delta = sum(
                _wrap(_yaw(self._anchors[s].rotation @ local[s].rotation.T) - yaw_imu) for s in feet
            ) / len(feet)
            rot = _rot_z(delta) @ r_imu
        pos = np.zeros(3)
        for s in feet:
            pos += self._anchors[s].translation - rot @ local[s].translation
        return rot, pos / len(feet)
