"""Checks against silent failure: each returns one line of warning (or None).

A solve can succeed and still be wrong because of how the data were given:
quaternions read in the wrong order, lock labels that do not match the
data, or data that leave directions undetermined. The checks below cost a
few D-K solves (microseconds each) and name the fix. The command line prints
them on stderr; ``--strict`` makes each one an error (exit 3).
"""

from __future__ import annotations

import warnings
from typing import Optional, Sequence

import numpy as np

from hybridreg import _core
from hybridreg.dk import solve_dk
from hybridreg.io import matrix_to_quaternion, quaternion_to_matrix
from hybridreg.pn import solve_pn
from hybridreg.registration import labels_array

QUAT_ORDERS = ("wxyz", "xyzw")
# The other quaternion order is reported when it fits at least this many
# times better in the median rotation or the median translation residual, and
# no worse in the other (a wrong order can leave the rotations fitting well:
# the translations show it).
ORDER_FIT_RATIO = 10.0
# Fewer measurements than this are named as the cause of numerically
# undetermined directions (two lock groups of MIN_GROUP_SIZE = 3 each).
TOO_FEW_MEASUREMENTS = 6
_LOCKED = {
    "C": "the parallel manipulator (C)",
    "B": "the serial robot (B)",
    "A": "the marker in the tracker (A)",
}


def _quiet(solve, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return solve(*args, **kwargs)


def _fit(A, B, C, fixed) -> Optional[np.ndarray]:
    """(median rotation deg, median translation) of D-K, or of PN when D-K cannot run."""
    try:
        reg = _quiet(solve_dk, A, B, C, fixed=fixed)
    except ValueError:
        try:
            reg = _quiet(solve_pn, A, B, C, fixed=fixed, seed=0)
        except ValueError:
            return None
    return np.array([np.median(reg.rotation_residuals_deg), np.median(reg.translation_residuals)])


def reorder_quaternions(T: np.ndarray, read_as: str) -> np.ndarray:
    """Poses whose quaternions, read in order ``read_as``, are re-read in the other order."""
    q = matrix_to_quaternion(T[:, :3, :3])  # (w, x, y, z) as read
    shift = 1 if read_as == "wxyz" else -1  # values (a, b, c, d) re-read as the other order
    out = T.copy()
    out[:, :3, :3] = quaternion_to_matrix(np.roll(q, shift, axis=1))
    return out


def quaternion_order(A, B, C, fixed, read_as: str, fix: str) -> Optional[str]:
    """Warn when re-reading every quaternion in the other order fits ORDER_FIT_RATIO x better."""
    other = QUAT_ORDERS[1 - QUAT_ORDERS.index(read_as)]
    as_read = _fit(A, B, C, fixed)
    swapped = _fit(*(reorder_quaternions(T, read_as) for T in (A, B, C)), fixed)
    if as_read is None or swapped is None:
        return None
    ratios = as_read / np.maximum(swapped, 1e-300)
    if ratios.max() >= ORDER_FIT_RATIO and ratios.min() >= 1.0:
        return (
            f"quaternion order: the quaternions were read as {read_as} (scalar "
            f"{'first' if read_as == 'wxyz' else 'last'}), but read as {other} they fit "
            f"{ratios.max():.3g}x better (median residuals "
            f"{as_read[0]:.3g} deg, {as_read[1]:.3g} as read; {swapped[0]:.3g} deg, "
            f"{swapped[1]:.3g} as {other}); {fix}"
        )
    return None


def detected_lock_groups(A, B, C) -> np.ndarray:
    """The lock labels the core detects from the data ('' where none)."""
    *_, text = _core.check_measurements(A, B, C, None, True)
    return labels_array(text)


def _indices(values: Sequence[int]) -> str:
    return ", ".join(f"#{i}" for i in values)


def lock_labels(A, B, C, fixed) -> Optional[str]:
    """Warn when given lock labels disagree with the groups detected in the data."""
    if fixed is None:
        return None
    given = np.asarray(fixed)
    try:
        detected = detected_lock_groups(A, B, C)
    except ValueError:  # the data admit no solve at all: nothing to compare with
        return None
    found = set(detected) - {""}
    wrong = [
        i
        for i in range(given.size)
        if given[i] and given[i] != detected[i] and (detected[i] or given[i] in found)
    ]
    if not wrong:
        return None
    parts = [
        f"#{i} is labelled '{given[i]}' but "
        + (
            f"the data say '{detected[i]}'"
            if detected[i]
            else f"its {given[i]} differs from group '{given[i]}'"
        )
        for i in wrong
    ]
    return (
        f"lock label: {len(wrong)} measurement(s) disagree with the lock groups detected "
        f"in the data ({'; '.join(parts)}); correct the labels of {_indices(wrong)} in the "
        "file, or clear the fixed column to let the solver detect the groups"
    )


def _gauge_cause(kind: str, labels: np.ndarray) -> str:
    stream = {"tool gauge": "C", "base gauge": "B", "tracker gauge": "A"}[kind]
    if labels.size and np.all(labels == stream):
        return (
            f"a locked stream: {_LOCKED[stream]} was locked in every measurement; "
            "measure with it moving too"
        )
    moves = {
        "C": "the parallel manipulator only translates (a triglide-like gauge)",
        "B": "the serial robot only translates",
        "A": "the marker never turns",
    }
    fixes = {
        "C": "rotate the parallel manipulator in some measurements, or set t_X or t_Z "
        "from CAD (solve_pn(gauge=('t_Z', xyz)))",
        "B": "rotate the serial robot in some measurements",
        "A": "turn the marker in some measurements",
    }
    return f"a stream that only translates: {moves[stream]}; {fixes[stream]}"


def undetermined(observability, A, B, C, fixed) -> Optional[str]:
    """One line on the directions the data leave undetermined, with the cause."""
    if observability is None or not observability.unobservable:
        return None
    n = len(A)
    labels = np.asarray(fixed) if fixed is not None else detected_lock_groups(A, B, C)
    parts = []
    for sub in observability.unobservable:
        rule = (
            " (reported under the minimum-norm gauge rule)"
            if sub.fixed_by_rule
            else " (their values are arbitrary: std inf)"
        )
        if sub.kind == "numerical":
            cause = (
                f"too few measurements ({n}; measure at least {TOO_FEW_MEASUREMENTS} in "
                "two lock groups)"
                if n < TOO_FEW_MEASUREMENTS
                else f"the motions do not constrain them ({sub.description}); vary the poses"
            )
        else:
            cause = _gauge_cause(sub.kind, labels)
        parts.append(f"{sub.dimension} direction(s), {sub.kind}{rule}: {cause}")
    return f"undetermined: {observability.rank_deficiency} of 18 directions: " + "; ".join(parts)
