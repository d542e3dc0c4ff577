"""Many registrations at once: the C++ core solves them on std::threads, GIL released."""

from __future__ import annotations

import time
import warnings
from typing import List, Optional, Sequence

import numpy as np

from hybridreg import _core
from hybridreg import dk as _dk
from hybridreg import pn as _pn
from hybridreg import uncertainty as _uncertainty
from hybridreg._validate import check_groups_for_dk, validate_inputs
from hybridreg.registration import Registration


def _as_stack(name: str, value) -> np.ndarray:
    try:
        stack = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: cannot convert to a float array ({exc})") from None
    if stack.ndim != 4 or stack.shape[2:] != (4, 4) or stack.shape[0] == 0:
        message = f"expected {name} to have shape (k, n, 4, 4) with k >= 1, got {stack.shape}"
        raise ValueError(message)
    return stack


def _threads(num_threads: Optional[int]) -> int:
    if num_threads is None:
        return 0  # the core takes std::thread::hardware_concurrency()
    if isinstance(num_threads, bool) or not isinstance(num_threads, int) or num_threads < 1:
        raise ValueError(f"num_threads must be None or a positive integer, got {num_threads!r}")
    return num_threads


def _problems(A, B, C, fixed):
    """Checked problems: lists of A, B, C (n, 4, 4) arrays and their labels."""
    A, B, C = _as_stack("A", A), _as_stack("B", B), _as_stack("C", C)
    k = A.shape[0]
    if not (B.shape[0] == C.shape[0] == k):
        message = f"A, B and C must hold the same number of problems, got {k}, {B.shape[0]}, {C.shape[0]}"
        raise ValueError(message)
    if fixed is not None:
        fixed = list(fixed)
        # One label sequence for every problem, or one per problem.
        per_problem = len(fixed) == k and all(not isinstance(f, str) for f in fixed)
        if not per_problem:
            fixed = [fixed] * k
    checked = []
    for i in range(k):
        try:
            checked.append(validate_inputs(A[i], B[i], C[i], None if fixed is None else fixed[i]))
        except ValueError as exc:
            raise ValueError(f"problem {i}: {exc}") from None
    return checked


def _dk_core(problems, method, translation, num_threads):
    motions = []
    for i, (_, B, C, labels) in enumerate(problems):
        try:
            motions.append(check_groups_for_dk(labels, B, C))
        except ValueError as exc:
            raise ValueError(f"problem {i}: {exc}") from None
    stack = [np.stack([p[j] for p in problems]) for j in range(3)]
    began = time.perf_counter()
    results = _core.solve_dk_batch(*stack, [_dk._label_string(p[3]) for p in problems],
                                   method, translation, num_threads)
    elapsed = (time.perf_counter() - began) / len(problems)
    return motions, results, elapsed


def solve_dk_batch(A, B, C, *, fixed: Optional[Sequence] = None, method: str = "auto",
                   translation: str = "resolve",
                   num_threads: Optional[int] = None) -> List[Registration]:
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
        except ``solve_time_s``, which is the batch's wall time divided by k.

    Raises
    ------
    ValueError
        For invalid input, prefixed with ``problem i:``.
    """
    _dk._check_choice("method", method, _dk.AX_YB_METHODS)
    _dk._check_choice("translation", translation, _dk.TRANSLATION_MODES)
    threads = _threads(num_threads)
    problems = _problems(A, B, C, fixed)
    motions, results, elapsed = _dk_core(problems, method, translation, threads)
    return [_dk._finish(a, b, c, labels, motion, result, elapsed)
            for (a, b, c, labels), motion, result in zip(problems, motions, results)]


def solve_pn_batch(A, B, C, *, fixed: Optional[Sequence] = None,
                   weighting: _pn.Weighting = "auto", loss: Optional[str] = None,
                   loss_scale: Optional[float] = None, max_iterations: int = 100,
                   gauge: _uncertainty.Gauge = "min_norm",
                   num_threads: Optional[int] = None) -> List[Registration]:
    """:func:`hybridreg.solve_pn` (started from D-K) for each of k problems, in parallel.

    The D-K starts and the PN solves both run in the C++ core on
    ``num_threads`` threads; the per-problem bookkeeping (residuals, error
    bars, gauge) runs in Python afterwards.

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
        except the timings (``solve_time_s``, ``details["init_time_s"]``:
        the batch's wall times divided by k).
    """
    mode, w_rot, w_trans = _pn._parse_weighting(weighting)
    loss_name, scale = _pn._parse_loss(loss, loss_scale)
    max_iterations = _pn._parse_count("max_iterations", max_iterations)
    gauge_rule, gauge_prior = _uncertainty.parse_gauge(gauge)
    threads = _threads(num_threads)
    problems = _problems(A, B, C, fixed)
    for i, problem in enumerate(problems):
        if problem[0].shape[0] < 3:
            raise ValueError(f"problem {i}: PN needs at least 3 measurements, "
                             f"got {problem[0].shape[0]}")
    try:
        motions, dk_results, dk_time = _dk_core(problems, "auto", "resolve", threads)
    except ValueError as exc:
        raise ValueError(f"{exc} (solve_pn_batch starts from D-K; use solve_pn with "
                         "init='multistart' for such problems)") from None
    starts, all_details = [], []
    for (a, b, c, labels), motion, result in zip(problems, motions, dk_results):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            dk = _dk._finish(a, b, c, labels, motion, result, dk_time)
        starts.append(dk)
        all_details.append({
            "weighting": weighting if isinstance(weighting, str) else "fixed",
            "loss": loss, "loss_scale": scale, "fixed": labels, "init": "dk", "dk": dk,
            "init_warnings": [str(w.message) for w in caught], "init_time_s": dk_time})
    stack = [np.stack([p[j] for p in problems]) for j in range(3)]
    began = time.perf_counter()
    results = _core.register_pn_batch(
        *stack, np.stack([s.X for s in starts]), np.stack([s.Y for s in starts]),
        np.stack([s.Z for s in starts]), weighting=mode, w_rot=w_rot, w_trans=w_trans,
        loss=loss_name, loss_scale=scale, max_iterations=max_iterations, num_threads=threads)
    elapsed = (time.perf_counter() - began) / len(problems)
    return [_pn._finish(a, b, c, details, result, elapsed, loss_name, gauge_rule, gauge_prior,
                        stacklevel=3)
            for (a, b, c, _), details, result in zip(problems, all_details, results)]


__all__ = ["solve_dk_batch", "solve_pn_batch"]
