"""Pairing timed readings of the devices into measurements.

Three ways (``segments``), chosen from the logs unless the user says:

- "readings": sparse logs (one reading per device per measurement, the lock
  protocol): one reading of each stream whose timestamps agree within
  ``max_dt`` seconds;
- "still": continuous logs of a stop-and-go run: each interval where every
  device stands still becomes one measurement, its readings' mean;
- "all": continuous motion: every tracker reading, the other streams
  interpolated at its time (:mod:`hybridreg.io.interpolation`).

Before that, each stream's clock offset to the tracker's is applied
(estimated by :mod:`hybridreg.io.offsets`, given, or none). Readings that join
no measurement (e.g. the tracker streaming while the robots moved) are
skipped and counted.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace
from typing import Dict, Optional, Tuple

import numpy as np

from hybridreg._validate import check_choice
from hybridreg.errors import HybridregWarning
from hybridreg.io.files import Dataset
from hybridreg.io.interpolation import DEFAULT_MAX_GAP, angular_speed, interpolate
from hybridreg.io.offsets import (
    MAX_OFFSET_S,
    ClockOffset,
    check_seconds,
    clock_offsets,
    offset_warnings,
    parse_time_offset,
)
from hybridreg.io.segments import MIN_STILL_S, common_still, segment_means, still_mask

STREAM_NAMES = ("tracker", "serial", "parallel")
# Lock-protocol measurements are static: each device is read while it stands
# still, and controllers and trackers log at 100 Hz or more, so readings of
# one measurement lie within one sample period (<= 10 ms) of each other.
# Measurements themselves are seconds apart, so 10 ms never joins two.
DEFAULT_MAX_DT = 0.010
SEGMENT_MODES = ("auto", "still", "all")
# "auto" takes still segments when there are a few of them and they hold a
# good share of the log (a stop-and-go run holds its stations for most of it);
# continuous motion stands still only where a device turns round.
MIN_STILL_SEGMENTS = 3
STILL_SHARE = 0.25


@dataclass(frozen=True)
class Stream:
    """The timed poses of one device.

    Attributes
    ----------
    path : str
        The file (or bag and frames) read.
    times : ndarray, shape (n,)
        Seconds, strictly increasing.
    poses : ndarray, shape (n, 4, 4)
        Rigid transforms, in the source's length unit.
    lines : ndarray of int, shape (n,)
        Line of the file of each reading (0 when there is none, e.g. a bag).
    length_unit : str
        "m" when the format fixes it, "" when it is the file's own.
    duplicates : int
        Readings dropped as exact copies of the one before (the same time and
        pose: a logger writing one message twice); counted as skipped.
    """

    path: str
    times: np.ndarray
    poses: np.ndarray
    lines: np.ndarray
    length_unit: str = ""
    duplicates: int = 0


TIMELINE_POINTS = 4000  # per stream: enough to see the motion, small enough for a report


@dataclass(frozen=True)
class Timeline:
    """What the report's time plot shows of continuous logs.

    Attributes
    ----------
    speeds : dict
        Per stream: (times on the stream's own clock, angular speed in deg/s),
        block means of consecutive readings, at most TIMELINE_POINTS.
    still : tuple of (float, float)
        The still segments (tracker clock, seconds), each one measurement;
        empty unless the readings became still segments.
    """

    speeds: Dict[str, Tuple[np.ndarray, np.ndarray]]
    still: Tuple[Tuple[float, float], ...] = ()


def _timeline(streams: Dict[str, Stream], still) -> Timeline:
    speeds = {}
    for name, stream in streams.items():
        mid, speed = angular_speed(stream.times, stream.poses)
        block = max(1, -(-mid.size // TIMELINE_POINTS))
        usable = mid.size // block * block
        speeds[name] = tuple(
            v[:usable].reshape(-1, block).mean(axis=1) for v in (mid, np.degrees(speed))
        )
    return Timeline(speeds, tuple(still))


@dataclass(frozen=True)
class StreamDataset(Dataset):
    """A :class:`hybridreg.io.files.Dataset` made from associated streams.

    Three devices (tracker, serial, parallel) or two (tracker and serial, the
    hand-eye problem A X = Y B: then C is the identity and ``sources`` has no
    "parallel").

    Attributes (besides those of Dataset)
    ----------
    length_unit : str
        Unit of the translations: "m" for TUM, ethz-asl and bags, "" when
        it is the files' own (the ``columns`` format).
    times : ndarray, shape (n,)
        Tracker time of each measurement, seconds (a still segment's middle).
    skipped : dict
        Readings of each stream ("tracker", "serial", "parallel") that joined
        no measurement, exact duplicates included (``Stream.duplicates``).
    sources : dict
        The file of each stream.
    max_dt : float
        The association tolerance of "readings", seconds.
    segments : str
        How readings became measurements: "readings", "still" or "all"
        (module docstring); ``segments_reason`` says why.
    moving : dict, optional
        "still" only: of the skipped readings, those taken while a device
        moved (inside the span every stream covers).
    scatter : dict, optional
        "still" only: per stream, (n, 2) the RMS rotation (degrees) and RMS
        translation (length unit) of a segment's readings about their mean:
        the noise of a single reading, for a noise model; the mean's own
        is smaller by the square root of the segment's readings.
    max_gap : float
        Longest interval between two readings that interpolation bridges, s.
    time_offset : dict
        Per stream other than the tracker: seconds added to its stamps to put
        them on the tracker's clock (None: could not be determined, not
        applied); ``time_offset_std`` its standard deviation (None unless
        estimated) and ``time_offset_how`` "estimated", "given" or "none".
    warnings : tuple of str
        What the user must know about the association (an offset that could
        not be determined), also emitted as HybridregWarning.
    timeline : Timeline, optional
        Continuous logs only: the streams' angular speeds and the still
        segments, for the report's time plot.
    """

    length_unit: str = ""
    times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    skipped: Dict[str, int] = field(default_factory=dict)
    sources: Dict[str, str] = field(default_factory=dict)
    max_dt: float = DEFAULT_MAX_DT
    segments: str = "readings"
    segments_reason: str = ""
    moving: Optional[Dict[str, int]] = None
    scatter: Optional[Dict[str, np.ndarray]] = None
    max_gap: float = DEFAULT_MAX_GAP
    time_offset: Dict[str, Optional[float]] = field(default_factory=dict)
    time_offset_std: Dict[str, Optional[float]] = field(default_factory=dict)
    time_offset_how: Dict[str, str] = field(default_factory=dict)
    warnings: Tuple[str, ...] = ()
    timeline: Optional[Timeline] = None


def _span(stream: Stream) -> str:
    lines = f"lines {stream.lines[0]}-{stream.lines[-1]}, " if stream.lines[-1] else ""
    return f"{lines}times {stream.times[0]:.6f}-{stream.times[-1]:.6f} s"


def _check_overlap(streams: Dict[str, Stream], offsets: Dict[str, ClockOffset]) -> None:
    """Every two streams' spans overlap (on the tracker's clock, once shifted)."""
    for a, b in (("serial", "tracker"), ("parallel", "tracker"), ("parallel", "serial")):
        if a not in streams or b not in streams:
            continue
        sa, sb = streams[a], streams[b]
        if sa.times[-1] < sb.times[0] or sb.times[-1] < sa.times[0]:
            shifts = [
                f"the {n} stream by {offsets[n].seconds:+.6g} s"
                for n in (a, b)
                if n in offsets and offsets[n].seconds
            ]
            unknown = [
                f"the {n} stream's clock offset could not be determined ({offsets[n].reason})"
                for n in (a, b)
                if n in offsets and offsets[n].seconds is None
            ]
            gap = max(sb.times[0] - sa.times[-1], sa.times[0] - sb.times[-1])
            # A wider search helps only where the search stopped short of the other log
            # (not where no offset is estimated: sparse or stop-and-go pairing).
            short = any(
                offsets[n].seconds is None and offsets[n].reason.startswith("no lag")
                for n in (a, b)
                if n in offsets
            )
            clocks = (
                f"once shifted ({', '.join(shifts)}); is the offset right?"
                if shifts
                else f"they are {gap:.4g} s apart; "
                + "; ".join(unknown + ["are both clocks the same?"])
                + " If they differ, give the offset (time_offset, --time-offset SECONDS)"
                + (" or search lags that far (max_offset, --max-offset S)" if short else "")
            )
            raise ValueError(
                f"{sa.path}: the {a} stream ({_span(sa)}) does not overlap the "
                f"{b} stream's times ({sb.path}: {_span(sb)}); {clocks}"
            )


def _nearest(times: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Index of the reading of ``times`` nearest to each of ``at``."""
    right = np.searchsorted(times, at).clip(0, times.size - 1)
    left = (right - 1).clip(0)
    return np.where(np.abs(times[left] - at) <= np.abs(times[right] - at), left, right)


