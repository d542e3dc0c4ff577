"""Every input error is a ValueError naming the argument, the measurement and the fault."""

from __future__ import annotations

import re

import hybridreg
import numpy as np
import pytest
from hybridreg import _core

# These tests are about the numbers; the verdict's findings (few measurements, outliers,
# the multistart start) are tested in test_verdict.py.
pytestmark = pytest.mark.filterwarnings("ignore::hybridreg.verdict.CautionWarning")


@pytest.fixture
def sim():
    return hybridreg.simulate(seed=0)


def solve_with(sim, **changes):
    args = {"A": sim.A.copy(), "B": sim.B.copy(), "C": sim.C.copy(), "fixed": sim.fixed}
    args.update(changes)
    return hybridreg.solve_dk(args.pop("A"), args.pop("B"), args.pop("C"), **args)


def test_wrong_shape(sim):
    with pytest.raises(
        ValueError, match=re.escape("expected B to have shape (n, 4, 4), got (20, 3, 4)")
    ):
        solve_with(sim, B=sim.B[:, :3, :])


def test_not_numeric(sim):
    with pytest.raises(ValueError, match="C: cannot convert to a float array"):
        solve_with(sim, C=[["a"] * 4] * 4)


def test_mismatched_counts(sim):
    with pytest.raises(ValueError, match="same number of measurements, got 20, 20, 19"):
        solve_with(sim, C=sim.C[:-1])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite(sim, bad):
    A = sim.A.copy()
    A[7, 1, 2] = bad
    with pytest.raises(ValueError, match=r"A\[7\]: entries must be finite"):
        solve_with(sim, A=A)


def test_last_row(sim):
    B = sim.B.copy()
    B[4, 3, 2] = 0.5
    with pytest.raises(ValueError, match=r"B\[4\]: last row must be 0 0 0 1, got 0 0 0.5 1"):
        solve_with(sim, B=B)


def test_not_orthonormal(sim):
    C = sim.C.copy()
    C[3, :3, :3] *= 1.01
    with pytest.raises(
        ValueError,
        match=r"C\[3\]: rotation block is not orthonormal \(max \|R\^T R - I\| = 0.0201 > 1e-06\)",
    ):
        solve_with(sim, C=C)


def test_reflection(sim):
    A = sim.A.copy()
    A[11, :3, 0] *= -1.0
    with pytest.raises(ValueError, match=r"A\[11\]: rotation block has det -1 \(a reflection\)"):
        solve_with(sim, A=A)


def test_bad_label(sim):
    fixed = list(sim.fixed)
    fixed[5] = "X"
    with pytest.raises(ValueError, match=r"fixed\[5\]: expected 'A', 'B', 'C' or '', got 'X'"):
        solve_with(sim, fixed=fixed)


def test_label_count(sim):
    with pytest.raises(ValueError, match="fixed: expected 20 labels"):
        solve_with(sim, fixed=sim.fixed[:10])


def test_small_group(sim):
    fixed = np.array(sim.fixed)
    fixed[2:10] = ""
    with pytest.raises(
        ValueError,
        match=r"group 'C' \(measurements 0-1\) has 2 measurements; "
        r"each lock group needs at least 3",
    ):
        solve_with(sim, fixed=fixed)


def test_single_group(sim):
    fixed = np.where(sim.fixed == "B", "", sim.fixed)
    with pytest.raises(ValueError, match="D-K needs lock groups of two different kinds .* got 'C'"):
        solve_with(sim, fixed=fixed)


def test_rotations_about_one_axis():
    """The serial robot turns one joint only while the parallel part is locked."""
    sim = hybridreg.simulate(seed=1)
    B = sim.B.copy()
    c = np.flatnonzero(sim.fixed == "C")
    axis = np.array([0.0, 0.6, 0.8])
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    for k, i in enumerate(c):
        theta = 0.3 * k
        B[i, :3, :3] = B[c[0], :3, :3] @ (
            np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K
        )
    A = sim.Y @ B @ sim.Z @ sim.C @ np.linalg.inv(sim.X)
    with pytest.raises(
        ValueError, match=r"group 'C' \(measurements 0-9\): all relative rotations share one axis"
    ):
        hybridreg.solve_dk(A, B, sim.C, fixed=sim.fixed)


def test_every_group_translating_is_refused():
    sim = hybridreg.simulate(0, 10, 10, parallel="translational", seed=0)
    with pytest.raises(ValueError, match="every lock group moves in pure translation"):
        hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed)


@pytest.mark.parametrize(
    "name,value,message",
    [
        ("method", "svd", "method must be one of 'auto', 'li', 'shah', got 'svd'"),
        ("translation", "keep", "translation must be one of 'resolve', 'paper', got 'keep'"),
    ],
)
def test_bad_options(sim, name, value, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        solve_with(sim, **{name: value})


def test_ax_yb_needs_three_measurements(sim):
    with pytest.raises(ValueError, match="AX=YB needs at least 3 measurements, got 2"):
        hybridreg.solve_ax_yb(sim.A[:2], sim.B[:2])


def test_accepts_float32_lists_and_non_contiguous(sim):
    """Anything numpy converts is accepted; the answer is the float64 one."""
    reference_reg = hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed)
    big = np.zeros((20, 4, 8))
    big[:, :, ::2] = sim.C
    reg = hybridreg.solve_dk(sim.A.tolist(), sim.B, big[:, :, ::2], fixed=list(sim.fixed))
    np.testing.assert_allclose(reg.X, reference_reg.X, atol=1e-12)


def test_input_is_not_modified(sim):
    A = sim.A.copy()
    hybridreg.solve_dk(A, sim.B, sim.C, fixed=sim.fixed)
    assert np.array_equal(A, sim.A)


def test_detection_labels_lock_groups():
    sim = hybridreg.simulate(6, 7, 5, seed=3)
    reg = hybridreg.solve_dk(sim.A, sim.B, sim.C)
    assert list(reg.fixed) == list(sim.fixed)


def test_format_indices():
    assert _core.format_indices([0, 1, 2, 5, 9, 10]) == "0-2, 5, 9-10"
