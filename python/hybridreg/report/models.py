"""The measurement models the report draws: the hybrid robot's ``A_i X = Y B_i Z C_i``
(``HYBRID``) and the hand-eye ``A_i X = Y B_i`` of two devices (``HAND_EYE``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Mapping, Tuple

LOCK_KINDS = ("C", "B", "A", "")
LOCK_NAMES = {
    "C": "parallel manipulator locked (C)",
    "B": "serial robot locked (B)",
    "A": "tool held still in the tracker (A)",
    "": "nothing locked",
}


@dataclass(frozen=True)
class ChainModel:
    """What the report draws and names for one measurement model.

    Each side of the chain is walked from the tracker: the robot side from
    ``Y``, the tracker side from the identity, each step right-multiplied by a
    factor (a stream, read per measurement, or an unknown), reaching a frame
    drawn with an origin symbol. The last frames of both sides must coincide.
    """

    equation: str
    unknowns: Tuple[Tuple[str, str, str], ...]  # (name, source frame, target frame)
    streams: Tuple[Tuple[str, str], ...]  # (name, what its readings are)
    robot_side: Tuple[Tuple[str, str, str], ...]  # (factor, frame reached, origin symbol)
    tracker_side: Tuple[Tuple[str, str, str], ...]
    base: str  # Y's source frame
    groups: Mapping[str, str]  # lock label -> its name in legends
    motion_advice: str

    def formula(self, side: str, step: int) -> str:
        """'Y B_i Z' for the robot side's second frame, 'A_i X' for the tracker's."""
        steps = self.robot_side if side == "robot" else self.tracker_side
        factors = [f + "_i" if f in "ABC" else f for f, _, _ in steps[: step + 1]]
        return " ".join((["Y"] if side == "robot" else []) + factors)

    def frames(self) -> Dict[str, Tuple[str, str]]:
        """Frame name -> (its formula, its origin symbol), robot side first."""
        return {
            name: (self.formula(side, k), symbol)
            for side, steps in (("robot", self.robot_side), ("tracker", self.tracker_side))
            for k, (_, name, symbol) in enumerate(steps)
        }

    @property
    def meeting_frame(self) -> str:
        return self.robot_side[-1][1]


HYBRID = ChainModel(
    equation="A_i X = Y B_i Z C_i",
    unknowns=(
        ("X", "tool", "marker"),
        ("Y", "serial base", "tracker"),
        ("Z", "parallel base", "flange"),
    ),
    streams=(
        ("A", "marker in the tracker"),
        ("B", "serial flange in its base"),
        ("C", "tool in the parallel base"),
    ),
    robot_side=(
        ("B", "flange", "square"),
        ("Z", "parallel base", "diamond"),
        ("C", "tool", "circle"),
    ),
    tracker_side=(("A", "marker", "cross"), ("X", "tool (tracker side)", "circle-open")),
    base="serial base",
    groups=LOCK_NAMES,
    motion_advice="A lock group needs both moving streams to rotate about varied axes; the "
    "locked stream should barely move.",
)
# Two devices, hand-eye A_i X = Y B_i: one group, no Z and no C; the sides meet at the flange.
HAND_EYE = ChainModel(
    equation="A_i X = Y B_i",
    unknowns=(("X", "flange", "marker"), ("Y", "robot base", "tracker")),
    streams=(
        ("A", "marker in the tracker (target in the camera)"),
        ("B", "flange in the robot base"),
    ),
    robot_side=(("B", "flange", "square"),),
    tracker_side=(("A", "marker", "cross"), ("X", "flange (tracker side)", "square-open")),
    base="robot base",
    groups={"": "measurements"},
    motion_advice="The robot must rotate about at least two different axes between poses.",
)
