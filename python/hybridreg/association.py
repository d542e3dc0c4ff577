"""Pairing timed readings of the devices into measurements.

Two ways (``segments``), chosen from the logs:

- "readings": sparse logs (one reading per device per measurement, the lock
  protocol): one reading of each stream whose timestamps agree within
  ``max_dt`` seconds;
- "all": continuous logs: every tracker reading, the other streams
  interpolated at its time (:mod:`hybridreg.interpolation`).

Readings that join no measurement (e.g. the tracker streaming while the robots moved) are
skipped and counted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Optional, Tuple

import numpy as np

from hybridreg._validate import check_choice
from hybridreg.interpolation import DEFAULT_MAX_GAP, interpolate
from hybridreg.io import Dataset

STREAM_NAMES = ("tracker", "serial", "parallel")
# Lock-protocol measurements are static: each device is read while it stands
# still, and controllers and trackers log at 100 Hz or more, so readings of
# one measurement lie within one sample period (<= 10 ms) of each other.
# Measurements themselves are seconds apart, so 10 ms never joins two.
DEFAULT_MAX_DT = 0.010
SEGMENT_MODES = ("auto", "all")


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
    """

    path: str
    times: np.ndarray
    poses: np.ndarray
    lines: np.ndarray
    length_unit: str = ""


@dataclass(frozen=True)
class StreamDataset(Dataset):
    """A :class:`hybridreg.io.Dataset` made from three associated streams.

    Attributes (besides those of Dataset)
    ----------
    length_unit : str
        Unit of the translations: "m" for TUM, ethz-asl and bags, "" when
        it is the files' own (the ``columns`` format).
    times : ndarray, shape (n,)
        Tracker time of each measurement, seconds.
    skipped : dict
        Readings of each stream ("tracker", "serial", "parallel") that joined
        no measurement.
    sources : dict
        The file of each stream.
    max_dt : float
        The association tolerance of "readings", seconds.
    segments : str
        How readings became measurements: "readings" or "all" (module
        docstring); ``segments_reason`` says why.
    max_gap : float
        Longest interval between two readings that interpolation bridges, s.
    """

    length_unit: str = ""
    times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    skipped: Dict[str, int] = field(default_factory=dict)
    sources: Dict[str, str] = field(default_factory=dict)
    max_dt: float = DEFAULT_MAX_DT
    segments: str = "readings"
    segments_reason: str = ""
    max_gap: float = DEFAULT_MAX_GAP


def _span(stream: Stream) -> str:
    lines = f"lines {stream.lines[0]}-{stream.lines[-1]}, " if stream.lines[-1] else ""
    return f"{lines}times {stream.times[0]:.6f}-{stream.times[-1]:.6f} s"


def _check_overlap(streams: Dict[str, Stream]) -> None:
    for a, b in (("serial", "tracker"), ("parallel", "tracker"), ("parallel", "serial")):
        sa, sb = streams[a], streams[b]
        if sa.times[-1] < sb.times[0] or sb.times[-1] < sa.times[0]:
            raise ValueError(
                f"{sa.path}: the {a} stream ({_span(sa)}) does not overlap the "
                f"{b} stream's times ({sb.path}: {_span(sb)}); are both clocks "
                "the same?"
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


def _choose_segments(segments: str, streams: Dict[str, Stream], max_gap) -> Tuple[str, str]:
    """The association mode ("readings" or "all") and why it was used."""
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
    return "all", "continuous logs: every tracker reading, the others interpolated"


def _check_seconds(name: str, value, positive: bool = True) -> float:
    ok = (
        isinstance(value, (int, float))
        and not isinstance(value, bool)
        and math.isfinite(value)
        and (value > 0.0 or not positive)
    )
    if not ok:
        kind = "a positive number" if positive else "a finite number"
        raise ValueError(f"{name} must be {kind} of seconds, got {value!r}")
    return float(value)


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
    return {n: p[valid] for n, p in poses.items()}, at, skipped


def combine(
    streams: Dict[str, Stream],
    max_dt: float = DEFAULT_MAX_DT,
    *,
    segments: str = "auto",
    max_gap: float = DEFAULT_MAX_GAP,
) -> StreamDataset:
    """Associate three streams into a StreamDataset (A tracker, B serial, C parallel).

    See :func:`hybridreg.load_streams` for the arguments.
    """
    max_dt = _check_seconds("max_dt", max_dt)
    max_gap = _check_seconds("max_gap", max_gap)
    check_choice("segments", segments, SEGMENT_MODES)
    mode, reason = _choose_segments(segments, streams, max_gap)
    _check_overlap(streams)
    shifted = streams
    if mode == "readings":
        picks, skipped = associate(shifted, max_dt)
        poses = {n: s.poses[picks[n]] for n, s in shifted.items()}
        at = shifted["tracker"].times[picks["tracker"]]
    else:
        poses, at, skipped = _interpolated(shifted, max_gap)
    units = {s.length_unit for s in streams.values()}
    sources = {n: s.path for n, s in streams.items()}
    return StreamDataset(
        A=poses["tracker"],
        B=poses["serial"],
        C=poses["parallel"],
        fixed=None,
        path=sources["tracker"],
        length_unit=units.pop() if len(units) == 1 else "",
        times=at,
        skipped=skipped,
        sources=sources,
        max_dt=max_dt,
        segments=mode,
        segments_reason=reason,
        max_gap=max_gap,
    )
