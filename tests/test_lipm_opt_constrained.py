"""Constrained steps: the exact fixed-period QP (KKT, second solver) and the IPOPT free-period plan."""

import itertools
import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import quad

from lipm_opt import (
    ConstrainedSolveError,
    InvalidParameterError,
    Lipm,
    axis_qp,
    solve_constrained,
    solve_step_length,
)
from lipm_opt import constrained as constrained_module

KW = {
    "period": 1.0,
    "double_support_ratio": 0.1,
    "single_support_length": 0.05,
    "n_steps": 3,
    "com_pos": (-0.075, 0.02),
    "com_vel": (0.38, 0.31),
    "zmp0": (0.0, 0.1),
}


def quad_xu0(sol, omega, d):
    zmp = sol.zmp_trajectory
    f = lambda tau: omega * math.exp(-omega * (tau - sol.t0)) * sol.zmp(tau)[0, d]  # noqa: E731
    total = sum(quad(f, a, b, epsabs=1e-14, epsrel=1e-13)[0] for a, b in itertools.pairwise(zmp.knots))
    return total + zmp.final[d] * math.exp(-omega * (zmp.end - sol.t0))


def _random_qp(rng, k):
    b = rng.normal(size=k) * rng.uniform(0.01, 1.0, k)
    lo = rng.uniform(-1.0, 0.0, k)
    hi = lo + rng.uniform(0.1, 1.5, k)
    nom = rng.uniform(-1.2, 1.2, k)
    w = rng.uniform(0.2, 3.0, k)
    return b, nom, w, lo, hi


def test_axis_qp_kkt_and_second_solver():
    rng = np.random.default_rng(17)
    for _ in range(40):
        k = int(rng.integers(1, 6))
        b, nom, w, lo, hi = _random_qp(rng, k)
        x_feas = rng.uniform(lo, hi)
        c = float(b @ x_feas)  # reachable by construction
        res = axis_qp(b, c, nom, w, lo, hi)
        assert res.feasible and abs(res.residual) <= 1e-12
        x, lam = res.x, res.multiplier
        assert np.all(x >= lo - 1e-15) and np.all(x <= hi + 1e-15)
        # KKT: 2 w (x - nom) - λ b = μ_lo - μ_hi with μ >= 0 on the active bounds only
        grad = 2 * w * (x - nom) - lam * b
        free = (x > lo + 1e-12) & (x < hi - 1e-12)
        np.testing.assert_allclose(grad[free], 0.0, atol=1e-9)
        assert np.all(grad[np.isclose(x, lo) & ~free] >= -1e-9)
        assert np.all(grad[np.isclose(x, hi) & ~free] <= 1e-9)
        # a second solver on the same QP (qpOASES through casadi.conic) agrees
        qp = ca.conic(
            "qp",
            "qpoases",
            {"h": ca.Sparsity.dense(k, k), "a": ca.Sparsity.dense(1, k)},
            {"printLevel": "none", "error_on_fail": True},
        )
        ref = qp(h=np.diag(2 * w), g=-2 * w * nom, a=b[None, :], lba=c, uba=c, lbx=lo, ubx=hi)
        np.testing.assert_allclose(x, np.array(ref["x"]).reshape(-1), atol=1e-9)
        assert np.sum(w * (x - nom) ** 2) == pytest.approx(
            float(ref["cost"]) + np.sum(w * nom**2), abs=1e-9
        )


def test_axis_qp_unbounded_and_infeasible():
    rng = np.random.default_rng(3)
    b, nom, w = rng.normal(size=4), rng.normal(size=4), rng.uniform(0.5, 2, 4)
    inf = np.full(4, np.inf)
    res = axis_qp(b, 0.7, nom, w, -inf, inf)
    # unbounded: the closed-form minimum-weighted-norm correction
    lam = 2 * (0.7 - b @ nom) / np.sum(b**2 / w)
    np.testing.assert_allclose(res.x, nom + lam * b / (2 * w), atol=1e-12)
    # unreachable: the box vertex closest in b·x, and no box point does better
    lo, hi = np.zeros(4), np.ones(4)
    c = float(np.sum(np.abs(b))) + 1.0
    res = axis_qp(b, c, nom, w, lo, hi)
    assert not res.feasible
    samples = rng.uniform(lo, hi, size=(2000, 4))
    assert abs(res.residual) <= np.min(np.abs(samples @ b - c)) + 1e-12


def test_fixed_period_unbounded_equals_case2():
    lip = Lipm(0.59)
    sol = solve_constrained(lip, **KW)
    w = lip.omega
    assert sol.method == "qp" and sol.feasible
    for d, lateral in ((0, False), (1, True)):
        ref = solve_step_length(
            lip,
            period=1.0,
            double_support_ratio=0.1,
            single_support_length=0.05 if d == 0 else 0.0,
            n_steps=3,
            com_pos=KW["com_pos"][d],
            com_vel=KW["com_vel"][d],
            zmp0=KW["zmp0"][d],
            lateral=lateral,
        )
        assert sol.shifts[0, d] == pytest.approx(ref.step_length, abs=1e-12)
        assert quad_xu0(sol, w, d) == pytest.approx(KW["com_pos"][d] + KW["com_vel"][d] / w, abs=1e-9)
    _, vel, _ = sol.com(0.0)
    np.testing.assert_allclose(vel[0], KW["com_vel"], atol=1e-12)


