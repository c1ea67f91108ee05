"""Robot descriptions: MuJoCo (sim.robots.build_mujoco) and Pinocchio (build_pinocchio) built from
the same description agree, for the bundled legs and for Talos (example-robot-data).

References: Pinocchio's CRBA / CoM / frame placements against MuJoCo's at seeded random joint
angles; Talos' published numbers (issue 9); for the bundled legs, today's legs.xml model.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from sim import robot as legs_robot
from sim.robots import build_mujoco, get_robot
from sim.state import StateMap
from wbc_qp.robot import RobotDescription

ROBOT_NAMES = ("legs", "talos")


@pytest.fixture(scope="session")
def built() -> dict[str, tuple[RobotDescription, mujoco.MjModel, pin.Model]]:
    out = {}
    for name in ROBOT_NAMES:
        desc = get_robot(name)
        pm = desc.build_pinocchio()
        out[name] = (desc, build_mujoco(desc, pm), pm)
    return out


def random_qpos(mj: mujoco.MjModel, rng: np.random.Generator) -> np.ndarray:
    qpos = np.empty(mj.nq)
    qpos[0:3] = rng.uniform(-1.0, 1.0, 3)
    quat = rng.normal(size=4)
    qpos[3:7] = quat / np.linalg.norm(quat)
    for j in range(1, mj.njnt):
        lo, hi = mj.jnt_range[j]
        qpos[mj.jnt_qposadr[j]] = rng.uniform(lo, hi)
    return qpos


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_mujoco_names_the_plant_relies_on(built: dict, name: str) -> None:
    desc, mj, _ = built[name]
    free = [j for j in range(mj.njnt) if mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    assert len(free) == 1 and mj.body(mj.jnt_bodyid[free[0]]).name == desc.base_frame
    assert mj.geom("floor").type == mujoco.mjtGeom.mjGEOM_PLANE
    assert [mj.actuator(a).name for a in range(mj.nu)] == list(desc.joint_names)
    for a, joint in enumerate(desc.joint_names):
        assert mj.joint(mj.actuator_trnid[a, 0]).name == joint
        assert mj.actuator_gainprm[a, 0] == desc.servo_kp[joint] == -mj.actuator_biasprm[a, 1]
        np.testing.assert_allclose(
            mj.actuator_forcerange[a], [-desc.effort_limits[joint], desc.effort_limits[joint]]
        )
        dof = mj.jnt_dofadr[mj.joint(joint).id]
        assert mj.dof_damping[dof] == desc.joint_damping[joint]
        assert mj.dof_armature[dof] == pytest.approx(desc.armature[joint])
    names = [mj.sensor(s).name for s in range(mj.nsensor)]
    assert names == ["left_ft_force", "left_ft_torque", "right_ft_force", "right_ft_torque",
                     "imu_quat", "imu_gyro", "imu_acc"]  # fmt: skip
    assert mj.site(int(mj.sensor("imu_quat").objid[0])).name == "imu"
    assert mj.body(int(mj.site("imu").bodyid[0])).name == desc.base_frame
    # Locked joints are gone: only the free joint and the 12 leg joints remain.
    assert mj.njnt == 13 and mj.nv == 18


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_foot_boxes_lie_on_the_sole_and_span_the_rectangles(built: dict, name: str) -> None:
    desc, mj, _ = built[name]
    data = mujoco.MjData(mj)
    mujoco.mj_resetDataKeyframe(mj, data, mj.key("home").id)
    mujoco.mj_forward(mj, data)
    for side in ("left", "right"):
        site = data.site(f"{side}_sole_site")
        rot = site.xmat.reshape(3, 3)
        # Home: sole frames level, bottom face in the floor plane (z = 0 within 0.2 mm).
        np.testing.assert_allclose(rot[:, 2], [0, 0, 1], atol=1e-9)
        assert abs(site.xpos[2]) < 2e-4
        geom = data.geom(f"{side}_foot")
        assert mj.geom(f"{side}_foot").bodyid == mj.site(f"{side}_sole_site").bodyid
        np.testing.assert_allclose(geom.xmat.reshape(3, 3), rot, atol=1e-12)
        half = mj.geom(f"{side}_foot").size
        corners_local = (geom.xpos - site.xpos) @ rot
        rect = desc.feet[side]
        np.testing.assert_allclose(corners_local[:2] - half[:2], [rect.x_min, rect.y_min], atol=1e-12)
        np.testing.assert_allclose(corners_local[:2] + half[:2], [rect.x_max, rect.y_max], atol=1e-12)
        assert corners_local[2] - half[2] == pytest.approx(0.0, abs=1e-12)  # bottom face = sole plane


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_mass_com_soles_and_mass_matrix_agree(built: dict, name: str) -> None:
    desc, mj, pm = built[name]
    smap = StateMap(mj, pm)
    pd = pm.createData()
    data = mujoco.MjData(mj)
    assert pin.computeTotalMass(pm) == pytest.approx(float(np.sum(mj.body_mass)), abs=1e-9)
    rng = np.random.default_rng(29)
    mass_matrix = np.zeros((mj.nv, mj.nv))
    frames = desc.pin_sole_frames
    for _ in range(10):
        qpos = random_qpos(mj, rng)
        data.qpos[:] = qpos
        mujoco.mj_forward(mj, data)
        q = smap.q_to_pinocchio(qpos)
        pin.framesForwardKinematics(pm, pd, q)
        np.testing.assert_allclose(pin.centerOfMass(pm, pd, q), data.subtree_com[0], atol=1e-9)
        for side in ("left", "right"):
            frame = pd.oMf[pm.getFrameId(frames[side])]
            site = data.site(f"{side}_sole_site")
            np.testing.assert_allclose(frame.translation, site.xpos, atol=1e-9)
            np.testing.assert_allclose(frame.rotation, site.xmat.reshape(3, 3), atol=1e-9)
        base = pd.oMf[pm.getFrameId(desc.base_frame)]
        np.testing.assert_allclose(base.translation, data.body(desc.base_frame).xpos, atol=1e-9)
        mujoco.mj_fullM(mj, data, mass_matrix)
        m_pin = pin.crba(pm, pd, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        t = smap.velocity_map(qpos)
        np.testing.assert_allclose(mass_matrix, t.T @ m_pin @ t, atol=1e-9)


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_home_key_is_the_home_configuration(built: dict, name: str) -> None:
    desc, mj, pm = built[name]
    q = desc.home_configuration(pm)
    np.testing.assert_allclose(mj.key("home").qpos, StateMap(mj, pm).q_to_mujoco(q), atol=1e-15)
    data = mujoco.MjData(mj)
    mujoco.mj_resetDataKeyframe(mj, data, mj.key("home").id)
    mujoco.mj_forward(mj, data)
    left, right = data.site("left_sole_site").xpos, data.site("right_sole_site").xpos
    np.testing.assert_allclose((left + right) / 2, 0.0, atol=1e-12)
    assert np.linalg.norm(left - right) == pytest.approx(desc.sole_spacing, abs=1e-6)
    assert data.subtree_com[0][2] == pytest.approx(desc.com_height, abs=1e-12)
    assert data.body(desc.base_frame).xpos[2] == pytest.approx(desc.base_height, abs=1e-12)


def test_talos_published_numbers(built: dict) -> None:
    desc, mj, _ = built["talos"]
    assert desc.mass == pytest.approx(90.27, abs=0.005)
    assert float(np.sum(mj.body_mass)) == pytest.approx(90.27, abs=0.005)
    assert desc.com_height == pytest.approx(0.877, abs=0.0005)
    assert desc.sole_spacing == pytest.approx(0.17, abs=1e-3)
    # URDF: the hip pitch joint (leg_*_3) is at the hip yaw origin, 0.38 + 0.325 + 0.107 above the sole.
    assert desc.leg_length == pytest.approx(0.38 + 0.325 + 0.107, abs=1e-12)
    # leg_left_1_joint: lower -0.349, upper 1.571 about +z; the right leg's range is its mirror.
    assert desc.hip_yaw_range["left"] == pytest.approx((-0.349065850399, 1.57079632679))
    assert desc.hip_yaw_range["right"] == pytest.approx((-1.57079632679, 0.349065850399))
    # Locked at the SRDF half_sitting: e.g. the torso pitch and the elbows.
    assert desc.locked["torso_2_joint"] == 0.006761
    assert desc.locked["arm_left_4_joint"] == -0.525366
    assert desc.home["leg_left_4_joint"] == 0.859395
    assert len(desc.locked) == 32 - 12


def test_talos_stands_three_seconds_under_the_servos(built: dict) -> None:
    desc, mj, _ = built["talos"]
    data = mujoco.MjData(mj)
    mujoco.mj_resetDataKeyframe(mj, data, mj.key("home").id)
    mujoco.mj_forward(mj, data)
    base0 = data.body(desc.base_frame).xpos.copy()
    com0 = data.subtree_com[0].copy()
    feet = {mj.geom("left_foot").id, mj.geom("right_foot").id}
    floor = mj.geom("floor").id
    steps = round(3.0 / mj.opt.timestep)
    for _ in range(steps):
        mujoco.mj_step(mj, data)
        for c in data.contact[: data.ncon]:
            pair = {int(c.geom1), int(c.geom2)}
            assert floor not in pair or pair - {floor} <= feet, "a non-foot geom touches the floor"
    base_drop = base0[2] - data.body(desc.base_frame).xpos[2]
    com_drift = np.linalg.norm(data.subtree_com[0][:2] - com0[:2])
    assert abs(base_drop) < 2e-3  # [m]
    assert com_drift < 3e-3  # [m]
    assert np.max(np.abs(data.qvel)) < 0.05  # at rest after 3 s
    # Each foot carries part of the weight; together the whole weight (F/T sensors at the soles).
    fz = [abs(data.sensor(f"{s}_ft_force").data[2]) for s in ("left", "right")]
    assert min(fz) > 0.3 * desc.mass * 9.81
    assert sum(fz) == pytest.approx(desc.mass * 9.81, rel=0.01)


def test_bundled_legs_reproduce_legs_xml(built: dict) -> None:
    """The legs description's plant is today's model: masses, inertias, joints, key, sites, sensors."""
    _, new, pm = built["legs"]
    old = legs_robot.load_mujoco()
    for attr in ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_pos", "body_quat",
                 "jnt_range", "jnt_axis", "dof_damping", "dof_armature", "site_pos", "site_quat",
                 "geom_size", "geom_pos", "geom_friction", "geom_solref", "actuator_gainprm",
                 "actuator_biasprm", "actuator_forcerange", "actuator_ctrlrange"):  # fmt: skip
        np.testing.assert_allclose(getattr(new, attr), getattr(old, attr), atol=1e-15, err_msg=attr)
    assert [new.joint(j).name for j in range(new.njnt)] == [old.joint(j).name for j in range(old.njnt)]
    assert [new.site(s).name for s in range(new.nsite)] == [old.site(s).name for s in range(old.nsite)]
    assert [new.geom(g).name for g in range(new.ngeom)] == [old.geom(g).name for g in range(old.ngeom)]
    # Today's four F/T sensors first and unchanged; the IMU sensors are new, after them.
    assert old.nsensor == 4 and new.nsensor == 7
    for s in range(4):
        assert new.sensor(s).name == old.sensor(s).name and new.sensor_objid[s] == old.sensor_objid[s]
        assert new.sensor_type[s] == old.sensor_type[s]
    np.testing.assert_allclose(new.key("home").qpos, old.key("home").qpos, atol=1e-9)
    # Same fixed point on the same model: the gravity offsets agree far below its 1e-4 rad tol.
    np.testing.assert_allclose(new.key("home").ctrl, old.key("home").ctrl, atol=1e-6)
    assert new.opt.timestep == old.opt.timestep and new.opt.integrator == old.opt.integrator
    # Pinocchio: the reduced model of the description is load_pinocchio()'s.
    ref = legs_robot.load_pinocchio()
    assert list(pm.names) == list(ref.names)
    for attr in ("effortLimit", "velocityLimit", "armature", "lowerPositionLimit", "upperPositionLimit"):
        np.testing.assert_allclose(getattr(pm, attr)[6:], getattr(ref, attr)[6:], err_msg=attr)
    q = ref.referenceConfigurations["home"]
    np.testing.assert_allclose(get_robot("legs").home_configuration(pm), q, atol=1e-9)
