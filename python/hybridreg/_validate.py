"""Input checks and lock-group detection, with messages a user can act on.

Every message names the argument, the measurement index and the fault; the
C++ core repeats the per-pose checks as a backstop.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from hybridreg.errors import HybridregWarning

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
# Motion diversity (check_groups_for_dk), from the moving stream's relative
# rotations (to its first reading) and translations. A rotating group is weak
# (warned about) when its largest relative rotation is below
# WEAK_ROTATION_DEG, its two most distinct rotation axes are closer than
# WEAK_AXIS_SPREAD_DEG, or the RMS rotation about the second principal axis
# of the rotation vectors is below WEAK_SECOND_AXIS_FRACTION of that about the
# first (the axes of small rotations are noisy, so the axis spread alone can
# look wide for a one-axis motion). A purely translating group gets its
# rotation from its translations; with principal RMS extents e1 >= e2 >= e3
# of them it is refused when e1 is below DETECT_TRANSLATION_FRACTION of the
# stream's RMS translation norm (it does not move) or e2 < MIN_PLANE_FRACTION
# e1 (a line: the rotation about it is free), weak when e3 <
# WEAK_PLANE_FRACTION e1 (D-K's linear solve needs the translations spread in
# three dimensions).
# None of them fires on hybridreg.simulate's data (400 seeds checked).
WEAK_ROTATION_DEG = 5.0
WEAK_AXIS_SPREAD_DEG = 5.0
WEAK_SECOND_AXIS_FRACTION = 0.05
MIN_PLANE_FRACTION = 0.02
WEAK_PLANE_FRACTION = 0.1
MIN_GROUP_SIZE = 3
# Most rotation axes compared pairwise when measuring a group's axis spread.
MAX_AXIS_PAIRS = 400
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
    if isinstance(fixed, np.ndarray) and fixed.dtype.kind == "U":
        out = np.char.upper(np.char.strip(fixed))
        if np.isin(out, ("", *LOCK_KINDS)).all():
            return out.astype("<U1")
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


@dataclass(frozen=True)
class GroupDiversity(GroupMotion):
    """GroupMotion with the translations' spread and a verdict.

    ``rotation_extent_deg`` holds the RMS rotation (degrees) about the three
    principal axes of the relative rotation vectors, ``translation_extent``
    the RMS extent of the moving stream's translations along their principal
    axes (input length unit), both descending; ``assessment`` is ``"ok"`` or
    ``"weak"``, ``notes`` says why it is weak. Groups that cannot determine
    their sub-problem are refused (ValueError) by :func:`check_groups_for_dk`
    instead.
    """

    rotation_extent_deg: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    translation_extent: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    assessment: str = "ok"
    notes: Tuple[str, ...] = ()


def _rotation_vectors_deg(rel: np.ndarray) -> np.ndarray:
    """Rotation vectors (degrees) of a stack of rotations, accurate up to pi."""
    skew = np.stack([rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0],
                     rel[:, 1, 0] - rel[:, 0, 1]], axis=1)  # 2 sin(theta) axis
    cos = (np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0
    norm = np.linalg.norm(skew, axis=1)
    angle = np.arctan2(norm / 2.0, cos)
    axis = np.zeros_like(skew)
    ok = norm > 1e-300
    axis[ok] = skew[ok] / norm[ok, None]
    wide = angle > np.pi / 2.0  # the symmetric part is accurate there
    for i in np.flatnonzero(wide):
        S = (rel[i] + rel[i].T) / 2.0 - cos[i] * np.eye(3)
        k = S[:, int(np.argmax(np.diag(S)))]
        k = k / np.linalg.norm(k)
        axis[i] = k if k @ skew[i] >= 0.0 else -k
    return np.degrees(angle)[:, None] * axis


def group_motion(kind: str, indices: np.ndarray, B: np.ndarray, C: np.ndarray) -> GroupDiversity:
    """Spread of the moving stream of one lock group (rotations relative to its first reading)."""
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
        # Pairwise angles are O(m^2): beyond MAX_AXIS_PAIRS axes an evenly
        # spaced subset stands for the group (the spread is then a lower bound).
        axes = axes[np.linspace(0, axes.shape[0] - 1, min(axes.shape[0], MAX_AXIS_PAIRS)).astype(int)]
        cos = np.clip(np.abs(axes @ axes.T), 0.0, 1.0)
        spread = float(np.degrees(np.arccos(cos.min())))
    rotvecs = _rotation_vectors_deg(rel)
    rot_extent = np.zeros(3)
    values = np.linalg.svd(rotvecs, compute_uv=False) / np.sqrt(rotvecs.shape[0])
    rot_extent[:values.size] = values
    t = moving[:, :3, 3]
    centred = t - t.mean(axis=0)
    t_spread = float(np.sqrt(np.mean(np.sum(centred ** 2, axis=1))))
    extent = np.zeros(3)
    values = np.linalg.svd(centred, compute_uv=False) / np.sqrt(t.shape[0])
    extent[:values.size] = values
    max_rotation = float(angles.max())
    notes = []
    if max_rotation >= MIN_ROTATION_DEG:
        if max_rotation < WEAK_ROTATION_DEG:
            notes.append(f"largest relative rotation {max_rotation:.3g} deg "
                         f"< {WEAK_ROTATION_DEG:g} deg")
        if spread < WEAK_AXIS_SPREAD_DEG:
            notes.append(f"rotation axes within {spread:.3g} deg of one line "
                         f"(< {WEAK_AXIS_SPREAD_DEG:g} deg)")
        elif rot_extent[1] < WEAK_SECOND_AXIS_FRACTION * rot_extent[0]:
            notes.append(f"rotation mostly about one axis (RMS rotation about the principal "
                         f"axes {rot_extent[0]:.3g}, {rot_extent[1]:.3g}, {rot_extent[2]:.3g} "
                         "deg)")
    elif extent[0] > 0.0 and extent[2] < WEAK_PLANE_FRACTION * extent[0]:
        notes.append(f"translations nearly in a plane or on a line (principal extents "
                     f"{extent[0]:.3g}, {extent[1]:.3g}, {extent[2]:.3g})")
    return GroupDiversity(kind, tuple(int(i) for i in indices), max_rotation, spread, t_spread,
                          rotation_extent_deg=(float(rot_extent[0]), float(rot_extent[1]),
                                               float(rot_extent[2])),
                          translation_extent=(float(extent[0]), float(extent[1]),
                                              float(extent[2])),
                          assessment="weak" if notes else "ok", notes=tuple(notes))


def check_groups_for_dk(fixed: np.ndarray, B: np.ndarray, C: np.ndarray
                        ) -> Dict[str, GroupDiversity]:
    """Check that the lock groups can carry a D-K solve; return their motion.

    Raises ValueError for a group that cannot determine its sub-problem and
    warns (HybridregWarning) for one that is weak; the thresholds are the
    module constants above.
    """
    motions: Dict[str, GroupDiversity] = {}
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
        if motion.pure_translation:
            stream = B if kind == "C" else C
            moving = "B" if kind == "C" else "C"
            e1, e2, e3 = motion.translation_extent
            if e1 < DETECT_TRANSLATION_FRACTION * _length_scale(stream):
                message = (f"{where}: {moving} neither rotates (largest relative rotation "
                           f"{motion.max_rotation_deg:.2g} deg) nor translates (RMS extent "
                           f"{e1:.3g}), so the group carries no information; move it")
                raise ValueError(message)
            if e2 < MIN_PLANE_FRACTION * e1:
                message = (f"{where}: {moving} only translates, and along one line "
                           f"(principal extents {e1:.3g}, {e2:.3g}, {e3:.3g}), so the rotation "
                           "about that line is not determined; translate in at least two "
                           "directions")
                raise ValueError(message)
        if motion.assessment == "weak":
            advice = ("translate in more varied directions" if motion.pure_translation
                      else "rotate further and about more varied axes")
            message = (f"{where}: weak motion ({'; '.join(motion.notes)}): the sub-problem is "
                       f"poorly determined and the D-K answer less accurate; {advice}")
            warnings.warn(message, HybridregWarning, stacklevel=3)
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
