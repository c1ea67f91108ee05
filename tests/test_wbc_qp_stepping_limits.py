"""Stepping limits from a robot description (wbc_qp.walking.stepping): the leg geometry measured
by Pinocchio against MuJoCo's kinematics of the same robot at home, and the stated formula."""

import math

import mujoco
import numpy as np
import pytest

from sim.robot import load_mujoco
from sim.robots import get_robot
from wbc_qp.walking.stepping import leg_geometry, stepping_limits


def test_bundled_legs_geometry_matches_mujoco_and_gives_the_limits():
    desc = get_robot("legs")
    geo = leg_geometry(desc)
    m = load_mujoco()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home"))
    mujoco.mj_forward(m, d)
    hips = [
        d.xanchor[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{s}_hip_pitch")]
        for s in ("left", "right")
    ]
    soles = [
        d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{s}_sole_site")]
        for s in ("left", "right")
    ]
    assert geo["hip_height"] == pytest.approx(
        np.mean([h[2] - s[2] for h, s in zip(hips, soles, strict=True)]), abs=1e-6
    )
    assert geo["hip_spacing"] == pytest.approx(abs(hips[0][1] - hips[1][1]), abs=1e-9)
    assert geo["foot_width"] == pytest.approx(
        2 * m.geom_size[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "left_foot"), 1]
    )
    assert geo["hip_velocity_limit"] == pytest.approx(3.64)
    lim = stepping_limits(desc, margin=0.8, clearance=0.005, speed_fraction=0.5)
    rho = 0.8 * math.sqrt(geo["leg_length"] ** 2 - geo["hip_height"] ** 2)
    assert lim.step_forward == pytest.approx(2 * rho) and lim.step_backward == pytest.approx(rho)
    assert lim.min_width == pytest.approx(geo["foot_width"] + 0.005)
    assert lim.min_width < desc.sole_spacing  # the home stance is an allowed width
    assert lim.max_width == pytest.approx(min(geo["hip_spacing"] + 2 * rho, 1.0))
    assert lim.max_swing_speed == pytest.approx(0.5 * geo["leg_length"] * 3.64)
