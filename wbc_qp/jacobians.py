"""Jacobians with the stance foot fixed on the ground (thesis 3.2.1-3.2.2, 4.7, 4.13).

Two derivations of the same matrices, which the tests check against each other and against finite
differences of the stance-fixed kinematics:

1. **Floating-base elimination.** Pinocchio gives world-aligned Jacobians over the full velocity
   v = (v_b, qdot) (6 + 12). A fixed stance foot f means J_f v = 0, i.e. ``v_b = -S qdot`` with
   ``S = J_f,b^{-1} J_f,q`` (J_f,b is 6x6 and always invertible for a free flyer). Any task
   Jacobian then becomes ``J_t,q - J_t,b S`` (:func:`stance_jacobians_nullspace`). For a free flyer
   this has a closed form in world coordinates, used per tick by :class:`StanceKinematics`.
2. **The thesis' derivation** through base-frame (fixed-torso) Jacobians ⁰J: the world CoM
   Jacobian (3.19), the swing-foot Jacobian (3.24-3.29) and the torso angular Jacobian from (3.16).

Finding: (3.27) as printed drops the term ᶠR_0 (⁰ω_f × ⁰P_f) of ᶠṖ_0 (compare (3.16), which keeps it),
so the printed (3.28) puts ⁰P_sw where ⁰P_sw - ⁰P_f belongs in T_1 (3.25). The printed form is off by
the foot-to-base lever arm (about 0.75 m·rad/s per rad/s on this model); :func:`thesis_swing_jacobian`
implements the corrected form and keeps the printed one behind ``as_printed=True`` for comparison.

Double support (both feet fixed): with the left foot as base the right foot's stance-fixed Jacobian
J_r (6x12) must vanish, so joint velocities live in its 6-dimensional null space;
:func:`double_support_nullspace` derives the same space from the floating-base constraint
[J_l; J_r] v = 0 (12 x 18) for the cross-check.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .configuration import Configuration, other_side

_frame_jacobian = pin.getFrameJacobian
_LWA = pin.LOCAL_WORLD_ALIGNED


def skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrix [v]x of a 3-vector (used in 3.19 and 3.25)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class StanceJacobians(NamedTuple):
    """Jacobians over the 12 joint velocities with the ``base_side`` sole fixed (world frame).

    Attributes:
        base_side: the foot taken as the base of the chain ("left"/"right").
        com: J_c (3x12) of (3.19) [m/rad].
        foot: J_sw (6x12) of (3.29) of the other foot: linear [m/rad]; angular [rad/rad].
        torso_angular: J_0,ω (3x12) of (4.7) [rad/rad].
        stacked: the 12 x 12 stack (4.13) of the rows above (com, foot, torso_angular are views).
    """

    base_side: str
    com: np.ndarray
    foot: np.ndarray
    torso_angular: np.ndarray
    stacked: np.ndarray


class StanceKinematics:
    """Per-tick evaluation of the stance-fixed Jacobians of the 12-row stack (4.13).

    Rows: CoM (3), other foot linear (3), other foot angular (3), torso angular (3). Because the
    root is a free flyer, the elimination has a closed form in world coordinates (no solve): with
    J_q the joint columns of a world-aligned Jacobian (the velocity with the base at rest) and f the
    stance sole, a point t and the angular rows become::

        J_t = J_q,t - J_q,f + [p_t - p_f]x J_q,ω,f        (linear, cf. 3.19)
        J_ω = J_q,ω - J_q,ω,f                               (angular; torso: -J_q,ω,f, cf. 3.16)

    :func:`stance_jacobians_nullspace` computes the same matrices by the generic elimination.
    """

    ROWS = 12

    def __init__(self, config: Configuration) -> None:
        self.config = config
        self._select = _selection()
        self._select_flat = self._select.reshape(-1)  # a view: writes go into _select
        self._x = np.empty((15, config.model.nv))  # [J_c; J_f; J_s] (world-aligned, all columns)
        self._x_joints = self._x[:, 6:]

    def compute(self, base_side: str) -> StanceJacobians:
        """Stance-fixed Jacobians at the configuration's last :meth:`Configuration.update`."""
        cfg = self.config
        swing = other_side(base_side)
        m, d = cfg.model, cfg.data  # (Configuration.frame_jacobian, called directly)
        j_f = _frame_jacobian(m, d, cfg.sole_frame[base_side], _LWA)
        j_s = _frame_jacobian(m, d, cfg.sole_frame[swing], _LWA)
        fx, fy, fz = cfg.sole_position[base_side].tolist()
        cx, cy, cz = cfg.com.tolist()
        sx, sy, sz = cfg.sole_position[swing].tolist()
        ax, ay, az = cx - fx, cy - fy, cz - fz  # c - p_f
        bx, by, bz = sx - fx, sy - fy, sz - fz  # p_s - p_f
        # The four row blocks as one product L X, X = [J_q,c; J_q,f (6); J_q,s (6)] (15 x 12): one
        # numpy call instead of one per block (their cost dominates at this size).
        # the 12 off-diagonal entries of the two skew blocks [c - p_f]x, [p_s - p_f]x (L[0:6, 6:9])
        self._select_flat[_LEVER_INDEX] = (-az, ay, az, -ax, -ay, ax, -bz, by, bz, -bx, -by, bx)
        x = self._x  # X with the base columns; L multiplies its joint columns (a view)
        x[0:3] = cfg.com_jacobian
        x[3:9] = j_f
        x[9:15] = j_s
        out = self._select.dot(self._x_joints)  # (ndarray.dot: cheaper than @ at this size)
        return StanceJacobians(base_side, out[0:3], out[3:9], out[9:12], out)


