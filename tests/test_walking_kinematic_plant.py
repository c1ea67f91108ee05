"""The walking controller needs no simulator: a walk on a kinematic plant written here.

The plant is not MuJoCo: perfect position servos (the joints take the commanded references each
tick), a floating base placed so that the foot in contact stays at the pose where it touched down
(Pinocchio forward kinematics), a foot in contact when its sole is within 1 mm of the ground, and
foot wrenches made by the LIPM (2.3): the ZMP p = c - z_c c̈ / g of the plant's own CoM motion
(finite differences), carried by the foot (or shared by the feet) in contact. With the gain time
equal to the control period, ``q + q̇ δt`` is exact differential kinematics, so the references
are reached as the WBC commands them. The CoM follows the plan by the WBC's P law (4.8) (the
stabilizer's ZMP feedback needs a plant with dynamics).

Independent checks: every landed foot (the plant's forward kinematics at touchdown) against the
landing the step planned; the plant's CoM against the planned LIPM CoM; the walk completes its
steps and stops.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from sim.robot import load_mujoco, load_pinocchio, velocity_limit_vector
from wbc_qp import FootRectangle
from wbc_qp.walking import (
    JointCommand,
    Measurement,
    Phase,
    WalkingController,
    WalkingParameters,
    WalkingRobot,
)

G = 9.81
SOLES = {"left": "left_sole", "right": "right_sole"}


class KinematicPlant:
    """Perfect servos, stance-anchored base, LIPM foot wrenches (see the module docstring)."""

    def __init__(self, model: pin.Model, q_home: np.ndarray, dt: float) -> None:
        self.model, self.data, self.dt = model, model.createData(), dt
        self.sole = {s: model.getFrameId(f) for s, f in SOLES.items()}
        self.mass = pin.computeTotalMass(model)
        self.q = q_home.copy()
        self.v = np.zeros(model.nv)
        self.t = 0.0
        self._fk(self.q)
        self.anchor = {s: self.data.oMf[f].copy() for s, f in self.sole.items()}
        self.order = ["left", "right"]  # feet in contact, first touched first
        self.com_history = [self.data.com[0].copy()] * 3

    def _fk(self, q: np.ndarray) -> None:
        pin.centerOfMass(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)

    def apply(self, command: JointCommand) -> None:
        q_old = self.q.copy()
        q = self.q.copy()
        q[7:] = command.q_ref
        # Base so that the foot in contact longest stays at its anchor.
        q[:7] = pin.SE3ToXYZQUAT(pin.SE3.Identity())
        self._fk(q)
        ref = self.order[0]
        base = self.anchor[ref] * self.data.oMf[self.sole[ref]].inverse()
        q[:7] = pin.SE3ToXYZQUAT(base)
        self._fk(q)
        # Contacts: a foot within 1 mm of the ground touches down (and is anchored there).
        for side, fid in self.sole.items():
            z = self.data.oMf[fid].translation[2]
            if side in self.order and z > 2e-3 and len(self.order) == 2 and side != ref:
                self.order.remove(side)  # lift-off
            elif side not in self.order and z < 1e-3:
                self.anchor[side] = self.data.oMf[fid].copy()
                self.order.append(side)
        self.v = pin.difference(self.model, q_old, q) / self.dt
        self.q = q
        self.t += self.dt
        self.com_history = [*self.com_history[1:], self.data.com[0].copy()]

    def lift(self, side: str) -> None:
        """The controller's swing foot leaves the ground."""
        if side in self.order and len(self.order) == 2:
            self.order.remove(side)

    def measure(self) -> Measurement:
        c0, c1, c2 = self.com_history
        acc = (c2 - 2.0 * c1 + c0) / self.dt**2
        zmp = c2[:2] - c2[2] * acc[:2] / G
        wrenches = np.zeros((2, 6))
        feet = self.order
        pos = {s: self.data.oMf[self.sole[s]].translation[:2] for s in feet}
        if len(feet) == 1:
            share = {feet[0]: 1.0}
        else:
            a, b = pos["left"], pos["right"]
            e = a - b
            w = float(np.clip((zmp - b) @ e / (e @ e), 0.0, 1.0))
            share = {"left": w, "right": 1.0 - w}
        for i, side in enumerate(("left", "right")):
            if side not in share or share[side] <= 0.0:
                continue
            fz = share[side] * self.mass * (G + acc[2])
            o = self.data.oMf[self.sole[side]]
            p_local = o.rotation.T @ (np.r_[zmp, 0.0] - o.translation)  # CoP at the ZMP
            wrenches[i, 2] = fz
            wrenches[i, 3] = p_local[1] * fz
            wrenches[i, 4] = -p_local[0] * fz
        base = pin.XYZQUATToSE3(self.q[:7])
        x, y, z, w = self.q[3:7]
        return Measurement(
            t=self.t,
            q=self.q[7:].copy(),
            v=self.v[6:].copy(),
            imu_orientation=np.array([w, x, y, z]),
            imu_angular_velocity=self.v[3:6].copy(),
            foot_wrenches=wrenches,
            base_position=self.q[0:3].copy(),
            base_linear_velocity=base.rotation @ self.v[0:3],
        )


