"""Feedback stepping (lipm_opt.feedback): mid-step replans against quadrature of (2.16), solve_ivp
of the LIPM (2.9) from the measured state, an independent case I ZMP, and the stated bounds."""

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.interpolate import CubicHermiteSpline

from lipm_opt import GaitParameters, InvalidParameterError, plan_step, plan_stop
from lipm_opt.feedback import (
    Replanner,
    SpeedProfile,
    SteppingLimits,
    period_for_speed,
    retarget_swing,
)

# A walk of T = 0.8 s, r = 0.2: the thesis-policy plan gives the undisturbed mid-step states.
GAIT = GaitParameters(n_preview=3, period=0.8, double_support_ratio=0.2, step_length=0.2, step_width=0.2)
NOMINAL = plan_step(
    GaitParameters(n_preview=3, period=0.8, double_support_ratio=0.2, step_length=0.2,
                   step_width=0.2, velocity_policy="thesis"),
    (0.0, 0.05), (0.3, -0.1), (0.1, 0.1), "left", (-0.1, -0.1, 0.0), 0.0,
)  # fmt: skip
STANCE = (0.1, 0.1)
LIMITS = SteppingLimits()  # forward 0.4, back 0.2, width [0.1, 0.4], 2 m/s, T in [0.3, 2] s


def mid_state(t, dv=(0.0, 0.0)):
    """The nominal plan's state at t, with a velocity change dv [m/s] (a push)."""
    p, v, _ = NOMINAL.com(t)
    sp, sv, sa = NOMINAL.swing(t)
    return {
        "t": t,
        "com_pos": p[0],
        "com_vel": v[0] + np.asarray(dv),
        "zmp": NOMINAL.zmp(t)[0],
        "stance_zmp": STANCE,
        "stance_side": "left",
        "remaining": GAIT.swing_duration - t,
        "elapsed": t,
        "swing_pos": sp[0],
        "swing_vel": sv[0],
        "swing_acc": sa[0],
    }


def quad_xu(plan, omega, d):
    """x_u*(t0) = ω ∫ e^{-ω(τ - t0)} x_zmp(τ) dτ (2.16) by adaptive quadrature, piece by piece."""
    zmp = plan.zmp_trajectory
    f = lambda tau: omega * math.exp(-omega * (tau - plan.t0)) * plan.zmp(tau)[0, d]  # noqa: E731
    total = sum(quad(f, a, b, epsabs=1e-14, epsrel=1e-13)[0] for a, b in itertools.pairwise(zmp.knots))
    return total + zmp.final[d] * math.exp(-omega * (zmp.end - plan.t0))


def ode(plan, omega, y0, t_end, atol):
    """Integrate (2.9) from y0 = (x, y, vx, vy) at plan.t0 knot to knot up to t_end; compare the
    plan's CoM on the way; return the final state."""
    knots = [k for k in plan.zmp_trajectory.knots if k < t_end] + [t_end]
    y = np.asarray(y0, dtype=float)
    for a, b in itertools.pairwise(knots):
        ts = np.linspace(a, b, 5)
        rhs = lambda t, s: np.concatenate([s[2:], omega**2 * (s[:2] - plan.zmp(t)[0])])  # noqa: E731
        sol = solve_ivp(rhs, (a, b), y, t_eval=ts, method="DOP853", rtol=1e-12, atol=1e-13)
        pos, vel, _ = plan.com(ts)
        np.testing.assert_allclose(sol.y[:2].T, pos, atol=atol)
        np.testing.assert_allclose(sol.y[2:].T, vel, atol=atol)
        y = sol.y[:, -1]
    return y


def check_bounds(plan, limits, state, side_sign=-1.0):
    steps = plan.steps
    assert np.all(steps[:, 0] <= limits.step_forward + 1e-12)
    assert np.all(steps[:, 0] >= -limits.step_backward - 1e-12)
    widths = side_sign * steps[:, 1] * (-1.0) ** np.arange(len(steps))
    assert np.all(widths >= limits.min_width - 1e-12)  # no cross-over
    assert np.all(widths <= limits.max_width + 1e-12)
    reach = limits.max_swing_speed * plan.remaining
    assert np.all(np.abs(plan.landing - np.asarray(state["swing_pos"][:2])) <= reach + 1e-12)
    np.testing.assert_allclose(plan.footholds[0] - np.asarray(state["stance_zmp"]), steps[0], atol=1e-14)


