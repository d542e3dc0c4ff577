"""Input checks and lock-group detection, with messages a user can act on.

Every message names the argument, the measurement index and the fault; the
C++ core repeats the per-pose checks as a backstop.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

# Largest |R^T R - I| entry accepted as a rotation (also kOrthonormalTolerance in C++).
ORTHONORMAL_TOLERANCE = 1e-6
# Largest deviation of the last row from 0 0 0 1.
LAST_ROW_TOLERANCE = 1e-9
# Group detection: two readings agree when their relative rotation is below
# DETECT_ROTATION_DEG and their translations differ by less than
# DETECT_TRANSLATION_FRACTION of the stream's RMS translation norm.
DETECT_ROTATION_DEG = 2.0
DETECT_TRANSLATION_FRACTION = 0.02
# A group whose relative rotations all stay below this angle moves in pure
# translation (allowed: the rotation comes from the translations).
MIN_ROTATION_DEG = 1.0
# Relative rotations whose axes all lie within this angle of one line share
# one axis: the group cannot determine its AX=YB sub-problem.
MIN_AXIS_SPREAD_DEG = 1.0
MIN_GROUP_SIZE = 3
# Translations beyond this magnitude would overflow the squared sums of the
# solvers; no length unit needs them.
MAX_TRANSLATION = 1e100
LOCK_KINDS = ("C", "B", "A")


def as_poses(name: str, value) -> np.ndarray:
    """Return ``value`` as a checked float64 ``(n, 4, 4)`` array (a copy)."""
    try:
        poses = np.array(value, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        message = f"{name}: cannot convert to a float array ({exc})"
        raise ValueError(message) from None
    if poses.ndim != 3 or poses.shape[1:] != (4, 4):
        message = f"expected {name} to have shape (n, 4, 4), got {poses.shape}"
        raise ValueError(message)
    if poses.shape[0] == 0:
        raise ValueError(f"{name}: no measurements (shape {poses.shape})")
    bad = ~np.isfinite(poses).all(axis=(1, 2))
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{name}[{i}]: entries must be finite, got {poses[i].tolist()}")
    big = np.abs(poses[:, :3, 3]).max(axis=1)
    if (big > MAX_TRANSLATION).any():
        i = int(np.argmax(big))
        message = (f"{name}[{i}]: translation {poses[i, :3, 3].tolist()} exceeds "
                   f"{MAX_TRANSLATION:g} in magnitude")
        raise ValueError(message)
    rows = np.abs(poses[:, 3, :] - [0.0, 0.0, 0.0, 1.0]).max(axis=1)
    if (rows > LAST_ROW_TOLERANCE).any():
        i = int(np.argmax(rows))
        row = " ".join(f"{v:g}" for v in poses[i, 3])
        raise ValueError(f"{name}[{i}]: last row must be 0 0 0 1, got {row}")
    R = poses[:, :3, :3]
    with np.errstate(over="ignore", invalid="ignore"):  # huge entries fail the test below
        ortho = np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max(axis=(1, 2))
    ortho[~np.isfinite(ortho)] = np.inf
    if (ortho > ORTHONORMAL_TOLERANCE).any():
        i = int(np.argmax(ortho))
        message = (f"{name}[{i}]: rotation block is not orthonormal "
                   f"(max |R^T R - I| = {ortho[i]:.3g} > {ORTHONORMAL_TOLERANCE:g})")
        raise ValueError(message)
    det = np.linalg.det(R)
    if (det < 0.0).any():
        i = int(np.argmax(det < 0.0))
        raise ValueError(f"{name}[{i}]: rotation block has det -1 (a reflection)")
    return poses


def as_labels(fixed, n: int) -> np.ndarray:
    """Check user-given lock labels: one of 'C', 'B', 'A', '' per measurement."""
    labels = list(fixed)
    if len(labels) != n:
        raise ValueError(f"fixed: expected {n} labels (one per measurement), got {len(labels)}")
    out = np.empty(n, dtype="<U1")
    for i, label in enumerate(labels):
        text = "" if label is None else str(label).strip().upper()
        if text not in ("", *LOCK_KINDS):
            raise ValueError(f"fixed[{i}]: expected 'A', 'B', 'C' or '', got {label!r}")
        out[i] = text
    return out


def rotation_angles_deg(R0: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Geodesic angles in degrees between R0 and each of R, accurate near 0."""
    rel = np.swapaxes(R0, -1, -2) @ R
    axis = np.stack([rel[..., 2, 1] - rel[..., 1, 2], rel[..., 0, 2] - rel[..., 2, 0],
                     rel[..., 1, 0] - rel[..., 0, 1]], axis=-1)  # 2 sin(theta) * axis
    cos = (np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.degrees(np.arctan2(np.linalg.norm(axis, axis=-1) / 2.0, cos))


def _length_scale(poses: np.ndarray) -> float:
    L = float(np.sqrt(np.mean(np.sum(poses[:, :3, 3] ** 2, axis=1))))
    return L if L > 0.0 else 1.0


def _largest_cluster(poses: np.ndarray, rot_deg: float, trans_frac: float) -> np.ndarray:
    """Indices of the largest set of readings that agree with one of them."""
    n = poses.shape[0]
    tol_t = trans_frac * _length_scale(poses)
    unvisited = np.ones(n, dtype=bool)
    best = np.zeros(0, dtype=int)
    for i in range(n):
        if not unvisited[i]:
            continue
        close = (np.linalg.norm(poses[:, :3, 3] - poses[i, :3, 3], axis=1) < tol_t)
        close &= rotation_angles_deg(poses[i, :3, :3], poses[:, :3, :3]) < rot_deg
        members = np.flatnonzero(close)
        unvisited[members] = False
        if members.size > best.size:
            best = members
    return best


def detect_groups(A: np.ndarray, B: np.ndarray, C: np.ndarray,
                  rot_deg: float = DETECT_ROTATION_DEG,
                  trans_frac: float = DETECT_TRANSLATION_FRACTION) -> np.ndarray:
    """Label measurements by the transform held constant ('' when none).

    For each of C, B, A the largest set of at least MIN_GROUP_SIZE readings
    that agree within the tolerances is a group; larger groups are labelled
    first and a measurement keeps its first label.
    """
    streams = {"C": C, "B": B, "A": A}
    clusters = [(kind, _largest_cluster(streams[kind], rot_deg, trans_frac))
                for kind in LOCK_KINDS]
    clusters.sort(key=lambda kc: -kc[1].size)  # stable: C, B, A on ties
    labels = np.full(A.shape[0], "", dtype="<U1")
    for kind, members in clusters:
        members = members[labels[members] == ""]
        if members.size >= MIN_GROUP_SIZE:
            labels[members] = kind
    return labels


def format_indices(indices: Sequence[int]) -> str:
    """Compact index list, e.g. '0-9, 12, 15-17'."""
    runs: list = []
    for i in sorted(int(i) for i in indices):
        if runs and i == runs[-1][1] + 1:
            runs[-1][1] = i
        else:
            runs.append([i, i])
    return ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in runs)


