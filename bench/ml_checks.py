"""The ML estimator against its targets, beside bench/efficiency.py's table.

    .venv/bin/python bench/ml_checks.py [--trials 100] [--seed 0] [--only NAME]

Each check simulates 10 + 10 measurements of a general parallel manipulator
and solves with solve_pn's defaults (``efficiency.solve_ml``), seeded:

- ``noise``: the estimated noise over the truth, per stream and part (median
  over trials), absolute 0.1 deg / 0.5 mm on A, B, C and relative 0.5 %;
- ``repeated``: noise on A only, so the locked readings of B and C repeat
  exactly; median errors of PN ml and PN auto;
- ``outliers``: 4 of the 20 A readings off by 10-45 deg and 20-200 mm (noise
  0.1 deg / 0.5 mm on A, B, C); median errors against the clean solve, and
  how often the flagged set is exactly the corrupted one;
- ``coverage``: how often the truth lies in the 95 % ellipsoid of X, Y and Z
  (chi-square(6) 12.59) of the ML covariance, both noise models;
- ``oracle-coverage``: the same for the oracle of bench/efficiency.py;
- ``speed``: median time of the public ``solve_pn``, default and ``"auto"``, at
  n = 20, 2000, 20000.
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys
import warnings

import hybridreg
import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import efficiency  # noqa: E402  (the sibling bench script)

ABSOLUTE = {"noise_deg": 0.1, "noise_mm": 0.5, "noise_on": "ABC"}
RELATIVE = {"noise_percent": 0.5}
CHI2_6_95 = 12.591587243743977
COLUMNS = "X rot [deg] | Z rot [deg] | X trans [mm] | Z trans [mm]"


def _row(values) -> str:
    return " | ".join(f"{v:.3f}" for v in values)


def check_noise(trials: int, seed: int) -> None:
    absolute, relative = [], []
    for trial in range(trials):
        sim = hybridreg.simulate(seed=seed + trial, **ABSOLUTE)
        result = efficiency.solve_ml(sim)
        noise = result.ml.noise
        absolute.append([[noise[s].rotation_deg / 0.1, noise[s].translation / 0.5] for s in "ABC"])
        sim = hybridreg.simulate(seed=seed + trial, **RELATIVE)
        result = efficiency.solve_ml(sim, "relative")
        relative.append([result.ml.noise[s].proportion / 0.005 for s in "ABC"])
    med_abs, med_rel = np.median(absolute, axis=0), np.median(relative, axis=0)
    print(f"\nnoise: estimate / truth, median over {trials} trials (target 0.8-1.25)")
    print("| stream | absolute rotation | absolute translation | relative proportion |")
    print("|---|---|---|---|")
    for s, name in enumerate("ABC"):
        print(f"| {name} | {med_abs[s, 0]:.3f} | {med_abs[s, 1]:.3f} | {med_rel[s]:.3f} |")


def check_repeated(trials: int, seed: int) -> None:
    ml, auto = [], []
    for trial in range(trials):
        sim = hybridreg.simulate(seed=seed + trial, noise_deg=0.1, noise_mm=0.5)
        result = efficiency.solve_ml(sim)
        ml.append(efficiency.errors(result.X, result.Z, sim))
        reg = hybridreg.solve_pn(sim.A, sim.B, sim.C, fixed=sim.fixed, weighting="auto")
        auto.append(efficiency.errors(reg.X, reg.Z, sim))
    print(f"\nrepeated locked readings (noise 0.1 deg / 0.5 mm on A only), {trials} trials")
    print(f"| estimator | {COLUMNS} |\n|---|---|---|---|---|")
    for name, rows in (("PN ml", ml), ("PN auto", auto)):
        print(f"| {name}, median | {_row(np.median(rows, axis=0))} |")
        print(f"| {name}, RMS | {_row(np.sqrt(np.mean(np.square(rows), axis=0)))} |")


def gross_errors(rng, A: np.ndarray, indices) -> np.ndarray:
    """Each chosen A rotated 10-45 deg about a random axis and moved 20-200 mm."""
    A = A.copy()
    for i in indices:
        axis = rng.normal(size=3)
        direction = rng.normal(size=3)
        angle = np.radians(rng.uniform(10.0, 45.0))
        A[i, :3, :3] = (
            A[i, :3, :3] @ Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle).as_matrix()
        )
        A[i, :3, 3] += direction / np.linalg.norm(direction) * rng.uniform(20.0, 200.0)
    return A


def check_outliers(trials: int, seed: int) -> None:
    clean, dirty, exact = [], [], 0
    for trial in range(trials):
        sim = hybridreg.simulate(seed=seed + trial, **ABSOLUTE)
        rng = np.random.default_rng(10_000 + seed + trial)
        bad = np.sort(rng.choice(len(sim.A), size=4, replace=False))
        corrupted = dataclasses.replace(sim, A=gross_errors(rng, sim.A, bad))
        result = efficiency.solve_ml(corrupted)
        clean_result = efficiency.solve_ml(sim)
        clean.append(efficiency.errors(clean_result.X, clean_result.Z, sim))
        dirty.append(efficiency.errors(result.X, result.Z, sim))
        exact += list(result.outliers) == list(bad)
    med_clean, med_dirty = np.median(clean, axis=0), np.median(dirty, axis=0)
    print(
        f"\noutliers: 4 of 20 A readings off by 10-45 deg and 20-200 mm, {trials} trials "
        f"(target: within 1.3x clean, flagged exactly in >= 90 %)"
    )
    print(f"| solve | {COLUMNS} |\n|---|---|---|---|---|")
    print(f"| clean | {_row(med_clean)} |")
    print(f"| 20 % outliers | {_row(med_dirty)} |")
    print(f"| ratio | {_row(med_dirty / med_clean)} |")
    print(f"flagged exactly: {exact}/{trials} = {100.0 * exact / trials:.0f} %")


def _tangent_error(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """e with truth = estimate (+) e, T (+) (phi, rho) = (R Exp(phi), t + rho)."""
    phi = Rotation.from_matrix(estimate[:3, :3].T @ truth[:3, :3]).as_rotvec()
    return np.r_[phi, truth[:3, 3] - estimate[:3, 3]]


def check_coverage(trials: int, seed: int) -> None:
    print(f"\ncoverage of the 95 % ellipsoids (target 93-97 %), {trials} trials")
    print("| noise | X | Y | Z |\n|---|---|---|---|")
    for label, kwargs, model in (
        ("absolute 0.1 deg / 0.5 mm", ABSOLUTE, "absolute"),
        ("relative 0.5 %", RELATIVE, "relative"),
    ):
        inside = []
        for trial in range(trials):
            sim = hybridreg.simulate(seed=seed + trial, **kwargs)
            result = efficiency.solve_ml(sim, model)
            row = []
            for k, (estimate, truth) in enumerate(
                ((result.X, sim.X), (result.Y, sim.Y), (result.Z, sim.Z))
            ):
                e = _tangent_error(estimate, truth)
                P = result.covariance[6 * k : 6 * k + 6, 6 * k : 6 * k + 6]
                row.append(e @ np.linalg.solve(P, e) <= CHI2_6_95)
            inside.append(row)
        cover = 100.0 * np.mean(inside, axis=0)
        print(f"| {label} | " + " | ".join(f"{c:.1f} %" for c in cover) + " |")


def check_oracle_coverage(trials: int, seed: int) -> None:
    """The same coverage for the oracle (true noise at the true poses), its covariance the
    inverse of J^T J of its whitened residuals at its solution: what first order can give."""
    inside = []
    for trial in range(trials):
        sim = hybridreg.simulate(seed=seed + trial, **ABSOLUTE)
        oracle = efficiency.Oracle(
            sim.A,
            sim.B,
            sim.C,
            sim.fixed,
            sim.X,
            sim.Y,
            sim.Z,
            *efficiency.true_readings(sim),
            efficiency.noise_models(sim.settings),
        )
        poses = oracle.solve(keep_groups=True)
        fit = least_squares(
            lambda d: oracle.residuals(
                [efficiency.oplus(T, d.reshape(-1, 6)[k]) for k, T in enumerate(poses)]
            ),
            np.zeros(6 * len(poses)),
            method="lm",
            max_nfev=1,
        )
        P = np.linalg.inv(fit.jac.T @ fit.jac)
        row = []
        for k, truth in enumerate((sim.X, sim.Y, sim.Z)):
            e = _tangent_error(poses[k], truth)
            row.append(e @ np.linalg.solve(P[6 * k : 6 * k + 6, 6 * k : 6 * k + 6], e) <= CHI2_6_95)
        inside.append(row)
    cover = 100.0 * np.mean(inside, axis=0)
    print(
        f"| oracle, absolute ({trials} trials) | " + " | ".join(f"{c:.1f} %" for c in cover) + " |"
    )


def check_speed(trials: int, seed: int) -> None:
    """Median wall time of the public solve_pn, default (ml) and weighting="auto", in one run,
    simulate(n/2, n/2, noise 0.1 deg / 0.5 mm on A only, the simulator's default)."""
    import time

    print("\nspeed of the public solve_pn, median ms (D-K start and error bars included)")
    print("| n | default (ml) | weighting auto |\n|---|---|---|")
    for half in (10, 1000, 10000):
        sim = hybridreg.simulate(half, half, noise_deg=0.1, noise_mm=0.5, seed=seed + 1)
        times = []
        for weighting in ("ml", "auto"):
            runs = []
            for _ in range(max(1, min(trials, 2000 // half))):
                began = time.perf_counter()
                if weighting == "ml":
                    hybridreg.solve(sim.A, sim.B, sim.C, fixed=sim.fixed)
                else:
                    hybridreg.solve_pn(sim.A, sim.B, sim.C, fixed=sim.fixed, weighting=weighting)
                runs.append(time.perf_counter() - began)
            times.append(1e3 * float(np.median(runs)))
        print(f"| {2 * half} | {times[0]:.2f} | {times[1]:.2f} |")


CHECKS = {
    "noise": check_noise,
    "repeated": check_repeated,
    "outliers": check_outliers,
    "coverage": check_coverage,
    "oracle-coverage": check_oracle_coverage,
    "speed": check_speed,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", choices=sorted(CHECKS))
    args = parser.parse_args()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, check in CHECKS.items():
            if args.only in (None, name):
                check(args.trials, args.seed)


if __name__ == "__main__":
    main()