def test_replan_matches_the_step_plan_when_undisturbed():
    """From the state a plan_step plan predicts, a mid-step replan (a different code path: the
    shortened first piece) finds the same footholds and the same CoM."""
    gait = GaitParameters(n_preview=3)
    plan = plan_step(gait, (-0.075, 0.02), (0.38, 0.31), (0.0, 0.1), "left", (-0.2, -0.1, 0.0), 2.0)
    wide = SteppingLimits(step_forward=1.0, step_backward=1.0, min_width=0.0, max_width=1.0,
                          max_swing_speed=10.0)  # fmt: skip
    rp = Replanner(gait, wide)
    for el in (0.0, 0.35, 0.8):
        t = 2.0 + el
        p, v, _ = plan.com(t)
        sp, sv, sa = plan.swing(t)
        fp = rp.replan(
            t, p[0], v[0], plan.zmp(t)[0], (0.0, 0.1), "left", 0.9 - el, el, sp[0], sv[0], sa[0]
        )
        assert fp.feasible and fp.recovery_steps == (0, 0)
        np.testing.assert_allclose(fp.footholds, plan.footholds, atol=1e-12)
        ts = np.linspace(t, t + 3.0, 9)
        np.testing.assert_allclose(fp.com(ts)[0], plan.com(ts)[0], atol=1e-12)
        np.testing.assert_allclose(fp.zmp(ts), plan.zmp(ts), atol=1e-12)


def test_fixed_time_replan_after_a_push_is_bounded_by_quadrature_and_ode():
    state = mid_state(0.3, dv=(0.1, -0.05))
    plan = Replanner(GAIT, LIMITS).replan(**state)
    w = GAIT.omega
    assert plan.feasible and plan.remaining == pytest.approx(0.34)
    for d in range(2):
        target = state["com_pos"][d] + state["com_vel"][d] / w
        assert quad_xu(plan, w, d) == pytest.approx(target, abs=1e-10)
    np.testing.assert_allclose(plan.zmp(state["t"])[0], state["zmp"], atol=1e-14)
    # The landing is the ZMP at the end of the step's double support (4.3.1.2).
    t_land = state["t"] + plan.remaining + GAIT.double_support_ratio * GAIT.period
    np.testing.assert_allclose(plan.zmp(t_land)[0], plan.footholds[0], atol=1e-12)
    ode(plan, w, [*state["com_pos"], *state["com_vel"]], plan.end, atol=1e-6)
    check_bounds(plan, LIMITS, state)
    assert plan.steps[0, 0] > 0.25  # pushed forward: a longer first step than the nominal 0.25 m


def test_a_known_landing_is_kept_and_the_later_steps_meet_the_boundedness_condition():
    """A touchdown off the plan (the foot landed short, or early): the first foothold is pinned
    where the foot is and the later steps take up x_u (quadrature) when they can; a landing the
    later steps cannot make up (their gain on x_u is about e^{-ωT} of the first's) is reported
    with its violation, and the plan's CoM is the bounded one of that violation."""
    state = mid_state(0.55, dv=(0.1, 0.05))
    rp = Replanner(GAIT, LIMITS)
    free = rp.replan(**state)
    w = GAIT.omega
    target = np.asarray(state["com_pos"]) + np.asarray(state["com_vel"]) / w
    for miss, feasible in (((-0.002, 0.001), True), ((-0.03, 0.02), False)):
        landing = free.landing + np.array(miss)
        plan = rp.replan(**state, landing=landing)
        np.testing.assert_allclose(plan.footholds[0], landing, atol=1e-12)
        np.testing.assert_allclose(plan.swing_trajectory.landing[:2], landing, atol=1e-12)
        assert plan.feasible is feasible and min(plan.recovery_steps) >= 1
        assert np.all(np.abs(plan.violation) > 1e-6) is not feasible
        pos, vel, _ = plan.com(plan.t0)
        np.testing.assert_allclose(pos[0], state["com_pos"], atol=1e-12)
        for d in range(2):
            assert quad_xu(plan, w, d) == pytest.approx(target[d] + plan.violation[d], abs=1e-10)
        ode(plan, w, [*pos[0], *vel[0]], plan.end, atol=1e-6)
        # the later steps within the reach and cross-over bounds
        widths = -plan.steps[1:, 1] * (-1.0) ** np.arange(1, len(plan.steps))
        assert np.all(widths >= LIMITS.min_width - 1e-12)
        assert np.all(widths <= LIMITS.max_width + 1e-12)
        assert np.all(np.abs(plan.steps[1:, 0]) <= LIMITS.step_forward + 1e-12)
    with pytest.raises(InvalidParameterError, match="free_time"):
        rp.replan(**state, landing=landing, free_time=True)
    with pytest.raises(InvalidParameterError, match="landing"):
        rp.replan(**state, landing=(math.nan, 0.0))


