"""Replanning (4.3.1.1, 4.3.1.2): plan_step / plan_stop against quadrature and solve_ivp."""

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from lipm_opt import GaitParameters, InvalidParameterError, plan_step, plan_stop
from lipm_opt.step_length import _cached_model

STATE = {
    "com_pos": (-0.075, 0.02),
    "com_vel": (0.38, 0.31),
    "stance_zmp": (0.0, 0.1),
    "stance_side": "left",
    "swing_start": (-0.2, -0.1, 0.0),
    "t0": 2.0,
}


def quad_xu0(plan, omega, d):
    zmp = plan.zmp_trajectory
    f = lambda tau: omega * math.exp(-omega * (tau - plan.t0)) * plan.zmp(tau)[0, d]  # noqa: E731
    total = sum(quad(f, a, b, epsabs=1e-14, epsrel=1e-13)[0] for a, b in itertools.pairwise(zmp.knots))
    return total + zmp.final[d] * math.exp(-omega * (zmp.end - plan.t0))


def ode_check(plan, omega, y0, atol=1e-6):
    """Integrate (2.9) in x and y from y0 = (x, y, vx, vy) knot to knot; compare with plan.com."""
    knots = plan.zmp_trajectory.knots
    y = np.asarray(y0, dtype=float)
    for a, b in itertools.pairwise(knots):
        ts = np.linspace(a, b, 6)
        rhs = lambda t, s: np.concatenate([s[2:], omega**2 * (s[:2] - plan.zmp(t)[0])])  # noqa: E731
        ode = solve_ivp(rhs, (a, b), y, t_eval=ts, method="DOP853", rtol=1e-12, atol=1e-13)
        pos, vel, _ = plan.com(ts)
        np.testing.assert_allclose(ode.y[:2].T, pos, atol=atol)
        np.testing.assert_allclose(ode.y[2:].T, vel, atol=atol)
        y = ode.y[:, -1]
    return y


def test_measured_policy_starts_at_measured_state_and_is_bounded():
    gait = GaitParameters()
    plan = plan_step(gait, **STATE)
    w = gait.omega
    pos, vel, acc = plan.com(STATE["t0"])
    np.testing.assert_allclose(pos[0], STATE["com_pos"], atol=1e-14)
    np.testing.assert_allclose(vel[0], STATE["com_vel"], atol=1e-13)
    np.testing.assert_allclose(plan.com_ref_velocity0, STATE["com_vel"])
    np.testing.assert_allclose(acc[0], w * w * (pos[0] - plan.zmp(STATE["t0"])[0]), atol=1e-12)
    for d in range(2):
        assert quad_xu0(plan, w, d) == pytest.approx(
            STATE["com_pos"][d] + STATE["com_vel"][d] / w, abs=1e-9
        )
    y_end = ode_check(plan, w, [*STATE["com_pos"], *STATE["com_vel"]])
    np.testing.assert_allclose(y_end[:2] + y_end[2:] / w, plan.zmp_trajectory.final, atol=1e-6)
    assert plan.feasible and np.all(plan.violation == 0.0)
    assert plan.step_length[1] < 0  # left stance: the ZMP moves right
    assert plan.stance_sides == ("left", "right", "left")


def test_footholds_landing_and_swing():
    gait = GaitParameters(n_preview=4, swing_height=0.04)
    plan = plan_step(gait, **STATE)
    t0, T = STATE["t0"], gait.period
    for k in range(4):
        np.testing.assert_allclose(plan.zmp(t0 + (k + 1) * T)[0], plan.footholds[k], atol=1e-12)
    np.testing.assert_allclose(plan.landing, plan.footholds[0])
    dx, dy = plan.step_length
    np.testing.assert_allclose(
        plan.footholds[0], np.array(STATE["stance_zmp"]) + np.array([0.05 + dx, dy]), atol=1e-14
    )
    np.testing.assert_allclose(
        plan.footholds[1, 1], STATE["stance_zmp"][1], atol=1e-12
    )  # back on the left
    assert plan.duration == T and plan.swing_duration == pytest.approx(0.9)
    p, v, _ = plan.swing(np.array([t0, t0 + 0.45, t0 + 0.9, t0 + 1.0]))
    np.testing.assert_allclose(p[0], STATE["swing_start"], atol=1e-15)
    assert p[1, 2] == pytest.approx(0.04, abs=1e-14)
    np.testing.assert_allclose(p[2:, :2], [plan.landing, plan.landing], atol=1e-12)
    np.testing.assert_allclose(v[[0, 2, 3]], 0.0, atol=1e-12)
    yaw = plan.swing_yaw(t0 + 0.5)[0]
    assert yaw[0] == 0.0


