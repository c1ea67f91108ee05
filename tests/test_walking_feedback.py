"""Feedback stepping inside the walking controller (issue 11), in MuJoCo with the description's
stepping limits: the replans a push causes, checked against the LIPM ODE (solve_ivp) and the
boundedness condition (2.16) by quadrature, with the target recomputed here from the measured CoM,
the previous reference and the dead zone; the MuJoCo walk's own outcome (its fall monitor) with
and without feedback for the same push.
"""

from __future__ import annotations

import itertools
import math

import mujoco
import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from sim.push import Push, PushSimulation
from sim.walk import WalkParameterError, walk_parameters


def quad_xu(plan, omega: float, d: int) -> float:
    """x_u*(t0) = ω ∫ e^{-ω(τ - t0)} x_zmp(τ) dτ (2.16), adaptive quadrature piece by piece."""
    zmp = plan.zmp_trajectory
    f = lambda tau: omega * math.exp(-omega * (tau - plan.t0)) * plan.zmp(tau)[0, d]  # noqa: E731
    total = sum(quad(f, a, b, epsabs=1e-14, epsrel=1e-13)[0] for a, b in itertools.pairwise(zmp.knots))
    return total + zmp.final[d] * math.exp(-omega * (zmp.end - plan.t0))


def ode_check(plan, omega: float, t_end: float) -> float:
    """Integrate ẍ = ω² (x - x_zmp) (2.9) from the plan's CoM at t0 to t_end knot to knot; the
    largest distance [m] between the integrated and the plan's CoM on the way."""
    pos, vel, _ = plan.com(plan.t0)
    y = np.concatenate([pos[0], vel[0]])
    knots = [k for k in plan.zmp_trajectory.knots if k < t_end] + [t_end]
    worst = 0.0
    for a, b in itertools.pairwise(knots):
        ts = np.linspace(a, b, 5)
        rhs = lambda t, s: np.concatenate([s[2:], omega**2 * (s[:2] - plan.zmp(t)[0])])  # noqa: E731
        sol = solve_ivp(rhs, (a, b), y, t_eval=ts, method="DOP853", rtol=1e-12, atol=1e-13)
        worst = max(worst, float(np.abs(sol.y[:2].T - plan.com(ts)[0]).max()))
        y = sol.y[:, -1]
    return worst


def pushed_walk(feedback: bool):
    """6 steps of the bundled legs with the QP, 250 N for 0.1 s in +x at 0.3 of the single support
    of step 3; with feedback the replans and the touchdown replans (on the landed foot) are kept,
    with MuJoCo's sole of the landed foot at each touchdown."""
    kw = {"feedback_rate": 50.0} if feedback else {}
    params = walk_parameters("legs", steps=6, **kw)
    ps = PushSimulation(params, Push(force=250.0, direction="x", phase=0.3))
    ctrl = ps.walk.controller
    seen: list[dict] = []
    landed: list[dict] = []
    if feedback:
        original = ctrl._replan
        original_landed = ctrl._replan_landed
        data, model = ps.walk.data, ps.walk.model
        sites = {s: model.site(ctrl.robot.sole_frames[s]).id for s in ("left", "right")}
        scratch = mujoco.MjData(model)

        def spy(t, com, vcom):
            before = ctrl.reference
            touchdown = ctrl.touchdown_time
            n = ctrl.replans
            stance = ctrl.stance
            original(t, com, vcom)
            if ctrl.replans > n:
                seen.append(
                    {"t": t, "com": com[:2].copy(), "vcom": vcom[:2].copy(), "before": before,
                     "plan": ctrl.reference, "stance": stance, "touchdown": touchdown}
                )  # fmt: skip

        def spy_landed(t, com, vcom, foot):
            swing = "left" if ctrl.stance == "right" else "right"
            ref = ctrl.reference.com(t)[0][0].copy()
            original_landed(t, com, vcom, foot)
            scratch.qpos[:] = data.qpos  # MuJoCo's kinematics at the measured state
            mujoco.mj_kinematics(model, scratch)
            landed.append(
                {"t": t, "ref": ref, "plan": ctrl.reference,
                 "sole": scratch.site_xpos[sites[swing]][:2].copy()}
            )  # fmt: skip

        ctrl._replan = spy
        ctrl._replan_landed = spy_landed
    return ps.run(), ctrl, seen, landed


