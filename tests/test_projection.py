"""ProjectToRotation: the fast polar-iteration path against the SVD path and NumPy."""

from __future__ import annotations

import numpy as np
import pytest
import reference
from hybridreg._core import _testing
from hybridreg.io.rotations import rotvec_to_matrix

# Relative to the condition number of M: the polar factor's sensitivity to
# rounding grows with it.
AGREEMENT = 1e-14


def noisy_rotations(rng, scale, count=50):
    for _ in range(count):
        R = rotvec_to_matrix(rng.normal(size=3) * rng.uniform(0.0, np.pi))
        yield R + scale * rng.normal(size=(3, 3))


@pytest.mark.parametrize("scale", [0.0, 1e-9, 1e-3, 0.1, 0.5, 2.0])
def test_fast_path_equals_svd(scale):
    rng = np.random.default_rng(int(scale * 1e9) % 1000)
    for M in noisy_rotations(rng, scale):
        M = 3.7 * M  # the projection ignores the scale
        fast = _testing.project_to_rotation(M, svd=False)
        svd = _testing.project_to_rotation(M, svd=True)
        tolerance = AGREEMENT * np.linalg.cond(M)
        assert np.abs(fast - svd).max() < tolerance
        assert np.abs(fast - reference.project_to_rotation(M)).max() < tolerance
        assert np.linalg.det(fast) == pytest.approx(1.0, abs=1e-14)


@pytest.mark.parametrize(
    "M",
    [
        np.diag([1.0, 1.0, -1.0]),  # a reflection: det < 0 goes to the SVD
        np.diag([1.0, 1e-12, 1e-12]),  # nearly singular
        np.zeros((3, 3)),
        np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 10.0]]),
    ],
)
def test_hard_cases_fall_back_to_svd(M):
    fast = _testing.project_to_rotation(M, svd=False)
    svd = _testing.project_to_rotation(M, svd=True)
    np.testing.assert_allclose(fast, svd, atol=AGREEMENT)
    assert np.linalg.det(fast) == pytest.approx(1.0, abs=1e-12)
