"""The per-tick controller: QP == pseudo-inverse without active limits, the squat of 4.2, limits."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from sim.robot import legs_frames, load_mujoco, load_pinocchio, velocity_limit_vector
from sim.state import StateMap
from wbc_qp import (
    FootRectangle,
    QpSolveError,
    WbcInputError,
    WbcParameters,
    WbcTargets,
    WholeBodyController,
    ZmpConstraint,
    damped_velocity,
    stance_fixed_configuration,
)

MODEL = load_pinocchio()
MJ = load_mujoco()
Q_HOME = StateMap(MJ, MODEL).q_to_pinocchio(MJ.key("home").qpos)
VEL = velocity_limit_vector(MODEL)
DT = 1e-3


def perturbed_targets(wbc: WholeBodyController, rng: np.random.Generator, size: float) -> WbcTargets:
    t = WbcTargets.hold(wbc.config)
    t.com_position = t.com_position + rng.uniform(-size, size, 3)
    t.right_foot_position = t.right_foot_position + rng.uniform(-size, size, 3)
    t.left_foot_position = t.left_foot_position + rng.uniform(-size, size, 3)
    t.right_foot_rotation = pin.exp3(rng.uniform(-size, size, 3)) @ t.right_foot_rotation
    t.left_foot_rotation = pin.exp3(rng.uniform(-size, size, 3)) @ t.left_foot_rotation
    t.torso_rotation = pin.exp3(rng.uniform(-size, size, 3))
    return t


@pytest.mark.parametrize("support", ["left", "right", "double"])
@pytest.mark.parametrize("solver", ["osqp", "daqp"])
def test_qp_equals_pseudo_inverse_without_active_limits(support: str, solver: str) -> None:
    rng = np.random.default_rng(0)
    for _ in range(3):
        q = Q_HOME.copy()
        q[7:] += rng.uniform(-0.05, 0.05, 12)
        exact = WholeBodyController(
            MODEL,
            VEL,
            WbcParameters(damping=0.0, solver=solver, velocity_mode="increment"),
            **legs_frames(),
        )
        damped = WholeBodyController(
            MODEL, VEL, WbcParameters(solver=solver, velocity_mode="increment"), **legs_frames()
        )
        pinv = WholeBodyController(MODEL, VEL, method="pinv", **legs_frames())
        pinv.config.update(q)
        t = perturbed_targets(pinv, rng, 2e-3)
        ref = pinv.step(q, support, t)
        out = exact.step(q, support, t)
        assert out.method == f"qp/{solver}"
        p = exact.last_problem
        assert np.min(np.r_[out.qdot - p.lower, p.upper - out.qdot]) > 1e-2  # no bound active
        assert np.abs(out.qdot - ref.qdot).max() <= 1e-6
        assert out.task_residual <= 1e-6
        # with the default damping the QP equals the damped weighted pseudo-inverse
        out_d = damped.step(q, support, t)
        if support != "double":
            ref_d = damped_velocity(
                damped.last_jacobian, out_d.task_velocity, damped.params.damping, damped.weights
            )
            assert np.abs(out_d.qdot - ref_d).max() <= 1e-6
        assert np.abs(out_d.qdot - ref.qdot).max() <= 1e-3 * max(1.0, np.abs(ref.qdot).max())


def test_output_is_4_12() -> None:
    wbc = WholeBodyController(MODEL, VEL, **legs_frames())
    wbc.config.update(Q_HOME)
    t = perturbed_targets(wbc, np.random.default_rng(1), 1e-3)
    out = wbc.step(Q_HOME, "left", t)
    assert np.allclose(out.dq, out.qdot * wbc.params.gain_time, rtol=0, atol=1e-15)
    assert np.allclose(out.q_ref, Q_HOME[7:] + out.dq, rtol=0, atol=1e-15)
    assert out.base_side == "left" and wbc.stats.ticks == 1


def squat(method: str, support: str, ticks: int = 2000) -> dict[str, np.ndarray]:
    """The squat of 4.2 tracked kinematically: CoM z = h0 + A sin(2πt/T), A = 2 cm, T = 2 s, x/y held.

    Joints integrate q_ref (δt = dt = 1 ms); the left sole stays fixed (stance-fixed kinematics).
    """
    params = WbcParameters(gain_time=DT, control_period=DT)
    wbc = WholeBodyController(MODEL, VEL, params, method=method, **legs_frames())
    wbc.config.update(Q_HOME)
    t = WbcTargets.hold(wbc.config)
    c0 = t.com_position.copy()
    feet0 = {s: wbc.config.sole_position[s].copy() for s in ("left", "right")}
    sole = wbc.config.sole("left").copy()
    q = Q_HOME.copy()
    ref, com = np.zeros((ticks, 3)), np.zeros((ticks, 3))
    foot_err = 0.0
    for k in range(ticks):
        t.com_position = c0 + np.array([0.0, 0.0, 0.02 * np.sin(2 * np.pi * k * DT / 2.0)])
        ref[k], com[k] = t.com_position, wbc.config.update(q).com
        foot_err = max(foot_err, float(np.abs(wbc.config.sole_position["right"] - feet0["right"]).max()))
        out = wbc.step(q, support, t)
        q = stance_fixed_configuration(MODEL, out.q_ref, "left", sole)
    return {"ref": ref, "com": com, "foot_err": np.array(foot_err)}


@pytest.mark.parametrize("method,support", [("pinv", "left"), ("qp", "double")])
def test_squat_4_2_tracked_kinematically(method: str, support: str) -> None:
    """z error follows the discrete first-order loop e_{k+1} = (1 - k_zc dt) e_k + Δr_k; x, y held."""
    res = squat(method, support)
    err = res["ref"] - res["com"]
    k_z = 75.0
    e_ref = np.zeros(err.shape[0])
    r = res["ref"][:, 2]
    for k in range(1, e_ref.shape[0]):
        e_ref[k] = (1.0 - k_z * DT) * e_ref[k - 1] + (r[k] - r[k - 1])
    assert np.abs(err[:, 2] - e_ref).max() <= 2e-6
    # steady-state lag amplitude of the discrete loop: |1 - H(e^{jΩdt})| A, H = K dt / (z - 1 + K dt)
    z = np.exp(1j * 2 * np.pi / 2.0 * DT)
    amp = abs(1 - k_z * DT / (z - 1 + k_z * DT)) * 0.02
    assert abs(np.abs(err[1000:, 2]).max() - amp) <= 0.01 * amp
    assert amp < 1e-3  # "small error": under a millimetre
    assert np.abs(err[:, :2]).max() <= 2e-6  # x, y held
    assert float(res["foot_err"]) <= 1e-6  # the second foot stays where it stood


@pytest.mark.parametrize("method", ["qp", "pinv"])
def test_driven_into_the_knee_limit(method: str) -> None:
    """1000 ticks with an unreachable CoM height and velocity limits halved (single support).

    The QP keeps every joint inside its range and under its velocity limit at every tick; the plain
    pseudo-inverse crosses them (the knee straightens through the singularity).
    """
    scale = 0.5
    params = WbcParameters(gain_time=DT, control_period=DT, velocity_limit_scale=scale)
    wbc = WholeBodyController(MODEL, VEL, params, method=method, **legs_frames())
    wbc.config.update(Q_HOME)
    t = WbcTargets.hold(wbc.config)
    t.com_position = t.com_position + np.array([0.0, 0.0, 0.2])
    sole = wbc.config.sole("left").copy()
    lo, hi = wbc.config.lower, wbc.config.upper
    q = Q_HOME.copy()
    pos_violation = vel_violation = -np.inf
    near_limit = np.inf
    vel_active = 0
    for _ in range(1000):
        out = wbc.step(q, "left", t)
        rate = np.abs(out.q_ref - q[7:]) / DT
        pos_violation = max(pos_violation, float(np.max(np.r_[lo - out.q_ref, out.q_ref - hi])))
        vel_violation = max(vel_violation, float(np.max(rate - scale * VEL)))
        vel_active += int(np.any(rate >= scale * VEL * (1 - 1e-9)))
        near_limit = min(near_limit, float(np.min(np.r_[out.q_ref - lo, hi - out.q_ref])))
        q = stance_fixed_configuration(MODEL, out.q_ref, "left", sole)
    if method == "qp":
        assert pos_violation <= 1e-9
        assert vel_violation <= 1e-9
        assert near_limit <= 0.01  # a joint was driven to its limit (the knee, ~0 rad)
        assert vel_active >= 50  # and velocity limits were active
        assert wbc.stats.fallbacks == 0
    else:
        assert pos_violation > 0.1 or vel_violation > 1.0


def test_qp_failure_falls_back_and_is_counted() -> None:
    # a ZMP margin wider than the feet leaves an empty support polygon: the QP is infeasible
    feet = {s: FootRectangle(-0.08, 0.13, -0.07, 0.07) for s in ("left", "right")}
    zc = ZmpConstraint(feet, margin=1.0)
    wbc = WholeBodyController(MODEL, VEL, zmp_constraint=zc, **legs_frames())
    wbc.config.update(Q_HOME)
    t = WbcTargets.hold(wbc.config)
    out = wbc.step(Q_HOME, "left", t)
    assert out.method == "pinv(fallback)" and wbc.stats.fallbacks == 1 and wbc.stats.qp_failures == 1
    assert np.isfinite(out.q_ref).all()
    strict = WholeBodyController(MODEL, VEL, zmp_constraint=zc, fallback="raise", **legs_frames())
    with pytest.raises(QpSolveError) as info:
        strict.step(Q_HOME, "left", t)
    assert info.value.problem.G is not None and strict.stats.qp_failures == 1


def test_bad_inputs_raise_typed_errors() -> None:
    wbc = WholeBodyController(MODEL, VEL, **legs_frames())
    wbc.config.update(Q_HOME)
    t = WbcTargets.hold(wbc.config)
    with pytest.raises(WbcInputError, match="support"):
        wbc.step(Q_HOME, "up", t)
    with pytest.raises(WbcInputError, match="com_position must be finite"):
        t.com_position = np.array([0.0, np.nan, 0.5])
    with pytest.raises(WbcInputError, match="right_foot_rotation must be a rotation"):
        t.right_foot_rotation = 2 * np.eye(3)
    with pytest.raises(WbcInputError, match=r"com_xy_velocity must have shape \(2,\)"):
        t.com_xy_velocity = np.zeros(3)
    with pytest.raises(WbcInputError, match="gain_time must be < 2 / max gain"):
        WbcParameters(gain_time=0.015)
    with pytest.raises(WbcInputError, match="method"):
        WholeBodyController(MODEL, VEL, method="ik", **legs_frames())
    with pytest.raises(WbcInputError, match=r"velocity_limits must have shape \(12,\)"):
        WholeBodyController(MODEL, VEL[:6], **legs_frames())
    t.com_position[0] = np.nan  # in-place edits bypass assignment checks but not the tick's check
    with pytest.raises(WbcInputError, match="targets must be finite"):
        wbc.step(Q_HOME, "left", t)


@pytest.mark.parametrize("method", ["pinv", "qp"])
def test_per_call_double_support_base_equals_parameter(method: str) -> None:
    """``step(..., base=side)`` is the same controller as ``double_support_base=side``."""
    rng = np.random.default_rng(5)
    q = Q_HOME.copy()
    q[7:] += rng.uniform(-0.03, 0.03, 12)
    by_param = WholeBodyController(
        MODEL, VEL, WbcParameters(double_support_base="right"), method=method, **legs_frames()
    )
    per_call = WholeBodyController(MODEL, VEL, WbcParameters(), method=method, **legs_frames())
    by_param.config.update(q)
    t = perturbed_targets(by_param, rng, 1e-3)
    ref = by_param.step(q, "double", t)
    out = per_call.step(q, "double", t, base="right")
    assert out.base_side == "right" == ref.base_side
    assert np.abs(out.qdot - ref.qdot).max() <= 1e-9
    # the right-foot base differs from the default left-foot base (the just-landed foot slides)
    left = per_call.step(q, "double", t)
    assert left.base_side == "left"
    with pytest.raises(WbcInputError, match="base"):
        per_call.step(q, "double", t, base="middle")


def test_step_validates_q_and_targets() -> None:
    """Issue 13 item 13: typed errors naming the argument (and q's shape), not AttributeError."""
    wbc = WholeBodyController(MODEL, VEL, **legs_frames())
    wbc.config.update(Q_HOME)
    t = WbcTargets.hold(wbc.config)
    with pytest.raises(WbcInputError, match="targets must be a WbcTargets, got NoneType"):
        wbc.step(Q_HOME, "left", None)  # type: ignore[arg-type]
    with pytest.raises(WbcInputError, match=r"q must be a numeric array of shape \(19,\)"):
        wbc.step("abc", "left", t)  # type: ignore[arg-type]
    with pytest.raises(WbcInputError, match=r"q must have shape \(19,\), got \(18,\)"):
        wbc.step(Q_HOME[:18], "left", t)
    bad = Q_HOME.copy()
    bad[9] = np.inf
    with pytest.raises(WbcInputError, match="q must be finite"):
        wbc.step(bad, "left", t)
    assert wbc.stats.ticks == 0
    # a list is accepted as q and gives the same command as the array
    out_list = wbc.step(list(Q_HOME), "left", t)
    out_arr = WholeBodyController(MODEL, VEL, **legs_frames()).step(Q_HOME, "left", t)
    assert np.array_equal(out_list.q_ref, out_arr.q_ref)
