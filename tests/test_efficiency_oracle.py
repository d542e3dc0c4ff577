"""The known-noise oracle of bench/efficiency.py: its Jacobians and covariances.

The oracle is the yardstick the ML estimator is measured against, so its
first-order propagation is checked here: the analytic Jacobians against finite
differences, the propagated chain and reading covariances against Monte Carlo
with the simulator's own noise, and the oracle's recovery of the truth.
"""

from __future__ import annotations

import importlib.util
import pathlib

import hybridreg
import numpy as np
import pytest
from hybridreg.simulation import perturb_relative

_PATH = pathlib.Path(__file__).resolve().parents[1] / "bench" / "efficiency.py"
_SPEC = importlib.util.spec_from_file_location("efficiency", _PATH)
efficiency = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(efficiency)

FD_STEP = 1e-6
JACOBIAN_TOL = 1e-6  # relative to the largest entry
MC_SAMPLES = 20000
MC_TOL = 0.05  # relative Frobenius error of a 20000-sample covariance


def _poses(seed):
    sim = hybridreg.simulate(seed=seed)
    return sim, (sim.A[12], sim.B[12], sim.C[12], sim.X, sim.Y, sim.Z)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_reading_jacobians_match_finite_differences(seed):
    _, (A, B, C, X, Y, Z) = _poses(seed)
    J = efficiency.reading_jacobians(A, B, C, X, Y, Z)
    for index, stream in enumerate("ABC"):
        numeric = np.zeros((6, 6))
        for k in range(6):
            step = np.zeros(6)
            step[k] = FD_STEP
            poses = [A, B, C]
            plus, minus = list(poses), list(poses)
            plus[index] = efficiency.oplus(poses[index], step)
            minus[index] = efficiency.oplus(poses[index], -step)
            numeric[:, k] = (
                efficiency.chain_residual(*plus, X, Y, Z)
                - efficiency.chain_residual(*minus, X, Y, Z)
            ) / (2 * FD_STEP)
        scale = np.abs(numeric).max()
        assert np.abs(J[stream] - numeric).max() < JACOBIAN_TOL * scale, stream


def _tangent(T_true, T_noisy):
    """m with T_noisy = T_true (+) m."""
    rot = efficiency.log_so3(T_true[..., :3, :3].swapaxes(-1, -2) @ T_noisy[..., :3, :3])
    return np.concatenate([rot, T_noisy[..., :3, 3] - T_true[..., :3, 3]], axis=-1)


def _relative_error(estimate, expected):
    return np.linalg.norm(estimate - expected) / np.linalg.norm(expected)


@pytest.mark.parametrize("seed", [0, 3])
def test_relative_reading_covariance_matches_monte_carlo(seed):
    _, (A, _, _, _, _, _) = _poses(seed)
    rng = np.random.default_rng(seed)
    fraction = 0.01
    noisy = perturb_relative(rng, np.broadcast_to(A, (MC_SAMPLES, 4, 4)).copy(), fraction)
    sample = np.cov(_tangent(A, noisy), rowvar=False)
    expected = efficiency.relative_covariance(fraction)(A)
    assert _relative_error(sample[:3, :3], expected[:3, :3]) < MC_TOL
    assert _relative_error(sample[3:, 3:], expected[3:, 3:]) < MC_TOL


@pytest.mark.parametrize("lock", ["C", "B", ""])
def test_chain_covariance_matches_monte_carlo(lock):
    _, (A, B, C, X, Y, Z) = _poses(4)
    rng = np.random.default_rng(7)
    fraction = 0.005
    models = {s: efficiency.relative_covariance(fraction) for s in "ABC"}
    stacks = {s: np.broadcast_to(T, (MC_SAMPLES, 4, 4)).copy() for s, T in zip("ABC", (A, B, C))}
    for stream in "ABC":
        if stream != lock:
            stacks[stream] = perturb_relative(rng, stacks[stream], fraction)
    r = efficiency.chain_residual(stacks["A"], stacks["B"], stacks["C"], X, Y, Z)
    sample = np.cov(r, rowvar=False)
    expected = efficiency.chain_covariance(A, B, C, X, Y, Z, lock, models)
    assert _relative_error(sample, expected) < MC_TOL


def test_oracle_recovers_the_truth_from_noise_free_readings():
    sim = hybridreg.simulate(seed=5, noise_deg=0.1, noise_mm=0.5, noise_on="ABC")
    tA, tB, tC = efficiency.true_readings(sim)
    models = efficiency.noise_models(sim.settings)
    # Started away from the truth: X, Y, Z and the group means moved by ~1 deg / 5 mm.
    moved = [
        efficiency.oplus(T, np.r_[0.02, -0.01, 0.015, 5.0, -3.0, 2.0])
        for T in (sim.X, sim.Y, sim.Z)
    ]
    oracle = efficiency.Oracle(tA, tB, tC, sim.fixed, *moved, tA, tB, tC, models)
    X, _, Z = oracle.solve()
    assert max(efficiency.errors(X, Z, sim)) < 1e-8
