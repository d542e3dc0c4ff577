"""The result type every solver returns."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Tuple

import numpy as np

from hybridreg import _core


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
        ``"dk"`` or ``"pn"``.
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
        PN only: singular values, condition number, undetermined directions
        in words and the gauge rule that was applied.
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

    def __post_init__(self) -> None:
        # Results are values: freeze the arrays too.
        for name in ("X", "Y", "Z", "rotation_residuals",
                     "rotation_residuals_deg", "translation_residuals",
                     "standardized_residuals", "covariance", "rotation_std_deg",
                     "translation_std"):
            value = getattr(self, name)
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


def make_registration(A, B, C, X, Y, Z, **fields) -> Registration:
    """A Registration with the residual fields computed for X, Y, Z."""
    rot, rot_deg, trans, cost = _core.compute_residuals(A, B, C, X, Y, Z)
    fields.setdefault("initial_cost", float(cost))
    return Registration(X=X, Y=Y, Z=Z, rotation_residuals=np.asarray(rot),
                        rotation_residuals_deg=np.asarray(rot_deg),
                        translation_residuals=np.asarray(trans), cost=float(cost),
                        **fields)
