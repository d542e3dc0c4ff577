"""Candidate poses for a measurement plan, read from a CSV of B and C poses."""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from hybridreg.io.files import QUATERNION_TOLERANCE, declared_unit
from hybridreg.io.rotations import quaternion_to_matrix
from hybridreg.io.units import resolve_length_unit


@dataclass(frozen=True)
class Candidates:
    """Candidate poses read from a file (:func:`load_candidates`).

    Attributes
    ----------
    B, C : ndarray, shape (m, 4, 4)
        Flange -> serial base and tool -> parallel base poses to choose from.
    lines : ndarray of int, shape (m,)
        The file line of each candidate.
    path : str
        The file read.
    length_unit : str
        Its declared (or given) length unit, "" when unknown.
    """

    B: np.ndarray
    C: np.ndarray
    lines: np.ndarray
    path: str = ""
    length_unit: str = ""


CANDIDATE_COLUMNS = tuple(
    f"{key}_{f}" for key in "BC" for f in ("x", "y", "z", "qw", "qx", "qy", "qz")
)
_NOT_A_CANDIDATE = {
    "A": "the tracker reading A is what will be measured at the candidate poses",
    "fixed": "a plan's new measurements are unlocked, label ''",
}


def _check_candidate_header(path: str, number: int, header: Sequence[str]) -> None:
    where = f"{path}: line {number} (header)"
    for name in header:
        if name in CANDIDATE_COLUMNS:
            continue
        reason = _NOT_A_CANDIDATE.get("A" if name.startswith("A_") else name)
        if reason is None:
            raise ValueError(
                f"{where}: unknown column {name!r}; a candidates file has the columns "
                f"{','.join(CANDIDATE_COLUMNS)}"
            )
        raise ValueError(
            f"{where}: column {name!r} is not used by a plan ({reason}); remove it, "
            f"keeping {CANDIDATE_COLUMNS[0]}..{CANDIDATE_COLUMNS[-1]}"
        )
    for name in header:
        if header.count(name) > 1:
            raise ValueError(f"{where}: column {name!r} appears twice")
    missing = [name for name in CANDIDATE_COLUMNS if name not in header]
    if missing:
        raise ValueError(f"{where}: missing column(s) {', '.join(missing)}")


def load_candidates(path, length_unit: Optional[str] = None) -> Candidates:
    """Candidate B and C poses from a CSV with the columns ``CANDIDATE_COLUMNS`` only.

    As the combined CSV without A and ``fixed`` (refused, with the reason):
    any column order, ``#`` comments, ``# length_unit: mm``. ``length_unit``
    gives the unit of a file that declares none; one that does must agree.
    """
    path = os.fspath(path)
    with open(path, encoding="utf-8-sig") as handle:
        numbered = list(enumerate(handle.read().splitlines(), start=1))
    unit = resolve_length_unit(path, declared_unit(path, numbered), length_unit)
    rows = [(n, line) for n, line in numbered if line.strip() and not line.lstrip().startswith("#")]
    if len(rows) < 2:
        raise ValueError(f"{path}: expected a header line and at least one candidate")
    header = [h.strip() for h in next(csv.reader([rows[0][1]]))]
    _check_candidate_header(path, rows[0][0], header)
    names = CANDIDATE_COLUMNS
    columns = [header.index(name) for name in names]
    values = np.empty((len(rows) - 1, 14))
    for i, (number, line) in enumerate(rows[1:]):
        fields = [f.strip() for f in next(csv.reader([line]))]
        if len(fields) != len(header):
            raise ValueError(
                f"{path}: line {number}: expected {len(header)} fields like the "
                f"header, got {len(fields)}"
            )
        for j, col in enumerate(columns):
            try:
                values[i, j] = float(fields[col])
            except ValueError:
                raise ValueError(
                    f"{path}: line {number}, column {names[j]}: {fields[col]!r} is not a number"
                ) from None
            if not math.isfinite(values[i, j]):
                raise ValueError(
                    f"{path}: line {number}, column {names[j]}: {fields[col]!r} is not a "
                    "finite number"
                )
        for p, key in enumerate("BC"):
            norm = float(np.linalg.norm(values[i, 7 * p + 3 : 7 * p + 7]))
            if not abs(norm - 1.0) <= QUATERNION_TOLERANCE:
                raise ValueError(
                    f"{path}: line {number}, columns {key}_qw..{key}_qz: "
                    f"quaternion has norm {norm:.6g}, not 1"
                )
    poses = []
    for p in range(2):
        block = values[:, 7 * p : 7 * p + 7]
        T = np.zeros((len(block), 4, 4))
        T[:, :3, :3] = quaternion_to_matrix(
            block[:, 3:] / np.linalg.norm(block[:, 3:], axis=1, keepdims=True)
        )
        T[:, :3, 3] = block[:, :3]
        T[:, 3, 3] = 1.0
        poses.append(T)
    lines = np.array([number for number, _ in rows[1:]], dtype=int)
    return Candidates(poses[0], poses[1], lines, path, unit)
