"""The per-tick plain-float forms against the array forms and independent references.

References: scipy.signal.sosfilt (the low-pass), the stabilizer law (4.10) written out with
numpy, Pinocchio forward kinematics of the compensated configuration (4.14), and MuJoCo's raw
force-torque readings negated (the sensors' noise drawn from a second generator of the same seed).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import scipy.signal
from _reference import home_compensator

from sim import robot
from sim.robot import load_pinocchio
from sim.sensors import FootForceTorque, FootSensorParams
from sim.state import StateMap
from wbc_qp import (
    Stabilizer,
    StabilizerGains,
    WbcInputError,
    ZmpLowPass,
)


def test_low_pass_update_xy_is_sosfilt_and_the_array_form() -> None:
    """update_xy on floats: scipy's sosfilt with its steady-state start within 1e-12, and the
    array form's output bit for bit."""
    rng = np.random.default_rng(3)
    x = rng.normal(0.0, 0.02, (500, 2)) + np.array([0.1, -0.05])
    f, g = ZmpLowPass(5.0, 1000.0), ZmpLowPass(5.0, 1000.0)
    ours = np.array([f.update_xy(float(a), float(b)) for a, b in x])
    arrays = np.array([g.update(xi) for xi in x])
    np.testing.assert_array_equal(ours, arrays)
    sos = scipy.signal.butter(2, 5.0, fs=1000.0, output="sos")
    zi = scipy.signal.sosfilt_zi(sos)
    ref = np.column_stack([scipy.signal.sosfilt(sos, x[:, i], zi=zi * x[0, i])[0] for i in range(2)])
    assert np.abs(ours - ref).max() <= 1e-12
    with pytest.raises(WbcInputError, match="x"):
        f.update_xy(float("nan"), 0.0)
    with pytest.raises(WbcInputError):
        ZmpLowPass(5.0, 1000.0, channels=3).update_xy(0.0, 0.0)


def test_stabilizer_command_xy_is_4_10_and_the_array_form() -> None:
    """command_xy: ẋ_ref + k_x (x_ref - x) - k_zx (p_ref - p) per axis (4.10, corrected sign),
    equal to the array form; non-finite inputs raise naming the argument."""
    law = Stabilizer(StabilizerGains(3.0, 2.5, 0.4, 0.3))
    rng = np.random.default_rng(4)
    for _ in range(20):
        r, v, p, c, z = (rng.normal(0.0, 0.1, 2) for _ in range(5))
        ours = law.command_xy(*(tuple(a.tolist()) for a in (r, v, p, c, z)))
        expected = v + np.array([3.0, 2.5]) * (r - c) - np.array([0.4, 0.3]) * (p - z)
        np.testing.assert_allclose(ours, expected, rtol=0, atol=1e-15)
        assert ours == tuple(law.command(r, v, p, c, z).tolist())
    with pytest.raises(WbcInputError, match="zmp_ref"):
        law.command_xy((0.0, 0.0), (0.0, 0.0), (float("inf"), 0.0), (0.0, 0.0), (0.0, 0.0))


def test_compensator_increments_make_the_sole_horizontal() -> None:
    """increments() (ankle pitch and roll entries): applied to the configuration they bring the
    sole normal to the vertical (Pinocchio), and they are the nonzero entries of compensation()."""
    model, q, cfg, comp = home_compensator()
    rng = np.random.default_rng(5)
    for _ in range(5):
        qt = q.copy()
        qt[7:] += rng.uniform(-0.2, 0.2, 12)
        qt[3:7] = pin.Quaternion(pin.exp3(rng.uniform(-0.2, 0.2, 3))).coeffs()
        cfg.update(qt)  # the cached parent rotations follow the evaluation
        for side in ("left", "right"):
            i5, d5, i6, d6 = comp.increments(side)
            dq = comp.compensation(side)
            assert (dq[i5], dq[i6]) == (d5, d6) and np.count_nonzero(dq) <= 2
            q2 = qt.copy()
            q2[7 + i5] += d5
            q2[7 + i6] += d6
            d = model.createData()
            pin.framesForwardKinematics(model, d, q2)
            normal = d.oMf[model.getFrameId(f"{side}_sole")].rotation[:, 2]
            assert np.abs(normal - [0.0, 0.0, 1.0]).max() <= 1e-12
    with pytest.raises(WbcInputError, match="side"):
        comp.increments("middle")


@pytest.mark.parametrize("noise", [(0.0, 0.0), (10.0, 1.0), (5.0, 0.0)])
def test_ground_wrenches_are_minus_the_raw_readings(noise: tuple[float, float]) -> None:
    """ground_wrenches: minus MuJoCo's sensor readings (ground on foot), with the same noise
    draws as raw() from a generator of the same seed; noise=False draws nothing."""
    model = robot.load_mujoco()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    for _ in range(200):
        mujoco.mj_step(model, data)
    params = FootSensorParams(force_noise_std=noise[0], torque_noise_std=noise[1], seed=7)
    a, b = FootForceTorque(model, params), FootForceTorque(model, params)
    for _ in range(3):
        w = a.ground_wrenches(data)
        raw = b.raw(data)
        np.testing.assert_array_equal(w, -raw.reshape(2, 6))
    exact = a.ground_wrenches(data, noise=False)
    direct = np.array(
        [data.sensor(f"{s}_ft_{k}").data for s in ("left", "right") for k in ("force", "torque")]
    )
    np.testing.assert_array_equal(exact, -direct.reshape(2, 6))
    assert exact[0, 2] > 100.0 and exact[1, 2] > 100.0  # both feet carry the robot's weight
    np.testing.assert_array_equal(a.ground_wrenches(data), -b.raw(data).reshape(2, 6))


def test_state_read_parts_are_read_split_and_copies() -> None:
    """read_parts: the parts of read() (q[0:3], q[3:7] as w, x, y, z, q[7:], the free joint's
    world linear velocity, v[3:6], v[6:]) at random states, and copies (MuJoCo's data changed
    afterwards leaves them as read)."""
    model = robot.load_mujoco()
    data = mujoco.MjData(model)
    sm = StateMap(model, load_pinocchio())
    rng = np.random.default_rng(6)
    for _ in range(5):
        data.qpos[:] = model.qpos0 + rng.normal(0.0, 0.2, model.nq)
        data.qpos[3:7] /= np.linalg.norm(data.qpos[3:7])
        data.qvel[:] = rng.normal(0.0, 1.0, model.nv)
        q, v = sm.read(data)
        base, quat, jq, lin, gyro, jv = sm.read_parts(data)
        np.testing.assert_array_equal(base, q[0:3])
        np.testing.assert_array_equal(quat, [q[6], q[3], q[4], q[5]])
        np.testing.assert_array_equal(jq, q[7:])
        np.testing.assert_array_equal(lin, data.qvel[0:3])
        np.testing.assert_array_equal(gyro, v[3:6])
        np.testing.assert_array_equal(jv, v[6:])
        rot = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
        np.testing.assert_allclose(rot.T @ lin, v[0:3], atol=1e-12, rtol=0)
        kept = [a.copy() for a in (base, quat, jq, lin, gyro, jv)]
        data.qpos[:] += 1.0
        data.qvel[:] += 1.0
        for a, b in zip(kept, (base, quat, jq, lin, gyro, jv), strict=True):
            np.testing.assert_array_equal(a, b)
