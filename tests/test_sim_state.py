"""State mapping MuJoCo <-> Pinocchio: round trips, and frame velocities computed by both."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from test_sim_robot import random_qpos

from sim import robot
from sim.state import ModelMismatchError, StateMap, StateShapeError


def swapped_leg_model() -> mujoco.MjModel:
    """The bundled MJCF with the right leg written before the left and the actuators reversed,
    so that MuJoCo's joint and actuator orders differ from Pinocchio's (built from the original)."""
    root = ET.parse(robot.model_path()).getroot()
    base = root.find("worldbody/body")
    assert base is not None
    left = base.find("body[@name='left_hip_yaw_link']")
    assert left is not None
    base.remove(left)
    base.append(left)
    act = root.find("actuator")
    assert act is not None
    children = list(act)
    for c in children:
        act.remove(c)
    for c in reversed(children):
        act.append(c)
    key = root.find("keyframe")
    assert key is not None
    root.remove(key)  # its qpos/ctrl order no longer fits
    return mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))


@pytest.fixture(scope="module")
def pm() -> pin.Model:
    return robot.load_pinocchio()


@pytest.fixture(scope="module", params=["bundled", "swapped"])
def mj(request: pytest.FixtureRequest) -> mujoco.MjModel:
    return robot.load_mujoco() if request.param == "bundled" else swapped_leg_model()


def random_state(mj: mujoco.MjModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    return random_qpos(mj, rng), rng.normal(scale=1.5, size=mj.nv)


def test_swapped_model_really_orders_differently(pm: pin.Model) -> None:
    mj = swapped_leg_model()
    assert mj.joint(1).name == "right_hip_yaw" and pm.names[2] == "left_hip_yaw"
    smap = StateMap(mj, pm)
    assert not np.array_equal(smap.mj_joint_qpos, smap.pin_joint_q)


def test_round_trips_exact(mj: mujoco.MjModel, pm: pin.Model) -> None:
    smap = StateMap(mj, pm)
    rng = np.random.default_rng(21)
    for _ in range(10):
        qpos, qvel = random_state(mj, rng)
        q, v = smap.to_pinocchio(qpos, qvel)
        qpos2, qvel2 = smap.to_mujoco(q, v)
        np.testing.assert_allclose(qpos2, qpos, atol=1e-15)
        np.testing.assert_allclose(qvel2, qvel, atol=1e-14)
        np.testing.assert_allclose(smap.velocity_map(qpos) @ qvel, v, atol=1e-14)
        # Quaternion convention: Pinocchio's (x, y, z, w) is MuJoCo's (w, x, y, z) reordered.
        np.testing.assert_array_equal(q[3:7], qpos[[4, 5, 6, 3]])
        joints = smap.joints_from_mujoco_qpos(qpos)
        np.testing.assert_array_equal(joints, q[smap.pin_joint_q])
        ctrl = smap.ctrl_from_joints(joints)
        for a in range(mj.nu):
            jname = mj.joint(mj.actuator_trnid[a, 0]).name
            assert ctrl[a] == qpos[mj.jnt_qposadr[mj.joint(jname).id]]
        np.testing.assert_array_equal(smap.joints_from_ctrl(ctrl), joints)


def test_frame_velocities_agree(mj: mujoco.MjModel, pm: pin.Model) -> None:
    """Every body's and both soles' 6D velocity, MuJoCo (mj_objectVelocity) vs Pinocchio."""
    smap = StateMap(mj, pm)
    pd = pm.createData()
    data = mujoco.MjData(mj)
    rng = np.random.default_rng(22)
    out = np.zeros(6)
    for _ in range(10):
        qpos, qvel = random_state(mj, rng)
        data.qpos[:] = qpos
        data.qvel[:] = qvel
        mujoco.mj_forward(mj, data)
        q, v = smap.read(data)
        pin.forwardKinematics(pm, pd, q, v)
        pin.updateFramePlacements(pm, pd)
        targets = [(mujoco.mjtObj.mjOBJ_XBODY, mj.body(b).name, pin.BODY) for b in range(1, mj.nbody)]
        targets += [(mujoco.mjtObj.mjOBJ_SITE, s, pin.OP_FRAME) for s in robot.SOLE_SITES]
        for obj, name, ftype in targets:
            fid = pm.getFrameId(name, ftype)
            oid = mujoco.mj_name2id(mj, obj, name)
            for local, ref in ((1, pin.LOCAL), (0, pin.LOCAL_WORLD_ALIGNED)):
                mujoco.mj_objectVelocity(mj, data, obj, oid, out, local)
                vel = pin.getFrameVelocity(pm, pd, fid, ref)
                np.testing.assert_allclose(out[3:], vel.linear, atol=1e-9)
                np.testing.assert_allclose(out[:3], vel.angular, atol=1e-9)


def test_generalized_gravity_maps_to_mujoco(mj: mujoco.MjModel, pm: pin.Model) -> None:
    smap = StateMap(mj, pm)
    pd = pm.createData()
    data = mujoco.MjData(mj)
    rng = np.random.default_rng(23)
    for _ in range(5):
        qpos, _ = random_state(mj, rng)
        data.qpos[:] = qpos
        data.qvel[:] = 0.0
        mujoco.mj_forward(mj, data)
        g_pin = pin.computeGeneralizedGravity(pm, pd, smap.q_to_pinocchio(qpos))
        np.testing.assert_allclose(smap.force_to_mujoco(qpos, g_pin), data.qfrc_bias, atol=1e-9)


def test_write_sets_mujoco_state(pm: pin.Model) -> None:
    mj = robot.load_mujoco()
    smap = StateMap(mj, pm)
    data = mujoco.MjData(mj)
    q = pin.randomConfiguration(pm, -np.ones(pm.nq), np.ones(pm.nq))
    v = np.arange(pm.nv, dtype=float) / 10
    smap.write(data, q, v)
    q2, v2 = smap.read(data)
    np.testing.assert_allclose(q2, q, atol=1e-15)
    np.testing.assert_allclose(v2, v, atol=1e-14)


def test_bad_inputs_raise_typed_errors(pm: pin.Model) -> None:
    mj = robot.load_mujoco()
    smap = StateMap(mj, pm)
    qpos = mj.key("home").qpos.copy()
    with pytest.raises(StateShapeError, match=r"qpos: expected shape \(19,\)"):
        smap.q_to_pinocchio(qpos[:-1])
    with pytest.raises(StateShapeError, match=r"qvel: expected shape \(18,\)"):
        smap.v_to_pinocchio(qpos, np.zeros(17))
    bad = qpos.copy()
    bad[3] = 2.0
    with pytest.raises(StateShapeError, match="quaternion norm"):
        smap.q_to_pinocchio(bad)
    with pytest.raises(StateShapeError, match="quat_tol"):
        StateMap(mj, pm, quat_tol=0.0)
    with pytest.raises(StateShapeError, match=r"joints: expected shape \(12,\)"):
        smap.ctrl_from_joints(np.zeros(11))
    assert issubclass(StateShapeError, ValueError) and issubclass(ModelMismatchError, ValueError)


def test_mismatched_models_rejected(pm: pin.Model, tmp_path: Path) -> None:
    root = ET.parse(robot.model_path()).getroot()
    joint = root.find(".//joint[@name='left_knee']")
    assert joint is not None
    joint.set("name", "left_knee_renamed")
    for el in root.iter():
        if el.get("joint") == "left_knee":
            el.set("joint", "left_knee_renamed")
    for el in root.iter("numeric"):
        if el.get("name") == "velocity_limit:left_knee":
            el.set("name", "velocity_limit:left_knee_renamed")
    root.remove(root.find("keyframe"))
    other = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    with pytest.raises(ModelMismatchError, match="left_knee"):
        StateMap(other, pm)
