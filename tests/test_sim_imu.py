"""The plant's IMU: true readings against MuJoCo's own site kinematics, noise statistics, errors.

References: ``site_xmat`` and ``mj_objectVelocity`` after ``mj_forward`` (MuJoCo's kinematics
of the site, not the free-joint formula of :func:`sim.imu.true_imu_reading`), and the sample
statistics of many seeded readings against the stated standard deviations and bias.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from sim import robot
from sim.imu import ImuNoise, ImuParameterError, NoisyImu, true_imu_reading


def _model_with_tilted_imu() -> mujoco.MjModel:
    """The bundled MJCF plus a site on the base, offset and rotated, and one on a thigh."""
    root = ET.parse(robot.model_path()).getroot()
    base = root.find("worldbody/body[@name='base']")
    assert base is not None
    ET.SubElement(base, "site", name="imu_tilted", pos="0.05 -0.02 0.1", euler="0.3 -0.5 1.2")
    thigh = root.find(".//body[@name='left_hip_pitch_link']")
    assert thigh is not None
    ET.SubElement(thigh, "site", name="thigh_imu", pos="0 0 0")
    return mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))


def _rotation(quat_wxyz: np.ndarray) -> np.ndarray:
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, quat_wxyz)
    return mat.reshape(3, 3)


@pytest.mark.parametrize("site", ["imu", "imu_tilted"])
def test_true_reading_matches_mujoco_site_kinematics(site: str) -> None:
    m = _model_with_tilted_imu()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site)
    for _ in range(5):
        d.qpos[:3] = rng.normal(size=3)
        quat = rng.normal(size=4)
        d.qpos[3:7] = quat / np.linalg.norm(quat)
        d.qpos[7:] = rng.uniform(-0.3, 0.3, size=m.nq - 7)
        d.qvel[:] = rng.normal(scale=1.5, size=m.nv)
        mujoco.mj_forward(m, d)
        reading = true_imu_reading(m, d, site)
        assert np.abs(_rotation(reading.quaternion_wxyz) - d.site_xmat[sid].reshape(3, 3)).max() < 1e-12
        vel = np.empty(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, sid, vel, 1)
        assert np.abs(reading.gyro - vel[:3]).max() < 1e-12
        assert abs(np.linalg.norm(reading.quaternion_wxyz) - 1.0) < 1e-14


def test_true_reading_rejects_missing_or_non_base_site() -> None:
    m = _model_with_tilted_imu()
    d = mujoco.MjData(m)
    with pytest.raises(ImuParameterError, match="site: the model has no site named 'nope'"):
        true_imu_reading(m, d, "nope")
    with pytest.raises(ImuParameterError, match="free joint"):
        true_imu_reading(m, d, "thigh_imu")


def test_noise_statistics_and_seed() -> None:
    sigma, gyro_std, bias = 0.02, 0.05, (0.01, -0.03, 0.02)
    noise = ImuNoise(orientation_std=sigma, gyro_std=gyro_std, gyro_bias=bias, seed=7)
    imu = NoisyImu(noise)
    q_true = np.array([math.cos(0.4), 0.0, math.sin(0.4), 0.0])
    r_true = _rotation(q_true)
    w_true = np.array([0.3, -0.2, 0.1])
    n = 20000
    rotvec = np.empty((n, 3))
    gyro_err = np.empty((n, 3))
    for k in range(n):
        r = imu.measure(q_true, w_true)
        # Body-frame error rotation R_true^T R_meas, its rotation vector by Rodrigues' formula.
        e = r_true.T @ _rotation(r.quaternion_wxyz)
        angle = math.acos(max(-1.0, min(1.0, (np.trace(e) - 1.0) / 2.0)))
        axis = np.array([e[2, 1] - e[1, 2], e[0, 2] - e[2, 0], e[1, 0] - e[0, 1]])
        rotvec[k] = axis * (0.5 * angle / math.sin(angle)) if angle > 1e-12 else 0.5 * axis
        gyro_err[k] = r.gyro - w_true
    # Standard error of a sample std is sigma / sqrt(2 n) = 0.5 %; allow 3 %.
    assert np.allclose(rotvec.std(axis=0), sigma, rtol=0.03)
    assert np.abs(rotvec.mean(axis=0)).max() < 4 * sigma / math.sqrt(n)
    assert np.allclose(gyro_err.std(axis=0), gyro_std, rtol=0.03)
    assert np.abs(gyro_err.mean(axis=0) - bias).max() < 4 * gyro_std / math.sqrt(n)
    # Same seed, same readings; noiseless passes through unchanged.
    a, b = NoisyImu(noise), NoisyImu(noise)
    for _ in range(3):
        ra, rb = a.measure(q_true, w_true), b.measure(q_true, w_true)
        assert np.array_equal(ra.quaternion_wxyz, rb.quaternion_wxyz)
        assert np.array_equal(ra.gyro, rb.gyro)
    clean = NoisyImu(ImuNoise()).measure(q_true, w_true)
    assert ImuNoise().noiseless and not noise.noiseless
    assert np.array_equal(clean.quaternion_wxyz, q_true) and np.array_equal(clean.gyro, w_true)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"orientation_std": -0.1}, r"orientation_std must be in \[0, 0.5\] \[rad\]"),
        ({"orientation_std": math.nan}, "orientation_std"),
        ({"gyro_std": 11.0}, r"gyro_std must be in \[0, 10\] \[rad/s\]"),
        ({"gyro_bias": (0.0, 0.1)}, r"gyro_bias must be 3 finite values in \[-10, 10\] \[rad/s\]"),
        ({"gyro_bias": (0.0, 0.0, math.inf)}, "gyro_bias"),
        ({"seed": 1.5}, "seed must be an int or None"),
    ],
)
def test_noise_parameters_validated(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ImuParameterError, match=message):
        ImuNoise(**kwargs)  # type: ignore[arg-type]


def test_measure_rejects_bad_readings() -> None:
    imu = NoisyImu()
    with pytest.raises(ImuParameterError, match="quaternion_wxyz"):
        imu.measure(np.array([1.0, 0.1, 0.0, 0.0]), np.zeros(3))
    with pytest.raises(ImuParameterError, match="gyro"):
        imu.measure(np.array([1.0, 0.0, 0.0, 0.0]), np.array([0.0, math.nan, 0.0]))
