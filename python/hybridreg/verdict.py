"""The verdict every solve carries: ok, or findings that say what is wrong and how to fix it.

A finding has a stable ``code``, one sentence, the fix where there is one,
and whether it makes the answer unusable (``hybridreg solve --strict`` exits
3 on those). docs/faults.md lists every code, its cause and its fix.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Optional, Tuple

from hybridreg.errors import HybridregWarning

if TYPE_CHECKING:
    from hybridreg.diagnosis import Diagnosis


class CautionWarning(HybridregWarning):
    """A finding that leaves the answer usable, with care (code and fix in the text)."""


class UnusableWarning(HybridregWarning):
    """A finding that makes the answer unusable: do not use it before fixing the cause."""


@dataclass(frozen=True)
class Finding:
    """One thing wrong with an answer.

    Attributes
    ----------
    code : str
        Stable identifier (docs/faults.md): ``misfit``, ``lock_labels``,
        ``not_converged``, ``undetermined``, ``few_measurements``,
        ``multistart``, ``outliers``, ``weak_data``.
    message : str
        What was found, in one sentence, with the measured numbers.
    fix : str
        What to do about it ('' when nothing is known to fix it).
    unusable : bool
        True when the answer must not be used before the cause is fixed.
    """

    code: str
    message: str
    fix: str = ""
    unusable: bool = False

    def __str__(self) -> str:
        return f"{self.code}: {self.message}" + (f"; {self.fix}" if self.fix else "")


@dataclass(frozen=True)
class GroupConsistency:
    """The model-free checks of one lock group (cpp/include/hybridreg/consistency.hpp).

    Attributes
    ----------
    group : str
        The lock label, 'C', 'B' or 'A'.
    size, pairs : int
        Its measurements, and the pairs of them compared.
    motion_deg : float
        Median rotation between paired measurements, degrees.
    angle_mismatch : float
        Median difference of the two moving streams' relative rotation angles
        over ``motion_deg`` (NaN when the group barely rotates); the model
        makes them equal.
    invariant_noise_deg : float
        Per-axis rotation noise of the two moving streams implied by those
        differences, degrees.
    fit_noise_deg : float
        The same implied by the residuals of the group's own A X = Y B fit
        (NaN when it was not solved, or the group only translates).
    fit_noise_ratio : float
        ``(fit_noise_deg / invariant_noise_deg)**2``: about 1 when the model
        fits; large when no transforms explain the data. For a group whose
        streams only translate: the squared misfit of the best rotation
        between their translations over that of the best reflection (1, or
        large when a stream is inverted and mirrors them).
    length_ratio : float
        Median ratio of the streams' translations along the screw axes (1
        when both use one length unit); for a translating group with too few
        screws, the scale of the best similarity between its translations.
    motions_agree, fit_agrees, lengths_agree : bool
        Each check against its threshold (``MAX_ANGLE_MISMATCH``,
        ``MAX_FIT_NOISE_RATIO``, ``MAX_LENGTH_RATIO`` in ``hybridreg._core``).
    answer_noise_deg, answer_noise_ratio : float
        PN and ML only (else NaN): the fit test for the returned X, Y, Z,
        with the group's mean locked pose.
    answer_agrees : bool
        The answer fits the group as well as the noise allows (a consistent
        group that the answer does not fit means a wrong minimum).
    """

    group: str
    size: int
    pairs: int
    motion_deg: float
    angle_mismatch: float
    invariant_noise_deg: float
    fit_noise_deg: float
    fit_noise_ratio: float
    length_ratio: float
    motions_agree: bool
    fit_agrees: bool
    lengths_agree: bool
    answer_noise_deg: float
    answer_noise_ratio: float
    answer_agrees: bool

    @property
    def ok(self) -> bool:
        return self.motions_agree and self.fit_agrees and self.lengths_agree

    def problems(self) -> str:
        """The failed checks in words ('' when none failed)."""
        out = []
        if not self.motions_agree:
            out.append(
                f"the two moving streams' rotations between measurements differ by "
                f"{100 * self.angle_mismatch:.0f} % of their size"
            )
        if not self.fit_agrees and math.isnan(self.fit_noise_deg):  # a translating group
            out.append(
                f"its streams' translations are mirrored: the best rotation between them "
                f"leaves {self.fit_noise_ratio:.3g}x the squared misfit of a reflection"
            )
        elif not self.fit_agrees:
            out.append(
                f"its own A X = Y B fit leaves {self.fit_noise_deg:.3g} deg of rotation "
                f"misfit where the data's noise is {self.invariant_noise_deg:.3g} deg"
            )
        if not self.lengths_agree:
            out.append(f"its streams' translations differ in scale by {self.length_ratio:.4g}x")
        return "; ".join(out)


_FIELDS = tuple(GroupConsistency.__dataclass_fields__)


def group_consistency(core_groups) -> Tuple[GroupConsistency, ...]:
    """The core's GroupConsistency structs as dataclasses."""
    return tuple(GroupConsistency(*(getattr(g, f) for f in _FIELDS)) for g in core_groups)


@dataclass(frozen=True)
class Verdict:
    """Whether an answer can be trusted: ``ok``, or its findings.

    Attributes
    ----------
    findings : tuple of Finding
        Empty when nothing was found.
    consistency : tuple of GroupConsistency
        The data's model-free checks, per lock group.
    diagnosis : hybridreg.diagnosis.Diagnosis, optional
        When the data failed those checks: the stream and fault that explain
        it, if one does.
    """

    findings: Tuple[Finding, ...] = ()
    consistency: Tuple[GroupConsistency, ...] = ()
    diagnosis: Optional[Diagnosis] = None

    @property
    def ok(self) -> bool:
        """No finding at all."""
        return not self.findings

    @property
    def usable(self) -> bool:
        """No finding that makes the answer unusable."""
        return not any(f.unusable for f in self.findings)

    @property
    def codes(self) -> Tuple[str, ...]:
        return tuple(f.code for f in self.findings)

    def __str__(self) -> str:
        if self.ok:
            return "ok"
        state = "UNUSABLE" if not self.usable else "usable with care"
        return f"{state}: " + ", ".join(self.codes)


# Findings the core's own warnings already announced (hybridreg.registration.emit).
_WARNED_BY_CORE = ("undetermined", "weak_data")


def warn(verdict: Verdict, stacklevel: int) -> None:
    """One warning per finding (stacklevel counted from the caller)."""
    for finding in verdict.findings:
        if finding.code in _WARNED_BY_CORE:
            continue
        category = UnusableWarning if finding.unusable else CautionWarning
        warnings.warn(str(finding), category, stacklevel=stacklevel + 1)
