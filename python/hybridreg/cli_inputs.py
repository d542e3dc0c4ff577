"""The ``solve`` command's inputs and checks: logs, bags, quaternion order, error bars.

Kept out of cli.py so that the command's main flow stays short: what to read
(a combined file, one log per device, or a bag), which options apply to it,
and the one-line warnings of the checks against silent failure.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import warnings
from typing import Any, Dict, List, NamedTuple, Optional

import numpy as np

from hybridreg.cli import EXIT_STRICT, _one_line, _option, _positive_float


def add_stream_arguments(solve) -> None:
    from hybridreg.export import OUTPUT_FORMATS
    from hybridreg.streams import DEFAULT_MAX_DT, STREAM_FORMATS

    logs = solve.add_argument_group(
        "one log per device", "instead of FILE: pair the readings of three logs by time"
    )
    for name, what in (
        ("tracker", "A: marker -> tracker"),
        ("serial", "B: flange -> serial base"),
        ("parallel", "C: tool -> parallel base"),
    ):
        logs.add_argument(f"--{name}", metavar="FILE", help=f"log of {what}")
    logs.add_argument(
        "--format",
        choices=STREAM_FORMATS,
        default=None,
        help="tum (default; t x y z qx qy qz qw, metres), ethz (ethz-asl CSV) or "
        "columns (a CSV whose header names the columns)",
    )
    logs.add_argument(
        "--euler",
        metavar="SEQ",
        default=None,
        help="columns with Euler angles: their sequence, e.g. xyz (extrinsic) or ZYX (intrinsic)",
    )
    logs.add_argument(
        "--max-dt",
        type=_positive_float,
        default=None,
        metavar="S",
        help=f"seconds within which one measurement's readings lie (default {DEFAULT_MAX_DT:g})",
    )
    add_continuous_arguments(logs)
    bag = solve.add_argument_group(
        "ROS bag",
        "instead of FILE: read /tf and /tf_static, or "
        "PoseStamped topics, from a ROS 1 or ROS 2 bag",
    )
    bag.add_argument("--bag", metavar="BAG", help="a .bag file or a ROS 2 bag folder")
    for name in ("tracker", "serial", "parallel"):
        bag.add_argument(
            f"--{name}-frames",
            nargs=2,
            metavar=("PARENT", "CHILD"),
            help=f"the {name} pose as the tf transform PARENT <- CHILD",
        )
        bag.add_argument(
            f"--{name}-topic",
            metavar="TOPIC",
            help=f"the {name} pose as a geometry_msgs/PoseStamped topic",
        )
    solve.add_argument(
        "--output-format",
        choices=OUTPUT_FORMATS,
        default=None,
        help="print X, Y, Z for robot software instead of the report: a TUM "
        "line, ROS 2 static_transform_publisher commands, or YAML",
    )


def _time_offset(text: str):
    if text in ("auto", "none"):
        return text
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected auto, none or seconds, got {text!r}")
    return value


def add_continuous_arguments(logs) -> None:
    from hybridreg.association import SEGMENT_MODES
    from hybridreg.interpolation import DEFAULT_MAX_GAP

    logs.add_argument(
        "--segments",
        choices=SEGMENT_MODES,
        default=None,
        help="continuous logs: one measurement per still segment (still), per tracker "
        "reading with the others interpolated (all), or chosen from the logs (auto, default)",
    )
    logs.add_argument(
        "--time-offset",
        type=_time_offset,
        default=None,
        metavar="auto|SECONDS|none",
        help="seconds to add to the robots' stamps for the tracker's clock: estimated "
        "(auto; the default for moving logs), given, or none (default for still segments)",
    )
    logs.add_argument(
        "--max-gap",
        type=_positive_float,
        default=None,
        metavar="S",
        help="longest gap between readings that interpolation bridges "
        f"(default {DEFAULT_MAX_GAP:g})",
    )


def continuous_options(args) -> Dict[str, Any]:
    """load_streams' and load_bag's keyword arguments for continuous logs."""
    from hybridreg.interpolation import DEFAULT_MAX_GAP

    return {
        "segments": args.segments or "auto",
        "time_offset": args.time_offset,
        "max_gap": DEFAULT_MAX_GAP if args.max_gap is None else args.max_gap,
    }


def add_check_arguments(solve) -> None:
    from hybridreg.checks import QUAT_ORDERS

    checks = solve.add_argument_group("checks against silent failure")
    checks.add_argument(
        "--strict",
        action="store_true",
        help=f"exit {EXIT_STRICT}, writing nothing, when any warning fires "
        "(quaternion order, lock labels, undetermined directions, ...)",
    )
    checks.add_argument(
        "--quat-order",
        choices=QUAT_ORDERS,
        default="wxyz",
        help="quaternion order of the combined CSV's A_qw..A_qz columns, "
        "i.e. what the headers qw, qx, qy, qz hold (default wxyz)",
    )


class _Input(NamedTuple):
    data: Any  # hybridreg.io.Dataset
    read_as: Optional[str]  # quaternion order the file was read in, when it has quaternions
    fix: Optional[str]  # how to read it in the other order
    frames: Optional[Dict[str, str]]  # frame names for --output-format


_LOGS = ("tracker", "serial", "parallel")


def _check_input_choice(args) -> None:
    """One input, and only the options that apply to it."""
    logs = [getattr(args, n) for n in _LOGS]
    if sum([args.file is not None, any(logs), args.bag is not None]) != 1:
        raise ValueError("give one input: FILE, --tracker/--serial/--parallel logs, or --bag")
    if not any(logs):
        continuous = ("max_dt", "segments", "time_offset", "max_gap")
        for name in ("format", "euler") + (() if args.bag else continuous):
            if getattr(args, name) is not None:
                raise ValueError(f"{_option(name)} applies to --tracker/--serial/--parallel logs")
    if args.bag is None:
        _no_bag_options(args)
    if args.quat_order != "wxyz" and (
        args.file is None or os.path.splitext(args.file)[1].lower() != ".csv"
    ):
        raise ValueError("--quat-order applies to the combined CSV only")


def load_input(args) -> _Input:
    from hybridreg import io
    from hybridreg.checks import reorder_quaternions
    from hybridreg.streams import DEFAULT_MAX_DT, load_streams

    _check_input_choice(args)
    max_dt = DEFAULT_MAX_DT if args.max_dt is None else args.max_dt
    if args.bag is not None:
        from hybridreg.bags import load_bag

        return _Input(
            _quiet_load(
                load_bag, args.bag, _bag_sources(args), max_dt=max_dt, **continuous_options(args)
            ),
            None,
            None,
            _bag_frames(args),
        )
    if args.file is None:
        logs = [getattr(args, n) for n in _LOGS]
        missing = [f"--{n}" for n, p in zip(_LOGS[:2], logs) if not p]
        if missing:
            raise ValueError(
                f"missing {', '.join(missing)}: give --tracker and --serial logs (and "
                "--parallel for a hybrid robot)"
            )
        kind = args.format or "tum"
        options = continuous_options(args)
        data = _quiet_load(
            load_streams, *logs, format=kind, max_dt=max_dt, euler=args.euler, **options
        )
        if kind == "columns":  # the header names each quaternion component
            return _Input(data, None, None, None)
        return _Input(
            data,
            "xyzw",
            f"the {kind} format is scalar last (qx qy qz qw); for a "
            "file that is scalar first, use --format columns with a header naming qw "
            "first",
            None,
        )
    data = io.load(args.file)
    if io.file_format(args.file) != "csv":
        return _Input(data, None, None, None)
    if args.quat_order == "xyzw":
        data = io.Dataset(
            *(reorder_quaternions(T, "wxyz") for T in (data.A, data.B, data.C)),
            data.fixed,
            data.path,
        )
    other = "xyzw" if args.quat_order == "wxyz" else "wxyz"
    return _Input(data, args.quat_order, f"rerun with --quat-order {other}", None)


def _quiet_load(load, *args, **kwargs):
    """A load whose warnings are in its dataset's ``warnings`` (check_messages prints them)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load(*args, **kwargs)


