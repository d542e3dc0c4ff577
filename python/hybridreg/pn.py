"""The paper's PN method (X, Y, Z at once by Levenberg-Marquardt on Ceres) and the core pipeline it
shares with the maximum-likelihood solve."""

from __future__ import annotations

from typing import Optional

import numpy as np

from hybridreg import _core
from hybridreg import uncertainty as _uncertainty
from hybridreg._validate import Labels, as_array, as_labels
from hybridreg.dk import dk_registration
from hybridreg.findings import pn_verdict
from hybridreg.registration import Registration, chain_fields, emit, labels_array, warning_texts
from hybridreg.solve_info import (
    GaugeFix,
    MlInfo,
    Multistart,
    OutlierScreen,
    PnInfo,
    ResidualNoise,
    Start,
    StreamNoise,
)
from hybridreg.solve_options import (
    DEFAULT_MULTISTART,
    DEFAULT_SEED,
    OUTLIER_CHI_SQUARE,
    STREAMS,
    Weighting,
    parse_init,
    parse_seed,
    pn_options,
)
from hybridreg.verdict import Verdict, warn


def _start(outcome, verdict: Verdict) -> Start:
    """Where the fit started; a D-K start carries the solve's verdict (they share the data's
    checks)."""
    result = outcome.registration
    multistart = None
    if result.starts:
        multistart = Multistart(
            seed=int(outcome.seed),
            starts=result.starts,
            agreeing=result.agreeing,
            objectives=np.array(result.start_objectives),
            translation_range=result.translation_range,
            iterations=result.multistart_iterations,
        )
    return Start(
        kind=outcome.init.name,
        reason=outcome.init_reason,
        dk=dk_registration(outcome.dk, verdict) if outcome.has_dk else None,
        dk_warnings=warning_texts(outcome.dk.warnings) if outcome.has_dk else (),
        multistart=multistart,
        time_s=outcome.init_time_s,
    )


def _gauge_fix(outcome, options) -> Optional[GaugeFix]:
    fix = outcome.gauge
    if not fix.applied:
        return None
    rule = options.gauge_rule.name
    return GaugeFix(
        rule=rule,
        prior=np.array(options.gauge_prior) if rule.startswith("prior") else None,
        shift=np.array(fix.shift),
        mean_rotation_c=np.array(fix.mean_rotation_c),
        objective_before=fix.initial_objective,
        objective=fix.objective,
    )


def _fit_fields(outcome, options, verdict: Verdict) -> dict:
    """FitInfo's fields: what PN and ML share."""
    analysis = outcome.analysis
    noise = analysis.analysis
    return {
        "start": _start(outcome, verdict),
        "objective": outcome.objective,
        "solves": outcome.registration.solves,
        "gauge": _gauge_fix(outcome, options),
        "residual_noise": ResidualNoise(
            sigma_rot=noise.sigma_rot,
            sigma_trans=noise.sigma_trans,
            redundancy=(noise.redundancy_rot, noise.redundancy_trans),
            weights=(analysis.w_rot, analysis.w_trans),
            objective=noise.objective,
        ),
        "analysis_time_s": outcome.analysis_time_s,
        "core_time_s": outcome.pipeline_time_s,
    }


def _pn_info(outcome, weighting, loss, options, verdict: Verdict) -> PnInfo:
    result = outcome.registration
    sigmas = result.sigmas
    return PnInfo(
        **_fit_fields(outcome, options, verdict),
        initial_objective=result.initial_objective,
        weighting=weighting if isinstance(weighting, str) else "fixed",
        loss=loss,
        loss_scale=options.registration.solve.loss_scale,
        loss_scale_weighted=result.loss_scale,
        polish_steps=result.polish_steps,
        reweightings=result.reweightings,
        weights_converged=result.weights_converged,
        sigma_rot=sigmas.sigma_rot,
        sigma_trans=sigmas.sigma_trans,
        redundancy=(sigmas.redundancy_rot, sigmas.redundancy_trans),
        rank_deficiency=sigmas.rank_deficiency,
        standardized_rotation=result.standardized_rotation,
        standardized_translation=result.standardized_translation,
        outlier_chi_square=OUTLIER_CHI_SQUARE,
    )


def _ml_info(outcome, loss, options, noise_model: str, verdict: Verdict) -> MlInfo:
    ml = outcome.ml
    noise = {
        stream: StreamNoise(
            rotation_deg=n.rotation_deg,
            translation=n.translation,
            proportion=n.proportion,
            floored=floored,
            repeated=repeated,
        )
        for stream, n, floored, repeated in zip(STREAMS, ml.noise, ml.noise_floored, ml.repeated)
    }
    return MlInfo(
        **_fit_fields(outcome, options, verdict),
        noise_model=noise_model,
        noise=noise,
        noise_iterations=ml.noise_iterations,
        loss=loss,
        screen=OutlierScreen(statistic=ml.test_statistic, dof=ml.test_dof, robust=ml.robust),
        group_labels=ml.group_labels,
        group_poses=np.array(ml.group_poses),
    )