def test_free_time_lands_earlier_after_a_forward_push_and_is_optimal_on_a_scan():
    state = mid_state(0.3, dv=(0.3, 0.0))
    rp = Replanner(GAIT, LIMITS)
    fixed = rp.replan(**state)
    assert not fixed.feasible  # the forward reach (0.4 m) is not enough at the planned time
    free = rp.replan(**state, free_time=True)
    assert free.feasible and free.remaining < state["remaining"] - 0.05
    t_min, t_max = LIMITS.period_bounds
    assert t_min - 1e-12 <= free.period <= t_max + 1e-12
    assert free.period == pytest.approx(state["elapsed"] + free.remaining + 0.16)
    assert free.remaining >= LIMITS.min_remaining_time
    check_bounds(free, LIMITS, state)
    w = GAIT.omega
    for d in range(2):
        target = state["com_pos"][d] + state["com_vel"][d] / w
        assert quad_xu(free, w, d) == pytest.approx(target, abs=1e-10)
    # Captured: from the measured state the LIPM converges to the final foothold (ODE).
    y_end = ode(free, w, [*state["com_pos"], *state["com_vel"]], free.end + 1.0, atol=1e-6)
    np.testing.assert_allclose(y_end[:2] + y_end[2:] / w, free.footholds[-1], atol=1e-6)
    # At the planned time even every step at the forward reach falls short (reported).
    np.testing.assert_allclose(fixed.steps[:, 0], LIMITS.step_forward, atol=1e-12)
    assert fixed.violation[0] < -1e-3

    # The stated objective on a dense scan of fixed-time plans (each checked feasible).
    def objective(plan):
        dev_x = np.mean((plan.shifts[:, 0] - GAIT.step_length) ** 2)
        dev_y = np.mean((np.abs(plan.shifts[:, 1]) - GAIT.step_width) ** 2)
        return (plan.remaining - state["remaining"]) ** 2 + dev_x + dev_y

    lo = max(LIMITS.min_remaining_time, t_min - 0.3 - 0.16)
    scan = [rp.replan(**{**state, "remaining": tau}) for tau in np.linspace(lo, t_max - 0.46, 400)]
    best = min(objective(p) for p in scan if p.feasible)
    assert objective(free) <= best + 1e-4  # the scan's resolution: 1.5 ms in τ


def test_lateral_push_toward_the_stance_leg_takes_an_extra_step():
    """Left stance pushed left: the right foot cannot cross over, so it lands at the minimum
    width and the next (left) step goes wide; one step alone cannot capture the state."""
    state = mid_state(0.3, dv=(0.0, 0.08))
    plan = Replanner(GAIT, LIMITS).replan(**state)
    assert plan.feasible and plan.recovery_steps == (0, 2)
    check_bounds(plan, LIMITS, state)
    assert plan.steps[0, 1] == pytest.approx(-LIMITS.min_width, abs=1e-12)
    assert plan.steps[1, 1] > 0.3
    assert plan.steps[2, 1] == pytest.approx(-GAIT.step_width, abs=1e-12)  # back to the gait
    one = Replanner(GaitParameters(**{**_gait_kw(GAIT), "n_preview": 1}), LIMITS).replan(**state)
    assert not one.feasible and one.violation[1] < 0  # the one-step capture falls short leftward
    w = GAIT.omega
    target = state["com_pos"][1] + state["com_vel"][1] / w
    assert quad_xu(plan, w, 1) == pytest.approx(target, abs=1e-10)
    # Captured: from the measured state the LIPM converges to the final foothold (ODE).
    y_end = ode(plan, w, [*state["com_pos"], *state["com_vel"]], plan.end + 1.0, atol=1e-6)
    np.testing.assert_allclose(y_end[:2], plan.footholds[-1], atol=2e-3)
    np.testing.assert_allclose(y_end[:2] + y_end[2:] / w, plan.footholds[-1], atol=1e-6)


def test_unreachable_state_is_reported_not_clipped_silently():
    state = mid_state(0.3, dv=(1.5, 0.0))
    plan = Replanner(GAIT, LIMITS).replan(**state)
    assert not plan.feasible and plan.violation[0] < -0.01
    w = GAIT.omega
    # The reference starts at the measured position with the velocity that the plan can bound.
    np.testing.assert_allclose(
        plan.com_ref_velocity0, w * (plan.xu_target + plan.violation - state["com_pos"]), atol=1e-12
    )
    assert quad_xu(plan, w, 0) == pytest.approx(plan.xu_target[0] + plan.violation[0], abs=1e-10)


# The stop step of the same walk: left stance at STANCE, the swing lands beside it by the thesis.
STOP = plan_stop(
    GaitParameters(n_preview=3, period=0.8, double_support_ratio=0.2, step_length=0.2,
                   step_width=0.2, velocity_policy="thesis"),
    (0.03, 0.06), (0.25, 0.25), STANCE, "left", (-0.1, -0.1, 0.0), 0.0, stop_step_length=0.1,
)  # fmt: skip


def stop_state(t, dv=(0.0, 0.0)):
    """The stop plan's state at t, with a velocity change dv [m/s] (a push)."""
    p, v, _ = STOP.com(t)
    sp, sv, sa = STOP.swing(t)
    return {**mid_state(t), "com_pos": p[0], "com_vel": v[0] + np.asarray(dv), "zmp": STOP.zmp(t)[0],
            "swing_pos": sp[0], "swing_vel": sv[0], "swing_acc": sa[0]}  # fmt: skip


