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

import math
import warnings
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from hybridreg._validate import Labels
from hybridreg.ml import solve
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
    """The candidates to measure next and the error bars before and after each.

    Attributes
    ----------
    indices : ndarray of int, shape (k,)
        Candidate indices (0-based, into the candidates given) in the order
        picked.
    lines : ndarray of int, shape (k,), or None
        The line of each pick in the candidates file (``candidate_lines``),
        None when the candidates came as arrays only.
    B, C : ndarray, shape (k, 4, 4)
        The picked poses, as given: flange -> serial base, tool -> parallel base.
    criterion : str
        What was minimised (``CRITERIA``).
    rotation_std_deg_steps, translation_std_steps : ndarray, shape (k + 1, 3, 3)
        Predicted one-sigma error bars, rows X, Y, Z (degrees about each axis;
        the data's length unit per component): ``[0]`` now, ``[j]`` after the
        first j picks.
    length_unit : str
        The data's length unit ("" when unknown).
    """

    indices: np.ndarray
    lines: Optional[np.ndarray]
    B: np.ndarray
    C: np.ndarray
    criterion: str
    rotation_std_deg_steps: np.ndarray
    translation_std_steps: np.ndarray
    length_unit: str = ""

    @property
    def rotation_std_deg_before(self) -> np.ndarray:
        return self.rotation_std_deg_steps[0]

    @property
    def translation_std_before(self) -> np.ndarray:
        return self.translation_std_steps[0]

    @property
    def rotation_std_deg_after(self) -> np.ndarray:
        return self.rotation_std_deg_steps[-1]

    @property
    def translation_std_after(self) -> np.ndarray:
        return self.translation_std_steps[-1]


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
    fixed: Optional[Labels] = None,
    k: int = 5,
    criterion: str = DEFAULT_CRITERION,
    candidate_lines: Optional[Sequence[int] | np.ndarray] = None,
    length_unit: str = "",
) -> MeasurementPlan:
    """Pick ``k`` of the candidate (B, C) pairs greedily; see :func:`suggest_measurements`.

    ``candidate_lines`` (one per candidate, e.g. :class:`hybridreg.io.candidates.Candidates`' lines)
    and ``length_unit`` are carried into the plan, to name the picks.
    """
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
    lines = None
    if candidate_lines is not None:
        lines = np.asarray(candidate_lines, dtype=int)
        if lines.shape != (cand_B.shape[0],):
            raise ValueError(
                f"expected one candidate line per candidate ({cand_B.shape[0]}), "
                f"got shape {lines.shape}"
            )
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= len(cand_B):
        raise ValueError(
            f"k must be an integer from 1 to the number of candidates ({len(cand_B)}), got {k!r}"
        )
    reg = solve(A, B, C, fixed=fixed)
    estimate = (reg.X, reg.Y, reg.Z)
    noise = (1.0 / reg.weights[0], 1.0 / reg.weights[1])
    # Each candidate's tracker reading predicted from the estimate (the model, A X = Y B Z C).
    cand_A = reg.Y @ cand_B @ reg.Z @ cand_C @ np.linalg.inv(reg.X)
    data = [np.asarray(T, dtype=float) for T in (A, B, C)]
    _, rot, trans = _analysis(data[0], data[1], data[2], estimate, reg.weights, noise)
    rot_steps, trans_steps = [rot], [trans]
    chosen: list = []
    for _ in range(int(k)):
        best, best_score, best_bars = -1, math.inf, None
        for j in range(len(cand_B)):
            if j in chosen:
                continue
            picks = chosen + [j]
            A_k, B_k, C_k = (
                np.concatenate([T, cand[picks]]) for T, cand in zip(data, (cand_A, cand_B, cand_C))
            )
            covariance, rot, trans = _analysis(A_k, B_k, C_k, estimate, reg.weights, noise)
            score = _score(covariance, criterion)
            if score < best_score or best_bars is None:
                best, best_score, best_bars = j, score, (rot, trans)
        chosen.append(best)
        assert best_bars is not None  # k <= the number of candidates: one was scored
        rot_steps.append(best_bars[0])
        trans_steps.append(best_bars[1])
    order = np.array(chosen)
    return MeasurementPlan(
        order,
        None if lines is None else lines[order],
        cand_B[order],
        cand_C[order],
        criterion,
        np.stack(rot_steps),
        np.stack(trans_steps),
        length_unit,
    )


def suggest_measurements(
    A,
    B,
    C,
    candidates_B,
    candidates_C,
    *,
    fixed: Optional[Labels] = None,
    k: int = 5,
    criterion: str = DEFAULT_CRITERION,
) -> np.ndarray:
    """The ``k`` candidate (B, C) poses to measure next, most informative first.

    Parameters
    ----------
    A, B, C : array_like, shape (n, 4, 4)
        The measurements so far (as for :func:`hybridreg.solve`).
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


# The columns of a candidates file: the poses to put the robots in. A (what the
# tracker will read) is the measurement itself, and new measurements are unlocked.
