"""hybridreg.solve, the recommended estimator: lock-structure maximum likelihood and its verdict."""

from __future__ import annotations

from typing import Optional

from hybridreg import uncertainty as _uncertainty
from hybridreg._validate import Labels
from hybridreg.pn import run_pipeline
from hybridreg.registration import Registration, emit
from hybridreg.solve_options import DEFAULT_MULTISTART, DEFAULT_SEED, parse_init, parse_seed
from hybridreg.solve_options import pn_options as _options
from hybridreg.verdict import warn


def solve(
    A,
    B,
    C,
    *,
    fixed: Optional[Labels] = None,
    init="dk",
    loss: Optional[str] = "auto",
    loss_scale: Optional[float] = None,
    max_iterations: int = 100,
    multistart: int = DEFAULT_MULTISTART,
    seed: Optional[int] = DEFAULT_SEED,
    gauge: _uncertainty.Gauge = "min_norm",
    noise: Optional[dict] = None,
    noise_model: str = "absolute",
) -> Registration:
    """Maximum-likelihood X, Y, Z of ``A_i X = Y B_i Z C_i``, with error bars and a verdict.

    The lock-structure estimator (docs/ml.md): the locked
    poses C0, B0, A0 are unknowns, each locked reading an observation of its
    group's pose, and each chain residual is whitened by the covariance
    propagated from the noise of the streams that moved; the noise of A, B
    and C is estimated (or given by ``noise``). A Gauss-Newton fit in the
    core (``ml_problem.cpp``), started from :func:`hybridreg.solve_dk` or
    from PN's multistart. It is the recommended estimator: the most accurate
    (within a few % of a known-noise oracle in ``bench/efficiency.py``) and
    independent of the length unit. :func:`hybridreg.solve_pn` is the
    paper's PN.

    Parameters
    ----------
    A, B, C : array_like, shape (n, 4, 4)
        ``A_i``: marker -> tracker; ``B_i``: serial flange -> serial base;
        ``C_i``: tool (platform) -> parallel-manipulator base. Translations in
        any one length unit; the answer's translations are in the same unit.
    fixed : sequence of str, optional
        Per measurement 'C', 'B', 'A' or '': which transform was held
        constant (detected when omitted).
    init, multistart, seed, gauge
        The start, the cap on random starts, the multistart's seed and the
        tool-gauge rule, as in :func:`hybridreg.solve_pn` (the multistart runs
        PN with ``weighting="auto"``).
    loss : "auto", None or "cauchy"
        ``"auto"`` (default): test the measurements for outliers at a
        family-wise 5 % and re-solve with a Cauchy loss when some fail; None:
        no test; ``"cauchy"``: the Cauchy loss from the start.
    loss_scale : float, optional
        Where the Cauchy loss leaves the quadratic regime, in standardised
        units (default ``DEFAULT_LOSS_SCALE``).
    max_iterations : int
        Gauss-Newton iterations per fit.
    noise : dict, optional
        The sensor noise, ``{"A": (deg, length), "B": ..., "C": ...}`` (std of
        the rotation about each axis and of each translation component), or
        ``{"A": proportion, ...}`` with ``noise_model="relative"``. Estimated
        from the data when omitted.
    noise_model : "absolute" or "relative"
        Isotropic noise per stream, or the paper's Section 5 model (std
        proportional to each nominal value).

    Returns
    -------
    Registration
        ``method="ml"``; ``standardized_residuals`` per measurement and
        ``outliers`` those the test flagged; ``covariance``,
        ``rotation_std_deg`` and ``translation_std`` the error bars,
        ``observability`` what the data determine, ``verdict`` whether the
        answer can be trusted, and ``ml``
        (:class:`hybridreg.solve_info.MlInfo`) the fit's record: the noise
        per stream behind it (``ml.noise``), the start, the fits, the outlier
        screen and the group poses.

    Raises
    ------
    ValueError
        For invalid input or arguments.

    Warns
    -----
    GaugeWarning
        When the data leave parameters undetermined (as in
        :func:`hybridreg.solve_pn`).
    CautionWarning, UnusableWarning
        When the verdict finds the answer doubtful or unusable.
    """
    start = parse_init(init)
    options = _options(
        "ml",
        loss,
        loss_scale,
        max_iterations,
        gauge,
        init=start,
        multistart=multistart,
        seed=parse_seed(seed),
        noise=noise,
        noise_model=noise_model,
    )
    found, reg = run_pipeline(A, B, C, fixed, start, options, "ml", loss, noise_model)
    emit(found, stacklevel=2)
    warn(reg.verdict, stacklevel=2)
    return reg
