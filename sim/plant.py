"""The MuJoCo plant: reset to home, measure as a robot would, apply a joint command, step.

:class:`MujocoPlant` is the only place where the walking loop touches MuJoCo's state. Its
:meth:`~MujocoPlant.measure` gives what a real robot has (:class:`wbc_qp.walking.Measurement`:
joint encoders, the IMU at the base, the two soles' force-torque sensors with optional seeded
noise) plus the base's ground truth; :meth:`~MujocoPlant.apply` writes the position servos'
set-points and their stiffness (a per-joint scale on the nominal ``kp``: MuJoCo position actuators
have force ``kp (ctrl - q)``, i.e. ``gainprm[0] = kp`` and ``biasprm[1] = -kp``). The ground truth
that only a simulator has (base height, the contact list, site poses) is read by the monitor and
the recorder through the plant's public attributes, never by the controller.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from sim.imu import ImuNoise, NoisyImu
from sim.sensors import FootForceTorque, FootSensorParams
from sim.state import StateMap
from wbc_qp.walking import JointCommand, Measurement

__all__ = ["MujocoPlant", "PlantError", "PlantViews"]

SIDES = ("left", "right")


class PlantError(ValueError):
    """The MuJoCo model lacks what the plant needs (keyframe, sites, sensors, base body)."""


class MujocoPlant:
    """A MuJoCo model of a biped with position servos, as the walking controller's plant.

    Args:
        model: MuJoCo model with a free joint, position actuators on the 12 leg joints, the sole
            sites and F/T sensors of :class:`sim.sensors.FootForceTorque`, and a ``home`` key.
        pin_model: the controller's Pinocchio model of the same robot (joint order by name).
        base_body: name of the base (torso) body.
        sensors: F/T noise settings (seeded).
        imu: IMU noise and bias (seeded, :class:`sim.imu.ImuNoise`); None: exact readings.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        pin_model: pin.Model,
        base_body: str,
        sensors: FootSensorParams | None = None,
        imu: ImuNoise | None = None,
    ) -> None:
        self.model = m = model
        self.pin_model = pin_model
        self.data = mujoco.MjData(m)
        self.state_map = StateMap(m, pin_model)
        self.sensors = FootForceTorque(m, sensors)
        self.imu = NoisyImu(imu) if imu is not None and not imu.noiseless else None
        self.base_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, base_body)
        if self.base_id < 0:
            raise PlantError(f"model: no base body named {base_body!r}")
        self._key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
        if self._key < 0:
            raise PlantError("model: no keyframe named 'home'")
        self.sole_site = np.array(
            [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{s}_sole_site") for s in SIDES],
            dtype=np.intp,
        )
        self.foot_geom = np.array(
            [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{s}_foot") for s in SIDES], dtype=np.intp
        )
        if (self.sole_site < 0).any() or (self.foot_geom < 0).any():
            raise PlantError("model: sole sites '<side>_sole_site' and foot geoms '<side>_foot' needed")
        #: Nominal servo stiffness per actuator [N m/rad] (the model's kp).
        self.kp_nominal = m.actuator_gainprm[:, 0].copy()
        self._scale = np.ones(m.nu)
        #: Effort range per actuator (2, nu) [N m]: its force range, (-inf, inf) when not
        #: force-limited.
        limited = m.actuator_forcelimited.astype(bool)
        self.effort_range = np.where(limited, m.actuator_forcerange.T, [[-np.inf], [np.inf]])
        # a force within 1e-9 (relative) of a bound sits at it (MuJoCo's clamp returns the bound)
        self._effort_low, self._effort_high = self.effort_range * (1.0 - 1e-9)
        #: Joint name of each actuator (the joint it drives).
        self.actuator_joints = tuple(
            mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, int(j)) or f"joint{j}"
            for j in m.actuator_trnid[:, 0]
        )
        self.reset()

    @property
    def dt(self) -> float:
        """Physics time step [s]."""
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    def servo_kp(self) -> np.ndarray:
        """Nominal servo stiffness (12,) [N m/rad] in the controller's (Pinocchio) joint order."""
        return self.state_map.joints_from_ctrl(self.kp_nominal)

    def reset(self) -> None:
        """State and servo set-points of the ``home`` keyframe; nominal stiffness; the effort
        counters (:meth:`count_effort_saturation`) cleared."""
        m, d = self.model, self.data
        #: Samples counted by :meth:`count_effort_saturation`, and per actuator those at its limit.
        self.effort_samples = 0
        self.effort_saturated = np.zeros(m.nu, dtype=np.int64)
        mujoco.mj_resetDataKeyframe(m, d, self._key)
        self._set_scale(np.ones(m.nu))
        mujoco.mj_forward(m, d)

    def measure(self, noise: bool = True) -> Measurement:
        """What the robot's sensors read now, plus the base's ground truth (copies); ``noise``
        False reads the F/T sensors without their configured noise (no draw of the generator)."""
        d = self.data
        base, quat, joints_q, lin, gyro, joints_v = self.state_map.read_parts(d)
        # minus the wrench the sole exerts on its parent: ground on foot, force, moment per side
        wrenches = self.sensors.ground_wrenches(d, noise)
        if self.imu is not None and noise:
            quat, gyro = self.imu.measure(quat, gyro)
        return Measurement(
            t=float(d.time),
            q=joints_q,
            v=joints_v,
            imu_orientation=quat,
            imu_angular_velocity=gyro,
            foot_wrenches=wrenches,
            base_position=base,
            base_linear_velocity=lin,
        )

    def _set_scale(self, scale_ctrl: np.ndarray) -> None:
        m = self.model
        kp = self.kp_nominal * scale_ctrl
        m.actuator_gainprm[:, 0] = kp
        m.actuator_biasprm[:, 1] = -kp
        self._scale = scale_ctrl.copy()
        self._scale_joints = self.state_map.joints_from_ctrl(self._scale).tolist()

    def apply(self, command: JointCommand) -> None:
        """Servo set-points ``q_ref`` and stiffness ``kp_nominal * stiffness_scale``."""
        sm = self.state_map
        self.data.ctrl[:] = sm.ctrl_from_joints(command.q_ref)
        # the stiffness rarely changes (around touchdown): compare plain floats first
        values = np.asarray(command.stiffness_scale, dtype=float).tolist()
        if values != self._scale_joints:
            scale = sm.ctrl_from_joints(command.stiffness_scale)
            if not np.array_equal(scale, self._scale):
                self._set_scale(scale)
            self._scale_joints = values

    def step(self) -> None:
        """One physics step (``mj_step``)."""
        mujoco.mj_step(self.model, self.data)

    def count_effort_saturation(self) -> None:
        """Count one sample of the actuators' efforts: those whose force of the last physics step
        sat at its limit (MuJoCo clamps a servo's kp (q_ref - q) to the force range). A
        saturated servo is a degraded mode of the plant: the command asked more torque than
        the drive has (:meth:`effort_saturation`)."""
        f = self.data.actuator_force
        self.effort_samples += 1
        self.effort_saturated += (f >= self._effort_high) | (f <= self._effort_low)

    def effort_saturation(self) -> dict[str, float]:
        """Fraction of the counted samples (control ticks in a walk) at which each joint's drive
        was at its effort limit, by joint name (0 before any sample)."""
        n = max(self.effort_samples, 1)
        counts = self.effort_saturated.tolist()
        return {j: float(c) / n for j, c in zip(self.actuator_joints, counts, strict=True)}

    # ------------------------------------------------------------------ ground truth
    def base_height(self) -> float:
        """Height of the base body's origin [m]."""
        return float(self.data.xpos[self.base_id, 2])

    def sole_positions(self) -> np.ndarray:
        """World positions (2, 3) of the sole sites [m] (left, right)."""
        return self.data.site_xpos[self.sole_site]

    def com(self) -> np.ndarray:
        """The whole-body CoM [m] (MuJoCo's subtree CoM of the world body)."""
        return self.data.subtree_com[0]


class PlantViews:
    """Read-only views of a simulation's plant (``self.plant``): its MuJoCo model and data."""

    plant: MujocoPlant

    @property
    def model(self) -> mujoco.MjModel:
        return self.plant.model

    @property
    def data(self) -> mujoco.MjData:
        return self.plant.data