def associate(
    streams: Dict[str, Stream], max_dt: float
) -> Tuple[Dict[str, np.ndarray], Dict[str, int]]:
    """Indices into each stream of the associated measurements, and the skipped counts.

    The stream with the fewest readings leads: each of its readings takes the
    nearest reading of each other stream, and becomes a measurement when all
    three lie within ``max_dt`` of each other. A reading claimed by two
    leaders goes to the nearer one.
    """
    names = [name for name in STREAM_NAMES if name in streams]
    lead = min(names, key=lambda name: streams[name].times.size)
    at = streams[lead].times
    picks = {lead: np.arange(at.size)}
    keep = np.ones(at.size, dtype=bool)
    for name in names:
        if name == lead:
            continue
        idx = _nearest(streams[name].times, at)
        gap = np.abs(streams[name].times[idx] - at)
        keep &= gap <= max_dt
        order = np.lexsort((gap, idx))  # by claimed reading, nearest first
        first = np.r_[True, idx[order][1:] != idx[order][:-1]]
        keep[order[~first]] = False
        picks[name] = idx
    stamps = np.stack([streams[name].times[picks[name]] for name in names])
    keep &= stamps.max(axis=0) - stamps.min(axis=0) <= max_dt
    picks = {name: idx[keep] for name, idx in picks.items()}
    if not keep.any():
        shown = ", ".join(f"{streams[n].path} ({_span(streams[n])})" for n in names)
        raise ValueError(
            f"{streams[lead].path}: no reading of the {lead} stream has readings "
            f"of the others within max_dt = {max_dt:g} s ({shown}); raise "
            "--max-dt or check the clocks"
        )
    skipped = {name: int(streams[name].times.size - picks[name].size) for name in names}
    return picks, skipped


