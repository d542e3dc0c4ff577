"""Which measurements to take next: greedy experiment design at the current estimate.

For each candidate (B, C) pose the tracker reading is predicted from the
current solve, ``A = Y B Z C X^-1``; appending it to the data and asking the
core's analysis (:func:`hybridreg.analyze_solution`, at the solve's weights,
i.e. its noise model) for the covariance gives the error bars the data would
have after measuring it. Candidates are picked one at a time, each the one
that shrinks the criterion most given the picks before it. The estimate is
not re-solved between picks: a predicted reading fits the estimate exactly,
so it would not move it (re-linearising gains nothing).
"""

from __future__ import annotations

import csv
import math
import os
import warnings
from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np

from hybridreg.io import QUATERNION_TOLERANCE, quaternion_to_matrix
from hybridreg.pn import solve_pn
from hybridreg.uncertainty import analyze_solution

# rotation_xz: A-optimal on the rotations of X and Z (trace of their 6x6
# covariance block), the part the hybrid chain leaves weakest; rotation: on
# the rotations of X, Y and Z; d_optimal: log-determinant of the whole 18x18
# covariance. bench/planning.py compares them.
CRITERIA = ("rotation_xz", "rotation", "d_optimal")
DEFAULT_CRITERION = "rotation_xz"
_BLOCKS = {"rotation_xz": np.r_[0:3, 12:15], "rotation": np.r_[0:3, 6:9, 12:15]}


@dataclass(frozen=True)
class MeasurementPlan:
    """The candidates to measure next and the error bars before and after.

    Attributes
    ----------
    indices : ndarray of int, shape (k,)
        Candidate indices in the order picked.
    criterion : str
        What was minimised (``CRITERIA``).
    rotation_std_deg_before, translation_std_before : ndarray, shape (3, 3)
        Rows X, Y, Z: one standard deviation now (degrees; input length unit).
    rotation_std_deg_after, translation_std_after : ndarray, shape (3, 3)
        The same predicted after measuring the picked candidates.
    """

    indices: np.ndarray
    criterion: str
    rotation_std_deg_before: np.ndarray
    translation_std_before: np.ndarray
    rotation_std_deg_after: np.ndarray
    translation_std_after: np.ndarray