def _kinematic_setup(**overrides: object) -> tuple[WalkingRobot, WalkingParameters, KinematicPlant]:
    """The bundled legs as a :class:`WalkingRobot`, walk parameters for the kinematic plant
    (``overrides`` on top) and the plant in the home posture."""
    model = load_pinocchio()
    mj = load_mujoco()
    q_home = np.array(model.referenceConfigurations["home"])
    feet = {s: FootRectangle(-0.08, 0.13, -0.06, 0.08) for s in ("left", "right")}
    feet["right"] = FootRectangle(-0.08, 0.13, -0.08, 0.06)
    kp = np.full(12, float(mj.actuator_gainprm[0, 0]))
    robot = WalkingRobot(model, SOLES, feet, "base", kp, velocity_limit_vector(model), math.radians(20))
    kw: dict = {
        "steps": 4,
        "gain_time": 0.001,  # q + q̇ δt with δt = the control period: exact differential kinematics
        "load_feedforward": "none",  # perfect servos carry no load offset
        "ankle_compensator": False,  # the kinematic plant's soles are flat by construction
        "touchdown_detection": False,
        # The ZMP feedback of (4.10) needs a plant with dynamics: on a kinematic plant the LIPM
        # ZMP is the second difference of the commanded CoM, an algebraic loop of gain ~300.
        "stabilizer": False,
        "settle_time": 0.05,
        "hold_time": 0.3,
    }
    params = WalkingParameters(**{**kw, **overrides})
    return robot, params, KinematicPlant(model, q_home, 1.0 / params.control_rate)


@pytest.fixture(scope="module")
def kinematic_walk() -> tuple[WalkingController, KinematicPlant, dict[str, float]]:
    robot, params, plant = _kinematic_setup()
    ctrl = WalkingController(robot, params, plant.measure())
    errs: list[float] = []
    landed: dict[int, float] = {}
    phase = ctrl.phase
    for _ in range(20000):
        cmd = ctrl.update(plant.measure())
        if ctrl.finished:
            break
        if ctrl.phase == Phase.SINGLE or ctrl.phase == Phase.STOP_SINGLE:
            plant.lift("right" if ctrl.stance == "left" else "left")
        if phase.single_support and ctrl.phase.double_support_of_step:
            k = ctrl.step_index
            swing = "right" if ctrl.stance == "left" else "left"
            pos = plant.data.oMf[plant.sole[swing]].translation[:2]
            planned = np.array(ctrl.step_records[k]["planned_landing"])
            landed[k] = float(np.linalg.norm(pos - planned))
        phase = ctrl.phase
        plant.apply(cmd)
        if ctrl.phase in (Phase.SINGLE, Phase.DOUBLE):
            errs.append(float(np.linalg.norm(plant.data.com[0][:2] - ctrl.status.com_ref)))
    figures = {
        "com_rms": math.sqrt(float(np.mean(np.square(errs)))),
        "landing_max": max(landed.values()),
        "landed": len(landed),
    }
    return ctrl, plant, figures


def test_kinematic_plant_walk_completes_and_stops(kinematic_walk) -> None:  # type: ignore[no-untyped-def]
    ctrl, plant, fig = kinematic_walk
    assert ctrl.finished and ctrl.stopped and ctrl.steps_completed == 4
    assert fig["landed"] == 5  # 4 steps and the stop step
    # The plant stands on both feet (soles on the ground), its CoM at the stop plan's final CoM.
    for f in plant.sole.values():
        assert abs(plant.data.oMf[f].translation[2]) < 1e-4
    assert np.linalg.norm(plant.data.com[0][:2] - ctrl.status.com_ref) < 2e-3


def test_kinematic_plant_feet_land_where_planned(kinematic_walk) -> None:  # type: ignore[no-untyped-def]
    _, _, fig = kinematic_walk
    assert fig["landing_max"] < 1e-3  # m (measured 7 µm)


def test_kinematic_plant_com_follows_the_lipm_plan(kinematic_walk) -> None:  # type: ignore[no-untyped-def]
    _, _, fig = kinematic_walk
    assert fig["com_rms"] < 4e-3  # m (measured 1.8 mm: the P law's lag, no stabilizer)


