"""Error bars: the covariance is what the Jacobian says, and it is calibrated."""

from __future__ import annotations

import warnings

import hybridreg
import numpy as np
import pytest
import reference
from conftest import core_options
from hybridreg import _core
from hybridreg._core import _testing
from hybridreg.io.rotations import rotvec_to_matrix
from hybridreg.uncertainty import nees, tangent_error
from scipy.stats import chi2

# These tests are about the numbers; the verdict's findings (few measurements, outliers,
# the multistart start) are tested in test_verdict.py.
pytestmark = pytest.mark.filterwarnings("ignore::hybridreg.verdict.CautionWarning")

CHI2_6_95 = chi2.ppf(0.95, 6)
# Seeded Monte-Carlo (bench/covariance_check.py runs thousands of trials: the
# coverage is ~93 %, as expected from sigmas estimated with ~48 residual dof,
# NEES ~ 6 F(6, 48)). With 150 trials a coverage estimate has a standard
# error of ~2 %: the bounds below are about 3 standard errors wide and fail
# for a covariance off by a factor of 1.5 either way (see
# test_bounds_reject_a_wrong_covariance).
MC_TRIALS = 150
COVERAGE_BOUNDS = (0.87, 0.985)  # each of X, Y, Z
POOLED_BOUNDS = (0.895, 0.975)  # X, Y and Z together
MEAN_NEES_BOUNDS = (5.0, 7.6)  # chi-square(6) has mean 6


def solve(sim, **kwargs):
    """solve_pn with weighting "auto" unless asked otherwise: the error bars of PN on
    eqs. 7-10 (the default ML's coverage is bench/covariance_check.py's)."""
    kwargs.setdefault("weighting", "auto")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hybridreg.GaugeWarning)
        return hybridreg.solve_pn(sim.A, sim.B, sim.C, fixed=sim.fixed, **kwargs)


def monte_carlo(first_seed, trials=MC_TRIALS, scale=1.0, **kwargs):
    """NEES of X, Y, Z over seeded trials (0.1 deg / 0.5 mm on A, B and C)."""
    parallel = kwargs.pop("parallel", "general")
    out = []
    for seed in range(first_seed, first_seed + trials):
        sim = hybridreg.simulate(
            10, 10, parallel=parallel, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=seed
        )
        gauge = ("t_Z", sim.Z[:3, 3]) if parallel == "translational" else "min_norm"
        reg = solve(sim, gauge=gauge, **kwargs)
        values = nees(scale * reg.covariance, reg.X, reg.Y, reg.Z, sim.X, sim.Y, sim.Z)
        out.append(
            [values[k][0] <= chi2.ppf(0.95, values[k][1]) for k in "XYZ"]
            + [values[k][0] * 6.0 / values[k][1] for k in "XYZ"]
        )
    out = np.array(out)
    return out[:, :3].astype(bool), out[:, 3:]


def assert_calibrated(inside, values):
    coverage = inside.mean(axis=0)
    assert np.all(coverage >= COVERAGE_BOUNDS[0]) and np.all(coverage <= COVERAGE_BOUNDS[1]), (
        coverage
    )
    assert POOLED_BOUNDS[0] <= inside.mean() <= POOLED_BOUNDS[1], inside.mean()
    means = values.mean(axis=0)
    assert np.all(means >= MEAN_NEES_BOUNDS[0]) and np.all(means <= MEAN_NEES_BOUNDS[1]), means


@pytest.fixture(scope="module")
def general_mc():
    return monte_carlo(1000)


def test_covariance_is_calibrated(general_mc):
    assert_calibrated(*general_mc)


@pytest.mark.parametrize("scale", [1.0 / 1.5, 1.5])
def test_bounds_reject_a_wrong_covariance(general_mc, scale):
    """The same trials with the covariance scaled: the bounds must catch it."""
    inside, values = general_mc
    # NEES scales with 1 / scale; recompute the verdicts.
    scaled = values / scale
    with pytest.raises(AssertionError):
        assert_calibrated(scaled <= CHI2_6_95, scaled)


def test_covariance_is_calibrated_with_paper_weights():
    """The weights need not be 1 / sigma: the covariance is the sandwich."""
    assert_calibrated(*monte_carlo(2000, trials=100, weighting="paper"))


def test_triglide_covariance_is_calibrated_given_the_prior():
    """Tool gauge fixed by the true t_Z: NEES of X, Y (6 dof) and Z (3 dof)."""
    assert_calibrated(*monte_carlo(3000, trials=100, parallel="translational"))


