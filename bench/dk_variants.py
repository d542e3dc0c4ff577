"""Accuracy of the D-K variants on simulated data: which AX=YB method, and
whether Li's translations are kept (the paper) or re-solved (the default).

    .venv/bin/python bench/dk_variants.py [--trials 200] [--noise-deg 0.1 --noise-mm 0.5]

Prints the median ground-truth errors of X, Y, Z over the trials.
"""

from __future__ import annotations

import argparse

import hybridreg
import numpy as np

VARIANTS = [("li", "paper"), ("li", "resolve"), ("shah", "resolve"), ("auto", "resolve")]


def errors(reg, sim):
    out = []
    for got, true in ((reg.X, sim.X), (reg.Y, sim.Y), (reg.Z, sim.Z)):
        rel = got[:3, :3].T @ true[:3, :3]
        cos = np.clip((np.trace(rel) - 1.0) / 2.0, -1.0, 1.0)
        out += [np.degrees(np.arccos(cos)), np.linalg.norm(got[:3, 3] - true[:3, 3])]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--noise-deg", type=float, default=0.1)
    parser.add_argument("--noise-mm", type=float, default=0.5)
    args = parser.parse_args()
    for noise_on in ("A", "ABC"):
        table = {v: [] for v in VARIANTS}
        for seed in range(args.trials):
            sim = hybridreg.simulate(
                seed=seed, noise_deg=args.noise_deg, noise_mm=args.noise_mm, noise_on=noise_on
            )
            for method, translation in VARIANTS:
                reg = hybridreg.solve_dk(
                    sim.A, sim.B, sim.C, fixed=sim.fixed, method=method, translation=translation
                )
                table[(method, translation)].append(errors(reg, sim))
        print(
            f"\nnoise {args.noise_deg} deg / {args.noise_mm} mm on {noise_on}, "
            f"{args.trials} trials, median ground-truth errors"
        )
        print("| method | translation | X deg | X mm | Y deg | Y mm | Z deg | Z mm |")
        print("|---|---|---|---|---|---|---|---|")
        for (method, translation), rows in table.items():
            med = np.median(rows, axis=0)
            print(f"| {method} | {translation} | " + " | ".join(f"{v:.3f}" for v in med) + " |")


if __name__ == "__main__":
    main()
