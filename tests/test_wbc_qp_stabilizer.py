"""Stabilizer (4.10, corrected sign), ZMP low-pass (4.17) and stance-ankle compensator (4.14)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.signal
from _reference import home_compensator
from scipy.integrate import solve_ivp

from wbc_qp import (
    Stabilizer,
    StabilizerGains,
    WbcInputError,
    ZmpLowPass,
    lipm_error_poles,
)

G = 9.81
Z_C = 0.59  # CoM height of the bundled model's home posture [m]
OMEGA = np.sqrt(G / Z_C)


def test_error_poles_table_4_6() -> None:
    """Corrected (4.10): -1.67 ± 21.9j in x; as printed: +1.67 ± 21.9j (unstable)."""
    good = lipm_error_poles(150.0, 5.0, OMEGA)
    bad = lipm_error_poles(150.0, 5.0, OMEGA, as_printed=True)
    assert np.allclose(sorted(good.real), [-1.662, -1.662], atol=5e-3)
    assert np.allclose(sorted(np.abs(good.imag)), [21.89, 21.89], atol=0.02)
    assert np.all(bad.real > 1.6)
    # y axis (k_y = 100, k_zy = 10) is stable too
    assert np.all(Stabilizer().error_poles(OMEGA)["y"].real < 0.0)


def _linearised_error_matrix(stab: Stabilizer, axis: int) -> np.ndarray:
    """Closed-loop CoM-error matrix from finite differences of the stabilizer as a black box.

    With u = ẋ_ref + a (x_ref - x) + b (p_ref - p) realised as the CoM velocity and the LIPM
    p = x - ẍ/ω², the error obeys ë = (ω²/b)(ė + (a + b) e); a and b come from the black box.
    """
    z2 = np.zeros(2)
    e = np.zeros(2)
    e[axis] = 1e-3
    u0 = stab.command(z2, z2, z2, z2, z2)[axis]
    a = -(stab.command(z2, z2, z2, e, z2)[axis] - u0) / 1e-3
    b = -(stab.command(z2, z2, z2, z2, e)[axis] - u0) / 1e-3
    w2 = OMEGA**2
    return np.array([[0.0, 1.0], [w2 / b * (a + b), w2 / b]])


@pytest.mark.parametrize("as_printed", [False, True])
def test_black_box_closed_loop_poles_match_formula(as_printed: bool) -> None:
    stab = Stabilizer(as_printed=as_printed)
    for axis, name in ((0, "x"), (1, "y")):
        eig = np.sort_complex(np.linalg.eigvals(_linearised_error_matrix(stab, axis)))
        ref = np.sort_complex(stab.error_poles(OMEGA)[name])
        assert np.abs(eig - ref).max() <= 1e-6 * np.abs(ref).max()
        assert (eig.real.max() > 0.0) == as_printed


def _simulate_lipm(stab: Stabilizer, t_end: float) -> np.ndarray:
    """LIPM (ẍ = ω²(x - p)) whose CoM velocity follows the stabilizer through a 200 1/s loop.

    State (x, v); the ZMP solves p = x - v̇/ω² with v̇ = k_v (u(p) - v), u affine in p. Reference:
    a bounded LIPM motion x_ref = A sin(Ωt), p_ref = x_ref + A Ω²/ω² sin(Ωt). Returns |x - x_ref|(t).
    """
    k_v, amp, om = 200.0, 0.03, 2.0
    w2 = OMEGA**2

    def ref(t: float) -> tuple[float, float, float]:
        return amp * np.sin(om * t), amp * om * np.cos(om * t), amp * (1 + om**2 / w2) * np.sin(om * t)

    def rhs(t: float, s: np.ndarray) -> list[float]:
        x, v = s
        xr, vr, pr = ref(t)

        def u(p: float) -> float:
            return stab.command(
                np.array([xr, 0]),
                np.array([vr, 0]),
                np.array([pr, 0]),
                np.array([x, 0]),
                np.array([p, 0]),
            )[0]

        u0, u1 = u(0.0), u(1.0)
        # p = x - k_v (u0 + (u1 - u0) p - v) / w2  ->  linear in p
        c = k_v / w2
        p = (x - c * (u0 - v)) / (1.0 + c * (u1 - u0))
        return [v, w2 * (x - p)]

    sol = solve_ivp(
        rhs, (0.0, t_end), [0.01, amp * om], max_step=1e-3, rtol=1e-9, atol=1e-12, dense_output=True
    )
    t = np.linspace(0.0, t_end, 200)
    return np.abs(sol.sol(t)[0] - amp * np.sin(om * t))


def test_corrected_sign_stabilises_lipm_and_printed_does_not() -> None:
    good = _simulate_lipm(Stabilizer(), 3.0)
    assert good[-20:].max() < 2e-3  # the initial 1 cm error shrinks
    bad = _simulate_lipm(Stabilizer(as_printed=True), 3.0)
    assert bad.max() > 0.1  # grows without bound


def test_gain_validation() -> None:
    with pytest.raises(WbcInputError, match="k_x > k_zx"):
        StabilizerGains(k_x=5.0, k_zx=5.0)
    with pytest.raises(WbcInputError, match="k_y > k_zy"):
        StabilizerGains(k_zy=100.0)
    with pytest.raises(WbcInputError, match=r"k_zy must be a finite real number in \(0, 10000\] 1/s"):
        StabilizerGains(k_zy=-1.0)


@pytest.mark.parametrize(
    "kwargs", [{"k_x": "150"}, {"k_x": True}, {"k_y": None}, {"k_zx": float("nan")}, {"k_x": 1e308}]
)
def test_gains_reject_non_numbers_booleans_and_huge(kwargs: dict) -> None:
    name = next(iter(kwargs))
    with pytest.raises(WbcInputError, match=rf"^{name} must be a finite real number in \(0, 10000\]"):
        StabilizerGains(**kwargs)


def test_command_is_4_10_corrected_and_rejects_scalars_and_shapes() -> None:
    """Each argument must be an (x, y) pair: scalars used to broadcast, (5, 2) arrays passed."""
    stab = Stabilizer()
    rng = np.random.default_rng(3)
    args = [rng.normal(0.0, 0.05, 2) for _ in range(5)]
    com_ref, vel_ref, zmp_ref, com, zmp = args
    expected = (
        vel_ref + np.array([150.0, 100.0]) * (com_ref - com) - np.array([5.0, 10.0]) * (zmp_ref - zmp)
    )
    np.testing.assert_allclose(stab.command(*args), expected, rtol=0.0, atol=1e-15)
    names = ("com_ref", "com_velocity_ref", "zmp_ref", "com", "zmp")
    for bad in (0.1, np.zeros((5, 2)), np.zeros(3), "ab", [np.nan, 0.0], None):
        for k, name in enumerate(names):
            trial = list(args)
            trial[k] = bad
            with pytest.raises(WbcInputError, match=rf"^{name} must be a finite \(x, y\) array"):
                stab.command(*trial)
    with pytest.raises(WbcInputError, match="overflowed"):
        stab.command(np.array([1e307, 0.0]), vel_ref, zmp_ref, np.array([-1e307, 0.0]), zmp)


def test_butterworth_is_4_17_at_100_hz() -> None:
    f = ZmpLowPass(cutoff_hz=5.0, rate_hz=100.0)
    assert np.abs(f.b - [0.0201, 0.0402, 0.0201]).max() < 5e-5
    assert np.abs(f.a - [1.0, -1.5610, 0.6414]).max() < 5e-5


def test_low_pass_matches_scipy_lfilter_with_state() -> None:
    f = ZmpLowPass(cutoff_hz=5.0, rate_hz=1000.0)
    rng = np.random.default_rng(0)
    x = np.cumsum(rng.normal(0, 0.01, (500, 2)), axis=0) + rng.normal(0, 0.005, (500, 2))
    ours = np.array([f.update(xi) for xi in x])
    zi = scipy.signal.lfilter_zi(f.b, f.a)
    ref = np.column_stack(
        [scipy.signal.lfilter(f.b, f.a, x[:, i], zi=zi * x[0, i])[0] for i in range(2)]
    )
    assert np.abs(ours - ref).max() <= 1e-12
    # unit DC gain and -3 dB at the cutoff
    _, h = scipy.signal.freqz(f.b, f.a, worN=[0.0, 5.0], fs=1000.0)
    assert abs(abs(h[0]) - 1.0) <= 1e-12
    assert abs(abs(h[1]) - 2**-0.5) <= 1e-9


def test_low_pass_rejects_bad_parameters() -> None:
    with pytest.raises(WbcInputError, match="cutoff_hz"):
        ZmpLowPass(cutoff_hz=600.0, rate_hz=1000.0)
    with pytest.raises(WbcInputError, match="rate_hz"):
        ZmpLowPass(rate_hz=0.0)
    with pytest.raises(WbcInputError, match=r"^x must be a finite array of shape \(2,\)"):
        ZmpLowPass().update(np.array([np.nan, 0.0]))
    with pytest.raises(WbcInputError, match=r"^x must be a finite array of shape \(2,\)"):
        ZmpLowPass().update(0.3)
    with pytest.raises(
        WbcInputError, match=r"^cutoff_hz must be a finite real number in \[0.1, 500\) Hz"
    ):
        ZmpLowPass(cutoff_hz=1e-300)  # was a LinAlgError
    for kwargs, name in (
        ({"order": 17}, "order"),
        ({"order": 2.0}, "order"),
        ({"order": True}, "order"),
        ({"channels": 0}, "channels"),
        ({"rate_hz": 1e308}, "rate_hz"),
        ({"rate_hz": "1000"}, "rate_hz"),
        ({"cutoff_hz": True}, "cutoff_hz"),
    ):
        with pytest.raises(WbcInputError, match=f"^{name} must be"):
            ZmpLowPass(**kwargs)


@pytest.mark.parametrize("order", range(2, 17))
def test_low_pass_sections_match_sosfilt_and_stay_stable(order: int) -> None:
    """Orders 2 to 16 against scipy.signal.sosfilt on a unit step and on random input; the old
    transfer-function form diverged to 1e43 at order 10 and gave NaN at 16 (5 Hz, 1 kHz)."""
    rate, fc = 1000.0, 5.0
    f = ZmpLowPass(cutoff_hz=fc, rate_hz=rate, order=order)
    n = 3000
    step = np.zeros((n, 2))
    step[10:] = [1.0, -2.0]
    ours = np.array([f.update(xi) for xi in step])
    sos = scipy.signal.butter(order, fc, fs=rate, output="sos")
    ref = np.column_stack([scipy.signal.sosfilt(sos, step[:, i]) for i in range(2)])
    assert np.abs(ours - ref).max() <= 1e-12
    assert np.abs(ours[-1] - [1.0, -2.0]).max() <= 1e-3  # settled (slow ringing at order 16)
    dc = np.prod(f.sos[:, :3].sum(axis=1) / f.sos[:, 3:].sum(axis=1))  # H(z = 1)
    assert abs(dc - 1.0) <= 1e-12
    assert np.abs(ours).max() <= 2.5  # Butterworth step overshoot is < 20 % at order 16
    g = ZmpLowPass(cutoff_hz=fc, rate_hz=rate, order=order)
    rng = np.random.default_rng(order)
    x = rng.normal(0.0, 0.02, (800, 2)) + 0.1
    ours = np.array([g.update(xi) for xi in x])
    zi = scipy.signal.sosfilt_zi(sos)
    ref = np.column_stack([scipy.signal.sosfilt(sos, x[:, i], zi=zi * x[0, i])[0] for i in range(2)])
    assert np.abs(ours - ref).max() <= 1e-12


def test_stance_ankle_compensator_makes_the_sole_horizontal() -> None:
    model, q, cfg, comp = home_compensator()
    assert np.abs(comp.compensation("left")).max() <= 1e-12  # already flat at home
    rng = np.random.default_rng(1)
    for _ in range(5):
        qt = q.copy()
        qt[7:] += rng.uniform(-0.2, 0.2, 12)
        quat = pin.Quaternion(pin.exp3(rng.uniform(-0.2, 0.2, 3)))
        qt[3:7] = quat.coeffs()
        cfg.update(qt)
        for side in ("left", "right"):
            dq = comp.compensation(side)
            idx = cfg.leg_indices[side]
            assert np.count_nonzero(dq) <= 2 and set(np.flatnonzero(dq)) <= set(idx[-2:])
            q2 = qt.copy()
            q2[7:] += dq
            d = model.createData()
            pin.framesForwardKinematics(model, d, q2)
            normal = d.oMf[model.getFrameId(f"{side}_sole")].rotation[:, 2]
            assert np.abs(normal - [0.0, 0.0, 1.0]).max() <= 1e-12


def test_stance_ankle_compensator_aims_the_sole_at_a_given_normal() -> None:
    """With a ground normal (a foot on a slope) the compensation brings the sole normal onto it
    (Pinocchio forward kinematics of the compensated configuration)."""
    model, q, cfg, comp = home_compensator()
    rng = np.random.default_rng(2)
    for _ in range(5):
        qt = q.copy()
        qt[7:] += rng.uniform(-0.1, 0.1, 12)
        cfg.update(qt)
        n = pin.exp3(rng.uniform(-0.08, 0.08, 3)) @ np.array([0.0, 0.0, 1.0])  # up to ~5°
        for side in ("left", "right"):
            dq = np.zeros(12)
            comp.add_to(dq, side, tuple(n.tolist()))
            q2 = qt.copy()
            q2[7:] += dq
            d = model.createData()
            pin.framesForwardKinematics(model, d, q2)
            normal = d.oMf[model.getFrameId(f"{side}_sole")].rotation[:, 2]
            assert np.abs(normal - n).max() <= 1e-12
