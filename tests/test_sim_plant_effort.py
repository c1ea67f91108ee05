"""The plant's count of drives at their effort limit, against the servo law computed from the state.

Reference: MuJoCo's position servo force before its clamp, kp ctrl + b0 + b1 q + b2 q̇ (the
actuator's gain and bias parameters, evaluated here in numpy from the state before each physics
step), is at or beyond the force range exactly when the plant should count that drive as
saturated at the next control tick.
"""

from __future__ import annotations

import numpy as np

from sim.episode import Episode
from sim.walk import WalkSimulation, effort_line, walk_parameters


class _ServoLaw:
    """Hook: the unclamped servo force of every actuator before each physics step."""

    def __init__(self, low: np.ndarray, high: np.ndarray) -> None:
        self.low, self.high = low, high
        self.at_limit = np.zeros(low.shape[0], dtype=np.int64)
        self.steps = 0

    def before_physics(self, episode: Episode) -> None:
        m, d = episode.plant.model, episode.plant.data
        j = m.actuator_trnid[:, 0]
        q = d.qpos[m.jnt_qposadr[j]]
        v = d.qvel[m.jnt_dofadr[j]]
        raw = m.actuator_gainprm[:, 0] * d.ctrl + m.actuator_biasprm[:, 0]
        raw = raw + m.actuator_biasprm[:, 1] * q + m.actuator_biasprm[:, 2] * v
        self.at_limit += (raw >= self.high) | (raw <= self.low)
        self.steps += 1

    def after_physics(self, episode: Episode) -> None:
        pass


def test_effort_saturation_counts_the_servo_law_beyond_the_force_range() -> None:
    from sim.robots import get_robot
    from sim.robots.mujoco_model import build_mujoco

    params = walk_parameters("legs", steps=1)
    desc = get_robot("legs")
    model = build_mujoco(desc, desc.build_pinocchio())
    names = [model.actuator(i).name for i in range(model.nu)]
    knee = names.index("left_knee")
    # a weak left knee, asymmetric (saturated part of the time, at one bound only)
    model.actuator_forcerange[knee] *= (0.4, 0.6)
    law = _ServoLaw(model.actuator_forcerange[:, 0].copy(), model.actuator_forcerange[:, 1].copy())
    sim = WalkSimulation(params, model=model, hooks=[law])
    report = sim.run()

    plant = sim.plant
    # every physics step before the end was followed by a control tick (1 kHz control, 1 ms
    # physics) and the home posture's first sample is far from every limit
    assert plant.effort_samples == law.steps + 1
    assert np.array_equal(plant.effort_saturated, law.at_limit)
    assert 0 < law.at_limit[knee] < law.steps  # the test exercises both outcomes
    sat = report.metrics["effort_saturation"]
    assert sat["left_knee"] == law.at_limit[knee] / plant.effort_samples
    assert report.metrics["effort_saturation_max"] == max(sat.values())
    assert report.metrics["effort_saturation_joint"] == max(sat, key=sat.__getitem__)
    assert "left_knee" in report.format()


def test_effort_line_lists_the_most_saturated_joints() -> None:
    assert effort_line({}) == "none (no drive reached its effort limit)"
    assert effort_line({"a": 0.0}) == "none (no drive reached its effort limit)"
    line = effort_line({"a": 0.5, "b": 0.125, "c": 0.0, "d": 0.25, "e": 0.01})
    assert line == "a 50.0 %, d 25.0 %, b 12.5 % of the control ticks (+1 more joints)"