def test_thesis_policy_derived_offset_gives_desired_step():
    """(4.15) parameterised by the desired step: exact (Δx, Δy) for several gaits, position matched."""
    for period, ratio, dss, height in [
        (1.0, 0.1, 0.05, 0.59),
        (0.8, 0.2, 0.03, 0.59),
        (1.3, 0.15, 0.08, 0.7),
    ]:
        gait = GaitParameters(
            period=period,
            double_support_ratio=ratio,
            single_support_length=dss,
            com_height=height,
            step_length=0.18,
            step_width=0.19,
            velocity_policy="thesis",
        )
        plan = plan_step(gait, **STATE)
        assert plan.step_length == pytest.approx((0.18, -0.19), abs=1e-12)
        pos, vel, _ = plan.com(STATE["t0"])
        np.testing.assert_allclose(pos[0], STATE["com_pos"], atol=1e-14)
        np.testing.assert_allclose(vel[0], plan.com_ref_velocity0, atol=1e-13)
        assert not np.allclose(vel[0], STATE["com_vel"])
        w = gait.omega
        for d in range(2):  # bounded for its own (designed) initial state
            assert quad_xu0(plan, w, d) == pytest.approx(pos[0, d] + vel[0, d] / w, abs=1e-9)


def test_thesis_policy_literal_offsets():
    """Literal (4.15) offsets: x_u*(0) = x_zmp(0) + (0.0175, -0.0043), Δ ≈ (0.19, -0.21) at T = 1 s."""
    gait = GaitParameters(velocity_policy="thesis", thesis_offsets=(0.0175, 0.0043))
    plan = plan_step(gait, **STATE)
    w = gait.omega
    assert quad_xu0(plan, w, 0) == pytest.approx(0.0175, abs=1e-9)
    assert quad_xu0(plan, w, 1) == pytest.approx(0.1 - 0.0043, abs=1e-9)
    assert plan.step_length[0] == pytest.approx(0.19, abs=0.01)
    assert plan.step_length[1] == pytest.approx(-0.21, abs=0.01)
    expected_v = w * (np.array([0.0175, 0.1 - 0.0043]) - np.array(STATE["com_pos"]))
    np.testing.assert_allclose(plan.com_ref_velocity0, expected_v, atol=1e-13)
    # the hidden gain: the same offsets at T = 0.8 s give a much shorter step
    short = plan_step(
        GaitParameters(period=0.8, velocity_policy="thesis", thesis_offsets=(0.0175, 0.0043)), **STATE
    )
    assert short.step_length[0] < 0.05


def test_bounds_clip_and_report_violation():
    gait = GaitParameters(step_length_bounds=(0.0, 0.3), step_width_bounds=(0.15, 0.25))
    fast = {**STATE, "com_vel": (0.9, 0.31)}  # needs a very long step
    plan = plan_step(gait, **fast)
    w = gait.omega
    assert plan.step_length[0] == pytest.approx(0.3)
    assert not plan.feasible
    measured = np.array(fast["com_pos"]) + np.array(fast["com_vel"]) / w
    xu_plan = np.array([quad_xu0(plan, w, d) for d in range(2)])
    np.testing.assert_allclose(plan.violation, xu_plan - measured, atol=1e-9)
    assert plan.violation[0] < -0.1  # x: the longest allowed step is not enough, reported
    assert abs(plan.violation[1]) <= 1e-15  # y: reachable, exact
    assert -0.25 <= plan.step_length[1] <= -0.15
    # the reference starts at the measured position with the velocity of its own x_u*(0)
    pos, vel, _ = plan.com(fast["t0"])
    np.testing.assert_allclose(pos[0], fast["com_pos"], atol=1e-14)
    np.testing.assert_allclose(vel[0], w * (xu_plan - np.array(fast["com_pos"])), atol=1e-8)
    ode_check(plan, w, [*pos[0], *vel[0]])


