"""Many registrations at once: the C++ core runs each problem's whole pipeline on
std::threads, GIL released."""

from __future__ import annotations

from typing import List, Optional, Sequence

from hybridreg import _core
from hybridreg import dk as _dk
from hybridreg import pn as _pn
from hybridreg import uncertainty as _uncertainty
from hybridreg._validate import as_array, as_labels, parse_threads
from hybridreg.registration import Registration, emit
from hybridreg.solve_options import Weighting, pn_options
from hybridreg.verdict import warn


def _batch_labels(fixed, k: int) -> list:
    """[] (detect), or one label list per problem."""
    if fixed is None:
        return []
    fixed = list(fixed)
    # One label sequence for every problem, or one per problem.
    per_problem = len(fixed) == k and all(not isinstance(f, str) for f in fixed)
    return [as_labels(f) for f in fixed] if per_problem else [as_labels(fixed)] * k


def _problem_count(A) -> int:
    return A.shape[0] if A.ndim == 4 else 0


def _run(core_batch, A, B, C, fixed, options, num_threads):
    """One call of the core's batch entry; the problems' warnings emitted for the caller."""
    threads = parse_threads(num_threads)
    A, B, C = as_array("A", A), as_array("B", B), as_array("C", C)
    labels = _batch_labels(fixed, _problem_count(A))
    outcomes = core_batch(A, B, C, labels, options, threads)
    for outcome in outcomes:
        emit(outcome.warnings, stacklevel=3)
    # Per problem: its outcome and its data, for the verdict.
    return [(o, (A[k], B[k], C[k], labels[k] if labels else None)) for k, o in enumerate(outcomes)]


def _warned(registrations: List[Registration]) -> List[Registration]:
    for reg in registrations:
        warn(reg.verdict, stacklevel=3)
    return registrations


def solve_dk_batch(
    A,
    B,
    C,
    *,
    fixed: Optional[Sequence] = None,
    method: str = "auto",
    translation: str = "resolve",
    num_threads: Optional[int] = None,
) -> List[Registration]:
    """:func:`hybridreg.solve_dk` for each of k problems, solved in parallel.

    Parameters
    ----------
    A, B, C : array_like, shape (k, n, 4, 4)
        k problems of n measurements each (frames as in :func:`hybridreg.solve_dk`).
    fixed : sequence, optional
        Lock labels: one sequence of n labels for every problem, or k such
        sequences; detected per problem when omitted.
    method, translation
        As in :func:`hybridreg.solve_dk`.
    num_threads : int, optional
        Threads of the C++ core; default ``os.cpu_count()`` (the core's
        ``std::thread::hardware_concurrency()``).

    Returns
    -------
    list of Registration
        Problem i's result, equal to ``solve_dk(A[i], B[i], C[i], ...)``
        (``solve_time_s`` is the problem's own time in its thread).

    Raises
    ------
    ValueError
        For invalid input, prefixed with ``problem i:``.
    """
    options = _dk.dk_options(method, translation)
    runs = _run(_core.solve_dk_batch, A, B, C, fixed, options, num_threads)
    return _warned([_dk.dk_registration(o, _dk.outcome_verdict(o, *d)) for o, d in runs])


def solve_pn_batch(
    A,
    B,
    C,
    *,
    fixed: Optional[Sequence] = None,
    weighting: Weighting = "paper",
    loss: Optional[str] = None,
    loss_scale: Optional[float] = None,
    max_iterations: int = 100,
    gauge: _uncertainty.Gauge = "min_norm",
    num_threads: Optional[int] = None,
) -> List[Registration]:
    """:func:`hybridreg.solve_pn` (started from D-K) for each of k problems, in parallel.

    Each problem runs through the whole PN pipeline (checks, D-K start, PN,
    gauge rule, error bars, residuals) in the C++ core on ``num_threads``
    threads.

    Parameters
    ----------
    A, B, C : array_like, shape (k, n, 4, 4)
        k problems of n measurements each.
    fixed : sequence, optional
        As in :func:`solve_dk_batch`. Every problem needs two lock groups of
        different kinds (the D-K start); use :func:`hybridreg.solve_pn` with
        ``init="multistart"`` for the others.
    weighting, loss, loss_scale, max_iterations, gauge
        As in :func:`hybridreg.solve_pn`.
    num_threads : int, optional
        As in :func:`solve_dk_batch`.

    Returns
    -------
    list of Registration
        Problem i's result, equal to ``solve_pn(A[i], B[i], C[i], ...)``
        except the timings, and that the warnings of all problems are emitted
        after the batch.
    """
    if isinstance(weighting, str) and weighting == "ml":
        raise ValueError(
            "weighting='ml' is hybridreg.solve_batch, the maximum-likelihood estimator"
        )
    return _pn_pipeline_batch(
        A, B, C, fixed, weighting, loss, loss_scale, max_iterations, gauge, num_threads
    )


def solve_batch(
    A,
    B,
    C,
    *,
    fixed: Optional[Sequence] = None,
    loss: Optional[str] = "auto",
    loss_scale: Optional[float] = None,
    max_iterations: int = 100,
    gauge: _uncertainty.Gauge = "min_norm",
    num_threads: Optional[int] = None,
) -> List[Registration]:
    """:func:`hybridreg.solve` (started from D-K) for each of k problems, in parallel.

    Each problem runs through the whole pipeline (checks, D-K start, the
    maximum-likelihood fit, gauge rule, error bars, residuals) in the C++ core
    on ``num_threads`` threads, with the noise estimated per problem.

    Parameters
    ----------
    A, B, C : array_like, shape (k, n, 4, 4)
        k problems of n measurements each.
    fixed, num_threads
        As in :func:`solve_pn_batch`.
    loss, loss_scale, max_iterations, gauge
        As in :func:`hybridreg.solve`.

    Returns
    -------
    list of Registration
        Problem i's result, equal to ``solve(A[i], B[i], C[i], ...)`` except
        the timings, and that the warnings of all problems are emitted after
        the batch.
    """
    return _pn_pipeline_batch(
        A, B, C, fixed, "ml", loss, loss_scale, max_iterations, gauge, num_threads
    )


def _pn_pipeline_batch(
    A, B, C, fixed, weighting, loss, loss_scale, max_iterations, gauge, num_threads
) -> List[Registration]:
    options = pn_options(weighting, loss, loss_scale, max_iterations, gauge)
    options.require_dk = True
    runs = _run(_core.solve_pn_batch, A, B, C, fixed, options, num_threads)
    return _warned([_pn.pn_registration(o, weighting, loss, options, d) for o, d in runs])


__all__ = ["solve_batch", "solve_dk_batch", "solve_pn_batch"]
