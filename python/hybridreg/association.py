"""Pairing timed readings of three devices into measurements.

A measurement is one reading of each stream (tracker, serial robot, parallel
manipulator) whose timestamps agree within ``max_dt`` seconds. Readings that
meet no reading of the others (e.g. the tracker streaming while the robots
moved) are skipped and counted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Tuple

import numpy as np

from hybridreg.io import Dataset

STREAM_NAMES = ("tracker", "serial", "parallel")
# Lock-protocol measurements are static: each device is read while it stands
# still, and controllers and trackers log at 100 Hz or more, so readings of
# one measurement lie within one sample period (<= 10 ms) of each other.
# Measurements themselves are seconds apart, so 10 ms never joins two.
DEFAULT_MAX_DT = 0.010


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
        The association tolerance used, seconds.
    """

    length_unit: str = ""
    times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    skipped: Dict[str, int] = field(default_factory=dict)
    sources: Dict[str, str] = field(default_factory=dict)
    max_dt: float = DEFAULT_MAX_DT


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
    _check_overlap(streams)
    lead = min(STREAM_NAMES, key=lambda name: streams[name].times.size)
    at = streams[lead].times
    picks = {lead: np.arange(at.size)}
    keep = np.ones(at.size, dtype=bool)
    for name in STREAM_NAMES:
        if name == lead:
            continue
        idx = _nearest(streams[name].times, at)
        gap = np.abs(streams[name].times[idx] - at)
        keep &= gap <= max_dt
        order = np.lexsort((gap, idx))  # by claimed reading, nearest first
        first = np.r_[True, idx[order][1:] != idx[order][:-1]]
        keep[order[~first]] = False
        picks[name] = idx
    stamps = np.stack([streams[name].times[picks[name]] for name in STREAM_NAMES])
    keep &= stamps.max(axis=0) - stamps.min(axis=0) <= max_dt
    picks = {name: idx[keep] for name, idx in picks.items()}
    if not keep.any():
        shown = ", ".join(f"{streams[n].path} ({_span(streams[n])})" for n in STREAM_NAMES)
        raise ValueError(
            f"{streams[lead].path}: no reading of the {lead} stream has readings "
            f"of the other two within max_dt = {max_dt:g} s ({shown}); raise "
            "--max-dt or check the clocks"
        )
    skipped = {name: int(streams[name].times.size - picks[name].size) for name in STREAM_NAMES}
    return picks, skipped


def combine(streams: Dict[str, Stream], max_dt: float = DEFAULT_MAX_DT) -> StreamDataset:
    """Associate three streams into a StreamDataset (A tracker, B serial, C parallel)."""
    if not (
        isinstance(max_dt, (int, float))
        and not isinstance(max_dt, bool)
        and math.isfinite(max_dt)
        and max_dt > 0.0
    ):
        raise ValueError(f"max_dt must be a positive number of seconds, got {max_dt!r}")
    picks, skipped = associate(streams, float(max_dt))
    A, B, C = (streams[name].poses[picks[name]] for name in STREAM_NAMES)
    units = {streams[name].length_unit for name in STREAM_NAMES}
    sources = {name: streams[name].path for name in STREAM_NAMES}
    return StreamDataset(
        A=A,
        B=B,
        C=C,
        fixed=None,
        path=sources["tracker"],
        length_unit=units.pop() if len(units) == 1 else "",
        times=streams["tracker"].times[picks["tracker"]],
        skipped=skipped,
        sources=sources,
        max_dt=float(max_dt),
    )
