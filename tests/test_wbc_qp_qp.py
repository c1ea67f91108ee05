"""The QP solvers: independent KKT check, agreement between solvers, typed failures."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from sim.robot import legs_frames, load_mujoco, load_pinocchio, velocity_limit_vector
from sim.state import StateMap
from wbc_qp import (
    OsqpSettings,
    QpProblem,
    QpSolveError,
    QpSolver,
    WbcInputError,
    WbcParameters,
    WbcTargets,
    WholeBodyController,
    available_solvers,
)
from wbc_qp.qp import dual_residual, primal_residual

SOLVERS = [
    (s, n)
    for s, n in (
        ("osqp", True),
        ("osqp", False),
        ("daqp", True),
        ("daqp", False),
        ("quadprog", False),
        ("proxqp", False),
    )
    if s in available_solvers()
]


def kkt_residual(p: QpProblem, x: np.ndarray, act_tol: float = 1e-7) -> tuple[float, float]:
    """(primal violation, stationarity residual) with multipliers fitted independently.

    Active constraints are detected at x; multipliers (>= 0 for inequalities, free for equalities)
    are the bounded least-squares fit of H x + c + sum(λ_i a_i) = 0 (scipy lsq_linear).
    """
    n = x.shape[0]
    cols, lo = [], []
    for i in range(n):
        if p.upper is not None and p.upper[i] - x[i] <= act_tol:
            cols.append(np.eye(n)[i])
            lo.append(0.0)
        if p.lower is not None and x[i] - p.lower[i] <= act_tol:
            cols.append(-np.eye(n)[i])
            lo.append(0.0)
    if p.G is not None:
        for k in np.flatnonzero(p.h - p.G @ x <= act_tol):
            cols.append(p.G[k])
            lo.append(0.0)
    if p.A is not None:
        for k in range(p.A.shape[0]):
            cols.append(p.A[k])
            lo.append(-np.inf)
    grad = p.H @ x + p.c
    if cols:
        a = np.array(cols).T
        fit = lsq_linear(a, -grad, bounds=(np.array(lo), np.full(len(lo), np.inf)), tol=1e-14)
        stat = float(np.abs(a @ fit.x + grad).max())
    else:
        stat = float(np.abs(grad).max())
    return primal_residual(p, x), stat


def random_problem(seed: int, m_g: int = 4, m_a: int = 3) -> QpProblem:
    """Strictly convex, feasible QP whose unconstrained optimum violates bounds and rows of G."""
    rng = np.random.default_rng(seed)
    j = rng.normal(size=(12, 12))
    h = j.T @ j + 1e-3 * np.eye(12)
    x_free = rng.normal(0.0, 2.0, 12)
    x_feasible = rng.uniform(-0.5, 0.5, 12)
    c = -h @ x_free
    g = rng.normal(size=(m_g, 12)) if m_g else None
    hg = (g @ x_feasible + 0.1) if m_g else None
    a = rng.normal(size=(m_a, 12)) if m_a else None
    b = (a @ x_feasible) if m_a else None
    return QpProblem(h, c, g, hg, a, b, -np.ones(12), np.ones(12))


def controller_problem() -> QpProblem:
    """A double-support whole-body QP with limits active (slow joints, large CoM error)."""
    model = load_pinocchio()
    mj = load_mujoco()
    q = StateMap(mj, model).q_to_pinocchio(mj.key("home").qpos)
    wbc = WholeBodyController(
        model, velocity_limit_vector(model), WbcParameters(velocity_limit_scale=0.05), **legs_frames()
    )
    wbc.config.update(q)
    t = WbcTargets.hold(wbc.config)
    t.com_position = t.com_position + np.array([0.03, -0.02, -0.04])
    wbc.step(q, "double", t)
    assert wbc.last_problem is not None
    return wbc.last_problem


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_osqp_solution_satisfies_kkt(seed: int) -> None:
    p = random_problem(seed)
    res = QpSolver("osqp").solve(p)
    assert np.sum(np.abs(res.x) >= 1 - 1e-7) >= 1  # some bound is active
    prim, stat = kkt_residual(p, res.x)
    assert prim <= 1e-7
    assert stat <= 1e-6 * (1.0 + np.abs(p.c).max())


@pytest.mark.parametrize("solver,native", SOLVERS)
def test_solvers_agree(solver: str, native: bool) -> None:
    for p in (random_problem(3), random_problem(4, m_g=0, m_a=0), controller_problem()):
        ref = QpSolver("osqp").solve(p).x
        res = QpSolver(solver, native=native).solve(p)
        assert np.abs(res.x - ref).max() <= 1e-6
        prim, stat = kkt_residual(p, res.x)
        assert prim <= 1e-6 and stat <= 1e-5 * (1.0 + np.abs(p.c).max())
        # the solver's own multipliers satisfy stationarity too
        assert dual_residual(p, res.x, res.z, res.y, res.z_box) <= 1e-5 * (1.0 + np.abs(p.c).max())


def test_controller_problem_has_active_limits_and_satisfies_kkt() -> None:
    p = controller_problem()
    res = QpSolver("osqp").solve(p)
    active = np.sum((res.x - p.lower <= 1e-7) | (p.upper - res.x <= 1e-7))
    assert active >= 1
    prim, stat = kkt_residual(p, res.x)
    assert prim <= 1e-7 and stat <= 1e-6 * (1.0 + np.abs(p.c).max())


def test_osqp_is_silent(capfd: pytest.CaptureFixture[str]) -> None:
    """No 'Polishing not needed' line per solve (osqp/osqp#785), native or through qpsolvers."""
    p = random_problem(5)
    free = p._replace(
        lower=-1e3 * np.ones(12), upper=1e3 * np.ones(12), G=None, h=None
    )  # nothing active
    for native in (True, False):
        QpSolver("osqp", native=native).solve(free)
    out = capfd.readouterr()
    assert "Polishing" not in out.out + out.err


def test_failure_raises_typed_error_with_the_problem() -> None:
    p = random_problem(6, m_g=0, m_a=0)
    infeasible = p._replace(A=np.ones((1, 12)), b=np.array([100.0]))  # sum(x) = 100 with |x| <= 1
    for solver, native in (("osqp", True), ("daqp", True), ("quadprog", False)):
        s = QpSolver(solver, native=native)
        with pytest.raises(QpSolveError) as info:
            s.solve(infeasible)
        assert info.value.solver == s.name and s.n_failures == 1
        assert np.array_equal(info.value.problem.A, infeasible.A)
        assert "primal_tol" in info.value.details
    # an iteration cap too small to converge is caught as well
    capped = QpSolver("osqp", OsqpSettings(max_iter=1, polish=False))
    with pytest.raises(QpSolveError, match="osqp"):
        capped.solve(random_problem(7))


def test_settings_and_names_are_validated() -> None:
    with pytest.raises(WbcInputError, match=r"eps_abs must be in \(0, 1e-6\]"):
        OsqpSettings(eps_abs=1e-3)
    with pytest.raises(WbcInputError, match="solver must be one of"):
        QpSolver("no_such_solver")
    kw = OsqpSettings().as_osqp_kwargs()
    assert kw["eps_abs"] == kw["eps_rel"] == 1e-6
    assert kw.get("polishing", kw.get("polish")) is True


def _soft_row_problem() -> QpProblem:
    """min 1/2 (x0 - 5)² + 1/2 x1² + 1/2 σ² s.t. x0 - σ <= 1, -10 <= x <= 10, σ >= 0.

    By hand (KKT): the row is active, x0 = 3, σ = 2, its multiplier 2 (x0 - 5 + 2 = 0, σ - 2 = 0).
    """
    return QpProblem(
        np.eye(3),
        np.array([-5.0, 0.0, 0.0]),
        np.array([[1.0, 0.0, -1.0]]),
        np.array([1.0]),
        None,
        None,
        np.array([-10.0, -10.0, 0.0]),
        np.array([10.0, 10.0, np.inf]),
    )


def test_soft_row_slack_is_raised_to_cover_an_unpolished_solution() -> None:
    """A raw point whose slack is 3e-5 short of its row (beyond primal_tol 1e-5, stationarity within
    dual_tol) is accepted with the slack raised to the KKT value, the other variables untouched."""
    p = _soft_row_problem()
    solver = QpSolver("osqp")
    short = np.array([3.0, 0.0, 2.0 - 3e-5])
    solver._backend = lambda *_: (short.copy(), True, "solved", 1, np.array([2.0]), None, np.zeros(3))
    with pytest.raises(QpSolveError, match="residual check failed"):
        solver.solve(p)  # without the slack declared, the row stays violated by 3e-5
    res = solver.solve(p, [(2, np.array([0]))])
    np.testing.assert_allclose(res.x, [3.0, 0.0, 2.0], rtol=0, atol=1e-12)
    assert primal_residual(p, res.x) <= 1e-12
    for name, native in SOLVERS:  # and the real solvers give the hand KKT point
        x = QpSolver(name, native=native).solve(p, [(2, np.array([0]))]).x
        np.testing.assert_allclose(x, [3.0, 0.0, 2.0], atol=1e-5)