def pn_registration(
    outcome, weighting, loss, options, data, noise_model="absolute"
) -> Registration:
    """The Registration of a core PN outcome; data: (A, B, C, the labels given)."""
    result = outcome.registration
    error_bars = _uncertainty.make_uncertainty(
        outcome.analysis, options.gauge_rule.name, np.array(options.gauge_prior)
    )
    multistart_asked = options.init == _core.PnInit.multistart
    A, B, C, given = data
    verdict = pn_verdict(outcome, error_bars.observability, A, B, C, given, multistart_asked)
    if options.ml:
        method, pn, ml = "ml", None, _ml_info(outcome, loss, options, noise_model, verdict)
    else:
        method, pn, ml = "pn", _pn_info(outcome, weighting, loss, options, verdict), None
    return Registration(
        **chain_fields(outcome, outcome.residuals),
        method=method,
        message=outcome.message,
        solve_time_s=outcome.solve_time_s,
        fixed=labels_array(outcome.fixed),
        converged=result.converged,
        iterations=result.iterations,
        initial_cost=result.initial_cost,
        weights=(result.w_rot, result.w_trans),
        standardized_residuals=result.standardized,
        outliers=tuple(result.outliers),
        covariance=error_bars.covariance,
        rotation_std_deg=error_bars.rotation_std_deg,
        translation_std=error_bars.translation_std,
        observability=error_bars.observability,
        verdict=verdict,
        pn=pn,
        ml=ml,
    )


def run_pipeline(A, B, C, fixed, start, options, weighting, loss, noise_model="absolute"):
    """The core's PN pipeline (checks, start, fit, gauge, error bars) on one problem:
    the core's warnings and the Registration. The caller emits the warnings."""
    A, B, C = as_array("A", A), as_array("B", B), as_array("C", C)
    labels = as_labels(fixed)
    given = () if isinstance(start, str) else start
    outcome = _core.solve_pn(A, B, C, labels, options, *given)
    reg = pn_registration(outcome, weighting, loss, options, (A, B, C, labels), noise_model)
    return outcome.warnings, reg


