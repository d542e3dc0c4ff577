"""Measurement files: CSV, NPZ and JSON, and the simulator's ground-truth file.

Formats (docs/cli.md, "File formats", has examples):

- **CSV**: a header line, then one line per measurement::

      fixed,A_x,A_y,A_z,A_qw,A_qx,A_qy,A_qz,B_x,...,B_qz,C_x,...,C_qz

  position first, then the unit quaternion, scalar first (w, x, y, z);
  ``fixed`` is ``A``, ``B``, ``C`` or empty (the column may be left out).
  Columns may come in any order; blank lines and lines starting with ``#``
  are skipped, except a declaration of the length unit, ``# length_unit: mm``.
  A quaternion whose norm is off 1 by more than ``QUATERNION_TOLERANCE`` is
  refused, others are normalised.
- **NPZ**: arrays ``A``, ``B``, ``C`` of shape (n, 4, 4), optional ``fixed``
  (n strings) and ``length_unit`` (one string).
- **JSON**: an object with the same keys: ``A``, ``B``, ``C`` lists of 4x4
  matrices (lists of rows), optional ``fixed`` list of strings and
  ``length_unit`` string.

The length unit is one of ``LENGTH_UNITS`` (``Dataset.length_unit``; "" when
the file does not declare it and the caller does not give it).

A file whose labels are all empty has no labels (``Dataset.fixed is None``):
the solvers detect the lock groups. Every fault raises ``ValueError`` with
one line naming the file, the line/measurement and the column or key. Writes
go to a temporary file in the target's folder, then ``os.replace``: a failed
write leaves nothing behind and an existing file untouched.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import re
import zipfile
import zlib
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from hybridreg import _core
from hybridreg._validate import Labels, as_array, as_labels
from hybridreg.io.rotations import pose_to_translation_quaternion, quaternion_to_matrix
from hybridreg.io.units import (
    check_length_unit,
    resolve_length_unit,
)
from hybridreg.io.writing import atomic_write
from hybridreg.registration import labels_array

# Largest | ||q|| - 1 | accepted for a CSV quaternion (it is then normalised):
# generous enough for hand-typed quaternions with 4 decimals.
QUATERNION_TOLERANCE = 1e-3
FORMATS = ("csv", "npz", "json")
POSE_KEYS = ("A", "B", "C")
_POSE_FIELDS = ("x", "y", "z", "qw", "qx", "qy", "qz")
CSV_COLUMNS = ("fixed",) + tuple(f"{k}_{f}" for k in POSE_KEYS for f in _POSE_FIELDS)
# The length units a file may declare, in metres.
_UNIT_LINE = re.compile(r"^\s*#\s*length_unit\s*:\s*(.*?)\s*$")


@dataclass(frozen=True)
class Dataset:
    """Measurements read from a file.

    Attributes
    ----------
    A, B, C : ndarray, shape (n, 4, 4)
        Marker -> tracker, serial flange -> serial base, tool -> parallel base.
    fixed : ndarray of str, shape (n,), or None
        Lock labels 'A', 'B', 'C' or ''; None when the file has none (or
        only empty ones): the solvers then detect the groups.
    path : str
        The file read.
    length_unit : str
        Unit of the translations, one of ``LENGTH_UNITS``, or "" when neither
        the file nor the caller declared it.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    fixed: Optional[np.ndarray]
    path: str = ""
    length_unit: str = ""

    def __len__(self) -> int:
        return int(self.A.shape[0])


# --- length units --------------------------------------------------------------


def with_length_unit(data: Dataset, unit: Optional[str]) -> Dataset:
    """``data`` with the length unit ``unit`` given by the user (None: as read)."""
    if unit is None:
        return data
    return dataclasses.replace(
        data, length_unit=resolve_length_unit(data.path, data.length_unit, unit)
    )


# --- format detection -----------------------------------------------------------


def file_format(path: str, format: Optional[str] = None) -> str:
    """'csv', 'npz' or 'json', from ``format`` or the file name's extension."""
    if format is not None:
        if format not in FORMATS:
            raise ValueError(f"format must be one of {', '.join(FORMATS)}, got {format!r}")
        return format
    ext = os.path.splitext(os.fspath(path))[1].lower().lstrip(".")
    if ext not in FORMATS:
        shown = f"'.{ext}'" if ext else "no extension"
        message = f"{path}: unknown file type ({shown}); use .csv, .npz or .json"
        raise ValueError(message)
    return ext


def _checked(
    path: str, A, B, C, fixed
) -> Tuple[np.ndarray, np.ndarray, np.ndarray, Optional[np.ndarray]]:
    """The core's checks of every solve, with the file name in front of their messages."""
    try:
        A, B, C, text = _core.check_measurements(
            as_array("A", A), as_array("B", B), as_array("C", C), as_labels(fixed), False
        )
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    labels = labels_array(text)
    return A, B, C, labels if labels.any() else None


