"""Tests of sim.walk: the closed walking loop, its fall detection, references and geometry.

References: MuJoCo's own contact list and subtree velocity (not the force-torque sensing the
controller uses), the planner's footholds, scipy's ConvexHull with exact point-segment distances,
scipy's solve_ivp of the LIPM, and the gravity-holding servo offsets of the model's ``home``
keyframe (found there by simulation).
"""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest
from _reference import scipy_hull_margin
from scipy.integrate import solve_ivp

from sim.__main__ import main as sim_main
from sim.walk import (
    PHASES,
    WalkParameterError,
    WalkParameters,
    WalkSimulation,
    polygon_margin,
    polygon_margins,
    rectangle_margins,
    start_reference,
)

#: Shorter stand and start phases for CI time.
FAST = {"settle_time": 0.1, "start_duration": 0.8, "start_transfer": 0.3, "hold_time": 0.6}

JSON_FIELDS = (
    "steps_requested",
    "steps_completed",
    "fell",
    "fall_time",
    "fall_cause",
    "com_rms_xy",
    "zmp_rms_xy",
    "zmp_margin_min",
    "swing_rms",
    "tick_us_median",
    "tick_us_p90",
    "qp_fallbacks",
    "sim_time",
    "wall_time",
    "real_time_factor",
    "parameters",
)


def _floor_contacts(sim: WalkSimulation) -> set[str]:
    """Names of the geoms touching the floor, from MuJoCo's contact list."""
    m, d = sim.model, sim.data
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    names = set()
    for c in d.contact[: d.ncon]:
        g1, g2 = int(c.geom1), int(c.geom2)
        if floor in (g1, g2):
            other = g2 if g1 == floor else g1
            names.add(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, other))
    return names


@pytest.fixture(scope="module", params=["pinv", "qp"])
def short_walk(request: pytest.FixtureRequest) -> tuple[WalkSimulation, object]:
    sim = WalkSimulation(WalkParameters(steps=4, controller=request.param, **FAST))
    return sim, sim.run()


def test_short_walk_completes_and_stops(short_walk: tuple[WalkSimulation, object]) -> None:
    sim, rep = short_walk
    assert not rep.fell and rep.fall_cause is None and rep.fall_time is None
    assert rep.steps_completed == 4 and rep.stopped
    # Every landing within 2 cm of the planned foothold (sole site measured by MuJoCo).
    walking = [r for r in rep.steps if not r["stop"]]
    assert len(walking) == 4
    for r in rep.steps:
        assert r["landing"] is not None
        err = np.linalg.norm(np.subtract(r["landing"], r["planned_landing"]))
        assert err < 0.02, (r["index"], err)
    # Stance feet advance by d_ss + Δx per step and alternate sides at about the step width.
    st = np.array([r["stance_foot"] for r in rep.steps])
    adv = np.diff(st[:, 0])
    p = sim.params
    assert np.allclose(adv, p.single_support_length + p.step_length, atol=0.02), adv
    assert np.allclose(np.abs(np.diff(st[:, 1])), sim.controller.step_width, atol=0.02)
    # The stop: both feet on the floor (MuJoCo contacts), CoM at rest midway (MuJoCo subtree).
    assert _floor_contacts(sim) == {"left_foot", "right_foot"}
    mujoco.mj_subtreeVel(sim.model, sim.data)
    assert np.linalg.norm(sim.data.subtree_linvel[0, :2]) < 0.02
    feet = np.array([sim.data.site(f"{s}_sole_site").xpos[:2] for s in ("left", "right")])
    assert np.linalg.norm(sim.data.subtree_com[0, :2] - feet.mean(axis=0)) < 0.02
    # Tracking figures of a sound walk.
    m = rep.metrics
    assert m["com_rms_xy"] < 0.01 and m["swing_rms"] < 0.02
    assert m["zmp_margin_min"] > 0.0  # the raw F/T ZMP never reached a foot edge
    assert m["qp_fallbacks"] == 0
    # The log covers the run in order and went through every phase of a walk.
    t = rep.log["t"][:, 0]
    assert np.all(np.diff(t) > 0) and t[-1] <= rep.sim_time
    seen = {PHASES[int(k)] for k in np.unique(rep.log["phase"][:, 0])}
    assert {"settle", "start", "single", "double", "stop_single", "stop_double", "hold"} <= seen


