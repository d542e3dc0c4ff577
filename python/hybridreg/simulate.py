"""Seeded simulation of hybrid-robot registration data.

Frames (see README): A_i = tracker_from_marker, X = marker_from_tool,
Y = tracker_from_base, B_i = base_from_flange, Z = flange_from_platform,
C_i = platform_from_tool, so that A_i X = Y B_i Z C_i. Lengths in mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Simulation:
    """Simulated measurements and the ground truth that generated them."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    fixed: np.ndarray  # 'C', 'B' or 'A' per measurement
    X: np.ndarray
    Y: np.ndarray
    Z: np.ndarray


def rotvec_to_matrix(v: np.ndarray) -> np.ndarray:
    """Rodrigues' formula for one rotation vector (radians) or a stack."""
    v = np.asarray(v, dtype=float)
    theta = np.linalg.norm(v, axis=-1)[..., None, None]
    K = np.zeros(v.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    K = K - np.swapaxes(K, -1, -2)
    with np.errstate(invalid="ignore", divide="ignore"):
        a = np.where(theta > 1e-12, np.sin(theta) / theta, 1.0)
        b = np.where(theta > 1e-12, (1.0 - np.cos(theta)) / theta**2, 0.5)
    return np.eye(3) + a * K + b * (K @ K)


def _pose(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def _random_rotation(rng, n=None, max_deg=180.0):
    """Rotations about uniformly random axes with angles uniform in [0, max_deg]."""
    shape = (3,) if n is None else (n, 3)
    axis = rng.normal(size=shape)
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    angle = np.deg2rad(rng.uniform(0.0, max_deg, size=shape[:-1] + (1,)))
    return rotvec_to_matrix(axis * angle)


def _perturb(rng, T, rot_deg, trans):
    """Absolute Gaussian noise: rotation vector ~ N(0, rot_deg^2) per axis."""
    if rot_deg == 0.0 and trans == 0.0:
        return T
    n = T.shape[0]
    dR = rotvec_to_matrix(rng.normal(scale=np.deg2rad(rot_deg), size=(n, 3)))
    out = T.copy()
    out[:, :3, :3] = T[:, :3, :3] @ dR
    out[:, :3, 3] += rng.normal(scale=trans, size=(n, 3))
    return out


def simulate(
    n_parallel_locked: int = 10,
    n_serial_locked: int = 10,
    n_tracker_locked: int = 0,
    *,
    parallel: str = "general",
    noise_deg: float = 0.0,
    noise_mm: float = 0.0,
    noise_on: str = "A",
    seed: int | None = None,
) -> Simulation:
    """Simulate a hybrid robot seen by a tracker 1-2 m away.

    The first ``n_parallel_locked`` measurements hold the parallel manipulator
    still (``fixed == 'C'``) while the serial robot moves; the next
    ``n_serial_locked`` hold the serial robot (``fixed == 'B'``) while the
    parallel manipulator moves, either in 6 DOF (``parallel="general"``) or in
    translation only like the paper's triglide (``"translational"``). The last
    ``n_tracker_locked`` hold the tool still in the tracker (``fixed == 'A'``):
    the parallel manipulator moves and the serial robot compensates.
    Noise is absolute and Gaussian, ``noise_deg`` per rotation axis and
    ``noise_mm`` per translation axis, on A only (``noise_on="A"``) or on
    A, B and C (``"ABC"``); the ground truth X, Y, Z is noise free.
    """
    if parallel not in ("general", "translational"):
        raise ValueError(f"parallel must be 'general' or 'translational', got {parallel!r}")
    if noise_on not in ("A", "ABC"):
        raise ValueError(f"noise_on must be 'A' or 'ABC', got {noise_on!r}")
    rng = np.random.default_rng(seed)
    # Ground truth: tracker 1-2 m from the robot base, small tool and adapter.
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    Y = _pose(_random_rotation(rng), direction * rng.uniform(1000.0, 2000.0))
    X = _pose(_random_rotation(rng), rng.uniform(-100.0, 100.0, size=3))
    Z = _pose(_random_rotation(rng), rng.uniform(-150.0, 150.0, size=3))

    n_c, n_b, n_a = n_parallel_locked, n_serial_locked, n_tracker_locked
    if min(n_c, n_b, n_a) < 0:
        raise ValueError("measurement counts must be >= 0")
    n = n_c + n_b + n_a
    if n == 0:
        raise ValueError("simulate needs at least one measurement")
    # Serial flange: rotations up to 75 degrees about varied axes around a
    # home orientation, positions in a 600 mm workspace.
    home = _random_rotation(rng)
    B = _pose(home @ _random_rotation(rng, n, 75.0),
              rng.uniform(-300.0, 300.0, size=(n, 3)) + [0.0, 0.0, 500.0])
    # Parallel platform: +-40 mm, rotations up to 25 degrees when general.
    if parallel == "general":
        RC = _random_rotation(rng, n, 25.0)
    else:
        RC = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    C = _pose(RC, rng.uniform(-40.0, 40.0, size=(n, 3)) + [0.0, 0.0, 80.0])
    C[:n_c] = C[0]  # parallel manipulator locked
    B[n_c:n_c + n_b] = B[n_c]  # serial robot locked
    fixed = np.array(["C"] * n_c + ["B"] * n_b + ["A"] * n_a)

    A = Y @ B @ Z @ C @ np.linalg.inv(X)
    if n_a:  # tool held still in the tracker: B = Y^-1 A0 X C^-1 Z^-1
        A[n_c + n_b:] = A[n_c + n_b]
        locked = slice(n_c + n_b, n)
        B[locked] = np.linalg.inv(Y) @ A[locked] @ X @ np.linalg.inv(C[locked]) @ np.linalg.inv(Z)
    A = _perturb(rng, A, noise_deg, noise_mm)
    if noise_on == "ABC":
        B = _perturb(rng, B, noise_deg, noise_mm)
        C = _perturb(rng, C, noise_deg, noise_mm)
    return Simulation(A, B, C, fixed, X, Y, Z)