def test_fixed_period_per_step_stays_at_nominal_when_possible():
    lip = Lipm(0.59)
    sol = solve_constrained(
        lip,
        **KW,
        step_length_bounds=(0.0, 0.3),
        step_width_bounds=(0.1, 0.3),
        nominal=(0.2, 0.2, 1.0),
        per_step=True,
    )
    assert sol.feasible
    w = lip.omega
    for d in range(2):
        assert quad_xu0(sol, w, d) == pytest.approx(KW["com_pos"][d] + KW["com_vel"][d] / w, abs=1e-9)
    # the first step carries most of the correction (largest influence on x_u*(0))
    dev = np.abs(np.abs(sol.shifts) - 0.2)
    assert np.all(dev[0] >= dev[1:].max(axis=0) - 1e-12)


def test_free_period_ipopt_optimal_against_a_scan():
    lip = Lipm(0.59)
    kw = {**KW, "com_vel": (0.44, 0.30)}
    bounds = {"step_length_bounds": (0.0, 0.3), "step_width_bounds": (0.1, 0.3)}
    sol = solve_constrained(lip, **kw, **bounds, period_bounds=(0.6, 1.4), nominal=(0.2, 0.2, 1.0))
    assert sol.method == "ipopt" and sol.feasible and sol.solver_status == "Solve_Succeeded"
    w = lip.omega
    for d in range(2):
        assert quad_xu0(sol, w, d) == pytest.approx(kw["com_pos"][d] + kw["com_vel"][d] / w, abs=1e-9)

    def objective(s):
        return (s.shifts[0, 0] - 0.2) ** 2 + (abs(s.shifts[0, 1]) - 0.2) ** 2 + (s.period - 1.0) ** 2

    scan = [solve_constrained(lip, **{**kw, "period": t}, **bounds) for t in np.linspace(0.6, 1.4, 81)]
    feasible = [objective(s) for s in scan if s.feasible]
    assert feasible, "the scan must contain feasible periods"
    assert objective(sol) <= min(feasible) + 1e-6


def test_free_period_unreachable_reports_least_violation():
    lip = Lipm(0.59)
    kw = {**KW, "com_vel": (1.5, 0.31)}
    bounds = {"step_length_bounds": (0.0, 0.3), "step_width_bounds": (0.1, 0.3)}
    sol = solve_constrained(lip, **kw, **bounds, period_bounds=(0.6, 1.4), nominal=(0.2, 0.2, 1.0))
    assert not sol.feasible
    w = lip.omega
    target = np.array(kw["com_pos"]) + np.array(kw["com_vel"]) / w
    xu = np.array([quad_xu0(sol, w, d) for d in range(2)])
    np.testing.assert_allclose(sol.violation, xu - target, atol=1e-9)
    scan = [solve_constrained(lip, **{**kw, "period": t}, **bounds) for t in np.linspace(0.6, 1.4, 41)]
    assert not any(s.feasible for s in scan)  # really unreachable
    assert abs(sol.violation[0]) <= min(abs(s.violation[0]) for s in scan) + 1e-6


def test_ipopt_failure_raises_with_what_was_tried(monkeypatch):
    class FailingSolver:
        def __call__(self, **kwargs):
            return {"x": np.zeros(9)}

        def stats(self):
            return {"return_status": "Maximum_Iterations_Exceeded", "iter_count": 200}

    monkeypatch.setattr(constrained_module, "_nlp", lambda n, per_step: (FailingSolver(), 1))
    with pytest.raises(ConstrainedSolveError) as info:
        solve_constrained(Lipm(0.59), **KW, period_bounds=(0.6, 1.4))
    assert info.value.status == "Maximum_Iterations_Exceeded" and info.value.iterations == 200
    assert info.value.initial_guess[0] == pytest.approx(1.0)
    assert "Maximum_Iterations_Exceeded" in str(info.value)


@pytest.mark.parametrize(
    ("override", "name"),
    [
        ({"step_length_bounds": (0.3, 0.1)}, "step_length_bounds"),
        ({"step_width_bounds": (-0.1, 0.3)}, "step_width_bounds"),
        ({"period_bounds": (0.0, 1.0)}, "period_bounds"),
        ({"period_bounds": (0.5, math.inf)}, "period_bounds"),
        ({"weights": (1.0, -1.0, 1.0)}, "weights"),
        ({"nominal": (0.2, 0.2)}, "nominal"),
        ({"com_pos": (0.0, math.nan)}, "com_pos"),
        ({"stance_side": "up"}, "stance_side"),
        ({"double_support_ratio": 1.0}, "double_support_ratio"),
        ({"n_steps": 0}, "n_steps"),
    ],
)
def test_bad_inputs(override, name):
    with pytest.raises(InvalidParameterError, match=name):
        solve_constrained(Lipm(0.59), **{**KW, **override})
