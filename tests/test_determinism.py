"""The same input gives bit-identical results: run after run, for any number of batch
threads, and for a seeded multistart (compared with ==, no tolerance)."""

from __future__ import annotations

import hybridreg
import numpy as np
import pytest

# These tests are about the numbers; the verdict's findings (few measurements, outliers,
# the multistart start) are tested in test_verdict.py.
pytestmark = pytest.mark.filterwarnings("ignore::hybridreg.verdict.CautionWarning")

FIELDS = ("X", "Y", "Z", "rotation_residuals", "translation_residuals", "covariance")


def assert_identical(a, b):
    for name in FIELDS:
        left, right = getattr(a, name), getattr(b, name)
        if left is None:
            assert right is None
            continue
        assert np.array_equal(left, right, equal_nan=True), name


@pytest.fixture(scope="module")
def sim():
    return hybridreg.simulate(seed=11, noise_percent=1.0)


@pytest.mark.parametrize(
    "options",
    [
        (hybridreg.solve, {}),
        (hybridreg.solve, {"loss": "cauchy"}),
        (hybridreg.solve, {"loss": None}),
        (hybridreg.solve_pn, {}),
        (hybridreg.solve_pn, {"weighting": "auto", "loss": "cauchy"}),
    ],
)
def test_run_after_run(sim, options):
    solve, options = options
    first = solve(sim.A, sim.B, sim.C, fixed=sim.fixed, **options)
    second = solve(sim.A, sim.B, sim.C, fixed=sim.fixed, **options)
    assert_identical(first, second)


def test_seeded_multistart(sim):
    runs = [hybridreg.solve(sim.A, sim.B, sim.C, init="multistart", seed=5) for _ in range(2)]
    assert_identical(*runs)
    assert runs[0].fit.start.multistart.seed == 5


def test_batch_threads():
    sims = [
        hybridreg.simulate(seed=s, noise_deg=0.1, noise_mm=0.5, noise_on="ABC") for s in range(4)
    ]
    A, B, C = (np.stack([getattr(s, k) for s in sims]) for k in "ABC")
    one = hybridreg.solve_batch(A, B, C, num_threads=1)
    two = hybridreg.solve_batch(A, B, C, num_threads=2)
    for a, b in zip(one, two):
        assert_identical(a, b)
