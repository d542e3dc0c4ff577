"""Simulated per-device logs: timed tracker, serial and parallel readings in metres."""

from __future__ import annotations

from dataclasses import dataclass

import hybridreg
import numpy as np
from hybridreg.io import pose_to_translation_quaternion

MM_PER_M = 1000.0
MEASUREMENT_SPACING_S = 2.0
START_S = 1_700_000_000.0  # epoch-like stamps: float64 must keep their milliseconds


@dataclass
class Logs:
    """Three streams with the simulation's truth (lengths in metres)."""

    times: dict  # stream name -> (n,)
    poses: dict  # stream name -> (n, 4, 4)
    truth: dict  # "X", "Y", "Z" -> (4, 4)
    n_measurements: int
    n_extra_tracker: int


def _metres(T: np.ndarray) -> np.ndarray:
    out = np.array(T, dtype=float)
    out[..., :3, 3] /= MM_PER_M
    return out


def make_logs(
    seed: int = 0,
    jitter_s: float = 0.002,
    extra_tracker: int = 25,
    parallel: str = "general",
    **noise,
) -> Logs:
    """A lock-protocol run: measurements every 2 s, each stream's stamp jittered.

    The tracker also logs ``extra_tracker`` readings between measurements
    (while the robots move: random poses, nothing measured).
    """
    sim = hybridreg.simulate(10, 10, parallel=parallel, seed=seed, **noise)
    rng = np.random.default_rng(seed + 1000)
    n = len(sim.fixed)
    base = START_S + MEASUREMENT_SPACING_S * np.arange(n)
    times, poses = {}, {}
    for name, T in (("tracker", sim.A), ("serial", sim.B), ("parallel", sim.C)):
        times[name] = base + rng.uniform(-jitter_s, jitter_s, size=n)
        poses[name] = _metres(T)
    if extra_tracker:
        slots = rng.choice(n - 1, size=extra_tracker, replace=extra_tracker > n - 1)
        offsets = rng.uniform(0.2, 1.8, size=extra_tracker)
        extra_t = base[slots] + offsets
        extra = _metres(sim.A[rng.integers(0, n, size=extra_tracker)])
        extra[:, :3, 3] += rng.uniform(-0.2, 0.2, size=(extra_tracker, 3))
        order = np.argsort(np.r_[times["tracker"], extra_t])
        times["tracker"] = np.r_[times["tracker"], extra_t][order]
        poses["tracker"] = np.concatenate([poses["tracker"], extra])[order]
    truth = {k: _metres(getattr(sim, k)) for k in "XYZ"}
    return Logs(times, poses, truth, n, extra_tracker)


def tum_lines(times: np.ndarray, poses: np.ndarray) -> list:
    t, q = pose_to_translation_quaternion(poses)
    return [
        f"{s:.6f} " + " ".join(f"{v:.10f}" for v in (*p, *r[1:], r[0]))
        for s, p, r in zip(times, t, q)
    ]


def write_tum(folder, logs: Logs) -> dict:
    """tracker.txt, serial.txt, parallel.txt in TUM format; returns the paths."""
    paths = {}
    for name in ("tracker", "serial", "parallel"):
        path = folder / f"{name}.txt"
        path.write_text(
            "# timestamp tx ty tz qx qy qz qw\n"
            + "\n".join(tum_lines(logs.times[name], logs.poses[name]))
            + "\n"
        )
        paths[name] = path
    return paths


def log_options(paths: dict) -> list:
    """The command-line options that give the three logs of write_tum (or any such dict)."""
    return [
        "--tracker",
        paths["tracker"],
        "--serial",
        paths["serial"],
        "--parallel",
        paths["parallel"],
    ]
