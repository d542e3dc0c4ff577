"""X, Y, Z for robot software: a TUM line, ROS 2 static transforms, YAML.

Each transform is written as parent <- child (``T`` maps child coordinates
to parent coordinates, as ROS's tf does): X is marker <- tool, Y tracker <-
serial base, Z flange <- parallel base. Quaternions are scalar last here,
as in TUM files and ROS messages.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional

OUTPUT_FORMATS = ("tum", "tf2", "yaml")
# Default frame names when the input does not name them (a bag does).
DEFAULT_FRAMES = {
    "tracker": "tracker",
    "marker": "marker",
    "serial_base": "serial_base",
    "flange": "flange",
    "parallel_base": "parallel_base",
    "tool": "tool",
}
# (parent, child) of each unknown, by frame role.
ROLES = {"X": ("marker", "tool"), "Y": ("tracker", "serial_base"), "Z": ("flange", "parallel_base")}


def frame_pairs(frames: Optional[Dict[str, str]] = None) -> Dict[str, tuple]:
    """(parent, child) frame names of X, Y, Z."""
    names = dict(DEFAULT_FRAMES, **(frames or {}))
    return {key: (names[p], names[c]) for key, (p, c) in ROLES.items()}


def _xyzw(pose: Dict[str, Any]) -> List[float]:
    w, x, y, z = pose["quaternion_wxyz"]
    return [x, y, z, w]


def _number(value: Optional[float]) -> str:
    return "null" if value is None else repr(float(value))


def format_output(
    report: Dict[str, Any], kind: str, frames: Optional[Dict[str, str]] = None
) -> str:
    """The solve report's X, Y, Z in ``kind``: "tum", "tf2" or "yaml"."""
    pairs = frame_pairs(frames)
    unit = report.get("length_unit") or "input unit"
    lines: List[str] = []
    if kind == "tum":
        lines.append(f"# tx ty tz qx qy qz qw (parent <- child; translations in {unit})")
        for key in "XYZ":
            values = report[key]["translation"] + _xyzw(report[key])
            lines.append(f"# {key}: {pairs[key][0]} <- {pairs[key][1]}")
            lines.append(" ".join(f"{v:.9g}" for v in values))
    elif kind == "tf2":
        if unit != "m":
            lines.append(f"# translations are in {unit}; ROS expects metres")
        for key in "XYZ":
            t, q = report[key]["translation"], _xyzw(report[key])
            args = " ".join(
                f"--{name} {v:.9g}"
                for name, v in zip(("x", "y", "z", "qx", "qy", "qz", "qw"), t + q)
            )
            lines.append(
                f"ros2 run tf2_ros static_transform_publisher {args} "
                f"--frame-id {pairs[key][0]} --child-frame-id {pairs[key][1]}"
            )
    elif kind == "yaml":
        lines.append(f"length_unit: {unit!r}")
        for key in "XYZ":
            pose = report[key]
            t, q = pose["translation"], _xyzw(pose)
            lines.append(f"{key}:")
            lines.append(f"  parent_frame: {pairs[key][0]}")
            lines.append(f"  child_frame: {pairs[key][1]}")
            lines.append(
                "  translation: {" + ", ".join(f"{a}: {_number(v)}" for a, v in zip("xyz", t)) + "}"
            )
            lines.append(
                "  rotation: {" + ", ".join(f"{a}: {_number(v)}" for a, v in zip("xyzw", q)) + "}"
            )
            for name in ("translation_std", "rotation_std_deg"):
                if pose.get(name) is not None:
                    lines.append(f"  {name}: [" + ", ".join(map(_number, pose[name])) + "]")
    else:
        raise ValueError(f"output format must be one of {', '.join(OUTPUT_FORMATS)}, got {kind!r}")
    return "\n".join(lines)
