"""PN derivatives: the analytic Jacobian against Ceres' autodiff one, the closed-form
curvature term against differences of the cost, and the Newton polish's zero gradient."""

from __future__ import annotations

import hybridreg
import numpy as np
import pytest
import reference
from conftest import core_options
from hybridreg import _core
from hybridreg._core import _testing
from hybridreg.io.rotations import rotvec_to_matrix

# Analytic and autodiff Jacobians agree to rounding, relative to the largest
# entry of each column.
JACOBIAN_RELATIVE = 1e-12
# Second differences of the cost along a direction against d^T (J^T J + S) d,
# relative; and the share of S in that curvature the points below must
# reach, so that a wrong or missing S fails the comparison.
CURVATURE_RELATIVE = 1e-6
MIN_CURVATURE_SHARE = 1e-4
# In Jacobi-scaled coordinates; with Richardson extrapolation over h and h / 2
# both the O(h^2) truncation and the rounding of the (large) cost stay below
# 1e-7 of the curvature.
DIFFERENCE_STEP = 0.1
# After the Newton polish the Jacobi-scaled gradient is at the rounding floor.
ZERO_GRADIENT = 1e-9

WEIGHTS = [(1.0, 1.0), (300.0, 1.0), (1.0, 1e-3)]


def linearize_pn(A, B, C, X, Y, Z, w_rot=1.0, w_trans=1.0, jacobian="analytic"):
    options = core_options(_core.PnOptions, w_rot=w_rot, w_trans=w_trans, jacobian=jacobian)
    return _testing.linearize_pn(A, B, C, X, Y, Z, options)


def solve_pn(A, B, C, X0, Y0, Z0, w_rot=1.0, w_trans=1.0, **fields):
    options = core_options(_core.PnOptions, w_rot=w_rot, w_trans=w_trans, **fields)
    return _testing.solve_pn(A, B, C, X0, Y0, Z0, options)


def off_minimum(seed, parallel="general"):
    """Noisy data and a point 3 deg / 20 mm off the truth (large residuals)."""
    sim = hybridreg.simulate(
        10, 10, parallel=parallel, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=seed
    )
    rng = np.random.default_rng(100 + seed)
    point = []
    for T in (sim.X, sim.Y, sim.Z):
        S = T.copy()
        S[:3, :3] = rotvec_to_matrix(np.deg2rad(3.0) * rng.normal(size=3)) @ S[:3, :3]
        S[:3, 3] += rng.normal(scale=20.0, size=3)
        point.append(S)
    return sim, point


def plus(point, delta):
    """The README's tangent step T (+) (phi, rho) = (R Exp(phi), t + rho) of X, Y, Z."""
    moved = []
    for k, T in enumerate(point):
        S = T.copy()
        S[:3, :3] = T[:3, :3] @ rotvec_to_matrix(delta[6 * k : 6 * k + 3])
        S[:3, 3] = T[:3, 3] + delta[6 * k + 3 : 6 * k + 6]
        moved.append(S)
    return moved


