"""The simulator's ground-truth file (JSON): X, Y, Z, the outliers and the settings."""

from __future__ import annotations

import os
from typing import Any, Dict, Optional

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


def load_truth(path, length_unit: str = "") -> Dict[str, Any]:
    """Read a ground-truth file: X, Y, Z as (4, 4) arrays, plus what else it holds.

    ``length_unit`` (the data's, when known): translations of a truth declared in another
    unit (``settings.length_unit``) are converted to it.
    """
    path = os.fspath(path)
    text = read_text(path)
    data = parse_json(path, text)
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a JSON object with keys X, Y, Z")
    for key in ("X", "Y", "Z"):
        if key not in data:
            raise ValueError(f"{path}: missing key {key!r}")
        try:
            pose = _core.check_poses(key, as_array(key, [data[key]]))[0]
        except ValueError as exc:
            raise ValueError(f"{path}: key {key!r}: {exc}") from None
        data[key] = pose
    settings = data.get("settings")
    if not isinstance(settings, dict):
        settings = {}
    declared = settings.get("length_unit")
    if length_unit and declared and declared != length_unit:
        check_length_unit(f"{path}: settings.length_unit", declared)
        scale = LENGTH_UNITS[declared] / LENGTH_UNITS[check_length_unit("length_unit", length_unit)]
        for key in ("X", "Y", "Z"):
            data[key] = data[key].copy()
            data[key][:3, 3] *= scale
        settings["length_unit"] = length_unit
    return data
