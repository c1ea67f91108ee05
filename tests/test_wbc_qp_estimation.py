"""Base-state estimator: kinematic exactness, feet switching, filters, and drift on a MuJoCo walk.

References: Pinocchio's floating-base forward kinematics and frame velocities at the estimated
state (the estimator itself only uses the legs' kinematics with the base at the identity), the
stance-fixed configurations of :func:`wbc_qp.stance_fixed_configuration` and their central finite
differences (``pin.difference``), the null space of the two-feet contact Jacobian, closed-form
responses of the first-order filters, and MuJoCo's ground-truth base state along a real walk.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from sim import robot
from sim.imu import ImuNoise, NoisyImu, true_imu_reading
from sim.walk import WalkParameters, WalkSimulation
from wbc_qp import stance_fixed_configuration
from wbc_qp.estimation import (
    BaseStateEstimator,
    EstimatorInputError,
    EstimatorParameters,
)
from wbc_qp.exceptions import WbcInputError

SOLES = {"left": "left_sole_site", "right": "right_sole_site"}


@pytest.fixture(scope="module")
def model() -> pin.Model:
    return robot.load_pinocchio()


def _random_joints(model: pin.Model, rng: np.random.Generator) -> np.ndarray:
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    return lo + (hi - lo) * rng.uniform(0.15, 0.85, size=model.nq - 7)


def _random_base(rng: np.random.Generator) -> pin.SE3:
    """A base pose with roll/pitch within ±0.5 rad and any yaw (away from the ZYX singularity)."""
    roll, pitch = rng.uniform(-0.5, 0.5, size=2)
    yaw = rng.uniform(-math.pi, math.pi)
    return pin.SE3(pin.rpy.rpyToMatrix(roll, pitch, yaw), rng.uniform(-2.0, 2.0, size=3))


def _wxyz(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q[3:7]
    return np.array([w, x, y, z])


def _rotation(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q[3:7]
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


def _sole(model: pin.Model, data: pin.Data, q: np.ndarray, side: str) -> pin.SE3:
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(SOLES[side])].copy()


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# ------------------------------------------------------------------ (a) kinematic exactness
@pytest.mark.parametrize("yaw_source", ["imu", "kinematic"])
def test_pose_exact_with_stance_foot_fixed_and_continuous_switch(
    model: pin.Model, yaw_source: str
) -> None:
    rng = np.random.default_rng(11)
    data = model.createData()
    q0 = np.concatenate([pin.SE3ToXYZQUAT(_random_base(rng)), _random_joints(model, rng)])
    est = BaseStateEstimator(model, SOLES, EstimatorParameters(yaw_source=yaw_source))
    est.reset(q0, t=0.0)
    t = 0.0
    prev = q0
    for side in ("left", "right", "left"):
        anchor = _sole(model, data, prev, side)  # the sole's world pose when it becomes stance
        # The switch tick (from both soles after reset, then from the other sole), with the
        # measurements of the last tick: the estimate must not move.
        t += 1e-3
        s = est.update(t, prev[7:], np.zeros(12), _wxyz(prev), np.zeros(3), side)
        assert np.abs(s.q[:3] - prev[:3]).max() < 1e-12
        assert np.abs(_rotation(s.q) - _rotation(prev)).max() < 1e-12
        for _ in range(15):
            qj = _random_joints(model, rng)
            q_true = stance_fixed_configuration(model, qj, side, anchor, sole_frame=SOLES[side])
            t += 1e-3
            s = est.update(t, qj, np.zeros(12), _wxyz(q_true), np.zeros(3), side)
            assert np.abs(s.q[:3] - q_true[:3]).max() < 1e-9
            assert np.abs(_rotation(s.q) - _rotation(q_true)).max() < 1e-9
            assert np.array_equal(s.q[7:], qj)
            # Independent check: floating-base kinematics at the estimate puts the sole on its anchor.
            sole = _sole(model, data, s.q, side)
            assert np.abs(sole.translation - anchor.translation).max() < 1e-9
            assert np.abs(sole.rotation - anchor.rotation).max() < 1e-9
            assert np.abs(s.stance_anchor.translation - anchor.translation).max() < 1e-9
            assert set(s.anchors) == {side}
            prev = q_true
    # Double support at the last configuration: the left sole's anchor, both soles reported.
    t += 1e-3
    s = est.update(t, prev[7:], np.zeros(12), _wxyz(prev), np.zeros(3), "double")
    assert np.abs(s.q[:3] - prev[:3]).max() < 1e-12
    assert s.stance_anchor.isApprox(_sole(model, data, prev, "left"), 1e-9)


def test_kinematic_yaw_removes_an_imu_yaw_error(model: pin.Model) -> None:
    """A 0.3 rad IMU yaw error: the kinematic yaw recovers the exact pose, the IMU yaw does not."""
    rng = np.random.default_rng(5)
    data = model.createData()
    q0 = np.concatenate([pin.SE3ToXYZQUAT(_random_base(rng)), _random_joints(model, rng)])
    anchor = _sole(model, data, q0, "right")
    errors = {}
    for yaw_source in ("imu", "kinematic"):
        est = BaseStateEstimator(model, SOLES, EstimatorParameters(yaw_source=yaw_source))
        est.reset(q0, t=0.0)
        worst_pos, worst_rot, worst_tilt = 0.0, 0.0, 0.0
        for k in range(10):  # the first tick at q0 (the switch from both soles), then random
            qj = q0[7:] if k == 0 else _random_joints(model, rng)
            q_true = stance_fixed_configuration(model, qj, "right", anchor, sole_frame=SOLES["right"])
            r_true = _rotation(q_true)
            imu = pin.Quaternion(_rot_z(0.3) @ r_true)  # yaw error about the world vertical
            s = est.update(
                1e-3 * (k + 1),
                qj,
                np.zeros(12),
                np.array([imu.w, imu.x, imu.y, imu.z]),
                np.zeros(3),
                "right",
            )
            r_est = _rotation(s.q)
            worst_pos = max(worst_pos, float(np.abs(s.q[:3] - q_true[:3]).max()))
            worst_rot = max(worst_rot, float(np.abs(r_est - r_true).max()))
            # Roll and pitch (the gravity direction in the base frame) are the IMU's in both modes.
            worst_tilt = max(worst_tilt, float(np.abs(r_est[2] - r_true[2]).max()))
        errors[yaw_source] = (worst_pos, worst_rot, worst_tilt)
    assert errors["kinematic"][0] < 1e-9 and errors["kinematic"][1] < 1e-9
    assert errors["imu"][0] > 0.05 and errors["imu"][1] > 0.2  # 0.3 rad about a ~0.9 m leg
    assert errors["imu"][2] < 1e-12 and errors["kinematic"][2] < 1e-9


def _stance_fixed_twist(
    model: pin.Model, qj: np.ndarray, vj: np.ndarray, side: str, anchor: pin.SE3, h: float = 1e-6
) -> tuple[np.ndarray, np.ndarray]:
    """Configuration and central-difference base twist (Pinocchio convention) of the motion
    ``qj + s vj`` with the ``side`` sole fixed at ``anchor``."""
    frame = SOLES[side]
    q_m = stance_fixed_configuration(model, qj - h * vj, side, anchor, sole_frame=frame)
    q_p = stance_fixed_configuration(model, qj + h * vj, side, anchor, sole_frame=frame)
    q_0 = stance_fixed_configuration(model, qj, side, anchor, sole_frame=frame)
    return q_0, pin.difference(model, q_m, q_p) / (2.0 * h)


@pytest.mark.parametrize("angular", ["gyro", "kinematic"])
def test_twist_exact_with_stance_foot_fixed(model: pin.Model, angular: str) -> None:
    rng = np.random.default_rng(23)
    data = model.createData()
    params = EstimatorParameters(angular_velocity_source=angular)
    for side in ("left", "right"):
        for _ in range(5):
            anchor = _random_base(rng)
            qj = _random_joints(model, rng)
            vj = rng.normal(scale=1.0, size=12)
            q_true, v_fd = _stance_fixed_twist(model, qj, vj, side, anchor)
            assert np.allclose(v_fd[6:], vj, atol=1e-8)
            est = BaseStateEstimator(model, SOLES, params)
            est.reset(q_true, t=0.0)
            # The kinematic mode must ignore the gyro: feed it garbage there.
            gyro = v_fd[3:6] if angular == "gyro" else rng.normal(size=3)
            s = est.update(1e-3, qj, vj, _wxyz(q_true), gyro, side)
            assert np.abs(s.v[:6] - v_fd[:6]).max() < 1e-7
            assert np.array_equal(s.v[6:], vj)
            # Pinocchio's frame velocity of the stance sole at the estimated state vanishes.
            pin.forwardKinematics(model, data, s.q, s.v)
            sole_v = pin.getFrameVelocity(model, data, model.getFrameId(SOLES[side]), pin.LOCAL)
            assert np.abs(sole_v.vector).max() < 1e-9


def test_double_support_twist_of_a_closed_chain_motion(model: pin.Model) -> None:
    """Both soles fixed: any v in the null space of [J_L; J_R] is recovered from its joint part."""
    rng = np.random.default_rng(8)
    data = model.createData()
    q = model.referenceConfigurations["home"].copy()
    q[:7] = pin.SE3ToXYZQUAT(_random_base(rng))
    pin.computeJointJacobians(model, data, q)
    jac = np.vstack(
        [
            pin.getFrameJacobian(model, data, model.getFrameId(SOLES[s]), pin.LOCAL)
            for s in ("left", "right")
        ]
    )
    _, sv, vt = np.linalg.svd(jac)
    null = vt[int((sv > 1e-9).sum()) :].T
    assert null.shape[1] == 6  # 18 dofs, 12 independent contact constraints
    for mode in ("average", "previous"):
        est = BaseStateEstimator(model, SOLES, EstimatorParameters(double_support=mode))
        est.reset(q, t=0.0)
        for k in range(4):
            v = null @ rng.normal(size=6)
            s = est.update(1e-3 * (k + 1), q[7:], v[6:], _wxyz(q), v[3:6], "double")
            assert np.abs(s.v - v).max() < 1e-9
            assert np.abs(s.q[:3] - q[:3]).max() < 1e-9
            assert set(s.anchors) == {"left", "right"}  # no single support yet: both soles


def test_velocity_low_pass_and_gyro_bias_follow_their_closed_forms(model: pin.Model) -> None:
    """Constant inputs: y_k = x (1 - (1 - α)^k), α = Δt / (τ + Δt), for the twist and the bias."""
    rng = np.random.default_rng(2)
    anchor = _random_base(rng)
    qj = _random_joints(model, rng)
    vj = rng.normal(size=12)
    q_true, v_fd = _stance_fixed_twist(model, qj, vj, "left", anchor)
    bias = np.array([0.02, -0.01, 0.03])
    tau_v, tau_b, dt = 0.02, 0.5, 1e-3
    params = EstimatorParameters(
        velocity_time_constant=tau_v, gyro_bias_estimation=True, gyro_bias_time_constant=tau_b
    )
    est = BaseStateEstimator(model, SOLES, params)
    est.reset(q_true, np.zeros(model.nv), t=0.0)
    a_v, a_b = dt / (tau_v + dt), dt / (tau_b + dt)
    n = 300
    # The filter input at tick j: the stance-constraint twist with ω = gyro - b_j, b_j the bias
    # estimate after j updates, so ω is off by bias (1 - α_b)^j.
    raw = np.array([_raw_twist(model, q_true, v_fd, bias * (1.0 - a_b) ** j) for j in range(1, n + 1)])
    for k in range(1, n + 1):
        s = est.update(k * dt, qj, vj, _wxyz(q_true), v_fd[3:6] + bias, "left")
        assert np.abs(s.gyro_bias - bias * (1.0 - (1.0 - a_b) ** k)).max() < 1e-9
        if k in (1, 10, n):
            weights = a_v * (1.0 - a_v) ** (k - np.arange(1, k + 1))
            assert np.abs(s.v[:6] - weights @ raw[:k]).max() < 1e-7
    # After 15 τ_v the twist has converged to within the residual bias error.
    assert np.abs(s.v[:6] - v_fd[:6]).max() < 0.6 * float(np.abs(bias).max())


def _raw_twist(model: pin.Model, q: np.ndarray, v_true: np.ndarray, omega_err: np.ndarray) -> np.ndarray:
    """The stance-constraint twist when the angular velocity is off by ``omega_err`` (base frame):
    the linear part changes by -omega_err × p_bf (first row of (3.16))."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    p_bf = data.oMi[1].actInv(data.oMf[model.getFrameId(SOLES["left"])]).translation
    out = v_true[:6].copy()
    out[3:6] += omega_err
    out[0:3] -= np.cross(omega_err, p_bf)
    return out