def _first_touchdown(force_at: object, **overrides: object) -> tuple[float, float]:
    """(touchdown, planned) [s after lift-off] of the first step on the kinematic plant, the
    swing foot's sensed normal force replaced by ``force_at(s)`` [N] (s: time since lift-off
    over the planned swing duration) during that single support."""
    robot, params, plant = _kinematic_setup(touchdown_detection=True, **overrides)
    ctrl = WalkingController(robot, params, plant.measure())
    for _ in range(5000):
        meas = plant.measure()
        if ctrl.phase == Phase.SINGLE and ctrl.step_index == 0:
            swing = 1 if ctrl.stance == "left" else 0
            planned = ctrl.touchdown_time - ctrl.step_t0
            wrenches = meas.foot_wrenches.copy()
            wrenches[swing] = 0.0
            wrenches[swing, 2] = force_at((meas.t - ctrl.step_t0) / planned)  # type: ignore[operator]
            meas = replace(meas, foot_wrenches=wrenches)
        cmd = ctrl.update(meas)
        if ctrl.step_index == 0 and ctrl.phase == Phase.DOUBLE:
            return float(ctrl.step_records[0]["touchdown"]), planned
        if ctrl.phase == Phase.SINGLE:
            plant.lift("right" if ctrl.stance == "left" else "left")
        plant.apply(cmd)
    raise AssertionError("no touchdown")


def test_touchdown_needs_the_swing_foot_to_have_lifted() -> None:
    # A swing foot that never unloads (still carrying load, e.g. after a push toward it) has not
    # touched down again: the double support starts at the planned touchdown.
    touchdown, planned = _first_touchdown(lambda s: 200.0)
    assert planned == pytest.approx(0.9, abs=1e-9)  # the swing T (1 - r) of T = 1 s, r = 0.1
    assert abs(touchdown - planned) < 1.5e-3
    # Lifted (no force), then a contact at 40 % of the swing: a touchdown there with feedback
    # stepping (fraction 0.3), ignored until 70 % without it (the fraction's default 0.7).
    contact = lambda s: 0.0 if s < 0.4 else 200.0  # noqa: E731
    touchdown, planned = _first_touchdown(contact, feedback_rate=50.0)
    assert abs(touchdown - 0.4 * planned) < 1.5e-3
    touchdown, planned = _first_touchdown(contact)
    assert abs(touchdown - 0.7 * planned) < 1.5e-3
    touchdown, planned = _first_touchdown(contact, touchdown_min_fraction=0.5, feedback_rate=50.0)
    assert abs(touchdown - 0.5 * planned) < 1.5e-3


def test_controller_refuses_a_walk_beyond_the_planner_range() -> None:
    """The API's step bound (issue 13): the parameters refuse a straight walk longer than the
    planner's ±1000 m range, and the controller one that would leave it from where it starts."""
    from lipm_opt import plan_step
    from wbc_qp.walking import WalkingParameterError
    from wbc_qp.walking.parameters import max_straight_steps

    with pytest.raises(WalkingParameterError, match=r"steps 4000 .* at most 3994"):
        WalkingParameters(steps=4000)
    assert max_straight_steps(WalkingParameters(steps=3994)) == 3994
    model = load_pinocchio()
    mj = load_mujoco()
    feet = {s: FootRectangle(-0.08, 0.13, -0.06, 0.08) for s in ("left", "right")}
    kp = np.full(12, float(mj.actuator_gainprm[0, 0]))
    robot = WalkingRobot(model, SOLES, feet, "base", kp, velocity_limit_vector(model), math.radians(20))
    q_home = np.array(model.referenceConfigurations["home"])
    q_home[0] = 995.0  # 995 m forward of the origin
    plant = KinematicPlant(model, q_home, 1e-3)
    with pytest.raises(WalkingParameterError, match="beyond the planner's ±1000 m range"):
        WalkingController(robot, WalkingParameters(steps=20), plant.measure())  # 5.5 m more
    ctrl = WalkingController(robot, WalkingParameters(steps=4), plant.measure())  # 1.5 m more
    assert ctrl.steps_completed == 0
    # What the bound protects (independent of the controller): the planner refuses x > 1000 m.
    with pytest.raises(ValueError, match="com_pos"):
        gait = WalkingParameters().gait(0.59, step_width=0.15)
        plan_step(gait, [1000.1, 0.0], [0.3, 0.0], [1000.0, 0.1], "left", [1000, -0.1, 0], 0.0)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, True, "fast"])
def test_walking_robot_swing_speed_checked(bad: object) -> None:
    from wbc_qp.exceptions import WbcInputError

    model = load_pinocchio()
    feet = {s: FootRectangle(-0.08, 0.13, -0.07, 0.07) for s in ("left", "right")}
    kp = np.full(12, 3000.0)
    with pytest.raises(WbcInputError, match=r"swing_speed must be None or a number in \(0, 100\]"):
        WalkingRobot(
            model, SOLES, feet, "base", kp, velocity_limit_vector(model), math.radians(20),
            swing_speed=bad,  # type: ignore[arg-type]
        )  # fmt: skip
