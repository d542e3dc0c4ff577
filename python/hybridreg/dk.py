"""Closed-form solvers: AX = YB and the Degradation-Kronecker (D-K) method."""

from __future__ import annotations

from typing import Dict, Optional, Tuple

from hybridreg import _core
from hybridreg._validate import Labels, as_array, as_labels, check_choice
from hybridreg._values import build
from hybridreg.findings import dk_verdict
from hybridreg.registration import AxYbSolution, GroupDiversity, Registration, emit
from hybridreg.solve_info import DkInfo
from hybridreg.verdict import Verdict, warn

# "translations" is a result, not a choice: kAuto's answer when both streams only translate.
AX_YB_METHODS = tuple(m for m in _core.AxYbMethod.__members__ if m != "translations")
TRANSLATION_MODES = tuple(_core.TranslationMode.__members__)


# The core's options per (method, translation), shared by every call (the core only reads
# them): building them took 3 of the 22 us of a public AX=YB call and 6 of D-K's 113 us
# (bench/compare.py --sizes 20 --budget 0.3 at load 4.4, two runs each way).
_OPTIONS: Dict[Tuple[str, str], _core.DkOptions] = {}


def dk_options(method: str, translation: str) -> _core.DkOptions:
    """The core's D-K options from the method and translation arguments."""
    key = (method, translation)
    if isinstance(method, str) and isinstance(translation, str) and key in _OPTIONS:
        return _OPTIONS[key]
    check_choice("method", method, AX_YB_METHODS)
    check_choice("translation", translation, TRANSLATION_MODES)
    options = _core.DkOptions()
    options.ax_yb.method = getattr(_core.AxYbMethod, method)
    options.ax_yb.translation = getattr(_core.TranslationMode, translation)
    _OPTIONS[key] = options
    return options


def ax_yb_solution(fields: dict) -> AxYbSolution:
    """The AxYbSolution of the core's field dict (AxYbReport.fields)."""
    return build(AxYbSolution, fields)


def dk_registration(outcome: _core.DkOutcome, verdict: Verdict) -> Registration:
    """The Registration of a core D-K outcome, with its verdict."""
    fields = outcome.fields
    info = fields["dk"]
    info["groups"] = {k: ax_yb_solution(v) for k, v in info["groups"].items()}
    info["motion"] = {k: build(GroupDiversity, v) for k, v in info["motion"].items()}
    fields["dk"] = build(DkInfo, info)
    fields["verdict"] = verdict
    return build(Registration, fields)


def outcome_verdict(outcome: _core.DkOutcome, A, B, C, given_fixed) -> Verdict:
    """The verdict of a core D-K outcome on its data (given_fixed: the labels given)."""
    return dk_verdict(
        outcome.consistency, outcome.mislabels, outcome.warnings, A, B, C, given_fixed
    )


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
    options = dk_options(method, translation).ax_yb
    outcome = _core.solve_ax_yb(as_array("A", A), as_array("B", B), options)
    emit(outcome.warnings, stacklevel=2)
    return ax_yb_solution(outcome.report.fields)


def solve_dk(
    A,
    B,
    C,
    *,
    fixed: Optional[Labels] = None,
    method: str = "auto",
    translation: str = "resolve",
) -> Registration:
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
        With ``method="dk"``; ``dk`` (:class:`hybridreg.solve_info.DkInfo`)
        holds the candidate that won, the per-group AX=YB solutions and the
        groups' motion.

    Warns
    -----
    HybridregWarning
        When a group's motion is weak or an AX=YB method's reliability test
        failed.
    GaugeWarning
        When a group's translations leave directions undetermined.
    """
    options = dk_options(method, translation)
    A, B, C = as_array("A", A), as_array("B", B), as_array("C", C)
    labels = as_labels(fixed)
    outcome = _core.solve_dk(A, B, C, labels, options)
    emit(outcome.warnings, stacklevel=2)
    reg = dk_registration(outcome, outcome_verdict(outcome, A, B, C, labels))
    warn(reg.verdict, stacklevel=2)
    return reg
