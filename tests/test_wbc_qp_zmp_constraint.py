"""The LIPM-predicted ZMP constraint (thesis 6.2) and its support polygon."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import ConvexHull

from sim.model_data import foot_box
from sim.robot import legs_frames, load_mujoco, load_pinocchio, velocity_limit_vector
from sim.state import StateMap
from wbc_qp import (
    Configuration,
    FootRectangle,
    WbcInputError,
    WbcParameters,
    WbcTargets,
    WholeBodyController,
    ZmpConstraint,
    convex_hull,
    halfplanes,
    stance_fixed_configuration,
)

MODEL = load_pinocchio()
MJ = load_mujoco()
Q_HOME = StateMap(MJ, MODEL).q_to_pinocchio(MJ.key("home").qpos)


def model_feet() -> dict[str, FootRectangle]:
    """Foot rectangles of the bundled model (the MJCF's foot boxes), in the sole frames."""
    out = {}
    for side in ("left", "right"):
        c, h = foot_box(side)
        out[side] = FootRectangle(c[0] - h[0], c[0] + h[0], c[1] - h[1], c[1] + h[1])
    return out


def test_convex_hull_and_halfplanes_match_qhull() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        pts = rng.normal(size=(8, 2))
        ours = convex_hull(pts)
        ref = ConvexHull(pts)
        assert {tuple(v) for v in ours} == {tuple(v) for v in pts[ref.vertices]}
        x, y = ours[:, 0], ours[:, 1]
        assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0  # counter-clockwise
        a, b = halfplanes(ours)
        probe = rng.normal(size=(200, 2))
        inside_ours = np.all(probe @ a.T <= b + 1e-12, axis=1)
        inside_ref = np.all(probe @ ref.equations[:, :2].T + ref.equations[:, 2] <= 1e-12, axis=1)
        assert np.array_equal(inside_ours, inside_ref)


def test_polygon_of_double_support_contains_both_feet() -> None:
    cfg = Configuration(MODEL, q=Q_HOME, **legs_frames())
    zc = ZmpConstraint(model_feet())
    poly = zc.polygon(cfg, "double")
    corners = []
    for side, rect in model_feet().items():
        m = cfg.sole(side)
        corners.append((rect.corners() @ m.rotation.T + m.translation)[:, :2])
    ref = ConvexHull(np.vstack(corners))
    assert abs(ConvexHull(poly).volume - ref.volume) <= 1e-12
    assert poly.shape[0] == 4  # flat aligned feet: a rectangle


def _com_velocity_pinocchio(q: np.ndarray, qdot: np.ndarray, base: str) -> np.ndarray:
    """CoM velocity by Pinocchio with the base velocity that keeps ``base`` sole still (independent)."""
    data = MODEL.createData()
    pin.computeJointJacobians(MODEL, data, q)
    pin.updateFramePlacements(MODEL, data)
    jf = pin.getFrameJacobian(MODEL, data, MODEL.getFrameId(f"{base}_sole"), pin.LOCAL_WORLD_ALIGNED)
    v = np.zeros(18)
    v[6:] = qdot
    v[:6] = -np.linalg.solve(jf[:, :6], jf[:, 6:] @ qdot)
    pin.centerOfMass(MODEL, data, q, v)
    return data.vcom[0].copy()


@pytest.mark.parametrize("constrained", [True, False])
def test_predicted_zmp_stays_in_the_polygon(constrained: bool) -> None:
    """A step in the commanded CoM velocity (0 -> 0.3 m/s): unconstrained, the ZMP jumps metres away."""
    dt = 1e-3
    zc = ZmpConstraint(model_feet()) if constrained else None
    wbc = WholeBodyController(
        MODEL,
        velocity_limit_vector(MODEL),
        WbcParameters(gain_time=dt, control_period=dt),
        zmp_constraint=zc,
        **legs_frames(),
    )
    wbc.config.update(Q_HOME)
    t = WbcTargets.hold(wbc.config)
    t.com_xy_velocity = np.array([0.3, 0.05])
    sole = wbc.config.sole("left").copy()
    ref_hull = ConvexHull(ZmpConstraint(model_feet()).polygon(wbc.config, "double"))
    q, prev = Q_HOME.copy(), np.zeros(2)
    worst = -np.inf
    for _ in range(300):
        out = wbc.step(q, "double", t)
        vcom = _com_velocity_pinocchio(q, out.qdot, "left")
        com = pin.centerOfMass(MODEL, MODEL.createData(), q)
        zmp = com[:2] - (vcom[:2] - prev) / (9.81 / com[2] * dt)
        prev = vcom[:2]
        worst = max(worst, float(np.max(ref_hull.equations[:, :2] @ zmp + ref_hull.equations[:, 2])))
        q = stance_fixed_configuration(MODEL, out.q_ref, "left", sole)
    assert np.allclose(prev, [0.3, 0.05], atol=1e-5)  # the command is reached either way
    if constrained:
        assert worst <= 1e-6
        assert worst >= -1e-6  # the constraint was active (the ZMP touched the edge)
    else:
        assert worst > 1.0


def test_validation() -> None:
    with pytest.raises(WbcInputError, match="x_min < x_max"):
        FootRectangle(0.1, 0.0, -0.05, 0.05)
    with pytest.raises(WbcInputError, match="feet"):
        ZmpConstraint({"left": model_feet()["left"]})
    with pytest.raises(WbcInputError, match="margin"):
        ZmpConstraint(model_feet(), margin=-0.01)


def test_soft_zmp_constraint_slack_covers_the_predicted_zmp_and_satisfies_kkt() -> None:
    """Soft: the slack σ is the predicted ZMP's distance outside (independent Pinocchio CoM velocity);
    the QP with the slack meets KKT; an exact-penalty linear weight gives the hard solution."""
    from test_wbc_qp_qp import kkt_residual

    dt, horizon = 1e-3, 0.02
    feet = model_feet()
    params = WbcParameters(gain_time=dt, control_period=dt, solver="daqp")
    soft = WholeBodyController(
        MODEL,
        velocity_limit_vector(MODEL),
        params,
        zmp_constraint=ZmpConstraint(feet, weight=1e3, horizon=horizon),
        **legs_frames(),
    )
    exact = ZmpConstraint(feet, weight=1e3, linear_weight=1e7, horizon=horizon)
    hard = ZmpConstraint(feet, horizon=horizon)
    pair = [
        WholeBodyController(
            MODEL, velocity_limit_vector(MODEL), params, zmp_constraint=z, **legs_frames()
        )
        for z in (exact, hard)
    ]
    soft.config.update(Q_HOME)
    t = WbcTargets.hold(soft.config)
    t.com_xy_velocity = np.array([0.3, 0.05])
    sole = soft.config.sole("left").copy()
    hull = ConvexHull(ZmpConstraint(feet).polygon(soft.config, "double"))
    q, prev = Q_HOME.copy(), np.zeros(2)
    worst_gap, max_slack, kkt = 0.0, 0.0, 0.0
    for _ in range(100):
        out = soft.step(q, "double", t)
        sigma = float(soft.last_slack[0])
        vcom = _com_velocity_pinocchio(q, out.qdot, "left")
        com = pin.centerOfMass(MODEL, MODEL.createData(), q)
        zmp = com[:2] - (vcom[:2] - prev) / (9.81 / com[2] * horizon)
        prev = vcom[:2]
        outside = float(np.max(hull.equations[:, :2] @ zmp + hull.equations[:, 2]))
        worst_gap = max(worst_gap, abs(max(outside, 0.0) - sigma))  # σ = distance outside
        max_slack = max(max_slack, sigma)
        p = soft.last_problem
        kkt = max(kkt, kkt_residual(p, soft.last_qp.x)[1] / (1.0 + np.abs(p.c).max()))
        a, b = (c.step(q, "double", t).qdot for c in pair)
        assert np.abs(a - b).max() <= 1e-6  # exact penalty = hard constraint
        q = stance_fixed_configuration(MODEL, out.q_ref, "left", sole)
    assert max_slack > 1e-3  # the soft constraint gave way (the hard one binds)
    assert worst_gap <= 1e-6
    assert kkt <= 1e-8
