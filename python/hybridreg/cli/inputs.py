"""The ``solve`` command's inputs and checks: logs, bags, quaternion order, error bars.

Kept out of solve.py so that the command's main flow stays short: what to read
(a combined file, one log per device, or a bag), which options apply to it,
and the one-line warnings of the checks against silent failure.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import warnings
from typing import Any, Dict, List, NamedTuple, Optional, Tuple

from hybridreg.cli.args import EXIT_STRICT, option_flag, positive_float


def add_stream_arguments(solve) -> None:
    from hybridreg.io.export import OUTPUT_FORMATS
    from hybridreg.io.streams import DEFAULT_MAX_DT, STREAM_FORMATS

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
        type=positive_float,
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
        help="print X, Y, Z for robot software instead of the report, in metres: TUM "
        "lines, ROS 2 static_transform_publisher commands, YAML or URDF fixed joints",
    )


def _stream_value(option: str, text: str, parse):
    """'STREAM=VALUE' -> (stream, parse(VALUE))."""
    from hybridreg.diagnosis import stream_of

    stream, sep, value = text.partition("=")
    if not sep:
        raise ValueError(f"{option}: expected STREAM=VALUE (e.g. B=1000), got {text!r}")
    try:
        return stream_of(stream.strip()), parse(value.strip())
    except ValueError as exc:
        raise ValueError(f"{option} {text}: {exc}") from None


def _factor(text: str) -> float:
    try:
        return positive_float(text)
    except argparse.ArgumentTypeError:
        raise ValueError(f"expected a positive factor, got {text!r}") from None


def _order(text: str) -> str:
    from hybridreg.diagnosis import QUAT_ORDERS

    if text not in QUAT_ORDERS:
        raise ValueError(f"expected wxyz or xyzw, got {text!r}")
    return text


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
    from hybridreg.io.association import SEGMENT_MODES
    from hybridreg.io.interpolation import DEFAULT_MAX_GAP
    from hybridreg.io.offsets import MAX_OFFSET_S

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
        "--max-offset",
        type=positive_float,
        default=None,
        metavar="S",
        help="--time-offset auto: the largest clock offset searched, seconds "
        f"(default {MAX_OFFSET_S:g}; devices on unsynchronised clocks can be minutes apart)",
    )
    logs.add_argument(
        "--max-gap",
        type=positive_float,
        default=None,
        metavar="S",
        help="longest gap between readings that interpolation bridges "
        f"(default {DEFAULT_MAX_GAP:g})",
    )


def continuous_options(args) -> Dict[str, Any]:
    """load_streams' and load_bag's keyword arguments for continuous logs."""
    from hybridreg.io.interpolation import DEFAULT_MAX_GAP
    from hybridreg.io.offsets import MAX_OFFSET_S

    return {
        "segments": args.segments or "auto",
        "time_offset": args.time_offset,
        "max_gap": DEFAULT_MAX_GAP if args.max_gap is None else args.max_gap,
        "max_offset": MAX_OFFSET_S if args.max_offset is None else args.max_offset,
    }


def add_check_arguments(solve) -> None:
    checks = solve.add_argument_group("checks against silent failure, and the fixes they name")
    checks.add_argument(
        "--strict",
        action="store_true",
        help=f"exit {EXIT_STRICT}, writing nothing, when the verdict has a finding that makes "
        "the answer unusable (a misfit, wrong lock labels, no convergence, ...)",
    )
    checks.add_argument(
        "--quat-order",
        action="append",
        default=[],
        metavar="[STREAM=]ORDER",
        help="quaternion order, wxyz or xyzw: ORDER for every stream of a combined CSV "
        "(what its headers qw, qx, qy, qz hold; default wxyz), STREAM=ORDER for one "
        "stream (A/tracker, B/serial, C/parallel; repeatable)",
    )
    checks.add_argument(
        "--invert",
        action="append",
        default=[],
        metavar="STREAM",
        help="invert every pose of a stream (A/tracker, B/serial, C/parallel) after "
        "reading it: for a log written in the other frame direction (repeatable)",
    )
    checks.add_argument(
        "--length-scale",
        action="append",
        default=[],
        metavar="STREAM=FACTOR",
        help="multiply a stream's lengths by FACTOR after reading it, e.g. C=1000 for a "
        "stream in metres among millimetres (repeatable)",
    )


def stream_fixes(
    args: argparse.Namespace,
) -> Tuple[Optional[str], Dict[str, str], List[str], Dict[str, float]]:
    """(the whole-file quaternion order or None, {stream: order}, [streams], {stream: factor})."""
    from hybridreg.diagnosis import stream_of

    whole: Optional[str] = None
    per_stream: Dict[str, str] = {}
    for item in args.quat_order:
        if "=" in item:
            stream, order = _stream_value("--quat-order", item, _order)
            per_stream[stream] = order
        else:
            try:
                whole = _order(item)
            except ValueError as exc:
                raise ValueError(f"--quat-order: {exc}") from None
    inverted = []
    for item in args.invert:
        try:
            inverted.append(stream_of(item))
        except ValueError as exc:
            raise ValueError(f"--invert: {exc}") from None
    scales = dict(_stream_value("--length-scale", item, _factor) for item in args.length_scale)
    return whole, per_stream, inverted, scales


class _Input(NamedTuple):
    data: Any  # hybridreg.io.files.Dataset
    read_as: Dict[str, str]  # per stream, the quaternion order it is read in (when it has one)
    frames: Optional[Dict[str, str]]  # frame names for --output-format


_LOGS = ("tracker", "serial", "parallel")


def _check_input_choice(args) -> None:
    """One input, and only the options that apply to it."""
    logs = [getattr(args, n) for n in _LOGS]
    if sum([args.file is not None, any(logs), args.bag is not None]) != 1:
        raise ValueError("give one input: FILE, --tracker/--serial/--parallel logs, or --bag")
    if not any(logs):
        continuous = ("max_dt", "segments", "time_offset", "max_gap", "max_offset")
        for name in ("format", "euler") + (() if args.bag else continuous):
            if getattr(args, name) is not None:
                raise ValueError(
                    f"{option_flag(name)} applies to --tracker/--serial/--parallel logs"
                )
    if args.bag is None:
        _no_bag_options(args)


def _native_orders(args) -> Dict[str, str]:
    """Per stream, the quaternion order the input is read in ({} when it has none)."""
    if args.file is not None and os.path.splitext(args.file)[1].lower() == ".csv":
        return dict.fromkeys("ABC", "wxyz")  # the headers qw, qx, qy, qz
    if any(getattr(args, n) for n in _LOGS) and (args.format or "tum") != "columns":
        return dict.fromkeys("ABC", "xyzw")  # TUM and ethz-asl are scalar last
    return {}


def _corrections(args, native: Dict[str, str], fixes):
    """The --quat-order, --invert and --length-scale fixes as a function (stream, poses) ->
    poses (hybridreg.diagnosis.stream_corrections), or None when there are none."""
    from hybridreg.diagnosis import stream_corrections

    whole, orders, inverted, scales = fixes
    if (whole is not None or orders) and not native:
        raise ValueError(
            "--quat-order applies to inputs read from quaternions (a combined CSV, TUM or "
            "ethz-asl logs)"
        )
    if whole is not None:
        orders = {**dict.fromkeys("ABC", whole), **orders}
    if not (orders or inverted or scales):
        return None
    return stream_corrections(inverted, orders, native, scales)


def _apply_fixes(data, fix):
    """The data with the fixes applied (after reading a combined file or a bag)."""
    if fix is None:
        return data
    return dataclasses.replace(data, A=fix("A", data.A), B=fix("B", data.B), C=fix("C", data.C))


def load_input(args) -> _Input:
    from hybridreg.io import files as io
    from hybridreg.io.streams import DEFAULT_MAX_DT

    _check_input_choice(args)
    native = _native_orders(args)
    fix = _corrections(args, native, stream_fixes(args))
    max_dt = DEFAULT_MAX_DT if args.max_dt is None else args.max_dt
    frames = None
    if args.bag is not None:
        from hybridreg.io.bags import load_bag

        data = _quiet_load(
            load_bag, args.bag, _bag_sources(args), max_dt=max_dt, **continuous_options(args)
        )
        frames = _bag_frames(args)
    elif args.file is None:
        return _Input(_load_logs(args, fix), native, frames)
    else:
        data = io.load(args.file)
    return _Input(_apply_fixes(data, fix), native, frames)


def _load_logs(args, fix):
    from hybridreg.io.streams import DEFAULT_MAX_DT, load_streams

    logs = [getattr(args, n) for n in _LOGS]
    missing = [f"--{n}" for n, p in zip(_LOGS[:2], logs) if not p]
    if missing:
        raise ValueError(
            f"missing {', '.join(missing)}: give --tracker and --serial logs (and "
            "--parallel for a hybrid robot)"
        )
    # The logs are fixed before they are paired: their clock offsets come from the fixed logs.
    return _quiet_load(
        load_streams,
        *logs,
        format=args.format or "tum",
        max_dt=DEFAULT_MAX_DT if args.max_dt is None else args.max_dt,
        euler=args.euler,
        fix_poses=fix,
        **continuous_options(args),
    )


def reload_logs(args, extra):
    """The logs read again with extra(stream, poses) applied after the command line's fixes."""
    user = _corrections(args, _native_orders(args), stream_fixes(args))
    return _load_logs(args, extra if user is None else lambda s, T: extra(s, user(s, T)))


def _quiet_load(load, *args, **kwargs):
    """A load whose warnings are in its dataset's ``warnings`` (solve prints them as findings)."""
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


def findings(data, reg, bars) -> List[Any]:
    """The input's warnings (e.g. a clock offset that the logs do not determine) and the
    solve's findings (hybridreg.verdict.Finding)."""
    from hybridreg.findings import solve_findings
    from hybridreg.verdict import Finding

    found = [Finding("input", w, "", True) for w in getattr(data, "warnings", ())]
    observability = bars.observability if bars is not None else None
    return found + solve_findings(reg, data.A, data.B, data.C, observability)