#: Flat indices into L (12 x 15) of the skew entries (row-major: (0,7) (0,8) (1,6) (1,8) ...).
_LEVER_INDEX = np.array([r * 15 + c for r in range(6) for c in range(6, 9) if c - 6 != r % 3])


def _selection() -> np.ndarray:
    """L of :meth:`StanceKinematics.compute` (12 x 15) without its two lever blocks: rows CoM,
    other foot linear, other foot angular, torso angular; columns J_q,c, J_q,f (linear, angular),
    J_q,s (linear, angular)."""
    eye = np.eye(3)
    sel = np.zeros((12, 15))
    sel[0:3, 0:3] = eye  # J_c = J_q,c - J_q,f + [c - p_f]x J_q,w,f
    sel[0:3, 3:6] = -eye
    sel[3:6, 9:12] = eye  # J_s = J_q,s - J_q,f + [p_s - p_f]x J_q,w,f
    sel[3:6, 3:6] = -eye
    sel[6:9, 12:15] = eye  # J_w,s = J_q,w,s - J_q,w,f
    sel[6:9, 6:9] = -eye
    sel[9:12, 6:9] = -eye  # J_0,w = -J_q,w,f
    return sel


def stance_jacobians(config: Configuration, base_side: str) -> StanceJacobians:
    """Stance-fixed Jacobians (closed form of :class:`StanceKinematics`)."""
    return StanceKinematics(config).compute(base_side)


def stance_jacobians_nullspace(config: Configuration, base_side: str) -> StanceJacobians:
    """The same Jacobians by generic floating-base elimination ``J_t,q - J_t,b J_f,b^{-1} J_f,q``."""
    cfg = config
    j_f = cfg.frame_jacobian(cfg.sole_frame[base_side])
    s = np.linalg.solve(j_f[:, :6], j_f[:, 6:])
    full = np.zeros((12, cfg.model.nv))
    full[0:3] = cfg.com_jacobian
    full[3:9] = cfg.frame_jacobian(cfg.sole_frame[other_side(base_side)])
    full[9:12, 3:6] = cfg.base_rotation
    st = full[:, 6:] - full[:, :6] @ s
    return StanceJacobians(base_side, st[0:3], st[3:9], st[9:12], st)


def project_task(config: Configuration, jacobian_full: np.ndarray, base_side: str) -> np.ndarray:
    """Any full (k x nv) world Jacobian restricted to joint velocities with ``base_side`` fixed."""
    j_f = config.frame_jacobian(config.sole_frame[base_side])
    s = np.linalg.solve(j_f[:, :6], j_f[:, 6:])
    return jacobian_full[:, 6:] - jacobian_full[:, :6] @ s


# ---------------------------------------------------------------------- thesis derivation
def _base_frame_quantities(config: Configuration) -> tuple[np.ndarray, np.ndarray]:
    """R_0 and p_0: world orientation and position of the base (torso) frame."""
    m = config.placement(config.base_frame)
    return m.rotation, m.translation


