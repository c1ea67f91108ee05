"""Plant perturbations of ``sim.sweep.perturb`` against independent references: MuJoCo's own
total mass, CoM, contact friction, damper and actuator forces, the true sensor readings of
earlier ticks; the controller keeps its nominal model."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from sim.robot import load_mujoco
from sim.sweep.errors import PerturbationError, SweepError
from sim.sweep.perturb import DelayedSensors, Perturbation, apply_perturbation
from sim.walk import WalkParameters, WalkSimulation

PARAMS = WalkParameters(steps=1, settle_time=0.1, hold_time=0.1, start_duration=0.5)


def _sim(**perturbation: object) -> WalkSimulation:
    sim = WalkSimulation(PARAMS)
    apply_perturbation(sim, Perturbation(**perturbation))  # type: ignore[arg-type]
    return sim


def test_total_and_body_mass_scale_match_mujoco_total_mass() -> None:
    nominal = load_mujoco()
    m0 = mujoco.mj_getTotalmass(nominal)
    base = mujoco.mj_name2id(nominal, mujoco.mjtObj.mjOBJ_BODY, "base")
    sim = _sim(mass_scale=1.2)
    assert mujoco.mj_getTotalmass(sim.model) == pytest.approx(1.2 * m0, rel=1e-12)
    np.testing.assert_allclose(sim.model.body_inertia, 1.2 * nominal.body_inertia, rtol=1e-12)
    # mj_setConst recomputed the subtree masses the compiler would give the heavier model.
    assert sim.model.body_subtreemass[0] == pytest.approx(1.2 * m0, rel=1e-12)
    both = _sim(mass_scale=0.9, body_mass_scale={"base": 1.5})
    expected = 0.9 * m0 + 0.9 * 0.5 * nominal.body_mass[base]
    assert mujoco.mj_getTotalmass(both.model) == pytest.approx(expected, rel=1e-12)
    # The controller keeps the nominal model: its Pinocchio mass is the unperturbed one.
    assert pin.computeTotalMass(sim.robot.model) == pytest.approx(m0, rel=1e-9)


def test_com_offset_moves_the_whole_body_com_by_the_base_share() -> None:
    ref = WalkSimulation(PARAMS)
    d = np.array([0.03, -0.02, 0.01])
    sim = _sim(com_offset=tuple(d))
    m = sim.model
    base = sim.plant.base_id
    shift = ref.data.xmat[base].reshape(3, 3) @ d * m.body_mass[base] / mujoco.mj_getTotalmass(m)
    np.testing.assert_allclose(sim.data.subtree_com[0] - ref.data.subtree_com[0], shift, atol=1e-12)


def test_friction_scale_reaches_every_contact() -> None:
    nominal = load_mujoco()
    sim = _sim(friction_scale=0.4)
    np.testing.assert_allclose(sim.model.geom_friction[:, 0], 0.4 * nominal.geom_friction[:, 0])
    np.testing.assert_array_equal(sim.model.geom_friction[:, 1:], nominal.geom_friction[:, 1:])
    for _ in range(20):
        sim.plant.step()
    d = sim.data
    assert d.ncon >= 2
    for c in d.contact[: d.ncon]:
        pair = max(nominal.geom_friction[c.geom1, 0], nominal.geom_friction[c.geom2, 0])
        assert c.friction[0] == pytest.approx(0.4 * pair, rel=1e-12)


def test_damping_scale_joints_only_checked_on_the_damper_force() -> None:
    nominal = load_mujoco()
    sim = _sim(damping_scale=2.5)
    m, d = sim.model, sim.data
    d.qvel[:] = np.linspace(-1.0, 1.0, m.nv)
    mujoco.mj_forward(m, d)
    expected = -2.5 * nominal.dof_damping * d.qvel
    expected[:6] = -nominal.dof_damping[:6] * d.qvel[:6]  # the free joint is not scaled
    np.testing.assert_allclose(d.qfrc_damper, expected, rtol=1e-12, atol=1e-12)
    assert np.all(nominal.dof_damping[6:] > 0.0)


def test_servo_kp_scale_on_the_plant_not_on_the_controller() -> None:
    sim = _sim(servo_kp_scale=0.5)
    m, d = sim.model, sim.data
    kp0 = load_mujoco().actuator_gainprm[:, 0]
    np.testing.assert_allclose(m.actuator_gainprm[:, 0], 0.5 * kp0)
    np.testing.assert_allclose(m.actuator_biasprm[:, 1], -0.5 * kp0)
    # The actuator force of a 1 mrad set-point error at rest is 0.5 kp e (MuJoCo's own force).
    d.qvel[:] = 0.0
    q_act = d.qpos[m.jnt_qposadr[m.actuator_trnid[:, 0]]]
    d.ctrl[:] = q_act + 1e-3
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.actuator_force, 0.5 * kp0 * 1e-3, rtol=1e-9)
    # The controller's load feed-forward keeps the nominal stiffness.
    np.testing.assert_array_equal(sim.robot.servo_kp, np.full(12, 3000.0))


def test_sensor_delay_gives_the_true_reading_of_d_ticks_earlier() -> None:
    sim = WalkSimulation(PARAMS)
    plant = sim.plant
    delay = 3
    delayed = DelayedSensors(plant, delay)
    true_q, true_w = [], []
    rng = np.random.default_rng(0)
    for k in range(12):
        plant.data.ctrl[:] += rng.normal(0.0, 0.02, plant.model.nu)  # move the joints
        for _ in range(2):
            plant.step()
        q, _ = plant.state_map.read(plant.data)  # the true state, read from MuJoCo directly
        true_q.append(q[7:].copy())
        true_w.append(plant.sensors.raw(plant.data, False).copy())
        meas = delayed.measure(noise=False)
        j = max(0, k - delay)
        np.testing.assert_array_equal(meas.q, true_q[j])
        np.testing.assert_allclose(meas.foot_wrenches[:, :3], -true_w[j][:, 0, :])
        assert meas.t == pytest.approx(plant.data.time)  # the clock is not delayed
    assert delayed.model is plant.model  # everything else is the plant's


def test_apply_perturbation_wires_the_delay_into_the_episode_and_runs() -> None:
    sim = _sim(sensor_delay=2, mass_scale=1.05)
    assert isinstance(sim.episode.plant, DelayedSensors)
    assert sim.monitor.plant is sim.plant  # the monitor reads the true state
    report = sim.run()
    assert report.sim_time > 1.0 and np.isfinite(report.metrics["com_rms_xy"])


def test_nominal_perturbation_changes_nothing() -> None:
    nominal = load_mujoco()
    sim = _sim()
    arrays = ("body_mass", "body_inertia", "body_ipos", "geom_friction", "dof_damping")
    for name in arrays:
        np.testing.assert_array_equal(getattr(sim.model, name), getattr(nominal, name))
    np.testing.assert_array_equal(sim.model.actuator_gainprm, nominal.actuator_gainprm)
    assert sim.episode.plant is sim.plant


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"mass_scale": 3.0}, ("mass_scale", "[0.5, 2]")),
        ({"friction_scale": 0.0}, ("friction_scale", "[0.05, 5]")),
        ({"com_offset": (0.0, 0.5, 0.0)}, ("com_offset[1]", "m")),
        ({"sensor_delay": 1.5}, ("sensor_delay", "control ticks")),
        ({"servo_kp_scale": float("nan")}, ("servo_kp_scale", "[0.1, 10]")),
        ({"body_mass_scale": {"base": 20.0}}, ("body_mass_scale.base", "[0.1, 10]")),
    ],
)
def test_bad_perturbations_name_the_field_and_range(kwargs: dict, words: tuple[str, ...]) -> None:
    with pytest.raises(PerturbationError) as info:
        Perturbation(**kwargs)
    assert isinstance(info.value, SweepError) and isinstance(info.value, ValueError)
    for w in words:
        assert w in str(info.value)


def test_unknown_body_is_an_error_naming_the_bodies() -> None:
    sim = WalkSimulation(PARAMS)
    with pytest.raises(PerturbationError, match=r"no body named 'torso'.*base"):
        apply_perturbation(sim, Perturbation(body_mass_scale={"torso": 1.1}))
