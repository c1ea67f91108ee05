"""Planning in the stance heading (turning): plan_in_heading against the straight plan rotated by an
explicit rotation matrix, and against the LIPM integrated by solve_ivp in the world frame."""

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from test_lipm_opt_replan import STATE

from lipm_opt import GaitParameters, InvalidParameterError, plan_step, plan_stop
from lipm_opt.replan import HeadingPlan, plan_in_heading

STRAIGHT = STATE  # the straight-walk state of test_lipm_opt_replan
OFFSET = np.array([1.3, -0.4])  # the turned walk is somewhere else in the world


def rz(psi):
    return np.array([[math.cos(psi), -math.sin(psi)], [math.sin(psi), math.cos(psi)]])


def world_state(psi):
    """STRAIGHT seen in the world after a yaw ψ about the origin and a shift OFFSET."""
    r = rz(psi)
    sw = np.asarray(STRAIGHT["swing_start"])
    return {
        "com_pos": r @ STRAIGHT["com_pos"] + OFFSET,
        "com_vel": r @ STRAIGHT["com_vel"],
        "stance_zmp": r @ STRAIGHT["stance_zmp"] + OFFSET,
        "stance_side": "left",
        "swing_start": np.r_[r @ sw[:2] + OFFSET, sw[2]],
        "t0": STRAIGHT["t0"],
    }


@pytest.mark.parametrize("policy", ["measured", "thesis"])
@pytest.mark.parametrize("psi", [0.35, -1.1, 2.9])
def test_rotated_plan_is_the_straight_plan_rotated(policy, psi):
    gait = GaitParameters(velocity_policy=policy, n_preview=3)
    straight = plan_step(gait, **STRAIGHT, swing_yaw=(-0.05, 0.1))
    turned = plan_in_heading(psi, gait, **world_state(psi), swing_yaw=(psi - 0.05, psi + 0.1))
    assert isinstance(turned, HeadingPlan)
    r = rz(psi)
    # Plan-frame quantities agree up to the offset's translation (the planner is shift-equivariant).
    np.testing.assert_allclose(turned.step_length, straight.step_length, atol=1e-12)
    np.testing.assert_allclose(turned.shifts, straight.shifts, atol=1e-12)
    assert turned.feasible == straight.feasible and turned.duration == straight.duration
    np.testing.assert_allclose(turned.footholds, straight.footholds @ r.T + OFFSET, atol=1e-12)
    np.testing.assert_allclose(turned.landing, r @ straight.landing + OFFSET, atol=1e-12)
    np.testing.assert_allclose(turned.com_ref_velocity0, r @ straight.com_ref_velocity0, atol=1e-12)
    ts = np.linspace(STRAIGHT["t0"], straight.end + 0.5, 37)
    np.testing.assert_allclose(turned.zmp(ts), straight.zmp(ts) @ r.T + OFFSET, atol=1e-12)
    for k, (a, b) in enumerate(zip(turned.com(ts), straight.com(ts), strict=True)):
        np.testing.assert_allclose(a, b @ r.T + (OFFSET if k == 0 else 0.0), atol=1e-11)
    for k, (a, b) in enumerate(zip(turned.swing(ts), straight.swing(ts), strict=True)):
        np.testing.assert_allclose(a[:, :2], b[:, :2] @ r.T + (OFFSET if k == 0 else 0.0), atol=1e-11)
        np.testing.assert_allclose(a[:, 2], b[:, 2], atol=1e-14)
    ya, yb = turned.swing_yaw(ts), straight.swing_yaw(ts)
    np.testing.assert_allclose(ya[0], yb[0] + psi, atol=1e-14)
    np.testing.assert_allclose(ya[1:], yb[1:], atol=1e-14)
    sw = turned.swing_trajectory
    assert sw.duration == gait.swing_duration and sw.landing_yaw == pytest.approx(psi + 0.1)
    np.testing.assert_allclose(sw.evaluate(sw.touchdown)[0][0, :2], turned.landing, atol=1e-12)


def test_rotated_plan_is_lipm_in_world_and_steps_along_heading():
    """World-frame check independent of any rotation code: (2.9) integrated in the world, and the
    foot advancing d_ss + Δx along the heading with the lateral shift across it."""
    psi = 0.6
    gait = GaitParameters(velocity_policy="measured")
    st = world_state(psi)
    plan = plan_in_heading(psi, gait, **st)
    w = gait.omega
    knots = plan.zmp_trajectory.knots
    y = np.r_[st["com_pos"], st["com_vel"]]
    for a, b in itertools.pairwise(knots):
        ts = np.linspace(a, b, 5)
        rhs = lambda t, s: np.r_[s[2:], w * w * (s[:2] - plan.zmp(t)[0])]  # noqa: E731
        ode = solve_ivp(rhs, (a, b), y, t_eval=ts, method="DOP853", rtol=1e-12, atol=1e-13)
        pos, vel, _ = plan.com(ts)
        np.testing.assert_allclose(ode.y[:2].T, pos, atol=1e-6)
        np.testing.assert_allclose(ode.y[2:].T, vel, atol=1e-6)
        y = ode.y[:, -1]
    fwd = np.array([math.cos(psi), math.sin(psi)])
    left = np.array([-math.sin(psi), math.cos(psi)])
    step = plan.landing - st["stance_zmp"]
    assert step @ fwd == pytest.approx(gait.single_support_length + plan.step_length[0], abs=1e-12)
    assert step @ left == pytest.approx(plan.step_length[1], abs=1e-12)
    # default swing yaw: the foot keeps the heading
    np.testing.assert_allclose(plan.swing_yaw([2.0, 2.5, 3.0])[0], psi, atol=1e-14)


def test_rotated_stop_plan():
    psi = -0.4
    gait = GaitParameters(velocity_policy="thesis", step_width=0.15)
    st = world_state(psi)
    straight = plan_stop(gait, **STRAIGHT, stance_foot=STRAIGHT["stance_zmp"], stop_step_length=0.25)
    turned = plan_in_heading(
        psi, gait, **st, stop=True, stance_foot=st["stance_zmp"], stop_step_length=0.25
    )
    r = rz(psi)
    assert turned.is_stop
    ts = np.linspace(2.0, turned.end + 1.0, 23)
    np.testing.assert_allclose(turned.zmp(ts), straight.zmp(ts) @ r.T + OFFSET, atol=1e-12)
    np.testing.assert_allclose(turned.com(ts)[0], straight.com(ts)[0] @ r.T + OFFSET, atol=1e-11)
    np.testing.assert_allclose(turned.landing, r @ straight.landing + OFFSET, atol=1e-12)


def test_zero_heading_is_the_straight_plan():
    gait = GaitParameters()
    a = plan_step(gait, **STRAIGHT)
    b = plan_in_heading(0.0, gait, **STRAIGHT)
    ts = np.linspace(2.0, a.end, 11)
    assert np.array_equal(a.zmp(ts), b.zmp(ts)) and np.array_equal(a.footholds, b.footholds)
    assert all(np.array_equal(u, v) for u, v in zip(a.com(ts), b.com(ts), strict=True))


@pytest.mark.parametrize("bad", [math.nan, math.inf, "x"])
def test_bad_heading(bad):
    with pytest.raises(InvalidParameterError, match="heading"):
        plan_in_heading(bad, GaitParameters(), **STRAIGHT)
