"""Suggested measurements against random picks on weak starting data.

Weak start: 6 measurements with the parallel manipulator locked while the
serial robot tilts at most 12 deg, and 6 with the serial robot locked while
the parallel manipulator turns at most 4 deg and moves at most 10 mm. Pool:
200 unlocked candidates, serial tilts up to 75 deg, parallel rotations up to
20 deg and 50 mm of travel. Each trial measures the k suggested candidates
and k random ones from the same pool (tracker noise on A), solves PN on the
start plus each, and records the error of X's plus Z's rotation against
the truth. The figure is the median over trials, suggested / random.

    .venv/bin/python bench/planning.py [--trials 20] [-k 6] [--criteria rotation_xz ...]
"""

from __future__ import annotations

import argparse
import time
import warnings

import hybridreg
import numpy as np
from hybridreg.io.rotations import rotvec_to_matrix
from hybridreg.plan import CRITERIA

NOISE_DEG, NOISE_MM = 0.05, 0.2  # tracker noise on A, per axis
POOL = 200


def _rotations(rng, n, max_deg):
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    return rotvec_to_matrix(axis * np.radians(rng.uniform(0.0, max_deg, size=(n, 1))))


def _poses(R, t):
    T = np.zeros((len(R), 4, 4))
    T[:, :3, :3], T[:, :3, 3], T[:, 3, 3] = R, t, 1.0
    return T


def _serial(rng, home, n, tilt_deg):
    return _poses(
        home @ _rotations(rng, n, tilt_deg),
        rng.uniform(-300.0, 300.0, size=(n, 3)) + [0.0, 0.0, 500.0],
    )


def _parallel(rng, n, max_deg, travel_mm):
    half = travel_mm / 2.0
    return _poses(
        _rotations(rng, n, max_deg), rng.uniform(-half, half, size=(n, 3)) + [0.0, 0.0, 80.0]
    )


def _measure(rng, truth, B, C):
    """Tracker readings A = Y B Z C X^-1 with noise."""
    X, Y, Z = truth
    A = Y @ B @ Z @ C @ np.linalg.inv(X)
    A[:, :3, :3] = A[:, :3, :3] @ rotvec_to_matrix(
        rng.normal(scale=np.radians(NOISE_DEG), size=(len(A), 3))
    )
    A[:, :3, 3] += rng.normal(scale=NOISE_MM, size=(len(A), 3))
    return A


def _angle_deg(R1, R2):
    c = (np.trace(R1.T @ R2) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def trial(seed, k, criteria):
    rng = np.random.default_rng(seed)
    truth = (
        _poses(_rotations(rng, 1, 180.0), rng.uniform(-100, 100, (1, 3)))[0],
        _poses(_rotations(rng, 1, 180.0), rng.uniform(-2000, 2000, (1, 3)))[0],
        _poses(_rotations(rng, 1, 180.0), rng.uniform(-150, 150, (1, 3)))[0],
    )
    home = _rotations(rng, 1, 180.0)[0]
    # Weak start: C locked while B tilts <= 12 deg; B locked while C turns <= 4 deg, 10 mm.
    B = np.concatenate(
        [_serial(rng, home, 6, 12.0), np.repeat(_serial(rng, home, 1, 12.0), 6, axis=0)]
    )
    C = np.concatenate(
        [np.repeat(_parallel(rng, 1, 4.0, 10.0), 6, axis=0), _parallel(rng, 6, 4.0, 10.0)]
    )
    A = _measure(rng, truth, B, C)
    fixed = ["C"] * 6 + ["B"] * 6
    pool_B, pool_C = _serial(rng, home, POOL, 75.0), _parallel(rng, POOL, 20.0, 50.0)
    pool_A = _measure(rng, truth, pool_B, pool_C)  # what measuring each candidate would give

    def error(picks):
        picks = np.asarray(picks)
        reg = hybridreg.solve(
            np.concatenate([A, pool_A[picks]]),
            np.concatenate([B, pool_B[picks]]),
            np.concatenate([C, pool_C[picks]]),
            fixed=fixed + [""] * len(picks),
        )
        return _angle_deg(reg.X[:3, :3], truth[0][:3, :3]) + _angle_deg(
            reg.Z[:3, :3], truth[2][:3, :3]
        )

    out = {"random": error(rng.choice(POOL, size=k, replace=False))}
    for criterion in criteria:
        began = time.perf_counter()
        picks = hybridreg.suggest_measurements(
            A, B, C, pool_B, pool_C, fixed=fixed, k=k, criterion=criterion
        )
        out[criterion] = error(picks)
        out[f"{criterion}_time_s"] = time.perf_counter() - began
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("-k", type=int, default=6)
    parser.add_argument("--seed", type=int, default=0, help="seed of the first trial")
    parser.add_argument("--criteria", nargs="+", choices=CRITERIA, default=list(CRITERIA))
    args = parser.parse_args()
    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # weak starts warn about weak groups, by design
        for seed in range(args.seed, args.seed + args.trials):
            rows.append(trial(seed, args.k, args.criteria))
    random = np.median([r["random"] for r in rows])
    print(
        f"{args.trials} trials, k = {args.k}, pool {POOL}, tracker noise {NOISE_DEG} deg / "
        f"{NOISE_MM} mm; median X+Z rotation error (deg):"
    )
    print(f"  random picks          {random:.4f}")
    for criterion in args.criteria:
        median = np.median([r[criterion] for r in rows])
        wins = np.mean([r[criterion] < r["random"] for r in rows])
        seconds = np.median([r[f"{criterion}_time_s"] for r in rows])
        print(
            f"  suggested {criterion:<11} {median:.4f}  = {median / random:.2f}x random "
            f"(better than random in {100 * wins:.0f} % of trials; {seconds:.2f} s to plan)"
        )


if __name__ == "__main__":
    main()
