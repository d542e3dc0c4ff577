"""Seeded simulation of hybrid-robot registration data.

Frames (see README): A_i = tracker_from_marker, X = marker_from_tool,
Y = tracker_from_base, B_i = base_from_flange, Z = flange_from_platform,
C_i = platform_from_tool, so that A_i X = Y B_i Z C_i. Lengths in mm.

Two noise models:

- absolute (``noise_deg``, ``noise_mm``): a rotation vector with
  ``N(0, noise_deg^2)`` per axis composed on the right of each rotation, and
  ``N(0, noise_mm^2)`` added to each translation component;
- relative, the paper's Section 5 protocol (``noise_percent``): each rotation
  in angle-axis form ``(theta, k)``, ``theta += N(0, (p theta)^2)``,
  ``k_j += N(0, (p |k_j|)^2)`` for each axis component, ``k`` renormalised;
  ``t_j += N(0, (p |t_j|)^2)`` for each translation component, with
  ``p = noise_percent / 100``.

Noise never touches the ground truth X, Y, Z, and it is drawn after the
noise-free data: ``simulate(seed=s)`` gives the nominal values of
``simulate(seed=s, noise_percent=1)`` and of any other noise setting.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Tuple

import numpy as np

from hybridreg.io.rotations import matrix_to_angle_axis, rotation_angles_deg, rotvec_to_matrix

# Gross errors of the outlier injector (simulator units: degrees, mm): the
# reading of A is rotated by an angle uniform in OUTLIER_ROTATION_DEG about a
# random axis and displaced by a length uniform in OUTLIER_TRANSLATION_MM in a
# random direction.
OUTLIER_ROTATION_DEG = (10.0, 30.0)
OUTLIER_TRANSLATION_MM = (50.0, 200.0)
# Below this angle (radians) a rotation has no defined axis; relative noise,
# being proportional to the angle, leaves it as it is.
_SMALL_ANGLE = 1e-12
NOISE_ON = ("A", "ABC")
PARALLEL_KINDS = ("general", "translational")


def _empty_indices() -> np.ndarray:
    return np.zeros(0, dtype=np.intp)


@dataclass(frozen=True)
class Simulation:
    """Simulated measurements and the ground truth that generated them.

    Attributes
    ----------
    A, B, C : ndarray, shape (n, 4, 4)
        Measurements (marker -> tracker, flange -> serial base, tool ->
        parallel base), noisy when noise was asked for; lengths in mm.
    fixed : ndarray of str, shape (n,)
        'C', 'B' or 'A' per measurement: which transform was held constant.
    X, Y, Z : ndarray, shape (4, 4)
        The noise-free ground truth (tool -> marker, serial base -> tracker,
        parallel base -> flange).
    outliers : ndarray of int
        Sorted indices of the measurements whose A is a gross error.
    settings : dict
        How the data were made (counts, parallel kind, noise model and
        levels, outlier count, seed): what ``hybridreg.io.truth.save_truth`` writes.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    fixed: np.ndarray  # 'C', 'B' or 'A' per measurement
    X: np.ndarray
    Y: np.ndarray
    Z: np.ndarray
    outliers: np.ndarray = field(default_factory=_empty_indices)
    settings: Dict[str, Any] = field(default_factory=dict)


