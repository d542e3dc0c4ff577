"""The verdict and the error bars on data from a generator that is not hybridreg.simulate.

    .venv/bin/python bench/other_generator.py [--per-group 15] [--trials 40] [--fault-trials 10]

Its own geometry and units: a serial robot reaching 0.5 m, a tracker 1.5 m away, a
parallel manipulator that turns by up to 20, 5 or 2 deg about random axes (a hexapod's
tilts) or only translates; metres or millimetres; rotation noise about random axes and
isotropic translation noise on every reading of A, B and C (or A only). For each setting:
how many clean data sets get an unusable finding, which findings fire, and the largest of
the 18 |error| / standard deviation per set (median and worst; t_X and t_Z left out under
the tool gauge). Then each of A, B, C inverted, in the other quaternion order, with lengths
x1000, or with its translations' x and y swapped, solved by hybridreg.solve: flagged (an
unusable finding), harmless (within 0.5 deg of the truth anyway) or SILENT (a wrong answer,
no unusable finding).
"""

from __future__ import annotations

import argparse
import collections
import warnings

import hybridreg
import numpy as np
from hybridreg.diagnosis import invert, reorder_quaternions, scale_lengths
from hybridreg.uncertainty import tangent_error
from scipy.spatial.transform import Rotation


def pose(R, t):
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def turn(vector):
    return Rotation.from_rotvec(vector).as_matrix()


def noisy(T, rng, sd_rad, sd_len):
    return pose(T[:3, :3] @ turn(rng.normal(0, sd_rad, 3)), T[:3, 3] + rng.normal(0, sd_len, 3))


def data_set(rng, per_group, scale, c_tilt_deg, sd_deg, sd_len, noise_on="ABC"):
    X = pose(turn(rng.normal(0, 1, 3)), rng.normal(0, 0.05, 3) * scale)
    Y = pose(turn(rng.normal(0, 1, 3)), (np.array([1.5, 0.2, 0.3]) + rng.normal(0, 0.1, 3)) * scale)
    Z = pose(turn(rng.normal(0, 1, 3)), rng.normal(0, 0.05, 3) * scale)

    def serial():
        return pose(
            turn(rng.normal(0, 0.6, 3)), (np.array([0.5, 0, 0.4]) + rng.normal(0, 0.15, 3)) * scale
        )

    def parallel():
        tilt = np.radians(c_tilt_deg) * rng.uniform(-1, 1, 3)
        return pose(turn(tilt), (np.array([0, 0, 0.1]) + rng.normal(0, 0.03, 3)) * scale)

    C0, B0 = parallel(), serial()
    A, B, C, fixed = [], [], [], []
    sd_rad = np.radians(sd_deg)
    for i in range(2 * per_group):
        b, c, label = (serial(), C0, "C") if i < per_group else (B0, parallel(), "B")
        a = Y @ b @ Z @ c @ np.linalg.inv(X)
        A.append(noisy(a, rng, sd_rad, sd_len))
        B.append(noisy(b, rng, sd_rad, sd_len) if "B" in noise_on else b)
        C.append(noisy(c, rng, sd_rad, sd_len) if "C" in noise_on else c)
        fixed.append(label)
    return np.array(A), np.array(B), np.array(C), np.array(fixed), (X, Y, Z)


SETTINGS = {
    "m, C tilts 20 deg, 0.1 deg / 0.5 mm on ABC": dict(
        scale=1.0, c_tilt_deg=20, sd_deg=0.1, sd_len=5e-4
    ),
    "m, C tilts 5 deg, 0.05 deg / 0.2 mm on ABC": dict(
        scale=1.0, c_tilt_deg=5, sd_deg=0.05, sd_len=2e-4
    ),
    "m, C tilts 2 deg, 0.05 deg / 0.2 mm on ABC": dict(
        scale=1.0, c_tilt_deg=2, sd_deg=0.05, sd_len=2e-4
    ),
    "mm, C translates, 0.3 deg / 1 mm on ABC": dict(
        scale=1000.0, c_tilt_deg=0, sd_deg=0.3, sd_len=1.0
    ),
    "mm, C tilts 30 deg, 0.02 deg / 0.1 mm on A": dict(
        scale=1000.0, c_tilt_deg=30, sd_deg=0.02, sd_len=0.1, noise_on="A"
    ),
}


def swapped_xy(T):
    out = T.copy()
    out[:, [0, 1], 3] = T[:, [1, 0], 3]
    return out


FAULTS = {
    "inverted": invert,
    "xyzw": lambda T: reorder_quaternions(T, "xyzw"),
    "lengths x1000": lambda T: scale_lengths(T, 1000.0),
    "translation x, y swapped": swapped_xy,
}


def worst_z(reg, truth, gauge):
    error = np.concatenate(
        [tangent_error(est, true) for est, true in zip((reg.X, reg.Y, reg.Z), truth)]
    )
    sd = np.sqrt(np.diag(reg.covariance))
    used = np.isfinite(sd) & (sd > 0)
    if gauge:  # t_X and t_Z are set by the gauge rule, not by the data
        used[3:6] = used[15:18] = False
    return float(np.max(np.abs(error[used] / sd[used])))


def clean(args):
    print("| setting | unusable | findings (data sets) | worst z median | worst z max |")
    print("|---|---|---|---|---|")
    for name, setting in SETTINGS.items():
        rng = np.random.default_rng(7)
        codes, unusable, z = collections.Counter(), 0, []
        for _ in range(args.trials):
            A, B, C, fixed, truth = data_set(rng, args.per_group, **setting)
            reg = hybridreg.solve(A, B, C, fixed=fixed)
            codes.update(set(reg.verdict.codes))
            unusable += not reg.verdict.usable
            z.append(worst_z(reg, truth, setting["c_tilt_deg"] == 0))
        fired = ", ".join(f"{c} {n}" for c, n in sorted(codes.items())) or "-"
        print(
            f"| {name} | {unusable} of {args.trials} | {fired} | {np.median(z):.2f} "
            f"| {max(z):.1f} |"
        )


def faults(args):
    print("\n| setting | flagged | harmless | silent |")
    print("|---|---|---|---|")
    for name, setting in SETTINGS.items():
        rng = np.random.default_rng(11)
        outcome = collections.Counter()
        for _ in range(args.fault_trials):
            A, B, C, fixed, truth = data_set(rng, args.per_group, **setting)
            streams = {"A": A, "B": B, "C": C}
            for stream in "ABC":
                for fault, apply in FAULTS.items():
                    bad = {**streams, stream: apply(streams[stream])}
                    try:
                        reg = hybridreg.solve(bad["A"], bad["B"], bad["C"], fixed=fixed)
                    except ValueError:
                        outcome["flagged"] += 1
                        continue
                    if not reg.verdict.usable:
                        outcome["flagged"] += 1
                        continue
                    worst = max(
                        np.degrees(np.linalg.norm(tangent_error(est, true)[:3]))
                        for est, true in zip((reg.X, reg.Y, reg.Z), truth)
                    )
                    outcome["harmless" if worst < 0.5 else f"{stream} {fault}"] += 1
        silent = ", ".join(
            f"{k} {v}" for k, v in sorted(outcome.items()) if k not in ("flagged", "harmless")
        )
        print(f"| {name} | {outcome['flagged']} | {outcome['harmless']} | {silent or '-'} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-group", type=int, default=15)
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--fault-trials", type=int, default=10)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    clean(args)
    faults(args)


if __name__ == "__main__":
    main()
