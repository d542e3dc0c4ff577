"""The findings of a solve, from its facts: the verdict's rules in one place.

The solvers call :func:`assess` with what the core measured (the data's
consistency, convergence, outliers, the start, what is undetermined); the
rules that turn those facts into findings, and their words, are here.
"""

from __future__ import annotations

from typing import Callable, Mapping, Optional, Sequence

import numpy as np

from hybridreg import _core
from hybridreg.diagnosis import diagnose
from hybridreg.registration import labels_array
from hybridreg.verdict import Finding, Verdict, group_consistency

# Below this many measurements per lock group (or in all, without groups) the
# error bars' first-order coverage is not established (bench/covariance_check.py
# measures it from 10 + 10 on).
MIN_MEASUREMENTS_PER_GROUP = 8
# A share of measurements flagged as outliers above this is reported.
MAX_OUTLIER_FRACTION = 0.1


def _group_name(group, names: Mapping[str, str]) -> str:
    return names.get(group, f"lock group '{group}'")


def _misfit(consistency, diagnosis, names: Mapping[str, str]) -> Optional[Finding]:
    bad = [g for g in consistency if not g.ok]
    if not bad:
        return None
    where = "; ".join(
        f"{_group_name(g.group, names)} ({g.size} measurements): {g.problems()}" for g in bad
    )
    message = f"the fit does not explain the data: {where}"
    if diagnosis is not None and diagnosis.suspect is not None:
        suspect = diagnosis.suspect
        return Finding("misfit", f"{message}. {suspect.description()}", suspect.advice(), True)
    return Finding(
        "misfit",
        message,
        "check each stream's frame direction, quaternion order, length unit and pairing "
        "(docs/faults.md); hybridreg.diagnose found no single fault that explains it",
        True,
    )


def _answer_misfit(consistency, names: Mapping[str, str]) -> Optional[Finding]:
    if not all(g.ok for g in consistency):
        return None  # the data do not fit: misfit says so
    bad = [g for g in consistency if not g.answer_agrees]
    if not bad:
        return None
    where = "; ".join(
        f"{_group_name(g.group, names)}: {g.answer_noise_deg:.3g} deg of rotation misfit where its "
        f"data's noise is {g.invariant_noise_deg:.3g} deg"
        for g in bad
    )
    return Finding(
        "answer_misfit",
        f"the answer does not fit data that are consistent ({where}): the solver stopped in "
        "a wrong minimum, or outliers pulled a fit that has no robust loss",
        "use the default solve (it screens outliers) or a robust loss; start it elsewhere "
        "(init=, another --seed), or measure two lock groups of at least 3 measurements for "
        "the closed-form start",
        True,
    )


def _mislabels(wrong) -> Optional[Finding]:
    if not wrong:
        return None
    parts = "; ".join(
        f"#{m.index} is labelled '{m.label}' but its {m.label} lies {m.rotation_deg:.3g} deg, "
        f"{m.translation:.3g} from the group's"
        for m in wrong
    )
    indices = ", ".join(f"#{m.index}" for m in wrong)
    return Finding(
        "lock_labels",
        f"{len(wrong)} measurement(s) disagree with their lock label ({parts})",
        f"correct the labels of {indices}, or clear the fixed column to let the solver "
        "detect the groups",
        True,
    )


def _few(n: int, consistency) -> Optional[Finding]:
    sizes = [g.size for g in consistency]
    smallest = min(sizes) if sizes else n
    if smallest >= MIN_MEASUREMENTS_PER_GROUP:
        return None
    where = f"the smallest lock group has {smallest}" if sizes else f"there are {n}"
    return Finding(
        "few_measurements",
        f"{where} measurements: the error bars are first-order and their coverage is only "
        f"established from {MIN_MEASUREMENTS_PER_GROUP} per group on",
        f"measure at least {MIN_MEASUREMENTS_PER_GROUP} per lock group",
    )