# ------------------------------------------------------------------ errors
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"velocity_time_constant": -0.1}, r"velocity_time_constant must be in \[0, 10\] \[s\]"),
        ({"velocity_time_constant": math.nan}, "velocity_time_constant"),
        ({"gyro_bias_time_constant": 0.0}, r"gyro_bias_time_constant must be in \(0, 1000\] \[s\]"),
        ({"quaternion_tolerance": 0.5}, r"quaternion_tolerance must be in \(0, 0.1\]"),
        ({"yaw_source": "gyro"}, r"yaw_source must be one of \('imu', 'kinematic'\)"),
        ({"angular_velocity_source": "x"}, "angular_velocity_source must be one of"),
        ({"double_support": "left"}, "double_support must be one of"),
        ({"gyro_bias_estimation": 1}, "gyro_bias_estimation must be a bool"),
    ],
)
def test_parameters_validated(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(EstimatorInputError, match=message):
        EstimatorParameters(**kwargs)  # type: ignore[arg-type]
    assert issubclass(EstimatorInputError, WbcInputError) and issubclass(EstimatorInputError, ValueError)


def test_bad_measurements_raise(model: pin.Model) -> None:
    with pytest.raises(EstimatorInputError, match=r"sole_frames\['left'\]"):
        BaseStateEstimator(model, {"left": "nope", "right": SOLES["right"]})
    est = BaseStateEstimator(model, SOLES)
    q = model.referenceConfigurations["home"].copy()
    quat = np.array([1.0, 0.0, 0.0, 0.0])
    z = np.zeros(12)
    with pytest.raises(EstimatorInputError, match="before reset"):
        est.update(0.0, q[7:], z, quat, np.zeros(3), "left")
    est.reset(q, t=0.0)
    with pytest.raises(EstimatorInputError, match="stance must be one of"):
        est.update(0.001, q[7:], z, quat, np.zeros(3), "both")
    with pytest.raises(EstimatorInputError, match=r"t must be finite and > the previous"):
        est.update(0.0, q[7:], z, quat, np.zeros(3), "left")
    with pytest.raises(EstimatorInputError, match=r"q_joints must have shape \(12,\)"):
        est.update(0.001, q[8:], z, quat, np.zeros(3), "left")
    with pytest.raises(EstimatorInputError, match="v_joints must be finite"):
        est.update(0.001, q[7:], np.full(12, math.nan), quat, np.zeros(3), "left")
    with pytest.raises(EstimatorInputError, match="imu_quaternion_wxyz must have unit norm"):
        est.update(0.001, q[7:], z, 1.01 * quat, np.zeros(3), "left")
    with pytest.raises(EstimatorInputError, match=r"q_full\[3:7\]"):
        bad = q.copy()
        bad[3:7] = 0.0
        est.reset(bad)


# ------------------------------------------------------------------ (b) a real MuJoCo walk
NOISE = ImuNoise(orientation_std=2e-3, gyro_std=5e-3, gyro_bias=(0.01, -0.01, 0.005), seed=1)
WALK_CASES = {
    "exact": (EstimatorParameters(), None),
    "noisy": (EstimatorParameters(), NOISE),
    "noisy_bias_estimated": (EstimatorParameters(gyro_bias_estimation=True), NOISE),
    "noisy_kinematic_yaw": (
        EstimatorParameters(gyro_bias_estimation=True, yaw_source="kinematic"),
        NOISE,
    ),
}
_SINGLE_PHASES = ("single", "stop_single")


@pytest.fixture(scope="module")
def walk_errors() -> dict[str, dict[str, float]]:
    """A 6-step walk (QP controller) with every estimator of WALK_CASES fed each control tick."""
    from sim.walk import PHASES

    params = WalkParameters(
        steps=6, settle_time=0.1, start_duration=0.8, start_transfer=0.3, hold_time=0.3
    )
    assert params.control_rate * float(robot.load_mujoco().opt.timestep) == pytest.approx(1.0)
    sim = WalkSimulation(params)
    q, v = sim.state_map.read(sim.data)
    runs = {}
    for name, (p, noise) in WALK_CASES.items():
        est = BaseStateEstimator(sim.plant.pin_model, SOLES, p)
        est.reset(q, v, t=float(sim.data.time))
        runs[name] = (est, NoisyImu(noise) if noise is not None else None)
    pos_err: dict[str, list[np.ndarray]] = {n: [] for n in runs}
    vel_err: dict[str, list[np.ndarray]] = {n: [] for n in runs}
    rot_err: dict[str, list[float]] = {n: [] for n in runs}
    bias: dict[str, np.ndarray] = {}
    # Control rate = physics rate: every step() ran one control tick before mj_step.
    while sim.step():
        d = sim.data
        q, v = sim.state_map.read(d)
        stance = sim.stance if PHASES[sim.phase] in _SINGLE_PHASES else "double"
        truth = true_imu_reading(sim.model, d)
        r_true = _rotation(q)
        for name, (est, imu) in runs.items():
            reading = imu.measure(*truth) if imu is not None else truth
            s = est.update(float(d.time), q[7:], v[6:], reading.quaternion_wxyz, reading.gyro, stance)
            r_est = _rotation(s.q)
            pos_err[name].append(s.q[:3] - q[:3])
            vel_err[name].append(r_est @ s.v[:3] - r_true @ v[:3])  # world-frame base velocity
            rot_err[name].append(float(np.linalg.norm(pin.log3(r_true.T @ r_est))))
            bias[name] = s.gyro_bias
    report = sim.report()
    assert not report.fell and report.steps_completed == 6
    out = {}
    for name in runs:
        e = np.array(pos_err[name])
        ve = np.array(vel_err[name])
        out[name] = {
            "final_mm": 1e3 * float(np.linalg.norm(e[-1])),
            "max_mm": 1e3 * float(np.linalg.norm(e, axis=1).max()),
            "final_xy_mm": 1e3 * float(np.linalg.norm(e[-1, :2])),
            "vel_rms_mm_s": 1e3 * float(np.sqrt((ve**2).sum(axis=1).mean())),
            "rot_rms_mrad": 1e3 * float(np.sqrt(np.mean(np.square(rot_err[name])))),
            "bias_err": float(np.abs(bias[name] - np.array(NOISE.gyro_bias)).max()),
            "ticks": float(len(e)),
        }
    return out


def test_walk_drift_exact_imu(walk_errors: dict[str, dict[str, float]]) -> None:
    r = walk_errors["exact"]
    # Measured (seeded, deterministic): final 2.9 mm, max 3.6 mm, velocity RMS 3.1 mm/s.
    assert r["final_mm"] < 8.0 and r["max_mm"] < 10.0
    assert r["vel_rms_mm_s"] < 8.0
    assert r["rot_rms_mrad"] < 1e-6  # the IMU is exact


def test_walk_drift_noisy_imu(walk_errors: dict[str, dict[str, float]]) -> None:
    raw, est, kin = (walk_errors[k] for k in ("noisy", "noisy_bias_estimated", "noisy_kinematic_yaw"))
    # Measured (seeded): final 5.5 / 5.5 / 4.8 mm, max 10.9 / 10.9 / 10.2 mm (the white 2 mrad
    # orientation noise about the ~0.9 m leg), velocity RMS 12.1 / 7.2 / 7.1 mm/s, bias error
    # 0.44 mrad/s after the walk.
    for r in (raw, est, kin):
        assert r["final_mm"] < 15.0 and r["max_mm"] < 20.0
        assert 1.0 < r["rot_rms_mrad"] < 5.0  # 2 mrad per axis, white: sqrt(3) * 2 = 3.5 mrad
    # The uncorrected gyro bias (0.01 rad/s about a ~0.9 m lever) shows in the velocity, and
    # estimating it removes most of that error.
    assert raw["vel_rms_mm_s"] < 20.0 and est["vel_rms_mm_s"] < 12.0
    assert est["vel_rms_mm_s"] < 0.8 * raw["vel_rms_mm_s"]
    assert est["bias_err"] < 3e-3 and kin["bias_err"] < 3e-3


def test_ground_height_places_each_new_anchor_on_the_level_ground() -> None:
    """With ``ground_height`` a sole anchored at a change of support lies on the ground (its
    height and tilt removed, x, y and yaw kept), where the plain estimate anchors it at its
    forward-kinematics height (Pinocchio), and the base estimate comes down with it."""
    import pinocchio as pin

    from sim.robot import load_pinocchio

    model = load_pinocchio()
    q0 = np.array(model.referenceConfigurations["home"])
    soles = {"left": "left_sole", "right": "right_sole"}
    q1 = q0.copy()
    knee = model.joints[model.getJointId("right_knee")].idx_q
    q1[knee] += 0.05  # the right sole rises and tilts in the base frame
    out = {}
    for ground in (None, 0.0):
        est = BaseStateEstimator(model, soles, EstimatorParameters(ground_height=ground))
        est.reset(q0)
        est.update(0.001, q0[7:], np.zeros(12), np.array([1.0, 0, 0, 0]), np.zeros(3), "left")
        s = est.update(0.002, q1[7:], np.zeros(12), np.array([1.0, 0, 0, 0]), np.zeros(3), "right")
        # The switch itself does not jump the estimate; the next tick stands on the new anchor.
        nxt = est.update(0.003, q1[7:], np.zeros(12), np.array([1.0, 0, 0, 0]), np.zeros(3), "right")
        assert abs(s.q[2] - q0[2]) < 1e-12
        out[ground] = nxt
    plain, level = out[None], out[0.0]
    anchor = level.anchors["right"]
    assert abs(anchor.translation[2]) < 1e-12
    assert np.allclose(anchor.rotation[:, 2], [0.0, 0.0, 1.0], atol=1e-12)  # no roll / pitch
    np.testing.assert_allclose(
        anchor.translation[:2], plain.anchors["right"].translation[:2], atol=1e-12
    )
    # Reference: the right sole's height in the plain estimate, by forward kinematics.
    data = model.createData()
    pin.framesForwardKinematics(model, data, plain.q)
    height = data.oMf[model.getFrameId("right_sole")].translation[2]
    assert height > 1e-3  # the plain anchor is off the ground by that much
    assert abs(plain.anchors["right"].translation[2] - height) < 1e-9
    assert level.q[2] < plain.q[2] - 0.5 * height  # the base estimate came down with the sole