def test_fall_detected_and_real() -> None:
    # Neither stabilizer nor replanning, plain servo references and long steps: unstable.
    params = WalkParameters(
        steps=6,
        controller="pinv",
        stabilizer=False,
        replan=False,
        step_length=0.3,
        load_feedforward="none",
        **FAST,
    )
    sim = WalkSimulation(params)
    rep = sim.run()  # ends with a report, no exception
    assert rep.fell and rep.steps_completed < 6 and not rep.stopped
    assert rep.fall_cause.split(":")[0] in ("base_height", "link_contact", "zmp_outside_support")
    assert 0.9 < rep.fall_time <= rep.sim_time + 1e-9
    # The fall is real: left to the physics, the robot ends on the floor within 3 s.
    base = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, "base")
    for _ in range(3000):
        assert sim.step() is False
    on_floor = _floor_contacts(sim) - {"left_foot", "right_foot"}
    assert sim.data.xpos[base, 2] < 0.45 or on_floor


def test_json_fields_from_cli(tmp_path: object) -> None:
    out = tmp_path / "walk.json"  # type: ignore[operator]
    code = sim_main(
        ["walk", "--steps", "1", "--controller", "pinv", "--period", "0.9", "--json", str(out)]
    )
    assert code == 0
    d = json.loads(out.read_text())
    for key in JSON_FIELDS:
        assert key in d, key
    assert d["steps_requested"] == 1 and d["steps_completed"] == 1
    assert d["fell"] is False and d["fall_time"] is None and d["fall_cause"] is None
    assert d["parameters"]["controller"] == "pinv" and d["parameters"]["period"] == 0.9
    assert d["parameters"]["steps"] == 1 and d["parameters"]["constant_height"] is True
    assert math.isclose(d["real_time_factor"], d["sim_time"] / d["wall_time"], rel_tol=1e-9)
    assert 0.0 < d["tick_us_median"] <= d["tick_us_p90"]
    assert d["qp_fallbacks"] == 0
    # 0.3 s settle, 1 s start, one 0.9 s step, the 0.9 s stop step, 1 s hold.
    assert math.isclose(d["sim_time"], 0.3 + 1.0 + 0.9 + 0.9 + 1.0, abs_tol=2e-3)
    assert d["ticks"] == pytest.approx(d["sim_time"] * 1000.0, abs=2)
    for key in ("com_rms_xy", "zmp_rms_xy", "swing_rms"):
        assert 0.0 < d[key] < 0.1


def test_cli_bad_input_is_reported() -> None:
    assert sim_main(["walk", "--steps", "1", "--double-support-ratio", "1.5"]) == 2


def test_thesis_control_rate_with_sensor_noise() -> None:
    params = WalkParameters(
        steps=2,
        controller="pinv",
        control_rate=150.0,
        ft_force_noise=10.0,
        ft_torque_noise=1.0,
        seed=7,
        **FAST,
    )
    sim = WalkSimulation(params)
    rep = sim.run()
    assert not rep.fell and rep.steps_completed == 2 and rep.stopped
    # Touchdown from the planned time (noise does not fake an early contact): 0.9 s into a step.
    assert all(abs(r["touchdown"] - params.swing_duration) < 0.05 for r in rep.steps)
    # Ticks at 150 Hz on the 1 ms physics (accumulated, not rounded to 7 ms).
    assert rep.metrics["ticks"] == pytest.approx(rep.sim_time * 150.0, abs=2)


def test_landing_ankle_compliance() -> None:
    p = WalkParameters(steps=1, controller="pinv", landing_ankle_kp=200.0, **FAST)
    sim = WalkSimulation(p)
    act = [
        mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"right_ankle_{j}")
        for j in ("pitch", "roll")
    ]
    kp0 = sim.model.actuator_gainprm[act, 0].copy()
    while sim.phase < PHASES.index("single"):
        assert sim.step()
    assert sim.stance == "left"
    while sim.data.time < sim.touchdown_time - 0.5 * p.landing_lead:
        assert sim.step()
    # Right (swing) ankle softened shortly before the planned touchdown ...
    assert np.allclose(sim.model.actuator_gainprm[act, 0], 200.0)
    assert np.allclose(sim.model.actuator_biasprm[act, 1], -200.0)
    while sim.data.time < sim.touchdown_time + p.landing_lag + 0.01:
        assert sim.step()
    # ... and stiff again after the landing window.
    assert np.allclose(sim.model.actuator_gainprm[act, 0], kp0)
    assert np.allclose(sim.model.actuator_biasprm[act, 1], -kp0)