@pytest.mark.parametrize("weights", WEIGHTS)
@pytest.mark.parametrize("parallel", ["general", "translational"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_analytic_jacobian_matches_autodiff(weights, parallel, seed):
    sim, point = off_minimum(seed, parallel)
    r_a, J_a, _ = linearize_pn(sim.A, sim.B, sim.C, *point, *weights, jacobian="analytic")
    r_d, J_d, _ = linearize_pn(sim.A, sim.B, sim.C, *point, *weights, jacobian="autodiff")
    assert J_a.shape == J_d.shape == (12 * 20, 18)
    np.testing.assert_allclose(r_a, r_d, rtol=0, atol=1e-12 * np.abs(r_d).max())
    column_scale = np.abs(J_d).max(axis=0)
    assert np.all(np.abs(J_a - J_d) <= JACOBIAN_RELATIVE * column_scale)
    # The residuals are those of the NumPy reference.
    np.testing.assert_allclose(
        r_a,
        reference.pn_residuals(sim.A, sim.B, sim.C, *point, *weights).ravel(),
        rtol=0,
        atol=1e-12 * np.abs(r_a).max(),
    )


@pytest.mark.parametrize("weights", WEIGHTS)
@pytest.mark.parametrize("seed", [0, 1])
def test_curvature_matches_second_differences(weights, seed):
    sim, point = off_minimum(seed)
    r, J, S = linearize_pn(sim.A, sim.B, sim.C, *point, *weights)
    N = J.T @ J
    scale = np.sqrt(np.diag(N))

    def half_cost(delta):
        res = reference.pn_residuals(sim.A, sim.B, sim.C, *plus(point, delta), *weights)
        return 0.5 * float(np.sum(res**2))

    rng = np.random.default_rng(seed)
    directions = [np.eye(18)[k] for k in range(18)] + [rng.normal(size=18) for _ in range(6)]
    shares = []
    center = half_cost(np.zeros(18))
    for y in directions:
        d = (y / np.linalg.norm(y)) / scale

        def second_difference(h):
            return (half_cost(h * d) + half_cost(-h * d) - 2.0 * center) / h**2

        h = DIFFERENCE_STEP
        second = (4.0 * second_difference(h / 2.0) - second_difference(h)) / 3.0
        predicted = d @ (N + S) @ d
        assert second == pytest.approx(predicted, rel=CURVATURE_RELATIVE)
        shares.append(abs(d @ S @ d) / abs(predicted))
    assert max(shares) > MIN_CURVATURE_SHARE
    np.testing.assert_allclose(S, S.T, rtol=0, atol=1e-14 * np.abs(S).max())


@pytest.mark.parametrize("weights", WEIGHTS)
@pytest.mark.parametrize("parallel", ["general", "translational"])
def test_polish_reaches_zero_gradient(weights, parallel):
    sim = hybridreg.simulate(10, 10, parallel=parallel, noise_percent=1.0, seed=3)
    X0, Y0, Z0, _ = reference.solve_dk(sim.A, sim.B, sim.C, sim.fixed)
    result = solve_pn(sim.A, sim.B, sim.C, X0, Y0, Z0, *weights)
    assert result.converged
    assert "Newton polish" in result.message
    r, J, _ = linearize_pn(sim.A, sim.B, sim.C, result.X, result.Y, result.Z, *weights)
    scale = np.sqrt(np.sum(J**2, axis=0))
    gradient = np.linalg.norm(J.T @ r / scale)
    assert gradient < ZERO_GRADIENT
    assert result.gradient_after_polish < ZERO_GRADIENT
    assert result.gradient_after_polish <= result.gradient_before_polish


def test_polish_can_be_switched_off():
    sim = hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=1)
    X0, Y0, Z0, _ = reference.solve_dk(sim.A, sim.B, sim.C, sim.fixed)
    off = solve_pn(sim.A, sim.B, sim.C, X0, Y0, Z0, max_polish_steps=0)
    assert off.polish_steps == 0 and "polish" not in off.message
    with pytest.raises(ValueError, match="max_polish_steps must be >= 0, got -1"):
        solve_pn(sim.A, sim.B, sim.C, X0, Y0, Z0, max_polish_steps=-1)


def test_both_jacobians_reach_the_same_minimum():
    sim = hybridreg.simulate(10, 10, noise_percent=1.0, seed=4)
    X0, Y0, Z0, _ = reference.solve_dk(sim.A, sim.B, sim.C, sim.fixed)
    a = solve_pn(sim.A, sim.B, sim.C, X0, Y0, Z0, jacobian="analytic")
    b = solve_pn(sim.A, sim.B, sim.C, X0, Y0, Z0, jacobian="autodiff")
    for Ta, Tb in ((a.X, b.X), (a.Y, b.Y), (a.Z, b.Z)):
        assert np.abs(np.asarray(Ta) - np.asarray(Tb)).max() < 1e-9
