"""A standing controller: hold fixed servo set-points and watch the robot as a walk does.

``HoldController(robot, q_hold, duration, initial).update(measurement) -> JointCommand`` commands
the same joint references ``q_hold`` [rad] at nominal stiffness every tick (the ``home`` posture
with its static load offsets, for position servos) until ``duration`` [s], and fills the same
:class:`~wbc_qp.walking.ControllerStatus` as :class:`~wbc_qp.walking.WalkingController`: the CoM
(Pinocchio, from the measured state), the ZMP of the foot wrenches (2.1) raw and low-passed, the
contacts and the signed margins of both ZMPs to the support polygon. Monitors and recorders
therefore watch a standing robot exactly as they watch a walk (``python -m sim stand`` runs it on
the one episode loop). The references are the held posture: CoM and ZMP references at the
initial CoM's ground projection.

It needs the base's ground truth in the measurement (``base_position``,
``base_linear_velocity``), as ``base_state = "truth"`` walks do.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..configuration import Configuration
from ..stabilizer import ZmpLowPass
from .controller import ControllerError
from .parameters import SIDES, WalkingParameterError, check_number
from .phases import Phase
from .sensing import measured_feet_zmp
from .support import support_margins
from .types import ControllerStatus, JointCommand, Measurement, WalkingRobot

__all__ = ["HoldController"]


class HoldController:
    """Holds ``q_hold`` for ``duration`` (see the module docstring).

    Args:
        robot: the robot (model, sole frames and foot rectangles, base frame).
        q_hold: joint set-points (nj,) [rad], Pinocchio joint order.
        duration: time [s] after which :attr:`finished` is set, in (0, 1e6].
        initial: the measurement at the start (fixes the CoM and ZMP references).
        contact_threshold: normal force [N] above which a foot counts as in contact, [0, 1000].
        zmp_cutoff: cutoff [Hz] of the ZMP low-pass filter, in (0, 0.45 control_rate].
        control_rate: rate [Hz] at which :meth:`update` is called, in [50, 10000].
    """

    def __init__(
        self,
        robot: WalkingRobot,
        q_hold: np.ndarray,
        duration: float,
        initial: Measurement,
        contact_threshold: float = 10.0,
        zmp_cutoff: float = 5.0,
        control_rate: float = 1000.0,
    ) -> None:
        self.robot = robot
        m = robot.model
        nj = m.nv - 6
        q_hold = np.asarray(q_hold, dtype=float)
        if q_hold.shape != (nj,) or not np.isfinite(q_hold).all():
            raise WalkingParameterError(
                f"q_hold must be {nj} finite joint positions [rad], got shape {q_hold.shape}"
            )
        check_number("duration", duration, 0.0, 1e6, "s", open_low=True)
        check_number("contact_threshold", contact_threshold, 0.0, 1000.0, "N")
        check_number("control_rate", control_rate, 50.0, 10000.0, "Hz")
        check_number("zmp_cutoff", zmp_cutoff, 0.0, 0.45 * control_rate, "Hz", open_low=True)
        self.duration = float(duration)
        self.contact_threshold = float(contact_threshold)
        self.config = Configuration(m, dict(robot.sole_frames), robot.base_frame)
        self._corners = [robot.foot_corners(s)[:, :2] for s in SIDES]
        self.lowpass = ZmpLowPass(zmp_cutoff, control_rate)
        self._command = JointCommand(q_hold.copy(), np.ones(nj))
        self.finished = False
        self.status = ControllerStatus(stance=SIDES[0])
        com = self._measure_com(initial)[0]
        #: CoM at the start [m] (world): the reference of the whole stand.
        self.com_start = com.copy()
        self.lowpass.reset(com[:2])
        self._zmp_hold = com[:2].copy()

    def _measure_com(self, meas: Measurement) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CoM position and velocity [m, m/s] and the configuration q of a measurement."""
        if meas.base_position is None or meas.base_linear_velocity is None:
            raise ControllerError(
                "HoldController needs base_position and base_linear_velocity in the measurement"
            )
        m = self.robot.model
        w, x, y, z = np.asarray(meas.imu_orientation, dtype=float).tolist()
        q = np.concatenate([np.asarray(meas.base_position, dtype=float), (x, y, z, w), meas.q])
        if q.shape != (m.nq,) or not np.isfinite(q).all():
            raise ControllerError(f"measurement: q must be {m.nq} finite values, got {q.shape}")
        rot = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
        v = np.concatenate(
            [
                rot.T @ np.asarray(meas.base_linear_velocity, dtype=float),
                np.asarray(meas.imu_angular_velocity, dtype=float),  # body frame (the gyro's)
                np.asarray(meas.v, dtype=float),
            ]
        )
        cfg = self.config.update(q)
        data = self.config.data
        pin.centerOfMass(m, data, q, v)
        return cfg.com.copy(), np.array(data.vcom[0]), q

    def update(self, meas: Measurement) -> JointCommand:
        """The held command; the status of this tick (see the module docstring)."""
        t = float(meas.t)
        if t >= self.duration - 1e-9:
            self.finished = True
            self.status.active = False
            return self._command
        com, vcom, q = self._measure_com(meas)
        cfg = self.config
        rot, pos = cfg.sole_rotation, cfg.sole_position
        _, _, c_left, c_right, zx, zy = measured_feet_zmp(
            meas.foot_wrenches, rot, pos, self.contact_threshold
        )
        if c_left or c_right:
            zmp_raw = np.array((zx, zy))
            self._zmp_hold = zmp_raw
        else:
            zmp_raw = self._zmp_hold
        zmp_f = self.lowpass.update(zmp_raw)
        corners = tuple(
            [tuple((rot[s][:2, :2] @ c + pos[s][:2]).tolist()) for c in self._corners[i]]
            for i, s in enumerate(SIDES)
        )
        margin, margin_f = support_margins(
            corners,  # type: ignore[arg-type]
            (c_left, c_right),
            [zmp_raw.tolist(), zmp_f.tolist()],
        )
        st = self.status
        st.t, st.phase, st.support = t, int(Phase.HOLD), "double"
        st.com, st.com_velocity = com, vcom
        st.com_ref = self.com_start[:2].copy()
        st.com_velocity_ref = np.zeros(2)
        st.z_ref = float(self.com_start[2])
        st.zmp_ref = self.com_start[:2].copy()
        st.zmp_raw, st.zmp_filtered = zmp_raw, zmp_f
        st.contact = np.array((c_left, c_right))
        st.swing_ref = None
        st.margin, st.margin_filtered = margin, margin_f
        st.base_position = q[0:3].copy()
        st.active = True
        if not math.isfinite(float(com.sum())):
            raise ControllerError("measurement: non-finite CoM")
        return self._command
