"""F/T ZMP against the centre of pressure of MuJoCo's contact forces (the test reference only)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from sim import robot
from sim.sensors import FootForceTorque, FootSensorParams, SensorParameterError

G = 9.81


def contact_cop(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-foot CoP (x, y) [m], per-foot normal force [N] and combined CoP, from data.contact."""
    feet = [model.geom(f"{s}_foot").id for s in ("left", "right")]
    moment = np.zeros((2, 2))
    normal = np.zeros(2)
    local = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        for k, g in enumerate(feet):
            if g not in (c.geom1, c.geom2):
                continue
            mujoco.mj_contactForce(model, data, i, local)
            world = c.frame.reshape(3, 3).T @ local[:3]  # force of geom1 on geom2
            if g == c.geom1:
                world = -world
            normal[k] += world[2]
            moment[k] += world[2] * c.pos[:2]
    per_foot = moment / np.where(normal > 0, normal, 1.0)[:, None]
    combined = moment.sum(axis=0) / normal.sum()
    return per_foot, normal, combined


def standing(
    seconds: float, model: mujoco.MjModel | None = None
) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = model or robot.load_mujoco()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    return model, data


def test_static_stance_ft_zmp_equals_contact_cop_and_lies_under_com() -> None:
    model, data = standing(3.0)
    reading = FootForceTorque(model).read(data)
    cop, normal, combined = contact_cop(model, data)
    assert reading.in_contact.all()
    np.testing.assert_allclose(reading.foot_zmp[:, :2], cop, atol=1e-3)
    np.testing.assert_allclose(reading.zmp[:2], combined, atol=1e-3)
    np.testing.assert_allclose(reading.normal_force, normal, rtol=1e-3)
    # The two feet carry the weight (less the 1 g soles below the sensors).
    mass = float(np.sum(model.body_mass))
    assert reading.normal_force.sum() == pytest.approx((mass - 0.002) * G, rel=2e-3)
    np.testing.assert_allclose(reading.force.sum(axis=0), [0.0, 0.0, (mass - 0.002) * G], atol=1.0)
    # Static: the ZMP is the CoM's ground projection, and it is between the feet.
    np.testing.assert_allclose(reading.zmp[:2], data.subtree_com[0][:2], atol=2e-3)
    assert abs(reading.zmp[2]) < 1e-3


def test_pushed_stance_ft_zmp_tracks_contact_cop() -> None:
    """A steady push moves the ZMP off the CoM; F/T and contact CoP stay within 1 mm throughout."""
    model, data = standing(0.5)
    sensors = FootForceTorque(model)
    base = model.body("base").id
    data.xfrc_applied[base, :3] = [40.0, -30.0, 0.0]
    offsets = []
    for step in range(600):
        mujoco.mj_step(model, data)
        if step % 50 == 49:
            mujoco.mj_forward(model, data)
            reading = sensors.read(data)
            cop, _, combined = contact_cop(model, data)
            np.testing.assert_allclose(reading.foot_zmp[:, :2], cop, atol=1e-3)
            np.testing.assert_allclose(reading.zmp[:2], combined, atol=1e-3)
            offsets.append(np.linalg.norm(reading.zmp[:2] - data.subtree_com[0][:2]))
    # The push shifts the ZMP by about F h / (m g) = 50 N * 0.75 m / 584 N = 64 mm.
    assert np.median(offsets) > 0.03


