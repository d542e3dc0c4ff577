"""Property-based hardening: any input either raises a clear ValueError or gives a
finite answer with an honest converged flag; solves from several threads equal
serial solves. D-K first, then PN and the uncertainty analysis."""

from __future__ import annotations

import re
import warnings
from concurrent.futures import ThreadPoolExecutor

import hybridreg
import numpy as np
import pytest
from hybridreg.io.rotations import rotvec_to_matrix
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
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
@given(
    i=st.integers(0, 19),
    r=st.integers(0, 3),
    c=st.integers(0, 3),
    value=st.sampled_from([np.nan, np.inf, -np.inf, 1e308, -1e308, 1e-308, 0.0, 7.0]),
    which=st.sampled_from("ABC"),
)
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
@given(
    dtype=st.sampled_from([np.float32, np.float64, np.int64, np.float16]),
    order=st.sampled_from(["C", "F"]),
)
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
        threaded = list(
            pool.map(lambda s: hybridreg.solve_dk(s.A, s.B, s.C, fixed=s.fixed).X, sims * 4)
        )
    for k, X in enumerate(threaded):
        assert np.array_equal(X, serial[k % len(sims)])


# --- PN and the uncertainty analysis ------------------------------------------

PN_SETTINGS = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
# A converged answer is a minimum: PN restarted from it lowers the objective
# by at most this fraction.
RESTART_SLACK = 1e-6


def _solver(options):
    """hybridreg.solve (ML) unless the options name a PN weighting other than "ml"."""
    if options.get("weighting", "ml") == "ml":
        options.pop("weighting", None)
        return hybridreg.solve
    return hybridreg.solve_pn


