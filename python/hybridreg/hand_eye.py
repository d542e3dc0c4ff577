"""Two devices, hand-eye ``A_i X = Y B_i``: the answer with its error bars and its verdict.

Two devices are the hybrid model's lock group 'C' (``A X_t = Y B``, README
Conventions) with C the identity, so the core's model-free consistency
checks of that group are the hand-eye checks, and the diagnosis tries A's
and B's suspects (:func:`hybridreg.diagnosis.diagnose_hand_eye`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from hybridreg import _core
from hybridreg._values import Value
from hybridreg.diagnosis import (
    AX_YB_FIT,
    QUAT_ORDERS,
    Suspect,
    ax_yb_medians,
    diagnose_hand_eye,
    hand_eye_streams,
    stream_corrections,
)
from hybridreg.dk import ax_yb_solution, dk_options
from hybridreg.findings import assess
from hybridreg.registration import AxYbSolution, emit, repr_angle_deg
from hybridreg.verdict import Finding, Verdict, group_consistency, warn

# The one lock group of two devices, by name in the findings.
_GROUP_NAMES = {"C": "the A X = Y B data"}
_ANSWER_MISFIT_FIX = (
    "with few poses the data's own fit can absorb a fault: check each stream's frame "
    "direction, quaternion order, length unit and pairing (docs/faults.md), and measure more "
    "poses"
)


@dataclass(frozen=True, eq=False)
class HandEyeRegistration(Value):
    """A hand-eye registration ``A_i X = Y B_i``: a value (compares by value, not
    hashable, arrays read-only; registration.py's ``Value``).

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
        ``"refined"``: the weighted fit (the default), or ``"ax_yb"``: the
        closed form (``closed_form.method`` says Li's or Shah's).
    closed_form : AxYbSolution
        The closed-form solve, the fit's start.
    rotation_std_deg, translation_std : ndarray, shape (2, 3)
        Rows X, Y: one standard deviation about each axis of the source frame
        (degrees) and of each translation component (input length unit);
        NaN when the data do not determine every direction.
    covariance : ndarray, shape (12, 12)
        Of ``[phi_X, rho_X, phi_Y, rho_Y]`` in the project's tangent space
        (rotation vectors right-multiplied, radians; translations added).
    noise : tuple of float
        The residuals' noise per component the weights came from: rotation
        (degrees) and translation (input length unit).
    converged : bool
        The fit converged (True for the closed form).
    iterations : int
        The fit's steps.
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
    rotation_std_deg: np.ndarray
    translation_std: np.ndarray
    covariance: np.ndarray
    noise: Tuple[float, float]
    converged: bool
    iterations: int
    verdict: Verdict
    message: str

    def __repr__(self) -> str:
        lines = [
            f"HandEyeRegistration(method={self.method!r}, n={len(self.rotation_residuals_deg)}, "
            f"verdict: {self.verdict}"
        ]
        for row, (name, T) in enumerate((("X", self.X), ("Y", self.Y))):
            t = ", ".join(f"{v:.6g}" for v in T[:3, 3])
            lines.append(
                f"  {name}: rotation {repr_angle_deg(T[:3, :3]):.6g} deg, translation [{t}] "
                f"(std <= {np.nanmax(self.rotation_std_deg[row]):.2g} deg, "
                f"{np.nanmax(self.translation_std[row]):.2g})"
            )
        return "\n".join(lines) + ")"


def hand_eye_verdict(A, B, outcome) -> Verdict:
    """The verdict of a hand-eye answer from the core's outcome (its checks of the data,
    the fit's convergence and covariance, the closed form's warnings)."""
    kinds = _core.WarningKind
    weak = [w.message for w in outcome.warnings if w.kind == kinds.hybridreg]
    gauge = [w.message for w in outcome.warnings if w.kind == kinds.gauge]
    undetermined = None
    if gauge or not outcome.result.covariance_ok:
        undetermined = Finding(
            "undetermined",
            "undetermined: "
            + ("; ".join(gauge) or "the data do not determine every direction of X and Y")
            + " (no error bars)",
            "rotate the robot about at least two different axes between poses",
            True,
        )
    verdict = assess(
        A,
        B,
        None,
        given_fixed=None,
        consistency=outcome.consistency,
        converged=outcome.result.converged,
        iterations=outcome.result.iterations,
        undetermined=undetermined,
        weak=weak,
        diagnose_groups=lambda groups: diagnose_hand_eye(A, B, consistency=groups),
        group_names=_GROUP_NAMES,
    )
    # Two devices have no other groups and no outlier screen: an answer that misfits data
    # which passed their checks means a fault the data's own fit absorbed (few poses).
    findings = tuple(
        dataclasses.replace(f, fix=_ANSWER_MISFIT_FIX) if f.code == "answer_misfit" else f
        for f in verdict.findings
    )
    return dataclasses.replace(verdict, findings=findings)


def _options(method: str, translation: str, refine: bool):
    options = _core.HandEyeOptions()
    options.closed_form = dk_options(method, translation).ax_yb
    options.refine = bool(refine)
    return options


def solve_hand_eye(
    A, B, *, refine: bool = True, method: str = "auto", translation: str = "resolve"
) -> HandEyeRegistration:
    """Solve the hand-eye problem ``A_i X = Y B_i``: the closed form refined by a weighted
    fit, with error bars and a verdict.

    The fit (on Ceres, in the core) minimises the rotation-vector and translation
    residuals of ``A_i X`` against ``Y B_i``, the rotation rows weighted by
    1 / sigma_rot and the translation rows by 1 / sigma_trans, both estimated
    from the residuals (re-estimated until they settle); the error bars are its
    first-order covariance.

    Parameters
    ----------
    A, B : array_like, shape (n, 4, 4)
        Measured rigid transforms, n >= 3: ``A_i`` marker -> tracker (target
        -> camera), ``B_i`` flange -> robot base.
    refine : bool
        False: the closed form alone (its error bars from the same weights).
    method, translation
        The closed form that starts the fit, see :func:`hybridreg.solve_ax_yb`.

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
    poses = hand_eye_streams(A, B)
    A, B = poses["A"], poses["B"]
    outcome = _core.solve_hand_eye(A, B, _options(method, translation, refine))
    emit(outcome.warnings, stacklevel=2)
    result = outcome.result
    verdict = hand_eye_verdict(A, B, outcome)
    std = np.sqrt(np.diag(result.covariance)).reshape(2, 2, 3)  # X, Y; rotation, translation
    registration = HandEyeRegistration(
        X=np.array(result.X),
        Y=np.array(result.Y),
        rotation_residuals_deg=np.array(outcome.residuals.rotation_deg),
        translation_residuals=np.array(outcome.residuals.translation),
        method="refined" if result.refined else "ax_yb",
        closed_form=ax_yb_solution(outcome.closed_form.fields),
        rotation_std_deg=np.degrees(std[:, 0]),
        translation_std=std[:, 1],
        covariance=np.array(result.covariance),
        noise=(result.rotation_noise_deg, result.translation_noise),
        converged=result.converged,
        iterations=result.iterations,
        verdict=verdict,
        message=outcome.message,
    )
    warn(verdict, stacklevel=2)
    return registration


def diagnose_hand_eye_logs(load, data, read_as) -> Optional[Suspect]:
    """The fault of a camera or robot log that explains data whose clock offset was estimated.

    The offset's fine step minimises the AX = YB misfit, so on a faulty log it
    lands off the true offset, and the fixed data, still paired at that
    offset, fail the checks too. Here each stream's suspect (inverted, the
    other quaternion order) is applied to its log before pairing:
    ``load(fix_poses)`` reads the logs again with ``fix_poses`` (see
    :func:`hybridreg.load_streams`), so the offset is estimated from the
    fixed logs. ``data``: the dataset as loaded; ``read_as``: per stream, the
    quaternion order its log is read in. Of the suspects after which the
    checks pass, the one with the smallest residuals is returned (naming the
    other stream's inversion too when that passes as well), None when none does.
    """
    before = _medians(data.A, data.B)
    explained = []
    for stream in ("A", "B"):
        was = read_as.get(stream, "wxyz")
        other = QUAT_ORDERS[1 - QUAT_ORDERS.index(was)]
        for fault, detail, fix, option in (
            ("inverted", "", stream_corrections([stream]), f"--invert {stream}"),
            (
                "quaternion_order",
                other,
                stream_corrections(quat_order={stream: other}, read_as=read_as),
                f"--quat-order {stream}={other}",
            ),
        ):
            try:
                fixed = load(fix)
            except ValueError:
                continue
            poses = hand_eye_streams(fixed.A, fixed.B)
            groups, _ = _core.check_consistency(
                poses["A"], poses["B"], poses["C"], ["C"] * len(fixed.A)
            )
            if all(g.ok for g in group_consistency(groups)):
                after = _medians(fixed.A, fixed.B)
                fit = f"{AX_YB_FIT}, the clock offset re-estimated,"
                suspect = Suspect(stream, fault, detail, before, after, option, (), fit)
                explained.append(((after[1], after[0]), suspect))
    if not explained:
        return None
    explained.sort(key=lambda pair: pair[0])
    suspect = explained[0][1]
    others = [s.fix for _, s in explained[1:] if s.fault == suspect.fault == "inverted"]
    return dataclasses.replace(suspect, or_instead=others[0]) if others else suspect


def _medians(A, B) -> Tuple[float, float]:
    poses = hand_eye_streams(A, B)
    return ax_yb_medians(poses["A"], poses["B"], poses["C"], None)
