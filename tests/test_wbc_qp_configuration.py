"""Configuration: validated kinematics at a measured state; stance-fixed configurations."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from sim.robot import legs_frames, load_mujoco, load_pinocchio, velocity_limit_vector
from sim.state import StateMap
from wbc_qp import (
    Configuration,
    WbcInputError,
    WholeBodyController,
    other_side,
    parse_support,
    stance_fixed_configuration,
)

MODEL = load_pinocchio()
MJ = load_mujoco()
Q_HOME = StateMap(MJ, MODEL).q_to_pinocchio(MJ.key("home").qpos)


def test_home_kinematics_match_mujoco() -> None:
    cfg = Configuration(MODEL, q=Q_HOME, **legs_frames())
    d = mujoco.MjData(MJ)
    d.qpos[:] = MJ.key("home").qpos
    mujoco.mj_forward(MJ, d)
    for side in ("left", "right"):
        body = mujoco.mj_name2id(MJ, mujoco.mjtObj.mjOBJ_BODY, f"{side}_sole")
        assert np.abs(cfg.sole_position[side] - d.xpos[body]).max() <= 1e-12
        assert np.abs(cfg.sole_rotation[side] - d.xmat[body].reshape(3, 3)).max() <= 1e-12
    base = mujoco.mj_name2id(MJ, mujoco.mjtObj.mjOBJ_BODY, "base")
    assert np.abs(cfg.com - d.subtree_com[base]).max() <= 1e-12
    assert abs(cfg.total_mass - float(np.sum(MJ.body_mass))) <= 1e-9
    # leg joint indices: left then right, in the joint-velocity order
    assert list(cfg.leg_indices["left"]) == list(range(6))
    assert list(cfg.leg_indices["right"]) == list(range(6, 12))
    assert cfg.joint_names[3] == "left_knee"


@pytest.mark.parametrize("side", ["left", "right"])
def test_stance_fixed_configuration_holds_the_sole(side: str) -> None:
    rng = np.random.default_rng(0)
    sole = pin.SE3(pin.exp3(rng.normal(0, 0.2, 3)), rng.normal(0, 0.1, 3))
    q_joints = Q_HOME[7:] + rng.uniform(-0.3, 0.3, 12)
    q = stance_fixed_configuration(MODEL, q_joints, side, sole)
    d = MODEL.createData()
    pin.framesForwardKinematics(MODEL, d, q)
    m = d.oMf[MODEL.getFrameId(f"{side}_sole")]
    assert np.abs(m.translation - sole.translation).max() <= 1e-12
    assert np.abs(m.rotation - sole.rotation).max() <= 1e-12
    assert np.array_equal(q[7:], q_joints)


def test_bad_inputs_raise_typed_errors() -> None:
    cfg = Configuration(MODEL, q=Q_HOME, **legs_frames())
    with pytest.raises(WbcInputError, match=r"q must have shape \(19,\)"):
        cfg.update(Q_HOME[:18])
    bad = Q_HOME.copy()
    bad[8] = np.nan
    with pytest.raises(WbcInputError, match="finite"):
        cfg.update(bad)
    bad = Q_HOME.copy()
    bad[3:7] *= 1.1
    with pytest.raises(WbcInputError, match="unit norm"):
        cfg.update(bad)
    with pytest.raises(WbcInputError, match="support must be one of"):
        parse_support("both")
    with pytest.raises(WbcInputError, match="side must be"):
        other_side("middle")
    with pytest.raises(WbcInputError, match="sole_frames"):
        Configuration(MODEL, sole_frames={"left": "left_sole", "right": "nope"}, base_frame="base")
    with pytest.raises(WbcInputError, match="sole_frames must map 'left' and 'right'"):
        Configuration(MODEL, None, "base")  # type: ignore[arg-type]
    with pytest.raises(WbcInputError, match="base_frame must be a frame name"):
        Configuration(MODEL, {"left": "left_sole", "right": "right_sole"}, None)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="sole_frames"):
        WholeBodyController(MODEL, velocity_limit_vector(MODEL))  # type: ignore[call-arg]
