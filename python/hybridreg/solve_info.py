"""What each solver did: the per-method part of a :class:`hybridreg.Registration`.

``Registration.dk`` is a :class:`DkInfo` for :func:`hybridreg.solve_dk`,
``Registration.pn`` a :class:`PnInfo` for :func:`hybridreg.solve_pn` and
``Registration.ml`` an :class:`MlInfo` for :func:`hybridreg.solve`; the other two are None.
PN and ML share :class:`FitInfo` (``Registration.fit``): the start, the objective, the gauge
rule and the noise behind the error bars. Like the Registration, these compare by value
(arrays element by element) and are not hashable.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Dict, Optional, Tuple

import numpy as np

from hybridreg._values import Value

if TYPE_CHECKING:
    from hybridreg.registration import AxYbSolution, GroupDiversity, Registration


@dataclass(frozen=True, eq=False)
class DkInfo(Value):
    """The D-K solve's lock groups and candidates.

    Attributes
    ----------
    choice : str
        The candidate that won, e.g. ``"CB:Z1"``: the groups that gave X, Y,
        Z and which of the two values of the unknown they share was chosen.
    selection_cost : float
        The winner's selection cost on all measurements.
    groups : dict of str to AxYbSolution
        Per lock group ('C', 'B', 'A'): the solution of its ``AX = YB``
        sub-problem.
    motion : dict of str to GroupDiversity
        Per lock group: how much its moving stream moves.
    """

    choice: str
    selection_cost: float
    groups: Dict[str, AxYbSolution]
    motion: Dict[str, GroupDiversity]


@dataclass(frozen=True, eq=False)
class Multistart(Value):
    """The paper's random multistart.

    Attributes
    ----------
    seed : int
        Its seed (drawn when the solve was given ``seed=None``).
    starts, agreeing : int
        Random starts solved, and how many of them reached the best objective.
    objectives : ndarray, shape (starts,)
        Each start's final objective.
    translation_range : float
        ``s``: the starts' translations were uniform in ``[-s, s]`` per axis.
    iterations : int
        Levenberg-Marquardt iterations over all starts.
    """

    seed: int
    starts: int
    agreeing: int
    objectives: np.ndarray
    translation_range: float
    iterations: int


@dataclass(frozen=True, eq=False)
class Start(Value):
    """Where an iterative solve started.

    Attributes
    ----------
    kind : str
        ``"dk"`` (the D-K answer), ``"multistart"`` or ``"given"`` (``init=``).
    reason : str
        Why D-K could not start it ('' when it did, or was not asked to).
    dk : Registration, optional
        The D-K answer it started from (``kind="dk"``); its verdict is the
        solve's.
    dk_warnings : tuple of str
        The D-K start's own warnings (not emitted: the solve's answer is judged instead).
    multistart : Multistart, optional
        The multistart's record (``kind="multistart"``).
    time_s : float
        Wall time of finding the start in the core, seconds.
    """

    kind: str
    reason: str
    dk: Optional[Registration]
    dk_warnings: Tuple[str, ...]
    multistart: Optional[Multistart]
    time_s: float


@dataclass(frozen=True, eq=False)
class GaugeFix(Value):
    """The tool-gauge rule applied after the fit (every rotation of C the same).

    Attributes
    ----------
    rule : str
        ``"min_norm"``, ``"prior_t_X"``, ``"prior_t_Z"`` or ``"keep"``.
    prior : ndarray, shape (3,), optional
        The t_X or t_Z that the prior rules set (input length unit).
    shift : ndarray, shape (3,)
        ``s`` of ``X Trans(s)``, ``Z Trans(R_C0 s)``, tool frame, length unit.
    mean_rotation_c : ndarray, shape (3, 3)
        ``R_C0``, the mean rotation of C.
    objective_before, objective : float
        The fit's objective before and after the shift (equal up to round-off:
        the shift moves along the gauge).
    """

    rule: str
    prior: Optional[np.ndarray]
    shift: np.ndarray
    mean_rotation_c: np.ndarray
    objective_before: float
    objective: float


@dataclass(frozen=True, eq=False)
class ResidualNoise(Value):
    """The noise behind the error bars, estimated from the residuals at the answer.

    Attributes
    ----------
    sigma_rot, sigma_trans : float
        Noise of a rotation-matrix entry (dimensionless) and of a translation
        component (length unit).
    redundancy : tuple of float
        Degrees of freedom of the rotation and translation residuals.
    weights : tuple of float
        ``(w_rot, w_trans)`` of the residual that was linearised.
    objective : float
        ``sum_i rho(|r_i|^2)`` of that residual.
    """

    sigma_rot: float
    sigma_trans: float
    redundancy: Tuple[float, float]
    weights: Tuple[float, float]
    objective: float


@dataclass(frozen=True, eq=False)
class FitInfo(Value):
    """What PN and ML share: the start, the objective, the gauge rule, the timings.

    Attributes
    ----------
    start : Start
        Where the fit started.
    objective : float
        The minimised objective at the answer (after the gauge rule): PN's
        weighted ``sum_i rho(|r_i|^2)``, ML's sum of squared whitened
        residuals (with its loss).
    solves : int
        Fits run: PN's reweighting solves; ML's first fit, its re-fit without
        the outliers and its robust fit.
    gauge : GaugeFix, optional
        The tool-gauge rule, when it applied.
    residual_noise : ResidualNoise
        The noise behind the error bars.
    analysis_time_s, core_time_s : float
        Wall time of the error-bar analysis and of the whole pipeline in the
        core, seconds.
    """

    start: Start
    objective: float
    solves: int
    gauge: Optional[GaugeFix]
    residual_noise: ResidualNoise
    analysis_time_s: float
    core_time_s: float


@dataclass(frozen=True, eq=False)
class PnInfo(FitInfo):
    """The paper's PN fit (:func:`hybridreg.solve_pn`); its weights and iterations are
    ``Registration.weights`` and ``Registration.iterations``.

    Attributes
    ----------
    initial_objective : float
        The objective of the last solve (final weights and loss scale) at the start.
    weighting : str
        ``"paper"``, ``"auto"`` or ``"fixed"`` (weights given).
    loss : str, optional
        The robust loss (None: least squares).
    loss_scale : float
        The loss's scale in standardised units.
    loss_scale_weighted : float
        The same in weighted units, as Ceres used it (0 without a loss).
    polish_steps : int
        Newton polish steps after Levenberg-Marquardt, over all solves.
    reweightings : int
        Reweighting passes (``"auto"``, or a loss's scale).
    weights_converged : bool
        Whether the weights settled within the reweighting cap.
    sigma_rot, sigma_trans : float
        The variance components at the answer (per rotation entry; length unit).
    redundancy : tuple of float
        Their degrees of freedom (rotation, translation).
    rank_deficiency : int
        Directions of the fit that the data do not determine (in that estimate).
    standardized_rotation, standardized_translation : ndarray, shape (n,)
        Each measurement's rotation and translation residual norm over its sigma.
    outlier_chi_square : float
        ``Registration.outliers`` are the measurements whose squared
        standardised residual exceeds this (chi-square(6), 99.9 %).
    """

    initial_objective: float
    weighting: str
    loss: Optional[str]
    loss_scale: float
    loss_scale_weighted: float
    polish_steps: int
    reweightings: int
    weights_converged: bool
    sigma_rot: float
    sigma_trans: float
    redundancy: Tuple[float, float]
    rank_deficiency: int
    standardized_rotation: np.ndarray
    standardized_translation: np.ndarray
    outlier_chi_square: float


@dataclass(frozen=True, eq=False)
class StreamNoise(Value):
    """One stream's sensor noise behind the ML fit (estimated unless given).

    Attributes
    ----------
    rotation_deg, translation : float
        Absolute model: std of the rotation about each axis (degrees) and of
        each translation component (length unit).
    proportion : float
        Relative model: std as a share of each nominal value (0.005 for 0.5 %).
    floored : bool
        The estimate was held at the core's floor (the data show no noise of it).
    repeated : bool
        A lock group of this stream repeats its reading exactly.
    """

    rotation_deg: float
    translation: float
    proportion: float
    floored: bool
    repeated: bool


@dataclass(frozen=True, eq=False)
class OutlierScreen(Value):
    """The ML fit's outlier test of each measurement (family-wise 5 %).

    Attributes
    ----------
    statistic : ndarray, shape (n,)
        The test statistic per measurement (chain and prior residuals,
        standardised by their redundancy).
    dof : ndarray, shape (n,)
        Its degrees of freedom.
    robust : bool
        Whether the test failed some and the Cauchy re-fit ran.
    """

    statistic: np.ndarray
    dof: np.ndarray
    robust: bool


@dataclass(frozen=True, eq=False)
class MlInfo(FitInfo):
    """The lock-structure maximum-likelihood fit (:func:`hybridreg.solve`); its
    Gauss-Newton steps are ``Registration.iterations``.

    Attributes
    ----------
    noise_model : str
        ``"absolute"`` or ``"relative"``.
    noise : dict of str to StreamNoise
        Per stream 'A', 'B', 'C'.
    noise_iterations : int
        Updates of the noise estimate.
    loss : str, optional
        ``"auto"``, ``"cauchy"`` or None, as given.
    screen : OutlierScreen
        The outlier test; ``Registration.outliers`` are the measurements it rejected.
    group_labels : str
        One character per group pose, e.g. ``"CB"``.
    group_poses : ndarray, shape (k, 4, 4)
        The locked poses C0, B0, A0 as estimated, in ``group_labels``' order.
    """

    noise_model: str
    noise: Dict[str, StreamNoise]
    noise_iterations: int
    loss: Optional[str]
    screen: OutlierScreen
    group_labels: str
    group_poses: np.ndarray

    def noise_argument(self) -> Dict[str, float | Tuple[float, float]]:
        """The noise as :func:`hybridreg.solve`'s ``noise=`` takes it: per stream
        ``(rotation deg, translation)``, or the proportion for the relative model."""
        if self.noise_model == "relative":
            return {stream: n.proportion for stream, n in self.noise.items()}
        return {stream: (n.rotation_deg, n.translation) for stream, n in self.noise.items()}
