"""The paper's Section 5 study: seeded trials at each noise level, solved by each method."""

from __future__ import annotations

import sys
import time
import warnings
from collections import Counter
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from hybridreg import _core
from hybridreg.simulation import ground_truth_errors, simulate

NOISE_PERCENTS = (0.0, 0.5, 1.0, 2.0)
# Table I of the paper: average computation time (ms), MATLAB on a 3.2 GHz
# Core i5-650, 100 runs per noise level.
PAPER_TIME_MS = {"dk": (629.6, 720.0, 668.2, 698.5), "pn": (409.0, 5404.9, 15112.2, 24880.6)}
DEFAULT_TRIALS = 100
FAST_TRIALS = 4
N_PARALLEL_LOCKED = 10
N_SERIAL_LOCKED = 10
# Solutions compared: the truth, D-K, PN as in the paper, PN as hybridreg does it, and
# the lock-structure maximum-likelihood PN with the study's (relative) noise model.
SOLUTIONS = ("nominal", "dk", "pn_paper", "pn_auto", "pn_ml")
METHODS = SOLUTIONS[1:]
# Also timed: PN with the paper's cost from the paper's random multistart (the
# protocol behind its Table I); its minimum is compared with PN (paper)'s.
MULTISTART = "pn_multistart"
# Costs (eq. 10) of two solves agree when they differ by less than this
# fraction (plus MINIMUM_AGREEMENT_ABS for noise-free data at round-off).
MINIMUM_AGREEMENT = 1e-6
MINIMUM_AGREEMENT_ABS = 1e-12

LABELS = {
    "nominal": "Nominal",
    "dk": "D-K",
    "pn_paper": "PN (paper)",
    "pn_auto": "PN (auto)",
    "pn_ml": "ML",
    MULTISTART: "PN (paper), multistart",
}
# What the "Nominal" box is, printed under Figs. 4 and 5.


def frobenius_to_deg(r):
    """Rotation residual ||R_1 - R_2||_F as the angle between them, degrees.

    Odd and monotone over [-2 sqrt 2, 2 sqrt 2], so that a plot's degree axis
    (which maps the whole axis range, margins below 0 included) stays exact.
    """
    r = np.asarray(r, dtype=float)
    return _core.frobenius_to_deg(r.reshape(-1)).reshape(r.shape)


def deg_to_frobenius(deg):
    deg = np.asarray(deg, dtype=float)
    return _core.deg_to_frobenius(deg.reshape(-1)).reshape(deg.shape)


@dataclass
class Runs:
    """One solution (nominal or a method) at one noise level, over all trials."""

    times_s: List[float] = field(default_factory=list)
    rotation: List[np.ndarray] = field(default_factory=list)  # ||R||_F per measurement
    translation: List[np.ndarray] = field(default_factory=list)
    errors: List[np.ndarray] = field(default_factory=list)  # (3, 2): X, Y, Z x (deg, mm)
    iterations: List[int] = field(default_factory=list)
    costs: List[float] = field(default_factory=list)  # eq. (10) per trial
    not_converged: int = 0
    failures: List[str] = field(default_factory=list)
    warnings: Counter = field(default_factory=Counter)

    def pooled(self, name: str) -> np.ndarray:
        values = getattr(self, name)
        return np.concatenate(values) if values else np.zeros(0)


@dataclass
class Study:
    trials: int
    seed: int
    noise_percents: Tuple[float, ...]
    runs: Dict[Tuple[float, str], Runs]
    wall_time_s: float = 0.0

    def get(self, noise: float, solution: str) -> Runs:
        return self.runs[(noise, solution)]


