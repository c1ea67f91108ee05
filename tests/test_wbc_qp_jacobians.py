"""Stance-fixed Jacobians (3.19, 3.24-3.29, 4.7) against finite differences, MuJoCo and each other."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from sim.robot import legs_frames, load_mujoco, load_pinocchio
from sim.state import StateMap
from wbc_qp import (
    Configuration,
    StanceKinematics,
    double_support_nullspace,
    stance_fixed_configuration,
    stance_jacobians_nullspace,
    thesis_com_jacobian,
    thesis_swing_jacobian,
    thesis_torso_angular_jacobian,
)

MODEL = load_pinocchio()
MJ = load_mujoco()
SMAP = StateMap(MJ, MODEL)
H = 1e-6  # central-difference step [rad]


def random_configuration(rng: np.random.Generator) -> np.ndarray:
    """Joint angles inside 90 % of the ranges, random base position and orientation."""
    q = pin.neutral(MODEL)
    lo, hi = MODEL.lowerPositionLimit[7:], MODEL.upperPositionLimit[7:]
    mid, half = 0.5 * (lo + hi), 0.45 * (hi - lo)
    q[7:] = mid + half * rng.uniform(-1.0, 1.0, lo.shape)
    q[:3] = rng.normal(0.0, 0.3, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    return q


def stance_fixed_outputs(q_joints: np.ndarray, side: str, sole: pin.SE3, data: pin.Data):
    """CoM, swing sole position/rotation and base rotation with the ``side`` sole held at ``sole``."""
    q = stance_fixed_configuration(MODEL, q_joints, side, sole, data=data)
    pin.framesForwardKinematics(MODEL, data, q)
    com = pin.centerOfMass(MODEL, data, q).copy()
    swing = data.oMf[MODEL.getFrameId("right_sole" if side == "left" else "left_sole")]
    return (
        com,
        swing.translation.copy(),
        swing.rotation.copy(),
        data.oMf[MODEL.getFrameId("base")].rotation.copy(),
    )


def finite_difference_jacobians(q: np.ndarray, side: str) -> dict[str, np.ndarray]:
    """Central differences of the stance-fixed kinematics: CoM (3x12), swing (6x12), torso (3x12)."""
    data = MODEL.createData()
    pin.framesForwardKinematics(MODEL, data, q)
    sole = data.oMf[MODEL.getFrameId(f"{side}_sole")].copy()
    out = {"com": np.zeros((3, 12)), "swing": np.zeros((6, 12)), "torso": np.zeros((3, 12))}
    for i in range(12):
        dq = np.zeros(12)
        dq[i] = H
        cp, pp, rp, bp = stance_fixed_outputs(q[7:] + dq, side, sole, data)
        cm, pm, rm, bm = stance_fixed_outputs(q[7:] - dq, side, sole, data)
        out["com"][:, i] = (cp - cm) / (2 * H)
        out["swing"][:3, i] = (pp - pm) / (2 * H)
        out["swing"][3:, i] = pin.log3(rp @ rm.T) / (2 * H)  # world angular velocity
        out["torso"][:, i] = pin.log3(bp @ bm.T) / (2 * H)
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("side", ["left", "right"])
def test_stance_jacobians_match_finite_differences(seed: int, side: str) -> None:
    q = random_configuration(np.random.default_rng(seed))
    cfg = Configuration(MODEL, q=q, **legs_frames())
    jac = StanceKinematics(cfg).compute(side)
    fd = finite_difference_jacobians(q, side)
    assert np.abs(jac.com - fd["com"]).max() <= 1e-6
    assert np.abs(jac.foot - fd["swing"]).max() <= 1e-6
    assert np.abs(jac.torso_angular - fd["torso"]).max() <= 1e-6
    assert np.abs(jac.stacked[0:3] - jac.com).max() == 0.0


@pytest.mark.parametrize("seed", [3, 4])
@pytest.mark.parametrize("side", ["left", "right"])
def test_three_derivations_agree(seed: int, side: str) -> None:
    """Closed form == floating-base null-space elimination == thesis (3.19), corrected (3.28), (3.16)."""
    cfg = Configuration(MODEL, q=random_configuration(np.random.default_rng(seed)), **legs_frames())
    fast = StanceKinematics(cfg).compute(side)
    generic = stance_jacobians_nullspace(cfg, side)
    assert np.abs(fast.stacked - generic.stacked).max() <= 1e-12
    assert np.abs(thesis_com_jacobian(cfg, side) - fast.com).max() <= 1e-12
    assert np.abs(thesis_swing_jacobian(cfg, side) - fast.foot).max() <= 1e-12
    assert np.abs(thesis_torso_angular_jacobian(cfg, side) - fast.torso_angular).max() <= 1e-12


def test_printed_swing_jacobian_is_off_by_the_foot_lever_arm() -> None:
    """(3.27) drops ᶠR_0(⁰ω_f x ⁰P_f): the printed (3.28) differs from finite differences."""
    q = random_configuration(np.random.default_rng(5))
    cfg = Configuration(MODEL, q=q, **legs_frames())
    fd = finite_difference_jacobians(q, "left")
    printed = thesis_swing_jacobian(cfg, "left", as_printed=True)
    err = np.abs(printed - fd["swing"])
    assert err[:3].max() > 0.1  # linear rows: wrong by [R_f ⁰P_f]x ⁰J_ω,f, tenths of m/rad
    assert err[3:].max() <= 1e-6  # angular rows unaffected


@pytest.mark.parametrize("seed", [6, 7])
def test_com_jacobian_against_mujoco_subtree_com(seed: int) -> None:
    """J_c from MuJoCo's mj_jacSubtreeCom and mj_jacBody, eliminated through the stance sole."""
    q = random_configuration(np.random.default_rng(seed))
    cfg = Configuration(MODEL, q=q, **legs_frames())
    d = mujoco.MjData(MJ)
    d.qpos[:] = SMAP.q_to_mujoco(q)
    mujoco.mj_forward(MJ, d)
    base = mujoco.mj_name2id(MJ, mujoco.mjtObj.mjOBJ_BODY, "base")
    sole = mujoco.mj_name2id(MJ, mujoco.mjtObj.mjOBJ_BODY, "left_sole")
    jc = np.zeros((3, MJ.nv))
    mujoco.mj_jacSubtreeCom(MJ, d, jc, base)
    jp, jr = np.zeros((3, MJ.nv)), np.zeros((3, MJ.nv))
    mujoco.mj_jacBody(MJ, d, jp, jr, sole)
    jf = np.vstack([jp, jr])
    # MuJoCo dof order of the 12 joints, matched by name
    dof = [MJ.jnt_dofadr[mujoco.mj_name2id(MJ, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in cfg.joint_names]
    j_mj = jc[:, dof] - jc[:, :6] @ np.linalg.solve(jf[:, :6], jf[:, dof])
    assert np.abs(d.subtree_com[base] - cfg.com).max() <= 1e-9
    assert np.abs(j_mj - StanceKinematics(cfg).compute("left").com).max() <= 1e-6


def test_double_support_nullspace_agrees_with_stance_elimination() -> None:
    """Both feet fixed: the floating-base null space equals the null space of the held foot's J_sw."""
    q = random_configuration(np.random.default_rng(8))
    cfg = Configuration(MODEL, q=q, **legs_frames())
    n_full, n_joints = double_support_nullspace(cfg)
    assert n_full.shape == (18, 6)
    for base in ("left", "right"):
        jac = StanceKinematics(cfg).compute(base)
        # the joint velocities that hold both feet make the other foot's stance-fixed velocity zero
        assert np.abs(jac.foot @ n_joints).max() <= 1e-10
        # and the task Jacobians over that space agree with the full floating-base ones
        assert np.abs(jac.com @ n_joints - cfg.com_jacobian @ n_full).max() <= 1e-10
        torso_full = np.zeros((3, 18))
        torso_full[:, 3:6] = cfg.base_rotation
        assert np.abs(jac.torso_angular @ n_joints - torso_full @ n_full).max() <= 1e-10
    # the held foot's 6 x 12 Jacobian has exactly a 6-dimensional null space, spanned by n_joints
    jr = StanceKinematics(cfg).compute("left").foot
    _, sv, vt = np.linalg.svd(jr)
    null = vt[6:].T
    assert sv[-1] > 1e-6
    proj = null @ null.T
    assert np.abs(proj @ n_joints - n_joints).max() <= 1e-9