def test_stop_replan_brings_the_com_to_rest_between_the_feet_by_quadrature_and_ode():
    """Undisturbed, the mid-step stop replan keeps plan_stop's landing; after a forward push it
    lands further forward, and from the measured state the LIPM (solve_ivp) comes to rest at the
    midpoint of the feet: x_u*(t) = x_c + ẋ_c/ω by quadrature of (2.16)."""
    rp = Replanner(GAIT, LIMITS)
    w = GAIT.omega
    for t in (0.1, 0.4):
        still = rp.replan_stop(**stop_state(t))
        assert still.feasible and still.footholds.shape == (1, 2)
        np.testing.assert_allclose(still.landing, STOP.footholds[0], atol=1e-12)
        ts = np.linspace(t, t + 3.0, 7)
        np.testing.assert_allclose(still.com(ts)[0], STOP.com(ts)[0], atol=1e-12)
    state = stop_state(0.3, dv=(0.08, -0.03))
    plan = rp.replan_stop(**state)
    assert plan.feasible and plan.remaining == pytest.approx(0.34)
    assert plan.period == pytest.approx(0.3 + 0.34 + 0.16)
    assert plan.landing[0] > STOP.footholds[0, 0] + 0.02  # pushed forward: a longer stop step
    for d in range(2):
        target = state["com_pos"][d] + state["com_vel"][d] / w
        assert quad_xu(plan, w, d) == pytest.approx(target, abs=1e-10)
    np.testing.assert_allclose(plan.zmp(state["t"])[0], state["zmp"], atol=1e-14)
    mid = 0.5 * (np.asarray(STANCE) + plan.landing)
    np.testing.assert_allclose(plan.zmp(plan.end + 0.5)[0], mid, atol=1e-14)
    # at rest: x_u = the midpoint (the CoM converges to it), the CoM near it 2 s later
    y_end = ode(plan, w, [*state["com_pos"], *state["com_vel"]], plan.end + 2.0, atol=1e-6)
    np.testing.assert_allclose(y_end[:2] + y_end[2:] / w, mid, atol=1e-6)
    np.testing.assert_allclose(y_end[:2], mid, atol=1e-4)
    np.testing.assert_allclose(y_end[2:], 0.0, atol=1e-3)
    check_bounds(plan, LIMITS, state)
    np.testing.assert_allclose(plan.swing_trajectory.landing[:2], plan.landing, atol=1e-14)
    # From the swing's current target the landing moves only as far as the resting ZMP needs:
    # x to where the rest is 3/4 of the way from the stance foot, y kept (its rest in the band).
    near = rp.replan_stop(**state, current_landing=STOP.footholds[0])
    rest = near.zmp(near.end)[0]
    np.testing.assert_allclose(rest, mid, atol=1e-12)  # the same resting ZMP: (2.16) fixes it
    assert near.landing[0] == pytest.approx(STANCE[0] + (rest[0] - STANCE[0]) / 0.75, abs=1e-12)
    assert near.landing[1] == pytest.approx(STOP.footholds[0, 1], abs=1e-12)
    assert STOP.footholds[0, 0] < near.landing[0] < plan.landing[0]
    y_end = ode(near, w, [*state["com_pos"], *state["com_vel"]], near.end + 2.0, atol=1e-6)
    np.testing.assert_allclose(y_end[:2] + y_end[2:] / w, rest, atol=1e-6)