class Progress:
    """A one-line progress bar on a terminal (stderr); silent otherwise."""

    def __init__(self, total: int, stream=None, enabled: Optional[bool] = None):
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = bool(isatty and isatty()) if enabled is None else enabled
        self.total = max(total, 1)
        self.done = 0
        self.began = time.perf_counter()

    def step(self, label: str) -> None:
        self.done += 1
        if not self.enabled:
            return
        width = 30
        filled = int(width * self.done / self.total)
        elapsed = time.perf_counter() - self.began
        eta = elapsed / self.done * (self.total - self.done)
        bar = "#" * filled + "-" * (width - filled)
        self.stream.write(
            f"\r  [{bar}] {self.done}/{self.total} {label:<12}{elapsed:4.0f} s, ~{eta:3.0f} s left "
        )
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\r" + " " * 79 + "\r")
            self.stream.flush()


def _solve(run: Runs, solver: Callable, errors_of: Callable) -> None:
    began = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            reg = solver()
        except ValueError as exc:
            run.failures.append(str(exc))
            return
    run.times_s.append(time.perf_counter() - began)
    for w in caught:
        run.warnings[w.category.__name__] += 1
    run.rotation.append(np.asarray(reg.rotation_residuals))
    run.translation.append(np.asarray(reg.translation_residuals))
    run.errors.append(errors_of(reg.X, reg.Y, reg.Z))
    run.iterations.append(int(reg.iterations))
    run.costs.append(float(reg.cost))
    if not reg.converged:
        run.not_converged += 1


def run_study(
    trials: int = DEFAULT_TRIALS,
    seed: int = 0,
    noise_percents: Sequence[float] = NOISE_PERCENTS,
    progress: Optional[Progress] = None,
) -> Study:
    """Run the study: ``trials`` seeded simulations per noise level.

    Trial ``t`` uses ``seed + t`` at every noise level, so the levels share
    their nominal data (the noise is drawn after it) and differ in noise only.
    """
    from hybridreg.dk import solve_dk
    from hybridreg.ml import solve
    from hybridreg.pn import solve_pn

    runs = {(p, s): Runs() for p in noise_percents for s in SOLUTIONS + (MULTISTART,)}
    began = time.perf_counter()
    for p in noise_percents:
        for t in range(trials):
            sim = simulate(
                N_PARALLEL_LOCKED, N_SERIAL_LOCKED, noise_percent=p, noise_on="ABC", seed=seed + t
            )

            def errors_of(X, Y, Z, sim=sim):
                e = ground_truth_errors(X, Y, Z, sim.X, sim.Y, sim.Z)
                return np.array([e["X"], e["Y"], e["Z"]])

            residuals = _core.compute_residuals(sim.A, sim.B, sim.C, sim.X, sim.Y, sim.Z)
            nominal = runs[(p, "nominal")]
            nominal.costs.append(residuals.cost)
            nominal.rotation.append(np.array(residuals.rotation))
            nominal.translation.append(np.array(residuals.translation))
            nominal.errors.append(np.zeros((3, 2)))
            args = (sim.A, sim.B, sim.C)
            _solve(runs[(p, "dk")], lambda: solve_dk(*args, fixed=sim.fixed), errors_of)
            _solve(
                runs[(p, "pn_paper")],
                lambda: solve_pn(*args, fixed=sim.fixed, weighting="paper", seed=seed + t),
                errors_of,
            )
            _solve(
                runs[(p, "pn_auto")],
                lambda: solve_pn(*args, fixed=sim.fixed, weighting="auto", seed=seed + t),
                errors_of,
            )
            _solve(
                runs[(p, "pn_ml")],
                lambda: solve(*args, fixed=sim.fixed, noise_model="relative", seed=seed + t),
                errors_of,
            )
            _solve(
                runs[(p, MULTISTART)],
                lambda: solve_pn(
                    *args, fixed=sim.fixed, init="multistart", weighting="paper", seed=seed + t
                ),
                errors_of,
            )
            if progress is not None:
                progress.step(f"noise {p:g} %")
    return Study(trials, seed, tuple(noise_percents), runs, time.perf_counter() - began)


# --- tables ---------------------------------------------------------------------