def _sparse_stream(streams: Dict[str, Stream], max_gap: float) -> Optional[str]:
    """The first stream whose readings are typically further apart than max_gap."""
    for name, stream in streams.items():
        if stream.times.size < 3 or float(np.median(np.diff(stream.times))) > max_gap:
            return name
    return None


def _spacing(stream: Stream) -> str:
    if stream.times.size < 2:
        return "one reading"
    return f"median spacing {float(np.median(np.diff(stream.times))):.3g} s"


def _choose_segments(
    segments: str, streams: Dict[str, Stream], still: Optional[Dict[str, np.ndarray]], max_gap
) -> Tuple[str, str]:
    """The association mode ("readings", "still" or "all") and why it was used."""
    sparse = _sparse_stream(streams, max_gap)
    if sparse is not None:
        why = (
            f"the {sparse} log is sparse ({_spacing(streams[sparse])}, above max_gap {max_gap:g} s)"
        )
        if segments != "auto":
            raise ValueError(
                f"{streams[sparse].path}: segments={segments!r} needs continuous logs, but {why}; "
                "use segments='auto' to pair single readings within max_dt"
            )
        return "readings", f"{why}: single readings paired within max_dt"
    assert still is not None  # None only for sparse logs, handled above
    intervals = common_still({n: s.times for n, s in streams.items()}, still, max_gap)
    lead = streams["tracker"].times
    share = sum(hi - lo for lo, hi in intervals) / max(lead[-1] - lead[0], 1e-300)
    found = f"{len(intervals)} still segments cover {100 * share:.0f}% of the tracker log"
    if segments == "still":
        return "still", f"as asked: {found}"
    if segments == "all":
        return "all", f"as asked: every tracker reading, the others interpolated ({found})"
    if len(intervals) >= MIN_STILL_SEGMENTS and share >= STILL_SHARE:
        return "still", f"stop-and-go: {found}"
    return "all", f"continuous motion: {found}; every tracker reading, the others interpolated"