# ------------------------------------------------------------------------- parameters
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"period": 0.0}, "period"),
        ({"double_support_ratio": 1.0}, "double_support_ratio"),
        ({"control_rate": 5000.0}, "control_rate"),
        ({"steps": -1}, "steps"),
        ({"controller": "lqr"}, "controller"),
        ({"k_x": 5.0, "k_zx": 10.0}, "k_x"),
        ({"qp_solver": "no_such_solver"}, "qp_solver"),
        ({"swing_height": float("nan")}, "swing_height"),
        ({"swing_cruise": 0.95}, r"swing_cruise .*\[0, 0.9\]"),
        ({"swing_cruise": float("nan")}, "swing_cruise"),
        ({"swing_speed_fraction": 0.0}, r"swing_speed_fraction .*\(0, 1\]"),
        ({"load_feedforward": "full"}, "load_feedforward"),
        ({"gain_time": 0.02}, "gain_time"),
        ({"period": "slow"}, "period"),
        ({"step_length_bounds": (0.3, 0.1)}, "step_length_bounds"),
    ],
)
def test_parameters_rejected(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(WalkParameterError, match=name):
        WalkParameters(**kwargs)


# ------------------------------------------------------------------------- geometry
def test_polygon_margins_match_convex_hull() -> None:
    rng = np.random.default_rng(3)
    for k in (3, 4, 8, 11):
        for _ in range(200):
            pts = rng.normal(size=(k, 2))
            q = rng.normal(size=(3, 2)) * 1.5
            got = polygon_margins(pts, q)
            ref = [scipy_hull_margin(pts, x) for x in q]
            assert np.allclose(got, ref, atol=1e-12)
    assert polygon_margin(np.zeros((0, 2)), np.zeros(2)) == -math.inf


def test_rectangle_margins_match_general() -> None:
    rng = np.random.default_rng(4)
    signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)
    for _ in range(500):
        a = rng.uniform(-np.pi, np.pi)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        c = rng.normal(size=2)
        box = (signs * rng.uniform(0.03, 0.2, 2)) @ rot.T + c
        q = c + rng.normal(size=(2, 2)) * 0.2
        assert np.allclose(rectangle_margins(box, q), [scipy_hull_margin(box, x) for x in q], atol=1e-12)


# ------------------------------------------------------------------------- references
def test_start_reference_is_lipm_from_rest() -> None:
    omega = math.sqrt(9.81 / 0.59)
    c0, stance, target = np.array([0.01, -0.004]), np.array([0.0, 0.075]), np.array([0.018, 0.072])
    ref = start_reference(c0, stance, target, 0.3, 1.0, 0.3, omega)
    pos, vel, _ = ref.com(0.3)
    assert np.allclose(pos[0], c0, atol=1e-12) and np.allclose(vel[0], 0.0, atol=1e-12)
    pos1, vel1, _ = ref.com(1.3)
    assert np.allclose(pos1[0] + vel1[0] / omega, target, atol=1e-10)  # x_u at the step start
    # The ZMP ends on the stance foot (the held value after the end is the x_u target, 2.16).
    assert np.allclose(ref.zmp(1.3 - 1e-9)[0], stance, atol=1e-8)

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        p = ref.zmp(t)[0]
        return np.concatenate([x[2:], omega**2 * (x[:2] - p)])

    ts = np.linspace(0.3, 1.29, 21)
    sol = solve_ivp(rhs, (0.3, 1.29), np.r_[c0, 0.0, 0.0], t_eval=ts, rtol=1e-11, atol=1e-13)
    pos_ref, vel_ref, _ = ref.com(ts)
    assert np.allclose(sol.y[:2].T, pos_ref, atol=1e-8)
    assert np.allclose(sol.y[2:].T, vel_ref, atol=1e-7)
    # The CoM moves toward the first stance foot (+y), about 3 cm or more (WALKING_NOTES).
    assert 0.025 < pos1[0, 1] - c0[1] < stance[1] - c0[1]


