"""Still segments of continuous logs: where every device stands still at once.

A stop-and-go run logged continuously holds each station for a while; the
readings of a station, averaged, make one measurement far less noisy than
any single reading, and the readings taken while moving (where clock offsets
and interpolation errors bite) are left out.

A reading is still when the mean pose of the readings in the half-window
before it and the mean of those after it agree within what the stream's
noise explains (plus a small floor, for streams without noise such as robot
encoders). The noise is estimated from second differences of consecutive
readings, which smooth motion leaves near zero, so it is found on moving and
still logs alike.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Tuple

import numpy as np

from hybridreg.io.rotations import matrix_to_quaternion

HALF_WINDOW_S = 0.25  # each side of a reading: 0.5 s of readings judge it
MIN_STILL_S = 0.5  # shorter still intervals are not stations
NOISE_FACTOR = 5.0  # a mean difference beyond 5 sigma of noise is motion
ROTATION_FLOOR = 1e-4  # rotation-matrix entries (~0.006 deg): encoders' rounding
TRANSLATION_FLOOR = 1e-5  # of the stream's range of positions


def _components(poses: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    return poses[:, :3, :3].reshape(-1, 9), poses[:, :3, 3]


def _noise(values: np.ndarray) -> float:
    """Per-component noise from the second differences (MAD, robust to motion onsets)."""
    if values.shape[0] < 3:
        return 0.0
    second = values[1:-1] - 0.5 * (values[:-2] + values[2:])
    return float(1.4826 * np.median(np.abs(second)) / np.sqrt(1.5))


def _window_means(times: np.ndarray, values: np.ndarray, half: float):
    """Mean of the readings in [t - half, t) and in (t, t + half] around each reading."""
    total = np.vstack([np.zeros(values.shape[1]), np.cumsum(values, axis=0)])
    lo = np.searchsorted(times, times - half, side="left")
    hi = np.searchsorted(times, times + half, side="right")
    idx = np.arange(times.size)
    n_before, n_after = idx - lo, hi - idx - 1
    with np.errstate(invalid="ignore", divide="ignore"):
        before = (total[idx] - total[lo]) / n_before[:, None]
        after = (total[hi] - total[idx + 1]) / n_after[:, None]
    return before, after, n_before, n_after


def still_mask(times: np.ndarray, poses: np.ndarray, half: float = HALF_WINDOW_S) -> np.ndarray:
    """Which readings of one stream are taken while it stands still."""
    rotation, translation = _components(poses)
    span = float(np.ptp(translation, axis=0).max()) if times.size else 0.0
    still = np.ones(times.size, dtype=bool)
    for values, floor in ((rotation, ROTATION_FLOOR), (translation, TRANSLATION_FLOOR * span)):
        before, after, n_before, n_after = _window_means(times, values, half)
        with np.errstate(divide="ignore", invalid="ignore"):  # empty windows: not still
            noise = NOISE_FACTOR * _noise(values) * np.sqrt(1.0 / n_before + 1.0 / n_after)
            moved = np.abs(after - before).max(axis=1)
            still &= (n_before > 0) & (n_after > 0) & (moved <= noise + floor)
    return still


def _runs(times: np.ndarray, still: np.ndarray, max_gap: float) -> List[Tuple[float, float]]:
    """Time intervals of consecutive still readings with no gap above max_gap."""
    joined = still[:-1] & still[1:] & (np.diff(times) <= max_gap)  # i and i + 1 in one run
    starts = np.flatnonzero(still & ~np.r_[False, joined])
    ends = np.flatnonzero(still & ~np.r_[joined, False])
    return list(zip(times[starts].tolist(), times[ends].tolist()))


def _intersect(a: List[Tuple[float, float]], b: List[Tuple[float, float]]):
    out, i, j = [], 0, 0
    while i < len(a) and j < len(b):
        lo, hi = max(a[i][0], b[j][0]), min(a[i][1], b[j][1])
        if lo < hi:
            out.append((lo, hi))
        if a[i][1] < b[j][1]:
            i += 1
        else:
            j += 1
    return out


def common_still(
    times: Dict[str, np.ndarray], still: Dict[str, np.ndarray], max_gap: float
) -> List[Tuple[float, float]]:
    """Intervals (on one clock) at least MIN_STILL_S long where every stream stands still."""
    names = list(times)
    common = _runs(times[names[0]], still[names[0]], max_gap)
    for name in names[1:]:
        common = _intersect(common, _runs(times[name], still[name], max_gap))
    return [(lo, hi) for lo, hi in common if hi - lo >= MIN_STILL_S]


@dataclass(frozen=True)
class SegmentMeans:
    """One stream's mean pose over each still segment and the readings' scatter about it."""

    poses: np.ndarray  # (k, 4, 4)
    scatter: np.ndarray  # (k, 2): RMS rotation (deg) and RMS translation about the mean
    used: np.ndarray  # bool (n,): readings that fell in a segment


def segment_means(
    times: np.ndarray, poses: np.ndarray, intervals: List[Tuple[float, float]]
) -> SegmentMeans:
    """Chordal mean rotation (the mean matrix projected to SO(3)) and mean translation."""
    means = np.tile(np.eye(4), (len(intervals), 1, 1))
    scatter = np.zeros((len(intervals), 2))
    used = np.zeros(times.size, dtype=bool)
    for k, (lo, hi) in enumerate(intervals):
        first, stop = np.searchsorted(times, lo, "left"), np.searchsorted(times, hi, "right")
        used[first:stop] = True
        part = poses[first:stop]
        U, _, Vt = np.linalg.svd(part[:, :3, :3].mean(axis=0))
        R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
        means[k, :3, :3] = R
        means[k, :3, 3] = part[:, :3, 3].mean(axis=0)
        # Angle of each reading from the mean: 2 asin(|vector part| of the quaternion).
        q = matrix_to_quaternion(np.einsum("ji,njk->nik", R, part[:, :3, :3]))
        angles = 2.0 * np.arcsin(np.linalg.norm(q[:, 1:], axis=1).clip(max=1.0))
        offsets = part[:, :3, 3] - means[k, :3, 3]
        scatter[k] = (
            np.degrees(np.sqrt(np.mean(angles**2))),
            np.sqrt(np.mean(np.sum(offsets**2, axis=1))),
        )
    return SegmentMeans(means, scatter, used)
