"""Hand-eye A X = Y B: the refined fit against the closed form, and its error bars' coverage.

    .venv/bin/python bench/hand_eye_accuracy.py [--trials 200]

Clean simulated hand-eye data (tests/hand_eye_data.py) with noise on both
streams, 10, 20 and 40 poses. Per setting: the median rotation (deg) and
translation (mm) errors of X and Y against the truth for the closed form
(hybridreg.solve_ax_yb, the fit's start) and the refined fit
(hybridreg.solve_hand_eye, the default), their ratio, and the share of data
sets where the truth lies inside the refined answer's 95 % ellipsoid
(NEES = e^T P^-1 e <= chi2(6).ppf(0.95) for X and for Y, e the tangent error),
with the share expected when the sigmas are estimated from nu = 3 n - 6
degrees of freedom (NEES ~ 6 F(6, nu)), as bench/covariance_check.py gives it.
Last, the median time of one solve at 20 poses, each of the two, in one run.

    .venv/bin/python bench/hand_eye_accuracy.py --oracle 200

compares the refined fit instead with an oracle: a generalised least-squares
fit (SciPy) that knows the true noise of each stream and whitens each pose's
residual by its covariance at the truth, with the rotation noise of A's
lever arm on the translation residual and its correlation with the rotation
residual, which the fit's two weights ignore.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

import hybridreg
import numpy as np
from hybridreg.uncertainty import tangent_error
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation
from scipy.stats import chi2, f

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))
from hand_eye_data import hand_eye_data  # noqa: E402

NOISES = {"0.1deg/0.5mm": (0.1, 0.5), "0.5deg/2mm": (0.5, 2.0), "0.02deg/2mm": (0.02, 2.0)}
SIZES = (10, 20, 40)
LIMIT = chi2.ppf(0.95, 6)


def errors(T, T_true):
    e = tangent_error(T, T_true)
    return np.degrees(np.linalg.norm(e[:3])), np.linalg.norm(e[3:])


def expected(n: int) -> float:
    return 100.0 * float(f.cdf(LIMIT / 6.0, 6, 3 * n - 6))


def trial(n, deg, mm, seed):
    data = hand_eye_data(n, deg, mm, seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        closed = hybridreg.solve_ax_yb(data.A, data.B)
        refined = hybridreg.solve_hand_eye(data.A, data.B)
    row = {}
    for k, key in enumerate("XY"):
        truth = getattr(data, key)
        row[f"closed {key}"] = errors(getattr(closed, key), truth)
        row[f"refined {key}"] = errors(getattr(refined, key), truth)
        e = tangent_error(getattr(refined, key), truth)
        block = refined.covariance[6 * k : 6 * k + 6, 6 * k : 6 * k + 6]
        row[f"nees {key}"] = float(e @ np.linalg.solve(block, e))
    row["converged"] = refined.converged
    return row


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _moved(T, step):
    out = T.copy()
    out[:3, :3] = T[:3, :3] @ Rotation.from_rotvec(step[:3]).as_matrix()
    out[:3, 3] += step[3:]
    return out


def oracle_fit(data, start, deg: float, mm: float):
    """X, Y of the generalised least-squares fit with the true noise (both streams: deg per
    axis composed on the right of each rotation, mm per translation component) from start.
    A's rotation noise d moves A X's translation by -R_A [t_X]x d and its rotation residual
    by R_X^T d; B's moves only the rotation residual."""
    sr = np.radians(deg)
    R_X, t_X = data.X[:3, :3], data.X[:3, 3]
    whiten = []
    for A in data.A:
        lever = -A[:3, :3] @ _skew(t_X)
        cov = np.zeros((6, 6))
        cov[:3, :3] = 2.0 * sr**2 * np.eye(3)
        cov[3:, 3:] = 2.0 * mm**2 * np.eye(3) + sr**2 * lever @ lever.T
        cov[:3, 3:] = sr**2 * R_X.T @ lever.T
        cov[3:, :3] = cov[:3, 3:].T
        whiten.append(np.linalg.inv(np.linalg.cholesky(cov)))

    def residuals(p):
        X, Y = _moved(start.X, p[:6]), _moved(start.Y, p[6:])
        lhs, rhs = data.A @ X, Y @ data.B
        rotation = Rotation.from_matrix(np.swapaxes(rhs[:, :3, :3], 1, 2) @ lhs[:, :3, :3])
        r = np.hstack([rotation.as_rotvec(), lhs[:, :3, 3] - rhs[:, :3, 3]])
        return np.einsum("nij,nj->ni", np.array(whiten), r).ravel()

    p = least_squares(residuals, np.zeros(12)).x
    return _moved(start.X, p[:6]), _moved(start.Y, p[6:])