def test_free_period_plan_with_ipopt():
    """A push forward: with T free in [0.6, 1.4] s the step stays inside its reach, exactly bounded."""
    gait = GaitParameters(
        step_length_bounds=(0.0, 0.3), step_width_bounds=(0.1, 0.3), period_bounds=(0.6, 1.4)
    )
    state = {**STATE, "com_vel": (0.44, 0.30)}
    fixed = plan_step(
        GaitParameters(step_length_bounds=(0.0, 0.3), step_width_bounds=(0.1, 0.3)), **state
    )
    assert not fixed.feasible  # at T = 1 s the reach bound is violated
    plan = plan_step(gait, **state)
    w = gait.omega
    assert 0.6 <= plan.duration < 1.0 and plan.feasible
    assert 0.0 <= plan.step_length[0] <= 0.3 + 1e-12 and 0.1 - 1e-12 <= -plan.step_length[1] <= 0.3
    for d in range(2):
        assert quad_xu0(plan, w, d) == pytest.approx(
            state["com_pos"][d] + state["com_vel"][d] / w, abs=1e-9
        )
    assert plan.swing_duration == pytest.approx(0.9 * plan.duration)
    np.testing.assert_allclose(plan.zmp(plan.t0 + plan.duration)[0], plan.landing, atol=1e-12)
    pos, vel, _ = plan.com(plan.t0)
    np.testing.assert_allclose(vel[0], state["com_vel"], atol=1e-12)
    ode_check(plan, w, [*pos[0], *vel[0]])


@pytest.mark.parametrize("policy", ["measured", "thesis"])
def test_stop_plan_brings_com_to_rest_between_the_feet(policy):
    # Stopping from 0.38 m/s in one step takes a 0.86 m step: widen the default reach (0.8, 0.6).
    gait = GaitParameters(velocity_policy=policy, stop_transfer_time=0.4, reach=(1.0, 1.0))
    plan = plan_stop(gait, **STATE)
    assert plan.feasible
    w = gait.omega
    mid = 0.5 * (np.array(STATE["stance_zmp"]) + plan.landing)
    np.testing.assert_allclose(plan.zmp_trajectory.final, mid, atol=1e-14)
    assert plan.is_stop and plan.duration == pytest.approx(0.9 + 0.4)
    pos0, vel0, _ = plan.com(STATE["t0"])
    np.testing.assert_allclose(pos0[0], STATE["com_pos"], atol=1e-14)
    for d in range(2):
        assert quad_xu0(plan, w, d) == pytest.approx(pos0[0, d] + vel0[0, d] / w, abs=1e-9)
    y_end = ode_check(plan, w, [*pos0[0], *vel0[0]])
    np.testing.assert_allclose(y_end[:2] + y_end[2:] / w, mid, atol=1e-6)
    pos, vel, _ = plan.com(plan.end + 10.0)
    np.testing.assert_allclose(pos[0], mid, atol=1e-6)
    np.testing.assert_allclose(vel[0], 0.0, atol=1e-6)
    if policy == "thesis":
        np.testing.assert_allclose(plan.landing, [0.0, 0.1 - 0.2], atol=1e-12)  # feet side by side
    else:
        np.testing.assert_allclose(vel0[0], STATE["com_vel"], atol=1e-13)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"period": 0.0}, "period"),
        ({"double_support_ratio": 1.0}, "double_support_ratio"),
        ({"double_support_ratio": -0.1}, "double_support_ratio"),
        ({"n_preview": 0}, "n_preview"),
        ({"com_height": 0.0}, "com_height"),
        ({"swing_height": -0.01}, "swing_height"),
        ({"step_width": -0.2}, "step_width"),
        ({"step_length": math.nan}, "step_length"),
        ({"velocity_policy": "psychic"}, "velocity_policy"),
        ({"thesis_offsets": (0.01,)}, "thesis_offsets"),
        ({"step_length_bounds": (0.3, 0.1)}, "step_length_bounds"),
        ({"step_width_bounds": (-0.1, 0.2)}, "step_width_bounds"),
        ({"period_bounds": (0.0, 1.0)}, "period_bounds"),
        ({"stop_transfer_time": 0.0}, "stop_transfer_time"),
    ],
)
def test_bad_gait(kwargs, name):
    with pytest.raises(InvalidParameterError, match=name) as info:
        GaitParameters(**kwargs)
    assert isinstance(info.value, ValueError) and "must be" in str(info.value)