def test_stop_replan_rests_between_the_feet_or_reports_what_it_cannot_capture():
    """A lateral push toward the stance leg: the swing foot lands at the minimum width (no
    cross-over) and the CoM comes to rest (solve_ivp) over a ZMP nearer the stance foot, still
    between the feet. A push no stop can absorb: the landing at the reach, the violation the
    quadrature's x_u* minus the target, the reference CoM the bounded one of that violation. A
    touched-down landing is kept, the resting ZMP moved to capture the state."""
    rp = Replanner(GAIT, LIMITS)
    w = GAIT.omega
    state = stop_state(0.3, dv=(0.0, 0.05))
    plan = rp.replan_stop(**state)
    assert plan.feasible
    assert plan.landing[1] == pytest.approx(STANCE[1] - LIMITS.min_width, abs=1e-12)
    rest = plan.zmp(plan.end)[0]
    assert plan.landing[1] < rest[1] < STANCE[1]
    assert rest[1] > 0.5 * (STANCE[1] + plan.landing[1]) + 0.01  # off the midpoint, stanceward
    y_end = ode(plan, w, [*state["com_pos"], *state["com_vel"]], plan.end + 2.0, atol=1e-6)
    np.testing.assert_allclose(y_end[:2] + y_end[2:] / w, rest, atol=1e-6)
    check_bounds(plan, LIMITS, state)
    for dv, d, bound in (((1.2, 0.0), 0, STANCE[0] + LIMITS.step_forward),
                         ((0.0, 0.3), 1, STANCE[1] - LIMITS.min_width)):  # fmt: skip
        state = stop_state(0.3, dv=dv)
        plan = rp.replan_stop(**state)
        assert not plan.feasible and abs(plan.violation[d]) > 0.01
        assert plan.landing[d] == pytest.approx(bound, abs=1e-12)
        check_bounds(plan, LIMITS, state)
        for k in range(2):
            assert quad_xu(plan, w, k) == pytest.approx(plan.xu_target[k] + plan.violation[k], abs=1e-10)
        np.testing.assert_allclose(
            plan.com_ref_velocity0,
            w * (plan.xu_target + plan.violation - state["com_pos"]),
            atol=1e-12,
        )
    state = stop_state(0.5)
    for miss, feasible in (((0.03, -0.02), True), ((-0.25, 0.0), False)):
        landing = STOP.footholds[0] + np.array(miss)
        plan = rp.replan_stop(**state, landing=landing)
        np.testing.assert_allclose(plan.landing, landing, atol=1e-14)
        np.testing.assert_allclose(plan.swing_trajectory.landing[:2], landing, atol=1e-14)
        assert plan.feasible is feasible
        rest = plan.zmp(plan.end)[0]
        for k in range(2):  # the resting ZMP stays between the feet
            assert min(STANCE[k], landing[k]) - 1e-12 <= rest[k] <= max(STANCE[k], landing[k]) + 1e-12
        pos, vel, _ = plan.com(plan.t0)
        y_end = ode(plan, w, [*pos[0], *vel[0]], plan.end + 2.0, atol=1e-6)
        np.testing.assert_allclose(y_end[:2] + y_end[2:] / w, rest, atol=1e-6)
    with pytest.raises(InvalidParameterError, match="stance_foot"):
        rp.replan_stop(**state, stance_foot=(0.0, math.inf))
    with pytest.raises(InvalidParameterError, match="current_landing"):
        rp.replan_stop(**state, current_landing=(math.nan, 0.0))
    with pytest.raises(InvalidParameterError, match="remaining"):
        rp.replan_stop(**{**state, "remaining": 0.0})


def _gait_kw(g):
    return {k: getattr(g, k) for k in ("period", "double_support_ratio", "single_support_length",
            "swing_height", "com_height", "step_length", "step_width")}  # fmt: skip


def fd(f, t, h=1e-5):
    return (f(t + h) - f(t - h)) / (2 * h)


@pytest.mark.parametrize("elapsed", [0.1, 0.5])
def test_swing_retarget_is_continuous_and_lands_at_rest(elapsed):
    pos, vel, acc = (0.05, -0.12, 0.03), (0.6, -0.1, 0.2), (1.5, 0.3, -2.0)
    t0, tau = 3.0, 0.3
    sw = retarget_swing(t0, tau, elapsed, pos, vel, acc, (0.4, -0.2), 0.02, 0.05,
                        yaw=(0.1, 0.5, -1.0), landing_yaw=0.3)  # fmt: skip
    p, v, a = sw.evaluate(t0)
    np.testing.assert_allclose(p[0], pos, atol=1e-14)
    np.testing.assert_allclose(v[0], vel, atol=1e-12)
    np.testing.assert_allclose(a[0], acc, atol=1e-10)
    yaw, rate, yacc = sw.yaw(t0)
    np.testing.assert_allclose([yaw[0], rate[0], yacc[0]], [0.1, 0.5, -1.0], atol=1e-10)
    p, v, a = sw.evaluate(t0 + tau)
    np.testing.assert_allclose(p[0], (0.4, -0.2, 0.02), atol=1e-12)
    np.testing.assert_allclose(v[0], 0.0, atol=1e-10)
    np.testing.assert_allclose(a[0], 0.0, atol=1e-8)
    assert sw.yaw(t0 + tau)[0][0] == pytest.approx(0.3, abs=1e-12)
    np.testing.assert_allclose(sw.evaluate(t0 + tau + 1.0)[0][0], (0.4, -0.2, 0.02), atol=1e-12)
    # Velocity and acceleration are the derivatives of the position (finite differences),
    # including across the apex where z changes piece.
    ts = np.linspace(t0 + 0.01, t0 + tau - 0.01, 23)
    for t in ts:
        np.testing.assert_allclose(
            fd(lambda s: sw.evaluate(s)[0][0], t), sw.evaluate(t)[1][0], atol=1e-6
        )
        np.testing.assert_allclose(
            fd(lambda s: sw.evaluate(s)[1][0], t), sw.evaluate(t)[2][0], atol=1e-4
        )
    z = sw.evaluate(np.linspace(t0, t0 + tau, 2001))[0][:, 2]
    if elapsed < tau:  # first half of the new swing: the apex landing + h at its middle
        assert z.max() == pytest.approx(0.07, abs=1e-6)
        assert sw.apex_time == pytest.approx(t0 + 0.5 * (elapsed + tau) - elapsed)
        for k in range(3):  # C2 across the apex
            left = sw.evaluate(sw.apex_time - 1e-12)[k][0]
            right = sw.evaluate(sw.apex_time + 1e-12)[k][0]
            np.testing.assert_allclose(left, right, atol=1e-8)
    else:
        assert math.isnan(sw.apex_time)
    with pytest.raises(InvalidParameterError, match="t must be"):
        sw.evaluate(t0 - 0.1)