def test_load_offset_matches_home_keyframe() -> None:
    # The model's home ctrl holds gravity by construction (simulated fixed point); the double-
    # support offset with the ZMP reference midway reproduces it.
    sim = WalkSimulation(WalkParameters(steps=1))
    q, _ = sim.state_map.read(sim.data)
    cfg = sim.wbc.config.update(q)
    mid = 0.5 * (cfg.sole_position["left"][:2] + cfg.sole_position["right"][:2])
    offset = sim.controller.load_offset("double", mid, None)
    home = sim.state_map.joints_from_ctrl(sim.data.ctrl.copy()) - q[7:]
    assert np.abs(offset - home).max() < 1e-3
    assert np.abs(home).max() > 0.01  # the knees' offset is not small


def test_load_offset_single_support_balances_the_base() -> None:
    sim = WalkSimulation(WalkParameters(steps=1))
    q, _ = sim.state_map.read(sim.data)
    q[7:] += np.random.default_rng(5).uniform(-0.1, 0.1, 12)
    sim.wbc.step(q, "left", sim.controller.targets)  # the controller's kinematics at q
    cfg = sim.wbc.config
    acc = np.array([0.7, -0.4])
    tau = sim.controller.load_offset("left", cfg.com[:2], acc) * sim.controller.servo_stiffness
    # Reference: the sole wrench from the 6 x 6 base rows of τ = g'(q) - J^T F, with g' the
    # generalized force of gravity and the uniform inertial field -a (Pinocchio's RNEA).
    import pinocchio as pin

    model = sim.plant.pin_model
    data = model.createData()
    g = pin.computeGeneralizedGravity(model, data, q)
    v0 = np.zeros(model.nv)
    r = cfg.base_rotation
    a_base = np.zeros(model.nv)
    a_base[0:3] = r.T @ np.r_[acc, 0.0]  # uniform translation of every body, base frame
    field = pin.rnea(model, data, q, v0, a_base) - pin.rnea(model, data, q, v0, v0)
    gp = g + field
    jf = cfg.frame_jacobian(cfg.sole_frame["left"])
    f = np.linalg.solve(jf[:, :6].T, gp[:6])
    assert np.allclose(tau, gp[6:] - jf[:, 6:].T @ f, atol=1e-8)


@pytest.mark.parametrize(
    ("gait", "bounds"),
    [
        ({}, (0.0, 0.005)),  # the default gait lands where it was sent, to millimetres
        # a fast gait at the drives' limit: the swing lags its reference, then overshoots it
        (
            {"period": 0.5, "double_support_ratio": 0.1, "single_support_length": 0.03,
             "velocity_policy": "measured", "feedback_rate": 50.0},
            (0.05, 0.2),
        ),
    ],
)  # fmt: skip
def test_landing_error_is_where_mujoco_put_the_foot(gait: dict[str, object], bounds: tuple) -> None:
    """The report's landing error: at every touchdown, MuJoCo's sole site of the landed foot
    against the target its swing had then; the largest and the RMS match the report's to 2 mm
    (the controller's kinematics at the touchdown tick), and the figure tells a walk that lands
    where it steps from one whose swings overshoot."""
    sim = WalkSimulation(WalkParameters(steps=6, controller="qp", **FAST, **gait))
    c, m, d = sim.controller, sim.model, sim.data
    sites = {
        s: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{s}_sole_site") for s in ("left", "right")
    }
    errs = []
    phase = c.phase
    while sim.step():
        if phase.single_support and c.phase.double_support_of_step:
            landed = "left" if c.stance == "right" else "right"
            foot = d.site_xpos[sites[landed]][:2]
            errs.append(math.dist(foot, c.swing.landing[:2]))
        phase = c.phase
    rep = sim.report()
    assert not rep.fell
    m_ = rep.metrics
    assert m_["landing_steps"] == len(errs) == 7  # six steps and the stop
    assert m_["landing_error_max"] == pytest.approx(max(errs), abs=2e-3)
    assert m_["landing_error_rms"] == pytest.approx(math.sqrt(np.mean(np.square(errs))), abs=2e-3)
    lo, hi = bounds
    assert lo <= m_["landing_error_max"] <= hi


