"""The bundled MJCF against the thesis' Appendix A, written independently of sim.model_data.

The reference here is a URDF-style forward kinematics of the appendix' own joint origins
(xyz, rpy) and local-z axes, with the appendix' CoM offsets and inertias in their link frames; it
shares no code with the generator (which uses hand-derived world-aligned frames).
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from sim import model_data
from sim.robot import JOINT_NAMES, model_path

DEG = math.pi / 180.0
LEG = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")

# Appendix A.0.1, leg macro: joint origin xyz (with reflect) and rpy [rad], axis z for all.
APP_ORIGINS = [
    (lambda r: (0.0, -r * 0.075, -0.14353), (0.0, 0.0, 0.0)),
    (lambda r: (0.0, 0.0, 0.0), (0.0, 90 * DEG, 0.0)),
    (lambda r: (0.0, 0.0, 0.0), (-90 * DEG, 0.0, 0.0)),
    (lambda r: (0.300, 0.0, 0.0), (0.0, 0.0, 0.0)),
    (lambda r: (0.30, 0.0, 0.0), (0.0, 0.0, 0.0)),
    (lambda r: (0.0, 0.0, 0.0), (90 * DEG, 0.0, 0.0)),
]
SOLE_ORIGIN = ((0.117, 0.0, 0.0), (0.0, -90 * DEG, 0.0))
# Link masses, CoM (with reflect), inertia ixx iyy izz ixy ixz iyz, as printed.
APP_LINKS = [
    (1.02901, lambda r: (-0.02571, 0.0, 0.02557),
     (0.00132187534, 0.0018528617, 0.00084231334, 0.00000001514, 0.00040022268, 0.00000050713)),
    (0.69621, lambda r: (0.00057, -r * 0.00881, -0.01125),
     (0.0008416476, 0.00039794844, 0.00084196694, -0.00000268743, 0.00000667199, 0.00002668971)),
    (3.97852, lambda r: (0.14784, -0.01646, -r * 0.01793),
     (0.00507885174, 0.02850097402, 0.02632392239, -0.00034076421, -0.00225952731, 0.00003047874)),
    (2.86055, lambda r: (0.14618, -0.0022, -r * 0.02189),
     (0.00361006492, 0.02470649045, 0.02272322206, 0.00012218208, 0.00160208242, 0.00008129755)),
    (0.68213, lambda r: (-0.00028, 0.01119, -r * 0.00859),
     (0.00082035023, 0.00082074105, 0.00037614067, 0.00000048534, 0.00000226301, -0.00002892247)),
    (2.00843, lambda r: (0.06111, -r * 0.00336, -0.00497),
     (0.00366502559, 0.00532618026, 0.00353091463, 0.00020479295, 0.00112439297, 0.00012133755)),
]  # fmt: skip
APP_RANGES_DEG = [
    lambda r: (-37.5 + r * 7.5, 37.5 + r * 7.5),
    lambda r: (-22.5 - r * 7.5, 22.5 - r * 7.5),
    lambda r: (-100.0, 45.0),
    lambda r: (0.0, 150.0),
    lambda r: (-100.0, 45.0),
    lambda r: (-22.5 + r * 7.5, 22.5 + r * 7.5),
]
APP_EFFORT = (42.7, 64.0, 55.7, 138.3, 80.9, 64.0)
APP_VELOCITY = (2.35, 2.27, 3.64, 3.225, 2.44, 2.27)
REFLECT = {"left": -1.0, "right": 1.0}


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))  # fmt: skip
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def appendix_leg(side: str, q: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray]:
    """Base-frame poses (4x4) of the six links and of the sole frame, appendix chain at ``q``."""
    r = REFLECT[side]
    t = np.eye(4)
    links = []
    for (xyz, rpy), qi in zip(APP_ORIGINS, q, strict=True):
        step = np.eye(4)
        step[:3, :3] = rpy_matrix(*rpy) @ rot_z(qi)
        step[:3, 3] = xyz(r)
        t = t @ step
        links.append(t.copy())
    sole = np.eye(4)
    sole[:3, :3] = rpy_matrix(*SOLE_ORIGIN[1])
    sole[:3, 3] = SOLE_ORIGIN[0]
    return links, [lk[:3, :3] for lk in links], t @ sole


def mj_data_at(model: mujoco.MjModel, joints: dict[str, float]) -> mujoco.MjData:
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    data.qpos[0:7] = [0, 0, 0, 1, 0, 0, 0]  # base at the world origin, upright
    for name, value in joints.items():
        data.qpos[model.jnt_qposadr[model.joint(name).id]] = value
    mujoco.mj_kinematics(model, data)
    return data


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(model_path()))


def test_committed_model_matches_generator() -> None:
    text = model_data.MODEL_PATH.read_text()
    key = ET.fromstring(text).find("keyframe/key")
    assert key is not None and key.get("name") == "home"
    qpos = [float(v) for v in key.get("qpos", "").split()]
    ctrl = [float(v) for v in key.get("ctrl", "").split()]
    # Everything but the keyframe is byte-identical; the keyframe is recomputed numerically.
    assert text == model_data.mjcf_text(qpos, ctrl)
    np.testing.assert_allclose(qpos, model_data.solve_home(), atol=1e-12)
    # The fixed point is converged to 1e-4 rad (its tol); recomputing it lands within that.
    np.testing.assert_allclose(ctrl, model_data.solve_home_ctrl(qpos), atol=1e-4)


def test_model_path_is_the_package_file() -> None:
    assert model_path().resolve() == model_data.MODEL_PATH.resolve()


@pytest.mark.parametrize("side", ["left", "right"])
def test_kinematics_match_appendix_chain_at_random_angles(model: mujoco.MjModel, side: str) -> None:
    """Joint axes, link origins and sole frame follow the appendix chain, signs included."""
    rng = np.random.default_rng(3 if side == "left" else 4)
    for _ in range(5):
        q = rng.uniform(-1.0, 1.0, 6)
        data = mj_data_at(model, {f"{side}_{j}": v for j, v in zip(LEG, q, strict=True)})
        links, rots, sole = appendix_leg(side, q)
        for joint, t, rot in zip(LEG, links, rots, strict=True):
            body = data.body(f"{side}_{joint}_link")
            np.testing.assert_allclose(body.xpos, t[:3, 3], atol=1e-12)
            np.testing.assert_allclose(data.joint(f"{side}_{joint}").xaxis, rot[:, 2], atol=1e-12)
        site = data.site(f"{side}_sole_site")
        np.testing.assert_allclose(site.xpos, sole[:3, 3], atol=1e-12)
        np.testing.assert_allclose(site.xmat.reshape(3, 3), sole[:3, :3], atol=1e-12)


@pytest.mark.parametrize("side", ["left", "right"])
def test_inertials_match_appendix(model: mujoco.MjModel, side: str) -> None:
    """Masses and CoMs as the appendix (with reflect); inertia of the left leg as printed, the
    right leg's inertia the mirror image of the left (the appendix reuses the left products)."""
    rng = np.random.default_rng(5)
    q = rng.uniform(-1.0, 1.0, 6)
    data = mj_data_at(model, {f"{side}_{j}": v for j, v in zip(LEG, q, strict=True)})
    mirror_q = q * np.array([-1, -1, 1, 1, 1, -1])  # yaw and roll flip under y -> -y
    other = "right" if side == "left" else "left"
    links, _, _ = appendix_leg(side, q)
    links_left, _, _ = appendix_leg("left", q if side == "left" else mirror_q)
    mirror = np.diag([1.0, -1.0, 1.0])
    for k, joint in enumerate(LEG):
        mass, com_fn, (ixx, iyy, izz, ixy, ixz, iyz) = APP_LINKS[k]
        bid = model.body(f"{side}_{joint}_link").id
        assert model.body_mass[bid] == pytest.approx(mass, abs=1e-12)
        com_world = links[k][:3, :3] @ np.array(com_fn(REFLECT[side])) + links[k][:3, 3]
        np.testing.assert_allclose(data.xipos[bid], com_world, atol=1e-12)
        inertia_link = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        r_left = links_left[k][:3, :3]
        inertia_left_world = r_left @ inertia_link @ r_left.T
        expected = inertia_left_world if side == "left" else mirror @ inertia_left_world @ mirror
        ximat = data.ximat[bid].reshape(3, 3)
        got = ximat @ np.diag(model.body_inertia[bid]) @ ximat.T
        np.testing.assert_allclose(got, expected, atol=1e-12)
        assert other  # both sides are covered by the parametrisation