def _analysis(A, B, C, estimate, weights, noise):
    """Error bars of the data at the estimate, with the noise (sigma_rot, sigma_trans) known.

    analyze_solution estimates the noise from the residuals; predicted
    readings add zero residuals and so would shrink that estimate. The
    covariance is scaled back to the known noise by the ratio of the
    estimated to the known sigmas (exact when both parts change alike).
    The core can take the noise as given (AnalysisOptions.sigma_rot /
    sigma_trans); once analyze_solution exposes it, pass it instead.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        u = analyze_solution(A, B, C, *estimate, weights=weights)
    factor = (noise[0] / u.sigma_rot) * (noise[1] / u.sigma_trans)
    return (
        u.covariance * factor,
        u.rotation_std_deg * math.sqrt(factor),
        u.translation_std * math.sqrt(factor),
    )


def _score(covariance: np.ndarray, criterion: str) -> float:
    if criterion == "d_optimal":
        sign, logdet = np.linalg.slogdet(covariance)
        return logdet if sign > 0 else math.inf
    block = _BLOCKS[criterion]
    return float(np.trace(covariance[np.ix_(block, block)]))


def _as_candidates(name: str, value) -> np.ndarray:
    poses = np.array(value, dtype=float)
    if poses.ndim != 3 or poses.shape[1:] != (4, 4):
        raise ValueError(f"expected {name} to have shape (m, 4, 4), got {poses.shape}")
    return poses


def plan_measurements(
    A,
    B,
    C,
    candidates_B,
    candidates_C,
    *,
    fixed: Optional[Sequence[str]] = None,
    k: int = 5,
    criterion: str = DEFAULT_CRITERION,
) -> MeasurementPlan:
    """Pick ``k`` of the candidate (B, C) pairs greedily; see :func:`suggest_measurements`."""
    if criterion not in CRITERIA:
        raise ValueError(
            f"criterion must be one of {', '.join(map(repr, CRITERIA))}, got {criterion!r}"
        )
    cand_B = _as_candidates("candidates_B", candidates_B)
    cand_C = _as_candidates("candidates_C", candidates_C)
    if cand_B.shape[0] != cand_C.shape[0]:
        raise ValueError(
            "candidates_B and candidates_C must have the same number of poses, "
            f"got {cand_B.shape[0]}, {cand_C.shape[0]}"
        )
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= len(cand_B):
        raise ValueError(
            f"k must be an integer from 1 to the number of candidates ({len(cand_B)}), got {k!r}"
        )
    reg = solve_pn(A, B, C, fixed=fixed)
    estimate = (reg.X, reg.Y, reg.Z)
    noise = (1.0 / reg.weights[0], 1.0 / reg.weights[1])
    # Each candidate's tracker reading predicted from the estimate (the model, A X = Y B Z C).
    cand_A = reg.Y @ cand_B @ reg.Z @ cand_C @ np.linalg.inv(reg.X)
    data = [np.asarray(T, dtype=float) for T in (A, B, C)]
    _, rot_before, trans_before = _analysis(*data, estimate, reg.weights, noise)
    chosen: list = []
    for _ in range(int(k)):
        best, best_score = -1, math.inf
        for j in range(len(cand_B)):
            if j in chosen:
                continue
            picks = chosen + [j]
            augmented = [
                np.concatenate([T, cand[picks]]) for T, cand in zip(data, (cand_A, cand_B, cand_C))
            ]
            covariance, _, _ = _analysis(*augmented, estimate, reg.weights, noise)
            score = _score(covariance, criterion)
            if score < best_score:
                best, best_score = j, score
        chosen.append(best if best >= 0 else next(j for j in range(len(cand_B)) if j not in chosen))
    augmented = [
        np.concatenate([T, cand[chosen]]) for T, cand in zip(data, (cand_A, cand_B, cand_C))
    ]
    _, rot_after, trans_after = _analysis(*augmented, estimate, reg.weights, noise)
    return MeasurementPlan(
        np.array(chosen), criterion, rot_before, trans_before, rot_after, trans_after
    )


def suggest_measurements(
    A,
    B,
    C,
    candidates_B,
    candidates_C,
    *,
    fixed: Optional[Sequence[str]] = None,
    k: int = 5,
    criterion: str = DEFAULT_CRITERION,
) -> np.ndarray:
    """The ``k`` candidate (B, C) poses to measure next, most informative first.

    Parameters
    ----------
    A, B, C : array_like, shape (n, 4, 4)
        The measurements so far (as for :func:`hybridreg.solve_pn`).
    candidates_B, candidates_C : array_like, shape (m, 4, 4)
        Poses the serial robot (flange -> base) and the parallel manipulator
        (tool -> base) could be put in.
    fixed : sequence of str, optional
        Lock labels of the measurements so far (detected when omitted). New
        measurements at suggested poses belong to no lock group (label '').
    k : int
        How many to suggest.
    criterion : {"rotation_xz", "rotation", "d_optimal"}
        See ``CRITERIA``; the default minimises the summed variances of the
        rotations of X and Z.

    Returns
    -------
    ndarray of int, shape (k,)
        Candidate indices in the order picked. :func:`plan_measurements`
        returns them with the error bars before and after.
    """
    return plan_measurements(
        A, B, C, candidates_B, candidates_C, fixed=fixed, k=k, criterion=criterion
    ).indices


def load_candidates(path) -> Tuple[np.ndarray, np.ndarray]:
    """Candidate B and C poses from a combined CSV without the A columns."""
    path = os.fspath(path)
    with open(path, encoding="utf-8-sig") as handle:
        rows = [
            (n, line)
            for n, line in enumerate(handle.read().splitlines(), start=1)
            if line.strip() and not line.lstrip().startswith("#")
        ]
    if len(rows) < 2:
        raise ValueError(f"{path}: expected a header line and at least one candidate")
    header = [h.strip() for h in next(csv.reader([rows[0][1]]))]
    names = [f"{key}_{f}" for key in "BC" for f in ("x", "y", "z", "qw", "qx", "qy", "qz")]
    missing = [name for name in names if name not in header]
    if missing:
        raise ValueError(
            f"{path}: line {rows[0][0]} (header): missing column(s) {', '.join(missing)}"
        )
    columns = [header.index(name) for name in names]
    values = np.empty((len(rows) - 1, 14))
    for i, (number, line) in enumerate(rows[1:]):
        fields = [f.strip() for f in next(csv.reader([line]))]
        if len(fields) != len(header):
            raise ValueError(
                f"{path}: line {number}: expected {len(header)} fields like the "
                f"header, got {len(fields)}"
            )
        for j, col in enumerate(columns):
            try:
                values[i, j] = float(fields[col])
            except ValueError:
                raise ValueError(
                    f"{path}: line {number}, column {names[j]}: {fields[col]!r} is not a number"
                ) from None
        for p, key in enumerate("BC"):
            norm = float(np.linalg.norm(values[i, 7 * p + 3 : 7 * p + 7]))
            if not abs(norm - 1.0) <= QUATERNION_TOLERANCE:
                raise ValueError(
                    f"{path}: line {number}, columns {key}_qw..{key}_qz: "
                    f"quaternion has norm {norm:.6g}, not 1"
                )
    poses = []
    for p in range(2):
        block = values[:, 7 * p : 7 * p + 7]
        T = np.zeros((len(block), 4, 4))
        T[:, :3, :3] = quaternion_to_matrix(
            block[:, 3:] / np.linalg.norm(block[:, 3:], axis=1, keepdims=True)
        )
        T[:, :3, 3] = block[:, :3]
        T[:, 3, 3] = 1.0
        poses.append(T)
    return poses[0], poses[1]


def format_plan(plan: MeasurementPlan, source: str) -> str:
    """The picks and the error bars before and after, as text."""
    lines = [
        f"Measure next ({plan.criterion}), candidates of {source} by index, new "
        "measurements unlocked (label ''): " + ", ".join(f"#{i}" for i in plan.indices),
        "Predicted one-sigma error bars   before -> after",
        "  rotation (deg, RMS over axes)    translation (input unit, RMS)",
    ]
    for row, key in enumerate("XYZ"):
        rot = [
            float(np.sqrt(np.mean(s[row] ** 2)))
            for s in (plan.rotation_std_deg_before, plan.rotation_std_deg_after)
        ]
        trans = [
            float(np.sqrt(np.mean(s[row] ** 2)))
            for s in (plan.translation_std_before, plan.translation_std_after)
        ]
        lines.append(
            f"  {key}: {rot[0]:.3g} -> {rot[1]:.3g}".ljust(36) + f"{trans[0]:.3g} -> {trans[1]:.3g}"
        )
    return "\n".join(lines)