def test_landing_error_without_a_touchdown_is_missing_not_zero() -> None:
    """A walk that ends before its first touchdown (no steps, no stop step) has no landing
    error: the report counts 0 steps, prints "n/a" and writes JSON null, not 0 mm. Reference:
    MuJoCo's sole sites, which never move more than 2 mm (no foot left the ground)."""
    sim = WalkSimulation(WalkParameters(steps=0, stop=False, controller="qp", **FAST))
    m, d = sim.model, sim.data
    sites = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{s}_sole_site") for s in ("left", "right")]
    start = np.array([d.site_xpos[i][:2] for i in sites])
    moved = 0.0
    while sim.step():
        now = np.array([d.site_xpos[i][:2] for i in sites])
        moved = max(moved, float(np.max(np.linalg.norm(now - start, axis=1))))
    rep = sim.report()
    assert not rep.fell and moved < 2e-3
    assert rep.metrics["landing_steps"] == 0
    assert math.isnan(rep.metrics["landing_error_max"]) and math.isnan(rep.metrics["landing_error_rms"])
    out = json.loads(json.dumps(rep.summary()))
    assert out["landing_steps"] == 0
    assert out["landing_error_max"] is None and out["landing_error_rms"] is None
    assert "landing error        max n/a mm, RMS n/a mm" in rep.format()
    assert "(touchdown placement vs the swing's target, 0 steps)" in rep.format()


def fast_gait_stop(stop_min_period: float) -> tuple[WalkSimulation, object]:
    """The bundled legs at T = 0.5 s, r = 0.1, d_ss = 0 (the quick bench's first gait-grid cell):
    10 steps, QP, measured velocity policy, 50 Hz feedback stepping, then the stop step."""
    sim = WalkSimulation(
        WalkParameters(steps=10, period=0.5, double_support_ratio=0.1, single_support_length=0.0,
                       velocity_policy="measured", feedback_rate=50.0,
                       stop_min_period=stop_min_period)
    )  # fmt: skip
    return sim, sim.run()


def test_the_stop_step_of_a_fast_gait_takes_stop_min_period_and_the_walk_stops_standing() -> None:
    sim, rep = fast_gait_stop(0.8)
    ctrl = sim.controller
    stop = rep.steps[-1]
    assert stop["stop"] and sim.params.stop_period == 0.8
    # The stop step lasts 0.8 s on the controller's clock (its start to the standing phase), not
    # the walk's 0.5 s, and the walk ends standing: MuJoCo sees both feet on the floor and the
    # CoM at rest (subtree momentum of the whole model, not the controller's estimate).
    assert ctrl.end_time - ctrl.params.hold_time - stop["t0"] == pytest.approx(0.8, abs=2e-3)
    assert not rep.fell and rep.stopped and rep.steps_completed == 10
    contacts = _floor_contacts(sim)
    assert any("left" in n for n in contacts) and any("right" in n for n in contacts)
    mujoco.mj_subtreeVel(sim.model, sim.data)
    assert np.linalg.norm(sim.data.subtree_linvel[0][:2]) < 0.05
    # At the walk's own period (the thesis' stop) the same walk falls in its stop step.
    _, rep0 = fast_gait_stop(0.0)
    assert rep0.fell and rep0.steps_completed == 10 and rep0.fall_time > rep0.steps[-1]["t0"]
    assert rep0.steps[-1]["stop"]


def test_stop_min_period_is_checked() -> None:
    for bad in (-0.1, 5.1, math.nan, True, "0.8"):
        with pytest.raises(WalkParameterError, match=r"stop_min_period .*\[0, 5\] s"):
            WalkParameters(stop_min_period=bad)
    assert WalkParameters(period=1.2).stop_period == 1.2
    assert WalkParameters(period=0.5, stop_min_period=0.0).stop_period == 0.5
