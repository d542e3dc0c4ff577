"""The hand-eye verdict on clean data and on faults (hybridreg.solve_hand_eye, A X = Y B).

    .venv/bin/python bench/hand_eye_checks.py [--trials 25]

Clean simulated hand-eye data (tests/hand_eye_data.py): 5, 10, 20 and 40 poses;
absolute noise 0.02 deg / 0.1 mm, 0.1 deg / 0.5 mm or 0.5 deg / 2 mm on both
streams. Per setting: the share of data sets with an unusable finding
(--strict exits 3: a false alarm), and for each fault the share flagged
unusable and the share whose diagnosis names the right stream and fault.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings

import hybridreg

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))
from hand_eye_data import FAULTS, hand_eye_data, with_fault  # noqa: E402

NOISES = {"0.02deg/0.1mm": (0.02, 0.1), "0.1deg/0.5mm": (0.1, 0.5), "0.5deg/2mm": (0.5, 2.0)}
SIZES = (5, 10, 20, 40)
KINDS = {"inverted": "inverted", "xyzw": "quaternion_order", "metres": "length_unit"}


def named(fault: str, suspect) -> bool:
    """The diagnosis names the fault and the stream, first or as the other stream's same
    fault (two streams alone cannot tell which one is in the other unit or inverted)."""
    if suspect is None:
        return False
    if fault == "paired +1":
        return suspect.fault == "pairing"
    stream, kind = fault.split()
    streams = {suspect.stream, suspect.or_instead.split(" ")[-1].split("=")[0]}
    return suspect.fault == KINDS[kind] and stream in streams


def solve(A, B):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return hybridreg.solve_hand_eye(A, B)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=25)
    args = parser.parse_args()
    print(f"{args.trials} data sets per setting: how many got an unusable finding (flagged) and")
    print("how many of those a diagnosis that names the right stream and fault (named)")
    header = f"{'noise':>14} {'n':>3} {'clean':>6} " + " ".join(f"{f:>13}" for f in FAULTS)
    print(header)
    totals = {"clean": 0, **{f: [0, 0] for f in FAULTS}}
    count = 0
    for label, (deg, mm) in NOISES.items():
        for n in SIZES:
            alarms = 0
            caught = {f: [0, 0] for f in FAULTS}
            for seed in range(args.trials):
                data = hand_eye_data(n, deg, mm, seed)
                alarms += not solve(data.A, data.B).verdict.usable
                for fault in FAULTS:
                    verdict = solve(*with_fault(data, fault)).verdict
                    suspect = verdict.diagnosis.suspect if verdict.diagnosis else None
                    caught[fault][0] += not verdict.usable
                    caught[fault][1] += (not verdict.usable) and named(fault, suspect)
            count += args.trials
            totals["clean"] += alarms
            cells = []
            for fault in FAULTS:
                flagged, right = caught[fault]
                totals[fault][0] += flagged
                totals[fault][1] += right
                cells.append(f"{flagged:>5}/{right:<3}".rjust(13))
            print(f"{label:>14} {n:>3} {alarms:>6} " + " ".join(cells))
    print(f"all {count}: false alarms {totals['clean']}; flagged/named per fault: ", end="")
    print(", ".join(f"{f} {totals[f][0]}/{totals[f][1]}" for f in FAULTS))


if __name__ == "__main__":
    main()
