"""Is PN's covariance calibrated? Monte-Carlo coverage of the 95 % ellipsoids.

Each trial simulates data with known noise (by default 0.1 deg / 0.5 mm on A,
B and C, or the paper's relative 0.5 %; a 6-DOF parallel manipulator, 10 + 10
measurements), solves PN (by default ``weighting="ml"``) and computes, for
each of X, Y and Z, the normalised estimation error squared
``NEES = e^T P^-1 e`` of the noise-free truth (e: tangent error, P: the 6x6
block of ``Registration.covariance``). For a calibrated covariance NEES is
chi-square(6): the truth is inside the 95 % ellipsoid (NEES <= 12.59) in
95 % of the trials. The coverage is printed with its 95 % Clopper-Pearson
interval. PN ml's covariance includes the uncertainty of its estimated noise;
PN auto's does not: its sigmas come from nu residual degrees of freedom, so
its NEES is closer to 6 F(6, nu), and the script prints that reference too.

With ``--parallel translational`` (the triglide, a tool gauge) the truth is
compared in the gauge the solver used: ``--gauge min_norm`` moves the truth
by the same rule, ``--gauge prior`` gives the solver the true t_Z.

    .venv/bin/python bench/covariance_check.py                     # 2000 trials, both models
    .venv/bin/python bench/covariance_check.py --trials 400 --noise-model relative
    .venv/bin/python bench/covariance_check.py --weighting auto --noise-on A
    .venv/bin/python bench/covariance_check.py --parallel translational --gauge prior
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from concurrent.futures import ThreadPoolExecutor

import hybridreg
import numpy as np
from hybridreg.uncertainty import nees
from scipy.stats import beta, chi2, f


def min_norm_truth(X: np.ndarray, Z: np.ndarray, C: np.ndarray, fixed):
    """The truth moved along the tool gauge by the minimum-norm rule."""
    from hybridreg import _core

    mean_c = np.eye(3)
    for kind, _, mean in _core._testing.detect_gauges(C, C, C, list(fixed)):
        if kind == "tool":
            mean_c = np.array(mean)
    u = X[:3, :3].T @ X[:3, 3]
    v = (Z[:3, :3] @ mean_c).T @ Z[:3, 3]
    s = -(u + v) / 2.0
    X, Z = X.copy(), Z.copy()
    X[:3, 3] += X[:3, :3] @ s
    Z[:3, 3] += Z[:3, :3] @ mean_c @ s
    return X, Z


def trial(seed: int, noise_model: str, args) -> dict:
    if noise_model == "relative":
        noise = {"noise_percent": args.noise_percent}
    else:
        noise = {"noise_deg": args.noise_deg, "noise_mm": args.noise_mm}
    sim = hybridreg.simulate(
        args.n_parallel_locked,
        args.n_serial_locked,
        parallel=args.parallel,
        noise_on=args.noise_on,
        seed=seed,
        **noise,
    )
    gauge = "min_norm"
    if args.gauge == "prior":
        gauge = ("t_Z", sim.Z[:3, 3])
    if args.weighting == "ml":
        reg = hybridreg.solve(
            sim.A, sim.B, sim.C, fixed=sim.fixed, gauge=gauge, noise_model=noise_model
        )
    else:
        reg = hybridreg.solve_pn(
            sim.A, sim.B, sim.C, fixed=sim.fixed, weighting=args.weighting, gauge=gauge
        )
    X_true, Z_true = sim.X, sim.Z
    if args.parallel == "translational" and args.gauge == "min_norm":
        X_true, Z_true = min_norm_truth(sim.X, sim.Z, sim.C, sim.fixed)
    # With the prior, t_Z has zero variance (it is the given value): nees()
    # leaves those directions out and says so in the dof.
    values = nees(reg.covariance, reg.X, reg.Y, reg.Z, X_true, sim.Y, Z_true)
    nu = min(reg.fit.residual_noise.redundancy)
    return {"nees": values, "nu": nu, "converged": reg.converged}


def clopper_pearson(inside: int, trials: int, level: float = 0.95):
    """Exact binomial interval of a coverage (fractions)."""
    tail = (1.0 - level) / 2.0
    low = beta.ppf(tail, inside, trials - inside + 1) if inside > 0 else 0.0
    high = beta.ppf(1.0 - tail, inside + 1, trials - inside) if inside < trials else 1.0
    return float(low), float(high)


def report(noise_model: str, args) -> None:
    began = time.perf_counter()
    with ThreadPoolExecutor(max_workers=args.threads) as pool:
        results = list(
            pool.map(lambda t: trial(args.seed + t, noise_model, args), range(args.trials))
        )
    elapsed = time.perf_counter() - began
    if noise_model == "relative":
        level = f"relative {args.noise_percent} %"
    else:
        level = f"absolute {args.noise_deg} deg / {args.noise_mm} mm"
    print(
        f"{args.trials} trials, noise {level} on {args.noise_on}, {args.parallel} parallel "
        f"manipulator, {args.n_parallel_locked}+{args.n_serial_locked} measurements, weighting "
        f"{args.weighting}, seeds {args.seed}..{args.seed + args.trials - 1} ({elapsed:.1f} s)"
    )
    nu = float(np.median([r["nu"] for r in results]))
    print("truth inside the chi-square 95 % ellipsoid (NEES <= chi2(dof).ppf(0.95)):")
    for name in "XYZ":
        values = np.array([r["nees"][name][0] for r in results])
        dof = np.array([r["nees"][name][1] for r in results])
        inside = int(np.sum(values <= chi2.ppf(0.95, dof)))
        low, high = clopper_pearson(inside, len(values))
        line = (
            f"  {name}: {100.0 * inside / len(values):5.1f} % (95 % interval "
            f"{100.0 * low:.1f}-{100.0 * high:.1f}), mean NEES {values.mean():.2f} "
            f"(dof {int(np.median(dof))})"
        )
        if args.weighting != "ml":
            reference = float(np.mean(f.cdf(chi2.ppf(0.95, dof) / dof, dof, nu)))
            line += (
                f"; expected with sigmas from nu = {nu:.0f} dof (NEES ~ dof F(dof, nu)): "
                f"{100.0 * reference:.1f} %"
            )
        print(line)
    print(f"converged: {sum(r['converged'] for r in results)} of {len(results)}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0, help="first seed (trial t uses seed + t)")
    parser.add_argument("--noise-deg", type=float, default=0.1)
    parser.add_argument("--noise-mm", type=float, default=0.5)
    parser.add_argument("--noise-percent", type=float, default=0.5, help="relative model")
    parser.add_argument("--noise-model", choices=("absolute", "relative", "both"), default="both")
    parser.add_argument("--noise-on", choices=("A", "ABC"), default="ABC")
    parser.add_argument("--parallel", choices=("general", "translational"), default="general")
    parser.add_argument("--gauge", choices=("min_norm", "prior"), default="min_norm")
    parser.add_argument(
        "--weighting", default="ml", help="ml, auto, paper, or W (w_rot with w_trans = 1)"
    )
    parser.add_argument("--n-parallel-locked", type=int, default=10)
    parser.add_argument("--n-serial-locked", type=int, default=10)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args(argv)
    if args.weighting not in ("ml", "auto", "paper"):
        args.weighting = float(args.weighting)

    # The triglide's GaugeWarning is expected; filtered once for all threads
    # (warnings.catch_warnings is not thread-safe).
    warnings.simplefilter("ignore", hybridreg.GaugeWarning)
    models = ("absolute", "relative") if args.noise_model == "both" else (args.noise_model,)
    for noise_model in models:
        report(noise_model, args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
