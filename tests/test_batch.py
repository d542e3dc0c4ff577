"""Batch solves on C++ threads equal the single solves, problem by problem."""

from __future__ import annotations

import dataclasses
import warnings

import hybridreg
import numpy as np
import pytest

# Small lock groups give few_measurements findings; the verdict is tested in test_verdict.py.
pytestmark = pytest.mark.filterwarnings("ignore::hybridreg.verdict.CautionWarning")

SEEDS = range(6)


def stack(sims):
    return tuple(np.stack([getattr(s, name) for s in sims]) for name in "ABC")


@pytest.fixture(scope="module")
def sims():
    return [hybridreg.simulate(10, 10, noise_percent=1.0, seed=s) for s in SEEDS]


def untimed(value):
    """The result with every wall time (fields named *time_s) set to 0, at every depth."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        changes = {
            f.name: 0.0 if f.name.endswith("time_s") else untimed(getattr(value, f.name))
            for f in dataclasses.fields(value)
        }
        return dataclasses.replace(value, **changes)
    if isinstance(value, dict):
        return {k: untimed(v) for k, v in value.items()}
    return value


def assert_same(batch, single):
    """Equal in every field but the timings (a result compares by value)."""
    assert untimed(batch) == untimed(single)


@pytest.mark.parametrize("num_threads", [1, 2, 3])
def test_dk_batch_equals_single_solves(sims, num_threads):
    A, B, C = stack(sims)
    batch = hybridreg.solve_dk_batch(A, B, C, fixed=sims[0].fixed, num_threads=num_threads)
    assert len(batch) == len(sims)
    for reg, sim in zip(batch, sims):
        assert_same(reg, hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed))


@pytest.mark.parametrize("weighting", ["auto", "paper"])
@pytest.mark.parametrize("num_threads", [None, 2])
def test_pn_batch_equals_single_solves(sims, weighting, num_threads):
    A, B, C = stack(sims)
    batch = hybridreg.solve_pn_batch(A, B, C, weighting=weighting, num_threads=num_threads)
    for reg, sim in zip(batch, sims):
        single = hybridreg.solve_pn(sim.A, sim.B, sim.C, weighting=weighting)
        assert_same(reg, single)
        assert reg.pn.start.kind == "dk"


def test_pn_batch_with_loss_and_detected_groups(sims):
    A, B, C = stack(sims[:3])
    batch = hybridreg.solve_batch(A, B, C, loss="cauchy", num_threads=2)
    for reg, sim in zip(batch, sims[:3]):
        assert_same(reg, hybridreg.solve(sim.A, sim.B, sim.C, loss="cauchy"))


def test_per_problem_labels(sims):
    A, B, C = stack(sims[:2])
    fixed = [sims[0].fixed, sims[1].fixed]
    batch = hybridreg.solve_dk_batch(A, B, C, fixed=fixed)
    assert_same(batch[1], hybridreg.solve_dk(sims[1].A, sims[1].B, sims[1].C, fixed=sims[1].fixed))


def test_batch_errors_name_the_problem(sims):
    A, B, C = stack(sims[:3])
    bad = A.copy()
    bad[2, 4, 3, 2] = 0.5
    with pytest.raises(ValueError, match=r"problem 2: A\[4\]: last row must be 0 0 0 1"):
        hybridreg.solve_dk_batch(bad, B, C)
    with pytest.raises(ValueError, match=r"expected A to have shape \(k, n, 4, 4\)"):
        hybridreg.solve_dk_batch(A[0], B, C)
    with pytest.raises(ValueError, match="num_threads must be None or a positive integer"):
        hybridreg.solve_pn_batch(A, B, C, num_threads=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ValueError, match="problem 0: D-K needs lock groups"):
            hybridreg.solve_pn_batch(A, B, C, fixed=[""] * 20)
