"""How often each check and finding fires on clean data, by size and noise (and on faults).

    .venv/bin/python bench/check_rates.py [--trials 20]

Clean simulated data (no fault): 5, 10, 20 and 40 measurements per lock group;
absolute noise 0.02 deg / 0.1 mm or 0.5 deg / 2 mm on every reading of A, B and C,
0.1 deg / 0.5 mm on A only, or the paper's relative 0.5 % or 1 % on A, B and C;
a general and a translation-only parallel manipulator; labelled. Each data set
is solved by the default solve_pn and by solve_dk. For each setting the table
gives the share of data sets where each finding code fired, the share where
--strict would exit 3 (an unusable finding), and the largest value of each
model-free statistic over the groups against its threshold. A last block
gives the smallest statistic on the faults the thresholds must catch.
"""

from __future__ import annotations

import argparse
import collections
import warnings

import hybridreg
import numpy as np
from hybridreg import _core
from hybridreg.diagnosis import invert, reorder_quaternions

NOISES = {
    "0.02deg/0.1mm ABC": dict(noise_deg=0.02, noise_mm=0.1, noise_on="ABC"),
    "0.5deg/2mm ABC": dict(noise_deg=0.5, noise_mm=2.0, noise_on="ABC"),
    "0.1deg/0.5mm A": dict(noise_deg=0.1, noise_mm=0.5),
    "0.5% ABC": dict(noise_percent=0.5),
    "1% ABC": dict(noise_percent=1.0),
}
SIZES = (5, 10, 20, 40)


def statistics(groups):
    """Largest fit ratio, angle mismatch, |log length ratio| over the groups."""
    fit = max((g.fit_noise_ratio for g in groups if np.isfinite(g.fit_noise_ratio)), default=0)
    mismatch = max((g.angle_mismatch for g in groups if np.isfinite(g.angle_mismatch)), default=0)
    length = max(
        (abs(np.log(abs(g.length_ratio))) for g in groups if np.isfinite(g.length_ratio)),
        default=0,
    )
    return fit, mismatch, length


def clean_rates(trials: int) -> None:
    print(
        "| parallel | per group | noise | solve | unusable | findings fired (share of data sets) "
        "| max fit ratio (<= 12) | max angle mismatch (<= 0.15) | max length ratio (0.5-2) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    seed = 0
    for parallel in ("general", "translational"):
        for size in SIZES:
            for noise_name, noise in NOISES.items():
                for solve in (hybridreg.solve, hybridreg.solve_dk):
                    codes = collections.Counter()
                    unusable = 0
                    stats = []
                    for trial in range(trials):
                        sim = hybridreg.simulate(
                            size, size, parallel=parallel, seed=10_000 + seed + trial, **noise
                        )
                        try:
                            reg = solve(sim.A, sim.B, sim.C, fixed=sim.fixed)
                        except ValueError:
                            codes["refused"] += 1
                            continue
                        verdict = reg.verdict
                        codes.update(set(verdict.codes))
                        unusable += not verdict.usable
                        stats.append(statistics(verdict.consistency))
                    seed += trials
                    fired = ", ".join(f"{c} {n / trials:.0%}" for c, n in sorted(codes.items()))
                    worst = np.max(np.array(stats), axis=0) if stats else (0, 0, 0)
                    print(
                        f"| {parallel} | {size} | {noise_name} | "
                        f"{'ml' if solve is hybridreg.solve else 'dk'} | "
                        f"{unusable / trials:.0%} | {fired or '-'} | {worst[0]:.3g} | "
                        f"{worst[1]:.3g} | {np.exp(worst[2]):.3g}x |"
                    )


def fault_minima(trials: int) -> None:
    faults = {
        "a stream inverted": lambda S, k: {**S, k: invert(S[k])},
        "a stream's quaternions xyzw": lambda S, k: {**S, k: reorder_quaternions(S[k], "xyzw")},
        "a stream in metres": lambda S, k: {**S, k: _scaled(S[k], 0.001)},
        "a stream's translation axes x, y swapped": lambda S, k: {**S, k: _swapped_xy(S[k])},
        "B paired off by one": lambda S, k: {"A": S["A"][:-1], "B": S["B"][1:], "C": S["C"][:-1]},
    }
    print("\nThe same statistics on faults (general parallel manipulator, all sizes and noises):")
    print(
        "| fault | smallest max fit ratio | smallest max angle mismatch | "
        "smallest max length ratio deviation | caught |"
    )
    print("|---|---|---|---|---|")
    for name, apply in faults.items():
        rows, caught, total = [], 0, 0
        for trial in range(trials):
            for size in SIZES:
                noise = list(NOISES.values())[trial % len(NOISES)]
                sim = hybridreg.simulate(size, size, seed=20_000 + 100 * trial + size, **noise)
                S = {"A": sim.A, "B": sim.B, "C": sim.C}
                for k in ("A", "B", "C") if "paired" not in name else ("B",):
                    bad = apply(S, k)
                    fixed = list(sim.fixed[: len(bad["A"])])
                    groups, _ = _core.check_consistency(bad["A"], bad["B"], bad["C"], fixed)
                    rows.append(statistics(groups))
                    caught += not all(
                        g.motions_agree and g.fit_agrees and g.lengths_agree for g in groups
                    )
                    total += 1
        least = np.min(np.array(rows), axis=0)
        print(
            f"| {name} | {least[0]:.3g} | {least[1]:.3g} | {np.exp(least[2]):.3g}x | "
            f"{caught} of {total} |"
        )


def _swapped_xy(T):
    out = T.copy()
    out[:, [0, 1], 3] = T[:, [1, 0], 3]
    return out


def _scaled(T, factor):
    out = T.copy()
    out[:, :3, 3] *= factor
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=20)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    clean_rates(args.trials)
    fault_minima(max(1, args.trials // 4))


if __name__ == "__main__":
    main()