def base_frame_jacobian(config: Configuration, frame_id: int) -> np.ndarray:
    """⁰J of a frame: its velocity w.r.t. a fixed torso, in torso coordinates (6 x 12).

    The joint columns of a world-aligned Jacobian are the frame velocity with the base at rest;
    rotating them by R_0^T expresses them in the base frame (3.22).
    """
    r0, _ = _base_frame_quantities(config)
    j = config.frame_jacobian(frame_id)[:, 6:]
    return np.vstack([r0.T @ j[:3], r0.T @ j[3:]])


def thesis_com_jacobian(config: Configuration, stance: str) -> np.ndarray:
    """J_c of (3.19): R_0 ([⁰P_c - ⁰P_f]x ⁰J_ω,f + ⁰J_c - ⁰J_P,f), 3 x 12 [m/rad]."""
    r0, p0 = _base_frame_quantities(config)
    j0f = base_frame_jacobian(config, config.sole_frame[stance])
    j0c = r0.T @ config.com_jacobian[:, 6:]
    p0c = r0.T @ (config.com - p0)
    p0f = r0.T @ (config.sole(stance).translation - p0)
    return r0 @ (skew(p0c - p0f) @ j0f[3:] + j0c - j0f[:3])


def thesis_swing_jacobian(config: Configuration, stance: str, as_printed: bool = False) -> np.ndarray:
    """J_sw of (3.24)-(3.29), 6 x 12, swing foot = the foot other than ``stance``.

    ``ᶠJ_sw = -T_1 T_2 ⁰J_f + T_2 ⁰J_sw`` and ``J_sw = diag(R_f, R_f) ᶠJ_sw``, with
    ``T_1 = [[I, -[ᶠR_0 (⁰P_sw - ⁰P_f)]x], [0, I]]`` and ``T_2 = diag(ᶠR_0, ᶠR_0)`` (3.25).
    ``as_printed=True`` uses ⁰P_sw alone in T_1, as printed (wrong; see the module docstring).
    """
    r0, p0 = _base_frame_quantities(config)
    swing = other_side(stance)
    mf = config.sole(stance)
    j0f = base_frame_jacobian(config, config.sole_frame[stance])
    j0sw = base_frame_jacobian(config, config.sole_frame[swing])
    p0f = r0.T @ (mf.translation - p0)
    p0sw = r0.T @ (config.sole(swing).translation - p0)
    f_r0 = mf.rotation.T @ r0
    lever = p0sw if as_printed else p0sw - p0f
    t1 = np.eye(6)
    t1[:3, 3:] = -skew(f_r0 @ lever)
    t2 = np.zeros((6, 6))
    t2[:3, :3] = f_r0
    t2[3:, 3:] = f_r0
    f_jsw = -t1 @ t2 @ j0f + t2 @ j0sw
    rf2 = np.zeros((6, 6))
    rf2[:3, :3] = mf.rotation
    rf2[3:, 3:] = mf.rotation
    return rf2 @ f_jsw


def thesis_torso_angular_jacobian(config: Configuration, stance: str) -> np.ndarray:
    """J_0,ω from (3.16): ω_0 = -R_0 ⁰ω_f, so J_0,ω = -R_0 ⁰J_ω,f (3 x 12)."""
    r0, _ = _base_frame_quantities(config)
    j0f = base_frame_jacobian(config, config.sole_frame[stance])
    return -r0 @ j0f[3:]


# ---------------------------------------------------------------------- double support
def double_support_nullspace(config: Configuration, tol: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """Basis of the velocities that keep both feet fixed, from the floating-base constraint.

    Solves [J_l; J_r] v = 0 (12 x 18) by SVD. Returns ``(n_full, n_joints)``: an orthonormal basis
    (18 x k) of the admissible full velocities and its joint part (12 x k); k = 6 away from
    singular postures.
    """
    c = np.vstack([config.frame_jacobian(config.sole_frame[s]) for s in ("left", "right")])
    _, sv, vt = np.linalg.svd(c)
    rank = int(np.sum(sv > tol * max(1.0, sv[0])))
    n_full = vt[rank:].T
    return n_full, n_full[6:]