def test_replanned_swing_starts_at_the_measured_swing_state():
    state = mid_state(0.3, dv=(0.1, 0.0))
    plan = Replanner(GAIT, LIMITS).replan(**state)
    p, v, a = plan.swing(state["t"])
    np.testing.assert_allclose(p[0], state["swing_pos"], atol=1e-14)
    np.testing.assert_allclose(v[0], state["swing_vel"], atol=1e-12)
    np.testing.assert_allclose(a[0], state["swing_acc"], atol=1e-10)
    np.testing.assert_allclose(plan.swing(plan.touchdown)[0][0, :2], plan.landing, atol=1e-12)


# ----------------------------------------------------------------------------------------- speed
def case1_zmp(period, v, r, ds, n, p0):
    """Case I ZMP (2.24 to 2.28) written out independently: per step a cubic double support from
    p (slope σ) to p + d - d_s (slope d_s / T_ss), then a linear single support to p + d."""
    t_d, t_ss, d = r * period, (1 - r) * period, v * period
    knots, vals, slopes = [0.0], [p0], [0.0]
    p, t = p0, 0.0
    for _ in range(n):
        t += t_d
        knots.append(t), vals.append(p + d - ds), slopes.append(ds / t_ss)
        t += t_ss
        p += d
        knots.append(t), vals.append(p), slopes.append(ds / t_ss)
    slopes[-1] = ds / t_ss
    # The linear pieces are exact as Hermite cubics with equal end slopes.
    return CubicHermiteSpline(knots, vals, slopes), knots[-1], p


def test_period_for_speed_is_a_root_of_the_boundedness_condition_by_quadrature():
    gait = GaitParameters(n_preview=4, double_support_ratio=0.25, single_support_length=0.1)
    lim = SteppingLimits(period_bounds=(0.4, 1.6), step_forward=0.6)
    x0, xd0 = 0.0, 0.9
    step = period_for_speed(gait, 0.5, lim, x0, xd0, 0.0)
    assert step.exact and 0.4 <= step.period <= 1.6
    assert step.step_length == pytest.approx(0.5 * step.period) and step.step_length <= 0.6
    spline, end, final = case1_zmp(step.period, 0.5, 0.25, 0.1, 4, 0.0)
    w = gait.omega
    xu = quad(lambda s: w * math.exp(-w * s) * spline(s), 0.0, end, epsabs=1e-13, limit=200)[0]
    xu += math.exp(-w * end) * final
    assert xu == pytest.approx(x0 + xd0 / w, abs=1e-8)
    assert abs(step.residual) < 1e-9


def test_period_for_speed_without_a_root_reports_the_least_residual():
    gait = GaitParameters(n_preview=4, double_support_ratio=0.25, single_support_length=0.1)
    lim = SteppingLimits(period_bounds=(0.4, 1.6), step_forward=0.6)
    step = period_for_speed(gait, 0.5, lim, 0.0, 3.0, 0.0)  # far too fast a CoM for 0.5 m/s
    assert not step.exact and 0.4 <= step.period <= 1.6
    spline, end, final = case1_zmp(step.period, 0.5, 0.25, 0.1, 4, 0.0)
    w = gait.omega
    xu = quad(lambda s: w * math.exp(-w * s) * spline(s), 0.0, end, epsabs=1e-13, limit=200)[0]
    xu += math.exp(-w * end) * final
    assert step.residual == pytest.approx(xu - 3.0 / w, abs=1e-8)
    assert abs(step.residual) > 0.01
    stop = period_for_speed(gait, 0.0, lim, 0.0, 0.0, 0.0)
    assert stop.exact and stop.step_length == 0.0 and stop.period == gait.period


def test_speed_profile_interpolates_and_parses():
    prof = SpeedProfile.parse("0:0,2:0.5,6:0.1,8:0")
    expected = {0.0: 0.0, 1.0: 0.25, 2.0: 0.5, 4.0: 0.3, 7.0: 0.05, 8.0: 0.0, 20.0: 0.0}
    for t, v in expected.items():
        assert prof(t) == pytest.approx(v, abs=1e-15)
    assert prof.end == 8.0
    for bad in ("", "0:0,x:1", "1:0,0:1", "0:0:1", "0:11"):
        with pytest.raises(InvalidParameterError, match="--speed-profile"):
            SpeedProfile.parse(bad)