def _no_bag_options(args) -> None:
    for name in _LOGS:
        for kind in ("frames", "topic"):
            if getattr(args, f"{name}_{kind}") is not None:
                raise ValueError(f"--{name}-{kind} applies to --bag only")


def _bag_sources(args) -> Dict[str, Any]:
    """Per stream: ('tf', parent, child) or ('topic', name)."""
    out = {}
    for name in _LOGS:
        frames, topic = getattr(args, f"{name}_frames"), getattr(args, f"{name}_topic")
        if (frames is None) == (topic is None):
            raise ValueError(
                f"--bag: give --{name}-frames PARENT CHILD or --{name}-topic TOPIC (one of them)"
            )
        out[name] = ("tf", *frames) if frames else ("topic", topic)
    return out


def _bag_frames(args) -> Optional[Dict[str, str]]:
    """Frame names for --output-format, from the tf frames the bag was read with."""
    names = {}
    roles = {
        "tracker": ("tracker", "marker"),
        "serial": ("serial_base", "flange"),
        "parallel": ("parallel_base", "tool"),
    }
    for name, (parent, child) in roles.items():
        frames = getattr(args, f"{name}_frames")
        if frames:
            names[parent], names[child] = frames
    return names or None


@dataclasses.dataclass(frozen=True)
class _ErrorBars:
    """Rows X, Y, Z of the one-sigma error bars, and what the data determine."""

    rotation_std_deg: np.ndarray
    translation_std: np.ndarray
    observability: Any


def error_bars(data, reg):
    """PN's error bars, or the analysis at the D-K answer (indicative); None if impossible."""
    from hybridreg.uncertainty import analyze_solution

    if reg.rotation_std_deg is not None:
        return _ErrorBars(reg.rotation_std_deg, reg.translation_std, reg.observability)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            u = analyze_solution(data.A, data.B, data.C, reg.X, reg.Y, reg.Z)
    except ValueError:
        return None
    return _ErrorBars(u.rotation_std_deg, u.translation_std, u.observability)


def check_messages(data, reg, bars, read_as, fix, caught) -> List[str]:
    """Warnings of the solve and of the checks against silent failure, one line each."""
    from hybridreg import checks
    from hybridreg.errors import GaugeWarning

    found = [
        checks.lock_labels(data.A, data.B, data.C, data.fixed),
        checks.undetermined(bars and bars.observability, data.A, data.B, data.C, data.fixed),
    ]
    if read_as is not None:
        found.insert(0, checks.quaternion_order(data.A, data.B, data.C, data.fixed, read_as, fix))
    found = list(getattr(data, "warnings", ())) + [m for m in found if m]
    gauge_explained = any(m.startswith("undetermined") for m in found)
    solver = [
        f"{w.category.__name__}: {_one_line(w.message)}"
        for w in caught
        if not (gauge_explained and issubclass(w.category, GaugeWarning))
    ]
    return solver + found
