"""Argument parsing: names, choices and types. Every check of the data, and
its message, is in the C++ core."""

from __future__ import annotations

import math
import numbers
from typing import List, Optional, Sequence, Union

import numpy as np

# Lock labels as the solvers take them: one 'C', 'B', 'A' or '' per measurement.
Labels = Union[Sequence[str], np.ndarray]


def as_array(name: str, value) -> np.ndarray:
    """``value`` as a float64 array of any shape (the core checks the shape)."""
    try:
        array = np.asarray(value)
        if array.dtype.kind == "c":
            raise ValueError("complex values are not poses")
        return array.astype(np.float64, copy=False)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"{name}: cannot convert to a float array ({exc})") from None


def as_labels(fixed) -> Optional[List[str]]:
    """Lock labels as strings for the core (None: detect them)."""
    if fixed is None:
        return None
    if isinstance(fixed, np.ndarray) and fixed.dtype.kind == "U":
        return fixed.tolist()
    try:
        return ["" if label is None else str(label) for label in fixed]
    except TypeError:
        raise ValueError(
            "fixed must be a sequence of lock labels ('A', 'B', 'C' or ''), "
            f"got {type(fixed).__name__}"
        ) from None


def check_choice(name: str, value, allowed: Sequence[str]) -> None:
    if not isinstance(value, str) or value not in allowed:
        options = ", ".join(repr(a) for a in allowed)
        raise ValueError(f"{name} must be one of {options}, got {value!r}")


def is_positive(value) -> bool:
    return (
        isinstance(value, numbers.Real)
        and not isinstance(value, bool)
        and math.isfinite(float(value))
        and float(value) > 0.0
    )


def parse_count(name: str, value) -> int:
    if not isinstance(value, numbers.Integral) or isinstance(value, bool) or int(value) < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def parse_threads(num_threads) -> int:
    if num_threads is None:
        return 0  # the core takes std::thread::hardware_concurrency()
    if isinstance(num_threads, bool) or not isinstance(num_threads, int) or num_threads < 1:
        raise ValueError(f"num_threads must be None or a positive integer, got {num_threads!r}")
    return num_threads