def pn_or_value_error(A, B, C, fixed=BASE.fixed, **options):
    """Run solve_pn; a ValueError must carry a message, a result must be finite
    and its converged flag honest."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hybridreg.HybridregWarning)
        try:
            reg = _solver(options)(A, B, C, fixed=fixed, **options)
        except ValueError as exc:
            assert str(exc), "a ValueError must say what is wrong"
            return None
        for T in (reg.X, reg.Y, reg.Z):
            assert np.isfinite(T).all()
            assert np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-9)
        assert np.isfinite(reg.cost) and isinstance(reg.converged, bool)
        assert np.isfinite(reg.covariance).all()
        for std in (reg.rotation_std_deg, reg.translation_std):
            assert not np.isnan(std).any() and (std >= 0.0).all()
        # A converged PN auto answer is a minimum of its weighted objective.
        if reg.converged and reg.pn is not None and reg.pn.gauge is None:
            again = hybridreg.solve_pn(
                A, B, C, init=reg, weighting=reg.weights, loss=options.get("loss")
            )
            assert again.pn.objective >= reg.pn.objective * (1.0 - RESTART_SLACK) - 1e-300
    return reg


@PN_SETTINGS
@given(shape=st.lists(st.integers(0, 6), min_size=0, max_size=4), which=st.sampled_from("ABC"))
def test_pn_random_shapes(shape, which):
    arrays = {"A": BASE.A, "B": BASE.B, "C": BASE.C}
    arrays[which] = np.zeros(shape)
    # Wrong shape, no measurements, or (shape (n, 4, 4) of zeros) a bad pose.
    message = rf"expected {which} to have shape|{which}: no measurements|{which}\[0\]: last row"
    with pytest.raises(ValueError, match=message):
        hybridreg.solve(arrays["A"], arrays["B"], arrays["C"], fixed=BASE.fixed)


@PN_SETTINGS
@given(
    i=st.integers(0, 19),
    r=st.integers(0, 3),
    c=st.integers(0, 3),
    value=st.sampled_from([np.nan, np.inf, -np.inf, 1e308, -1e308, 1e99, 1e-300, 0.0, 7.0]),
    which=st.sampled_from("ABC"),
)
def test_pn_single_entry_corruption(i, r, c, value, which):
    arrays = {"A": BASE.A.copy(), "B": BASE.B.copy(), "C": BASE.C.copy()}
    arrays[which][i, r, c] = value
    pn_or_value_error(arrays["A"], arrays["B"], arrays["C"])


@PN_SETTINGS
@given(
    i=st.integers(0, 19),
    which=st.sampled_from("ABC"),
    factor=st.sampled_from([0.5, 0.999, 1.0001, 2.0]),
    reflect=st.booleans(),
)
def test_pn_non_orthonormal_and_reflected_rotations(i, which, factor, reflect):
    arrays = {"A": BASE.A.copy(), "B": BASE.B.copy(), "C": BASE.C.copy()}
    if reflect:
        arrays[which][i, :3, 0] *= -1.0
        message = f"{which}[{i}]: rotation block has det -1 (a reflection)"
    else:
        arrays[which][i, :3, :3] *= factor
        message = f"{which}[{i}]: rotation block is not orthonormal"
    with pytest.raises(ValueError, match=re.escape(message)):
        hybridreg.solve(arrays["A"], arrays["B"], arrays["C"], fixed=BASE.fixed)


@pytest.fixture(scope="module")
def pn_base():
    return hybridreg.solve(BASE.A, BASE.B, BASE.C, fixed=BASE.fixed)


@PN_SETTINGS
@given(layout=st.sampled_from(["F", "strided", "list"]), which=st.sampled_from("ABC"))
def test_pn_layouts_give_the_float64_answer(layout, which, pn_base):
    arrays = {"A": BASE.A, "B": BASE.B, "C": BASE.C}
    if layout == "F":
        arrays[which] = np.asfortranarray(arrays[which])
    elif layout == "strided":
        big = np.zeros((20, 4, 8))
        big[:, :, ::2] = arrays[which]
        arrays[which] = big[:, :, ::2]
    else:
        arrays[which] = arrays[which].tolist()
    reg = hybridreg.solve(arrays["A"], arrays["B"], arrays["C"], fixed=list(BASE.fixed))
    np.testing.assert_array_equal(reg.X, pn_base.X)
    np.testing.assert_array_equal(reg.covariance, pn_base.covariance)


@PN_SETTINGS
@given(
    dtype=st.sampled_from([np.float32, np.int64, np.int32, np.float16]),
    which=st.sampled_from("ABC"),
)
def test_pn_dtypes(dtype, which):
    arrays = {"A": BASE.A, "B": BASE.B, "C": BASE.C}
    arrays[which] = np.asarray(arrays[which], dtype=dtype)
    reg = pn_or_value_error(arrays["A"], arrays["B"], arrays["C"])
    if dtype == np.float32:  # rotations orthonormal to ~1e-7 < 1e-6: accepted
        assert reg is not None


@PN_SETTINGS
@given(copies=st.integers(1, 20), start=st.integers(0, 19))
def test_pn_duplicated_measurements(copies, start):
    idx = np.concatenate([np.arange(20), np.full(copies, start)])
    reg = pn_or_value_error(BASE.A[idx], BASE.B[idx], BASE.C[idx], fixed=BASE.fixed[idx])
    assert reg is not None and reg.observability.rank_deficiency == 0


@PN_SETTINGS
@given(scale=st.sampled_from([1e-9, 1e-3, 1e3, 1e9]))
def test_pn_units_scale_the_answer(scale):
    """PN with auto weighting is unit-free: translations and their error bars
    scale, rotations stay (to the reweighting tolerance)."""
    A, B, C = BASE.A.copy(), BASE.B.copy(), BASE.C.copy()
    for T in (A, B, C):
        T[:, :3, 3] *= scale
    reg = pn_or_value_error(A, B, C, weighting="auto")
    pn_base = hybridreg.solve_pn(BASE.A, BASE.B, BASE.C, fixed=BASE.fixed, weighting="auto")
    for got, want in ((reg.X, pn_base.X), (reg.Y, pn_base.Y), (reg.Z, pn_base.Z)):
        np.testing.assert_allclose(got[:3, :3], want[:3, :3], atol=1e-6)
        np.testing.assert_allclose(got[:3, 3], want[:3, 3] * scale, atol=1e-3 * scale)
    np.testing.assert_allclose(reg.translation_std, pn_base.translation_std * scale, rtol=1e-2)


@PN_SETTINGS
@given(
    max_iterations=st.integers(1, 4),
    weighting=st.sampled_from(["auto", "paper"]),
    seed=st.integers(0, 3),
)
def test_pn_iteration_cap_is_reported(max_iterations, weighting, seed):
    """From a start far off, a capped solve says it did not converge."""
    rng = np.random.default_rng(seed)
    start = []
    for T in (BASE.X, BASE.Y, BASE.Z):
        S = T.copy()
        S[:3, :3] = S[:3, :3] @ rotvec_to_matrix(rng.normal(scale=0.3, size=3))
        S[:3, 3] += rng.normal(scale=50.0, size=3)
        start.append(S)
    reg = pn_or_value_error(
        BASE.A,
        BASE.B,
        BASE.C,
        init=tuple(start),
        max_iterations=max_iterations,
        weighting=weighting,
    )
    if "Maximum number of iterations" in reg.message:
        assert not reg.converged


@PN_SETTINGS
@given(
    which=st.sampled_from("XYZ"),
    value=st.sampled_from([np.nan, np.inf, 1e300, 2.0]),
    r=st.integers(0, 3),
    c=st.integers(0, 3),
)
def test_analyze_solution_rejects_bad_poses(which, value, r, c):
    poses = {"X": BASE.X.copy(), "Y": BASE.Y.copy(), "Z": BASE.Z.copy()}
    poses[which][r, c] = value
    try:
        u = hybridreg.analyze_solution(BASE.A, BASE.B, BASE.C, poses["X"], poses["Y"], poses["Z"])
    except ValueError as exc:
        assert str(exc).startswith(which) or f"expected {which}" in str(exc)
    else:
        assert np.isfinite(u.covariance).all()


# warnings.catch_warnings is not thread-safe: filter once, for the whole test.
@pytest.mark.filterwarnings("ignore::hybridreg.GaugeWarning")
def test_pn_threads_give_serial_results():
    sims = [
        hybridreg.simulate(seed=s, noise_deg=0.1, noise_mm=0.5, noise_on="ABC") for s in range(6)
    ]
    sims.append(hybridreg.simulate(seed=7, noise_deg=0.1, noise_mm=0.5, parallel="translational"))

    def run(k):
        s = sims[k % len(sims)]
        if k % 3 == 2:
            reg = hybridreg.solve(
                s.A, s.B, s.C, init="multistart", seed=k % len(sims), multistart=10
            )
        elif k % 3 == 1:
            reg = hybridreg.solve_pn(s.A, s.B, s.C, fixed=s.fixed, weighting="auto", loss="huber")
        else:
            reg = hybridreg.solve(s.A, s.B, s.C, fixed=s.fixed)
        return reg.X, reg.Y, reg.Z, reg.covariance

    count = 3 * len(sims)
    serial = [run(k) for k in range(count)]
    with ThreadPoolExecutor(max_workers=4) as pool:
        threaded = list(pool.map(run, list(range(count)) * 2))
    for k, result in enumerate(threaded):
        for got, want in zip(result, serial[k % count]):
            assert np.array_equal(got, want)