def test_a_push_replans_bounded_plans_that_the_lipm_ode_follows_and_the_walk_survives() -> None:
    res_fb, ctrl, seen, landed = pushed_walk(True)
    res_off, _, _, _ = pushed_walk(False)
    # MuJoCo's outcome: the same push falls without feedback stepping and is survived with it.
    assert not res_off.survived
    assert res_fb.applied and res_fb.survived and res_fb.report.steps_completed == 6
    assert 1 <= len(seen) <= ctrl.replan_checks
    w = ctrl.omega
    feet = ctrl.robot.feet
    band = ctrl.params.feedback_deadband
    for rec in seen:
        plan, before, t = rec["plan"], rec["before"], rec["t"]
        foot = feet[rec["stance"]]
        half = (0.5 * (foot.x_max - foot.x_min), 0.5 * (foot.y_max - foot.y_min))
        c_ref, v_ref, _ = before.com(t)
        xu_ref = c_ref[0] + v_ref[0] / w
        err = rec["com"] + rec["vcom"] / w - xu_ref
        # the dead zone: the ankle's reach on x_u over the remaining single support τ
        reach = 1.0 - math.exp(-w * (rec["touchdown"] - t))
        excess = np.sign(err) * np.maximum(np.abs(err) - band * reach * np.array(half), 0.0)
        assert np.any(excess != 0.0)
        # The reference CoM starts at the measured position.
        np.testing.assert_allclose(plan.com(t)[0][0], rec["com"], atol=1e-9)
        # Boundedness (2.16) by quadrature: x_u*(t0) = the target (plus the reported violation).
        for d in (0, 1):
            target = xu_ref[d] + excess[d] + plan.violation[d]
            assert quad_xu(plan, w, d) == pytest.approx(target, abs=1e-9)
        # The LIPM ODE under the replanned ZMP reproduces the replanned CoM to the touchdown.
        assert ode_check(plan, w, plan.touchdown) < 1e-7
        # The retargeted swing lands where the plan's first foothold is.
        np.testing.assert_allclose(plan.swing_trajectory.landing[:2], plan.footholds[0], atol=1e-12)
    assert any(plan["plan"].feasible for plan in seen)
    # Each touchdown replans the double support on the foot where MuJoCo has it: the first
    # foothold (the end of the double support's ZMP transfer) is the landed sole, the plan is
    # bounded (quadrature) from the reference CoM (continuous) and the LIPM ODE follows it.
    assert len(landed) == res_fb.report.steps_completed == ctrl.touchdown_replans
    infeasible = sum(not rec["plan"].feasible for rec in landed)
    assert res_fb.report.metrics["touchdown_replans_infeasible"] == infeasible
    for rec in landed:
        plan = rec["plan"]
        np.testing.assert_allclose(plan.footholds[0], rec["sole"], atol=1e-9)
        t_ds_end = plan.t0 + plan.remaining + ctrl._replanner.t_ds
        np.testing.assert_allclose(plan.zmp(t_ds_end)[0], plan.footholds[0], atol=1e-12)
        np.testing.assert_allclose(plan.com(plan.t0)[0][0], rec["ref"], atol=1e-9)
        # the reference CoM's x_u is the ZMP's x_u*(t0) of (2.16): the plan is bounded
        pos, vel, _ = plan.com(plan.t0)
        for d in (0, 1):
            assert quad_xu(plan, w, d) == pytest.approx(pos[0, d] + vel[0, d] / w, abs=1e-9)
        assert ode_check(plan, w, t_ds_end) < 1e-7


