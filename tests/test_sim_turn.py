"""Turning walks (sim.walk ``turn_per_step``): MuJoCo's own foot orientations and positions against
the commanded headings, and the zero-turn path against the straight walk, bit for bit.

References: the sole sites' rotation matrices and positions in ``MjData`` (not the force-torque
sensing or the Pinocchio kinematics the controller uses) and the straight walk's report.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sim.__main__ import build_parser
from sim.__main__ import main as sim_main
from sim.walk import (
    MAX_TURN_PER_STEP,
    PHASES,
    WalkParameterError,
    WalkParameters,
    WalkSimulation,
    parameters_from_args,
)

FAST = {"settle_time": 0.1, "start_duration": 0.8, "start_transfer": 0.3, "hold_time": 0.6}
TURN = math.radians(10.0)
STEPS = 6
#: Foot yaw tolerance [rad]. A foot flat on the floor keeps its yaw unless it slips; the swing
#: foot's orientation task brings it to the landing yaw before touchdown. Measured errors were
#: below 0.04°; 0.5° is an order above that and 1/120 of the commanded 60°, so a foot that
#: misses one 10° increment, or slips a few degrees, fails.
YAW_TOL = math.radians(0.5)


def _yaw(xmat: np.ndarray) -> float:
    return math.atan2(float(xmat[3]), float(xmat[0]))


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@pytest.fixture(scope="module", params=["qp", "pinv"])
def turning_walk(request: pytest.FixtureRequest) -> tuple[WalkSimulation, object]:
    params = WalkParameters(steps=STEPS, controller=request.param, turn_per_step=TURN, **FAST)
    sim = WalkSimulation(params)
    return sim, sim.run()


def test_turning_walk_completes_and_reaches_the_commanded_heading(turning_walk) -> None:
    sim, rep = turning_walk
    assert not rep.fell and rep.fall_cause is None
    assert rep.steps_completed == STEPS and rep.stopped
    # The stop step lands parallel to the last stance foot: both feet at STEPS * ψ_t.
    total = STEPS * TURN
    errors = []
    for i in range(2):
        yaw = _yaw(sim.data.site_xmat[sim.plant.sole_site[i]])
        errors.append(abs(_wrap(yaw - total)))
    assert max(errors) < YAW_TOL
    assert rep.metrics["final_yaw_error"] == pytest.approx(max(errors), abs=1e-12)
    assert rep.metrics["commanded_feet_yaw"] == pytest.approx([total, total], abs=1e-12)
    # The walk really turned: the last stance heading was commanded STEPS ψ_t.
    assert rep.steps[-1]["heading"] == pytest.approx(total, abs=1e-12)
    # Steady speed along the path against the feet: MuJoCo's sole sites at landing, each side's
    # chords over two steps, the inner and the outer side averaged (the CoM walks between them).
    p = sim.params
    feet = np.array([r["landing"] for r in rep.steps if not r["stop"]])
    chords = [np.linalg.norm(np.diff(feet[k::2], axis=0), axis=1).mean() for k in (0, 1)]
    nominal = 0.5 * np.mean(chords) / p.period
    assert nominal == pytest.approx((p.single_support_length + p.step_length) / p.period, rel=0.03)
    assert rep.metrics["steady_speed"] == pytest.approx(nominal, rel=0.03)


def test_every_step_is_taken_in_the_stance_heading(turning_walk) -> None:
    sim, rep = turning_walk
    lg = rep.log
    t, phase, yaw = lg["t"][:, 0], lg["phase"][:, 0], lg["stance_yaw"][:, 0]
    single = PHASES.index("single")
    walking = [r for r in rep.steps if not r["stop"]]
    assert len(walking) == STEPS
    for r in walking:
        k, psi = r["index"], r["heading"]
        assert psi == pytest.approx(k * TURN, abs=1e-12)
        # The measured stance foot's yaw (MuJoCo sole site) during the single support.
        sel = (t > r["t0"] + 0.1) & (t < r["t0"] + 0.6) & (phase == single)
        assert sel.sum() >= 30
        assert np.max(np.abs(yaw[sel] - psi)) < YAW_TOL
        # The landed foot, seen from the stance foot in its heading: d_ss + Δx forward and the
        # lateral shift across, as in a straight walk (2 cm: the straight walk's landing tolerance).
        rel = np.asarray(r["landing"]) - np.asarray(r["stance_foot"])
        fwd = rel @ [math.cos(psi), math.sin(psi)]
        lat = rel @ [-math.sin(psi), math.cos(psi)]
        p = sim.params
        assert fwd == pytest.approx(p.single_support_length + p.step_length, abs=0.02)
        assert abs(lat) == pytest.approx(sim.controller.step_width, abs=0.02)
        assert np.sign(lat) == (-1.0 if r["stance"] == "left" else 1.0)
        assert r["landing_yaw"] == pytest.approx((k + 1) * TURN, abs=1e-12)


def test_zero_turn_path_reproduces_the_straight_walk_exactly() -> None:
    """The turning machinery (plans in the stance heading, feet and torso yaw targets) at zero
    heading gives the straight walk's report bit for bit, and turn_per_step=0 takes the straight
    path (no turning fields in the report)."""
    params = WalkParameters(steps=2, controller="qp", **FAST)
    straight = WalkSimulation(params).run()
    sim = WalkSimulation(params)
    sim.controller.turning = True  # force the turning code path with all headings 0
    turned = sim.run()
    timing = {"tick_us_median", "tick_us_p90"}
    assert {k: turned.metrics[k] for k in straight.metrics if k not in timing} == {
        k: v for k, v in straight.metrics.items() if k not in timing
    }
    extra = {"commanded_feet_yaw", "final_feet_yaw", "final_yaw_error", "path_length"}
    assert set(turned.metrics) - set(straight.metrics) == extra
    for key, series in straight.log.items():
        assert np.array_equal(series, turned.log[key], equal_nan=True), key
    drop = ("heading", "landing_yaw")
    steps = [{k: v for k, v in r.items() if k not in drop} for r in turned.steps]
    assert json.dumps(steps) == json.dumps(straight.steps)
    assert turned.metrics["commanded_feet_yaw"] == [0.0, 0.0]
    assert "final_feet_yaw" not in straight.metrics and "heading" not in straight.steps[0]


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"turn_per_step": math.radians(21.0)}, "turn_per_step"),
        ({"turn_per_step": -math.radians(25.0)}, "turn_per_step"),
        ({"turn_per_step": math.nan}, "turn_per_step"),
        ({"turn_per_step": 0.1, "replan": False}, "turn_per_step"),
    ],
)
def test_turn_rejected(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(WalkParameterError, match=name):
        WalkParameters(**kwargs)
    assert issubclass(WalkParameterError, ValueError)


def test_turn_limit_and_cli() -> None:
    assert WalkParameters(turn_per_step=MAX_TURN_PER_STEP).turn_per_step == MAX_TURN_PER_STEP
    assert MAX_TURN_PER_STEP == pytest.approx(math.radians(20.0), rel=1e-15)
    args = build_parser().parse_args(["walk", "--turn", "-12.5"])
    assert parameters_from_args(args).turn_per_step == pytest.approx(math.radians(-12.5), rel=1e-15)
    args = build_parser().parse_args(["walk"])
    assert parameters_from_args(args).turn_per_step == 0.0
    assert sim_main(["walk", "--steps", "1", "--turn", "30"]) == 2


def test_turning_bench_row() -> None:
    from sim.scenarios import scenarios

    for quick, steps in ((False, 36), (True, 9)):
        rows = [s for s in scenarios(quick=quick) if s.name == "turning"]
        assert {r.params.controller for r in rows} == {"pinv", "qp"}
        for r in rows:
            assert r.params.turn_per_step == pytest.approx(math.radians(10.0), rel=1e-15)
            assert r.params.steps == steps
    # every other row walks straight
    assert all(s.params.turn_per_step == 0.0 for s in scenarios() if s.name != "turning")