def _pose(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def _random_rotation(rng, n=None, max_deg=180.0):
    """Rotations about uniformly random axes with angles uniform in [0, max_deg]."""
    shape = (3,) if n is None else (n, 3)
    axis = rng.normal(size=shape)
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    angle = np.deg2rad(rng.uniform(0.0, max_deg, size=shape[:-1] + (1,)))
    return rotvec_to_matrix(axis * angle)


def _perturb(rng, T, rot_deg, trans):
    """Absolute Gaussian noise: rotation vector ~ N(0, rot_deg^2) per axis."""
    if rot_deg == 0.0 and trans == 0.0:
        return T
    n = T.shape[0]
    dR = rotvec_to_matrix(rng.normal(scale=np.deg2rad(rot_deg), size=(n, 3)))
    out = T.copy()
    out[:, :3, :3] = T[:, :3, :3] @ dR
    out[:, :3, 3] += rng.normal(scale=trans, size=(n, 3))
    return out


def relative_angle_axis_noise(rng, angle, axis, fraction):
    """The paper's rotation noise on angle-axis pairs, before renormalising.

    Returns ``angle + N(0, (fraction angle)^2)`` and ``axis_j + N(0,
    (fraction |axis_j|)^2)`` per component (the axis not yet renormalised).
    """
    angle = np.asarray(angle, dtype=float)
    axis = np.asarray(axis, dtype=float)
    noisy_angle = angle + rng.normal(size=angle.shape) * fraction * np.abs(angle)
    noisy_axis = axis + rng.normal(size=axis.shape) * fraction * np.abs(axis)
    return noisy_angle, noisy_axis


def perturb_relative(rng, T: np.ndarray, fraction: float) -> np.ndarray:
    """The paper's Section 5 noise on a stack of poses (std = fraction x nominal).

    Rotation: angle-axis form, ``N(0, (fraction theta)^2)`` on the angle and
    ``N(0, (fraction |k_j|)^2)`` on each axis component, axis renormalised.
    Translation: ``N(0, (fraction |t_j|)^2)`` on each component. Rotations
    below 1e-12 rad (no defined axis) keep their rotation.
    """
    if fraction == 0.0:
        return T
    out = T.copy()
    angle, axis = matrix_to_angle_axis(T[:, :3, :3])
    noisy_angle, noisy_axis = relative_angle_axis_noise(rng, angle, axis, fraction)
    translation_noise = rng.normal(size=(T.shape[0], 3)) * fraction * np.abs(T[:, :3, 3])
    rotate = angle >= _SMALL_ANGLE
    norm = np.linalg.norm(noisy_axis[rotate], axis=1, keepdims=True)
    unit = noisy_axis[rotate] / norm
    out[rotate, :3, :3] = rotvec_to_matrix(unit * noisy_angle[rotate, None])
    out[:, :3, 3] += translation_noise
    return out


def _gross_errors(rng, T: np.ndarray) -> np.ndarray:
    """Each pose rotated 10-30 deg about a random axis and moved 50-200 mm."""
    n = T.shape[0]
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    angle = np.deg2rad(rng.uniform(*OUTLIER_ROTATION_DEG, size=(n, 1)))
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    length = rng.uniform(*OUTLIER_TRANSLATION_MM, size=(n, 1))
    out = T.copy()
    out[:, :3, :3] = T[:, :3, :3] @ rotvec_to_matrix(axis * angle)
    out[:, :3, 3] += direction * length
    return out


def _check_noise(name: str, value) -> float:
    if (
        not isinstance(value, numbers.Real)
        or isinstance(value, bool)
        or not math.isfinite(float(value))
        or float(value) < 0.0
    ):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return float(value)


def _check_count(name: str, value) -> int:
    if not isinstance(value, numbers.Integral) or isinstance(value, bool) or int(value) < 0:
        raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
    return int(value)


def simulate(
    n_parallel_locked: int = 10,
    n_serial_locked: int = 10,
    n_tracker_locked: int = 0,
    *,
    parallel: str = "general",
    noise_deg: Optional[float] = None,
    noise_mm: Optional[float] = None,
    noise_percent: Optional[float] = None,
    noise_on: Optional[str] = None,
    outliers: int = 0,
    seed: Optional[int] = None,
) -> Simulation:
    """Simulate a hybrid robot seen by a tracker 1-2 m away.

    The first ``n_parallel_locked`` measurements hold the parallel manipulator
    still (``fixed == 'C'``) while the serial robot moves; the next
    ``n_serial_locked`` hold the serial robot (``fixed == 'B'``) while the
    parallel manipulator moves, either in 6 DOF (``parallel="general"``) or in
    translation only like the paper's triglide (``"translational"``). The last
    ``n_tracker_locked`` hold the tool still in the tracker (``fixed == 'A'``):
    the parallel manipulator moves and the serial robot compensates. Each
    locked reading gets its own noise, as repeated readings of a locked
    device would.

    Parameters
    ----------
    n_parallel_locked, n_serial_locked, n_tracker_locked : int
        Measurement counts of the three lock groups (the paper: 10, 10, 0).
    parallel : {"general", "translational"}
        Motion of the parallel manipulator.
    noise_deg, noise_mm : float, optional
        Absolute model: std of the rotation-vector noise per axis (degrees)
        and of the translation noise per component (mm).
    noise_percent : float, optional
        The paper's relative model (Section 5): std = ``noise_percent`` % of
        each nominal value (rotation angle, each axis component, each
        translation component). Not combinable with noise_deg / noise_mm.
    noise_on : {"A", "ABC"}, optional
        Which measurements are perturbed. Default: ``"A"`` for the absolute
        model (the tracker is the noisy device) and ``"ABC"`` for the relative
        model, as the paper adds its noise to "the nominal values" of every
        pose of the data set, not to the tracker's alone.
    outliers : int
        How many measurements of A (chosen at random) to replace by gross
        errors: rotated by 10-30 deg and moved by 50-200 mm
        (``OUTLIER_ROTATION_DEG``, ``OUTLIER_TRANSLATION_MM``).
    seed : int, optional
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    Simulation
        Measurements, lock labels, the noise-free ground truth, the outlier
        indices and the settings.
    """
    if parallel not in PARALLEL_KINDS:
        raise ValueError(f"parallel must be 'general' or 'translational', got {parallel!r}")
    if noise_on is not None and noise_on not in NOISE_ON:
        raise ValueError(f"noise_on must be 'A' or 'ABC', got {noise_on!r}")
    if noise_percent is not None and (noise_deg is not None or noise_mm is not None):
        message = (
            "noise_percent (the paper's relative model) cannot be combined with "
            f"noise_deg/noise_mm (the absolute model); got noise_percent={noise_percent!r}, "
            f"noise_deg={noise_deg!r}, noise_mm={noise_mm!r}"
        )
        raise ValueError(message)
    rot_deg = _check_noise("noise_deg", 0.0 if noise_deg is None else noise_deg)
    trans_mm = _check_noise("noise_mm", 0.0 if noise_mm is None else noise_mm)
    relative = noise_percent is not None
    fraction = _check_noise("noise_percent", noise_percent) / 100.0 if relative else 0.0
    if noise_on is None:
        noise_on = "ABC" if relative else "A"
    n_c = _check_count("n_parallel_locked", n_parallel_locked)
    n_b = _check_count("n_serial_locked", n_serial_locked)
    n_a = _check_count("n_tracker_locked", n_tracker_locked)
    n = n_c + n_b + n_a
    if n == 0:
        raise ValueError("simulate needs at least one measurement")
    n_out = _check_count("outliers", outliers)
    if n_out > n:
        raise ValueError(f"outliers must be at most the number of measurements ({n}), got {n_out}")

    rng = np.random.default_rng(seed)
    # Ground truth: tracker 1-2 m from the robot base, small tool and adapter.
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    Y = _pose(_random_rotation(rng), direction * rng.uniform(1000.0, 2000.0))
    X = _pose(_random_rotation(rng), rng.uniform(-100.0, 100.0, size=3))
    Z = _pose(_random_rotation(rng), rng.uniform(-150.0, 150.0, size=3))

    # Serial flange: rotations up to 75 degrees about varied axes around a
    # home orientation, positions in a 600 mm workspace.
    home = _random_rotation(rng)
    B = _pose(
        home @ _random_rotation(rng, n, 75.0),
        rng.uniform(-300.0, 300.0, size=(n, 3)) + [0.0, 0.0, 500.0],
    )
    # Parallel platform: +-40 mm, rotations up to 25 degrees when general.
    if parallel == "general":
        RC = _random_rotation(rng, n, 25.0)
    else:
        RC = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    C = _pose(RC, rng.uniform(-40.0, 40.0, size=(n, 3)) + [0.0, 0.0, 80.0])
    C[:n_c] = C[0]  # parallel manipulator locked
    if n_b:
        B[n_c : n_c + n_b] = B[n_c]  # serial robot locked
    fixed = np.array(["C"] * n_c + ["B"] * n_b + ["A"] * n_a)

    A = Y @ B @ Z @ C @ np.linalg.inv(X)
    if n_a:  # tool held still in the tracker: B = Y^-1 A0 X C^-1 Z^-1
        A[n_c + n_b :] = A[n_c + n_b]
        locked = slice(n_c + n_b, n)
        B[locked] = np.linalg.inv(Y) @ A[locked] @ X @ np.linalg.inv(C[locked]) @ np.linalg.inv(Z)

    if relative:
        A = perturb_relative(rng, A, fraction)
        if noise_on == "ABC":
            B = perturb_relative(rng, B, fraction)
            C = perturb_relative(rng, C, fraction)
    else:
        A = _perturb(rng, A, rot_deg, trans_mm)
        if noise_on == "ABC":
            B = _perturb(rng, B, rot_deg, trans_mm)
            C = _perturb(rng, C, rot_deg, trans_mm)

    outlier_idx = _empty_indices()
    if n_out:
        outlier_idx = np.sort(rng.choice(n, size=n_out, replace=False)).astype(np.intp)
        A[outlier_idx] = _gross_errors(rng, A[outlier_idx])

    if relative:
        noise = {"model": "relative", "percent": fraction * 100.0, "on": noise_on}
    elif rot_deg or trans_mm:
        noise = {"model": "absolute", "deg": rot_deg, "mm": trans_mm, "on": noise_on}
    else:
        noise = {"model": "none"}
    settings = {
        "n_parallel_locked": n_c,
        "n_serial_locked": n_b,
        "n_tracker_locked": n_a,
        "parallel": parallel,
        "noise": noise,
        "outliers": n_out,
        "seed": seed,
        "length_unit": "mm",
    }
    return Simulation(A, B, C, fixed, X, Y, Z, outliers=outlier_idx, settings=settings)


def ground_truth_errors(
    X, Y, Z, X_true, Y_true, Z_true, translational: bool = False
) -> Dict[str, Tuple[float, float]]:
    """Rotation (deg) and translation (length unit) error of X, Y and Z; of X and Y only
    when ``Z`` and ``Z_true`` are None (two devices, hand-eye ``A X = Y B``).

    With a purely translational parallel manipulator ``X Trans(g)``,
    ``Z Trans(g)`` fit the data for any ``g``: the ``g`` that maps X's
    translation onto the truth is applied to X and Z first, so the
    translation errors measure only what the data determine.
    """
    if (Z is None) != (Z_true is None):
        raise ValueError("Z and Z_true: give both (three devices) or neither (two devices)")
    if translational and Z is None:
        raise ValueError("translational applies to three devices (Z and Z_true given)")
    X = np.asarray(X, dtype=float)
    if translational:
        Z = np.asarray(Z, dtype=float)
        g = X[:3, :3].T @ (X_true[:3, 3] - X[:3, 3])
        shift = np.eye(4)
        shift[:3, 3] = g
        X, Z = X @ shift, Z @ shift
    out = {}
    pairs = [("X", X, X_true), ("Y", Y, Y_true)] + ([("Z", Z, Z_true)] if Z is not None else [])
    for name, T, T0 in pairs:
        T, T0 = np.asarray(T, dtype=float), np.asarray(T0, dtype=float)
        rot = float(rotation_angles_deg(T0[:3, :3], T[:3, :3]))
        out[name] = (rot, float(np.linalg.norm(T[:3, 3] - T0[:3, 3])))
    return out