# --- load ---------------------------------------------------------------------


def load(path, format: Optional[str] = None, length_unit: Optional[str] = None) -> Dataset:
    """Read measurements from a CSV, NPZ or JSON file (see the module docstring).

    ``length_unit`` gives the unit of a file that does not declare one; for
    one that does, it must agree.

    Raises
    ------
    ValueError
        One line naming the file, the line or measurement, the column or key
        and the fault.
    OSError
        When the file cannot be read.
    """
    path = os.fspath(path)
    kind = file_format(path, format)
    reader = {"csv": _load_csv, "npz": _load_npz, "json": _load_json}[kind]
    A, B, C, fixed, unit = reader(path)
    A, B, C, fixed = _checked(path, A, B, C, fixed)
    return with_length_unit(Dataset(A, B, C, fixed, path, unit), length_unit)


def declared_unit(path: str, lines: Sequence[Tuple[int, str]]) -> str:
    """The unit of the ``# length_unit: U`` lines among (number, text) lines, or ""."""
    found = ""
    for number, line in lines:
        match = _UNIT_LINE.match(line)
        if not match:
            continue
        unit = check_length_unit(f"{path}: line {number}", match.group(1))
        if found and unit != found:
            raise ValueError(
                f"{path}: line {number}: length unit {unit} contradicts the earlier {found}"
            )
        found = unit
    return found


def read_text(path: str) -> str:
    with open(path, "rb") as handle:
        raw = handle.read()
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        message = f"{path}: not a UTF-8 text file (undecodable byte at offset {exc.start})"
        raise ValueError(message) from None