def test_feedback_deadband_is_checked() -> None:
    for bad in (-0.1, 1.5, math.nan):
        with pytest.raises(WalkParameterError, match="feedback_deadband"):
            walk_parameters("legs", feedback_deadband=bad)


def test_speed_profile_times_each_step_and_the_mujoco_walk_follows_the_command() -> None:
    from lipm_opt.feedback import SpeedProfile
    from sim.walk import run_walk

    prof = SpeedProfile([(0.0, 0.2), (3.0, 0.4)])
    params = walk_parameters("legs", steps=5, speed_profile=prof)
    assert params.speed_profile == ((0.0, 0.2), (3.0, 0.4))  # stored as its pairs
    rep = run_walk(params)
    assert not rep.fell and rep.stopped and rep.steps_completed == 5
    lo, hi = params.speed_period_bounds
    t_first = params.settle_time + params.start_duration
    walking = [r for r in rep.steps if not r["stop"]]
    assert len(walking) == 5
    for rec in walking:
        assert rec["commanded_speed"] == pytest.approx(prof.speed(rec["t0"] - t_first), abs=1e-12)
        assert lo <= rec["period"] <= hi
        # The foot advance d_ss + Δx of the planned step is d = vT (2.24).
        advance = rec["step_length"][0] + params.single_support_length
        assert advance == pytest.approx(rec["commanded_speed"] * rec["period"], abs=1e-9)
    # MuJoCo's CoM (x advance over each step) after the first step, against the command.
    for rec in walking[1:]:
        assert rec["measured_speed"] == pytest.approx(rec["commanded_speed"], abs=0.08)


def test_speed_profile_is_checked() -> None:
    for bad, kw in (
        (((1.0, 0.0), (0.5, 0.1)), {}),
        (((0.0, 11.0),), {}),
        (((0.0, 0.3),), {"feedback_rate": 50.0}),
        ("0:0.3", {}),
    ):
        with pytest.raises(WalkParameterError, match="speed_profile"):
            walk_parameters("legs", speed_profile=bad, **kw)
    for bad in ((1.0, 0.5), (True, 1.5), (0.6, float("nan")), (0.1, 1.5), (0.6, 5.5), 0.6):
        with pytest.raises(WalkParameterError, match="speed_period_bounds"):
            walk_parameters("legs", speed_profile=((0.0, 0.3),), speed_period_bounds=bad)


def test_feedback_stepping_with_ground_adaptation_retargets_the_commanded_swing() -> None:
    """Ground adaptation runs the swing's x, y on a faster clock (landing xy at
    ``landing_xy_fraction``); a replan must retarget from that commanded state, not from the
    slower real-time one. MuJoCo's outcome of a 300 N +x push in step 4 with feedback stepping
    and ground adaptation: survived, with the commanded swing position continuous through every
    replan (its tick-to-tick change no larger than the largest one of the walk without replans,
    1.5 mm at 1 kHz; retargeting from the real-time state jumped 10.5 cm and the walk fell)."""
    params = walk_parameters("legs", steps=6, ground_adaptation=True, feedback_rate=50.0)
    ps = PushSimulation(params, Push(force=300.0, direction="x", step=4, phase=0.5))
    ctrl = ps.walk.controller
    seen: list[tuple[int, int, np.ndarray | None]] = []
    update = ctrl.update

    def spy(meas):
        cmd = update(meas)
        ref = ctrl.status.swing_ref
        seen.append((ctrl.step_index, ctrl.replans, None if ref is None else ref.copy()))
        return cmd

    ctrl.update = spy
    res = ps.run()
    assert res.applied and res.survived and res.report.steps_completed == 6
    assert ctrl.replans >= 1
    at_replans, others = [], []
    for (k0, n0, a), (k1, n1, b) in itertools.pairwise(seen):
        if a is None or b is None or k0 != k1:
            continue
        (at_replans if n1 > n0 else others).append(float(np.linalg.norm(b - a)))
    assert at_replans and max(at_replans) <= max(others) + 1e-4
    assert max(others) < 2.5e-3  # about 2 m/s peak swing speed x 1 ms


