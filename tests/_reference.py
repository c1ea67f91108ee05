"""Independent references and setups shared by several test modules (not a test module itself)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull


def scipy_hull_margin(points: np.ndarray, p: np.ndarray) -> float:
    """Signed distance [m] of p (2,) to the boundary of scipy's convex hull of ``points`` (N, 2)
    (positive inside), from exact point-segment distances to the hull's edges."""
    hull = ConvexHull(points)
    v = points[hull.vertices]
    inside = bool(np.all(hull.equations[:, :2] @ p + hull.equations[:, 2] <= 0.0))
    dist = []
    for a, b in zip(v, np.roll(v, -1, axis=0), strict=True):
        s = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
        dist.append(np.linalg.norm(a + s * (b - a) - p))
    return float(min(dist) if inside else -min(dist))


def home_compensator() -> tuple:
    """The bundled legs at home: (Pinocchio model, q at MuJoCo's ``home`` keyframe, its
    :class:`wbc_qp.Configuration`, a :class:`wbc_qp.StanceAnkleCompensator` on it)."""
    from sim.robot import legs_frames, load_mujoco, load_pinocchio
    from sim.state import StateMap
    from wbc_qp import Configuration, StanceAnkleCompensator

    model = load_pinocchio()
    mj = load_mujoco()
    q = StateMap(mj, model).q_to_pinocchio(mj.key("home").qpos)
    cfg = Configuration(model, q=q, **legs_frames())
    return model, q, cfg, StanceAnkleCompensator(cfg)