def test_bad_inputs_raise_typed_errors_naming_the_parameter():
    with pytest.raises(InvalidParameterError, match="min_width"):
        SteppingLimits(min_width=0.5, max_width=0.4)
    with pytest.raises(InvalidParameterError, match=r"period_bounds\[1\]"):
        SteppingLimits(period_bounds=(1.0, 0.5))
    rp = Replanner(GAIT, LIMITS)
    state = mid_state(0.3)
    with pytest.raises(InvalidParameterError, match="remaining must be"):
        rp.replan(**{**state, "remaining": 0.0})
    with pytest.raises(InvalidParameterError, match="com_vel"):
        rp.replan(**{**state, "com_vel": (math.nan, 0.0)})
    with pytest.raises(InvalidParameterError, match="stance_side"):
        rp.replan(**{**state, "stance_side": "middle"})
    with pytest.raises(InvalidParameterError, match="speed"):
        period_for_speed(GAIT, 20.0, LIMITS, 0.0, 0.0, 0.0)


def test_limits_from_leg_geometry():
    lim = SteppingLimits.from_geometry(leg_length=0.6, hip_height=0.5, hip_spacing=0.15,
                                       foot_width=0.1, margin=0.8)  # fmt: skip
    rho = 0.8 * math.sqrt(0.6**2 - 0.5**2)
    assert lim.step_forward == pytest.approx(2 * rho) and lim.step_backward == pytest.approx(rho)
    assert lim.min_width == pytest.approx(0.12) and lim.max_width == pytest.approx(0.15 + 2 * rho)
    with pytest.raises(InvalidParameterError, match="hip_height"):
        SteppingLimits.from_geometry(leg_length=0.6, hip_height=0.7, hip_spacing=0.15, foot_width=0.1)


def test_speed_profile_steps_chained_through_case_i_stay_bounded_in_the_ode():
    """Accelerating 0.3 -> 0.45 m/s: each step's period by case I from the state the LIPM ODE
    (solve_ivp, under the planned case I ZMP) reached at the end of the previous step."""
    gait = GaitParameters(n_preview=4, double_support_ratio=0.25, single_support_length=0.1)
    lim = SteppingLimits(period_bounds=(0.4, 1.6), step_forward=0.6)
    prof = SpeedProfile([(0.0, 0.3), (3.0, 0.45)])
    w = gait.omega
    x, xd, p, pv, t = 0.0, 0.55, 0.0, 0.0, 0.0
    for _ in range(4):
        v = prof(t)
        step = period_for_speed(gait, v, lim, x, xd, p, zmp_vel0=pv)
        assert (
            step.exact
            and 0.4 <= step.period <= 1.6
            and step.step_length == pytest.approx(v * step.period)
        )
        zmp = step.plan.zmp_trajectory
        rhs = lambda s, y, zmp=zmp: [y[1], w * w * (y[0] - zmp.evaluate(s)[0, 0])]  # noqa: E731
        knots = [k for k in zmp.knots if k < step.period] + [step.period]
        y = np.array([x, xd])
        for a, b in itertools.pairwise(knots):
            y = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
        xs, xds = step.plan.com(np.array([step.period]))
        np.testing.assert_allclose(y, [xs[0], xds[0]], atol=1e-7)
        p_next = p + step.step_length
        assert abs(y[0] + y[1] / w - p_next) < 0.15  # x_u stays near the next stance ZMP
        x, xd, p, pv, t = y[0] - p_next, y[1], 0.0, 0.1 / (0.75 * step.period), t + step.period
    assert t > 2.5 and prof(t) > 0.4


@pytest.mark.parametrize("dv", [(0.0, 0.0), (0.3, 0.0), (0.0, 0.08), (-0.2, -0.1), (1.5, 0.5)])
def test_vectorised_free_time_costs_equal_the_scalar_solves(dv):
    """The free-time scan's batch evaluation against the one-τ-at-a-time exact solve."""
    state = mid_state(0.3, dv=dv)
    rp = Replanner(GAIT, LIMITS)
    w = GAIT.omega
    ctx = (state["com_pos"][0] + state["com_vel"][0] / w, state["com_pos"][1] + state["com_vel"][1] / w,
           *state["zmp"], *STANCE, -1.0, *state["swing_pos"][:2], None)  # fmt: skip
    taus = np.linspace(0.05, 1.5, 24)
    gains = np.array([rp._gain(float(t)) for t in taus])
    costs, exact = rp._batch_costs(taus, gains, 0.34, ctx)
    assert exact.any()
    for i in np.nonzero(exact)[0]:
        sx, sy, _ = rp._solve(gains[i], float(taus[i]), ctx)
        beta = abs(float(gains[i, 5:].sum()))
        assert costs[i] == pytest.approx(
            rp._cost(float(taus[i]), 0.34, sx, sy, beta), rel=1e-12, abs=1e-14
        )


