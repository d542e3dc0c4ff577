"""Poses of a timed stream at other times: SLERP for rotations, linear for translations.

A stream is interpolated only between two of its readings that are at most
``max_gap`` seconds apart, so a dropout (an occluded marker, a paused
controller) is never bridged by a made-up straight-line motion.
"""

from __future__ import annotations

from typing import Tuple

import numpy as np

from hybridreg.io.rotations import matrix_to_quaternion, quaternion_to_matrix

# Continuous logs stream at 50 Hz or more: two readings more than 0.1 s apart
# (five periods at 50 Hz) mean a dropout, across which no motion is known.
DEFAULT_MAX_GAP = 0.1


def _slerp(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Unit quaternions a fraction s of the way from q0 to q1 along the shorter arc."""
    dot = np.einsum("ij,ij->i", q0, q1)
    q1 = np.where(dot[:, None] < 0.0, -q1, q1)  # q and -q are one rotation
    dot = np.abs(dot).clip(max=1.0)
    angle = np.arccos(dot)
    sin = np.sin(angle)
    # Below ~1e-6 rad the arc is a straight line to double precision.
    small = sin < 1e-9
    safe = np.where(small, 1.0, sin)
    w0 = np.where(small, 1.0 - s, np.sin((1.0 - s) * angle) / safe)
    w1 = np.where(small, s, np.sin(s * angle) / safe)
    q = w0[:, None] * q0 + w1[:, None] * q1
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def interpolate(
    times: np.ndarray, poses: np.ndarray, at: np.ndarray, max_gap: float
) -> Tuple[np.ndarray, np.ndarray]:
    """The poses of a stream at the times ``at``, and which of them could be interpolated.

    Parameters
    ----------
    times : ndarray, shape (n,)
        The stream's timestamps, strictly increasing, seconds.
    poses : ndarray, shape (n, 4, 4)
        Its readings.
    at : ndarray, shape (m,)
        Where the poses are wanted, on the same clock.
    max_gap : float
        Longest interval between two readings that is interpolated, seconds.

    Returns
    -------
    poses : ndarray, shape (m, 4, 4)
        SLERP of the rotations and linear interpolation of the translations
        between the readings either side of each time; identity where
        ``valid`` is False.
    valid : ndarray of bool, shape (m,)
        Inside the stream's span and between readings at most ``max_gap``
        apart (a time equal to a reading's is always valid).
    """
    at = np.asarray(at, dtype=float)
    out = np.tile(np.eye(4), (at.size, 1, 1))
    if times.size < 2:  # one reading: known at its own time only
        valid = at == times[0]
        out[valid] = poses[0]
        return out, valid
    right = np.searchsorted(times, at).clip(1, times.size - 1)
    left = right - 1
    t0, t1 = times[left], times[right]
    valid = (at >= t0) & (at <= t1) & ((t1 - t0 <= max_gap) | (at == t0) | (at == t1))
    left, right, t0, t1 = left[valid], right[valid], t0[valid], t1[valid]
    s = (at[valid] - t0) / (t1 - t0)
    q = _slerp(
        matrix_to_quaternion(poses[left, :3, :3]), matrix_to_quaternion(poses[right, :3, :3]), s
    )
    out[valid, :3, :3] = quaternion_to_matrix(q)
    out[valid, :3, 3] = (1.0 - s)[:, None] * poses[left, :3, 3] + s[:, None] * poses[right, :3, 3]
    return out, valid


def angular_speed(
    times: np.ndarray, poses: np.ndarray, stride: int = 1
) -> Tuple[np.ndarray, np.ndarray]:
    """Mid-times of readings ``stride`` apart and the rotation speed between them, rad/s."""
    relative = np.einsum("nji,njk->nik", poses[:-stride, :3, :3], poses[stride:, :3, :3])
    cos = ((np.trace(relative, axis1=1, axis2=2) - 1.0) / 2.0).clip(-1.0, 1.0)
    dt = times[stride:] - times[:-stride]
    return 0.5 * (times[:-stride] + times[stride:]), np.arccos(cos) / dt