def _load_csv(path: str):
    text = read_text(path)
    unit = declared_unit(path, list(enumerate(text.splitlines(), start=1)))
    lines = [
        (number, line)
        for number, line in enumerate(text.splitlines(), start=1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not lines:
        expected = ",".join(CSV_COLUMNS[:2]) + ",...," + CSV_COLUMNS[-1]
        raise ValueError(f"{path}: file is empty (expected a header line {expected})")
    header_line, header_text = lines[0]
    header = [name.strip() for name in next(csv.reader([header_text]))]
    where = f"{path}: line {header_line} (header)"
    if not any(name in CSV_COLUMNS for name in header):
        shown = header_text if len(header_text) <= 40 else header_text[:37] + "..."
        message = (
            f"{where}: no column names in {shown!r}; the first line must be the "
            f"header {','.join(CSV_COLUMNS)}"
        )
        raise ValueError(message)
    seen: Dict[str, int] = {}
    for j, name in enumerate(header):
        if name in seen:
            raise ValueError(f"{where}: column {name!r} appears twice")
        if name not in CSV_COLUMNS:
            message = (
                f"{where}: unknown column {name!r}; expected the columns {','.join(CSV_COLUMNS)}"
            )
            raise ValueError(message)
        seen[name] = j
    missing = [name for name in CSV_COLUMNS[1:] if name not in seen]
    if missing:
        raise ValueError(f"{where}: missing column(s) {', '.join(missing)}")
    if len(lines) == 1:
        raise ValueError(f"{path}: no measurements after the header (line {header_line})")

    n = len(lines) - 1
    values = np.empty((n, len(CSV_COLUMNS) - 1))
    labels: Optional[List[str]] = [] if "fixed" in seen else None
    for i, (number, line) in enumerate(lines[1:]):
        fields = [f.strip() for f in next(csv.reader([line]))]
        where = f"{path}: line {number} (measurement {i})"
        if len(fields) != len(header):
            message = f"{where}: expected {len(header)} fields like the header, got {len(fields)}"
            raise ValueError(message)
        for k, name in enumerate(CSV_COLUMNS[1:]):
            text = fields[seen[name]]
            try:
                value = float(text)
            except ValueError:
                shown = "an empty field" if not text else repr(text)
                raise ValueError(f"{where}, column {name}: {shown} is not a number") from None
            if not math.isfinite(value):
                raise ValueError(f"{where}, column {name}: {text!r} is not a finite number")
            values[i, k] = value
        if labels is not None:
            label = fields[seen["fixed"]].upper()
            if label not in ("", "A", "B", "C"):
                message = (
                    f"{where}, column fixed: expected A, B, C or empty, "
                    f"got {fields[seen['fixed']]!r}"
                )
                raise ValueError(message)
            labels.append(label)
        for p, key in enumerate(POSE_KEYS):
            q = values[i, 7 * p + 3 : 7 * p + 7]
            with np.errstate(over="ignore"):  # a huge entry: norm inf, refused below
                norm = float(np.linalg.norm(q))
            if abs(norm - 1.0) > QUATERNION_TOLERANCE:
                shown = ", ".join(f"{v:g}" for v in q)
                message = (
                    f"{where}, columns {key}_qw..{key}_qz: quaternion ({shown}) "
                    f"has norm {norm:.6g}, not 1 within {QUATERNION_TOLERANCE:g}"
                )
                raise ValueError(message)
    poses = []
    for p in range(3):
        block = values[:, 7 * p : 7 * p + 7]
        q = block[:, 3:] / np.linalg.norm(block[:, 3:], axis=1, keepdims=True)
        T = np.zeros((n, 4, 4))
        T[:, :3, :3] = quaternion_to_matrix(q)
        T[:, :3, 3] = block[:, :3]
        T[:, 3, 3] = 1.0
        poses.append(T)
    return poses[0], poses[1], poses[2], labels, unit


def _check_keys(path: str, keys: Sequence[str], kind: str) -> None:
    missing = [k for k in POSE_KEYS if k not in keys]
    if missing:
        present = ", ".join(repr(k) for k in keys) or "none"
        raise ValueError(
            f"{path}: missing key(s) {', '.join(map(repr, missing))} (the {kind} has {present})"
        )
    unknown = [k for k in keys if k not in POSE_KEYS + ("fixed", "length_unit")]
    if unknown:
        raise ValueError(
            f"{path}: unknown key {unknown[0]!r}; expected 'A', 'B', 'C' and optionally "
            "'fixed' and 'length_unit'"
        )


def _npz_member(path: str, archive, key: str) -> np.ndarray:
    try:
        return archive[key]
    except ValueError:
        message = (
            f"{path}: key {key!r}: stored as Python objects, which are not "
            "loaded; save numbers (A, B, C) or strings (fixed)"
        )
        raise ValueError(message) from None
    except (zipfile.BadZipFile, zlib.error, OSError, EOFError) as exc:
        raise ValueError(f"{path}: key {key!r}: damaged archive member ({exc})") from None


def _load_npz(path: str):
    with open(path, "rb") as handle:  # np.load of a path leaves it open on a bad archive
        magic = handle.read(4)
        if not magic:
            raise ValueError(f"{path}: file is empty (expected an NPZ archive of A, B, C)")
        if magic == b"\x93NUM":
            raise ValueError(f"{path}: a single .npy array, not an NPZ archive of A, B, C")
        if not magic.startswith(b"PK"):
            raise ValueError(f"{path}: not an NPZ archive (no zip signature)")
        handle.seek(0)
        try:
            archive = np.load(handle, allow_pickle=False)
        except (ValueError, zipfile.BadZipFile, EOFError) as exc:
            raise ValueError(f"{path}: not a readable NPZ archive ({exc})") from None
        if not isinstance(archive, np.lib.npyio.NpzFile):
            raise ValueError(f"{path}: a single .npy array, not an NPZ archive of A, B, C")
        with archive:
            _check_keys(path, list(archive.files), "archive")
            arrays = {key: _npz_member(path, archive, key) for key in archive.files}
    for key in POSE_KEYS:
        value = arrays[key]
        if not (np.issubdtype(value.dtype, np.floating) or np.issubdtype(value.dtype, np.integer)):
            raise ValueError(f"{path}: key {key!r}: expected numbers, got dtype {value.dtype}")
        if value.ndim != 3 or value.shape[1:] != (4, 4):
            raise ValueError(f"{path}: key {key!r}: expected shape (n, 4, 4), got {value.shape}")
    fixed = None
    if "fixed" in arrays:
        value = arrays["fixed"]
        if value.dtype.kind not in "US":
            message = f"{path}: key 'fixed': expected strings, got dtype {value.dtype}"
            raise ValueError(message)
        if value.ndim != 1:
            message = f"{path}: key 'fixed': expected shape (n,), got {value.shape}"
            raise ValueError(message)
        fixed = [v.decode() if isinstance(v, bytes) else str(v) for v in value.tolist()]
    unit = ""
    if "length_unit" in arrays:
        value = arrays["length_unit"]
        if value.dtype.kind != "U" or value.ndim != 0:
            message = f"{path}: key 'length_unit': expected one string, got {value!r}"
            raise ValueError(message)
        unit = check_length_unit(f"{path}: key 'length_unit'", str(value))
    return arrays["A"], arrays["B"], arrays["C"], fixed, unit


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def parse_json(path: str, text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        message = f"{path}: line {exc.lineno} column {exc.colno}: invalid JSON ({exc.msg})"
        raise ValueError(message) from None


def _load_json(path: str):
    text = read_text(path)
    if not text.strip():
        raise ValueError(f"{path}: file is empty (expected a JSON object with keys A, B, C)")
    data = parse_json(path, text)
    if not isinstance(data, dict):
        message = f"{path}: expected a JSON object with keys A, B, C, got a {type(data).__name__}"
        raise ValueError(message)
    _check_keys(path, list(data), "object")
    poses = []
    for key in POSE_KEYS:
        value = data[key]
        if not isinstance(value, list):
            message = (
                f"{path}: key {key!r}: expected a list of 4x4 matrices, "
                f"got a {type(value).__name__}"
            )
            raise ValueError(message)
        if not value:
            raise ValueError(f"{path}: key {key!r}: no measurements (empty list)")
        for i, matrix in enumerate(value):
            ok = (
                isinstance(matrix, list)
                and len(matrix) == 4
                and all(
                    isinstance(row, list) and len(row) == 4 and all(_is_number(v) for v in row)
                    for row in matrix
                )
            )
            if not ok:
                shown = json.dumps(matrix)
                shown = shown if len(shown) <= 60 else shown[:57] + "..."
                message = (
                    f"{path}: key {key!r}, measurement {i}: expected a 4x4 matrix "
                    f"(4 lists of 4 numbers), got {shown}"
                )
                raise ValueError(message)
        try:
            poses.append(np.array(value, dtype=float))
        except OverflowError:
            raise ValueError(f"{path}: key {key!r}: a number beyond the float range") from None
    fixed = None
    if "fixed" in data:
        value = data["fixed"]
        if not isinstance(value, list):
            message = (
                f"{path}: key 'fixed': expected a list of strings, got a {type(value).__name__}"
            )
            raise ValueError(message)
        for i, label in enumerate(value):
            if not isinstance(label, str):
                message = (
                    f"{path}: key 'fixed', measurement {i}: expected 'A', 'B', 'C' "
                    f"or '', got {json.dumps(label)}"
                )
                raise ValueError(message)
        fixed = value
    unit = ""
    if "length_unit" in data:
        unit = check_length_unit(f"{path}: key 'length_unit'", data["length_unit"])
    return poses[0], poses[1], poses[2], fixed, unit


# --- save ---------------------------------------------------------------------


def save(
    path,
    A,
    B,
    C,
    fixed: Optional[Labels] = None,
    format: Optional[str] = None,
    length_unit: Optional[str] = None,
) -> None:
    """Write measurements to a CSV, NPZ or JSON file, atomically.

    The poses are checked (``ValueError`` as for the solvers) before anything
    is written. ``fixed`` None writes empty labels (CSV) or no ``fixed``
    (NPZ, JSON). ``length_unit`` (one of ``LENGTH_UNITS``) is declared in the
    file; None declares none.
    """
    path = os.fspath(path)
    kind = file_format(path, format)
    if length_unit is not None:
        check_length_unit("length_unit", length_unit)
    A, B, C, text = _core.check_measurements(
        as_array("A", A), as_array("B", B), as_array("C", C), as_labels(fixed), False
    )
    labels = None if fixed is None else labels_array(text)
    if kind == "csv":
        atomic_write(path, lambda f: _write_csv(f, A, B, C, labels, length_unit))
    elif kind == "npz":
        arrays = {"A": A, "B": B, "C": C}
        if labels is not None:
            arrays["fixed"] = labels
        if length_unit is not None:
            arrays["length_unit"] = np.array(length_unit)
        atomic_write(path, lambda f: np.savez(f, **arrays), binary=True)
    else:
        atomic_write(path, lambda f: _write_json(f, A, B, C, labels, length_unit))


def _write_csv(handle, A, B, C, labels, length_unit) -> None:
    if length_unit is not None:
        handle.write(f"# length_unit: {length_unit}\n")
    writer = csv.writer(handle, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    parts = []
    for T in (A, B, C):
        t, q = pose_to_translation_quaternion(T)
        parts.append(np.hstack([t, q]))
    values = np.hstack(parts)
    for i in range(A.shape[0]):
        label = "" if labels is None else str(labels[i])
        writer.writerow([label] + [repr(float(v)) for v in values[i]])


def _write_json(handle, A, B, C, labels, length_unit) -> None:
    handle.write("{\n")
    if length_unit is not None:
        handle.write(f'  "length_unit": {json.dumps(length_unit)},\n')
    if labels is not None:
        handle.write(f'  "fixed": {json.dumps([str(label) for label in labels])},\n')
    for j, (key, T) in enumerate(zip(POSE_KEYS, (A, B, C))):
        rows = ",\n".join("    " + json.dumps(M.tolist()) for M in T)
        comma = "," if j < 2 else ""
        handle.write(f'  "{key}": [\n{rows}\n  ]{comma}\n')
    handle.write("}\n")
