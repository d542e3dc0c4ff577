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

See the README section "Diagnostics and uncertainty" for how to read the
results.
"""

from __future__ import annotations

import math
import numbers
import warnings
from dataclasses import dataclass
from typing import Any, Dict, Optional, Sequence, Tuple, Union

import numpy as np

from hybridreg import _core
from hybridreg._validate import as_poses
from hybridreg.errors import GaugeWarning

TANGENT_LABELS = tuple(f"{kind}_{T}.{axis}" for T in "XYZ" for kind in ("phi", "rho")
                       for axis in "xyz")
# Frames the tangent coordinates are expressed in, per block of 3.
BLOCK_NAMES = ("rotation of X", "translation of X", "rotation of Y", "translation of Y",
               "rotation of Z", "translation of Z")
BLOCK_FRAMES = ("tool frame", "marker frame", "serial-base frame", "tracker frame",
                "parallel-base frame", "flange frame")
# Relative singular value (column-scaled Jacobian) below which a direction is
# not determined, and below which it is reported as weak.
UNOBSERVABLE_TOLERANCE = float(_core.UNOBSERVABLE_TOLERANCE)
WEAK_TOLERANCE = float(_core.WEAK_TOLERANCE)
# A stream whose rotations all stay within this angle (degrees) of their mean
# is purely translating: its translational gauge is declared.
GAUGE_ROTATION_DEG = float(_core.GAUGE_ROTATION_DEG)
# A block of a direction is named in its description when it carries at
# least this share of the direction (column-scaled).
DESCRIBE_SHARE = 0.01
GAUGE_RULES = ("min_norm", "keep")
LOSSES = ("huber", "cauchy", "soft_l1")

Gauge = Union[str, Tuple[str, Sequence[float]]]

_GAUGE_TEXT = {
    "tool": ("t_X and t_Z shift together: X -> X Trans(s), Z -> Z Trans(R_C0 s) fit every "
             "measurement equally well for any s, a common shift in the tool frame "
             "(every rotation of C is within {spread:.2g} deg of one rotation R_C0: the "
             "parallel manipulator only translates)"),
    "base": ("t_Y and t_Z shift together: Y -> Y Trans(s), Z -> Trans(-R_B0^T s) Z fit every "
             "measurement equally well for any s in the serial-base frame (every rotation "
             "of B is within {spread:.2g} deg of one rotation R_B0: the serial robot only "
             "translates)"),
    "tracker": ("t_X and t_Y shift together: X -> Trans(s) X, Y -> Trans(R_A0 s) Y fit every "
                "measurement equally well for any s in the marker frame (every rotation of "
                "A is within {spread:.2g} deg of one rotation R_A0: the marker never turns "
                "in the tracker)"),
}
_RULE_TEXT = {
    "min_norm": ("the minimum-norm rule: the shift minimising |t_X|^2 + |t_Z|^2, i.e. "
                 "R_X^T t_X + (R_Z R_C0)^T t_Z = 0"),
    "prior_t_X": "t_X set to the given prior {prior} (marker frame)",
    "prior_t_Z": "t_Z set to the given prior {prior} (flange frame)",
}


@dataclass(frozen=True)
class UnobservableDirection:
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


@dataclass(frozen=True)
class Observability:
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


@dataclass(frozen=True)
class Uncertainty:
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

    def __post_init__(self) -> None:
        for name in ("covariance", "rotation_std_deg", "translation_std"):
            getattr(self, name).setflags(write=False)


def parse_gauge(gauge) -> Tuple[str, np.ndarray]:
    """("min_norm" | "keep" | "prior_t_X" | "prior_t_Z", prior) from the argument."""
    if isinstance(gauge, str):
        if gauge in GAUGE_RULES:
            return gauge, np.zeros(3)
    elif isinstance(gauge, (tuple, list)) and len(gauge) == 2 and gauge[0] in ("t_X", "t_Z"):
        try:
            prior = np.array(gauge[1], dtype=np.float64)
        except (TypeError, ValueError):
            prior = None
        if prior is None or prior.shape != (3,) or not np.isfinite(prior).all():
            message = (f"gauge prior {gauge[0]} must be 3 finite numbers (a translation in the "
                       f"input's length unit), got {gauge[1]!r}")
            raise ValueError(message)
        return f"prior_{gauge[0]}", prior
    message = ("gauge must be 'min_norm', 'keep', ('t_X', [x, y, z]) or ('t_Z', [x, y, z]), "
               f"got {gauge!r}")
    raise ValueError(message)


def _format_vector(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:.3g}" for x in v) + ")"


def describe_direction(direction: np.ndarray, column_scale: np.ndarray) -> str:
    """One tangent direction (column-scaled coordinates) in words."""
    direction = np.asarray(direction, dtype=float)
    shares = np.array([np.sum(direction[3 * k:3 * k + 3] ** 2) for k in range(6)])
    shares /= max(shares.sum(), 1e-300)
    natural = direction / column_scale
    parts = []
    for k in np.argsort(-shares):
        if shares[k] < DESCRIBE_SHARE:
            break
        block = natural[3 * k:3 * k + 3]
        unit = block / np.linalg.norm(block)
        verb = "about" if k % 2 == 0 else "along"
        parts.append(f"{BLOCK_NAMES[k]} {verb} {_format_vector(unit)} in the "
                     f"{BLOCK_FRAMES[k]} ({100.0 * shares[k]:.0f} %)")
    return " with ".join(parts)


def _rule_text(rule: str, prior: np.ndarray) -> str:
    if rule == "keep":
        return ("no rule (gauge='keep'): the solver's values were kept; they are set by the "
                "start and the noise, not by the data")
    return _RULE_TEXT[rule].format(prior=_format_vector(prior))


def make_observability(analysis, rule: str, prior: np.ndarray, tool_gauge: bool) -> Observability:
    """The Observability record of a ``_core.Analysis``."""
    column_scale = np.array(analysis.column_scale).ravel()
    subspaces = []
    for sub in analysis.unobservable:
        directions = np.array(sub.directions).reshape(18, -1)
        if sub.kind == "numerical":
            values = np.array(sub.singular_values).ravel()
            words = "; ".join(
                f"{describe_direction(directions[:, j], column_scale)} (singular value "
                f"{values[j]:.2g})" for j in range(directions.shape[1]))
            description = (f"{directions.shape[1]} direction(s) with relative singular "
                           f"value below {UNOBSERVABLE_TOLERANCE:g}: {words}")
            kind = "numerical"
        else:
            values = np.zeros(0)
            description = _GAUGE_TEXT[sub.kind].format(spread=sub.rotation_spread_deg)
            if sub.fixed_by_rule:
                description += f"; fixed by {_rule_text(rule, prior)}"
            kind = f"{sub.kind} gauge"
        subspaces.append(UnobservableDirection(
            kind=kind, dimension=directions.shape[1], directions=directions,
            description=description, fixed_by_rule=bool(sub.fixed_by_rule),
            singular_values=values))
    weak_directions = np.array(analysis.weak_directions).reshape(18, -1)
    weak_values = np.array(analysis.weak_singular_values).ravel()
    weak = tuple(f"{describe_direction(weak_directions[:, j], column_scale)} (singular value "
                 f"{weak_values[j]:.2g})" for j in range(weak_directions.shape[1]))
    rank = int(analysis.rank_deficiency)
    cond = float(analysis.determined_condition_number)
    if rank:
        message = (f"{rank} of 18 directions are not determined by the data: "
                   + "; ".join(s.description for s in subspaces)
                   + f"; the rest has condition number {cond:.3g}")
    else:
        message = f"all 18 directions are determined (condition number {cond:.3g})"
    if weak:
        message += f"; {len(weak)} weak direction(s): " + "; ".join(weak)
    return Observability(
        singular_values=np.array(analysis.singular_values).ravel(),
        condition_number=float(analysis.condition_number),
        determined_singular_values=np.array(analysis.determined_singular_values).ravel(),
        determined_condition_number=cond, column_scale=column_scale,
        unobservable=tuple(subspaces), weak=weak, rank_deficiency=rank,
        gauge_rule=rule if tool_gauge else None, message=message)


def make_uncertainty(analysis, weights: Tuple[float, float], rule: str, prior: np.ndarray
                     ) -> Uncertainty:
    """The Uncertainty record of a ``_core.Analysis``."""
    tool = any(sub.kind == "tool" for sub in analysis.unobservable)
    std = np.array(analysis.standard_deviation).ravel().reshape(3, 2, 3)
    return Uncertainty(
        covariance=np.array(analysis.covariance),
        rotation_std_deg=np.degrees(std[:, 0, :]), translation_std=std[:, 1, :].copy(),
        observability=make_observability(analysis, rule, prior, tool),
        sigma_rot=float(analysis.sigma_rot), sigma_trans=float(analysis.sigma_trans),
        redundancy=(float(analysis.redundancy_rot), float(analysis.redundancy_trans)),
        weights=(float(weights[0]), float(weights[1])), objective=float(analysis.objective))


def gauge_warning_text(observability: Observability) -> Optional[str]:
    """The GaugeWarning message for undetermined directions, or None."""
    if not observability.unobservable:
        return None
    parts = []
    for sub in observability.unobservable:
        text = sub.description
        if not sub.fixed_by_rule:
            text += ("; these values are not determined by the data (their standard "
                     "deviations are inf)")
        parts.append(text)
    return f"{observability.rank_deficiency} parameter direction(s) undetermined: " + "; ".join(parts)


def _positive(value) -> bool:
    return (isinstance(value, numbers.Real) and not isinstance(value, bool)
            and math.isfinite(float(value)) and float(value) > 0.0)


def _single_pose(name: str, value) -> np.ndarray:
    try:
        pose = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: cannot convert to a float array") from None
    if pose.shape != (4, 4):
        raise ValueError(f"expected {name} to have shape (4, 4), got {pose.shape}")
    return as_poses(name, pose[None])[0]


def analyze_solution(A, B, C, X, Y, Z, *, weights="auto", loss: Optional[str] = None,
                     loss_scale: Optional[float] = None, gauge: Gauge = "min_norm"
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
        The measurements, as for :func:`hybridreg.solve_pn`.
    X, Y, Z : array_like, shape (4, 4)
        The point to analyse (tool -> marker, serial base -> tracker,
        parallel base -> flange).
    weights : "auto" or (float, float)
        ``(w_rot, w_trans)`` of the residual rows. ``"auto"``: ``1 / sigma``
        of each part, estimated from the residuals at X, Y, Z (as PN's auto
        weighting, iterated until the weights change by less than 1e-3).
    loss, loss_scale
        PN's robust loss and its scale in standardised units (default
        ``hybridreg.pn.DEFAULT_LOSS_SCALE``); the rows are then weighted by
        the loss derivative at X, Y, Z.
    gauge : "min_norm", "keep", ("t_X", xyz) or ("t_Z", xyz)
        Which rule the covariance assumes for the tool gauge (every rotation
        of C equal): ``"min_norm"`` R_X^T t_X + (R_Z R_C0)^T t_Z = 0, a prior
        on t_X or t_Z, or ``"keep"`` (t_X, t_Z undetermined, inf std).

    Returns
    -------
    Uncertainty
    """
    rule, prior = parse_gauge(gauge)
    A = as_poses("A", A)
    B = as_poses("B", B)
    C = as_poses("C", C)
    if not (A.shape[0] == B.shape[0] == C.shape[0]):
        message = ("A, B and C must have the same number of measurements, got "
                   f"{A.shape[0]}, {B.shape[0]}, {C.shape[0]}")
        raise ValueError(message)
    X, Y, Z = _single_pose("X", X), _single_pose("Y", Y), _single_pose("Z", Z)
    if loss is None:
        if loss_scale is not None:
            raise ValueError(f"loss_scale={loss_scale!r} given but loss is None")
        loss_name, scale = "none", 1.0
    elif not isinstance(loss, str) or loss not in LOSSES:
        options = ", ".join(repr(name) for name in LOSSES)
        raise ValueError(f"loss must be None or one of {options}, got {loss!r}")
    else:
        loss_name = loss
        scale = float(_core.PN_DEFAULT_LOSS_SCALE) if loss_scale is None else loss_scale
        if not _positive(scale):
            raise ValueError(f"loss_scale must be a positive finite number, got {loss_scale!r}")
    if isinstance(weights, str) and weights == "auto":
        automatic = True
        length = float(np.sqrt(np.mean(np.concatenate(
            [T[:, :3, 3] for T in (A, B, C)]) ** 2) * 3.0)) or 1.0
        w = (1.0, 1.0 / length)
    elif (isinstance(weights, (tuple, list)) and len(weights) == 2
          and all(_positive(v) for v in weights)):
        automatic = False
        w = (float(weights[0]), float(weights[1]))
    else:
        raise ValueError("weights must be 'auto' or a pair (w_rot, w_trans) of positive finite "
                         f"numbers, got {weights!r}")

    def run(w_rot: float, w_trans: float):
        # Standardised loss scale -> weighted units (as PN: sigma-normalised).
        return _core.analyze_solution(A, B, C, X, Y, Z, w_rot=w_rot, w_trans=w_trans,
                                      loss=loss_name, loss_scale=scale, rule=rule, prior=prior)

    analysis = run(*w)
    if automatic:
        for _ in range(20):
            new = (1.0 / analysis.sigma_rot, 1.0 / analysis.sigma_trans)
            change = max(abs(a - b) / b for a, b in zip(new, w))
            w = new
            analysis = run(*w)
            if change <= 1e-3:
                break
    return make_uncertainty(analysis, w, rule, prior)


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