def _outliers(n: int, outliers: Sequence[int]) -> Optional[Finding]:
    if n == 0 or len(outliers) <= MAX_OUTLIER_FRACTION * n:
        return None
    return Finding(
        "outliers",
        f"{len(outliers)} of {n} measurements ({100 * len(outliers) / n:.0f} %) were flagged "
        "as outliers and down-weighted",
        "check the flagged measurements (Registration.outliers) for a cause they share",
    )


def assess(
    A,
    B,
    C,
    *,
    given_fixed,
    consistency,
    mislabels=(),
    outliers: Sequence[int] = (),
    converged: bool = True,
    iterations: int = 0,
    undetermined: Optional[Finding] = None,
    multistart_seed: Optional[int] = None,
    multistart_reason: str = "",
    weak: Sequence[str] = (),
    diagnose_groups: Optional[Callable] = None,
    group_names: Optional[Mapping[str, str]] = None,
) -> Verdict:
    """The verdict of an answer from its facts (the solvers call this).

    diagnose_groups(groups) diagnoses data that fail their checks (default:
    :func:`hybridreg.diagnose` of A, B, C); group_names name the lock groups
    in the findings (default "lock group 'C'").
    """
    groups = group_consistency(consistency)
    diagnosis = None
    if not all(g.ok for g in groups):
        diagnosis = (
            diagnose(A, B, C, fixed=given_fixed)
            if diagnose_groups is None
            else diagnose_groups(groups)
        )
    n = len(A)
    found = [
        _misfit(groups, diagnosis, group_names or {}),
        # Wrong labels put readings in the wrong groups: the answer's misfit is theirs.
        None if mislabels else _answer_misfit(groups, group_names or {}),
        _mislabels(mislabels),
        None
        if converged
        else Finding(
            "not_converged",
            f"the solver stopped after {iterations} iterations without converging",
            "raise max_iterations, or look for a fault in the data (hybridreg.diagnose)",
            True,
        ),
        undetermined,
        None
        if multistart_seed is None
        else Finding(
            "multistart",
            f"the start was the random multistart (seed {multistart_seed}), not D-K"
            + (f": {multistart_reason}" if multistart_reason else ""),
            "measure two lock groups of at least 3 measurements each for the closed-form start",
        ),
        _outliers(n, outliers),
        _few(n, groups),
    ]
    found += [Finding("weak_data", text) for text in weak]
    if found[0] is not None:  # a misfit explains the outliers it makes
        found = [f for f in found if f is None or f.code != "outliers"]
    return Verdict(tuple(f for f in found if f is not None), groups, diagnosis)


# Fewer measurements than this are named as the cause of numerically
# undetermined directions (two lock groups of MIN_GROUP_SIZE = 3 each).
TOO_FEW_MEASUREMENTS = 6
_LOCKED = {
    "C": "the parallel manipulator (C)",
    "B": "the serial robot (B)",
    "A": "the marker in the tracker (A)",
}


def detected_lock_groups(A, B, C) -> np.ndarray:
    """The lock labels the core detects from the data ('' where none)."""
    *_, text = _core.check_measurements(A, B, C, None, True)
    return labels_array(text)


def _gauge_cause(kind: str, labels: np.ndarray) -> str:
    stream = {"tool gauge": "C", "base gauge": "B", "tracker gauge": "A"}[kind]
    if labels.size and np.all(labels == stream):
        return (
            f"a locked stream: {_LOCKED[stream]} was locked in every measurement; "
            "measure with it moving too"
        )
    moves = {
        "C": "the parallel manipulator only translates (a triglide-like gauge)",
        "B": "the serial robot only translates",
        "A": "the marker never turns",
    }
    fixes = {
        "C": "rotate the parallel manipulator in some measurements, or set t_X or t_Z "
        "from CAD (solve(gauge=('t_Z', xyz)))",
        "B": "rotate the serial robot in some measurements",
        "A": "turn the marker in some measurements",
    }
    return f"a stream that only translates: {moves[stream]}; {fixes[stream]}"


