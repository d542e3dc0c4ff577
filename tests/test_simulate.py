"""The simulator: the paper's relative noise protocol, the absolute model, outliers."""

from __future__ import annotations

import math
import re

import hybridreg
import numpy as np
import pytest
from hybridreg import _core
from hybridreg.io.rotations import matrix_to_angle_axis, rotation_angles_deg, rotvec_to_matrix
from hybridreg.simulation import (
    OUTLIER_ROTATION_DEG,
    OUTLIER_TRANSLATION_MM,
    Simulation,
    perturb_relative,
    relative_angle_axis_noise,
)

# A sample standard deviation s of N normal draws has relative standard error
# about 1 / sqrt(2 N); the tests accept SAMPLING_SIGMAS of it.
SAMPLING_SIGMAS = 5.0
# Large counts for the statistics: 400 measurements, 3 poses each.
N_STAT = 200
ROUND_TRIP = 1e-12


def assert_std(samples: np.ndarray, expected: float) -> None:
    samples = np.asarray(samples).ravel()
    s = float(np.std(samples, ddof=1))
    tolerance = SAMPLING_SIGMAS / math.sqrt(2.0 * samples.size)
    assert abs(s / expected - 1.0) < tolerance, (s, expected, samples.size)
    assert abs(float(np.mean(samples))) < SAMPLING_SIGMAS * expected / math.sqrt(samples.size)


def nominal_and_noisy(**noise):
    nominal = hybridreg.simulate(N_STAT, N_STAT, seed=5)
    noisy = hybridreg.simulate(N_STAT, N_STAT, seed=5, **noise)
    return nominal, noisy


def test_noise_is_drawn_after_the_data():
    nominal, noisy = nominal_and_noisy(noise_percent=1.0)
    for name in "XYZ":
        np.testing.assert_array_equal(getattr(nominal, name), getattr(noisy, name))
    np.testing.assert_array_equal(nominal.fixed, noisy.fixed)
    assert not np.allclose(nominal.A, noisy.A)


@pytest.mark.parametrize("percent", [0.5, 1.0, 2.0])
def test_relative_translation_noise_matches_the_percentage(percent):
    nominal, noisy = nominal_and_noisy(noise_percent=percent)
    ratios = [
        (getattr(noisy, k)[:, :3, 3] - getattr(nominal, k)[:, :3, 3])
        / getattr(nominal, k)[:, :3, 3]
        for k in "ABC"
    ]
    assert_std(np.concatenate(ratios), percent / 100.0)


@pytest.mark.parametrize("percent", [0.5, 1.0, 2.0])
def test_relative_angle_noise_matches_the_percentage(percent):
    nominal, noisy = nominal_and_noisy(noise_percent=percent)
    p = percent / 100.0
    ratios = []
    for k in "ABC":
        angle0, _ = matrix_to_angle_axis(getattr(nominal, k)[:, :3, :3])
        angle1, _ = matrix_to_angle_axis(getattr(noisy, k)[:, :3, :3])
        # Away from 0 and pi, where the angle-axis form folds.
        keep = (angle0 > 0.05) & (angle0 < math.pi * (1.0 - 10.0 * p))
        ratios.append((angle1[keep] - angle0[keep]) / angle0[keep])
    assert_std(np.concatenate(ratios), p)


