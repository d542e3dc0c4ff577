"""Simulated hand-eye data A_i X = Y B_i with noise on both streams, and its faults.

The parallel-locked group of hybridreg.simulate: there A_i X = Y B_i Z C0, so
the hand-eye X is X C0^-1 Z^-1 with C0 the nominal locked reading (the same
seed without noise gives the nominal values). Lengths in mm.
"""

from __future__ import annotations

from typing import NamedTuple

import hybridreg
import numpy as np
from hybridreg.diagnosis import invert, reorder_quaternions, scale_lengths

FAULTS = ("A inverted", "B inverted", "A xyzw", "B xyzw", "A metres", "B metres", "paired +1")


class HandEye(NamedTuple):
    A: np.ndarray
    B: np.ndarray
    X: np.ndarray  # the truth
    Y: np.ndarray


def hand_eye_data(n: int, noise_deg: float, noise_mm: float, seed: int) -> HandEye:
    sim = hybridreg.simulate(
        n, 0, noise_deg=noise_deg, noise_mm=noise_mm, noise_on="ABC", seed=seed
    )
    nominal_c = hybridreg.simulate(n, 0, seed=seed).C[0]
    X = sim.X @ np.linalg.inv(nominal_c) @ np.linalg.inv(sim.Z)
    return HandEye(sim.A, sim.B, X, sim.Y)


def with_fault(data: HandEye, fault: str):
    """(A, B) with one fault: a stream inverted, its quaternions re-read in the other order,
    in metres, or B's readings paired with the next measurement's."""
    A, B = data.A, data.B
    if fault == "paired +1":
        return A[:-1], B[1:]
    stream, kind = fault.split()
    T = A if stream == "A" else B
    T = {
        "inverted": invert,
        "xyzw": lambda P: reorder_quaternions(P, "wxyz"),
        "metres": lambda P: scale_lengths(P, 0.001),
    }[kind](T)
    return (T, B) if stream == "A" else (A, T)
