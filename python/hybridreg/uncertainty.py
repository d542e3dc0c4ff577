"""Observability, gauge fixing and error bars of a registration.

The analysis linearises PN's weighted residual (12 rows per measurement) at a
solution, in an 18-dimensional tangent space, in this order (``TANGENT_LABELS``)::

    [phi_X, rho_X, phi_Y, rho_Y, phi_Z, rho_Z]      (3 each)

``T (+) (phi, rho) = (R_T Exp(phi), t_T + rho)``: ``phi`` is a rotation vector
in radians, right-multiplied, so it is expressed in the transform's *source*
frame (X: tool, Y: serial base, Z: parallel base); ``rho`` is added to the
translation, in the transform's *target* frame (X: marker, Y: tracker, Z:
flange) and the input's length unit. (Ceres' ``EigenQuaternionManifold``
perturbs on the left by half a rotation vector ``delta``; ``phi = 2 R^T delta``.)

See docs/uncertainty.md for how to read the
results.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Dict, Optional, Sequence, Tuple, Union

import numpy as np

from hybridreg import _core
from hybridreg._validate import Labels, as_array, as_labels, is_positive
from hybridreg._values import Value

TANGENT_LABELS = tuple(
    f"{kind}_{T}.{axis}" for T in "XYZ" for kind in ("phi", "rho") for axis in "xyz"
)
# Relative singular value (column-scaled Jacobian) below which a direction is
# not determined, and below which it is reported as weak.
UNOBSERVABLE_TOLERANCE = float(_core.UNOBSERVABLE_TOLERANCE)
WEAK_TOLERANCE = float(_core.WEAK_TOLERANCE)
# A stream whose rotations all stay within this angle (degrees) of their mean
# is purely translating: its translational gauge is declared.
GAUGE_ROTATION_DEG = float(_core.GAUGE_ROTATION_DEG)
GAUGE_RULES = ("min_norm", "keep")
LOSSES = tuple(name for name in _core.PnLoss.__members__ if name != "none")

Gauge = Union[str, Tuple[str, Sequence[float]]]


@dataclass(frozen=True, eq=False)
class UnobservableDirection(Value):
    """A subspace of the tangent space that the data do not determine.

    Attributes
    ----------
    kind : str
        ``"tool gauge"`` (every rotation of C equal, e.g. a triglide),
        ``"base gauge"`` (every rotation of B equal), ``"tracker gauge"``
        (every rotation of A equal) or ``"numerical"`` (singular values below
        ``UNOBSERVABLE_TOLERANCE``).
    dimension : int
        Number of directions.
    directions : ndarray, shape (18, dimension)
        Orthonormal in column-scaled coordinates (``x * column_scale``); in
        natural units divide each row by ``Observability.column_scale``.
    description : str
        The directions in words.
    fixed_by_rule : bool
        True when a gauge rule chose the value (the tool gauge); otherwise the
        solver's values were kept and their standard deviations are inf.
    singular_values : ndarray
        Relative singular values (``"numerical"`` only; empty for gauges).
    """

    kind: str
    dimension: int
    directions: np.ndarray
    description: str
    fixed_by_rule: bool
    singular_values: np.ndarray


@dataclass(frozen=True, eq=False)
class Observability(Value):
    """What the data determine at a solution.

    Attributes
    ----------
    singular_values : ndarray, shape (18,)
        Of the weighted Jacobian with every column scaled to unit norm,
        relative to the largest, descending.
    condition_number : float
        Largest over smallest of them (inf when the smallest is 0).
    determined_singular_values : ndarray
        The same after removing every undetermined direction.
    determined_condition_number : float
        Largest over smallest of those: how well the rest is conditioned.
    column_scale : ndarray, shape (18,)
        Norms of the weighted Jacobian's columns (tangent order).
    unobservable : tuple of UnobservableDirection
        Every undetermined subspace.
    weak : tuple of str
        Determined but weak directions (relative singular value below
        ``WEAK_TOLERANCE``), in words with their singular values.
    rank_deficiency : int
        Number of undetermined directions.
    gauge_rule : str or None
        ``"min_norm"``, ``"prior_t_X"``, ``"prior_t_Z"`` or ``"keep"`` when
        the tool gauge is present, else None.
    message : str
        A summary in words.
    """

    singular_values: np.ndarray
    condition_number: float
    determined_singular_values: np.ndarray
    determined_condition_number: float
    column_scale: np.ndarray
    unobservable: Tuple[UnobservableDirection, ...]
    weak: Tuple[str, ...]
    rank_deficiency: int
    gauge_rule: Optional[str]
    message: str


@dataclass(frozen=True, eq=False)
class Uncertainty(Value):
    """Observability and error bars at a solution (see :func:`analyze_solution`).

    Attributes
    ----------
    covariance : ndarray, shape (18, 18)
        Covariance of the estimate in the tangent space (``TANGENT_LABELS``):
        radians and the input length unit. Along a gauge fixed by a rule it is
        the covariance given that rule; along any other undetermined
        direction it is zero and the standard deviations are inf.
    rotation_std_deg : ndarray, shape (3, 3)
        Rows X, Y, Z; standard deviation of the rotation about each axis of
        the source frame (tool, serial base, parallel base), degrees.
    translation_std : ndarray, shape (3, 3)
        Rows X, Y, Z; standard deviation of each translation component
        (marker, tracker, flange frame), input length unit.
    observability : Observability
    sigma_rot, sigma_trans : float
        Noise of the rotation entries (dimensionless) and of the translation
        components (length unit), estimated from the residuals.
    redundancy : tuple of float
        Degrees of freedom of the rotation and translation residuals.
    weights : tuple of float
        ``(w_rot, w_trans)`` of the residual that was linearised.
    objective : float
        ``sum_i rho(|r_i|^2)`` of that residual.
    """

    covariance: np.ndarray
    rotation_std_deg: np.ndarray
    translation_std: np.ndarray
    observability: Observability
    sigma_rot: float
    sigma_trans: float
    redundancy: Tuple[float, float]
    weights: Tuple[float, float]
    objective: float


def parse_gauge(gauge):
    """The core's GaugeRule and the prior (3,) from the gauge argument."""
    if isinstance(gauge, str):
        if gauge in GAUGE_RULES:
            return getattr(_core.GaugeRule, gauge), np.zeros(3)
    elif isinstance(gauge, (tuple, list)) and len(gauge) == 2 and gauge[0] in ("t_X", "t_Z"):
        try:
            prior = np.array(gauge[1], dtype=np.float64)
        except (TypeError, ValueError):
            prior = None
        if prior is None or prior.shape != (3,) or not np.isfinite(prior).all():
            message = (
                f"gauge prior {gauge[0]} must be 3 finite numbers (a translation in the "
                f"input's length unit), got {gauge[1]!r}"
            )
            raise ValueError(message)
        return getattr(_core.GaugeRule, f"prior_{gauge[0]}"), prior
    message = (
        f"gauge must be 'min_norm', 'keep', ('t_X', [x, y, z]) or ('t_Z', [x, y, z]), got {gauge!r}"
    )
    raise ValueError(message)