def test_relative_axis_noise_matches_the_percentage():
    rng = np.random.default_rng(0)
    axis = rng.normal(size=(20000, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    angle = rng.uniform(0.1, 3.0, size=20000)
    noisy_angle, noisy_axis = relative_angle_axis_noise(rng, angle, axis, 0.01)
    assert_std((noisy_axis - axis) / axis, 0.01)
    assert_std((noisy_angle - angle) / angle, 0.01)


def test_relative_noise_renormalises_the_axis():
    sim = hybridreg.simulate(seed=3)
    T = sim.A
    noisy = perturb_relative(np.random.default_rng(7), T, 0.02)
    angle, axis = matrix_to_angle_axis(T[:, :3, :3])
    noisy_angle, noisy_axis = relative_angle_axis_noise(np.random.default_rng(7), angle, axis, 0.02)
    unit = noisy_axis / np.linalg.norm(noisy_axis, axis=1, keepdims=True)
    expected = rotvec_to_matrix(unit * noisy_angle[:, None])
    np.testing.assert_allclose(noisy[:, :3, :3], expected, atol=ROUND_TRIP)
    _core.check_poses("noisy", noisy)  # still rigid transforms


def test_relative_noise_leaves_the_identity_rotation_alone():
    sim = hybridreg.simulate(parallel="translational", noise_percent=2.0, seed=1)
    np.testing.assert_array_equal(sim.C[:, :3, :3], np.broadcast_to(np.eye(3), (20, 3, 3)))


def test_relative_noise_defaults_to_every_pose_and_can_be_limited_to_A():
    nominal = hybridreg.simulate(seed=2)
    on_all = hybridreg.simulate(seed=2, noise_percent=1.0)
    on_a = hybridreg.simulate(seed=2, noise_percent=1.0, noise_on="A")
    assert on_all.settings["noise"] == {"model": "relative", "percent": 1.0, "on": "ABC"}
    assert not np.allclose(on_all.B, nominal.B) and not np.allclose(on_all.C, nominal.C)
    np.testing.assert_array_equal(on_a.B, nominal.B)
    np.testing.assert_array_equal(on_a.C, nominal.C)
    np.testing.assert_array_equal(on_a.A, on_all.A)  # A's noise is drawn first


def test_zero_percent_is_noise_free():
    np.testing.assert_array_equal(
        hybridreg.simulate(seed=4, noise_percent=0.0).A, hybridreg.simulate(seed=4).A
    )


def test_absolute_noise_statistics():
    nominal, noisy = nominal_and_noisy(noise_deg=0.2, noise_mm=0.5)
    np.testing.assert_array_equal(noisy.B, nominal.B)  # absolute default: A only
    assert_std(noisy.A[:, :3, 3] - nominal.A[:, :3, 3], 0.5)
    rel = np.swapaxes(nominal.A[:, :3, :3], 1, 2) @ noisy.A[:, :3, :3]
    angle, axis = matrix_to_angle_axis(rel)
    assert_std(np.degrees(angle[:, None] * axis), 0.2)


def test_absolute_noise_on_abc():
    nominal, noisy = nominal_and_noisy(noise_mm=1.0, noise_on="ABC")
    for k in "BC":
        assert_std(getattr(noisy, k)[:, :3, 3] - getattr(nominal, k)[:, :3, 3], 1.0)


def test_existing_defaults_keep_their_meaning():
    sim = hybridreg.simulate(seed=0)
    assert sim.A.shape == (20, 4, 4)
    assert list(sim.fixed) == ["C"] * 10 + ["B"] * 10
    assert sim.outliers.size == 0
    assert sim.settings["noise"] == {"model": "none"}
    residual = sim.A @ sim.X - sim.Y @ sim.B @ sim.Z @ sim.C
    assert np.abs(residual).max() < 1e-9
    bare = Simulation(sim.A, sim.B, sim.C, sim.fixed, sim.X, sim.Y, sim.Z)
    assert bare.outliers.size == 0 and bare.settings == {}


@pytest.mark.parametrize("k", [1, 3])
def test_outliers_replace_k_readings_of_A_by_gross_errors(k):
    nominal = hybridreg.simulate(seed=6)
    sim = hybridreg.simulate(seed=6, outliers=k)
    assert sim.outliers.size == k and np.all(np.diff(sim.outliers) > 0)
    clean = np.setdiff1d(np.arange(20), sim.outliers)
    np.testing.assert_array_equal(sim.A[clean], nominal.A[clean])
    np.testing.assert_array_equal(sim.B, nominal.B)
    np.testing.assert_array_equal(sim.C, nominal.C)
    angles = rotation_angles_deg(nominal.A[sim.outliers, :3, :3], sim.A[sim.outliers, :3, :3])
    shifts = np.linalg.norm(sim.A[sim.outliers, :3, 3] - nominal.A[sim.outliers, :3, 3], axis=1)
    assert np.all(
        (angles >= OUTLIER_ROTATION_DEG[0] - 1e-9) & (angles <= OUTLIER_ROTATION_DEG[1] + 1e-9)
    )
    assert np.all(
        (shifts >= OUTLIER_TRANSLATION_MM[0] - 1e-9) & (shifts <= OUTLIER_TRANSLATION_MM[1] + 1e-9)
    )
    _core.check_poses("A", sim.A)


def test_outliers_come_after_the_noise():
    noisy = hybridreg.simulate(seed=8, noise_percent=0.5)
    with_outliers = hybridreg.simulate(seed=8, noise_percent=0.5, outliers=2)
    clean = np.setdiff1d(np.arange(20), with_outliers.outliers)
    np.testing.assert_array_equal(with_outliers.A[clean], noisy.A[clean])


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (
            {"noise_percent": 1.0, "noise_deg": 0.1},
            "noise_percent (the paper's relative model) cannot be combined with noise_deg/noise_mm",
        ),
        ({"noise_percent": -1.0}, "noise_percent must be a finite number >= 0, got -1.0"),
        ({"noise_mm": float("nan")}, "noise_mm must be a finite number >= 0, got nan"),
        ({"noise_on": "B"}, "noise_on must be 'A' or 'ABC', got 'B'"),
        ({"outliers": 21}, "outliers must be at most the number of measurements (20), got 21"),
        ({"outliers": -1}, "outliers must be an integer >= 0, got -1"),
    ],
)
def test_bad_arguments(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        hybridreg.simulate(seed=0, **kwargs)


def test_angle_axis_round_trip_over_the_whole_range():
    rng = np.random.default_rng(1)
    axis = rng.normal(size=(500, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    angle = np.concatenate([rng.uniform(0.0, math.pi, 490), [math.pi] * 5, [math.pi - 1e-9] * 5])
    R = rotvec_to_matrix(axis * angle[:, None])
    got_angle, got_axis = matrix_to_angle_axis(R)
    np.testing.assert_allclose(got_angle, angle, atol=1e-9)
    np.testing.assert_allclose(rotvec_to_matrix(got_axis * got_angle[:, None]), R, atol=1e-12)
