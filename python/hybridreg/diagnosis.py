"""Which stream is faulty, and how: the usual suspects tried one stream at a time.

When the data fail the model-free checks (hybridreg.verdict.GroupConsistency),
each suspect is applied to one stream and the checks are run again: the
suspect after which every lock group passes, and whose D-K fit is then the
best, is named with the measured before and after; a suspect whose fit is worse
in both rotation and translation explains nothing (in a smooth log a shifted
pairing passes the checks only by adding noise). The suspects:

- the stream inverted (frame direction: base <- flange given as flange <- base);
- its quaternions read in the other order (scalar first / scalar last), or
  every stream's;
- its lengths in another unit (the factor the screw translations show);
- its readings paired with the next or the previous measurement's.

Wrong lock labels are found by the core separately (finding ``lock_labels``).
Two devices (hand-eye, ``A_i X = Y B_i``) are the hybrid model's lock group
'C' with C the identity: :func:`diagnose_hand_eye` tries A's and B's suspects.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from typing import Callable, Dict, Iterator, Mapping, Optional, Sequence, Tuple

import numpy as np

from hybridreg import _core
from hybridreg._validate import Labels, as_array, as_labels
from hybridreg.verdict import GroupConsistency, group_consistency

STREAMS = ("A", "B", "C")
STREAM_NAMES = {"A": "tracker", "B": "serial", "C": "parallel"}
_STREAM_OF_NAME = {**{s: s for s in STREAMS}, **{v: k for k, v in STREAM_NAMES.items()}}
QUAT_ORDERS = ("wxyz", "xyzw")
# Length-unit factors a stream's lengths are snapped to (within 5 %).
UNIT_FACTORS = (1000.0, 0.001, 25.4, 1 / 25.4, 10.0, 0.1, 100.0, 0.01, 304.8, 1 / 304.8)
_SNAP = 0.05
DK_FIT, AX_YB_FIT = "a D-K fit", "an AX = YB fit"


def stream_of(name: str) -> str:
    """'A'/'tracker', 'B'/'serial', 'C'/'parallel' -> 'A', 'B', 'C'."""
    try:
        return _STREAM_OF_NAME[name]
    except KeyError:
        raise ValueError(
            f"unknown stream {name!r}: expected A (tracker), B (serial) or C (parallel)"
        ) from None


def invert(T: np.ndarray) -> np.ndarray:
    """Each rigid transform inverted."""
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[:, :3, :3], 1, 2)
    out[:, :3, :3] = Rt
    out[:, :3, 3] = -np.einsum("nij,nj->ni", Rt, T[:, :3, 3])
    out[:, 3, 3] = 1.0
    return out


def reorder_quaternions(T: np.ndarray, read_as: str) -> np.ndarray:
    """Poses whose quaternions, read in order ``read_as``, are re-read in the other order."""
    from hybridreg.io.rotations import matrix_to_quaternion, quaternion_to_matrix

    q = matrix_to_quaternion(T[:, :3, :3])  # (w, x, y, z) as read
    shift = 1 if read_as == "wxyz" else -1  # values (a, b, c, d) re-read as the other order
    out = T.copy()
    out[:, :3, :3] = quaternion_to_matrix(np.roll(q, shift, axis=1))
    return out


def scale_lengths(T: np.ndarray, factor: float) -> np.ndarray:
    out = T.copy()
    out[:, :3, 3] *= factor
    return out


def correct(
    A,
    B,
    C,
    *,
    invert_streams: Sequence[str] = (),
    quat_order: Optional[Mapping[str, str]] = None,
    read_as: Optional[Mapping[str, str]] = None,
    length_scale: Optional[Mapping[str, float]] = None,
) -> Tuple[np.ndarray, np.ndarray, Optional[np.ndarray]]:
    """A, B, C with the named fixes applied (the API side of ``--invert``,
    ``--quat-order STREAM=ORDER`` and ``--length-scale STREAM=FACTOR``).

    quat_order maps a stream to the order its quaternions really are in;
    read_as to the order they were read in (default wxyz). Lengths are
    multiplied by length_scale's factor, then streams are inverted. C may be
    None (two devices, hand-eye), and is then returned as None.
    """
    fix = stream_corrections(invert_streams, quat_order, read_as, length_scale)
    A, B, C = (None if T is None else fix(s, as_array(s, T)) for s, T in zip(STREAMS, (A, B, C)))
    return A, B, C


def stream_corrections(
    invert_streams: Sequence[str] = (),
    quat_order: Optional[Mapping[str, str]] = None,
    read_as: Optional[Mapping[str, str]] = None,
    length_scale: Optional[Mapping[str, float]] = None,
) -> Callable[[str, np.ndarray], np.ndarray]:
    """:func:`correct`'s fixes as a function (stream 'A', 'B' or 'C', poses) -> fixed poses,
    for one stream at a time (``load_streams(fix_poses=...)`` applies it to each log before
    its readings are paired). The arguments are checked here."""
    read = {stream_of(k): v for k, v in (read_as or {}).items()}
    orders = {}
    for name, order in (quat_order or {}).items():
        stream = stream_of(name)
        if order not in QUAT_ORDERS:
            raise ValueError(f"quaternion order of {stream}: expected wxyz or xyzw, got {order!r}")
        orders[stream] = order
    scales = {}
    for name, factor in (length_scale or {}).items():
        stream = stream_of(name)
        if not (np.isfinite(factor) and factor > 0):
            raise ValueError(
                f"length scale of {stream}: expected a positive factor, got {factor!r}"
            )
        scales[stream] = float(factor)
    inverted = {stream_of(name) for name in invert_streams}

    def fix(stream: str, T: np.ndarray) -> np.ndarray:
        T = T.copy()
        was = read.get(stream, "wxyz")
        if orders.get(stream, was) != was:
            T = reorder_quaternions(T, was)
        if stream in scales:
            T = scale_lengths(T, scales[stream])
        return invert(T) if stream in inverted else T

    return fix


def _snap(factor: float) -> float:
    for known in UNIT_FACTORS:
        if abs(factor / known - 1.0) < _SNAP:
            return known
    return float(f"{factor:.3g}")


def _factor_text(factor: float) -> str:
    return f"{factor:.6g}"


@dataclass(frozen=True)
class Suspect:
    """A fault of one stream that explains the data.

    Attributes
    ----------
    stream : str
        'A' (tracker), 'B' (serial), 'C' (parallel), or 'ABC' ('AB' for two
        devices): every stream.
    fault : str
        ``"inverted"``, ``"quaternion_order"``, ``"length_unit"`` or ``"pairing"``.
    detail : str
        The reading order that fits (``"xyzw"``), the factor (``"1000"``) or
        the shift (``"+1"``: reading i + 1 belongs to measurement i).
    before, after : tuple of float
        Median rotation (deg) and translation (length unit) residual of a D-K
        fit (an AX = YB fit for two devices) without and with the fix (NaN
        where it could not solve).
    fix : str
        The command-line option that applies it ('' for a pairing, which
        only the file's author can mend).
    still_failing : tuple of str
        The lock groups that still fail with the fix (a second fault):
        fix this one, then diagnose again.
    """

    stream: str
    fault: str
    detail: str
    before: Tuple[float, float]
    after: Tuple[float, float]
    fix: str
    still_failing: Tuple[str, ...] = ()
    fit: str = DK_FIT  # whose residuals before and after are (two devices: AX_YB_FIT)
    # The same fault of another stream that explains the data as well: its CLI
    # fix. Two streams alone cannot tell which one is in the other unit, nor
    # which one is inverted (A^-1 Y = X B: X and Y swap roles).
    or_instead: str = ""

    def advice(self) -> str:
        """What to do, on the command line and in Python."""
        if not self.fix:
            return (
                f"pair each reading of {self.stream} with the measurement it belongs to "
                "(in logs: check the devices' clocks)"
            )
        streams = list(self.stream)
        if self.fault == "inverted":
            argument = f"invert_streams={streams!r}"
        elif self.fault == "quaternion_order":
            argument = f"quat_order={dict.fromkeys(streams, self.detail)!r}"
        else:
            argument = f"length_scale={dict.fromkeys(streams, float(self.detail))!r}"
        streams_given = "A, B, C" if self.fit == DK_FIT else "A, B, None"  # no C: two devices
        return f"rerun with {self.fix} (in Python: hybridreg.correct({streams_given}, {argument}))"

    def description(self) -> str:
        who = (
            "every stream"
            if len(self.stream) > 1
            else f"the {STREAM_NAMES[self.stream]} stream ({self.stream})"
        )
        what = {
            "inverted": "fits when inverted",
            "quaternion_order": f"fits with its quaternions read as {self.detail}",
            "length_unit": f"fits with its lengths multiplied by {self.detail}",
            "pairing": (
                f"fits when each of its readings is paired with measurement "
                f"{'i - 1' if self.detail == '+1' else 'i + 1'}'s"
            ),
        }[self.fault]
        text = (
            f"{who[0].upper()}{who[1:]} {what}: the median residuals of {self.fit} go from "
            f"{self.before[0]:.3g} deg and {self.before[1]:.3g} input length unit to "
            f"{self.after[0]:.3g} deg and {self.after[1]:.3g} input length unit"
        )
        if self.or_instead:
            which = {
                "length_unit": "is in the other unit; the logs' declared units can",
                "inverted": "is inverted; with the other one inverted X and Y swap roles",
            }[self.fault]
            text += (
                f" (or {self.or_instead}: the checks cannot tell which of the two streams {which})"
            )
        if self.still_failing:
            groups = ", ".join(f"'{g}'" for g in self.still_failing)
            text += f"; lock group {groups} still fails with it (a second fault: fix this first)"
        return text


@dataclass(frozen=True)
class Diagnosis:
    """What the data's model-free checks found, and the fault that explains a failure.

    Attributes
    ----------
    consistent : bool
        Every lock group passed the checks.
    consistency : tuple of GroupConsistency
        The checks per lock group.
    suspect : Suspect, optional
        The fault that explains a failure, when one of the suspects does.
    tried : int
        Suspects tried.
    message : str
        The above in words.
    """

    consistent: bool
    consistency: Tuple[GroupConsistency, ...]
    suspect: Optional[Suspect]
    tried: int
    message: str


def _check(A, B, C, fixed) -> Tuple[GroupConsistency, ...]:
    groups, _ = _core.check_consistency(A, B, C, fixed)
    return group_consistency(groups)


def _dk_medians(A, B, C, fixed) -> Tuple[float, float]:
    options = _core.DkOptions()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            outcome = _core.solve_dk(A, B, C, fixed, options)
    except ValueError:
        return (float("nan"), float("nan"))
    residuals = outcome.residuals
    return (float(np.median(residuals.rotation_deg)), float(np.median(residuals.translation)))


def _candidates(
    poses: Dict[str, np.ndarray], groups, read_as: Mapping[str, str], streams: Sequence[str]
) -> Iterator[Tuple[str, str, str, Dict[str, np.ndarray], slice, str]]:
    """(stream, fault, detail, fixed poses, kept measurements, CLI fix) per suspect of the
    measured streams."""
    keep_all = slice(None)
    for s in streams:
        yield s, "inverted", "", {**poses, s: invert(poses[s])}, keep_all, f"--invert {s}"
    orders = {s: [read_as[s]] if s in read_as else list(QUAT_ORDERS) for s in streams}
    for s in streams:
        for was in orders[s]:
            other = QUAT_ORDERS[1 - QUAT_ORDERS.index(was)]
            fixed_poses = {**poses, s: reorder_quaternions(poses[s], was)}
            yield s, "quaternion_order", other, fixed_poses, keep_all, f"--quat-order {s}={other}"
    # Every stream at once: from their common reading order when it is known.
    known = all(len(orders[s]) == 1 and orders[s] == orders["A"] for s in streams)
    for was in orders["A"] if known else QUAT_ORDERS:
        other = QUAT_ORDERS[1 - QUAT_ORDERS.index(was)]
        every = {**poses, **{s: reorder_quaternions(poses[s], was) for s in streams}}
        yield "".join(streams), "quaternion_order", other, every, keep_all, f"--quat-order {other}"
    moving = {"C": ("A", "B"), "B": ("A", "C"), "A": ("B", "C")}
    for g in groups:
        ratio = g.length_ratio
        if g.lengths_agree or not np.isfinite(ratio) or ratio <= 0:
            continue
        p, q = moving[g.group]
        for s, factor in ((q, _snap(ratio)), (p, _snap(1.0 / ratio))):
            text = _factor_text(factor)
            yield (
                s,
                "length_unit",
                text,
                {**poses, s: scale_lengths(poses[s], factor)},
                keep_all,
                (f"--length-scale {s}={text}"),
            )
    n = len(poses["A"])
    for s in streams:
        for shift in (1, -1):
            kept = slice(0, n - 1) if shift == 1 else slice(1, n)
            shifted = {k: v[kept] for k, v in poses.items()}
            shifted[s] = poses[s][1:] if shift == 1 else poses[s][:-1]
            yield s, "pairing", f"{shift:+d}", shifted, kept, ""


def diagnose(
    A,
    B,
    C,
    *,
    fixed: Optional[Labels] = None,
    read_as: Optional[Mapping[str, str]] = None,
) -> Diagnosis:
    """Check the data against the model without solving it, and name the fault.

    Parameters
    ----------
    A, B, C : array_like, shape (n, 4, 4)
        As for :func:`hybridreg.solve`.
    fixed : sequence of str, optional
        Lock labels (detected when omitted).
    read_as : mapping, optional
        Per stream, the quaternion order its file was read in, when known
        (only the other order is then tried).

    Returns
    -------
    Diagnosis
        Costs one consistency check (microseconds) when the data pass; when
        they fail, one check and one D-K fit per suspect (about 20).
    """
    poses = {"A": as_array("A", A), "B": as_array("B", B), "C": as_array("C", C)}
    core_groups, labels = _core.check_consistency(
        poses["A"], poses["B"], poses["C"], as_labels(fixed)
    )
    label_list = [c.strip() for c in labels]
    groups = group_consistency(core_groups)
    return _diagnose(poses, groups, label_list, read_as or {}, STREAMS, _dk_medians, DK_FIT)


def hand_eye_streams(A, B) -> Dict[str, np.ndarray]:
    """A, B and C = I: two devices as the hybrid model's lock group 'C' (A X = Y B)."""
    A, B = as_array("A", A), as_array("B", B)
    return {"A": A, "B": B, "C": np.broadcast_to(np.eye(4), A.shape)}


def diagnose_hand_eye(
    A, B, *, consistency=None, read_as: Optional[Mapping[str, str]] = None
) -> Diagnosis:
    """:func:`diagnose` for two devices, ``A_i X = Y B_i``: A's and B's suspects.

    consistency: the data's checks (hybridreg.verdict.GroupConsistency, one
    group 'C'), when the solve has them; they are computed otherwise.
    """
    poses = hand_eye_streams(A, B)
    labels = ["C"] * len(poses["A"])
    if consistency is None:
        consistency = _check(poses["A"], poses["B"], poses["C"], labels)
    return _diagnose(
        poses,
        tuple(consistency),
        labels,
        read_as or {},
        ("A", "B"),
        ax_yb_medians,
        AX_YB_FIT,
    )


def ax_yb_medians(A, B, C, fixed) -> Tuple[float, float]:
    """Median rotation (deg) and translation residual of the closed-form AX = YB fit (C, fixed:
    unused, as D-K's medians take them)."""
    try:
        outcome = _core.solve_ax_yb(A, B, _core.AxYbOptions())
    except ValueError:
        return (float("nan"), float("nan"))
    X, Y = outcome.report.fields["X"], outcome.report.fields["Y"]
    residuals = _core.compute_residuals(A, B, C, X, Y, np.eye(4))
    return (float(np.median(residuals.rotation_deg)), float(np.median(residuals.translation)))


def _worse(after: Tuple[float, float], before: Tuple[float, float]) -> bool:
    """The fit's median rotation and translation residuals both grow with the fix."""
    return bool(
        np.all(np.isfinite(before))
        and np.all(np.isfinite(after))
        and after[0] > before[0]
        and after[1] > before[1]
    )


def _diagnose(
    poses: Dict[str, np.ndarray],
    groups,
    label_list,
    read_as: Mapping[str, str],
    streams: Sequence[str],
    medians: Callable,
    fit_name: str,
) -> Diagnosis:
    """The suspects of the streams tried, given the data's checks (groups); medians(A, B, C,
    labels) gives the fit's median residuals (fit_name, e.g. "a D-K fit")."""
    if all(g.ok for g in groups):
        return Diagnosis(True, groups, None, 0, "every lock group passes the model-free checks")
    before = medians(poses["A"], poses["B"], poses["C"], label_list)
    failing = sum(not g.ok for g in groups)
    explained = []  # (rank, suspect) of each suspect that mends a group
    tried = 0
    for stream, fault, detail, fixed_poses, kept, fix in _candidates(
        poses, groups, read_as, streams
    ):
        tried += 1
        kept_labels = label_list[kept]
        try:
            after_groups = _check(fixed_poses["A"], fixed_poses["B"], fixed_poses["C"], kept_labels)
        except ValueError:
            continue
        left = sum(not g.ok for g in after_groups)
        # Two faults at once: the suspect that mends the most groups, and leaves the fewest
        # checks failing in the others, is named first.
        if not after_groups or left >= failing:
            continue
        checks = sum(
            (not g.motions_agree) + (not g.fit_agrees) + (not g.lengths_agree) for g in after_groups
        )
        after = medians(fixed_poses["A"], fixed_poses["B"], fixed_poses["C"], kept_labels)
        if _worse(after, before):
            # The checks pass only because the fix made the data noisier (a reading shifted
            # in a smooth log inflates the noise the checks measure): it explains nothing.
            continue
        rank = (
            left,
            checks,
            np.nan_to_num(after[1], nan=np.inf),
            np.nan_to_num(after[0], nan=np.inf),
        )
        still = tuple(g.group for g in after_groups if not g.ok)
        explained.append(
            (rank, Suspect(stream, fault, detail, before, after, fix, still, fit_name))
        )
    explained.sort(key=lambda pair: pair[0])
    suspect = explained[0][1] if explained else None
    if suspect is not None and suspect.fault in ("length_unit", "inverted"):
        best = explained[0][0][:2]
        ties = [s for r, s in explained[1:] if r[:2] == best and s.fault == suspect.fault]
        others = [s.fix for s in ties if s.stream != suspect.stream]
        if others:
            suspect = dataclasses.replace(suspect, or_instead=others[0])
    if suspect is None:
        message = f"the data fail the model-free checks and none of {tried} suspects explains it"
    else:
        message = suspect.description()
    return Diagnosis(False, groups, suspect, tried, message)
