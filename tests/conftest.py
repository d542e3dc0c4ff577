"""Shared helpers: ground-truth comparison by geodesic angle and distance."""

from __future__ import annotations

import numpy as np


def rotation_error_deg(T1: np.ndarray, T2: np.ndarray) -> float:
    """Geodesic angle between the rotation blocks, degrees (accurate near 0)."""
    rel = T1[:3, :3].T @ T2[:3, :3]
    axis = np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1]])
    return float(np.degrees(np.arctan2(np.linalg.norm(axis) / 2.0, (np.trace(rel) - 1.0) / 2.0)))


def translation_error(T1: np.ndarray, T2: np.ndarray) -> float:
    return float(np.linalg.norm(T1[:3, 3] - T2[:3, 3]))


def pose_errors(T1: np.ndarray, T2: np.ndarray) -> tuple:
    return rotation_error_deg(T1, T2), translation_error(T1, T2)


def remove_tool_gauge(X: np.ndarray, Z: np.ndarray, X_true: np.ndarray) -> tuple:
    """Undo the translational gauge X' = X Trans(g), Z' = Z Trans(g).

    With a purely translational parallel manipulator the data fix t_X and t_Z
    only up to a common shift g in the tool frame; the g that maps X onto
    X_true is applied to both.
    """
    g = X[:3, :3].T @ (X_true[:3, 3] - X[:3, 3])
    shift = np.eye(4)
    shift[:3, 3] = g
    return X @ shift, Z @ shift


def core_options(cls, **fields):
    """A core option struct with fields set; ``a__b`` sets the nested field a.b and an
    enum field takes its name."""
    options = cls()
    for name, value in fields.items():
        target, *path = name.split("__")
        owner = options
        while path:
            owner, target = getattr(owner, target), path.pop(0)
        current = getattr(owner, target)
        if isinstance(value, str) and hasattr(type(current), "__members__"):
            value = type(current).__members__[value]
        setattr(owner, target, value)
    return options


def run(capsys, *argv):
    """The command line in-process, main(argv): (exit code, stdout, stderr)."""
    from hybridreg.cli import app as cli

    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err