def test_ranges_efforts_velocities_match_appendix(model: mujoco.MjModel) -> None:
    root = ET.parse(model_path()).getroot()
    numerics = {n.get("name"): float(n.get("data", "nan")) for n in root.iter("numeric")}
    for side in ("left", "right"):
        for k, joint in enumerate(LEG):
            name = f"{side}_{joint}"
            lo, hi = APP_RANGES_DEG[k](REFLECT[side])
            np.testing.assert_allclose(model.joint(name).range, [lo * DEG, hi * DEG], atol=1e-9)
            act = model.actuator(name)
            np.testing.assert_allclose(act.ctrlrange, [lo * DEG, hi * DEG], atol=1e-9)
            np.testing.assert_allclose(act.forcerange, [-APP_EFFORT[k], APP_EFFORT[k]], atol=1e-12)
            assert act.gainprm[0] == 3000.0 and act.biasprm[1] == -3000.0  # kp of table A.1
            assert numerics[f"velocity_limit:{name}"] == APP_VELOCITY[k]
            jid = model.joint(name).id
            assert model.dof_damping[model.jnt_dofadr[jid]] == 10.0
            assert model.dof_armature[model.jnt_dofadr[jid]] == pytest.approx(0.1)


def test_left_right_mirror_symmetry(model: mujoco.MjModel) -> None:
    mirror = np.diag([1.0, -1.0, 1.0])
    for joint in (*LEG, "sole"):
        left = model.body(f"left_{joint}_link" if joint != "sole" else "left_sole")
        right = model.body(f"right_{joint}_link" if joint != "sole" else "right_sole")
        np.testing.assert_allclose(right.pos, mirror @ left.pos, atol=1e-15)
        np.testing.assert_allclose(right.ipos, mirror @ left.ipos, atol=1e-15)
        assert right.mass == left.mass
    for joint in LEG:
        lo, hi = model.joint(f"left_{joint}").range
        axis = model.joint(f"left_{joint}").axis
        flips = abs(axis[1]) < 0.5  # rotations about x or z change sign under y -> -y
        expected = (-hi, -lo) if flips else (lo, hi)
        np.testing.assert_allclose(model.joint(f"right_{joint}").range, expected, atol=1e-12)
        np.testing.assert_allclose(model.joint(f"right_{joint}").axis, axis, atol=0)