def solve_pn(
    A,
    B,
    C,
    *,
    fixed: Optional[Labels] = None,
    init="dk",
    weighting: Weighting = "paper",
    loss: Optional[str] = None,
    loss_scale: Optional[float] = None,
    max_iterations: int = 100,
    multistart: int = DEFAULT_MULTISTART,
    seed: Optional[int] = DEFAULT_SEED,
    gauge: _uncertainty.Gauge = "min_norm",
) -> Registration:
    """The paper's PN method: X, Y, Z at once by Levenberg-Marquardt on Ceres (Section 4).

    Minimises ``sum_i rho(||r_i||^2)`` over X, Y, Z, where ``r_i`` holds the 12
    entries of the top 3x4 block of ``A_i X - Y B_i Z C_i``: the 9 rotation
    entries times ``w_rot`` and the 3 translation entries times ``w_trans``
    (paper eqs. 7-10; each rotation a unit quaternion). With the default
    ``weighting="paper"`` and no loss this is the paper's estimator; the
    recommended one is :func:`hybridreg.solve` (maximum likelihood).

    Parameters
    ----------
    A, B, C : array_like, shape (n, 4, 4)
        ``A_i``: marker -> tracker; ``B_i``: serial flange -> serial base;
        ``C_i``: tool (platform) -> parallel-manipulator base. Translations in
        any one length unit; the answer's translations are in the same unit.
    fixed : sequence of str, optional
        Per measurement 'C', 'B', 'A' or '': which transform was held
        constant (detected when omitted); only used by ``init="dk"``.
    init : "dk", "multistart", Registration or (X, Y, Z)
        ``"dk"``: start from :func:`hybridreg.solve_dk` when the lock groups
        allow it, otherwise from the multistart. ``"multistart"``: the paper's
        random starts, rotations uniform on SO(3) and translations uniform in
        ``[-s, s]`` per axis, ``s`` the RMS translation norm of A, B and C
        (about 1000 for the paper's mm data), repeated until two starts reach
        the best residual norm to 1e-6 relative, at most ``multistart``
        starts. Or an explicit start: a Registration or X, Y, Z (4x4 each).
    weighting : "paper", "auto", float or (float, float)
        ``"paper"`` (default): ``w_rot = w_trans = 1`` (the paper's eq. 10; it
        mixes dimensionless rotation entries with lengths, so the rotations
        are fitted poorly). A float: ``w_rot`` with ``w_trans = 1``; a pair:
        ``(w_rot, w_trans)``. ``"auto"``: variance-component estimation: the
        noise levels ``sigma_rot`` (per rotation entry) and ``sigma_trans``
        (input unit) are estimated from the residuals with their degrees of
        freedom (3 + 3 per measurement less the parameters' share, from the
        hat matrix), ``w = 1 / sigma``, and PN is re-solved until the weights
        change by less than 1e-3.
    loss : None, "huber", "cauchy" or "soft_l1"
        None (default): plain least squares. Otherwise a robust loss on each
        measurement's standardised residual norm (Ceres' loss functions);
        with a loss, the sigmas are estimated robustly (from medians).
    loss_scale : float, optional
        Where the loss leaves the quadratic regime, in standardised units
        (residuals divided by their estimated sigma). Default
        ``DEFAULT_LOSS_SCALE`` = sqrt(chi-square(6) 95 % quantile) ~ 3.55.
    max_iterations : int
        Levenberg-Marquardt iterations per solve.
    multistart : int
        The cap on random starts.
    seed : int, optional
        Seed of the multistart, default ``DEFAULT_SEED`` (0): the same input
        gives the same answer, also when D-K cannot start and the multistart
        takes over (the verdict's ``multistart`` finding names the seed).
        None draws one, reported in ``pn.start.multistart.seed``.
    gauge : "min_norm", "keep", ("t_X", xyz) or ("t_Z", xyz)
        The rule that fixes the tool gauge: when every rotation of C is the
        same (within ``GAUGE_ROTATION_DEG`` = 1 deg of their mean R_C0, e.g. a
        purely translational parallel manipulator like the paper's
        triglide), ``X Trans(s)``, ``Z Trans(R_C0 s)`` fit the data equally
        well for any s, so t_X and t_Z are known only up to that common
        shift. ``"min_norm"`` (default): the shift minimising
        ``|t_X|^2 + |t_Z|^2``; ``("t_Z", xyz)`` / ``("t_X", xyz)``: t_Z
        (flange frame) or t_X (marker frame) set to a value you know, e.g.
        from CAD. The rule is applied after PN by a pure shift along the
        gauge, so the rotations, Y and the determined combination
        ``R_X^T t_X - (R_Z R_C0)^T t_Z`` stay PN's. ``"keep"``: PN's values
        are kept (they are then set by the start and the noise; their
        standard deviations are inf). Ignored when C rotates.

    Returns
    -------
    Registration
        ``method="pn"``; ``cost``/``initial_cost`` are the paper's eq. (10)
        at the solution and at the start of PN, ``weights`` the final
        ``(w_rot, w_trans)``, ``standardized_residuals`` per measurement
        ``sqrt(|r_rot|^2 / sigma_rot^2 + |r_trans|^2 / sigma_trans^2)`` and
        ``outliers`` the measurements whose square of it exceeds
        ``OUTLIER_CHI_SQUARE`` (chi-square(6), 99.9 %). ``covariance``
        (18 x 18, tangent order of ``hybridreg.uncertainty.TANGENT_LABELS``),
        ``rotation_std_deg`` and ``translation_std`` (rows X, Y, Z) are the
        error bars, ``observability`` what the data determine. ``pn``
        (:class:`hybridreg.solve_info.PnInfo`) holds the minimised objective
        at the start and the end, the sigmas, the reweightings, the start
        used with its multistart record, the gauge fix (``pn.gauge``) and the
        noise behind the error bars (``pn.residual_noise``).

    Raises
    ------
    ValueError
        For invalid input or arguments.

    Warns
    -----
    GaugeWarning
        When the data leave parameters undetermined (a purely translational
        parallel manipulator: X and Z translations only up to a common shift
        in the tool frame); the message names the directions and the rule
        that fixed them, or says that they were kept (inf std).
    """
    if isinstance(weighting, str) and weighting == "ml":
        raise ValueError("weighting='ml' is hybridreg.solve, the maximum-likelihood estimator")
    start = parse_init(init)
    options = pn_options(
        weighting,
        loss,
        loss_scale,
        max_iterations,
        gauge,
        init=start,
        multistart=multistart,
        seed=parse_seed(seed),
    )
    found, reg = run_pipeline(A, B, C, fixed, start, options, weighting, loss)
    emit(found, stacklevel=2)
    warn(reg.verdict, stacklevel=2)
    return reg
