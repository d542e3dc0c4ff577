"""X, Y, Z for robot software: TUM lines, ROS 2 static transforms, YAML, URDF joints.

Each transform is written as parent <- child (the matrix maps child
coordinates to parent coordinates, as ROS's tf does), in metres, converted
from the input's length unit. The solve gives X as marker <- tool, Y as
tracker <- serial base and Z as flange <- parallel base (``NATURAL``); the
default frames (``DEFAULT_DIRECTIONS``) publish X the other way round,
tool <- marker, so that the three with the devices' own transforms form one
tf tree (docs/streams.md has the picture)::

    tracker -Y-> serial_base -B-> flange -Z-> parallel_base -C-> tool -X^-1-> marker

``frames`` (``--frames X=PARENT:CHILD,...``) names each transform's frames
and so chooses its direction: a pair that names the transform's frames the
other way round from ``NATURAL`` publishes the inverse. Quaternions are
scalar last, as in TUM files and ROS messages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict, List, Mapping, Optional, Tuple

import numpy as np

from hybridreg.io.rotations import pose_to_translation_quaternion
from hybridreg.io.units import metres_per_unit

OUTPUT_FORMATS = ("tum", "tf2", "yaml", "urdf")
# Formats that robot software reads in metres only: an unknown unit is refused.
METRES_ONLY = ("tf2", "urdf")
# Role -> default name. A bag's frames (--tracker-frames ...) or --frames A/B/C replace them.
DEFAULT_FRAMES = {
    "tracker": "tracker",
    "marker": "marker",
    "serial_base": "serial_base",
    "flange": "flange",
    "parallel_base": "parallel_base",
    "tool": "tool",
}
# (parent role, child role) of the matrix each name stands for: the unknowns as solved,
# and the measured streams (which --frames may name, to give the frames their names).
NATURAL = {
    "X": ("marker", "tool"),
    "Y": ("tracker", "serial_base"),
    "Z": ("flange", "parallel_base"),
    "A": ("tracker", "marker"),
    "B": ("serial_base", "flange"),
    "C": ("parallel_base", "tool"),
}
# The direction each unknown is published in by default (one tf tree with A, B, C).
DEFAULT_DIRECTIONS = {"X": ("tool", "marker"), "Y": NATURAL["Y"], "Z": NATURAL["Z"]}
# URDF describes the robot: the parallel base on the flange (Z) and the marker on the
# tool (X). Y places the tracker in the cell and is written as a comment.
URDF_JOINTS = ("Z", "X")


@dataclass(frozen=True)
class Model:
    """The transforms one kind of solve publishes: their frames as solved
    (``natural``, with the measured streams' too), their default directions,
    and the URDF joints among them."""

    natural: Mapping[str, Tuple[str, str]]
    directions: Mapping[str, Tuple[str, str]]
    urdf_joints: Tuple[str, ...]

    @property
    def unknowns(self) -> Tuple[str, ...]:
        return tuple(self.directions)


HYBRID = Model(NATURAL, DEFAULT_DIRECTIONS, URDF_JOINTS)
# Two devices, A X = Y B: X is marker <- flange, Y tracker <- serial base; published as
# tracker -Y-> serial_base -B-> flange -X^-1-> marker.
HAND_EYE = Model(
    {"X": ("marker", "flange"), "Y": NATURAL["Y"], "A": NATURAL["A"], "B": NATURAL["B"]},
    {"X": ("flange", "marker"), "Y": NATURAL["Y"]},
    ("X",),
)


@dataclass(frozen=True)
class RobotTransform:
    """One of X, Y, Z as robot software takes it.

    Attributes
    ----------
    name : str
        "X", "Y" or "Z".
    parent, child : str
        Frame names; ``matrix`` maps child coordinates to parent coordinates.
    matrix : ndarray, shape (4, 4)
        The transform, translation in metres (or in the input's unit when
        ``length_unit`` is "", unknown).
    inverted : bool
        True when this is the inverse of the solved transform (``NATURAL``).
    length_unit : str
        "m", or "" when the input's unit is not known (nothing converted).
    """

    name: str
    parent: str
    child: str
    matrix: np.ndarray
    inverted: bool
    length_unit: str

    @property
    def translation(self) -> List[float]:
        return [float(v) for v in self.matrix[:3, 3]]

    @property
    def quaternion_xyzw(self) -> List[float]:
        w, x, y, z = pose_to_translation_quaternion(self.matrix)[1]
        return [float(x), float(y), float(z), float(w)]


def parse_frames(text: str, model: Model = HYBRID) -> Dict[str, Tuple[str, str]]:
    """``"X=tool0:marker,Y=a:b"`` -> ``{"X": ("tool0", "marker"), "Y": ("a", "b")}``.

    Keys are X, Y, Z (direction and names of a transform to publish) and A,
    B, C (the names of a measured stream's frames, parent first); for two
    devices (``HAND_EYE``) X, Y, A, B.
    """
    keys = ", ".join(model.natural)
    out: Dict[str, Tuple[str, str]] = {}
    for item in (part.strip() for part in text.split(",")):
        key, eq, pair = item.partition("=")
        parent, colon, child = pair.partition(":")
        key, parent, child = key.strip(), parent.strip(), child.strip()
        if not (eq and colon and parent and child) or any(c.isspace() for c in parent + child):
            raise ValueError(
                f"--frames: expected KEY=PARENT:CHILD items separated by commas "
                f"(KEY one of {keys}), got {item!r}"
            )
        if key not in model.natural:
            raise ValueError(f"--frames: {key!r} is not one of {keys} (in {item!r})")
        if key in out:
            raise ValueError(f"--frames: {key} given twice")
        out[key] = (parent, child)
    return out


def _role_names(
    frames: Mapping[str, Tuple[str, str]], names: Optional[Mapping[str, str]], model: Model
) -> Dict[str, str]:
    """Role -> frame name: the defaults, then ``names`` (e.g. a bag's), then A, B, C."""
    out = dict(DEFAULT_FRAMES, **(names or {}))
    for key in "ABC":
        if key in frames:
            out[model.natural[key][0]], out[model.natural[key][1]] = frames[key]
    return out


def _direction(key: str, pair: Tuple[str, str], roles: Dict[str, str], model: Model) -> bool:
    """True when ``pair`` (parent, child) names the transform ``key`` against its natural
    direction (``model.natural``)."""
    parent, child = pair
    if parent == child:
        raise ValueError(f"--frames: {key}={parent}:{child} names one frame twice")
    natural_roles = model.natural[key]
    first, second = (roles[r] for r in natural_roles)
    natural = parent == first or child == second
    reverse = parent == second or child == first
    if natural and reverse:
        raise ValueError(
            f"--frames: {key}={parent}:{child} is ambiguous: {first} and {second} are "
            f"{key}'s {natural_roles[0]} and {natural_roles[1]} frames"
        )
    if natural or reverse:
        return reverse
    return model.directions[key] != natural_roles  # new names: the default direction


def robot_transforms(
    X,
    Y,
    Z,
    length_unit: str,
    frames: Optional[Mapping[str, Tuple[str, str]]] = None,
    names: Optional[Mapping[str, str]] = None,
) -> Dict[str, RobotTransform]:
    """X, Y, Z in metres, named and directed by ``frames``.

    Parameters
    ----------
    X, Y, Z : array_like, shape (4, 4)
        The solve's answer (marker <- tool, tracker <- serial base, flange <-
        parallel base), translations in ``length_unit``. Z None: two devices
        (``HAND_EYE``), X marker <- flange.
    length_unit : str
        "mm", "m" or "in"; "" (unknown) leaves the translations as they are.
    frames : mapping, optional
        As :func:`parse_frames` returns: per transform, (parent, child) names;
        a pair naming its frames against ``NATURAL`` (by the role names: the
        defaults, ``names``, and the A, B, C entries) inverts it. Pairs of new
        names take the default direction (``DEFAULT_DIRECTIONS``).
    names : mapping, optional
        Role (``DEFAULT_FRAMES``'s keys) -> frame name, e.g. a bag's frames.
    """
    model = HAND_EYE if Z is None else HYBRID
    frames = dict(frames or {})
    scale = metres_per_unit(length_unit) if length_unit else 1.0
    roles = _role_names(frames, names, model)
    out = {}
    for key, T in zip(model.unknowns, (X, Y, Z)):
        if key in frames:
            inverted = _direction(key, frames[key], roles, model)
            parent, child = frames[key]
        else:
            parent, child = (roles[r] for r in model.directions[key])
            inverted = model.directions[key] != model.natural[key]
        M = np.array(T, dtype=float)
        M[:3, 3] *= scale
        if inverted:
            M = np.linalg.inv(M)
        out[key] = RobotTransform(key, parent, child, M, inverted, "m" if length_unit else "")
    return out


def urdf_rpy(R: np.ndarray) -> Tuple[float, float, float]:
    """URDF's roll, pitch, yaw (radians) of a rotation: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    R = np.asarray(R, dtype=float)
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if math.hypot(R[0, 0], R[1, 0]) < 1e-12:  # gimbal lock: put the whole turn in yaw
        return 0.0, pitch, math.atan2(-R[0, 1], R[1, 1])
    return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])


def _number(value: Optional[float]) -> str:
    return "null" if value is None else repr(float(value))


def _tum(transforms: Dict[str, RobotTransform], unit: str) -> List[str]:
    lines = [f"# tx ty tz qx qy qz qw (parent <- child; translations in {unit})"]
    for t in transforms.values():
        lines.append(f"# {t.name}: {t.parent} <- {t.child}")
        lines.append(" ".join(f"{v:.9g}" for v in t.translation + t.quaternion_xyzw))
    return lines


def _tf2(transforms: Dict[str, RobotTransform]) -> List[str]:
    lines = []
    for t in transforms.values():
        args = " ".join(
            f"--{name} {v:.9g}"
            for name, v in zip(
                ("x", "y", "z", "qx", "qy", "qz", "qw"), t.translation + t.quaternion_xyzw
            )
        )
        lines.append(
            f"ros2 run tf2_ros static_transform_publisher {args} "
            f"--frame-id {t.parent} --child-frame-id {t.child}"
        )
    return lines


def _yaml(transforms: Dict[str, RobotTransform], report: Dict[str, Any], unit: str) -> List[str]:
    scale = 1.0 if unit != "m" else metres_per_unit(report["length_unit"])
    lines = [f"length_unit: {unit or 'null'}"]
    for t in transforms.values():
        pose = report[t.name]
        lines.append(f"{t.name}:")
        lines.append(f"  parent_frame: {t.parent}")
        lines.append(f"  child_frame: {t.child}")
        lines.append(
            "  translation: {"
            + ", ".join(f"{a}: {_number(v)}" for a, v in zip("xyz", t.translation))
            + "}"
        )
        lines.append(
            "  rotation: {"
            + ", ".join(f"{a}: {_number(v)}" for a, v in zip("xyzw", t.quaternion_xyzw))
            + "}"
        )
        if t.inverted:  # the error bars are those of the solved transform
            lines.append(f"  error_bars_of: {t.child} <- {t.parent}")
        if pose.get("translation_std") is not None:
            std = [None if s is None else s * scale for s in pose["translation_std"]]
            lines.append("  translation_std: [" + ", ".join(map(_number, std)) + "]")
        if pose.get("rotation_std_deg") is not None:
            lines.append(
                "  rotation_std_deg: [" + ", ".join(map(_number, pose["rotation_std_deg"])) + "]"
            )
    return lines


def _urdf_joint(t: RobotTransform) -> List[str]:
    xyz = " ".join(f"{v:.9g}" for v in t.translation)
    rpy = " ".join(f"{v:.9g}" for v in urdf_rpy(t.matrix[:3, :3]))
    return [
        f'<joint name="{t.parent}_to_{t.child}" type="fixed">',
        f'  <parent link="{t.parent}"/>',
        f'  <child link="{t.child}"/>',
        f'  <origin xyz="{xyz}" rpy="{rpy}"/>',
        "</joint>",
    ]


def _urdf(transforms: Dict[str, RobotTransform], model: Model) -> List[str]:
    lines = ["<!-- hybridreg: fixed joints of the robot, metres and radians -->"]
    for key in model.urdf_joints:
        lines += _urdf_joint(transforms[key])
    others = [key for key in transforms if key not in model.urdf_joints]
    for key in others:
        lines.append(f"<!-- {key} places the tracker in the cell, not on the robot; for a cell")
        lines.append("     description:")
        lines += ["     " + line for line in _urdf_joint(transforms[key])]
        lines.append("-->")
    return lines


def check_output(
    kind: str,
    length_unit: str,
    frames_text: Optional[str] = None,
    names: Optional[Mapping[str, str]] = None,
    model: Model = HYBRID,
) -> Optional[Dict[str, Tuple[str, str]]]:
    """``--frames`` parsed and checked, before solving; refuses an output that needs a
    length unit the input does not give (tf2 and urdf write metres)."""
    if kind in METRES_ONLY and not length_unit:
        metres_per_unit(length_unit, f" and --output-format {kind} writes metres")
    if frames_text is None:
        return None
    frames = parse_frames(frames_text, model)
    Z = np.eye(4) if model is HYBRID else None
    robot_transforms(np.eye(4), np.eye(4), Z, "", frames, names)  # names and directions
    return frames


def format_output(
    report: Dict[str, Any],
    kind: str,
    frames: Optional[Mapping[str, Tuple[str, str]]] = None,
    names: Optional[Mapping[str, str]] = None,
) -> str:
    """The solve report's X, Y, Z (two devices: X, Y) in ``kind`` (``OUTPUT_FORMATS``), in
    metres.

    ``frames`` and ``names`` as for :func:`robot_transforms`. tf2 and urdf
    refuse an input whose length unit is not known (``ValueError`` naming
    ``--length-unit``); tum and yaml then keep the input's unit and say so.
    """
    if kind not in OUTPUT_FORMATS:
        raise ValueError(f"output format must be one of {', '.join(OUTPUT_FORMATS)}, got {kind!r}")
    unit = report.get("length_unit") or ""
    check_output(kind, unit)
    X, Y = (np.array(report[key]["matrix"]) for key in "XY")
    Z = np.array(report["Z"]["matrix"]) if "Z" in report else None  # None: two devices
    transforms = robot_transforms(X, Y, Z, unit, frames, names)
    out_unit = "m" if unit else ""
    if kind == "tum":
        lines = _tum(transforms, out_unit or "the input's length unit (not declared)")
    elif kind == "tf2":
        lines = _tf2(transforms)
    elif kind == "yaml":
        lines = _yaml(transforms, report, out_unit)
    else:
        lines = _urdf(transforms, HAND_EYE if Z is None else HYBRID)
    return "\n".join(lines)