def tilted_walk(trigger: float | None):
    """Talos, 4 steps, QP, 50 Hz, 250 N for 0.1 s in +x in the middle of the double support before
    step 2 (``trigger`` None: the description's ``feedback_tilt_trigger``); at every replan check
    of a single support, MuJoCo's stance sole tilt from the vertical [rad] and whether the check
    replanned."""
    kw = {} if trigger is None else {"feedback_tilt_trigger": trigger}
    params = walk_parameters("talos", steps=4, feedback_rate=50.0, **kw)
    ps = PushSimulation(params, Push(250.0, "x", 0.1, 2, 0.5, "double"))
    ctrl, data = ps.walk.controller, ps.walk.plant.data
    sites = dict(zip(("left", "right"), ps.walk.plant.sole_site.tolist(), strict=True))
    checks: list[tuple[float, bool, bool]] = []
    original = ctrl._replan

    def spy(t, com, vcom):
        n, k = ctrl.replans, ctrl.replan_checks
        tilt = math.acos(min(1.0, float(data.site_xmat[sites[ctrl.stance]].reshape(3, 3)[2, 2])))
        _, _, outside = ctrl._feedback_state(t, com, vcom, measured_position=False)
        original(t, com, vcom)
        if ctrl.replan_checks > k:
            checks.append((tilt, outside, ctrl.replans > n))

    ctrl._replan = spy
    return ps.run(), ctrl, checks


def test_a_tilting_stance_foot_replans_inside_the_dead_zone_and_talos_survives_the_push() -> None:
    res, ctrl, checks = tilted_walk(None)
    res_off, _, checks_off = tilted_walk(0.0)
    lim = ctrl.params.feedback_tilt_trigger
    assert 0.0 < lim < 0.1
    # MuJoCo's outcome: without the trigger the push is a fall, with it Talos walks its 4 steps.
    assert res_off.applied and not res_off.survived
    assert res.applied and res.survived and res.report.steps_completed == 4
    # Every check whose capture-point error lies inside the dead zone replanned exactly when
    # MuJoCo's stance sole was tilted beyond the trigger (1e-4 rad: the two kinematics agree).
    inside = [(tilt, replanned) for tilt, outside, replanned in checks if not outside]
    assert any(replanned for _, replanned in inside)
    for tilt, replanned in inside:
        if abs(tilt - lim) > 1e-4:
            assert replanned == (tilt > lim)
    assert not any(replanned for _, outside, replanned in checks_off if not outside)


def test_feedback_tilt_trigger_is_checked() -> None:
    for bad in (-0.01, 0.6, float("nan"), True):
        with pytest.raises(WalkParameterError, match="feedback_tilt_trigger"):
            walk_parameters("legs", feedback_tilt_trigger=bad)


def timed_push_walk(free_time: bool | str, calls: list | None = None):
    """Talos, 4 steps, QP, 50 Hz, 300 N for 0.1 s in +x in the middle of step 2's single support,
    with the remaining step time replanned (``free_time``) or kept; the period of every free-time
    replan, and in ``calls`` every mid-step replan as (t [s], free_time, feasible, period [s])."""
    params = walk_parameters("talos", steps=4, feedback_rate=50.0, feedback_free_time=free_time)
    ps = PushSimulation(params, Push(300.0, "x", 0.1, 2, 0.5, "single"))
    ctrl = ps.walk.controller
    periods: list[float] = []
    replanner = ctrl._replanner
    original = replanner.replan

    def spy(*args, **kw):
        plan = original(*args, **kw)
        if kw.get("free_time"):
            periods.append(plan.period)
        if calls is not None and kw.get("landing") is None:  # (not the touchdown replans)
            calls.append((args[0], bool(kw.get("free_time")), plan.feasible, plan.period))
        return plan

    replanner.replan = spy
    return ps.run(), ctrl, periods