def make_observability(outcome, rule: str) -> Observability:
    """The Observability record of a core AnalysisOutcome."""
    analysis, words = outcome.analysis, outcome.observability
    subspaces = []
    for sub, description in zip(analysis.unobservable, words.descriptions):
        numerical = sub.kind == "numerical"
        subspaces.append(
            UnobservableDirection(
                kind="numerical" if numerical else f"{sub.kind} gauge",
                dimension=sub.directions.shape[1],
                directions=sub.directions,
                description=description,
                fixed_by_rule=sub.fixed_by_rule,
                singular_values=sub.singular_values if numerical else np.zeros(0),
            )
        )
    return Observability(
        singular_values=analysis.singular_values.ravel(),
        condition_number=analysis.condition_number,
        determined_singular_values=analysis.determined_singular_values.ravel(),
        determined_condition_number=analysis.determined_condition_number,
        column_scale=analysis.column_scale.ravel(),
        unobservable=tuple(subspaces),
        weak=tuple(words.weak),
        rank_deficiency=analysis.rank_deficiency,
        gauge_rule=rule if words.tool_gauge else None,
        message=words.message,
    )


def make_uncertainty(outcome, rule: str, prior: np.ndarray) -> Uncertainty:
    """The Uncertainty record of a core AnalysisOutcome."""
    analysis = outcome.analysis
    std = analysis.standard_deviation.reshape(3, 2, 3)
    return Uncertainty(
        covariance=np.array(analysis.covariance),
        rotation_std_deg=np.degrees(std[:, 0, :]),
        translation_std=std[:, 1, :].copy(),
        observability=make_observability(outcome, rule),
        sigma_rot=analysis.sigma_rot,
        sigma_trans=analysis.sigma_trans,
        redundancy=(analysis.redundancy_rot, analysis.redundancy_trans),
        weights=(outcome.w_rot, outcome.w_trans),
        objective=analysis.objective,
    )


