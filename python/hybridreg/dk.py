"""Closed-form solvers: AX = YB and the Degradation-Kronecker (D-K) method."""

from __future__ import annotations

import time
import warnings
from typing import Optional, Sequence

import numpy as np

from hybridreg import _core
from hybridreg._validate import as_poses, check_groups_for_dk, format_indices, validate_inputs
from hybridreg.errors import GaugeWarning, HybridregWarning
from hybridreg.registration import AxYbSolution, Registration, make_registration

AX_YB_METHODS = ("auto", "li", "shah")
TRANSLATION_MODES = ("resolve", "paper")
_METHOD_NAMES = {"li": "Li's joint Kronecker method", "shah": "Shah's rotation-first method"}


def _check_choice(name: str, value: str, allowed: Sequence[str]) -> None:
    if value not in allowed:
        options = ", ".join(repr(a) for a in allowed)
        raise ValueError(f"{name} must be one of {options}, got {value!r}")


def _describe(sol, where: str) -> str:
    """One sentence on how an AX=YB sub-problem was solved."""
    values = " ".join(f"{v:.3g}" for v in np.ravel(sol.li_singular_values))
    text = (f"{where}: {_METHOD_NAMES[sol.method]} "
            f"(Li singular values [{values}], Shah gap {sol.shah_gap:.3g})")
    reliable = sol.li_reliable if sol.method == "li" else sol.shah_reliable
    if not reliable:
        text += "; WARNING: this method's reliability test failed"
    if sol.rank_deficiency:
        text += (f"; {sol.rank_deficiency} translation direction(s) not determined by "
                 "the data, minimum-norm choice")
    return text


def _to_solution(sol, where: str) -> AxYbSolution:
    return AxYbSolution(
        X=np.array(sol.X), Y=np.array(sol.Y), method=sol.method,
        li_singular_values=np.array(sol.li_singular_values).ravel(),
        shah_gap=float(sol.shah_gap), rank_deficiency=int(sol.rank_deficiency),
        cost=float(sol.cost), li_reliable=bool(sol.li_reliable),
        shah_reliable=bool(sol.shah_reliable), message=_describe(sol, where))


def _warn_about(solution: AxYbSolution, stacklevel: int = 3) -> None:
    reliable = solution.li_reliable if solution.method == "li" else solution.shah_reliable
    if solution.rank_deficiency:
        warnings.warn(solution.message, GaugeWarning, stacklevel=stacklevel)
    elif not reliable:
        warnings.warn(solution.message, HybridregWarning, stacklevel=stacklevel)


def solve_ax_yb(A, B, *, method: str = "auto", translation: str = "resolve") -> AxYbSolution:
    """Solve ``A_i X = Y B_i`` for the constant transforms X and Y.

    Parameters
    ----------
    A, B : array_like, shape (n, 4, 4)
        Measured rigid transforms, n >= 3; for robot-world/hand-eye
        calibration ``A_i`` = tracker_from_marker, ``B_i`` = base_from_flange.
    method : {"auto", "li", "shah"}
        ``"li"``: the joint Kronecker least squares of Li et al. (2010), the
        paper's eq. (6), rotations then projected to SO(3). ``"shah"``: Shah
        (2013), rotations from the leading singular vectors of the Kronecker
        sum, then the translations by least squares. ``"auto"``: both, each
        tested for reliability; the reliable one with the smaller cost wins.
    translation : {"resolve", "paper"}
        For Li's method: re-solve the translations with the projected
        rotations (default, more accurate) or keep eq. (6)'s.

    Raises
    ------
    ValueError
        For invalid input, or when ``"auto"`` finds neither method reliable.
    """
    _check_choice("method", method, AX_YB_METHODS)
    _check_choice("translation", translation, TRANSLATION_MODES)
    A = as_poses("A", A)
    B = as_poses("B", B)
    if A.shape[0] != B.shape[0]:
        message = f"A and B must have the same number of measurements, got {A.shape[0]}, {B.shape[0]}"
        raise ValueError(message)
    if A.shape[0] < 3:
        raise ValueError(f"AX=YB needs at least 3 measurements, got {A.shape[0]}")
    solution = _to_solution(_core.solve_ax_yb(A, B, method, translation), "AX=YB")
    _warn_about(solution)
    return solution


def solve_dk(A, B, C, *, fixed: Optional[Sequence[str]] = None, method: str = "auto",
             translation: str = "resolve") -> Registration:
    """Degradation-Kronecker solve of ``A_i X = Y B_i Z C_i`` (paper, Section 3).

    Each lock group reduces the problem to ``AX = YB``: 'C' (parallel
    manipulator locked) gives ``A X_t = Y B``; 'B' (serial robot locked) gives
    ``A X = Y_t C``; 'A' (tracker-side pose constant) gives ``B^-1 W = Z C``.
    Any two groups of different kinds determine X, Y, Z; the unknown that two
    groups give in two ways (Z for 'C' with 'B', as in the paper) takes the
    candidate with the smaller selection cost on all measurements.

    Parameters
    ----------
    A, B, C : array_like, shape (n, 4, 4)
        ``A_i``: marker -> tracker; ``B_i``: serial flange -> serial base;
        ``C_i``: tool (platform) -> parallel-manipulator base.
    fixed : sequence of str, optional
        Per measurement 'C', 'B', 'A' or '' (which transform was held
        constant). Detected from the data when omitted.
    method, translation
        How each group's AX=YB is solved, see :func:`solve_ax_yb`.

    Returns
    -------
    Registration
        With ``method="dk"``; ``details`` holds the candidate that won, the
        per-group AX=YB solutions and the groups' motion.
    """
    _check_choice("method", method, AX_YB_METHODS)
    _check_choice("translation", translation, TRANSLATION_MODES)
    A, B, C, labels = validate_inputs(A, B, C, fixed)
    motions = check_groups_for_dk(labels, B, C)
    start = time.perf_counter()
    result = _core.solve_dk(A, B, C, _label_string(labels), method, translation)
    elapsed = time.perf_counter() - start
    return _finish(A, B, C, labels, motions, result, elapsed)


def _label_string(labels) -> str:
    """Lock labels as the core reads them: one character per measurement."""
    return "".join(l or " " for l in labels)


def _finish(A, B, C, labels, motions, result, elapsed) -> Registration:
    """The Registration of a core D-K result (shared with solve_dk_batch)."""
    groups = {}
    for sub in result.subproblems:
        where = f"group '{sub.group}' (measurements {format_indices(sub.indices)})"
        groups[sub.group] = _to_solution(sub.solution, where)
        _warn_about(groups[sub.group], stacklevel=4)
    X, Y, Z = np.array(result.X), np.array(result.Y), np.array(result.Z)
    message = "; ".join([f"D-K candidate {result.choice}"] + [g.message for g in groups.values()])
    details = {"choice": result.choice, "selection_cost": float(result.selection_cost),
               "groups": groups, "fixed": labels, "motion": motions}
    return make_registration(A, B, C, X, Y, Z, method="dk", message=message,
                             solve_time_s=elapsed, details=details)

