"""The result types every solver returns, built from the core's result structs."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Optional, Tuple

import numpy as np

from hybridreg import _core
from hybridreg._values import Value
from hybridreg.errors import GaugeWarning, HybridregWarning
from hybridreg.verdict import Verdict

if TYPE_CHECKING:
    from hybridreg.solve_info import DkInfo, FitInfo, MlInfo, PnInfo
    from hybridreg.uncertainty import Observability

# Lock groups and their motion (the core's thresholds, see cpp/include/hybridreg/groups.hpp).
DETECT_ROTATION_DEG = float(_core.DETECT_ROTATION_DEG)
DETECT_TRANSLATION_FRACTION = float(_core.DETECT_TRANSLATION_FRACTION)
MIN_GROUP_SIZE = int(_core.MIN_GROUP_SIZE)
MIN_ROTATION_DEG = float(_core.MIN_ROTATION_DEG)
MIN_AXIS_SPREAD_DEG = float(_core.MIN_AXIS_SPREAD_DEG)
WEAK_ROTATION_DEG = float(_core.WEAK_ROTATION_DEG)
WEAK_AXIS_SPREAD_DEG = float(_core.WEAK_AXIS_SPREAD_DEG)
WEAK_SECOND_AXIS_FRACTION = float(_core.WEAK_SECOND_AXIS_FRACTION)
MIN_PLANE_FRACTION = float(_core.MIN_PLANE_FRACTION)
WEAK_PLANE_FRACTION = float(_core.WEAK_PLANE_FRACTION)

_WARNING_CLASSES = {
    _core.WarningKind.hybridreg: HybridregWarning,
    _core.WarningKind.gauge: GaugeWarning,
}


@dataclass(frozen=True, eq=False)
class Registration(Value):
    """A registration of a hybrid robot, ``A_i X = Y B_i Z C_i``.

    Frames: ``A_i`` maps the tool marker to the tracker, ``B_i`` the serial
    robot's flange to its base, ``C_i`` the parallel manipulator's moving
    platform (the tool) to its base. The unknowns are

    - ``X``: tool (parallel-manipulator platform) frame -> marker frame,
    - ``Y``: serial-robot base frame -> tracker frame,
    - ``Z``: parallel-manipulator base frame -> serial-robot flange frame,

    each a 4x4 rigid transform with translations in the input's length unit.

    A Registration is a value: its arrays are read-only, ``==`` compares
    every field by value (arrays element by element, NaN equal to NaN, so a
    copy equals the original), and it is not hashable (``__hash__`` is None:
    it holds arrays). ``repr`` gives the method, the verdict, X, Y, Z in
    short and the cost.

    Attributes
    ----------
    X, Y, Z : ndarray, shape (4, 4)
        The solution.
    rotation_residuals : ndarray, shape (n,)
        ``||R_A R_X - R_Y R_B R_Z R_C||_F`` per measurement (paper eq. 7).
    rotation_residuals_deg : ndarray, shape (n,)
        The same misfit as a rotation angle, degrees.
    translation_residuals : ndarray, shape (n,)
        Norm of the translation misfit (eq. 7), input length unit.
    cost : float
        The paper's eq. (10): sum of the squared 12 entries over all
        measurements, unweighted.
    method : str
        ``"ml"`` (:func:`hybridreg.solve`), ``"pn"`` (:func:`hybridreg.solve_pn`)
        or ``"dk"`` (:func:`hybridreg.solve_dk`).
    message : str
        What the solver did and anything the user must know (for D-K: which
        AX=YB method solved each group, which candidate won, dropped
        directions).
    solve_time_s : float
        Wall time of the solve in the core, seconds.
    fixed : ndarray of str, shape (n,)
        The lock label of each measurement that the solve used ('C', 'B',
        'A' or '' for none): the given ``fixed``, or the detected groups.
    converged : bool
        False when an iterative solver stopped without converging; always
        True for the closed-form D-K.
    iterations : int
        Solver iterations: PN's Levenberg-Marquardt iterations, ML's
        Gauss-Newton steps, over every fit after the start (0 for D-K).
    initial_cost : float
        Cost (eq. 10) at the starting point (equal to ``cost`` for D-K).
    weights : tuple of float
        ``(w_rot, w_trans)`` multiplying the rotation and translation rows of
        PN's residual: PN's final weights; for ML the inverse of the residuals'
        sigmas (the weights of the error-bar analysis); (1, 1) for D-K.
    standardized_residuals : ndarray, shape (n,), optional
        PN and ML: each measurement's residual in units of its noise. PN:
        ``sqrt(|r_rot|^2 / sigma_rot^2 + |r_trans|^2 / sigma_trans^2)``; ML:
        the square root of its outlier-test statistic. None for D-K.
    outliers : tuple of int
        The measurements flagged as outliers (and down-weighted by a robust
        loss, if any): PN, those whose squared standardised residual exceeds
        ``pn.outlier_chi_square`` (chi-square(6), 99.9 %); ML, those its
        test rejected at a family-wise 5 %; D-K assesses none.
    covariance : ndarray, shape (18, 18), optional
        PN and ML: covariance of the estimate in the tangent space
        ``[phi_X, rho_X, phi_Y, rho_Y, phi_Z, rho_Z]`` (see
        ``hybridreg.uncertainty``): rotation vectors in radians,
        right-multiplied (source frames: tool, serial base, parallel base),
        translations added (target frames: marker, tracker, flange), input
        length unit. None for D-K.
    rotation_std_deg : ndarray, shape (3, 3), optional
        PN and ML: rows X, Y, Z; standard deviation of the rotation about each
        axis of the source frame, degrees. inf where the data do not
        determine it.
    translation_std : ndarray, shape (3, 3), optional
        PN and ML: rows X, Y, Z; standard deviation of each translation
        component, input length unit. inf where the data do not determine it.
    observability : hybridreg.uncertainty.Observability, optional
        PN and ML: singular values, condition number, undetermined directions
        in words and the gauge rule that was applied.
    verdict : hybridreg.verdict.Verdict
        Whether the answer can be trusted: ``verdict.ok``, or its findings
        (docs/faults.md), each also given as a warning.
    dk : hybridreg.solve_info.DkInfo, optional
        D-K only: the lock groups' AX=YB solutions and motion, and the
        candidate that won.
    pn : hybridreg.solve_info.PnInfo, optional
        PN only: the start, the objective, the reweightings, the polish, the
        sigmas, the gauge rule, the timings.
    ml : hybridreg.solve_info.MlInfo, optional
        ML only: the start, the noise per stream, the fits, the outlier
        screen, the group poses, the gauge rule, the timings.
    fit : hybridreg.solve_info.FitInfo, optional
        A property: ``pn`` or ``ml``, whichever is set (what they share: the
        start, the objective, the gauge rule, the noise behind the error
        bars, the timings); None for D-K.
    """

    X: np.ndarray
    Y: np.ndarray
    Z: np.ndarray
    rotation_residuals: np.ndarray
    rotation_residuals_deg: np.ndarray
    translation_residuals: np.ndarray
    cost: float
    method: str
    message: str
    solve_time_s: float
    fixed: np.ndarray
    converged: bool = True
    iterations: int = 0
    initial_cost: float = float("nan")
    weights: Tuple[float, float] = (1.0, 1.0)
    standardized_residuals: Optional[np.ndarray] = None
    outliers: Tuple[int, ...] = ()
    covariance: Optional[np.ndarray] = None
    rotation_std_deg: Optional[np.ndarray] = None
    translation_std: Optional[np.ndarray] = None
    observability: Optional[Observability] = None
    verdict: Verdict = Verdict()
    dk: Optional[DkInfo] = None
    pn: Optional[PnInfo] = None
    ml: Optional[MlInfo] = None

    @property
    def fit(self) -> Optional[FitInfo]:
        """What PN and ML share (``pn`` or ``ml``), None for D-K."""
        return self.pn if self.pn is not None else self.ml

    def __repr__(self) -> str:
        lines = [
            f"Registration(method={self.method!r}, n={len(self.rotation_residuals)}, "
            f"verdict: {self.verdict}, cost={self.cost:.6g}"
        ]
        for name, T, row in zip("XYZ", (self.X, self.Y, self.Z), range(3)):
            angle = repr_angle_deg(T[:3, :3])
            t = ", ".join(f"{v:.6g}" for v in T[:3, 3])
            bars = ""
            if self.rotation_std_deg is not None and self.translation_std is not None:
                bars = (
                    f" (std <= {np.max(self.rotation_std_deg[row]):.2g} deg, "
                    f"{np.max(self.translation_std[row]):.2g})"
                )
            lines.append(f"  {name}: rotation {angle:.6g} deg, translation [{t}]{bars}")
        return "\n".join(lines) + ")"


def repr_angle_deg(R: np.ndarray) -> float:
    """The rotation angle of R, degrees (for the results' reprs only)."""
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))


