"""Issue 10's stress problem: unreachable targets, limits hard, no fallback, every solver at KKT.

Double or single support from ``home``, CoM target 0.3 m forward and 0.3 m down, control period
1 ms, q <- q_ref (kinematic, the left sole fixed), gain_time = 1 ms (kinematic) or 8 ms (default).
The limits are checked against the model's ranges and velocity limits directly (not through the
controller's bounds); every few ticks the QP is checked against its KKT conditions with
multipliers fitted independently (scipy lsq_linear) and against DAQP's exact active-set solution.
The benchmark (``python -m wbc_qp.bench --scenarios stress``) runs the same problem for 10^4 ticks.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import lsq_linear
from test_wbc_qp_qp import kkt_residual

from sim.robot import legs_frames, load_mujoco, load_pinocchio, velocity_limit_vector
from sim.state import StateMap
from wbc_qp import (
    FootRectangle,
    OsqpSettings,
    PostureStackTask,
    QpSolveError,
    QpSolver,
    WbcParameters,
    WbcTargets,
    WholeBodyController,
    ZmpConstraint,
    available_solvers,
    stance_fixed_configuration,
)

MODEL = load_pinocchio()
MJ = load_mujoco()
Q_HOME = StateMap(MJ, MODEL).q_to_pinocchio(MJ.key("home").qpos)
VEL = velocity_limit_vector(MODEL)
LO, HI = MODEL.lowerPositionLimit[7:].copy(), MODEL.upperPositionLimit[7:].copy()
DT = 1e-3
SOLVERS = [
    (s, n)
    for s, n in (("osqp", True), ("daqp", True), ("quadprog", False), ("proxqp", False))
    if s in available_solvers()
]


def stress_run(
    solver: str, native: bool, support: str, gain_time: float, ticks: int, check_every: int = 0
) -> dict[str, float]:
    params = WbcParameters(gain_time=gain_time, control_period=DT, solver=solver, native_solver=native)
    wbc = WholeBodyController(MODEL, VEL, params, fallback="raise", **legs_frames())
    cfg = wbc.config.update(Q_HOME)
    t = WbcTargets.hold(cfg)
    t.com_position = t.com_position + np.array([0.3, 0.0, -0.3])
    sole = cfg.sole("left").copy()
    q, prev = Q_HOME.copy(), None
    exact = QpSolver("daqp")
    worst = {"pos": -np.inf, "vel": -np.inf, "kkt_primal": 0.0, "kkt_stat": 0.0, "vs_daqp": 0.0}
    at_bound = 0
    for k in range(ticks):
        out = wbc.step(q, support, t)
        anchor = q[7:] if prev is None else prev  # "reference_rate": |q_ref - q_ref,prev| <= v dt
        rate = np.abs(out.q_ref - anchor) / DT
        worst["pos"] = max(worst["pos"], float(np.max(np.r_[LO - out.q_ref, out.q_ref - HI])))
        worst["vel"] = max(worst["vel"], float(np.max(rate - VEL)))
        at_bound += int(np.any(rate >= VEL * (1 - 1e-9)) or np.any(out.q_ref - LO <= 1e-9))
        if check_every and k % check_every == 0:
            p = wbc.last_problem
            prim, stat = kkt_residual(p, out.qdot)
            worst["kkt_primal"] = max(worst["kkt_primal"], prim)
            worst["kkt_stat"] = max(worst["kkt_stat"], stat / (1.0 + np.abs(p.c).max()))
            ref = exact.solve(p).x
            worst["vs_daqp"] = max(worst["vs_daqp"], float(np.abs(out.qdot - ref).max()))
        prev = out.q_ref
        q = stance_fixed_configuration(MODEL, out.q_ref, "left", sole)
    worst["fallbacks"] = wbc.stats.fallbacks + wbc.stats.qp_failures
    worst["at_bound"] = at_bound
    return worst


@pytest.mark.parametrize("gain_time", [DT, 0.008])
@pytest.mark.parametrize("support", ["double", "left"])
@pytest.mark.parametrize("solver,native", SOLVERS)
def test_stress_limits_hard_no_fallback_kkt(solver: str, native: bool, support: str, gain_time: float):
    r = stress_run(solver, native, support, gain_time, ticks=150, check_every=15)
    assert r["fallbacks"] == 0
    assert r["pos"] <= 1e-9 and r["vel"] <= 1e-9  # limits hard, checked against the model
    assert r["at_bound"] >= 100  # the targets are out of reach: a limit is active most ticks
    assert r["kkt_primal"] <= 1e-9
    assert r["kkt_stat"] <= 1e-6
    # the solvers agree with DAQP's exact active-set solution [rad/s]
    assert r["vs_daqp"] <= (1e-9 if solver in ("daqp", "quadprog") else 1e-4)


def test_unpolished_osqp_is_projected_onto_the_bounds() -> None:
    """An OSQP solution without polishing crosses bounds by ~1e-6; the returned x meets them exactly."""
    wbc = WholeBodyController(
        MODEL, VEL, WbcParameters(gain_time=DT, control_period=DT), **legs_frames()
    )
    cfg = wbc.config.update(Q_HOME)
    t = WbcTargets.hold(cfg)
    t.com_position = t.com_position + np.array([0.3, 0.0, -0.3])
    wbc.step(Q_HOME, "double", t)
    p = wbc.last_problem
    raw = QpSolver("osqp", OsqpSettings(polish=False, eps_abs=1e-6, eps_rel=1e-6))
    backend = raw._backend(p, 12, 0, 0)[0]
    crossing = float(np.max(np.r_[p.lower - backend, backend - p.upper]))
    res = QpSolver("osqp", OsqpSettings(polish=False)).solve(p)
    assert crossing > 1e-9  # the raw iterate is outside by more than the 1e-9 tolerance
    assert np.all(res.x >= p.lower) and np.all(res.x <= p.upper)
    ref = QpSolver("daqp").solve(p).x

    def cost(x: np.ndarray) -> float:
        return float(0.5 * x @ p.H @ x + p.c @ x)

    # ADMM's accuracy along the weakly weighted directions: 1e-3 rad/s = 1e-6 rad in one tick,
    # at a cost within 1e-6 (relative) of the exact optimum
    assert np.abs(res.x - ref).max() <= 1e-3
    assert 0.0 <= cost(res.x) - cost(ref) <= 1e-6 * abs(cost(ref))


def test_fallbacks_obey_the_limits_and_are_counted() -> None:
    """A hard ZMP constraint with an empty polygon: infeasible QP; every fallback stays in bounds."""
    feet = {s: FootRectangle(-0.08, 0.13, -0.07, 0.07) for s in ("left", "right")}
    zc = ZmpConstraint(feet, margin=1.0)
    params = WbcParameters(gain_time=DT, control_period=DT)
    for fallback, label in (("pinv", "pinv(fallback)"), ("quadprog", "pinv(fallback)")):
        wbc = WholeBodyController(
            MODEL, VEL, params, zmp_constraint=zc, fallback=fallback, **legs_frames()
        )
        cfg = wbc.config.update(Q_HOME)
        t = WbcTargets.hold(cfg)
        t.com_position = t.com_position + np.array([0.3, 0.0, -0.3])
        out = wbc.step(Q_HOME, "double", t)
        assert out.method == label and wbc.stats.fallbacks == 1 and wbc.stats.fallback_projected == 1
        assert np.all(np.abs(out.q_ref - Q_HOME[7:]) <= VEL * DT * (1 + 1e-12))
        free = np.linalg.solve(out.jacobian, out.task_velocity)  # what an unprojected pinv sends
        assert np.max(np.abs(free) - VEL) > 1.0
    strict = WholeBodyController(
        MODEL, VEL, params, zmp_constraint=zc, fallback="raise", **legs_frames()
    )
    strict.config.update(Q_HOME)
    with pytest.raises(QpSolveError):
        strict.step(Q_HOME, "double", WbcTargets.hold(strict.config))


def test_fallback_solver_serves_the_tick() -> None:
    """A primary solver capped at one iteration fails; the fallback solver's answer is the optimum."""
    params = WbcParameters(osqp=OsqpSettings(max_iter=1, polish=False), gain_time=DT, control_period=DT)
    wbc = WholeBodyController(MODEL, VEL, params, fallback="daqp", **legs_frames())
    cfg = wbc.config.update(Q_HOME)
    t = WbcTargets.hold(cfg)
    t.com_position = t.com_position + np.array([0.05, 0.0, -0.05])
    out = wbc.step(Q_HOME, "left", t)
    assert out.method == "qp/daqp(fallback)"
    assert wbc.stats.fallbacks == wbc.stats.fallback_solver == wbc.stats.qp_failures == 1
    prim, stat = kkt_residual(wbc.last_problem, out.qdot)
    assert prim <= 1e-9 and stat <= 1e-8 * (1.0 + np.abs(wbc.last_problem.c).max())


