"""The identities the solvers rely on, checked numerically (README, Conventions)."""

from __future__ import annotations

import hybridreg
import numpy as np
import pytest
import reference

IDENTITY_TOL = 1e-12
SEEDS = range(5)


def vec(M: np.ndarray) -> np.ndarray:
    """The paper's Vec: row-major, [r1 r2 ... r9]."""
    return M.reshape(-1)


@pytest.mark.parametrize("seed", SEEDS)
def test_row_major_vec_of_a_product(seed):
    rng = np.random.default_rng(seed)
    M, N, P = rng.normal(size=(3, 3, 3))
    assert np.allclose(vec(M @ N @ P), np.kron(M, P.T) @ vec(N), atol=IDENTITY_TOL)
    # The textbook column-major form swaps the factors; it is wrong for this vec.
    vec_col = lambda T: T.reshape(-1, order="F")  # noqa: E731
    assert np.allclose(vec_col(M @ N @ P), np.kron(P.T, M) @ vec_col(N), atol=IDENTITY_TOL)
    assert not np.allclose(vec(M @ N @ P), np.kron(P.T, M) @ vec(N), atol=1e-3)


@pytest.mark.parametrize("seed", SEEDS)
def test_simulation_closes_the_chain(seed):
    sim = hybridreg.simulate(seed=seed, n_tracker_locked=5)
    closure = sim.A @ sim.X - sim.Y @ sim.B @ sim.Z @ sim.C
    assert np.abs(closure).max() < 1e-9
    assert set(sim.fixed) == {"A", "B", "C"}
    for kind, stream in (("C", sim.C), ("B", sim.B), ("A", sim.A)):
        locked = stream[sim.fixed == kind]
        assert np.abs(locked - locked[0]).max() < 1e-9


@pytest.mark.parametrize("seed", SEEDS)
def test_equation_6_holds_for_the_true_solution(seed):
    """Eq. (6) in row-major vec is satisfied by the true X_t, Y of the 'C' group."""
    sim = hybridreg.simulate(seed=seed)
    C0 = sim.C[0]
    Xt = sim.X @ np.linalg.inv(C0) @ np.linalg.inv(sim.Z)  # X_t = X C^-1 Z^-1
    unknowns = np.concatenate([vec(Xt[:3, :3]), vec(sim.Y[:3, :3]), Xt[:3, 3], sim.Y[:3, 3]])
    I3 = np.eye(3)
    for A, B in zip(sim.A[sim.fixed == "C"], sim.B[sim.fixed == "C"]):
        J = np.block(
            [
                [np.kron(A[:3, :3], I3), -np.kron(I3, B[:3, :3].T), np.zeros((9, 6))],
                [np.zeros((3, 9)), np.kron(I3, B[None, :3, 3]), -A[:3, :3], I3],
            ]
        )
        rhs = np.concatenate([np.zeros(9), A[:3, 3]])
        assert np.allclose(J @ unknowns, rhs, atol=1e-9)


@pytest.mark.parametrize("seed", SEEDS)
def test_kronecker_sum_maps_rx_to_ry(seed):
    """Shah: K = sum R_A kron R_B satisfies K vec(R_X) = n vec(R_Y) (row-major)."""
    sim = hybridreg.simulate(seed=seed)
    Xt = sim.X @ np.linalg.inv(sim.C[0]) @ np.linalg.inv(sim.Z)
    RA, RB = sim.A[sim.fixed == "C", :3, :3], sim.B[sim.fixed == "C", :3, :3]
    K = sum(np.kron(a, b) for a, b in zip(RA, RB))
    assert np.allclose(K @ vec(Xt[:3, :3]), len(RA) * vec(sim.Y[:3, :3]), atol=1e-9)
    # And the leading singular value is n, so the rotation is the top singular pair.
    assert np.linalg.svd(K, compute_uv=False)[0] == pytest.approx(len(RA), rel=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_degraded_equations(seed):
    """Each lock reduces A X = Y B Z C to AX=YB with the stated unknowns."""
    sim = hybridreg.simulate(seed=seed, n_tracker_locked=5)
    inv = np.linalg.inv
    c, b, a = (sim.fixed == k for k in "CBA")
    Xt = sim.X @ inv(sim.C[c][0]) @ inv(sim.Z)
    assert np.allclose(sim.A[c] @ Xt, sim.Y @ sim.B[c], atol=1e-9)
    Yt = sim.Y @ sim.B[b][0] @ sim.Z
    assert np.allclose(sim.A[b] @ sim.X, Yt @ sim.C[b], atol=1e-9)
    W = inv(sim.Y) @ sim.A[a][0] @ sim.X
    assert np.allclose(inv(sim.B[a]) @ W, sim.Z @ sim.C[a], atol=1e-9)


def test_translational_gauge_fits_equally():
    """With R_C = I, X Trans(g) and Z Trans(g) fit every measurement exactly."""
    sim = hybridreg.simulate(seed=1, parallel="translational")
    shift = np.eye(4)
    shift[:3, 3] = [30.0, -20.0, 50.0]
    closure = sim.A @ sim.X @ shift - sim.Y @ sim.B @ sim.Z @ shift @ sim.C
    assert np.abs(closure).max() < 1e-9


def test_projection_is_a_rotation_with_det_plus_one():
    rng = np.random.default_rng(0)
    for _ in range(20):
        R = reference.project_to_rotation(rng.normal(size=(3, 3)))
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