def nees(covariance: np.ndarray, X, Y, Z, X_true, Y_true, Z_true
         ) -> Dict[str, Tuple[float, int]]:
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
        raise ValueError("covariance must be a finite (18, 18) array, got "
                         f"shape {covariance.shape}")
    out = {}
    for k, (name, T, T0) in enumerate(zip("XYZ", (X, Y, Z), (X_true, Y_true, Z_true))):
        e = tangent_error(T, T0)
        block = covariance[6 * k:6 * k + 6, 6 * k:6 * k + 6]
        values, vectors = np.linalg.eigh(block)
        keep = values > 1e-12 * max(values.max(), 0.0)
        projected = vectors[:, keep].T @ e
        out[name] = (float(np.sum(projected ** 2 / values[keep])), int(keep.sum()))
    return out


def warn_about(observability: Observability, stacklevel: int) -> None:
    text = gauge_warning_text(observability)
    if text is not None:
        warnings.warn(text, GaugeWarning, stacklevel=stacklevel + 1)


def as_details(uncertainty: Uncertainty) -> Dict[str, Any]:
    """What solve_pn puts in ``details["uncertainty"]``."""
    return {"sigma_rot": uncertainty.sigma_rot, "sigma_trans": uncertainty.sigma_trans,
            "redundancy": uncertainty.redundancy, "weights": uncertainty.weights,
            "objective": uncertainty.objective}
