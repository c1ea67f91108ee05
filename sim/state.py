"""State mapping between MuJoCo ``(qpos, qvel)`` and Pinocchio ``(q, v)`` for the same MJCF.

The two libraries differ in three ways, all handled here with index arrays built once:

* joint order: matched by joint name (the bundled model happens to use the same order in both,
  but nothing below relies on it);
* base orientation: MuJoCo stores the free joint's quaternion as ``(w, x, y, z)``, Pinocchio as
  ``(x, y, z, w)``;
* base velocity: MuJoCo's free joint ``qvel[0:3]`` is the linear velocity of the base origin in
  the **world** frame and ``qvel[3:6]`` the angular velocity in the **local** (base) frame;
  Pinocchio's free flyer ``v[0:3]`` and ``v[3:6]`` are both in the local frame.  With ``R`` the
  world-from-base rotation, ``v[0:3] = R^T qvel[0:3]`` and ``v[3:6] = qvel[3:6]``.

So ``v = T(q) qvel`` with ``T = blockdiag(R^T, I_3, P)`` (``P`` the joint permutation), and
consistently ``M_mujoco = T^T M_pinocchio T`` and ``tau_mujoco = T^T tau_pinocchio``.

Every method is a handful of numpy gathers (a few microseconds): it runs every control tick.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pinocchio as pin


class StateShapeError(ValueError):
    """A state vector has the wrong length or an invalid base quaternion."""


class ModelMismatchError(ValueError):
    """The MuJoCo and Pinocchio models do not describe the same joints."""


def _rotation_wxyz(w: float, x: float, y: float, z: float) -> np.ndarray:
    """World-from-body rotation matrix of a unit quaternion ``(w, x, y, z)``."""
    return np.array(
        [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
            [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
        ]
    )


def _rotate(
    w: float, x: float, y: float, z: float, vx: float, vy: float, vz: float
) -> tuple[float, float, float]:
    """``R(w, x, y, z) @ v`` for a unit quaternion, in plain floats (cheaper than numpy here)."""
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


class StateMap:
    """Converts states, joint vectors and generalized forces between MuJoCo and Pinocchio.

    Parameters
    ----------
    mj_model:
        MuJoCo model with one free joint (the base) and 1-dof hinge/slide joints.
    pin_model:
        Pinocchio model of the same file (``pin.buildModelFromMJCF``), free flyer first.
    quat_tol:
        Accepted deviation of the base quaternion's norm from 1 [-]; larger raises
        :class:`StateShapeError`.
    """

    def __init__(self, mj_model: mujoco.MjModel, pin_model: pin.Model, quat_tol: float = 1e-6):
        if not quat_tol > 0.0:
            raise StateShapeError(f"quat_tol must be > 0, got {quat_tol}")
        free = [j for j in range(mj_model.njnt) if mj_model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        if len(free) != 1:
            raise ModelMismatchError(f"mj_model: expected exactly one free joint, found {len(free)}")
        if pin_model.nq != mj_model.nq or pin_model.nv != mj_model.nv:
            raise ModelMismatchError(
                f"pin_model: nq, nv = {pin_model.nq}, {pin_model.nv} but mj_model has "
                f"{mj_model.nq}, {mj_model.nv}"
            )
        if pin_model.joints[1].shortname() != "JointModelFreeFlyer":
            raise ModelMismatchError("pin_model: joint 1 must be the free flyer")
        self.quat_tol = float(quat_tol)
        self.nq = int(mj_model.nq)
        self.nv = int(mj_model.nv)
        fq = int(mj_model.jnt_qposadr[free[0]])
        fv = int(mj_model.jnt_dofadr[free[0]])

        names: list[str] = []
        pin_q: list[int] = []
        pin_v: list[int] = []
        mj_q: list[int] = []
        mj_v: list[int] = []
        for jid in range(2, pin_model.njoints):
            name = pin_model.names[jid]
            joint = pin_model.joints[jid]
            if joint.nq != 1 or joint.nv != 1:
                raise ModelMismatchError(f"pin_model: joint {name!r} is not a 1-dof joint")
            mj_id = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if mj_id < 0:
                raise ModelMismatchError(f"mj_model: no joint named {name!r}")
            names.append(name)
            pin_q.append(joint.idx_q)
            pin_v.append(joint.idx_v)
            mj_q.append(int(mj_model.jnt_qposadr[mj_id]))
            mj_v.append(int(mj_model.jnt_dofadr[mj_id]))
        #: Actuated joint names in Pinocchio order.
        self.joint_names: tuple[str, ...] = tuple(names)
        self.njoints = len(names)

        # q_pin = qpos[_q_from_mj]  and  qpos = q_pin[_q_to_mj]
        q_from_mj = np.empty(self.nq, dtype=np.intp)
        q_from_mj[0:3] = [fq, fq + 1, fq + 2]
        q_from_mj[3:7] = [fq + 4, fq + 5, fq + 6, fq + 3]  # xyzw <- wxyz
        q_from_mj[pin_q] = mj_q
        self._q_from_mj = q_from_mj
        self._q_to_mj = np.argsort(q_from_mj)
        # v_pin = qvel[_v_from_mj] with the linear part rotated afterwards.
        v_from_mj = np.empty(self.nv, dtype=np.intp)
        v_from_mj[0:6] = np.arange(fv, fv + 6)
        v_from_mj[pin_v] = mj_v
        self._v_from_mj = v_from_mj
        self._v_to_mj = np.argsort(v_from_mj)
        self._mj_quat = slice(fq + 3, fq + 7)
        self._mj_lin = slice(fv, fv + 3)

        #: For each joint in Pinocchio order: its index in ``q_pin`` / ``v_pin`` / MuJoCo arrays.
        self.pin_joint_q = np.asarray(pin_q, dtype=np.intp)
        self.pin_joint_v = np.asarray(pin_v, dtype=np.intp)
        self.mj_joint_qpos = np.asarray(mj_q, dtype=np.intp)
        self.mj_joint_dof = np.asarray(mj_v, dtype=np.intp)
        # read_parts: one gather each of qpos (base xyz, quaternion wxyz, joints) and qvel (base
        # linear, angular, joints), the parts then views of the gathered copies
        self._parts_q = np.concatenate([np.arange(fq, fq + 7), self.mj_joint_qpos]).astype(np.intp)
        self._parts_v = np.concatenate([np.arange(fv, fv + 6), self.mj_joint_dof]).astype(np.intp)

        # Actuators: ctrl[i] drives the joint at Pinocchio joint-vector position _ctrl_from_joint[i].
        pos_of = {n: k for k, n in enumerate(names)}
        ctrl_from_joint = np.full(mj_model.nu, -1, dtype=np.intp)
        for a in range(mj_model.nu):
            if mj_model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
                raise ModelMismatchError(f"mj_model: actuator {a} does not drive a joint")
            jname = mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_JOINT, mj_model.actuator_trnid[a, 0])
            if jname not in pos_of:
                raise ModelMismatchError(f"mj_model: actuator {a} drives unknown joint {jname!r}")
            ctrl_from_joint[a] = pos_of[jname]
        self._ctrl_from_joint = ctrl_from_joint
        self.nu = int(mj_model.nu)

    # ------------------------------------------------------------------ checks
    def _vec(self, x: np.ndarray, n: int, name: str) -> np.ndarray:
        a = x if type(x) is np.ndarray and x.dtype == np.float64 else np.asarray(x, dtype=float)
        if a.shape != (n,):
            raise StateShapeError(f"{name}: expected shape ({n},), got {a.shape}")
        return a

    def _check_quat(self, w: float, x: float, y: float, z: float, name: str) -> None:
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        if not abs(norm - 1.0) <= self.quat_tol:  # also rejects NaN
            raise StateShapeError(
                f"{name}: base quaternion norm {norm:.9g} is not within quat_tol={self.quat_tol} of 1"
            )

    # ---------------------------------------------------------- configuration
    def q_to_pinocchio(self, qpos: np.ndarray) -> np.ndarray:
        """Pinocchio ``q`` (base xyz [m], quaternion xyzw, joints [rad]) from MuJoCo ``qpos``."""
        qpos = self._vec(qpos, self.nq, "qpos")
        w, x, y, z = qpos[self._mj_quat].tolist()
        self._check_quat(w, x, y, z, "qpos")
        return qpos[self._q_from_mj]

    def q_to_mujoco(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo ``qpos`` (quaternion wxyz) from Pinocchio ``q``."""
        q = self._vec(q, self.nq, "q")
        x, y, z, w = q[3:7].tolist()
        self._check_quat(w, x, y, z, "q")
        return q[self._q_to_mj]

    # --------------------------------------------------------------- velocity
    def velocity_map(self, qpos: np.ndarray) -> np.ndarray:
        """``T`` [nv x nv] with ``v_pin = T qvel_mj`` at ``qpos`` (MuJoCo order); see module doc."""
        qpos = self._vec(qpos, self.nq, "qpos")
        w, x, y, z = qpos[self._mj_quat]
        self._check_quat(w, x, y, z, "qpos")
        t = np.zeros((self.nv, self.nv))
        t[np.arange(self.nv), self._v_from_mj] = 1.0
        lin = self._v_from_mj[0:3]
        t[0:3, lin] = _rotation_wxyz(w, x, y, z).T
        return t

    def v_to_pinocchio(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Pinocchio ``v`` (base linear [m/s] and angular [rad/s] in the base frame, joints)."""
        qpos = self._vec(qpos, self.nq, "qpos")
        qvel = self._vec(qvel, self.nv, "qvel")
        w, x, y, z = qpos[self._mj_quat].tolist()
        self._check_quat(w, x, y, z, "qpos")
        v = qvel[self._v_from_mj]
        v[0:3] = _rotate(w, -x, -y, -z, *v[0:3].tolist())  # R^T: rotation by the conjugate
        return v

    def v_to_mujoco(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """MuJoCo ``qvel`` (base linear velocity in world, angular in base frame) from ``(q, v)``."""
        q = self._vec(q, self.nq, "q")
        v = self._vec(v, self.nv, "v")
        x, y, z, w = q[3:7].tolist()
        self._check_quat(w, x, y, z, "q")
        out = v.copy()
        out[0:3] = _rotate(w, x, y, z, *v[0:3].tolist())
        return out[self._v_to_mj]

    def to_pinocchio(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` in Pinocchio's convention from MuJoCo's ``(qpos, qvel)``."""
        return self.q_to_pinocchio(qpos), self.v_to_pinocchio(qpos, qvel)

    def to_mujoco(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(qpos, qvel)`` in MuJoCo's convention from Pinocchio's ``(q, v)``."""
        return self.q_to_mujoco(q), self.v_to_mujoco(q, v)

    def read(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio ``(q, v)`` of a MuJoCo ``MjData`` (copies)."""
        return self.to_pinocchio(data.qpos, data.qvel)

    def read_parts(
        self, data: mujoco.MjData
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The state as a robot's sensors split it (copies, no full ``(q, v)`` built):
        base position [m] (3,), base quaternion (w, x, y, z) (4,), joint angles [rad] (12,,
        Pinocchio joint order), base linear velocity in the world [m/s] (3,), base angular
        velocity in the base frame [rad/s] (3,), joint velocities [rad/s] (12,).

        The same numbers as :meth:`read` (``q[0:3]``, ``q[3:7]`` reordered, ``q[7:]``,
        ``qvel`` of the free joint, ``v[3:6]``, ``v[6:]``), with the same quaternion check.
        """
        pq = data.qpos.take(self._parts_q)  # (copies: one gather each)
        pv = data.qvel.take(self._parts_v)
        quat = pq[3:7]
        w, x, y, z = quat.tolist()
        self._check_quat(w, x, y, z, "qpos")
        return pq[0:3], quat, pq[7:], pv[0:3], pv[3:6], pv[6:]

    def write(self, data: mujoco.MjData, q: np.ndarray, v: np.ndarray) -> None:
        """Set ``data.qpos`` and ``data.qvel`` from Pinocchio ``(q, v)``."""
        qpos, qvel = self.to_mujoco(q, v)
        data.qpos[:] = qpos
        data.qvel[:] = qvel

    # ---------------------------------------------------- joint-space vectors
    def joints_from_mujoco_qpos(self, qpos: np.ndarray) -> np.ndarray:
        """The 12 joint angles [rad] in Pinocchio joint order from MuJoCo ``qpos``."""
        return self._vec(qpos, self.nq, "qpos")[self.mj_joint_qpos]

    def ctrl_from_joints(self, joints: np.ndarray) -> np.ndarray:
        """MuJoCo ``ctrl`` (actuator order) from a per-joint vector in Pinocchio joint order.

        For the position servos this maps joint set-points [rad] to ``data.ctrl``.
        """
        return self._vec(joints, self.njoints, "joints")[self._ctrl_from_joint]

    def joints_from_ctrl(self, ctrl: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`ctrl_from_joints` (actuator order to Pinocchio joint order)."""
        ctrl = self._vec(ctrl, self.nu, "ctrl")
        out = np.empty(self.njoints)
        out[self._ctrl_from_joint] = ctrl
        return out

    def force_to_mujoco(self, qpos: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Generalized force in MuJoCo's dofs (``qfrc_applied`` order) from Pinocchio's ``tau``.

        Power is invariant, ``tau_pin . v_pin = tau_mj . qvel``, so ``tau_mj = T^T tau_pin``.
        """
        tau = self._vec(tau, self.nv, "tau")
        qpos = self._vec(qpos, self.nq, "qpos")
        w, x, y, z = qpos[self._mj_quat].tolist()
        self._check_quat(w, x, y, z, "qpos")
        out = tau.copy()
        out[0:3] = _rotate(w, x, y, z, *tau[0:3].tolist())
        return out[self._v_to_mj]