@pytest.mark.parametrize("support", ["left", "double"])
def test_task_list_with_a_posture_task_is_bounded_least_squares(support: str) -> None:
    """Any task list: the QP equals scipy's bounded least squares of the weighted stacked rows."""
    rng = np.random.default_rng(3)
    params = WbcParameters(gain_time=DT, control_period=DT, solver="daqp", damping=0.0)
    posture = Q_HOME[7:] + rng.uniform(-0.2, 0.2, 12)
    tasks = [*WholeBodyController.default_tasks(params), PostureStackTask(posture, 2.0, 0.5)]
    wbc = WholeBodyController(MODEL, VEL, params, tasks=tasks, **legs_frames())
    cfg = wbc.config.update(Q_HOME)
    t = WbcTargets.hold(cfg)
    t.com_position = t.com_position + np.array([0.02, -0.01, -0.03])
    out = wbc.step(Q_HOME, support, t)
    assert out.jacobian.shape == (24, 12)
    j, v = out.jacobian, out.task_velocity
    assert np.allclose(j[12:], np.eye(12)) and np.allclose(v[12:], 2.0 * (posture - Q_HOME[7:]))
    sw = np.sqrt(wbc._stack_weights["double" if support == "double" else "left"])
    p = wbc.last_problem
    ref = lsq_linear(sw[:, None] * j, sw * v, bounds=(p.lower, p.upper), tol=1e-14, method="bvls")
    assert np.sum((p.upper - ref.x <= 1e-9) | (ref.x - p.lower <= 1e-9)) >= 1  # limits active
    assert np.abs(out.qdot - ref.x).max() <= 1e-8