def analyze_solution(
    A,
    B,
    C,
    X,
    Y,
    Z,
    *,
    weights="auto",
    loss: Optional[str] = None,
    loss_scale: Optional[float] = None,
    gauge: Gauge = "min_norm",
    fixed: Optional[Labels] = None,
) -> Uncertainty:
    """Observability and covariance of a registration at any X, Y, Z.

    Linearises PN's weighted residual of ``A_i X = Y B_i Z C_i`` at the given
    X, Y, Z (they are not changed: use :func:`hybridreg.solve_pn`, which
    returns the same analysis at its solution, to fix a gauge). The
    covariance is that of a least-squares estimate, so it is meaningful at a
    PN minimum; elsewhere (e.g. at a D-K answer) it is indicative only.

    Parameters
    ----------
    A, B, C : array_like, shape (n, 4, 4)
        The measurements, as for :func:`hybridreg.solve`.
    X, Y, Z : array_like, shape (4, 4)
        The point to analyse (tool -> marker, serial base -> tracker,
        parallel base -> flange).
    weights : "auto" or (float, float)
        ``(w_rot, w_trans)`` of the residual rows. ``"auto"``: ``1 / sigma``
        of each part, estimated from the residuals at X, Y, Z (as PN's auto
        weighting, iterated until the weights change by less than 1e-3).
    loss, loss_scale
        PN's robust loss and its scale in standardised units (default
        ``hybridreg.solve_options.DEFAULT_LOSS_SCALE``); the rows are then weighted by
        the loss derivative at X, Y, Z.
    gauge : "min_norm", "keep", ("t_X", xyz) or ("t_Z", xyz)
        Which rule the covariance assumes for the tool gauge (every rotation
        of C equal): ``"min_norm"`` R_X^T t_X + (R_Z R_C0)^T t_Z = 0, a prior
        on t_X or t_Z, or ``"keep"`` (t_X, t_Z undetermined, inf std).
    fixed : sequence of str, optional
        The lock labels, as for :func:`hybridreg.solve`. With them a stream
        whose rotations vary no more than its locked readings' scatter counts
        as translating, as in the solves (docs/uncertainty.md, "Gauges");
        without them only the 1 deg rule applies.

    Returns
    -------
    Uncertainty
    """
    rule, prior = parse_gauge(gauge)
    options = _core.AnalysisOptions()
    options.rule, options.prior = rule, prior
    if loss is None:
        if loss_scale is not None:
            raise ValueError(f"loss_scale={loss_scale!r} given but loss is None")
    elif not isinstance(loss, str) or loss not in LOSSES:
        options_text = ", ".join(repr(name) for name in LOSSES)
        raise ValueError(f"loss must be None or one of {options_text}, got {loss!r}")
    else:
        scale = float(_core.PN_DEFAULT_LOSS_SCALE) if loss_scale is None else loss_scale
        if not is_positive(scale):
            raise ValueError(f"loss_scale must be a positive finite number, got {loss_scale!r}")
        options.loss = getattr(_core.PnLoss, loss)
        options.loss_scale = float(scale)
    if isinstance(weights, str) and weights == "auto":
        options.automatic_weights = True
    elif (
        isinstance(weights, (tuple, list))
        and len(weights) == 2
        and all(is_positive(v) for v in weights)
    ):
        options.automatic_weights = False
        options.w_rot, options.w_trans = float(weights[0]), float(weights[1])
    else:
        raise ValueError(
            "weights must be 'auto' or a pair (w_rot, w_trans) of positive finite "
            f"numbers, got {weights!r}"
        )
    outcome = _core.analyze_solution(
        as_array("A", A),
        as_array("B", B),
        as_array("C", C),
        as_array("X", X),
        as_array("Y", Y),
        as_array("Z", Z),
        options,
        as_labels(fixed),
    )
    return make_uncertainty(outcome, rule.name, prior)


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector (radians) of a rotation matrix, accurate over [0, pi]."""
    R = np.asarray(R, dtype=float)
    # Shepperd's quaternion, then 2 atan2(|v|, w).
    trace = np.trace(R)
    diag = np.diag(R)
    k = int(np.argmax(np.r_[trace, diag]))
    if k == 0:
        w = math.sqrt(max(1.0 + trace, 0.0)) / 2.0
        v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (4.0 * w)
    else:
        i = k - 1
        j, m = (i + 1) % 3, (i + 2) % 3
        v = np.zeros(3)
        v[i] = math.sqrt(max(1.0 + 2.0 * R[i, i] - trace, 0.0)) / 2.0
        v[j] = (R[j, i] + R[i, j]) / (4.0 * v[i])
        v[m] = (R[m, i] + R[i, m]) / (4.0 * v[i])
        w = (R[m, j] - R[j, m]) / (4.0 * v[i])
    if w < 0.0:
        w, v = -w, -v
    norm = float(np.linalg.norm(v))
    if norm == 0.0:
        return np.zeros(3)
    return v / norm * 2.0 * math.atan2(norm, w)


def tangent_error(T: np.ndarray, T_true: np.ndarray) -> np.ndarray:
    """``(phi, rho)`` with ``T = T_true (+) (phi, rho)``: the error in tangent coordinates."""
    T = np.asarray(T, dtype=float)
    T_true = np.asarray(T_true, dtype=float)
    return np.concatenate([rotation_log(T_true[:3, :3].T @ T[:3, :3]), T[:3, 3] - T_true[:3, 3]])


def nees(covariance: np.ndarray, X, Y, Z, X_true, Y_true, Z_true) -> Dict[str, Tuple[float, int]]:
    """Normalised estimation error squared of X, Y and Z, with its degrees of freedom.

    ``e^T P^+ e`` per transform, ``e`` its :func:`tangent_error` and ``P``
    its 6x6 block of ``covariance`` (pseudo-inverse: directions a gauge rule
    fixed exactly, e.g. t_Z given as a prior, have zero variance and are not
    counted). About chi-square(dof) for a calibrated covariance, dof = 6
    unless a rule fixed some directions (6 F(6, nu) with the sigmas
    estimated from nu residual degrees of freedom).
    """
    covariance = np.asarray(covariance, dtype=float)
    if covariance.shape != (18, 18) or not np.isfinite(covariance).all():
        raise ValueError(
            f"covariance must be a finite (18, 18) array, got shape {covariance.shape}"
        )
    out = {}
    for k, (name, T, T0) in enumerate(zip("XYZ", (X, Y, Z), (X_true, Y_true, Z_true))):
        e = tangent_error(T, T0)
        block = covariance[6 * k : 6 * k + 6, 6 * k : 6 * k + 6]
        values, vectors = np.linalg.eigh(block)
        keep = values > 1e-12 * max(values.max(), 0.0)
        projected = vectors[:, keep].T @ e
        out[name] = (float(np.sum(projected**2 / values[keep])), int(keep.sum()))
    return out


@dataclass(frozen=True, eq=False)
class ErrorBars(Value):
    """Rows of one-sigma error bars (degrees about each axis; the length unit per
    component) and, for X, Y, Z, what the data determine."""

    rotation_std_deg: np.ndarray
    translation_std: np.ndarray
    observability: Optional[Observability] = None


def error_bars(registration, A, B, C) -> Optional[ErrorBars]:
    """Rows X, Y, Z of a registration's error bars: the solve's own (ML, PN), else (D-K)
    the analysis at its answer, indicative only; None when the analysis cannot run."""
    if registration.rotation_std_deg is not None:
        return ErrorBars(
            registration.rotation_std_deg,
            registration.translation_std,
            registration.observability,
        )
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            u = analyze_solution(
                A, B, C, registration.X, registration.Y, registration.Z, fixed=registration.fixed
            )
    except ValueError:
        return None
    return ErrorBars(u.rotation_std_deg, u.translation_std, u.observability)