def test_single_support_and_raised_sensor_site() -> None:
    """Sites 2 cm above the sole plane (height correction d) and one foot lifted by the base tilt."""
    root = ET.parse(robot.model_path()).getroot()
    for site in root.iter("site"):
        if site.get("name") in robot.SOLE_SITES:
            site.set("pos", "0 0 0.02")
    model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    sensors = FootForceTorque(model)
    np.testing.assert_allclose(sensors.sensor_height, 0.02)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    data.qpos[2] += 0.002
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(4):
        data.qvel[:] = rng.normal(scale=0.05, size=model.nv)
        for _ in range(150):
            mujoco.mj_step(model, data)
        mujoco.mj_forward(model, data)
        reading = sensors.read(data)
        cop, normal, _ = contact_cop(model, data)
        for k in range(2):
            if normal[k] > 50.0:
                np.testing.assert_allclose(reading.foot_zmp[k, :2], cop[k], atol=1e-3)
                checked += 1
    assert checked >= 4
    # Lift the right foot: rolling the whole robot by -0.04 rad about x lowers the left foot
    # by 3 mm and raises the right one; only the left foot's outer edge touches.
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    angle = -0.04
    data.qpos[3:7] = [np.cos(angle / 2), np.sin(angle / 2), 0.0, 0.0]
    data.qpos[2] += 0.002
    mujoco.mj_forward(model, data)
    reading = sensors.read(data)
    cop, normal, combined = contact_cop(model, data)
    assert normal[1] == 0.0 and reading.in_contact.tolist() == [True, False]
    np.testing.assert_allclose(reading.foot_zmp[0, :2], cop[0], atol=1e-3)
    np.testing.assert_allclose(reading.zmp[:2], combined, atol=1e-3)


def test_in_the_air_no_contact_no_nan() -> None:
    model = robot.load_mujoco()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    data.qpos[2] += 0.5
    mujoco.mj_forward(model, data)
    reading = FootForceTorque(model).read(data)
    assert not reading.in_contact.any()
    assert np.all(np.isfinite(reading.zmp)) and np.all(np.isfinite(reading.foot_zmp))
    soles = np.array([data.site(s).xpos for s in robot.SOLE_SITES])
    np.testing.assert_allclose(reading.foot_zmp, soles, atol=1e-15)
    np.testing.assert_allclose(reading.zmp, soles.mean(axis=0), atol=1e-15)
    # Only the 1 g soles hang below the sensors (in free fall their inertia is all they feel).
    assert np.all(np.abs(reading.normal_force) < 0.1)


def test_sign_convention_of_mujoco_reading() -> None:
    """MuJoCo reports the sole's wrench on its parent: in stance the force reading points down."""
    model, data = standing(0.5)
    raw = FootForceTorque(model).raw(data)
    assert np.all(raw[:, 0, 2] < -200.0)


def test_seeded_noise() -> None:
    model, data = standing(0.2)
    params = FootSensorParams(force_noise_std=2.0, torque_noise_std=0.1, seed=5)
    noisy = FootForceTorque(model, params)
    clean = FootForceTorque(model).raw(data)
    draws = np.array([noisy.raw(data) - clean for _ in range(3000)])
    first_a = FootForceTorque(model, params).read(data)
    first_b = FootForceTorque(model, params).read(data)
    np.testing.assert_array_equal(first_a.zmp, first_b.zmp)
    other = FootForceTorque(model, FootSensorParams(force_noise_std=2.0, seed=6)).read(data)
    assert not np.array_equal(other.force, first_a.force)
    assert np.std(draws[:, :, 0, :]) == pytest.approx(2.0, rel=0.05)
    assert np.std(draws[:, :, 1, :]) == pytest.approx(0.1, rel=0.05)
    assert abs(np.mean(draws[:, :, 0, :])) < 0.05
    # The data itself is untouched by the noise.
    np.testing.assert_array_equal(FootForceTorque(model).raw(data), clean)


@pytest.mark.parametrize("name", ["contact_threshold", "force_noise_std", "torque_noise_std"])
def test_bad_parameters(name: str) -> None:
    with pytest.raises(SensorParameterError, match=f"{name} must be finite and >= 0"):
        FootSensorParams(**{name: -1.0})
    with pytest.raises(SensorParameterError, match=name):
        FootSensorParams(**{name: float("nan")})


def test_model_without_sensor_rejected() -> None:
    root = ET.parse(robot.model_path()).getroot()
    sensor = root.find("sensor")
    assert sensor is not None
    sensor.remove(sensor.find("torque[@name='left_ft_torque']"))
    model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    with pytest.raises(SensorParameterError, match="left_ft_torque"):
        FootForceTorque(model)
