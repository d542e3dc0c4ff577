"""How often clean continuous logs get a finding, through ``hybridreg solve --strict``.

    .venv/bin/python bench/log_checks.py [--trials 10]

Logs from tests/stream_data.py (tracker 100 Hz, robots 50 Hz, +-2 ms jitter), three devices
and two (hand-eye), continuous motion of 10 and 30 s and stop-and-go (8 stations), tracker
noise from 0.02 deg / 0.1 mm to 0.2 deg / 1 mm, robots' clocks off by a random -150..+150 ms
(estimated by the default --time-offset auto). Clean data: every row should be 0 flagged.
The last rows smooth the tracker's noise over 0.3 s (a filtering tracker): its neighbouring
readings' errors are correlated, which the misfit test's noise figure does not allow for
(docs/robustness.md, "Real recordings"), so those count the known false alarm.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import pathlib
import sys
import tempfile
from collections import Counter

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "tests"))

import numpy as np  # noqa: E402
from hybridreg.cli import app as cli  # noqa: E402
from stream_data import make_continuous_logs, write_continuous  # noqa: E402

NOISES = ((0.02, 0.1), (0.05, 0.2), (0.2, 1.0))
SHAPES = (("continuous 10 s", dict(duration_s=10.0)), ("continuous 30 s", dict(duration_s=30.0)),
          ("stop-and-go, 8 stations", dict(stations=8)))  # fmt: skip


def solve(folder: pathlib.Path, logs) -> tuple:
    """Exit code and the findings' codes of one solve of the logs."""
    paths = write_continuous(folder, logs)
    argv = ["solve", "--tracker", paths["tracker"], "--serial", paths["serial"], "--strict"]
    if "parallel" in paths:
        argv += ["--parallel", paths["parallel"]]
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = cli.main([str(a) for a in argv])
    words = [
        w
        for w in ("misfit", "outliers", "undetermined", "clock", "multistart")
        if w in err.getvalue()
    ]
    return code, words


def row(label: str, trials: int, seed0: int, **settings) -> None:
    rng = np.random.default_rng(seed0)
    exits, words = Counter(), Counter()
    for trial in range(trials):
        offsets = tuple(rng.uniform(-0.15, 0.15, 2))
        logs = make_continuous_logs(seed0 + trial, offsets=offsets, **settings)
        with tempfile.TemporaryDirectory() as folder:
            code, found = solve(pathlib.Path(folder), logs)
        exits[code] += 1
        words.update(found)
    flagged = trials - exits[0]
    detail = ", ".join(f"{w} {k}" for w, k in sorted(words.items())) or "-"
    print(f"{label:62s} {flagged:3d} of {trials}   exits {dict(exits)}   words on stderr: {detail}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=10)
    args = parser.parse_args()
    print(f"{'clean logs':62s} flagged (exit != 0 under --strict)")
    seed = 7000
    for hand_eye in (False, True):
        for shape, settings in SHAPES:
            for deg, mm in NOISES:
                label = f"{'two' if hand_eye else 'three'} devices, {shape}, {deg} deg / {mm} mm"
                row(
                    label,
                    args.trials,
                    seed,
                    hand_eye=hand_eye,
                    noise_deg=deg,
                    noise_mm=mm,
                    **settings,
                )
                seed += 100
    for hand_eye in (False, True):
        label = f"{'two' if hand_eye else 'three'} devices, 30 s, 0.05 deg / 0.2 mm smoothed 0.3 s"
        row(label, args.trials, seed, hand_eye=hand_eye, noise_smoothing_s=0.3)
        seed += 100


if __name__ == "__main__":
    main()
