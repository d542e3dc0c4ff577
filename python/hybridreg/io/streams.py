"""One log per device: readers of timestamped pose streams (TUM, ethz-asl, named columns).

Real set-ups log each device on its own: the tracker (A: marker -> tracker),
the serial robot's controller (B: flange -> serial base) and the parallel
manipulator's (C: tool -> parallel base). :func:`load_streams` reads the
three files and pairs their readings into measurements by time.

Formats (docs/streams.md has examples):

- ``tum``: TUM RGB-D / EuRoC style, space separated, ``#`` comments,
  ``timestamp tx ty tz qx qy qz qw`` (quaternion scalar last); metres.
- ``ethz``: the CSV of ethz-asl ``hand_eye_calibration``,
  ``t, x, y, z, q_x, q_y, q_z, q_w`` with an optional header line; metres.
- ``columns``: a CSV whose header names the columns: a time column (``t``,
  ``time``, ``timestamp`` or ``stamp`` in seconds, or with the suffix ``_ns``
  in nanoseconds, as EuRoC logs), the position (``x, y, z``
  or ``tx, ty, tz``) and one orientation: a quaternion (``qw, qx, qy, qz``,
  in any column order, so scalar first or last), a rotation vector
  (``rx, ry, rz``, radians) or Euler angles (``e1, e2, e3`` in radians or
  ``e1_deg, e2_deg, e3_deg`` in degrees, about the axes of ``euler``, e.g.
  ``"xyz"``: lower case extrinsic, upper case intrinsic, as SciPy's
  ``Rotation.from_euler``). Lengths in the file's unit.

The readings are then paired into measurements by time
(:mod:`hybridreg.io.association`).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from hybridreg.io.association import (
    DEFAULT_MAX_DT,
    DEFAULT_MAX_GAP,
    MAX_OFFSET_S,
    STREAM_NAMES,
    Stream,
    StreamDataset,
    combine,
)
from hybridreg.io.files import QUATERNION_TOLERANCE
from hybridreg.io.rotations import (
    check_euler,
    euler_to_matrix,
    quaternion_to_matrix,
    rotvec_to_matrix,
)

STREAM_FORMATS = ("tum", "ethz", "columns")
_TIME_NAMES = ("t", "time", "timestamp", "stamp")
_SECONDS_PER = {"": 1.0, "_ns": 1e-9}  # time column suffix -> its unit
_POSITION_NAMES = (("x", "y", "z"), ("tx", "ty", "tz"))
_QUATERNION_NAMES = {
    "qw": "w",
    "qx": "x",
    "qy": "y",
    "qz": "z",
    "q_w": "w",
    "q_x": "x",
    "q_y": "y",
    "q_z": "z",
}
_ROTVEC_NAMES = ("rx", "ry", "rz")
_EULER_NAMES: Dict[Tuple[str, ...], float] = {
    ("e1", "e2", "e3"): 1.0,
    ("e1_deg", "e2_deg", "e3_deg"): math.pi / 180.0,
}


# --- reading ------------------------------------------------------------------


def _rows(path: str, delimiter: Optional[str]) -> List[Tuple[int, List[str]]]:
    """(line number, fields) of each line that is not blank or a # comment."""
    with open(path, "rb") as handle:
        raw = handle.read()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        message = f"{path}: not a UTF-8 text file (undecodable byte at offset {exc.start})"
        raise ValueError(message) from None
    rows = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        if delimiter is None:
            fields = line.split()
        else:
            fields = [f.strip() for f in next(csv.reader([line], delimiter=delimiter))]
        rows.append((number, fields))
    if not rows:
        raise ValueError(f"{path}: no readings (the file is empty or only comments)")
    return rows


