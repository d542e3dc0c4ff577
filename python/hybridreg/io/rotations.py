"""Rotation and quaternion helpers (quaternions are (w, x, y, z)); the core computes each."""

from __future__ import annotations

from typing import Tuple

import numpy as np

from hybridreg import _core


def matrix_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix or a stack."""
    R = np.asarray(R, dtype=float)
    return _core.matrix_to_quaternion(R.reshape(-1, 3, 3)).reshape(R.shape[:-2] + (4,))


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z) or a stack."""
    q = np.asarray(q, dtype=float)
    return _core.quaternion_to_matrix(q.reshape(-1, 4)).reshape(q.shape[:-1] + (3, 3))


def pose_to_translation_quaternion(T: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Translation and quaternion (w, x, y, z), w >= 0, of a 4x4 pose."""
    T = np.asarray(T, dtype=float)
    return T[..., :3, 3].copy(), matrix_to_quaternion(T[..., :3, :3])


def rotvec_to_matrix(v: np.ndarray) -> np.ndarray:
    """Rodrigues' formula for one rotation vector (radians) or a stack."""
    v = np.asarray(v, dtype=float)
    return _core.rotation_vector_to_matrix(v.reshape(-1, 3)).reshape(v.shape[:-1] + (3, 3))


def matrix_to_angle_axis(R: np.ndarray):
    """Angle in [0, pi] (radians) and unit axis of a stack of rotations.

    Accurate over the whole range: near pi the axis comes from the symmetric
    part of R, elsewhere from the skew part. For angles below 1e-12 the axis
    is undefined and returned as (1, 0, 0).
    """
    R = np.asarray(R, dtype=float)
    angle, axis = _core.matrix_to_angle_axis(R.reshape(-1, 3, 3))
    return angle.reshape(R.shape[:-2]), axis.reshape(R.shape[:-2] + (3,))


def rotation_angles_deg(R0: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Geodesic angles in degrees between R0 and each of R (one of them may be a
    single rotation), accurate near 0."""
    R0, R = np.asarray(R0, dtype=float), np.asarray(R, dtype=float)
    shape = np.broadcast_shapes(R0.shape[:-2], R.shape[:-2])
    return _core.rotation_angles_deg(R0.reshape(-1, 3, 3), R.reshape(-1, 3, 3)).reshape(shape)


def _axis_rotation(axis: str, angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros(angle.shape + (3, 3))
    i = "xyz".index(axis)
    j, k = (i + 1) % 3, (i + 2) % 3
    R[..., i, i] = 1.0
    R[..., j, j], R[..., j, k], R[..., k, j], R[..., k, k] = c, -s, s, c
    return R


def check_euler(sequence: str) -> str:
    """The Euler sequence if valid: 3 of x, y, z (extrinsic) or X, Y, Z (intrinsic)."""
    ok = (
        isinstance(sequence, str)
        and len(sequence) == 3
        and (set(sequence) <= set("xyz") or set(sequence) <= set("XYZ"))
        and sequence[0].lower() != sequence[1].lower() != sequence[2].lower()
    )
    if not ok:
        raise ValueError(
            "euler must be 3 axes, all lower case (extrinsic, e.g. 'xyz') or all "
            f"upper case (intrinsic, e.g. 'ZYX'), no axis twice in a row; got "
            f"{sequence!r}"
        )
    return sequence


def euler_to_matrix(angles: np.ndarray, sequence: str) -> np.ndarray:
    """Rotation matrices of Euler angles (radians, shape (n, 3)), SciPy's convention."""
    parts = [_axis_rotation(a.lower(), angles[:, k]) for k, a in enumerate(sequence)]
    if sequence.islower():  # extrinsic: each turn about the fixed axes, left-multiplied
        return parts[2] @ parts[1] @ parts[0]
    return parts[0] @ parts[1] @ parts[2]
