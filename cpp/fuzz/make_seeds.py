"""Write the seed corpus of the libFuzzer target: a few valid problems, in its byte layout.

    python cpp/fuzz/make_seeds.py OUT_DIR

The layout is ReadProblem's in cpp/fuzz/fuzz_solve.cpp: n (at most 12), flags, options (a
byte each), then the poses X, Y, Z and the locked A, B, C, then per measurement its lock and
the poses it does not share with its group, then ML's given noise (6 bytes) and a byte: the
scatter of the locked readings (its low 6 bits; 0 repeats the locked pose exactly) and ML's
loss (its top 2 bits; 0 the default). A pose is a kind
byte (3: a quaternion of 4 int16, x y z w over 32768, and a translation of 3 int16 in tenths)
or, kind 0, 16 raw doubles.
"""

import os
import struct
import sys

import numpy as np

LOCKS = {" ": 0, "A": 1, "B": 2, "C": 3}
# Bits of the flags byte besides 1 (consistent A) and 2 (unequal lengths); bits 5-6 pick the
# gauge rule.
FLAG_DETECT, FLAG_ML, FLAG_MULTISTART, FLAG_ESTIMATE_NOISE = 4, 8, 16, 128
# Bit of the options byte: RunPn (else RunDk).
OPTION_PN = 64


def pose(rng) -> bytes:
    q = rng.normal(size=4)
    q = np.round(q / np.linalg.norm(q) * 32767).astype(int)
    t = rng.integers(-5000, 5000, size=3)
    return struct.pack("<B4h3h", 3, *q, *t)


def raw_pose(rng) -> bytes:
    return struct.pack("<B16d", 0, *rng.normal(size=16))


def problem(
    rng,
    labels: str,
    consistent: bool = True,
    options: int = 0,
    raw: bool = False,
    flags: int = 0,
    scatter: int = 0,
) -> bytes:
    make = raw_pose if raw else pose
    out = struct.pack("<BBB", len(labels), int(consistent) | flags, options)
    out += b"".join(make(rng) for _ in range(6))  # X, Y, Z, locked A, B, C
    for label in labels:
        out += struct.pack("<B", LOCKS[label])
        out += b"" if label == "B" else make(rng)
        out += b"" if label == "C" else make(rng)
        out += b"" if consistent or label == "A" else make(rng)
    return out + bytes([6, 8] * 3 + [scatter])  # ML's given noise: 0.094 deg, 0.5 per stream


def main(folder: str) -> None:
    rng = np.random.default_rng(0)
    seeds = {
        "dk_bc": problem(rng, "B" * 6 + "C" * 6),
        "pn_abc_huber": problem(rng, "A" * 3 + "B" * 4 + "C" * 5, options=OPTION_PN | 2 | 7 << 3),
        "pn_unlabelled_fixed": problem(rng, " " * 8, options=OPTION_PN | 1 | 7 << 3 | 128),
        "pn_inconsistent": problem(rng, "B" * 5 + "C" * 5, consistent=False, options=OPTION_PN),
        "raw": problem(rng, "BC" * 3, consistent=False, raw=True),
        "ml": problem(
            rng, "B" * 6 + "C" * 6, flags=FLAG_ML | FLAG_ESTIMATE_NOISE, options=OPTION_PN | 3 << 3
        ),
        "ml_scatter": problem(
            rng,
            "B" * 6 + "C" * 6,
            flags=FLAG_ML | FLAG_ESTIMATE_NOISE,
            options=OPTION_PN | 3 << 3,
            scatter=20,
        ),
        "ml_detected": problem(
            rng, "B" * 6 + "C" * 6, flags=FLAG_DETECT | FLAG_ML, options=OPTION_PN
        ),
        "multistart_prior_x": problem(
            rng, "B" * 6 + "C" * 6, flags=FLAG_MULTISTART | 2 << 5, options=OPTION_PN
        ),
    }
    os.makedirs(folder, exist_ok=True)
    for name, data in seeds.items():
        with open(os.path.join(folder, name), "wb") as handle:
            handle.write(data)


if __name__ == "__main__":
    main(sys.argv[1])
