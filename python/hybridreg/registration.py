"""The result types every solver returns, built from the core's result structs."""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Tuple

import numpy as np

from hybridreg import _core
from hybridreg.errors import GaugeWarning, HybridregWarning
from hybridreg.verdict import Verdict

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
# Enum int value -> name (pybind11's .name and enum hashing are slow lookups).
_AX_YB_METHOD_NAMES = {int(value): name for name, value in _core.AxYbMethod.__members__.items()}


@dataclass(frozen=True)
class Registration:
    """A registration of a hybrid robot, ``A_i X = Y B_i Z C_i``.

    Frames: ``A_i`` maps the tool marker to the tracker, ``B_i`` the serial
    robot's flange to its base, ``C_i`` the parallel manipulator's moving
    platform (the tool) to its base. The unknowns are

    - ``X``: tool (parallel-manipulator platform) frame -> marker frame,
    - ``Y``: serial-robot base frame -> tracker frame,
    - ``Z``: parallel-manipulator base frame -> serial-robot flange frame,

    each a 4x4 rigid transform with translations in the input's length unit.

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
        ``"ml"`` (:func:`hybridreg.solve`), ``"pn"`` or ``"dk"``.
    message : str
        What the solver did and anything the user must know (for D-K: which
        AX=YB method solved each group, which candidate won, dropped
        directions).
    solve_time_s : float
        Wall time of the solve in the core, seconds.
    converged : bool
        False when an iterative solver stopped without converging; always
        True for the closed-form D-K.
    iterations : int
        Solver iterations (0 for D-K).
    initial_cost : float
        Cost (eq. 10) at the starting point (equal to ``cost`` for D-K).
    weights : tuple of float
        ``(w_rot, w_trans)`` multiplying the rotation and translation rows.
    details : dict
        Method-specific diagnostics (see the README).
    covariance : ndarray, shape (18, 18), optional
        PN only: covariance of the estimate in the tangent space
        ``[phi_X, rho_X, phi_Y, rho_Y, phi_Z, rho_Z]`` (see
        ``hybridreg.uncertainty``): rotation vectors in radians,
        right-multiplied (source frames: tool, serial base, parallel base),
        translations added (target frames: marker, tracker, flange), input
        length unit. Scaled by the noise estimated from the residuals.
    rotation_std_deg : ndarray, shape (3, 3), optional
        PN only: rows X, Y, Z; standard deviation of the rotation about each
        axis of the source frame, degrees. inf where the data do not
        determine it.
    translation_std : ndarray, shape (3, 3), optional
        PN only: rows X, Y, Z; standard deviation of each translation
        component, input length unit. inf where the data do not determine it.
    observability : hybridreg.uncertainty.Observability, optional
        ML and PN only: singular values, condition number, undetermined directions
        in words and the gauge rule that was applied.
    noise : dict, optional
        :func:`hybridreg.solve` only: the sensor noise per stream 'A',
        'B', 'C', as (rotation deg, translation in the length unit), or the
        proportion of the nominal values for ``noise_model="relative"``.
    verdict : hybridreg.verdict.Verdict
        Whether the answer can be trusted: ``verdict.ok``, or its findings
        (docs/faults.md), each also given as a warning.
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
    converged: bool = True
    iterations: int = 0
    initial_cost: float = float("nan")
    weights: Tuple[float, float] = (1.0, 1.0)
    standardized_residuals: Optional[np.ndarray] = None
    outliers: Tuple[int, ...] = ()
    details: Dict[str, Any] = field(default_factory=dict)
    covariance: Optional[np.ndarray] = None
    rotation_std_deg: Optional[np.ndarray] = None
    translation_std: Optional[np.ndarray] = None
    observability: Optional[Any] = None  # hybridreg.uncertainty.Observability
    noise: Optional[Dict[str, Any]] = None
    verdict: Verdict = Verdict()

    def __post_init__(self) -> None:
        # Results are values: freeze the arrays too.
        for value in (
            self.X,
            self.Y,
            self.Z,
            self.rotation_residuals,
            self.rotation_residuals_deg,
            self.translation_residuals,
            self.standardized_residuals,
            self.covariance,
            self.rotation_std_deg,
            self.translation_std,
        ):
            if isinstance(value, np.ndarray):
                value.setflags(write=False)


@dataclass(frozen=True)
class AxYbSolution:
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


def warning_texts(core_warnings) -> list:
    return [warning.message for warning in core_warnings]


def _builder(cls, arrays_read_only: bool = False, complete: bool = False):
    """cls(**values) for values from the core, missing fields at their defaults. It fills the
    instance's dict at once, where a frozen dataclass's __init__ sets each field by
    object.__setattr__ (measured by timeit: AxYbSolution 2.8 us against 0.4 us; a public D-K
    call builds five such objects). arrays_read_only: the values' arrays are the core's
    read-only views, so __post_init__, which only freezes arrays, is skipped (1.5 us of a
    public D-K call). complete: the core gives every field, so no defaults are set first."""
    defaults = {}
    factories = {}
    for f in dataclasses.fields(cls) if not complete else ():
        if f.default is not dataclasses.MISSING:
            defaults[f.name] = f.default
        elif f.default_factory is not dataclasses.MISSING:
            factories[f.name] = f.default_factory
    post_init = None if arrays_read_only else getattr(cls, "__post_init__", None)

    def build(values: dict):
        instance = object.__new__(cls)
        state = instance.__dict__
        state.update(defaults)
        for name, factory in factories.items():
            state[name] = factory()
        state.update(values)
        if post_init is not None:
            post_init(instance)
        return instance

    return build


_new_ax_yb_solution = _builder(AxYbSolution, complete=True)
_new_group_diversity = _builder(GroupDiversity, complete=True)
_new_dk_registration = _builder(Registration, arrays_read_only=True)


def _ax_yb_from_fields(fields: dict) -> AxYbSolution:
    fields["method"] = _AX_YB_METHOD_NAMES[fields["method"]]
    return _new_ax_yb_solution(fields)


def ax_yb_solution(report) -> AxYbSolution:
    return _ax_yb_from_fields(report.fields)


def labels_array(text: str) -> np.ndarray:
    """The core's label string (one character per measurement, ' ' for none) as '<U1'."""
    # UTF-32 code units are '<U1' items; NUL is numpy's empty string.
    return np.frombuffer(text.replace(" ", "\0").encode("utf-32-le"), dtype="<U1").copy()


def dk_registration(outcome, verdict_of) -> Registration:
    """The Registration of a core D-K outcome; verdict_of(details) gives its verdict."""
    fields = outcome.fields
    details = fields["details"]
    fields["verdict"] = verdict_of(details)
    details["groups"] = {k: _ax_yb_from_fields(v) for k, v in details["groups"].items()}
    details["motion"] = {k: _new_group_diversity(v) for k, v in details["motion"].items()}
    return _new_dk_registration(fields)