def test_free_time_keeps_the_touchdown_once_it_is_near():
    """Below min_remaining_time the landing time is kept (else each tick could postpone it)."""
    state = mid_state(0.62, dv=(0.2, 0.0))
    assert state["remaining"] < LIMITS.min_remaining_time
    plan = Replanner(GAIT, LIMITS).replan(**state, free_time=True)
    assert plan.remaining == pytest.approx(state["remaining"]) and not plan.free_time
    assert plan.touchdown == pytest.approx(0.64)


def test_random_states_give_finite_plans_within_the_bounds():
    """Any state (pushes up to 2 m/s, any swing state): finite plans, every step within reach and
    width (hard bounds, also when the state cannot be captured), the landing within the swing box."""
    rp = Replanner(GAIT, LIMITS)
    rng = np.random.default_rng(1)
    for _ in range(150):
        side = str(rng.choice(["left", "right"]))
        state = {"t": rng.uniform(0, 100), "com_pos": rng.uniform(-0.5, 0.5, 2),
                 "com_vel": rng.uniform(-2, 2, 2), "zmp": rng.uniform(-0.2, 0.2, 2),
                 "stance_zmp": rng.uniform(-0.2, 0.2, 2), "stance_side": side,
                 "remaining": rng.uniform(1e-3, 1.0), "elapsed": rng.uniform(0, 0.64),
                 "swing_pos": rng.uniform(-0.3, 0.3, 3), "swing_vel": rng.uniform(-3, 3, 3),
                 "swing_acc": rng.uniform(-30, 30, 3)}  # fmt: skip
        for free in (False, True):
            plan = rp.replan(**state, free_time=free)
            values = [plan.footholds, plan.violation, plan.com_ref_velocity0, plan.com(plan.t0 + 0.3)[0],
                      plan.swing(plan.t0 + 0.1)[0], plan.zmp(plan.t0 + 1.0)]  # fmt: skip
            assert all(np.isfinite(v).all() for v in values)
            if plan.swing_ok:
                check_bounds(plan, LIMITS, state, side_sign=-1.0 if side == "left" else 1.0)
            else:  # the swing box missed the reachable steps (reported): the reach still holds
                assert np.all(np.abs(plan.steps[:, 0] - 0.1) <= 0.3 + 1e-12)  # [-0.2, 0.4] m
        stop = rp.replan_stop(**state)  # the stop step: the same hard bounds on its one step
        values = [stop.landing, stop.violation, stop.com(stop.t0 + 0.3)[0], stop.zmp(stop.t0 + 1.0)]
        assert all(np.isfinite(v).all() for v in values)
        if stop.swing_ok:
            check_bounds(stop, LIMITS, state, side_sign=-1.0 if side == "left" else 1.0)
        else:
            assert -0.2 - 1e-12 <= stop.steps[0, 0] <= 0.4 + 1e-12
            assert 0.1 - 1e-12 <= abs(stop.steps[0, 1]) <= 0.4 + 1e-12


def test_replan_swing_height_sets_the_retargeted_apex():
    """``swing_height`` of a replan: early in the swing the retargeted swing rises to
    ``landing_height`` + ``swing_height`` (sampled), the gait's by default; the plan with the
    tallest apex still integrates (2.9) under its own ZMP (solve_ivp) from the measured state and
    meets the boundedness condition (2.16) by quadrature; a bad value names the parameter."""
    state = mid_state(0.1, dv=(0.05, 0.0))
    rp = Replanner(GAIT, LIMITS)
    apexes = {}
    plans = {}
    for h in (None, 0.02, 0.12):
        kw = {} if h is None else {"swing_height": h}
        plan = rp.replan(**state, landing_height=0.03, **kw)
        sw = plan.swing_trajectory
        ts = np.linspace(plan.t0, plan.touchdown, 4001)
        apexes[h] = float(sw.evaluate(ts)[0][:, 2].max())
        plans[h] = plan
    assert apexes[None] == pytest.approx(0.03 + GAIT.swing_height, abs=1e-6)
    assert apexes[0.02] == pytest.approx(0.05, abs=1e-6)
    assert apexes[0.12] == pytest.approx(0.15, abs=1e-6)
    tall = plans[0.12]
    assert tall.feasible
    omega = GAIT.omega
    y0 = np.concatenate([np.asarray(state["com_pos"], float), np.asarray(state["com_vel"], float)])
    ode(tall, omega, y0, tall.t0 + 1.5, atol=1e-8)
    for d in range(2):
        assert quad_xu(tall, omega, d) == pytest.approx(y0[d] + y0[2 + d] / omega, abs=1e-9)
    for bad in (-0.01, math.nan):
        with pytest.raises(InvalidParameterError, match="swing_height"):
            rp.replan(**state, swing_height=bad)
