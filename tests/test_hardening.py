"""Property-based hardening: any input either raises a clear ValueError or gives a
finite answer; solves from several threads equal serial solves."""

from __future__ import annotations

import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hybridreg

SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
BASE = hybridreg.simulate(seed=5, noise_deg=0.05, noise_mm=0.2)


def solve_or_value_error(A, B, C, fixed=BASE.fixed, **options):
    """Run solve_dk; a ValueError must carry a message, a result must be finite."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hybridreg.HybridregWarning)
        try:
            reg = hybridreg.solve_dk(A, B, C, fixed=fixed, **options)
        except ValueError as exc:
            assert str(exc), "a ValueError must say what is wrong"
            return None
    for T in (reg.X, reg.Y, reg.Z):
        assert np.isfinite(T).all()
        assert np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-9)
    assert np.isfinite(reg.cost)
    return reg


@SETTINGS
@given(shape=st.lists(st.integers(0, 6), min_size=0, max_size=4))
def test_random_shapes(shape):
    data = np.zeros(shape)
    with pytest.raises(ValueError):
        hybridreg.solve_dk(data, BASE.B, BASE.C, fixed=BASE.fixed)


@SETTINGS
@given(i=st.integers(0, 19), r=st.integers(0, 3), c=st.integers(0, 3),
       value=st.sampled_from([np.nan, np.inf, -np.inf, 1e308, -1e308, 1e-308, 0.0, 7.0]),
       which=st.sampled_from("ABC"))
def test_single_entry_corruption(i, r, c, value, which):
    arrays = {"A": BASE.A.copy(), "B": BASE.B.copy(), "C": BASE.C.copy()}
    arrays[which][i, r, c] = value
    solve_or_value_error(arrays["A"], arrays["B"], arrays["C"])


@SETTINGS
@given(scale=st.sampled_from([1e-9, 1e-3, 1.0, 1e3, 1e6, 1e9]))
def test_units_scale_the_answer(scale):
    """Changing the length unit scales the translations and nothing else.

    (Shah's rotation-first path; Li's eq. (6) adds rotation entries to lengths,
    so its answer depends on the unit, as in the paper.)"""
    A, B, C = BASE.A.copy(), BASE.B.copy(), BASE.C.copy()
    for T in (A, B, C):
        T[:, :3, 3] *= scale
    reg = solve_or_value_error(A, B, C, method="shah")
    ref = hybridreg.solve_dk(BASE.A, BASE.B, BASE.C, fixed=BASE.fixed, method="shah")
    for got, want in ((reg.X, ref.X), (reg.Y, ref.Y), (reg.Z, ref.Z)):
        np.testing.assert_allclose(got[:3, :3], want[:3, :3], atol=1e-7)
        np.testing.assert_allclose(got[:3, 3], want[:3, 3] * scale, atol=1e-7 * scale, rtol=1e-6)


@SETTINGS
@given(dtype=st.sampled_from([np.float32, np.float64, np.int64, np.float16]),
       order=st.sampled_from(["C", "F"]))
def test_dtypes_and_layouts(dtype, order):
    A = np.asarray(BASE.A, dtype=dtype, order=order)
    solve_or_value_error(A, BASE.B, BASE.C)


@SETTINGS
@given(copies=st.integers(1, 20), start=st.integers(0, 19))
def test_duplicated_measurements(copies, start):
    """Repeating one reading many times adds no information but must not break."""
    idx = np.concatenate([np.arange(20), np.full(copies, start)])
    solve_or_value_error(BASE.A[idx], BASE.B[idx], BASE.C[idx], fixed=BASE.fixed[idx])


@SETTINGS
@given(n=st.integers(3, 4))
def test_all_identical_readings_are_refused(n):
    A = np.repeat(BASE.A[:1], 2 * n, axis=0)
    B = np.repeat(BASE.B[:1], 2 * n, axis=0)
    C = np.repeat(BASE.C[:1], 2 * n, axis=0)
    with pytest.raises(ValueError):
        hybridreg.solve_dk(A, B, C, fixed=["C"] * n + ["B"] * n)


def test_threads_give_serial_results():
    sims = [hybridreg.simulate(seed=s, noise_deg=0.1, noise_mm=0.5) for s in range(16)]
    serial = [hybridreg.solve_dk(s.A, s.B, s.C, fixed=s.fixed).X for s in sims]
    with ThreadPoolExecutor(max_workers=4) as pool:
        threaded = list(pool.map(lambda s: hybridreg.solve_dk(s.A, s.B, s.C, fixed=s.fixed).X,
                                 sims * 4))
    for k, X in enumerate(threaded):
        assert np.array_equal(X, serial[k % len(sims)])
