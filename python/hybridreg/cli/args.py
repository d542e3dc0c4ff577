"""What the command's parts share: its name and exit codes, the argument types, one-line errors."""

from __future__ import annotations

import argparse
import math
import re
from typing import Dict

PROG = "hybridreg"


EXIT_USAGE = 2


EXIT_STRICT = 3  # --strict: a check against silent failure fired


_NOISE_ITEM = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(deg|mm)\s*$")


def parse_noise(text: str) -> Dict[str, float]:
    """'1%' -> {'noise_percent': 1}; '0.1deg,0.5mm' -> {'noise_deg': .., 'noise_mm': ..}."""
    spec = text.strip()
    bad = (
        f"--noise: expected a percentage like 1% or absolute levels like 0.1deg,0.5mm "
        f"(or 0 for none), got {text!r}"
    )
    if spec.lower() in ("0", "none"):
        return {}
    if spec.endswith("%"):
        try:
            value = float(spec[:-1])
        except ValueError:
            raise ValueError(bad) from None
        if not math.isfinite(value) or value < 0.0:
            raise ValueError(bad)
        return {"noise_percent": value}
    out: Dict[str, float] = {}
    for item in spec.split(","):
        match = _NOISE_ITEM.match(item)
        if not match:
            raise ValueError(bad)
        key = "noise_deg" if match.group(2) == "deg" else "noise_mm"
        if key in out:
            raise ValueError(f"--noise: {match.group(2)} given twice in {text!r}")
        out[key] = float(match.group(1))
    return out


def parse_weighting(text: str):
    """'paper', 'auto', a float (w_rot) or 'w_rot,w_trans'."""
    if text in ("paper", "auto"):
        return text
    try:
        parts = [float(p) for p in text.split(",")]
    except ValueError:
        parts = []
    if len(parts) == 1:
        return parts[0]
    if len(parts) == 2:
        return (parts[0], parts[1])
    raise ValueError(f"--weighting: expected paper, auto, W_ROT or W_ROT,W_TRANS, got {text!r}")


def integer(text: str, minimum: int, what: str = "an integer") -> int:
    try:
        value = int(text)
    except ValueError:
        value = minimum - 1
    if value < minimum:
        raise argparse.ArgumentTypeError(f"expected {what} >= {minimum}, got {text!r}")
    return value


def count(text: str) -> int:
    return integer(text, 0)


def positive_count(text: str) -> int:
    return integer(text, 1)


def seed_number(text: str) -> int:
    return integer(text, 0, "an integer seed")


def add_length_unit_argument(parser) -> None:
    from hybridreg.io.units import LENGTH_UNITS

    parser.add_argument(
        "--length-unit",
        choices=tuple(LENGTH_UNITS),
        default=None,
        help="unit of the input's lengths, for a file that does not declare it "
        "(# length_unit: mm); one that does must agree",
    )


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def one_line(exc: BaseException | str) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        text = f"{exc.filename}: {exc.strerror}" if exc.filename else exc.strerror
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())


def option_flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def print_findings(found, strict: bool, length_unit: str) -> bool:
    """Each finding on stderr, one line ('strict:' when --strict makes it fatal), with the
    declared length unit; True when one makes the answer unusable."""
    import sys

    from hybridreg.io.units import with_unit

    for finding in found:
        tag = "strict" if strict and finding.unusable else "warning"
        print(f"{PROG}: {tag}: {with_unit(str(finding), length_unit)}", file=sys.stderr)
    return any(f.unusable for f in found)
