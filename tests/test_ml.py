"""The lock-structure ML estimator of the core (_core._testing.solve_ml).

Recovery of a known truth and of the simulated noise, the repeated-readings
and outlier paths, determinism and the input errors. Its efficiency against
the known-noise oracle is measured in bench/efficiency.py, its coverage and
robustness in bench/ml_checks.py.
"""

from __future__ import annotations

import hybridreg
import numpy as np
import pytest
from hybridreg import _core
from hybridreg._core import _testing
from hybridreg.io.rotations import rotvec_to_matrix
from scipy.spatial.transform import Rotation

# These tests are about the numbers; the verdict's findings (few measurements, outliers,
# the multistart start) are tested in test_verdict.py.
pytestmark = pytest.mark.filterwarnings("ignore::hybridreg.verdict.CautionWarning")

EXACT_DEG = 1e-9
EXACT_LENGTH = 1e-8
NOISE_TOLERANCE = 0.15  # relative error of a noise estimate from 200 measurements


def _angle_deg(R1, R2):
    """Geodesic angle, accurate near zero (arccos of the trace is not)."""
    return float(np.degrees(Rotation.from_matrix(R1.T @ R2).magnitude()))


def _errors(result, sim):
    return [
        _angle_deg(result.X[:3, :3], sim.X[:3, :3]),
        _angle_deg(result.Z[:3, :3], sim.Z[:3, :3]),
        float(np.linalg.norm(result.X[:3, 3] - sim.X[:3, 3])),
        float(np.linalg.norm(result.Z[:3, 3] - sim.Z[:3, 3])),
    ]


def _solve(sim, A=None, **options):
    A = sim.A if A is None else A
    dk = hybridreg.solve_dk(A, sim.B, sim.C, fixed=sim.fixed)
    opts = _core.MlOptions()
    for name, value in options.items():
        setattr(opts, name, value)
    fixed = "".join(label or " " for label in sim.fixed)
    return _testing.solve_ml(A, sim.B, sim.C, fixed, dk.X, dk.Y, dk.Z, opts)


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("model", ["absolute", "relative"])
def test_exact_data_give_the_truth(seed, model):
    sim = hybridreg.simulate(seed=seed, n_tracker_locked=4)
    result = _solve(sim, noise_model=getattr(_core.MlNoiseModel, model))
    X_deg, Z_deg, X_len, Z_len = _errors(result, sim)
    assert max(X_deg, Z_deg) < EXACT_DEG
    assert max(X_len, Z_len) < EXACT_LENGTH
    assert result.group_labels == "CBA"


def test_absolute_noise_is_estimated_per_stream_and_part():
    sim = hybridreg.simulate(100, 100, seed=4, noise_deg=0.1, noise_mm=0.5, noise_on="ABC")
    result = _solve(sim)
    for stream in result.noise:
        assert stream.rotation_deg == pytest.approx(0.1, rel=NOISE_TOLERANCE)
        assert stream.translation == pytest.approx(0.5, rel=NOISE_TOLERANCE)
    assert not result.outliers


def test_relative_noise_proportion_is_estimated_per_stream():
    sim = hybridreg.simulate(100, 100, seed=5, noise_percent=0.5)
    result = _solve(sim, noise_model=_core.MlNoiseModel.relative)
    for stream in result.noise:
        assert stream.proportion == pytest.approx(0.005, rel=NOISE_TOLERANCE)


def test_unlabelled_measurements_have_no_group_pose():
    sim = hybridreg.simulate(seed=6, noise_deg=0.1, noise_mm=0.5, noise_on="ABC")
    dk = hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed)
    fixed = "C" * 10 + " " * 10
    result = _testing.solve_ml(sim.A, sim.B, sim.C, fixed, dk.X, dk.Y, dk.Z, _core.MlOptions())
    assert result.group_labels == "C"
    assert max(_errors(result, sim)[:2]) < 1.0


def test_repeated_locked_readings_are_estimated_from_the_residuals():
    # Noise on A only: the locked readings of B and C repeat exactly.
    sim = hybridreg.simulate(seed=7, noise_deg=0.1, noise_mm=0.5)
    result = _solve(sim)
    assert list(result.repeated) == [False, True, True]
    assert "the locked readings of B repeat exactly" in result.message
    assert "the locked readings of C repeat exactly" in result.message
    auto = hybridreg.solve(sim.A, sim.B, sim.C, fixed=sim.fixed)
    assert max(_errors(result, sim)[:2]) < 2.0 * max(_errors(auto, sim)[:2])
    assert result.noise[0].rotation_deg == pytest.approx(0.1, rel=0.5)


