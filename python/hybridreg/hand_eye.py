"""Two devices, hand-eye ``A_i X = Y B_i``: the answer with its error bars and its verdict.

Two devices are the hybrid model's lock group 'C' (``A X_t = Y B``, README
Conventions) with C the identity, so the core's model-free consistency
checks of that group are the hand-eye checks, and the diagnosis tries A's
and B's suspects (:func:`hybridreg.diagnosis.diagnose_hand_eye`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from hybridreg import _core
from hybridreg.diagnosis import diagnose_hand_eye, hand_eye_streams
from hybridreg.dk import dk_options
from hybridreg.findings import assess
from hybridreg.registration import AxYbSolution, ax_yb_solution, emit, warning_texts
from hybridreg.verdict import Verdict, warn

# The one lock group of two devices, by name in the findings.
_GROUP_NAMES = {"C": "the A X = Y B data"}


@dataclass(frozen=True)
class HandEyeRegistration:
    """A hand-eye registration ``A_i X = Y B_i``.

    For ``A_i`` = tracker_from_marker (camera_from_target) and ``B_i`` =
    base_from_flange: ``X`` = marker_from_flange, ``Y`` = tracker_from_base
    (docs/streams.md names them in OpenCV's words).

    Attributes
    ----------
    X, Y : ndarray, shape (4, 4)
        The answer, translations in the input's length unit.
    rotation_residuals_deg, translation_residuals : ndarray, shape (n,)
        ``A_i X`` against ``Y B_i``: rotation angle (degrees) and translation
        norm (input length unit).
    method : str
        ``"ax_yb"``: the closed form (``closed_form.method`` says Li's or Shah's).
    closed_form : AxYbSolution
        The closed-form solve.
    rotation_std_deg, translation_std : ndarray, shape (2, 3), optional
        Rows X, Y: one standard deviation about each axis of the source frame
        (degrees) and of each translation component (input length unit);
        None when the analysis failed.
    verdict : Verdict
        ``ok``, or the findings (docs/faults.md), each also a warning.
    message : str
        What the solver did.
    """

    X: np.ndarray
    Y: np.ndarray
    rotation_residuals_deg: np.ndarray
    translation_residuals: np.ndarray
    method: str
    closed_form: AxYbSolution
    rotation_std_deg: Optional[np.ndarray]
    translation_std: Optional[np.ndarray]
    verdict: Verdict
    message: str


def hand_eye_verdict(A, B, consistency, weak=(), converged=True, iterations=0) -> Verdict:
    """The verdict of a hand-eye answer from the core's checks of its data."""
    return assess(
        A,
        B,
        None,
        given_fixed=None,
        consistency=consistency,
        converged=converged,
        iterations=iterations,
        weak=list(weak),
        diagnose_groups=lambda groups: diagnose_hand_eye(A, B, consistency=groups),
        group_names=_GROUP_NAMES,
    )


def solve_hand_eye(
    A, B, *, method: str = "auto", translation: str = "resolve"
) -> HandEyeRegistration:
    """Solve the hand-eye problem ``A_i X = Y B_i``, with error bars and a verdict.

    Parameters
    ----------
    A, B : array_like, shape (n, 4, 4)
        Measured rigid transforms, n >= 3: ``A_i`` marker -> tracker (target
        -> camera), ``B_i`` flange -> robot base.
    method, translation
        The closed form, see :func:`hybridreg.solve_ax_yb`.

    Returns
    -------
    HandEyeRegistration
        Its verdict says whether the data fit the model at all (an inverted
        log, the other quaternion order, another length unit or readings
        paired off by one do not) and names the stream and fault.

    Raises
    ------
    ValueError
        For invalid input, or when the closed form finds neither method reliable.
    """
    from hybridreg.uncertainty import hand_eye_error_bars

    poses = hand_eye_streams(A, B)
    A, B, identities = poses["A"], poses["B"], poses["C"]
    outcome = _core.solve_ax_yb(A, B, dk_options(method, translation).ax_yb)
    emit(outcome.warnings, stacklevel=2)
    closed_form = ax_yb_solution(outcome.report)
    consistency, _ = _core.check_consistency(A, B, identities, ["C"] * len(A))
    residuals = _core.compute_residuals(A, B, identities, closed_form.X, closed_form.Y, np.eye(4))
    bars = hand_eye_error_bars(A, B, closed_form.X, closed_form.Y)
    verdict = hand_eye_verdict(A, B, consistency, weak=warning_texts(outcome.warnings))
    result = HandEyeRegistration(
        X=np.array(closed_form.X),
        Y=np.array(closed_form.Y),
        rotation_residuals_deg=np.asarray(residuals.rotation_deg),
        translation_residuals=np.asarray(residuals.translation),
        method="ax_yb",
        closed_form=closed_form,
        rotation_std_deg=None if bars is None else bars.rotation_std_deg,
        translation_std=None if bars is None else bars.translation_std,
        verdict=verdict,
        message=closed_form.message,
    )
    warn(verdict, stacklevel=2)
    return result
