"""Length units: which there are, how messages and labels name them, which one a file has."""

from __future__ import annotations

from typing import Any, Optional

LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "in": 0.0254}
UNKNOWN_UNIT_LABEL = "length unit"


def check_length_unit(where: str, unit: Any) -> str:
    """``unit`` if it is one of ``LENGTH_UNITS``, else a ValueError naming ``where``."""
    if not isinstance(unit, str) or unit not in LENGTH_UNITS:
        raise ValueError(
            f"{where}: length unit must be one of {', '.join(LENGTH_UNITS)}, got {unit!r}"
        )
    return unit


def unit_label(unit: str) -> str:
    """How a length is labelled: its unit, or "length unit" when it is not known."""
    return unit or UNKNOWN_UNIT_LABEL


# The core's and the verdict's messages name lengths' unit with this token (they do not
# know the unit; cpp/include/hybridreg/se3.hpp kInputLengthUnit).
INPUT_UNIT_TOKEN = "input length unit"


def with_unit(text: str, unit: str) -> str:
    """A message with the token replaced by the declared unit (kept when it is unknown)."""
    return text.replace(INPUT_UNIT_TOKEN, unit) if unit else text


def metres_per_unit(unit: str, why: str = "") -> float:
    """Metres in one ``unit``; a ValueError naming ``--length-unit`` when it is unknown."""
    if not unit:
        raise ValueError(
            f"the length unit of the input is not known{why}; give --length-unit "
            f"{'|'.join(LENGTH_UNITS)} or declare it in the file (# length_unit: mm)"
        )
    return LENGTH_UNITS[check_length_unit("length_unit", unit)]


def resolve_length_unit(path: str, declared: str, given: Optional[str]) -> str:
    """The unit of ``path``: ``given`` (e.g. ``--length-unit``) if not None, else the
    ``declared`` one; a given unit that disagrees with a declared one is refused."""
    if given is None:
        return declared
    check_length_unit("--length-unit", given)
    if declared and declared != given:
        raise ValueError(
            f"{path}: --length-unit {given} disagrees with the input's length unit "
            f"{declared} (declared by the file or fixed by its format)"
        )
    return given