def oracle_table(trials: int) -> None:
    print(f"{trials} data sets per setting; median error of the refined fit over the oracle's")
    print(f"{'noise':>13} {'n':>3} {'X rot':>6} {'X trans':>8} {'Y rot':>6} {'Y trans':>8}")
    for label, (deg, mm) in NOISES.items():
        for n in SIZES:
            rows = []
            for seed in range(trials):
                data = hand_eye_data(n, deg, mm, seed)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    refined = hybridreg.solve_hand_eye(data.A, data.B)
                best = oracle_fit(data, refined, deg, mm)
                rows.append(
                    [
                        *errors(refined.X, data.X),
                        *errors(refined.Y, data.Y),
                        *errors(best[0], data.X),
                        *errors(best[1], data.Y),
                    ]
                )
            m = np.median(rows, axis=0)
            ratio = m[:4] / m[4:]
            print(f"{label:>13} {n:>3} " + " ".join(f"{r:>6.2f}  " for r in ratio))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--oracle", type=int, default=0, metavar="TRIALS")
    args = parser.parse_args()
    if args.oracle:
        oracle_table(args.oracle)
        return
    print(f"{args.trials} data sets per setting; median errors deg / mm; refined/closed ratios")
    print(
        f"{'noise':>13} {'n':>3} {'closed X':>15} {'refined X':>15} {'ratio':>11} "
        f"{'closed Y':>15} {'refined Y':>15} {'ratio':>11} {'cover X':>8} {'cover Y':>8} "
        f"{'expected':>8}"
    )
    for label, (deg, mm) in NOISES.items():
        for n in SIZES:
            rows = [trial(n, deg, mm, seed) for seed in range(args.trials)]
            cells = []
            for key in "XY":
                closed = np.median([r[f"closed {key}"] for r in rows], axis=0)
                refined = np.median([r[f"refined {key}"] for r in rows], axis=0)
                ratio = refined / closed
                cells += [
                    f"{closed[0]:6.3f} / {closed[1]:6.3f}",
                    f"{refined[0]:6.3f} / {refined[1]:6.3f}",
                    f"{ratio[0]:4.2f} / {ratio[1]:4.2f}",
                ]
            cover = [100.0 * np.mean([r[f"nees {key}"] <= LIMIT for r in rows]) for key in "XY"]
            converged = sum(r["converged"] for r in rows)
            print(
                f"{label:>13} {n:>3} "
                + " ".join(f"{c:>15}" if i % 3 != 2 else f"{c:>11}" for i, c in enumerate(cells))
                + f" {cover[0]:7.1f}% {cover[1]:7.1f}% {expected(n):7.1f}%"
                + ("" if converged == len(rows) else f"  converged {converged}/{len(rows)}")
            )
    timing()


def median_time(solve, repeats: int = 200) -> float:
    times = []
    for _ in range(repeats):
        began = time.perf_counter()
        solve()
        times.append(time.perf_counter() - began)
    return float(np.median(times))


def timing() -> None:
    data = hand_eye_data(20, 0.1, 0.5, 0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        closed = median_time(lambda: hybridreg.solve_ax_yb(data.A, data.B))
        refined = median_time(lambda: hybridreg.solve_hand_eye(data.A, data.B))
    print(
        f"20 poses, median of 200: solve_ax_yb {1e6 * closed:.0f} us, solve_hand_eye "
        f"{1e6 * refined:.0f} us ({refined / closed:.1f}x)"
    )


if __name__ == "__main__":
    main()
