"""The bundled MJCF is what ``sim.model_data`` generates, and its ``home`` pose is the stance."""

import mujoco
import numpy as np

from sim import model_data


def test_committed_model_matches_generator() -> None:
    assert model_data.MODEL_PATH.read_text() == model_data.mjcf_text(model_data.solve_home())


def test_home_pose_com_height_and_flat_soles() -> None:
    model = mujoco.MjModel.from_xml_path(str(model_data.MODEL_PATH))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    for side in ("left", "right"):
        site = data.site(f"{side}_sole_site")
        np.testing.assert_allclose(site.xmat.reshape(3, 3), np.eye(3), atol=1e-12)
        assert abs(site.xpos[2]) < 1e-9
    assert abs(data.subtree_com[0][2] - 0.59) < 1e-9
    # Mass: 37 kg base + two legs of the appendix' link masses (+ 1 g soles).
    leg = sum(link.mass for link in model_data.APPENDIX_LINKS.values()) + model_data.SOLE_MASS
    assert abs(model.body_subtreemass[1] - (37.0 + 2 * leg)) < 1e-9