def test_zero_pose_feet_flat_and_forward(model: mujoco.MjModel) -> None:
    data = mj_data_at(model, {})
    for side, sign in (("left", 1.0), ("right", -1.0)):
        site = data.site(f"{side}_sole_site")
        np.testing.assert_allclose(site.xmat.reshape(3, 3), np.eye(3), atol=1e-15)
        np.testing.assert_allclose(site.xpos, [0, sign * 0.075, -(0.14353 + 0.6 + 0.117)], atol=1e-12)
        foot = data.geom(f"{side}_foot")
        size = model.geom(f"{side}_foot").size
        np.testing.assert_allclose(foot.xmat.reshape(3, 3), np.eye(3), atol=1e-15)
        assert size[0] == pytest.approx(0.105) and size[1] == pytest.approx(0.07)  # long along x
        # Sole plane decision: the box's bottom face is the sole frame's plane.
        assert foot.xpos[2] - size[2] == pytest.approx(site.xpos[2], abs=1e-12)
        # The appendix box centre: 0.025 m forward and 0.01 m outward of the ankle axis.
        np.testing.assert_allclose(foot.xpos[:2] - site.xpos[:2], [0.025, sign * 0.01], atol=1e-12)


def test_contact_parameters(model: mujoco.MjModel) -> None:
    for name in ("floor", "left_foot", "right_foot"):
        geom = model.geom(name)
        assert geom.friction[0] >= 0.5
        assert 0.0 < geom.solref[0] <= 0.02
    assert model.opt.timestep == 0.001


def test_home_pose_com_height_and_flat_soles(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    soles = []
    for side in ("left", "right"):
        site = data.site(f"{side}_sole_site")
        np.testing.assert_allclose(site.xmat.reshape(3, 3), np.eye(3), atol=1e-12)
        assert abs(site.xpos[2]) < 1e-9
        soles.append(site.xpos.copy())
    com = data.subtree_com[0]
    assert abs(com[2] - 0.59) < 1e-9
    np.testing.assert_allclose(com[:2], (soles[0][:2] + soles[1][:2]) / 2, atol=1e-9)
    assert soles[0][1] - soles[1][1] == pytest.approx(0.15, abs=1e-9)  # hip width
    assert 0.74 < data.qpos[2] < 0.76  # torso height about 0.75 m
    # Mass: 37 kg base + two legs of the appendix' link masses (+ 1 g soles).
    leg = sum(m for m, _, _ in APP_LINKS) + 0.001
    assert model.body_subtreemass[1] == pytest.approx(37.0 + 2 * leg, abs=1e-9)


def test_home_ctrl_holds_static_load(model: mujoco.MjModel) -> None:
    """With the keyframe's gravity-offset ctrl the robot settles at q_home; without, it sags."""
    key = model.key("home")
    q_home = key.qpos[7:]
    settled = {}
    for label, ctrl in (("offset", key.ctrl), ("plain", q_home)):
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, key.id)
        data.ctrl[:] = ctrl
        for _ in range(1000):
            mujoco.mj_step(model, data)
        settled[label] = data
    assert np.max(np.abs(settled["offset"].qpos[7:] - q_home)) < 2e-4
    assert np.max(np.abs(settled["plain"].qpos[7:] - q_home)) > 1e-2
    # Independent check of the offsets: at the settled state, the joint forces that MuJoCo's
    # inverse dynamics needs for rest (qvel = qacc = 0, contacts included) equal the servo
    # torques kp (ctrl - q); the base rows (no actuator) are then in balance.
    data = settled["offset"]
    data.qvel[:] = 0.0
    data.qacc[:] = 0.0
    mujoco.mj_inverse(model, data)
    servo = 3000.0 * (key.ctrl - data.qpos[7:])
    np.testing.assert_allclose(data.qfrc_inverse[6:], servo, atol=0.5)
    assert np.max(np.abs(data.qfrc_inverse[:6])) < 0.5
    knee = [JOINT_NAMES.index("left_knee"), JOINT_NAMES.index("right_knee")]
    assert np.all(servo[knee] < -30.0)  # gravity flexes the knees; the servos extend them


def test_generator_comment_says_where_values_come_from() -> None:
    text = model_data.MODEL_PATH.read_text()
    assert re.search(r"Appendix A", text) and "thesis" in text
