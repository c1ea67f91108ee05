"""The native path of box-only problems (the controller's per-tick QP): native OSQP after the first
solve sets its workspace up, native DAQP always, :meth:`QpSolver.solve` takes an inlined path
(``_check_box``). It must give what the general path gives and fail the same way.

References: the KKT residual with multipliers fitted independently (scipy ``lsq_linear``, as in
``test_wbc_qp_qp``), quadprog through qpsolvers (a second solver), and the general path of a
fresh solver on the same problem.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_wbc_qp_qp import kkt_residual

from wbc_qp import QpProblem, QpSolveError, QpSolver, available_solvers


def box_problem(seed: int) -> QpProblem:
    """Strictly convex QP whose unconstrained optimum leaves its box (the controller's shape)."""
    rng = np.random.default_rng(seed)
    j = rng.normal(size=(12, 12))
    h = j.T @ j + 1e-3 * np.eye(12)
    c = -h @ rng.normal(0.0, 2.0, 12)
    lower = rng.uniform(-1.5, -0.5, 12)
    upper = rng.uniform(0.5, 1.5, 12)
    return QpProblem(h, c, None, None, None, None, lower, upper)


@pytest.fixture
def box_calls(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Counts the solves that took the inlined box path."""
    calls: list[int] = []
    original = QpSolver._check_box

    def spy(self: QpSolver, problem: QpProblem, x: np.ndarray, *rest: object) -> object:
        calls.append(x.shape[0])
        return original(self, problem, x, *rest)

    monkeypatch.setattr(QpSolver, "_check_box", spy)
    return calls


def test_box_path_solutions_satisfy_kkt_and_match_a_second_solver(box_calls: list[int]) -> None:
    """A warm-started sequence of box problems on one solver (all but the first on the inlined
    path): every solution within the bounds exactly, KKT-stationary, equal to quadprog's and to
    the general path's (a fresh solver) within 1e-7."""
    solver = QpSolver("osqp")
    other = "quadprog" if "quadprog" in available_solvers() else None
    active = 0
    for seed in range(12):
        p = box_problem(seed)
        res = solver.solve(p)
        x = res.x
        assert np.all(x >= p.lower) and np.all(x <= p.upper)  # exactly (projected)
        primal, stat = kkt_residual(p, x)
        assert primal == 0.0 and stat < 1e-6
        fresh = QpSolver("osqp").solve(p)  # the general path (first solve of its solver)
        np.testing.assert_allclose(x, fresh.x, atol=1e-7, rtol=0)
        assert res.status == fresh.status and res.z is None and res.y is None
        np.testing.assert_allclose(res.z_box, fresh.z_box, atol=1e-6, rtol=0)
        if other is not None:
            np.testing.assert_allclose(x, QpSolver(other).solve(p).x, atol=1e-7, rtol=0)
        active += int(np.sum((x <= p.lower + 1e-9) | (x >= p.upper - 1e-9)))
    # the general path served the first solve, the inlined one the 11 others (the fresh
    # solvers' first solves take the general path, and quadprog goes through qpsolvers)
    assert box_calls == [12] * 11
    assert active > 12  # bounds were active


def test_box_path_fails_like_the_general_path(box_calls: list[int]) -> None:
    """Data OSQP rejects (lower > upper), a solve stopped at its iteration cap and a residual
    check that cannot pass raise QpSolveError carrying the problem, on the inlined path as on
    the general one."""
    p = box_problem(0)
    bad = p._replace(lower=p.upper + 1.0)
    solver = QpSolver("osqp")
    solver.solve(p)  # sets the workspace up
    with pytest.raises(QpSolveError) as inlined:
        solver.solve(bad)  # rejected by the update: never solved (the old data kept by OSQP)
    with pytest.raises(QpSolveError) as general:
        QpSolver("osqp").solve(bad)  # rejected by the setup
    assert box_calls == []
    assert "rejected" in inlined.value.status and "rejected" in general.value.status
    np.testing.assert_array_equal(inlined.value.problem.lower, bad.lower)
    res = solver.solve(p)  # the failure rebuilt the workspace: solved again
    np.testing.assert_allclose(res.x, QpSolver("osqp").solve(p).x, atol=1e-7, rtol=0)

    capped = QpSolver("osqp")
    capped.solve(p)
    ws = capped._workspaces[(12, 0, 0)]
    ws.solver.update_settings(max_iter=1, polishing=False, warm_starting=False)
    with pytest.raises(QpSolveError, match="maximum iterations") as exc:
        capped.solve(box_problem(1))
    assert box_calls == [] and exc.value.details["iterations"] == 1

    # tolerances no solution meets: the general path (a first solve) and the inlined one (the
    # workspace set up with the default tolerances, then tightened) fail their residual check
    with pytest.raises(QpSolveError, match="residual check failed"):
        QpSolver("osqp", primal_tol=1e-300, dual_tol=1e-300).solve(p)
    loose = QpSolver("osqp")
    assert loose.solve(p).dual_residual > 1e-300
    loose.primal_tol = loose.dual_tol = 1e-300
    with pytest.raises(QpSolveError, match="residual check failed") as exc:
        loose.solve(p)
    assert exc.value.details["dual_residual"] > 1e-300
    assert box_calls == [12]


@pytest.mark.skipif("daqp" not in available_solvers(), reason="daqp not installed")
def test_daqp_box_path_matches_kkt_and_the_general_path(box_calls: list[int]) -> None:
    """Native DAQP on box problems (every solve on the inlined path, warm-started from the last
    active set): KKT-stationary, within the bounds, equal to DAQP through qpsolvers (the
    general path) and to OSQP within 1e-7; an infeasible box raises QpSolveError."""
    solver = QpSolver("daqp")
    for seed in range(8):
        p = box_problem(seed)
        res = solver.solve(p)
        assert np.all(res.x >= p.lower) and np.all(res.x <= p.upper)
        primal, stat = kkt_residual(p, res.x)
        assert primal == 0.0 and stat < 1e-8
        general = QpSolver("daqp", native=False).solve(p)
        np.testing.assert_allclose(res.x, general.x, atol=1e-9, rtol=0)
        np.testing.assert_allclose(res.x, QpSolver("osqp").solve(p).x, atol=1e-7, rtol=0)
        assert res.status == "solved" and res.z is None and res.y is None
    assert box_calls == [12] * 8
    p = box_problem(0)
    with pytest.raises(QpSolveError) as exc:
        solver.solve(p._replace(lower=p.upper + 1.0))
    assert exc.value.status.startswith("exitflag")
    assert solver._last_dual is None  # the failure forgot the warm start
