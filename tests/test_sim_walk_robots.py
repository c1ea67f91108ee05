"""Walking a robot nobody here wrote: Talos from example-robot-data, through its description.

The walk runs the same controller, plant and loop as the bundled legs; the checks use MuJoCo's
ground truth (where the feet land against the plan, the CoM against the LIPM reference).
"""

from __future__ import annotations

import numpy as np
import pytest

from sim.walk import WalkSimulation, walk_parameters


@pytest.fixture(scope="module")
def talos_walk() -> tuple[WalkSimulation, object]:
    sim = WalkSimulation(walk_parameters("talos", steps=3))
    return sim, sim.run()


def test_talos_walk_parameters_come_from_its_description(talos_walk) -> None:  # type: ignore[no-untyped-def]
    sim, _ = talos_walk
    p = sim.params
    assert p.robot == "talos" and p.step_length == 0.15 and p.k_x == 250.0  # its [walk] table
    assert p.step_width is None and p.fall_base_height is None  # left to the robot:
    assert abs(sim.controller.step_width - 0.170) < 2e-3  # the sole spacing at half_sitting
    assert abs(sim.fall_base_height - 2.0 / 3.0 * 1.019) < 2e-3  # 2/3 of the home base height
    assert abs(sim.controller.z_home - 0.877) < 1e-3  # CoM height of the reduced model


def test_torso_gains_reach_the_wbc() -> None:
    """``torso_orientation_gain`` (roll, pitch, yaw) reaches the WBC's torso task (its diagonal
    gain matrix); the default is table A.1's K_0,or = 55 1/s on every axis."""
    legs = WalkSimulation(walk_parameters("legs", steps=1))
    np.testing.assert_array_equal(np.diag(legs.controller.wbc.torso_task.gain), [55.0] * 3)
    talos = WalkSimulation(walk_parameters("talos", steps=1, torso_orientation_gain=(10, 80, 55)))
    np.testing.assert_array_equal(np.diag(talos.controller.wbc.torso_task.gain), [10.0, 80.0, 55.0])


def test_torso_gains_are_checked() -> None:
    from sim.walk import WalkParameterError, WalkParameters

    for bad in ((10.0, 80.0), (0.0, 55.0, 55.0), (55.0, -1.0, 55.0), (55.0, 55.0, float("nan")),
                (55.0, 1001.0, 55.0), "55", None):  # fmt: skip
        with pytest.raises(WalkParameterError, match="torso_orientation_gain"):
            WalkParameters(torso_orientation_gain=bad)  # type: ignore[arg-type]
    # beyond 2 / gain_time (250 1/s at 8 ms) the WBC's discrete P loop is unstable: named
    with pytest.raises(WalkParameterError, match=r"gain_time .*torso_orientation_gain 300 1/s"):
        WalkParameters(torso_orientation_gain=(300.0, 55.0, 55.0))
    p = WalkParameters(torso_orientation_gain=[10, 80, 55])  # type: ignore[arg-type]
    assert p.torso_orientation_gain == (10.0, 80.0, 55.0)  # a TOML array is stored as a tuple


def test_talos_walks_and_stops(talos_walk) -> None:  # type: ignore[no-untyped-def]
    _, rep = talos_walk
    assert not rep.fell and rep.stopped and rep.steps_completed == 3
    assert rep.metrics["qp_fallbacks"] == 0
    assert rep.metrics["com_rms_xy"] < 6e-3  # m (about 4 mm measured over 10 steps)
    for r in rep.steps:  # MuJoCo's landed sole against the planned landing
        assert np.linalg.norm(np.subtract(r["landing"], r["planned_landing"])) < 0.03


def test_feedback_stepping_parameters_are_checked() -> None:
    from sim.walk import WalkParameterError, WalkParameters

    for kw, name in (
        ({"feedback_rate": -1.0}, "feedback_rate"),
        ({"feedback_rate": 2000.0}, "feedback_rate"),
        ({"feedback_rate": 50.0, "replan": False}, "feedback_rate"),
        ({"feedback_free_time": 1}, "feedback_free_time"),
        ({"feedback_free_time": "always"}, "feedback_free_time"),
        ({"feedback_free_time": "Infeasible"}, "feedback_free_time"),
        ({"feedback_free_time": None}, "feedback_free_time"),
    ):
        with pytest.raises(WalkParameterError, match=name):
            WalkParameters(**kw)


def test_feedback_stepping_limits_come_from_the_description() -> None:
    """The walk's stepping limits are the description's leg geometry (wbc_qp.walking.stepping),
    measured here independently with Pinocchio: the reach of a stretched leg from the hip."""
    import pinocchio as pin

    sim = WalkSimulation(walk_parameters("legs", steps=1, feedback_rate=50.0))
    lim, desc = sim.robot.stepping_limits, sim.description
    model = desc.build_pinocchio()
    data = model.createData()
    pin.framesForwardKinematics(model, data, desc.home_configuration(model))
    hip = data.oMi[model.getJointId(desc.legs["left"][2])].translation  # hip pitch
    sole = data.oMf[model.getFrameId(desc.pin_sole_frames["left"])].translation
    h = hip[2] - sole[2]
    reach = 0.8 * np.sqrt(desc.leg_length**2 - h**2)
    assert lim.step_forward == pytest.approx(2.0 * reach, rel=1e-6)
    assert lim.step_backward == pytest.approx(reach, rel=1e-6)
