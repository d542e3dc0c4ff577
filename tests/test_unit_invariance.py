"""The defaults do not depend on the length unit: data in metres give the answer for the
same data in mm times 1e-3 (D-K's Li vs Shah choice and Z1/Z2 choice, PN's weights, ML's
noise estimates are all dimensionless)."""

from __future__ import annotations

import warnings

import hybridreg
import numpy as np
import pytest
import reference
from scipy.spatial.transform import Rotation

MAX_ROTATION_DEG = 1e-6
MAX_TRANSLATION_RELATIVE = 1e-6
NOISES = [
    dict(noise_deg=0.1, noise_mm=0.5, noise_on="ABC"),
    dict(noise_percent=1.0),
    dict(noise_deg=0.5, noise_mm=2.0),
]


def _in_metres(*poses):
    out = [T.copy() for T in poses]
    for T in out:
        T[:, :3, 3] *= 1e-3
    return out


def _assert_same(mm, m):
    for a, b in zip(mm, m):
        angle = np.degrees(Rotation.from_matrix(a[:3, :3].T @ b[:3, :3]).magnitude())
        assert angle < MAX_ROTATION_DEG
        scaled = a[:3, 3] * 1e-3
        assert np.linalg.norm(scaled - b[:3, 3]) <= MAX_TRANSLATION_RELATIVE * np.linalg.norm(
            scaled
        )


def _pn_auto(A, B, C, fixed):
    return hybridreg.solve_pn(A, B, C, fixed=fixed, weighting="auto")


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("noise", NOISES)
def test_default_solvers_are_unit_invariant(seed, noise):
    """solve_dk, solve (ML, noise estimated, loss auto) with every default, and PN auto."""
    sim = hybridreg.simulate(seed=seed, **noise)
    metres = _in_metres(sim.A, sim.B, sim.C)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for solve in (hybridreg.solve_dk, hybridreg.solve, _pn_auto):
            mm = solve(sim.A, sim.B, sim.C, fixed=sim.fixed)
            m = solve(*metres, fixed=sim.fixed)
            _assert_same((mm.X, mm.Y, mm.Z), (m.X, m.Y, m.Z))


@pytest.mark.parametrize("seed", range(4))
def test_reference_ax_yb_auto_is_unit_invariant(seed):
    sim = hybridreg.simulate(seed=seed, noise_percent=1.0)
    c = sim.fixed == "C"
    mm = reference.solve_ax_yb(sim.A[c], sim.B[c])
    A_m, B_m = _in_metres(sim.A[c], sim.B[c])
    m = reference.solve_ax_yb(A_m, B_m)
    assert mm.method == m.method
    _assert_same((mm.X, mm.Y), (m.X, m.Y))