def _used(times: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Readings that bracket (or equal) one of the times ``at``."""
    used = np.zeros(times.size, dtype=bool)
    right = np.searchsorted(times, at).clip(0, times.size - 1)
    used[right] = True
    used[(right - 1).clip(0)[times[right] != at]] = True
    return used


def _interpolated(shifted: Dict[str, Stream], max_gap: float):
    lead = shifted["tracker"]
    poses, valid = {"tracker": lead.poses}, np.ones(lead.times.size, dtype=bool)
    for name, stream in shifted.items():
        if name != "tracker":
            poses[name], ok = interpolate(stream.times, stream.poses, lead.times, max_gap)
            valid &= ok
    if not valid.any():
        raise ValueError(
            f"{lead.path}: no tracker reading lies between readings of every other stream at "
            f"most max_gap = {max_gap:g} s apart"
        )
    at = lead.times[valid]
    skipped = {n: int(np.sum(~_used(s.times, at))) for n, s in shifted.items()}
    skipped["tracker"] = int(np.sum(~valid))
    return {n: p[valid] for n, p in poses.items()}, at, skipped, None


def _still(shifted: Dict[str, Stream], still: Dict[str, np.ndarray], max_gap: float):
    intervals = common_still({n: s.times for n, s in shifted.items()}, still, max_gap)
    # A user's max_gap above MIN_STILL_S could leave a stream without a reading in one.
    intervals = [
        (lo, hi)
        for lo, hi in intervals
        if all(np.any((s.times >= lo) & (s.times <= hi)) for s in shifted.values())
    ]
    if not intervals:
        lead = shifted["tracker"]
        raise ValueError(
            f"{lead.path}: no interval of at least {MIN_STILL_S:g} s where every device stands "
            "still; use segments='all' (--segments all) for continuous motion"
        )
    means = {n: segment_means(s.times, s.poses, intervals) for n, s in shifted.items()}
    skipped = {n: int(np.sum(~m.used)) for n, m in means.items()}
    start = max(s.times[0] for s in shifted.values())
    stop = min(s.times[-1] for s in shifted.values())
    moving = {
        n: int(np.sum(~means[n].used & (s.times >= start) & (s.times <= stop)))
        for n, s in shifted.items()
    }
    poses = {n: m.poses for n, m in means.items()}
    at = np.array([0.5 * (lo + hi) for lo, hi in intervals])
    return poses, at, skipped, (moving, {n: m.scatter for n, m in means.items()}, intervals)


def combine(
    streams: Dict[str, Stream],
    max_dt: float = DEFAULT_MAX_DT,
    *,
    segments: str = "auto",
    time_offset=None,
    max_gap: float = DEFAULT_MAX_GAP,
    max_offset: float = MAX_OFFSET_S,
) -> StreamDataset:
    """Associate the streams into a StreamDataset (A tracker, B serial, C parallel or, for
    two devices, the identity).

    See :func:`hybridreg.load_streams` for the arguments.
    """
    max_dt = check_seconds("max_dt", max_dt)
    max_gap = check_seconds("max_gap", max_gap)
    max_offset = check_seconds("max_offset", max_offset)
    check_choice("segments", segments, SEGMENT_MODES)
    choice = parse_time_offset(time_offset, [n for n in streams if n != "tracker"])
    sparse = _sparse_stream(streams, max_gap) is not None
    still = None if sparse else {n: still_mask(s.times, s.poses) for n, s in streams.items()}
    mode, reason = _choose_segments(segments, streams, still, max_gap)
    if choice is None:
        choice = "auto" if mode == "all" else "none"
    offsets = clock_offsets(choice, streams, max_gap, sparse, max_offset)
    shifted = {
        n: s if n == "tracker" else replace(s, times=s.times + (offsets[n].seconds or 0.0))
        for n, s in streams.items()
    }
    _check_overlap(shifted, offsets)
    moving, scatter, intervals = None, None, ()
    if mode == "readings":
        picks, skipped = associate(shifted, max_dt)
        poses = {n: s.poses[picks[n]] for n, s in shifted.items()}
        at = shifted["tracker"].times[picks["tracker"]]
    elif mode == "all":
        poses, at, skipped, _ = _interpolated(shifted, max_gap)
    else:
        assert still is not None  # "still" is never chosen for sparse logs
        poses, at, skipped, (moving, scatter, intervals) = _still(shifted, still, max_gap)
    units = {s.length_unit for s in streams.values()}
    sources = {n: s.path for n, s in streams.items()}
    messages = offset_warnings(offsets) if choice == "auto" else []
    for message in messages:
        warnings.warn(message, HybridregWarning, stacklevel=3)
    return StreamDataset(
        A=poses["tracker"],
        B=poses["serial"],
        C=poses["parallel"] if "parallel" in poses else np.tile(np.eye(4), (at.size, 1, 1)),
        fixed=None,
        path=sources["tracker"],
        length_unit=units.pop() if len(units) == 1 else "",
        times=at,
        skipped={n: k + streams[n].duplicates for n, k in skipped.items()},
        sources=sources,
        max_dt=max_dt,
        segments=mode,
        segments_reason=reason,
        moving=moving,
        scatter=scatter,
        max_gap=max_gap,
        time_offset={n: o.seconds for n, o in offsets.items()},
        time_offset_std={n: o.std_s for n, o in offsets.items()},
        time_offset_how={n: o.how for n, o in offsets.items()},
        warnings=tuple(messages),
        timeline=None if mode == "readings" else _timeline(streams, intervals),
    )