@dataclass(frozen=True)
class GroupMotion:
    """How much the moving pose stream of a lock group moves.

    The moving stream is B for a 'C' group, C for 'B' and 'A' groups.
    """

    kind: str
    indices: Tuple[int, ...]
    max_rotation_deg: float  # largest rotation relative to the first reading
    axis_spread_deg: float  # angle between the two most distinct rotation axes
    translation_spread: float  # RMS distance of the translations from their mean

    @property
    def pure_translation(self) -> bool:
        return self.max_rotation_deg < MIN_ROTATION_DEG


def group_motion(kind: str, indices: np.ndarray, B: np.ndarray, C: np.ndarray) -> GroupMotion:
    moving = B[indices] if kind == "C" else C[indices]
    R = moving[:, :3, :3]
    rel = np.swapaxes(R[0], 0, 1) @ R
    angles = rotation_angles_deg(R[0], R)
    axes = np.stack([rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0],
                     rel[:, 1, 0] - rel[:, 0, 1]], axis=1)
    axes = axes[angles >= MIN_ROTATION_DEG]
    spread = 0.0
    if axes.shape[0] >= 2:
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        cos = np.clip(np.abs(axes @ axes.T), 0.0, 1.0)
        spread = float(np.degrees(np.arccos(cos.min())))
    t = moving[:, :3, 3]
    t_spread = float(np.sqrt(np.mean(np.sum((t - t.mean(axis=0)) ** 2, axis=1))))
    return GroupMotion(kind, tuple(int(i) for i in indices),
                       float(angles.max()), spread, t_spread)


def check_groups_for_dk(fixed: np.ndarray, B: np.ndarray, C: np.ndarray) -> Dict[str, GroupMotion]:
    """Check that the lock groups can carry a D-K solve; return their motion."""
    motions: Dict[str, GroupMotion] = {}
    for kind in LOCK_KINDS:
        idx = np.flatnonzero(fixed == kind)
        if idx.size == 0:
            continue
        where = f"group '{kind}' (measurements {format_indices(idx)})"
        if idx.size < MIN_GROUP_SIZE:
            message = (f"{where} has {idx.size} measurements; "
                       f"each lock group needs at least {MIN_GROUP_SIZE}")
            raise ValueError(message)
        motion = group_motion(kind, idx, B, C)
        if not motion.pure_translation and motion.axis_spread_deg < MIN_AXIS_SPREAD_DEG:
            message = (f"{where}: all relative rotations share one axis "
                       f"(axes within {motion.axis_spread_deg:.2g} deg), so the "
                       "group cannot determine its transforms; rotate about at "
                       "least two different axes")
            raise ValueError(message)
        motions[kind] = motion
    present = [k for k in LOCK_KINDS if k in motions]
    if len(present) < 2:
        got = " and ".join(f"'{k}'" for k in present) or "none"
        message = ("D-K needs lock groups of two different kinds ('C' and 'B', "
                   f"'A' and 'C', or 'A' and 'B'); got {got}")
        raise ValueError(message)
    if all(m.pure_translation for m in motions.values()):
        # Then every rotation of the chain is constant and only one
        # combination of the three translations is observable.
        message = ("every lock group moves in pure translation (largest relative "
                   f"rotation {max(m.max_rotation_deg for m in motions.values()):.2g} deg): "
                   "the translations of X, Y and Z are not determined; "
                   "at least one group must rotate")
        raise ValueError(message)
    return motions


def validate_inputs(A, B, C, fixed: Optional[Sequence[str]] = None
                    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Checked copies of A, B, C and the lock labels (detected when None)."""
    A = as_poses("A", A)
    B = as_poses("B", B)
    C = as_poses("C", C)
    if not (A.shape[0] == B.shape[0] == C.shape[0]):
        message = ("A, B and C must have the same number of measurements, got "
                   f"{A.shape[0]}, {B.shape[0]}, {C.shape[0]}")
        raise ValueError(message)
    labels = detect_groups(A, B, C) if fixed is None else as_labels(fixed, A.shape[0])
    return A, B, C, labels
