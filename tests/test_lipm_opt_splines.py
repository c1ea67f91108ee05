"""CasADi-derived polynomial pieces (2.5, 2.6, 2.25; tables 4.3, 4.4) against direct linear solves."""

import numpy as np
import pytest

from lipm_opt.splines import (
    cubic_coefficients,
    derive_piece,
    linear_coefficients,
    poly_derivative,
    poly_eval,
    quintic_coefficients,
    quintic_matrix,
)


def _conditions_matrix(degree, conditions, duration):
    """Rows d^m/ds^m of [1, s, ..., s^degree] at s = σ D, built from numpy's polynomial derivative."""
    rows = []
    for m, sigma in conditions:
        s = sigma * duration
        row = []
        for k in range(degree + 1):
            c = np.zeros(degree + 1)
            c[k] = 1.0
            row.append(np.polynomial.polynomial.polyval(s, np.polynomial.polynomial.polyder(c, m)))
        rows.append(row)
    return np.array(rows)


CASES = [
    (cubic_coefficients, 3, [(0, 0.0), (1, 0.0), (0, 1.0), (1, 1.0)]),
    (linear_coefficients, 1, [(0, 0.0), (0, 1.0)]),
    (quintic_coefficients, 5, [(0, 0.0), (1, 0.0), (2, 0.0), (0, 1.0), (1, 1.0), (2, 1.0)]),
]


@pytest.mark.parametrize(("factory", "degree", "conditions"), CASES)
def test_coefficients_solve_boundary_conditions(factory, degree, conditions):
    rng = np.random.default_rng(degree)
    fn = factory()
    for _ in range(20):
        values = rng.normal(size=degree + 1)
        duration = rng.uniform(0.02, 3.0)
        coeffs = np.array(fn(*values, duration)).reshape(-1)
        mat = _conditions_matrix(degree, conditions, duration)
        # the symbolic solution satisfies the conditions and equals the numeric solve
        np.testing.assert_allclose(mat @ coeffs, values, rtol=1e-11, atol=1e-11)
        np.testing.assert_allclose(coeffs, np.linalg.solve(mat, values), rtol=1e-9, atol=1e-9)


def test_cubic_continuity_with_linear_neighbours():
    """(2.6): the cubic meets the linear piece with equal value and slope."""
    rng = np.random.default_rng(7)
    cubic, linear = cubic_coefficients(), linear_coefficients()
    for _ in range(10):
        x0, x1, x2 = np.sort(rng.uniform(-1, 1, 3))
        d_ds, d_ss = rng.uniform(0.05, 0.5, 2)
        lin = np.array(linear(x1, x2, d_ss)).reshape(-1)
        cub = np.array(cubic(x0, 0.0, x1, lin[1], d_ds)).reshape(-1)
        assert poly_eval(cub, d_ds) == pytest.approx(poly_eval(lin, 0.0), abs=1e-13)
        assert poly_eval(poly_derivative(cub, 1), d_ds) == pytest.approx(lin[1], abs=1e-12)


def test_quintic_matrix_matches_function():
    rng = np.random.default_rng(3)
    fn = quintic_coefficients()
    for duration in (0.3, 0.9, 1.7):
        bc = rng.normal(size=6)
        np.testing.assert_allclose(
            quintic_matrix(duration) @ bc,
            np.array(fn(*bc, duration)).reshape(-1),
            rtol=1e-12,
            atol=1e-12,
        )


def test_poly_helpers_against_numpy():
    rng = np.random.default_rng(5)
    c = rng.normal(size=6)
    s = rng.uniform(-2, 2, 9)
    np.testing.assert_allclose(poly_eval(c, s), np.polynomial.polynomial.polyval(s, c), rtol=1e-13)
    for der in range(4):
        ref = np.polynomial.polynomial.polyder(c, der)
        np.testing.assert_allclose(poly_derivative(c, der)[: ref.size], ref, rtol=1e-13)


def test_derive_piece_rejects_wrong_condition_count():
    with pytest.raises(ValueError, match="degree"):
        derive_piece("bad", 3, [(0, 0.0), (0, 1.0)])