@dataclass(frozen=True, eq=False)
class AxYbSolution(Value):
    """Solution of ``A_i X = Y B_i`` (one lock group of the hybrid problem).

    Attributes
    ----------
    X, Y : ndarray, shape (4, 4)
        The solution; for ``A`` = tracker_from_marker and ``B`` =
        base_from_flange, ``X`` = marker_from_flange and ``Y`` =
        tracker_from_base.
    method : str
        ``"li"`` (joint Kronecker, paper eq. 6) or ``"shah"`` (rotation first):
        the method that produced ``X`` and ``Y``.
    li_singular_values : ndarray, shape (6,)
        Singular values of Li's raw R_X block (first 3) and R_Y block; all 1
        for noise-free data.
    shah_gap : float
        ``(s1 - s2) / s1`` of Shah's Kronecker sum; near 0 when the rotations
        do not determine the solution.
    rank_deficiency : int
        Directions of the translation solve that the data do not determine
        (dropped; the minimum-norm solution is returned).
    cost : float
        Dimensionless sub-problem cost (README, Conventions).
    li_reliable, shah_reliable : bool
        Whether each method's reliability test passed.
    message : str
        A sentence on the above.
    """

    X: np.ndarray
    Y: np.ndarray
    method: str
    li_singular_values: np.ndarray
    shah_gap: float
    rank_deficiency: int
    cost: float
    li_reliable: bool
    shah_reliable: bool
    message: str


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
    their sub-problem are refused (ValueError) by the D-K solve instead.
    """

    rotation_extent_deg: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    translation_extent: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    assessment: str = "ok"
    notes: Tuple[str, ...] = ()


def chain_fields(solution, residuals) -> dict:
    """The fields every solver's Registration takes from the core: the answer's X, Y, Z and
    its per-measurement residuals (eqs. 7 and 10)."""
    return {
        "X": np.array(solution.X),
        "Y": np.array(solution.Y),
        "Z": np.array(solution.Z),
        "rotation_residuals": residuals.rotation,
        "rotation_residuals_deg": residuals.rotation_deg,
        "translation_residuals": residuals.translation,
        "cost": residuals.cost,
    }


def emit(core_warnings, stacklevel: int) -> None:
    """Warn with the core's warnings (stacklevel counted from the caller)."""
    for warning in core_warnings:
        warnings.warn(warning.message, _WARNING_CLASSES[warning.kind], stacklevel=stacklevel + 1)


def warning_texts(core_warnings) -> Tuple[str, ...]:
    return tuple(warning.message for warning in core_warnings)


def labels_array(text: str) -> np.ndarray:
    """The core's label string (one character per measurement, ' ' for none) as '<U1'."""
    # UTF-32 code units are '<U1' items; NUL is numpy's empty string.
    return np.frombuffer(text.replace(" ", "\0").encode("utf-32-le"), dtype="<U1").copy()