def test_free_step_time_keeps_the_period_range_and_talos_survives_a_push_fixed_time_does_not() -> None:
    res_fixed, _, periods_fixed = timed_push_walk(False)
    res, ctrl, periods = timed_push_walk(True)
    T = ctrl.walk_gait.period
    lo, hi = ctrl.params.feedback_period_range
    assert (lo, hi) == (0.8, 1.5) and T == pytest.approx(1.0)
    # MuJoCo's outcome: with the touchdown time fixed the push is a fall, replanned it is walked.
    assert res_fixed.applied and not res_fixed.survived and not periods_fixed
    assert res.applied and res.survived and res.report.steps_completed == 4
    # Every free-time replan chose a period within the range, and the push shortened a step.
    assert periods and min(periods) >= lo * T - 1e-9 and max(periods) <= hi * T + 1e-9
    assert min(periods) < 0.95 * T
    # The steps as walked (one start to the next, the controller's clock against the range; a
    # touchdown by force may come earlier than planned, the step's end does not).
    starts = [r["t0"] for r in res.report.steps]
    for a, b in itertools.pairwise(starts):
        assert lo * T - 2e-3 <= b - a <= hi * T + 2e-3


def test_step_time_freed_only_for_infeasible_replans_walks_the_push_fixed_time_falls() -> None:
    calls: list = []
    res, ctrl, periods = timed_push_walk("infeasible", calls)
    T = ctrl.walk_gait.period
    lo, hi = ctrl.params.feedback_period_range
    # MuJoCo's outcome: the push that the fixed-time walk falls from (test above) is walked.
    assert res.applied and res.survived and res.report.steps_completed == 4
    fixed = [c for c in calls if not c[1]]
    free = [c for c in calls if c[1]]
    assert fixed and free
    # Each free-time solve follows, at the same instant, a fixed-time one that was infeasible,
    # and every infeasible fixed-time plan was solved again; before the push none was.
    for i, (t, is_free, _, _) in enumerate(calls):
        if is_free:
            assert i > 0 and calls[i - 1][0] == t and not calls[i - 1][1] and not calls[i - 1][2]
        elif not calls[i][2]:
            assert i + 1 < len(calls) and calls[i + 1][0] == t and calls[i + 1][1]
    assert min(t for t, *_ in free) >= res.push_start - 1e-9
    # Until the first retime the steps keep the nominal period (later fixed-time replans keep
    # their step's touchdown, which a retime may have moved).
    first = min(t for t, *_ in free)
    assert all(p == pytest.approx(T, abs=1e-9) for t, _, _, p in fixed if t < first)
    assert periods and min(periods) >= lo * T - 1e-9 and max(periods) <= hi * T + 1e-9
    # Counted: in the controller, the step records, the metrics and the report.
    n = len(free)
    assert ctrl.retimed_replans == n == res.report.metrics["retimed_replans"]
    assert sum(r.get("retimed_replans", 0) for r in res.report.steps) == n
    assert ctrl.replans == len(fixed)
    assert f"when the fixed-time plan is infeasible: {n} replans retimed" in res.report.format()


def test_feedback_period_range_is_checked() -> None:
    for bad in ((0.0, 1.5), (1.1, 1.5), (0.8, 0.9), (0.8, 6.0), (0.8, float("nan")), (True, 1.5), 0.8):
        with pytest.raises(WalkParameterError, match="feedback_period_range"):
            walk_parameters("legs", feedback_period_range=bad)
    # a range that misses the robot's step periods at this period: named at the walk's start
    from sim.walk import WalkSimulation

    with pytest.raises(WalkParameterError, match="feedback_period_range"):
        WalkSimulation(
            walk_parameters("legs", steps=1, period=2.5, feedback_rate=50.0,
                            feedback_period_range=(1.0, 1.0))
        )  # fmt: skip
