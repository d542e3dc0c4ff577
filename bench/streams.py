"""Cost of the continuous-log association on 10-minute logs at 100 Hz (60,000 readings each).

Simulated with tests/stream_data.py: the serial robot moving for the first
half while the parallel manipulator is locked, then the other way round; or
stop-and-go (200 stations of 2 s still, 1 s moving). Times, best of
``--repeats``, one process:

- read: the three TUM files (what loading cost before continuous logs);
- all + offsets: interpolation at every tracker reading with the clock
  offsets estimated (coarse correlation, then the fine 1-D minimisation);
- still: still segments found and averaged (no offsets, the default there);
each figure is the association alone, above read.

``--calibration N``: instead, N seeded 30 s logs (robot clocks +40 and -80 ms;
then N camera/robot logs at +40 ms) and the RMS over them of (estimated -
true offset) / stated standard deviation, which is 1 for calibrated error
bars.

    .venv/bin/python bench/streams.py [--repeats 3] [--seconds 600] [--calibration 12]
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import tempfile
import time
import warnings

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "tests"))

import numpy as np  # noqa: E402
from hybridreg.io.association import Stream, combine  # noqa: E402
from hybridreg.io.streams import read_stream  # noqa: E402
from stream_data import STREAMS, make_continuous_logs, write_continuous  # noqa: E402


def _best(repeats, run):
    times, out = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        out = run()
        times.append(time.perf_counter() - start)
    return min(times), out


def _calibration(seeds: int) -> None:
    for hand_eye, offsets in ((False, (0.04, -0.08)), (True, (0.04,))):
        z, ms = {}, {}
        for seed in range(seeds):
            logs = make_continuous_logs(seed, offsets=offsets, hand_eye=hand_eye)
            streams = {
                n: Stream(n, logs.times[n], logs.poses[n], np.zeros(logs.times[n].size, int))
                for n in logs.times
            }
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                data = combine(streams)
            for n, true in logs.offsets.items():
                error = data.time_offset[n] - true
                z.setdefault(n, []).append(error / data.time_offset_std[n])
                ms.setdefault(n, []).append(1e3 * error)
        kind = "camera and robot" if hand_eye else "three devices"
        rms = {
            n: (np.sqrt(np.mean(np.square(v))), np.sqrt(np.mean(np.square(ms[n]))))
            for n, v in z.items()
        }
        shown = ", ".join(f"{n} {r:.2f} (RMS error {e:.3f} ms)" for n, (r, e) in rms.items())
        print(f"{kind}: RMS of error / std over {seeds} logs: {shown}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=600.0)
    parser.add_argument("--calibration", type=int, default=0, metavar="N")
    args = parser.parse_args()
    if args.calibration:
        _calibration(args.calibration)
        return
    rates = (100.0, 100.0, 100.0)
    runs = {
        "continuous": make_continuous_logs(
            0, duration_s=args.seconds, rates_hz=rates, offsets=(0.04, -0.08)
        ),
        "stop-and-go": make_continuous_logs(
            0, rates_hz=rates, stations=int((args.seconds + 1.0) // 3.0)
        ),
    }
    with tempfile.TemporaryDirectory() as folder:
        for label, logs in runs.items():
            paths = write_continuous(pathlib.Path(folder), logs)
            read_s, streams = _best(
                args.repeats, lambda: {n: read_stream(paths[n], "tum") for n in STREAMS}
            )
            mode = "all" if label == "continuous" else "still"
            offset = "auto" if label == "continuous" else "none"
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                cost_s, data = _best(
                    args.repeats, lambda: combine(streams, segments=mode, time_offset=offset)
                )
            sizes = ", ".join(f"{n} {streams[n].times.size}" for n in STREAMS)
            offsets = ", ".join(
                f"{n} {'undetermined' if v is None else f'{1e3 * v:+.2f} ms'} "
                f"(true {1e3 * logs.offsets[n]:+.0f})"
                for n, v in data.time_offset.items()
            )
            print(f"{label}: readings {sizes}")
            print(f"  read the three files: {read_s:.3f} s")
            print(f"  association ({mode}, time_offset {offset}): {cost_s:.3f} s above read")
            print(f"  {len(data)} measurements; offsets {offsets}")


if __name__ == "__main__":
    main()
