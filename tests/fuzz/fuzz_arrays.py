"""Deep fuzzing of the array API: solve_dk, solve_pn, solve_ax_yb, analyze_solution, save.

Problems start from consistent data (A_i = Y B_i Z C_i X^-1 with lock groups) and are then
broken in the ways users break them: shapes, dtypes, NaN/inf, huge and tiny values,
near-rotations, duplicates, degenerate motions, wrong label strings.
"""

from __future__ import annotations

import os
import tempfile

import fuzzing
import hybridreg
import numpy as np
from hypothesis import given
from hypothesis import strategies as st

SPECIAL = [
    np.nan,
    np.inf,
    -np.inf,
    0.0,
    -0.0,
    1e300,
    -1e300,
    1e-300,
    5e-324,
    1e150,
    1.0 + 1e-7,
    1.0 + 1e-5,
    2.0,
    -1.0,
]
SCALES = [0.0, 1e-300, 1e-12, 1e-3, 1.0, 1e3, 1e12, 1e150, 1e300]
MOTIONS = ("general", "one_axis", "translation", "identical", "small")
LABEL_VALUES = ["A", "B", "C", "", " ", "a", "b", "c", "D", "AB", "x", "\0", "é", "None", "1"]


def _rotation(rng, kind: str, axis=None):
    if kind == "identical":
        return np.eye(3)
    if kind == "translation":
        return np.eye(3)
    if kind == "one_axis":
        axis = np.array([0.0, 0.0, 1.0]) if axis is None else axis
        angle = rng.uniform(-np.pi, np.pi)
    else:
        axis = rng.normal(size=3)
        angle = rng.uniform(-np.pi, np.pi) * (1e-6 if kind == "small" else 1.0)
    axis = axis / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _pose(rng, kind: str = "general", scale: float = 1e3):
    T = np.eye(4)
    T[:3, :3] = _rotation(rng, kind)
    T[:3, 3] = 0.0 if kind == "identical" else rng.uniform(-scale, scale, size=3)
    return T


