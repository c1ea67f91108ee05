"""The per-tick float forms of the walking controller's sensing and support geometry, against
independent references (scipy's convex hull, the vectorised numpy forms)."""

from __future__ import annotations

import math

import numpy as np
from _reference import scipy_hull_margin

from wbc_qp.walking.sensing import feet_zmp, feet_zmp_floats
from wbc_qp.walking.support import hull_margins, polygon_margins


def _two_feet(rng: np.random.Generator) -> np.ndarray:
    """Corners (8, 2) of two rotated, shifted foot rectangles (the double support)."""
    signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)
    out = []
    for side in (1.0, -1.0):
        a = rng.uniform(-0.5, 0.5)
        rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        centre = np.array([rng.uniform(-0.2, 0.2), side * rng.uniform(0.05, 0.12)])
        out.append((signs * rng.uniform(0.03, 0.12, 2)) @ rot.T + centre)
    return np.concatenate(out)


def test_hull_margins_match_scipy_hull_and_pairwise_form() -> None:
    rng = np.random.default_rng(11)
    for k in range(300):
        pts = _two_feet(rng) if k % 2 else rng.normal(size=(8, 2))
        q = rng.normal(size=(2, 2)) * (0.15 if k % 2 else 1.5)
        got = hull_margins([tuple(p) for p in pts.tolist()], q.tolist())
        ref = [scipy_hull_margin(pts, x) for x in q]
        assert np.allclose(got, ref, atol=1e-12)
        assert np.allclose(got, polygon_margins(pts, q), atol=1e-12)


def test_hull_margins_degenerate_points_fall_back() -> None:
    # collinear corners: no area; the pairwise form decides (1 m off the segment: -1 m)
    pts = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]
    queries = [[1.0, 1.0], [3.0, 0.5]]
    got = hull_margins(pts, queries)
    assert got == polygon_margins(np.array(pts), np.array(queries)).tolist()
    assert math.isclose(got[0], -1.0, abs_tol=1e-12)
    # a vertex of the hull is on the boundary
    square = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
    assert hull_margins(square, [[1.0, 1.0], [0.5, 0.5]]) == [0.0, 0.5]
    nan = hull_margins(square, [[math.nan, 0.5]])[0]
    assert math.isnan(nan) and math.isnan(
        polygon_margins(np.array(square), np.array([[math.nan, 0.5]]))[0]
    )


def test_feet_zmp_floats_match_vectorised_form() -> None:
    rng = np.random.default_rng(5)
    for k in range(200):
        w = rng.normal(size=(2, 6)) * [5.0, 5.0, 200.0, 3.0, 3.0, 1.0]
        w[:, 2] = np.abs(w[:, 2]) * (k % 4 != 0)  # some ticks with no foot loaded
        rot = []
        for _ in range(2):
            q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
            rot.append(q * np.sign(np.linalg.det(q)))
        rot_a = np.array(rot)
        pos = rng.normal(size=(2, 3)) * 0.2
        ref = feet_zmp(w, rot_a, pos, 10.0)
        fl, fr, cl, cr, zx, zy = feet_zmp_floats(
            w.tolist(), (rot[0].tolist(), rot[1].tolist()), (pos[0].tolist(), pos[1].tolist()), 10.0
        )
        assert [fl, fr] == ref.normal_force.tolist()
        assert [cl, cr] == ref.contact.tolist()
        assert np.allclose([zx, zy], ref.zmp[:2], rtol=0.0, atol=1e-12)


def test_scalar_time_evaluation_matches_the_vectorised_path() -> None:
    """The per-tick float paths of the LIPM references (CoM, ZMP, swing) against the array path."""
    from lipm_opt import GaitParameters, plan_step

    gait = GaitParameters(period=0.8, double_support_ratio=0.2, com_height=0.6)
    plan = plan_step(
        gait,
        (0.01, -0.02),
        (0.05, 0.01),
        (0.0, 0.08),
        "left",
        (0.0, -0.08, 0.0),
        1.5,
        swing_yaw=(0.1, 0.3),
    )
    times = np.concatenate([np.linspace(1.5, 1.5 + 3.0 * gait.period, 97), [50.0]])
    pos, vel, acc = plan.com(times)
    zmp = plan.zmp(times)
    sp, sv, sa = plan.swing(times)
    yaw, rate, yacc = plan.swing_yaw(times)
    for i, t in enumerate(times.tolist()):
        p1, v1, a1 = plan.com(t)
        assert np.allclose(p1[0], pos[i], rtol=0.0, atol=1e-13)
        assert np.allclose(v1[0], vel[i], rtol=0.0, atol=1e-12)
        assert np.allclose(a1[0], acc[i], rtol=0.0, atol=1e-11)
        assert np.allclose(plan.zmp(t)[0], zmp[i], rtol=0.0, atol=1e-13)
        q1, w1, b1 = plan.swing(t)
        assert np.allclose(np.concatenate([q1[0], w1[0], b1[0]]), np.concatenate([sp[i], sv[i], sa[i]]))
        y1, r1, c1 = plan.swing_yaw(t)
        assert np.allclose([y1[0], r1[0], c1[0]], [yaw[i], rate[i], yacc[i]], rtol=0.0, atol=1e-12)