@pytest.mark.parametrize(
    ("override", "name"),
    [
        ({"com_pos": (math.nan, 0.0)}, "com_pos"),
        ({"com_vel": (0.0, math.inf)}, "com_vel"),
        ({"com_vel": (0.0,)}, "com_vel"),
        ({"stance_zmp": (0.0, 0.1, 0.0)}, "stance_zmp"),
        ({"stance_side": "middle"}, "stance_side"),
        ({"swing_start": (0.0, 0.0)}, "swing_start"),
        ({"t0": math.inf}, "t0"),
    ],
)
def test_bad_plan_inputs(override, name):
    for planner in (plan_step, plan_stop):
        with pytest.raises(InvalidParameterError, match=name):
            planner(GaitParameters(), **{**STATE, **override})
    plan = plan_step(GaitParameters(), **STATE)
    with pytest.raises(InvalidParameterError, match="t must be"):
        plan.com(STATE["t0"] - 0.5)


def test_reach_rule_from_rest_and_absurd_requests():
    """Issue 13 item 5: from rest the measured plan used to be a 4.87 m sideways step, feasible."""
    rest = {**STATE, "com_pos": (0.0, 0.0), "com_vel": (0.0, 0.0), "t0": 0.0}
    gait = GaitParameters()
    unbounded = GaitParameters(reach=(1.0, 1.0), step_width_bounds=None)
    plan = plan_step(gait, **rest)
    # The affine map (2.33) solved by hand: the clipped shift leaves exactly this violation.
    model = _cached_model(3, 1.0, 0.1, gait.omega, False, 0.0)
    cy = model.reductions["alternating"].xu_coeffs
    dy_free = (0.0 - cy[0] * 0.1 - cy[1] * 0.0) / cy[2]
    assert dy_free < -4.8  # what the old planner executed
    assert plan.step_length[1] == pytest.approx(-0.6, abs=1e-15) and not plan.feasible
    assert plan.violation[1] == pytest.approx(cy[2] * (-0.6 - dy_free), rel=1e-12)
    assert np.all(np.isfinite(plan.footholds)) and np.abs(plan.footholds - (0.0, 0.1)).max() < 2.0
    assert not plan_step(unbounded, **rest).feasible  # still 4.87 m: beyond 1 m as well
    thesis = plan_step(GaitParameters(velocity_policy="thesis"), **rest)
    assert thesis.feasible and thesis.step_length == pytest.approx((0.2, -0.2), abs=1e-12)
    fast = plan_step(gait, **{**rest, "com_vel": (5.0, 0.0)})
    assert not fast.feasible and fast.step_length[0] == pytest.approx(0.8, abs=1e-15)
    stop = plan_stop(gait, **{**rest, "com_vel": (3.0, 0.0)})
    assert not stop.feasible and stop.step_length[0] == pytest.approx(0.8, abs=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"period": 0.01}, "period"),
        ({"period": True}, "period"),
        ({"step_length": 5.0}, "step_length"),
        ({"step_length": "0.2"}, "step_length"),
        ({"step_width": 1e308}, "step_width"),
        ({"single_support_length": 1e308}, "single_support_length"),
        ({"com_height": 1e308}, "com_height"),
        ({"gravity": 1e308}, "gravity"),
        ({"n_preview": 10**9}, "n_preview"),
        ({"thesis_offsets": (1e308, 0.0)}, "thesis_offsets"),
        ({"double_support_ratio": 0.999999}, "double_support_ratio"),
        ({"reach": (5.0, 0.5)}, "reach"),
        ({"step_length_bounds": (0.0, 3.0)}, "step_length_bounds"),
    ],
)
def test_bad_gait_physical_ranges(kwargs, name):
    with pytest.raises(InvalidParameterError, match=rf"^{name}(\[\d\])? must be"):
        GaitParameters(**kwargs)


@pytest.mark.parametrize(
    "override",
    [
        {"com_pos": (1e308, 0.0)},
        {"com_pos": (True, 0.0)},
        {"com_pos": "ab"},
        {"com_vel": (11.0, 0.0)},
        {"stance_zmp": (0.0, 1e308)},
        {"swing_start": (0.0, 0.0, 1e308)},
    ],
)
def test_plan_inputs_physical_ranges(override):
    """Issue 13 item 3: 1e308 positions gave feasible True with NaN / inf footholds."""
    name = next(iter(override))
    for planner in (plan_step, plan_stop):
        with pytest.raises(InvalidParameterError, match=rf"^{name} must be a sequence"):
            planner(GaitParameters(), **{**STATE, **override})
