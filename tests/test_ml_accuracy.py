"""Accuracy properties of the ML estimator: its covariance and the repeated-readings case.

The coverage itself is measured in bench/covariance_check.py (both noise models, >= 400
trials); here, fast seeded properties that fail when the covariance or the noise
estimate of an exact stream is wrong.
"""

from __future__ import annotations

import hybridreg
import numpy as np
import pytest
from hybridreg import _core
from hybridreg._core import _testing
from hybridreg.uncertainty import nees, tangent_error

# Mean NEES of X, Y, Z over the seeds below is 6 for a calibrated covariance; its
# standard error here is about 0.2 (chi-square(6), 3 x 60 values).
NEES_SEEDS = range(60)
NEES_RANGE = (5.0, 7.0)
# The floor of an exact stream's noise (ml.hpp's kMlNoiseFloor), with rounding.
FLOOR = 1.001e-2


def _core_ml(sim, **options):
    dk = hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed)
    opts = _core.MlOptions()
    for name, value in options.items():
        setattr(opts, name, value)
    return _testing.solve_ml(sim.A, sim.B, sim.C, "".join(sim.fixed), dk.X, dk.Y, dk.Z, opts)


def _mean_nees(noise_model, **simulation):
    values = []
    for seed in NEES_SEEDS:
        sim = hybridreg.simulate(seed=seed, **simulation)
        reg = hybridreg.solve(sim.A, sim.B, sim.C, fixed=sim.fixed, noise_model=noise_model)
        for value, dof in nees(reg.covariance, reg.X, reg.Y, reg.Z, sim.X, sim.Y, sim.Z).values():
            assert dof == 6
            values.append(value)
    return float(np.mean(values))


def test_registration_covariance_is_the_ml_covariance():
    sim = hybridreg.simulate(seed=3, noise_deg=0.1, noise_mm=0.5, noise_on="ABC")
    reg = hybridreg.solve(sim.A, sim.B, sim.C, fixed=sim.fixed)
    core = np.asarray(_core_ml(sim).covariance)
    np.testing.assert_allclose(reg.covariance, core, rtol=1e-6, atol=1e-12 * np.abs(core).max())
    np.testing.assert_allclose(reg.translation_std[1], np.sqrt(np.diag(core)[9:12]), rtol=1e-6)


@pytest.mark.parametrize(
    "noise_model, simulation",
    [
        ("absolute", {"noise_deg": 0.1, "noise_mm": 0.5, "noise_on": "ABC"}),
        ("relative", {"noise_percent": 0.5}),
    ],
)
def test_covariance_is_calibrated_on_average(noise_model, simulation):
    assert NEES_RANGE[0] < _mean_nees(noise_model, **simulation) < NEES_RANGE[1]


def test_estimated_noise_widens_the_covariance_by_its_own_uncertainty():
    """With the noise estimated, the covariance is that at the estimated noise plus a
    positive semi-definite term for the estimate's uncertainty (it vanishes when the
    noise is given)."""
    sim = hybridreg.simulate(seed=4, noise_deg=0.1, noise_mm=0.5, noise_on="ABC")
    estimated = _core_ml(sim, loss=_core.MlLoss.none)
    given = _core_ml(sim, loss=_core.MlLoss.none, noise_given=True, noise=list(estimated.noise))
    difference = np.asarray(estimated.covariance) - np.asarray(given.covariance)
    scale = np.sqrt(np.outer(np.diag(given.covariance), np.diag(given.covariance)))
    eigenvalues = np.linalg.eigvalsh(difference / scale)
    assert eigenvalues.min() > -1e-6
    # About 2 / nu of the covariance with nu ~ 10-60 residual degrees of freedom per component.
    assert 0.01 < np.trace(difference / scale) / 18.0 < 0.5


def test_exact_streams_keep_the_floor_so_a_keeps_its_noise():
    """Noise on A only: the locked readings of B and C repeat, and the chain residuals alone
    cannot tell A's noise from theirs. Without evidence B and C stay at the floor and A gets
    its noise, so that ML weights A as given noise would."""
    floored = 0
    seeds = range(20)
    for seed in seeds:
        sim = hybridreg.simulate(seed=seed, noise_deg=0.1, noise_mm=0.5)
        result = _core_ml(sim, loss=_core.MlLoss.none)
        a = result.noise[0]
        floored += all(
            n.rotation_deg <= FLOOR * a.rotation_deg and n.translation <= FLOOR * a.translation
            for n in result.noise[1:]
        )
        assert result.noise[0].rotation_deg == pytest.approx(0.1, rel=0.4)
    assert floored >= 18


def test_a_repeated_stream_with_real_noise_keeps_it():
    """Readings of C that repeat (a controller reporting its command) while its moving readings
    carry noise well above A's: C's noise is estimated from the chain residuals."""
    sim = hybridreg.simulate(20, 20, seed=2, noise_deg=0.1, noise_mm=0.5, noise_on="ABC")
    rng = np.random.default_rng(2)
    C = sim.C.copy()
    locked = np.flatnonzero(sim.fixed == "C")
    C[locked] = C[locked[0]]
    moving = np.flatnonzero(sim.fixed == "B")
    C[moving, :3, 3] += rng.normal(scale=2.0, size=(len(moving), 3))
    reg = hybridreg.solve(sim.A, sim.B, C, fixed=sim.fixed, loss=None)
    assert [reg.ml.noise[s].repeated for s in "ABC"] == [False, False, True]
    assert reg.ml.noise["C"].translation == pytest.approx(2.0, rel=0.4)


def test_a_large_problem_starts_from_a_subsample_and_reaches_the_same_fixed_point():
    # From 8000 measurements on, the first fit starts from a fit of 2000 of them (ml.cpp).
    sim = hybridreg.simulate(4000, 4000, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=5)
    reg = hybridreg.solve(sim.A, sim.B, sim.C, fixed=sim.fixed)
    assert "started from a fit of 2000 evenly spaced measurements" in reg.message
    from_truth = _testing.solve_ml(
        sim.A, sim.B, sim.C, "".join(sim.fixed), sim.X, sim.Y, sim.Z, _core.MlOptions()
    )
    covariance = np.asarray(reg.covariance)
    for k, (got, other) in enumerate(
        zip((reg.X, reg.Y, reg.Z), (from_truth.X, from_truth.Y, from_truth.Z))
    ):
        block = covariance[6 * k : 6 * k + 6, 6 * k : 6 * k + 6]
        e = tangent_error(got, np.asarray(other))
        # The same answer from either start, to a small fraction of its standard deviation.
        assert e @ np.linalg.solve(block, e) < 1e-2
    for value, dof in nees(reg.covariance, reg.X, reg.Y, reg.Z, sim.X, sim.Y, sim.Z).values():
        assert dof == 6 and value < 22.5  # chi-square(6)'s 99.9 % quantile