def undetermined_text(observability, A, B, C, fixed) -> Optional[str]:
    """One line on the directions the data leave undetermined, with the cause."""
    if observability is None or not observability.unobservable:
        return None
    n = len(A)
    labels = np.asarray(fixed) if fixed is not None else detected_lock_groups(A, B, C)
    parts = []
    for sub in observability.unobservable:
        rule = (
            " (reported under the minimum-norm gauge rule)"
            if sub.fixed_by_rule
            else " (their values are arbitrary: std inf)"
        )
        if sub.kind == "numerical":
            cause = (
                f"too few measurements ({n}; measure at least {TOO_FEW_MEASUREMENTS} in "
                "two lock groups)"
                if n < TOO_FEW_MEASUREMENTS
                else f"the motions do not constrain them ({sub.description}); vary the poses"
            )
        else:
            cause = _gauge_cause(sub.kind, labels)
        parts.append(f"{sub.dimension} direction(s), {sub.kind}{rule}: {cause}")
    return f"undetermined: {observability.rank_deficiency} of 18 directions: " + "; ".join(parts)


def undetermined_finding(observability, A, B, C, fixed) -> Optional[Finding]:
    """What the data leave undetermined: unusable unless a gauge rule fixed it."""
    text = undetermined_text(observability, A, B, C, fixed)
    if text is None:
        return None
    unusable = any(not sub.fixed_by_rule for sub in observability.unobservable)
    return Finding("undetermined", text, "", unusable)


def _warnings_of(core_warnings):
    """(weak-data texts, gauge texts) of the core's warnings."""
    weak = [w.message for w in core_warnings if w.kind == _core.WarningKind.hybridreg]
    gauge = [w.message for w in core_warnings if w.kind == _core.WarningKind.gauge]
    return weak, gauge


def dk_verdict(consistency, mislabels, core_warnings, A, B, C, given_fixed) -> Verdict:
    """The verdict of a D-K answer from the core's checks of its data."""
    weak, gauge = _warnings_of(core_warnings)
    undetermined = (
        Finding("undetermined", "; ".join(gauge), "see docs/uncertainty.md") if gauge else None
    )
    return assess(
        A,
        B,
        C,
        given_fixed=given_fixed,
        consistency=consistency,
        mislabels=mislabels,
        undetermined=undetermined,
        weak=weak,
    )


def pn_verdict(outcome, observability, A, B, C, given_fixed, multistart_asked: bool) -> Verdict:
    """The verdict of a PN or ML answer (outcome: the core's PnOutcome)."""
    result = outcome.registration
    weak, _ = _warnings_of(outcome.warnings)
    fallback = outcome.init == _core.PnInit.multistart and not multistart_asked
    return assess(
        A,
        B,
        C,
        given_fixed=given_fixed,
        consistency=outcome.consistency,
        mislabels=outcome.mislabels,
        outliers=result.outliers,
        converged=result.converged,
        iterations=result.iterations,
        undetermined=undetermined_finding(observability, A, B, C, outcome_labels(outcome)),
        multistart_seed=int(outcome.seed) if fallback else None,
        multistart_reason=outcome.init_reason,
        weak=weak,
    )


def outcome_labels(outcome) -> np.ndarray:
    return labels_array(outcome.fixed)


def solve_findings(registration, A, B, C, observability=None) -> list:
    """A registration's findings; for D-K, given the observability of the analysis at its
    answer, what that leaves undetermined replaces the lock groups' own gauge note."""
    found = list(registration.verdict.findings)
    if registration.method == "dk" and observability is not None:
        found = [f for f in found if f.code != "undetermined"]
        extra = undetermined_finding(observability, A, B, C, registration.fixed)
        if extra is not None:
            found.append(extra)
    return found
