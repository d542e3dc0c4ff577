"""The ground-truth file (JSON): X, Y, Z (three devices) or X, Y (two devices, hand-eye),
the outliers and the settings."""

from __future__ import annotations

import os
from typing import Any, Dict, Optional, Sequence

from hybridreg import _core
from hybridreg._validate import as_array
from hybridreg.io.files import parse_json, read_text
from hybridreg.io.units import LENGTH_UNITS, check_length_unit
from hybridreg.io.writing import atomic_write, dumps_json


def truth_path(data_path: str) -> str:
    """Default ground-truth file next to a data file: data.csv -> data.truth.json."""
    root, _ = os.path.splitext(os.fspath(data_path))
    return root + ".truth.json"


def save_truth(path, simulation, data_path: Optional[str] = None) -> None:
    """Write a Simulation's ground truth X, Y, Z, outliers and settings (JSON)."""
    document = {
        "X": simulation.X.tolist(),
        "Y": simulation.Y.tolist(),
        "Z": simulation.Z.tolist(),
        "outliers": [int(i) for i in simulation.outliers],
        "settings": simulation.settings,
    }
    if data_path is not None:
        document["data"] = os.path.basename(os.fspath(data_path))
    text = dumps_json(document)
    atomic_write(os.fspath(path), lambda f: f.write(text))


THREE_DEVICES = ("X", "Y", "Z")
TWO_DEVICES = ("X", "Y")  # hand-eye A X = Y B: X flange -> marker, Y robot base -> tracker
_MODELS = {
    THREE_DEVICES: "three devices (A X = Y B Z C)",
    TWO_DEVICES: "two devices (hand-eye, A X = Y B)",
}


def load_truth(
    path, length_unit: str = "", unknowns: Sequence[str] = THREE_DEVICES
) -> Dict[str, Any]:
    """Read a ground-truth file: the ``unknowns`` as (4, 4) arrays, plus what else it holds.

    ``unknowns``: ``THREE_DEVICES`` (X, Y, Z) or ``TWO_DEVICES`` (X, Y; a Z is
    refused: the hand-eye X maps the flange, not the tool, to the marker).
    ``length_unit`` (the data's, when known): translations of a truth declared in another
    unit (``settings.length_unit``) are converted to it.
    """
    path = os.fspath(path)
    unknowns = tuple(unknowns)
    if unknowns not in _MODELS:
        raise ValueError(f"unknowns: expected ('X', 'Y', 'Z') or ('X', 'Y'), got {unknowns}")
    text = read_text(path)
    data = parse_json(path, text)
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a JSON object with keys {', '.join(unknowns)}")
    for key in THREE_DEVICES:
        if key in data:
            try:
                data[key] = _core.check_poses(key, as_array(key, [data[key]]))[0]
            except ValueError as exc:
                raise ValueError(f"{path}: key {key!r}: {exc}") from None
    holds = THREE_DEVICES if "Z" in data else TWO_DEVICES
    if holds != unknowns and set(holds) <= set(data):
        raise ValueError(
            f"{path}: a ground truth of {_MODELS[holds]} (keys {', '.join(holds)}), but the "
            f"data are of {_MODELS[unknowns]}, which need {', '.join(unknowns)}"
        )
    missing = [key for key in unknowns if key not in data]
    if missing:
        raise ValueError(f"{path}: missing key {missing[0]!r}")
    settings = data.get("settings")
    if not isinstance(settings, dict):
        settings = {}
    declared = settings.get("length_unit")
    if length_unit and declared and declared != length_unit:
        check_length_unit(f"{path}: settings.length_unit", declared)
        scale = LENGTH_UNITS[declared] / LENGTH_UNITS[check_length_unit("length_unit", length_unit)]
        for key in unknowns:
            data[key] = data[key].copy()
            data[key][:3, 3] *= scale
        settings["length_unit"] = length_unit
    return data
