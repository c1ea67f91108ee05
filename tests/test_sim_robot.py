"""MuJoCo and Pinocchio load the same file and agree on mass, CoM, frames and the mass matrix."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import sim
from sim import robot
from sim.state import StateMap


@pytest.fixture(scope="module")
def models() -> tuple[mujoco.MjModel, pin.Model, StateMap]:
    mj = robot.load_mujoco()
    pm = robot.load_pinocchio()
    return mj, pm, StateMap(mj, pm)


def random_qpos(mj: mujoco.MjModel, rng: np.random.Generator) -> np.ndarray:
    qpos = np.empty(mj.nq)
    qpos[0:3] = rng.uniform(-1.0, 1.0, 3)
    quat = rng.normal(size=4)
    qpos[3:7] = quat / np.linalg.norm(quat)
    for j in range(1, mj.njnt):
        lo, hi = mj.jnt_range[j]
        qpos[mj.jnt_qposadr[j]] = rng.uniform(lo, hi)
    return qpos


def test_loads_the_installed_package_file() -> None:
    path = robot.model_path()
    assert path.is_file()
    assert path.parent == Path(sim.__file__).resolve().parent / "models"


def test_missing_file_raises_typed_error(tmp_path: Path) -> None:
    with pytest.raises(robot.ModelFileError, match="path"):
        robot.load_mujoco(tmp_path / "nope.xml")
    with pytest.raises(robot.ModelFileError, match="path"):
        robot.load_pinocchio(tmp_path / "nope.xml")


def test_total_mass(models: tuple[mujoco.MjModel, pin.Model, StateMap]) -> None:
    mj, pm, _ = models
    assert pin.computeTotalMass(pm) == pytest.approx(float(np.sum(mj.body_mass)), abs=1e-9)
    # Independent sum: 37 kg base and the appendix link masses, twice.
    links = 1.02901 + 0.69621 + 3.97852 + 2.86055 + 0.68213 + 2.00843 + 0.001
    assert pin.computeTotalMass(pm) == pytest.approx(37.0 + 2 * links, abs=1e-9)


def test_com_frames_and_mass_matrix_agree(models: tuple[mujoco.MjModel, pin.Model, StateMap]) -> None:
    mj, pm, smap = models
    pd = pm.createData()
    data = mujoco.MjData(mj)
    rng = np.random.default_rng(11)
    mass_matrix = np.zeros((mj.nv, mj.nv))
    for _ in range(20):
        qpos = random_qpos(mj, rng)
        data.qpos[:] = qpos
        data.qvel[:] = 0.0
        mujoco.mj_forward(mj, data)
        q = smap.q_to_pinocchio(qpos)
        pin.forwardKinematics(pm, pd, q)
        pin.updateFramePlacements(pm, pd)
        com = pin.centerOfMass(pm, pd, q)
        np.testing.assert_allclose(com, data.subtree_com[0], atol=1e-9)
        for b in range(1, mj.nbody):
            frame = pd.oMf[pm.getFrameId(mj.body(b).name, pin.BODY)]
            np.testing.assert_allclose(frame.translation, data.xpos[b], atol=1e-9)
            np.testing.assert_allclose(frame.rotation, data.xmat[b].reshape(3, 3), atol=1e-9)
        for site in robot.SOLE_SITES:
            frame = pd.oMf[pm.getFrameId(site)]
            np.testing.assert_allclose(frame.translation, data.site(site).xpos, atol=1e-9)
            np.testing.assert_allclose(frame.rotation, data.site(site).xmat.reshape(3, 3), atol=1e-9)
        # Joint-space inertia: both include the 0.1 kg m^2 armature; MuJoCo's is in its own
        # velocity coordinates, so compare M_mj = T^T M_pin T (v_pin = T qvel).
        mujoco.mj_fullM(mj, data, mass_matrix)
        m_pin = pin.crba(pm, pd, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        t = smap.velocity_map(qpos)
        np.testing.assert_allclose(mass_matrix, t.T @ m_pin @ t, atol=1e-9)


def test_armature_is_in_both_mass_matrices(models: tuple[mujoco.MjModel, pin.Model, StateMap]) -> None:
    _, pm, _ = models
    np.testing.assert_allclose(pm.armature[6:], 0.1)
    q = pin.neutral(pm)
    without = pm.copy()
    without.armature[:] = 0.0
    delta = pin.crba(pm, pm.createData(), q) - pin.crba(without, without.createData(), q)
    np.testing.assert_allclose(np.diag(delta)[6:], 0.1, atol=1e-12)


def test_pinocchio_limits_from_the_file(models: tuple[mujoco.MjModel, pin.Model, StateMap]) -> None:
    mj, pm, _ = models
    vel = robot.velocity_limits()
    for name in robot.JOINT_NAMES:
        idx_v = pm.joints[pm.getJointId(name)].idx_v
        idx_q = pm.joints[pm.getJointId(name)].idx_q
        assert pm.effortLimit[idx_v] == pytest.approx(mj.actuator(name).forcerange[1])
        assert pm.velocityLimit[idx_v] == vel[name]
        np.testing.assert_allclose(
            [pm.lowerPositionLimit[idx_q], pm.upperPositionLimit[idx_q]], mj.joint(name).range
        )
    np.testing.assert_allclose(robot.velocity_limit_vector(pm), pm.velocityLimit[6:])
    home = pm.referenceConfigurations["home"]
    np.testing.assert_allclose(home, StateMap(mj, pm).q_to_pinocchio(mj.key("home").qpos), atol=1e-15)