def test_covariance_is_the_inverse_normal_matrix_with_auto_weights():
    """Independent check: finite-difference Jacobian of the NumPy reference
    residual; with w = 1 / sigma the covariance is (J^T J)^-1."""
    sim = hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=41)
    reg = solve(sim)
    w_rot, w_trans = reg.weights
    step = 1e-6

    def plus(T, d):
        out = T.copy()
        out[:3, :3] = T[:3, :3] @ rotvec_to_matrix(d[:3])
        out[:3, 3] = T[:3, 3] + d[3:]
        return out

    J = np.zeros((12 * 20, 18))
    for k in range(18):
        d = np.zeros(18)
        d[k] = step
        up = reference.pn_residuals(
            sim.A,
            sim.B,
            sim.C,
            plus(reg.X, d[:6]),
            plus(reg.Y, d[6:12]),
            plus(reg.Z, d[12:]),
            w_rot,
            w_trans,
        )
        down = reference.pn_residuals(
            sim.A,
            sim.B,
            sim.C,
            plus(reg.X, -d[:6]),
            plus(reg.Y, -d[6:12]),
            plus(reg.Z, -d[12:]),
            w_rot,
            w_trans,
        )
        J[:, k] = (up - down).ravel() / (2.0 * step)
    u = reg.pn.residual_noise
    # The sigmas are re-estimated at the solution, the weights are PN's last:
    # equal to PN's reweighting tolerance (1e-3).
    scale = np.diag(
        np.tile(np.r_[np.full(9, w_rot * u.sigma_rot), np.full(3, w_trans * u.sigma_trans)], 20)
    )
    N_inv = np.linalg.inv(J.T @ J)
    expected = N_inv @ (J.T @ scale**2 @ J) @ N_inv
    np.testing.assert_allclose(
        reg.covariance, expected, rtol=1e-5, atol=1e-7 * np.abs(expected).max()
    )
    assert w_rot * u.sigma_rot == pytest.approx(1.0, abs=2e-3)
    assert w_trans * u.sigma_trans == pytest.approx(1.0, abs=2e-3)
    np.testing.assert_allclose(
        reg.rotation_std_deg,
        np.degrees(np.sqrt(np.diag(expected)).reshape(3, 2, 3)[:, 0]),
        rtol=1e-5,
    )
    np.testing.assert_allclose(
        reg.translation_std, np.sqrt(np.diag(expected)).reshape(3, 2, 3)[:, 1], rtol=1e-5
    )


def test_error_bars_are_frozen_and_symmetric():
    sim = hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, seed=42)
    reg = solve(sim)
    assert reg.covariance.shape == (18, 18) and not reg.covariance.flags.writeable
    np.testing.assert_array_equal(reg.covariance, reg.covariance.T)
    assert np.linalg.eigvalsh(reg.covariance).min() > 0.0
    assert reg.rotation_std_deg.shape == (3, 3) and reg.translation_std.shape == (3, 3)
    assert not reg.rotation_std_deg.flags.writeable


def test_dk_has_no_error_bars():
    sim = hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, seed=43)
    reg = hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed)
    assert reg.covariance is None and reg.observability is None


@pytest.mark.parametrize("unit", [1e-3, 1e3])
def test_length_unit_scales_translation_error_bars_only(unit):
    sim = hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=44)
    A, B, C = sim.A.copy(), sim.B.copy(), sim.C.copy()
    for T in (A, B, C):
        T[:, :3, 3] *= unit
    base = solve(sim)
    scaled = hybridreg.solve_pn(A, B, C, fixed=sim.fixed, weighting="auto")
    np.testing.assert_allclose(scaled.rotation_std_deg, base.rotation_std_deg, rtol=1e-4)
    np.testing.assert_allclose(scaled.translation_std, base.translation_std * unit, rtol=1e-4)


def test_noise_level_scales_the_error_bars():
    """Ten times the noise: about ten times the standard deviations."""
    small = hybridreg.simulate(10, 10, noise_deg=0.01, noise_mm=0.05, noise_on="ABC", seed=45)
    large = hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=45)
    ratio_rot = solve(large).rotation_std_deg / solve(small).rotation_std_deg
    ratio_trans = solve(large).translation_std / solve(small).translation_std
    assert np.all((ratio_rot > 9.0) & (ratio_rot < 11.0))
    assert np.all((ratio_trans > 9.0) & (ratio_trans < 11.0))


def test_robust_loss_error_bars_ignore_the_outliers():
    """Cauchy on data with gross errors: error bars like those of the clean data."""
    sim = hybridreg.simulate(
        10, 10, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", outliers=3, seed=46
    )
    clean = np.setdiff1d(np.arange(20), sim.outliers)
    robust = solve(sim, loss="cauchy")
    reference_reg = hybridreg.solve_pn(
        sim.A[clean], sim.B[clean], sim.C[clean], fixed=sim.fixed[clean], weighting="auto"
    )
    ratio = robust.translation_std / reference_reg.translation_std
    assert np.all((ratio > 0.7) & (ratio < 1.5)), ratio
    ratio = robust.rotation_std_deg / reference_reg.rotation_std_deg
    assert np.all((ratio > 0.7) & (ratio < 1.5)), ratio


def test_nees_helper():
    sim = hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=47)
    reg = solve(sim)
    values = nees(reg.covariance, reg.X, reg.Y, reg.Z, sim.X, sim.Y, sim.Z)
    e = tangent_error(reg.Y, sim.Y)
    block = reg.covariance[6:12, 6:12]
    assert values["Y"] == (pytest.approx(e @ np.linalg.solve(block, e), rel=1e-9), 6)
    with pytest.raises(ValueError, match="covariance must be a finite"):
        nees(np.eye(6), reg.X, reg.Y, reg.Z, sim.X, sim.Y, sim.Z)


def test_core_sigmas_can_be_given():
    sim = hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=48)
    reg = solve(sim)
    w_rot, w_trans = reg.weights

    def analysis(noise):
        options = core_options(
            _core.AnalysisOptions,
            w_rot=w_rot,
            w_trans=w_trans,
            sigma_rot=noise / w_rot,
            sigma_trans=noise / w_trans,
        )
        return _testing.analyze_solution(sim.A, sim.B, sim.C, reg.X, reg.Y, reg.Z, options)

    # Twice the noise per unit weight: four times the covariance.
    np.testing.assert_allclose(analysis(2.0).covariance, 4.0 * analysis(1.0).covariance, rtol=1e-9)