@st.composite
def problems(draw):
    """(A, B, C, fixed) as arrays and labels, consistent or deliberately broken."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    scale = draw(st.sampled_from(SCALES))
    X, Y, Z = (_pose(rng, scale=scale) for _ in range(3))
    labels, Bs, Cs = [], [], []
    for lock in "BCA":
        count = draw(st.integers(0, 7 if lock != "A" else 3))
        motion = draw(st.sampled_from(MOTIONS))
        fixed_B, fixed_C = _pose(rng, scale=scale), _pose(rng, scale=scale)
        for _ in range(count):
            labels.append(lock)
            Bs.append(fixed_B if lock == "B" else _pose(rng, motion, scale))
            Cs.append(fixed_C if lock == "C" else _pose(rng, motion, scale))
            if lock == "A":  # the tool held still in the tracker: B Z C constant
                Cs[-1] = np.linalg.inv(Z) @ np.linalg.inv(Bs[-1]) @ Y @ fixed_B
    n = len(labels)
    B = np.array(Bs).reshape(n, 4, 4)
    C = np.array(Cs).reshape(n, 4, 4)
    A = np.einsum("ij,njk,kl,nlm,mo->nio", Y, B, Z, C, np.linalg.inv(X)) if n else B.copy()
    if n and draw(st.booleans()):  # noise, up to gross errors
        A[:, :3, 3] += rng.normal(size=(n, 3)) * scale * draw(st.sampled_from([1e-6, 1e-2, 1]))
    arrays = {"A": A, "B": B, "C": C}
    for _ in range(draw(st.integers(0, 3))):  # entry mutations
        key = draw(st.sampled_from("ABC"))
        if n:
            i, r, c = (draw(st.integers(0, m - 1)) for m in (n, 4, 4))
            value = draw(st.sampled_from(SPECIAL) | st.floats(allow_nan=True))
            with np.errstate(all="ignore"):
                arrays[key][i, r, c] = value * (
                    arrays[key][i, r, c] if draw(st.booleans()) else 1.0
                )
    if n and draw(st.booleans()):  # duplicate measurements
        k = draw(st.integers(0, n - 1))
        for key in "ABC":
            arrays[key] = np.concatenate([arrays[key], arrays[key][k : k + 1]])
        labels.append(labels[k])
    fixed = draw(st.sampled_from(["given", "none", "wrong", "short", "string", "odd"]))
    if fixed == "none":
        labels = None
    elif fixed == "wrong" and labels:
        labels[draw(st.integers(0, len(labels) - 1))] = draw(st.sampled_from(LABEL_VALUES))
    elif fixed == "short":
        labels = labels[:-1]
    elif fixed == "string":
        labels = "".join(labels)
    elif fixed == "odd":
        labels = draw(st.sampled_from([1, 2.5, b"AB", [None], [1, 2], np.array([[1]]), {}]))
    key = draw(st.sampled_from("ABC"))
    arrays[key] = draw(_reshaped(arrays[key]))
    return arrays["A"], arrays["B"], arrays["C"], labels


@st.composite
def _reshaped(draw, T):
    """The array as it is, or in another shape, dtype or container."""
    how = draw(st.sampled_from(["same"] * 6 + ["dtype", "shape", "list", "scalar", "transpose"]))
    if how == "dtype":
        dtype = draw(
            st.sampled_from(
                [
                    np.float32,
                    np.float16,
                    np.int64,
                    np.uint8,
                    bool,
                    np.complex128,
                    object,
                    str,
                    np.longdouble,
                ]
            )
        )
        with np.errstate(all="ignore"):
            return T.astype(dtype)
    if how == "shape":
        shape = draw(st.lists(st.integers(0, 5), max_size=4))
        return np.resize(T, shape) if T.size else np.zeros(shape)
    if how == "list":
        return T.tolist()
    if how == "scalar":
        return draw(st.sampled_from([None, 0, 1.0, "A", [], [[]], {}]))
    if how == "transpose":
        return np.swapaxes(T, -1, -2)
    return T


def _length(A) -> int:
    return len(A) if hasattr(A, "__len__") else 0


@given(problems())
def test_solve_dk(problem):
    A, B, C, fixed = problem
    with fuzzing.guarded(), fuzzing.refusal_allowed():
        fuzzing.check_registration(hybridreg.solve_dk(A, B, C, fixed=fixed), _length(A))


# At most 20 iterations: the default 100 let ML spend seconds on a diverging estimate at
# n = 8 (tests/test_fuzz_regressions.py), 10^4 times over the deadline on a loaded machine.
@given(
    problems(),
    st.sampled_from(["auto", "paper", (1.0, 0.001)]),
    st.sampled_from([None, "huber", "cauchy", "soft_l1"]),
    st.sampled_from([1, 5, 20]),
)
def test_solve_pn(problem, weighting, loss, max_iterations):
    A, B, C, fixed = problem
    with fuzzing.guarded(), fuzzing.refusal_allowed():
        reg = hybridreg.solve_pn(
            A, B, C, fixed=fixed, weighting=weighting, loss=loss, max_iterations=max_iterations
        )
        fuzzing.check_registration(reg, _length(A))


@given(problems(), st.sampled_from([None, "auto", "cauchy"]), st.sampled_from([1, 5, 20]))
def test_solve(problem, loss, max_iterations):
    A, B, C, fixed = problem
    with fuzzing.guarded(), fuzzing.refusal_allowed():
        reg = hybridreg.solve(A, B, C, fixed=fixed, loss=loss, max_iterations=max_iterations)
        fuzzing.check_registration(reg, _length(A))


@given(problems(), st.sampled_from(["auto", "li", "shah"]))
def test_solve_ax_yb(problem, method):
    A, B, _, _ = problem
    with fuzzing.guarded(), fuzzing.refusal_allowed():
        sol = hybridreg.solve_ax_yb(A, B, method=method)
        assert fuzzing.is_rigid(sol.X) and fuzzing.is_rigid(sol.Y)
        assert np.isfinite(sol.cost)


@given(problems(), st.integers(0, 2**32 - 1), st.sampled_from(SCALES))
def test_analyze_solution(problem, seed, scale):
    A, B, C, _ = problem
    rng = np.random.default_rng(seed)
    X, Y, Z = (_pose(rng, scale=scale) for _ in range(3))
    with fuzzing.guarded(), fuzzing.refusal_allowed():
        cov = np.asarray(hybridreg.analyze_solution(A, B, C, X, Y, Z).covariance)
        assert cov.shape == (18, 18)
        assert not np.any(np.isnan(cov)), "NaN covariance"  # inf: an undetermined direction


@given(problems(), st.sampled_from(["csv", "npz", "json"]))
def test_save_is_all_or_nothing(problem, kind):
    A, B, C, fixed = problem
    with tempfile.TemporaryDirectory() as folder, fuzzing.guarded():
        path = os.path.join(folder, f"data.{kind}")
        with fuzzing.refusal_allowed():
            hybridreg.save(path, A, B, C, fixed=fixed)
        if not os.path.exists(path):
            assert os.listdir(folder) == [], "a refused save left a file"
            return
        back = hybridreg.load(path)
        assert os.listdir(folder) == [f"data.{kind}"]
    for key, T in zip("ABC", (A, B, C)):
        T = np.asarray(T, dtype=float)
        got = getattr(back, key)
        # CSV stores quaternions: the rotation comes back orthonormalised.
        rotation_atol = 1e-5 if kind == "csv" else 0.0
        np.testing.assert_allclose(got[:, :3, :3], T[:, :3, :3], rtol=0, atol=rotation_atol)
        np.testing.assert_array_equal(got[:, :3, 3], T[:, :3, 3])