def _number(path: str, number: int, what: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        shown = "an empty field" if not text else repr(text)
        raise ValueError(f"{path}: line {number}: {what} {shown} is not a number")
    return value


def _is_header(fields: Sequence[str]) -> bool:
    try:
        float(fields[0])
    except ValueError:
        return True
    return False


def _refuse_first(path: str, numbers: List[int], bad: np.ndarray, fault) -> None:
    """ValueError naming the line of the first reading marked bad; fault(k) says what is
    wrong with reading k."""
    marked = np.flatnonzero(bad)
    if marked.size:
        k = int(marked[0])
        raise ValueError(f"{path}: line {numbers[k]}: {fault(k)}")


def _stream(
    path: str, numbers: List[int], times: List[float], R: np.ndarray, t: np.ndarray, unit: str
) -> Stream:
    poses = np.zeros((len(times), 4, 4))
    poses[:, :3, :3] = R
    poses[:, :3, 3] = t
    poses[:, 3, 3] = 1.0
    times_array = np.array(times)
    # A reading equal to the one before in time and pose is a copy (loggers write some
    # messages twice, e.g. ethz-asl's Tango logs): dropped and counted.
    copy = np.r_[False, (np.diff(times_array) == 0.0) & (poses[1:] == poses[:-1]).all(axis=(1, 2))]
    kept = np.flatnonzero(~copy)
    times_array, poses, lines = times_array[kept], poses[kept], [numbers[k] for k in kept]
    # Entry k of the difference belongs to line k + 1.
    _refuse_first(
        path,
        lines[1:],
        np.diff(times_array) <= 0.0,
        lambda k: (
            f"timestamp {float(times_array[k + 1])!r} does not increase (line {lines[k]} has "
            f"{float(times_array[k])!r})"
        ),
    )
    return Stream(path, times_array, poses, np.array(lines), unit, int(copy.sum()))


def _quaternions(path: str, numbers: List[int], q_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrices of quaternions (w, x, y, z), refusing non-unit ones."""
    with np.errstate(over="ignore"):  # an infinite norm is refused just below
        norms = np.linalg.norm(q_wxyz, axis=1)
    _refuse_first(
        path,
        numbers,
        np.abs(norms - 1.0) > QUATERNION_TOLERANCE,
        lambda k: f"quaternion has norm {norms[k]:.6g}, not 1 within {QUATERNION_TOLERANCE:g}",
    )
    return quaternion_to_matrix(q_wxyz / norms[:, None])


def _rotation_vectors(path: str, numbers: List[int], v: np.ndarray) -> np.ndarray:
    """Rotation matrices of rotation vectors, refusing one whose angle overflows."""
    with np.errstate(over="ignore", invalid="ignore"):  # refused just below
        R = rotvec_to_matrix(v)
    _refuse_first(
        path,
        numbers,
        ~np.isfinite(R).all(axis=(1, 2)),
        lambda k: (
            f"rotation vector ({', '.join(f'{x:g}' for x in v[k])}) is too large "
            "to be an angle in radians"
        ),
    )
    return R


def _read_fixed(path: str, delimiter: Optional[str], names: str) -> Stream:
    """TUM or ethz-asl: time, position, quaternion scalar last; metres."""
    rows = _rows(path, delimiter)
    if delimiter is not None and _is_header(rows[0][1]):
        rows = rows[1:]
        if not rows:
            raise ValueError(f"{path}: no readings after the header")
    numbers, times, values = [], [], []
    for number, fields in rows:
        if len(fields) != 8:
            message = f"{path}: line {number}: expected 8 fields ({names}), got {len(fields)}"
            raise ValueError(message)
        times.append(_number(path, number, "timestamp", fields[0]))
        values.append([_number(path, number, "value", f) for f in fields[1:]])
        numbers.append(number)
    values_array = np.array(values)
    q_wxyz = values_array[:, [6, 3, 4, 5]]
    R = _quaternions(path, numbers, q_wxyz)
    return _stream(path, numbers, times, R, values_array[:, :3], "m")


def read_tum(path) -> Stream:
    """A TUM file: ``timestamp tx ty tz qx qy qz qw`` per line, metres."""
    return _read_fixed(os.fspath(path), None, "timestamp tx ty tz qx qy qz qw")


def read_ethz(path) -> Stream:
    """An ethz-asl hand_eye_calibration CSV: ``t, x, y, z, q_x, q_y, q_z, q_w``, metres."""
    return _read_fixed(os.fspath(path), ",", "t, x, y, z, q_x, q_y, q_z, q_w")


def _pick(header: Dict[str, int], options: Sequence[Sequence[str]]) -> Optional[List[int]]:
    for names in options:
        if all(n in header for n in names):
            return [header[n] for n in names]
    return None


def read_columns(path, euler: Optional[str] = None) -> Stream:
    """A CSV whose header names time, position and orientation columns (module docstring)."""
    path = os.fspath(path)
    rows = _rows(path, ",")
    head_line, head = rows[0]
    header: Dict[str, int] = {}
    for j, name in enumerate(head):
        key = name.strip().lower()
        if key in header:
            raise ValueError(f"{path}: line {head_line} (header): column {name!r} appears twice")
        header[key] = j
    time_names = [(n + suffix,) for suffix in _SECONDS_PER for n in _TIME_NAMES]
    time_col = _pick(header, time_names)
    position = _pick(header, _POSITION_NAMES)
    quat = {_QUATERNION_NAMES[n]: j for n, j in header.items() if n in _QUATERNION_NAMES}
    rotvec = _pick(header, [_ROTVEC_NAMES])
    euler_cols = _pick(header, list(_EULER_NAMES))
    where = f"{path}: line {head_line} (header)"
    if time_col is None or position is None:
        raise ValueError(
            f"{where}: expected a time column ({', '.join(_TIME_NAMES)}, in "
            "seconds, or with the suffix _ns in nanoseconds) and position columns "
            "x, y, z (or tx, ty, tz)"
        )
    kinds = [
        k
        for k, v in (
            ("quaternion", len(quat) == 4),
            ("rotation vector", rotvec),
            ("Euler angles", euler_cols),
        )
        if v
    ]
    if len(kinds) != 1:
        found = " and ".join(kinds) or "none"
        raise ValueError(
            f"{where}: expected one orientation: a quaternion qw, qx, qy, qz, a "
            f"rotation vector rx, ry, rz or Euler angles e1, e2, e3 (radians) or "
            f"e1_deg, e2_deg, e3_deg; found {found}"
        )
    if euler_cols and euler is None:
        raise ValueError(
            f"{where}: Euler angle columns need their convention: give "
            "euler='xyz' (--euler xyz) or the sequence the file uses"
        )
    if euler is not None and not euler_cols:
        raise ValueError(
            f"{where}: euler={euler!r} given but the file has no Euler angle "
            "columns (e1, e2, e3 or e1_deg, e2_deg, e3_deg)"
        )
    orientation: List[int] = [quat[k] for k in "wxyz"] if quat else (rotvec or euler_cols or [])
    numbers, times, values = [], [], []
    for number, fields in rows[1:]:
        if len(fields) != len(head):
            raise ValueError(
                f"{path}: line {number}: expected {len(head)} fields like the "
                f"header, got {len(fields)}"
            )
        times.append(_number(path, number, f"timestamp ({head[time_col[0]]})", fields[time_col[0]]))
        values.append(
            [_number(path, number, f"column {head[j]}", fields[j]) for j in position + orientation]
        )
        numbers.append(number)
    if not numbers:
        raise ValueError(f"{path}: no readings after the header (line {head_line})")
    values_array = np.array(values)
    time_name = head[time_col[0]].strip().lower()
    times = [t * _SECONDS_PER["_ns" if time_name.endswith("_ns") else ""] for t in times]
    if quat:
        R = _quaternions(path, numbers, values_array[:, 3:])
    elif rotvec:
        R = _rotation_vectors(path, numbers, values_array[:, 3:])
    else:
        assert euler_cols and euler is not None  # the only orientation left, checked above
        scale = _EULER_NAMES[tuple(head[j].strip().lower() for j in euler_cols)]
        R = euler_to_matrix(values_array[:, 3:] * scale, check_euler(euler))
    return _stream(path, numbers, times, R, values_array[:, :3], "")


def read_stream(path, format: str = "tum", euler: Optional[str] = None) -> Stream:
    """Read one stream file in ``format`` ("tum", "ethz" or "columns")."""
    if format not in STREAM_FORMATS:
        raise ValueError(f"format must be one of {', '.join(STREAM_FORMATS)}, got {format!r}")
    if euler is not None and format != "columns":
        raise ValueError(f"euler applies to format 'columns' only, got format {format!r}")
    if format == "tum":
        return read_tum(path)
    if format == "ethz":
        return read_ethz(path)
    return read_columns(path, euler)


def load_streams(
    tracker,
    serial,
    parallel=None,
    format: str = "tum",
    max_dt: float = DEFAULT_MAX_DT,
    euler: Optional[str] = None,
    *,
    segments: str = "auto",
    time_offset=None,
    max_gap: float = DEFAULT_MAX_GAP,
    max_offset: float = MAX_OFFSET_S,
    fix_poses: Optional[Callable[[str, np.ndarray], np.ndarray]] = None,
) -> StreamDataset:
    """Read a tracker, a serial-robot and a parallel-manipulator log and pair them by time.

    Without ``parallel``: two devices, a tracker or camera and a robot, for the
    hand-eye problem ``A_i X = Y B_i`` (solve it with
    :func:`hybridreg.solve_ax_yb`; the dataset's C is the identity).

    Sparse logs (a reading per device per measurement) are paired reading by
    reading within ``max_dt``. Continuous logs are first put on the tracker's
    clock (``time_offset``), then each still segment becomes a measurement
    (stop-and-go) or every tracker reading does, with the others interpolated
    at its time (continuous motion); docs/streams.md has the details.

    Parameters
    ----------
    tracker, serial, parallel : path
        The logs of A (marker -> tracker), B (flange -> serial base) and C
        (tool -> parallel base), in one ``format``; ``parallel`` None for two
        devices.
    format : {"tum", "ethz", "columns"}
        See the module docstring.
    max_dt : float
        Sparse logs: seconds within which the three readings of one
        measurement must lie (default ``DEFAULT_MAX_DT`` = 10 ms, for static
        lock-protocol measurements).
    euler : str, optional
        The Euler sequence of a ``columns`` file with Euler angles.
    segments : {"auto", "still", "all"}
        Continuous logs: one measurement per still segment ("still"), one per
        tracker reading ("all"), or chosen from the logs ("auto"; the
        dataset's ``segments_reason`` says why).
    time_offset : {None, "auto", "none"} or float or dict
        Seconds to add to the serial and parallel stamps to put them on the
        tracker's clock: estimated ("auto"), zero ("none"), one number for
        both, or a dict per stream. None: "auto" for "all", "none" otherwise
        (still segments do not depend on it).
    max_gap : float
        Continuous logs: longest interval between two readings that
        interpolation bridges, seconds (default 0.1).
    max_offset : float
        ``time_offset="auto"``: the largest clock offset searched, seconds
        (default 1). Devices whose clocks are not synchronised (phones, VIO
        devices, separate computers) can be minutes apart.
    fix_poses : callable, optional
        ``fix_poses(stream, poses)`` -> poses, stream 'A', 'B' or 'C': applied
        to each log's poses before they are paired, so that the clock offsets
        are estimated from the fixed logs
        (:func:`hybridreg.diagnosis.stream_corrections` makes one from
        :func:`hybridreg.correct`'s fixes).

    Returns
    -------
    StreamDataset
        A Dataset with no lock labels (the solvers detect the groups), the
        length unit, the time of each measurement and the readings of each
        stream that were skipped.

    Raises
    ------
    ValueError
        One line naming the file, the line and the fault: an unparsable
        timestamp, timestamps that do not increase, streams whose times do
        not overlap (once shifted by their offsets), a wrong column count, a
        quaternion that is not unit.

    Warns
    -----
    HybridregWarning
        When a clock offset cannot be determined (a stream that barely moves).
    """
    paths = dict(zip(STREAM_NAMES, (tracker, serial, parallel)))
    if parallel is None:
        del paths["parallel"]
    streams = {name: read_stream(os.fspath(p), format, euler) for name, p in paths.items()}
    if fix_poses is not None:
        streams = {
            name: dataclasses.replace(s, poses=fix_poses("ABC"[STREAM_NAMES.index(name)], s.poses))
            for name, s in streams.items()
        }
    return combine(
        streams,
        max_dt,
        segments=segments,
        time_offset=time_offset,
        max_gap=max_gap,
        max_offset=max_offset,
    )
