"""The LIPM walk closed through the replanner (lipm_opt.feedback_walk): its exact propagation
against solve_ivp, the undisturbed walk against plan_step, and pushes the per-step replan of the
thesis cannot take but continuous replanning (with the free remaining time) can."""

import itertools

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lipm_opt import GaitParameters, plan_step
from lipm_opt.feedback import Replanner, SteppingLimits
from lipm_opt.feedback_walk import propagate, simulate_walk

GAIT = GaitParameters(n_preview=3, period=0.8, double_support_ratio=0.2, step_width=0.2)
LIMITS = SteppingLimits()


def test_propagation_is_the_lipm_ode():
    plan = plan_step(GAIT, (-0.05, 0.02), (0.3, -0.2), (0.0, 0.1), "left", (-0.2, -0.1, 0.0), 1.0)
    w = GAIT.omega
    y0 = np.array([-0.04, 0.03, 0.5, -0.1])  # not the bounded state: the unstable mode grows
    rhs = lambda t, s: np.concatenate([s[2:], w * w * (s[:2] - plan.zmp(t)[0])])  # noqa: E731
    for t0, t1 in ((1.0, 1.3), (1.5, 2.2), (1.0, 3.5)):  # inside a piece, across knots
        cuts = [t0, *[k for k in plan.zmp_trajectory.knots if t0 < k < t1], t1]
        y = y0
        for a, b in itertools.pairwise(cuts):
            y = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
        np.testing.assert_allclose(propagate(plan.zmp_trajectory, w, t0, t1, y0), y, atol=1e-8)


@pytest.mark.parametrize("rate", [None, 50.0])
def test_undisturbed_walk_lands_the_nominal_steps(rate):
    res = simulate_walk(Replanner(GAIT, LIMITS), 6, rate=rate)
    assert not res.fell and res.steps == 6 and res.infeasible == 0
    nominal = plan_step(
        GaitParameters(period=0.8, double_support_ratio=0.2, step_width=0.2, n_preview=6,
                       velocity_policy="thesis"),
        (0.0, 0.05), (0.0, 0.0), (0.1, 0.1), "left", (-0.1, -0.1, 0.0), 0.0,
    )  # fmt: skip
    np.testing.assert_allclose(res.landings[:2], nominal.footholds[:2], atol=2e-3)
    steps = np.diff(np.array(res.landings), axis=0)
    np.testing.assert_allclose(steps[:, 0], 0.25, atol=5e-3)  # d_ss + Δx of the gait
    np.testing.assert_allclose(np.abs(steps[:, 1]), 0.2, atol=5e-3)
    np.testing.assert_allclose(res.periods, 0.8, atol=1e-9)


@pytest.mark.parametrize("push", [(-0.3, 0.0), (0.0, -0.3), (0.3, 0.0)])
def test_continuous_replanning_takes_pushes_the_per_step_replan_cannot(push):
    rp = Replanner(GAIT, LIMITS)
    assert simulate_walk(rp, 6, rate=None, push_dv=push).fell
    res = simulate_walk(rp, 6, rate=50.0, free_time=True, push_dv=push)
    assert not res.fell and res.steps == 6
    land = np.array([(0.1, 0.1), *res.landings])
    steps = np.diff(land, axis=0)
    assert np.all(steps[:, 0] <= LIMITS.step_forward + 1e-9)
    assert np.all(steps[:, 0] >= -LIMITS.step_backward - 1e-9)
    widths = np.abs(steps[:, 1])
    assert np.all(widths >= LIMITS.min_width - 1e-9) and np.all(widths <= LIMITS.max_width + 1e-9)
    signs = np.sign(steps[:, 1])
    np.testing.assert_array_equal(signs, -((-1.0) ** np.arange(6)))  # right, left, ...: no cross-over
    t_min, t_max = LIMITS.period_bounds
    assert all(t_min - 1e-9 <= p <= t_max + 1e-9 for p in res.periods)
    assert min(res.periods) < 0.8 - 0.05  # at least one step landed earlier than planned


def test_push_scan_cli(tmp_path, capsys):
    from lipm_opt.feedback_walk import main

    out = tmp_path / "scan.json"
    assert main(["--steps", "5", "--max-push", "0.3", "--resolution", "0.3", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "smallest push that fell" in text and "remaining time free" in text
    import json

    data = json.loads(out.read_text())
    runs = data["outcomes"]["per-step replan (4.3.1.1)"]["-x"]
    assert runs == [[0.3, False]]  # as in the walk test above
    assert data["outcomes"]["50 Hz, remaining time free"]["-x"] == [[0.3, True]]
    for argv, flag in ((["--steps", "1"], "--steps"), (["--resolution", "0"], "--resolution"),
                       (["--out", str(tmp_path / "x.txt")], "--out")):  # fmt: skip
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"error: {flag}")
