"""The LIPM capture bound of a push (lipm_opt.capture): against the LIPM ODE (solve_ivp) for the
pushed step, against the closed-form N-step margins of an unlimited swing (Koolen et al. 2012),
and on a walk (sim.capture) against MuJoCo's CoM and sim.push's own push window."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lipm_opt import InvalidParameterError
from lipm_opt.capture import CaptureAxis, capture_margins, push_capture_bound

G = 9.81
OMEGA = math.sqrt(G / 0.8)
MASS = 60.0
DURATION = 0.1
AXIS = CaptureAxis(
    support={"left": (-0.1, 0.15), "right": (-0.1, 0.15)},
    reach={"left": (-0.3, 0.5), "right": (-0.3, 0.5)},
    trailing={"left": -0.25, "right": -0.25},
)
STATE = {"com_pos": -0.02, "com_vel": 0.3, "swing_pos": -0.2}
SPEED = 1.2


def _captured_somewhere(force: float, steps_grid: np.ndarray) -> bool:
    """Whether some landing time of the grid captures the push, by the ODE: the LIPM
    x'' = ω² (x - p) + F/M [t < d] with the ZMP p at the toe, integrated by solve_ivp; at the
    landing τ the swing foot is as far forward as its speed allows within the reach, and the
    capture point must lie within the landed foot's support (0-step capturable there)."""
    toe = AXIS.support["right"][1]

    def rhs(t: float, s: np.ndarray) -> list[float]:
        push = force / MASS if t < DURATION else 0.0
        return [s[1], OMEGA**2 * (s[0] - toe) + push]

    x0 = [STATE["com_pos"], STATE["com_vel"]]
    first = solve_ivp(rhs, (0.0, DURATION), x0, rtol=1e-11, atol=1e-13)
    second = solve_ivp(rhs, (DURATION, 2.0), first.y[:, -1], rtol=1e-11, atol=1e-13, dense_output=True)
    x, xd = second.sol(steps_grid)
    xi = x + xd / OMEGA
    landing = np.clip(STATE["swing_pos"] + SPEED * steps_grid, *AXIS.reach["right"])
    lo, hi = AXIS.support["left"]
    return bool(np.any((xi - landing >= lo) & (xi - landing <= hi)))


def test_push_bound_matches_the_lipm_ode_within_one_percent() -> None:
    bound = push_capture_bound(
        OMEGA, MASS, DURATION, AXIS, 1, "right", **STATE,
        swing_speed=SPEED, min_swing_time=0.3, steps=0,
    )  # fmt: skip
    assert 5.0 < bound < 200.0  # N s: a real figure, not a clamp
    force = bound / DURATION
    taus = np.arange(DURATION, 2.0, 2e-4)
    assert _captured_somewhere(0.99 * force, taus)
    assert not _captured_somewhere(1.01 * force, taus)


def test_unlimited_swing_margins_are_koolen_series() -> None:
    """With an unlimited swing speed and a fixed shortest step Δt, D_k = r + l Σ_{i<=k} b^i,
    b = e^{-ωΔt} (support ±r, reach ±l)."""
    r, reach, dt = 0.1, 0.4, 0.3
    axis = CaptureAxis(
        support={"left": (-r, r), "right": (-r, r)},
        reach={"left": (-reach, reach), "right": (-reach, reach)},
        trailing={"left": 0.0, "right": 0.0},
    )
    b = math.exp(-OMEGA * dt)
    for sign in (1, -1):
        margins = capture_margins(OMEGA, axis, sign, 100.0, dt, steps=4)
        for k, d in enumerate(margins):
            expected = r + reach * sum(b**i for i in range(1, k + 1))
            assert d["left"] == pytest.approx(expected, abs=1e-9)
            assert d["right"] == pytest.approx(expected, abs=1e-9)


def test_no_cross_over_needs_an_extra_step() -> None:
    """A push toward the stance side: the swing foot cannot pass the stance foot (its reach is
    all on the other side), so one more step adds nothing and two steps do."""
    axis = CaptureAxis(
        support={"left": (-0.06, 0.08), "right": (-0.08, 0.06)},
        reach={"right": (0.15, 0.7), "left": (-0.7, -0.15)},
        trailing={"right": 0.15, "left": -0.15},
    )
    m = capture_margins(OMEGA, axis, -1, 1.3, 0.27, steps=2)  # push toward -y
    assert m[1]["right"] == pytest.approx(0.08)  # right stance: its outer edge only
    assert m[2]["right"] > m[1]["right"] + 1e-3  # the left foot lands, then the right steps out
    assert m[1]["left"] > m[0]["left"] + 0.05  # left stance: the right foot steps out at once


def test_bad_inputs_name_the_parameter() -> None:
    with pytest.raises(InvalidParameterError, match="sign"):
        capture_margins(OMEGA, AXIS, 0, 1.0, 0.3)
    with pytest.raises(InvalidParameterError, match="support"):
        CaptureAxis(
            support={"left": (0.1, -0.1), "right": (0, 1)}, reach=AXIS.reach, trailing=AXIS.trailing
        )
    with pytest.raises(InvalidParameterError, match="reach"):
        CaptureAxis(support=AXIS.support, reach={"left": (0, 1)}, trailing=AXIS.trailing)
    with pytest.raises(InvalidParameterError, match="duration"):
        push_capture_bound(
            OMEGA, MASS, 0.0, AXIS, 1, "right", **STATE, swing_speed=1.0, min_swing_time=0.3
        )


def test_walk_push_states_are_the_robots_at_the_push_window() -> None:
    """sim.capture's states: at the instant sim.push's window opens (a 0 N push, its own
    PushSimulation), with the reference CoM within 1 cm of MuJoCo's; bounds for the axes only."""
    from sim.capture import push_capture_bounds, push_states
    from sim.push import Push, PushSimulation
    from sim.walk import walk_parameters

    params = walk_parameters("legs", steps=3)
    states, _ = push_states(params, ("mid", "double"))
    for phase, (support, fraction) in (("mid", ("single", 0.5)), ("double", ("double", 0.5))):
        ps = PushSimulation(params, Push(1e-6, "x", DURATION, 2, fraction, support))
        while ps.push_start is None and ps.step():
            pass
        assert states[phase]["t"] == pytest.approx(ps.push_start, abs=1.5e-3)
        st = states[phase]
        assert st["stance"] == ("right" if phase == "mid" else "left")
        world = st["com"] + ps.walk.controller._sole(0 if st["stance"] == "left" else 1).translation[:2]
        assert np.linalg.norm(world - st["measured_com"]) < 0.01
    b = push_capture_bounds(params, ("x", "x+y"), ("mid",))
    assert b["x+y"]["mid"] is None
    assert 10.0 < b["x"]["mid"] < 200.0


def test_no_bound_for_a_turning_walk_and_the_row_says_why() -> None:
    from sim.capture import CaptureError, push_capture_bounds
    from sim.studies import push_map_line, push_map_summary
    from sim.walk import walk_parameters

    with pytest.raises(CaptureError, match="turn_per_step"):
        push_capture_bounds(walk_parameters("legs", steps=3, turn_per_step=0.1), ("x",), ("mid",))
    walks = [{"direction": "x", "phase": "mid", "force": 100.0, "fell": False, "applied": True}]
    s = push_map_summary(walks, ("x",), ("mid",), (100.0,), 0.1)
    s["capture_bound_error"] = "a made-up reason"
    assert push_map_line(s, ("mid",))["detail"].endswith("; no LIPM capture bound: a made-up reason")