def test_gross_outliers_are_flagged_and_down_weighted():
    sim = hybridreg.simulate(seed=8, noise_deg=0.1, noise_mm=0.5, noise_on="ABC")
    A = sim.A.copy()
    bad = [3, 12, 17]
    for i, axis in zip(bad, np.eye(3)):
        A[i, :3, :3] = A[i, :3, :3] @ rotvec_to_matrix(np.radians(20.0) * axis)
        A[i, :3, 3] += 100.0 * axis
    clean = _solve(sim)
    result = _solve(sim, A)
    assert result.robust
    assert list(result.outliers) == bad
    assert "down-weighted measurements: 3 12 17" in result.message
    assert max(_errors(result, sim)[:2]) < 2.0 * max(_errors(clean, sim)[:2])
    plain = _solve(sim, A, loss=_core.MlLoss.none)
    assert not plain.robust
    assert max(_errors(plain, sim)[:2]) > 5.0 * max(_errors(result, sim)[:2])


def test_same_input_gives_bit_identical_output():
    sim = hybridreg.simulate(seed=9, noise_percent=1.0)
    first = _solve(sim, noise_model=_core.MlNoiseModel.relative)
    second = _solve(sim, noise_model=_core.MlNoiseModel.relative)
    assert np.array_equal(first.X, second.X) and np.array_equal(first.covariance, second.covariance)


def test_given_noise_is_used_as_given():
    sim = hybridreg.simulate(seed=10, noise_deg=0.1, noise_mm=0.5, noise_on="ABC")
    noise = [_core.StreamNoise(0.1, 0.5), _core.StreamNoise(0.2, 0.3), _core.StreamNoise(0.05, 1.0)]
    result = _solve(sim, noise_given=True, noise=noise)
    assert [(n.rotation_deg, n.translation) for n in result.noise] == [
        (0.1, 0.5),
        (0.2, 0.3),
        (0.05, 1.0),
    ]
    assert "noise given" in result.message


@pytest.mark.parametrize(
    "options, words",
    [
        (dict(noise_given=True, noise=[_core.StreamNoise(-0.1, 0.5)] * 3), "noise of stream A"),
        (dict(noise_given=True, noise=[_core.StreamNoise(0.0, 0.5)] * 3), "zero for every stream"),
        (dict(loss_scale=0.0), "loss_scale"),
    ],
)
def test_bad_options_are_refused(options, words):
    sim = hybridreg.simulate(seed=11)
    with pytest.raises(ValueError, match=words):
        _solve(sim, **options)


def test_bad_labels_are_refused():
    sim = hybridreg.simulate(seed=12)
    with pytest.raises(ValueError, match=r"fixed\[2\]: expected 'A', 'B', 'C' or '', got 'x'"):
        _testing.solve_ml(
            sim.A, sim.B, sim.C, "CCx" + "C" * 17, sim.X, sim.Y, sim.Z, _core.MlOptions()
        )
    with pytest.raises(ValueError, match="one lock label per measurement"):
        _testing.solve_ml(sim.A, sim.B, sim.C, "CC", sim.X, sim.Y, sim.Z, _core.MlOptions())


@pytest.mark.parametrize("lock", ["C", "B", "A", " "])
@pytest.mark.parametrize("seed", [0, 1])
def test_hand_derived_chain_jacobians_match_autodiff(lock, seed):
    # Away from the solution (noisy readings, moved unknowns): a non-zero residual.
    sim = hybridreg.simulate(seed=seed, noise_deg=2.0, noise_mm=5.0, noise_on="ABC")
    rng = np.random.default_rng(seed)
    moved = []
    for T in (sim.X, sim.Y, sim.Z, sim.C[0]):
        T = T.copy()
        T[:3, :3] = T[:3, :3] @ rotvec_to_matrix(rng.normal(scale=0.2, size=3))
        T[:3, 3] += rng.normal(scale=10.0, size=3)
        moved.append(T)
    args = (sim.A[12], sim.B[12], sim.C[12], lock, *moved)
    analytic = _testing.linearize_ml_chain(*args, autodiff=False)
    autodiff = _testing.linearize_ml_chain(*args, autodiff=True)
    assert np.abs(analytic[0]).max() > 1e-2  # a non-trivial residual
    for got, want in zip(analytic[:3] + tuple(analytic[3]), autodiff[:3] + tuple(autodiff[3])):
        assert np.allclose(got, want, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(want).max()))


@pytest.mark.parametrize("stream", [0, 1, 2])
def test_hand_derived_prior_jacobians_match_autodiff(stream):
    # A reading 0.3 rad and 10 length units away from its group pose.
    rng = np.random.default_rng(stream)
    reading = np.eye(4)
    reading[:3, :3] = rotvec_to_matrix(rng.normal(size=3))
    reading[:3, 3] = rng.normal(scale=100.0, size=3)
    group = reading.copy()
    group[:3, :3] = group[:3, :3] @ rotvec_to_matrix(rng.normal(scale=0.3, size=3))
    group[:3, 3] += rng.normal(scale=10.0, size=3)
    analytic = _testing.linearize_ml_prior(reading, stream, group, autodiff=False)
    autodiff = _testing.linearize_ml_prior(reading, stream, group, autodiff=True)
    assert np.abs(analytic[0]).max() > 1e-1
    for got, want in zip(analytic, autodiff):
        assert np.allclose(got, want, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(want).max()))
