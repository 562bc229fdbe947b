"""The stride map's fixed point by chord Newton (``stability.newton_fixed_point``) and its least-squares fit (``stability.fit_map``) on small maps with known fixed
points: no walk, so the safeguards are checked in milliseconds."""

from __future__ import annotations

import numpy as np
import pytest

from ernie_rws.errors import SimulationError
from ernie_rws.simulate.stability import NEWTON_TOL, fit_map, newton_fixed_point

M = np.array([[0.5, 0.2], [-0.1, 0.3]])  # a contraction: both eigenvalues inside the unit circle
C = np.array([0.3, -0.2])
X_STAR = np.linalg.solve(np.eye(2) - M, C)  # the fixed point of x -> M x + C


def affine(x: np.ndarray) -> np.ndarray:
    return M @ x + C


def test_exact_chord_matrix_reaches_the_known_fixed_point():
    """With the exact dP/dx - I, an affine map's fixed point is found to the tolerance and reported as converged."""
    x, residual, residuals, stop = newton_fixed_point(affine, np.zeros(2), M - np.eye(2))
    assert stop == "converged"
    assert residual < NEWTON_TOL
    assert np.allclose(x, X_STAR, atol=1e-10)
    assert residuals[-1] == residual and len(residuals) <= 3


def test_a_growing_residual_stops_newton_at_the_best_iterate():
    """A chord matrix of the wrong sign makes the residual grow: Newton stops there and returns the start, its
    residual, and why, instead of walking on."""
    calls = []

    def counted(x):
        calls.append(x.copy())
        return affine(x)

    x0 = np.zeros(2)
    x, residual, residuals, stop = newton_fixed_point(counted, x0, -(M - np.eye(2)))
    assert stop == "residual grew"
    assert np.array_equal(x, x0)
    assert residual == pytest.approx(np.abs(affine(x0) - x0).max())
    assert len(residuals) == 2 and residuals[1] > residuals[0]
    assert len(calls) == 2  # no stride walked from beyond the iterate whose residual grew


def test_a_fall_at_an_iterate_ends_newton_with_the_best_iterate_kept():
    """A stride that falls (SimulationError) at a Newton iterate is a result: the best iterate so far, its residual
    and the fall's message are returned, not raised."""

    def falls_far(x):
        if np.abs(x).max() > 1.0:
            raise SimulationError("fell (slip) in half step 17: stance foot slid 5.0 mm")
        return affine(x)

    x0 = np.array([0.1, 0.0])
    x, residual, residuals, stop = newton_fixed_point(falls_far, x0, 0.05 * (M - np.eye(2)))  # a step 20x too long
    assert stop.startswith("fell: ") and "slip" in stop
    assert np.array_equal(x, x0)
    assert residuals == [pytest.approx(np.abs(affine(x0) - x0).max())]


def jumpy(x: np.ndarray) -> np.ndarray:
    """The affine map plus jumps of 1e-3 that flip with the sign of sin(1e5 (x_0 + x_1)): a map whose difference
    quotients at a step of 1e-4 are dominated by the jumps, as the hybrid wheel gait's stride map is."""
    return affine(x) + 1e-3 * np.sign(np.sin(1e5 * (x[0] + x[1]))) * np.array([1.0, -1.0])


def test_the_fit_of_an_affine_map_is_exact_and_gives_its_fixed_point():
    """Least squares over random perturbations recovers an affine map exactly: its Jacobian, its multipliers
    (R^2 = 1 in every coordinate) and its intercept, so x0 + (I - J)^-1 (c - x0) is the known fixed point."""
    x0 = np.array([0.2, -0.1])
    fit = fit_map(affine, x0, np.array([1e-2, 1e-2]), 12, np.random.default_rng(1))
    assert np.allclose(fit.jacobian, M, atol=1e-10)
    assert np.allclose(np.sort(np.abs(fit.multipliers)), np.sort(np.abs(np.linalg.eigvals(M))), atol=1e-10)
    assert np.all(fit.r2 > 1 - 1e-12) and fit.r2_all > 1 - 1e-12
    x_star = x0 + np.linalg.solve(np.eye(2) - fit.jacobian, fit.intercept - x0)
    assert np.allclose(x_star, X_STAR, atol=1e-10)


def test_the_fit_averages_out_jumps_that_make_difference_quotients_meaningless():
    """On a map with small jumps a central difference at 1e-4 is off by up to 10 in an entry; the fit over
    48 strides at amplitude 0.1 recovers the largest multiplier to 0.02, its bootstrap interval covers the
    true one, and R^2 < 1 says that part of the response is not linear."""
    x0 = np.array([0.2, -0.1])
    h = 1e-4
    fd = np.column_stack([(jumpy(x0 + e) - jumpy(x0 - e)) / (2 * h) for e in np.eye(2) * h])
    assert np.abs(fd - M).max() > 1.0  # the difference quotient is not the derivative
    fit = fit_map(jumpy, x0, np.array([0.1, 0.1]), 48, np.random.default_rng(2))
    true = np.abs(np.linalg.eigvals(M)).max()
    assert abs(fit.max_modulus - true) < 0.02
    assert fit.modulus_ci[0] <= true <= fit.modulus_ci[1]
    assert fit.r2.min() < 1.0 and fit.r2_all < 1.0


def test_strides_that_fall_are_counted_and_left_out_of_the_fit():
    """A perturbed stride that falls is not a data point: the fit counts it, fits the rest, and refuses when too
    few strides are left for the unknowns."""

    def falls_right(x):
        if x[0] > 0.25:
            raise SimulationError("fell (slip) in half step 3")
        return affine(x)

    x0 = np.array([0.2, -0.1])
    fit = fit_map(falls_right, x0, np.array([0.1, 0.1]), 20, np.random.default_rng(3))
    assert fit.falls > 0 and fit.samples + fit.falls == 20
    assert np.allclose(fit.jacobian, M, atol=1e-10)
    with pytest.raises(SimulationError, match="perturbed strides walked"):
        fit_map(falls_right, np.array([0.5, 0.0]), np.array([0.1, 0.1]), 20, np.random.default_rng(3))
