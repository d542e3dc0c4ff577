"""Cost of the continuous-log association on 10-minute logs at 100 Hz (60,000 readings each).

Simulated with tests/stream_data.py: the serial robot moving for the first
half while the parallel manipulator is locked, then the other way round; or
stop-and-go (200 stations of 2 s still, 1 s moving). Times, best of
``--repeats``, one process:

- read: the three TUM files (what loading cost before continuous logs);
- all + offsets: interpolation at every tracker reading with the clock
  offsets estimated (coarse correlation, then the fine 1-D minimisation);
- still: still segments found and averaged (no offsets, the default there);
- readings' cost is that of ``combine`` minus nothing: each figure is the
  association alone, above read.

    .venv/bin/python bench/streams.py [--repeats 3] [--seconds 600]
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import tempfile
import time
import warnings

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "tests"))

from hybridreg.association import combine  # noqa: E402
from hybridreg.streams import read_stream  # noqa: E402
from stream_data import STREAMS, make_continuous_logs, write_continuous  # noqa: E402


def _best(repeats, run):
    times, out = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        out = run()
        times.append(time.perf_counter() - start)
    return min(times), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=600.0)
    args = parser.parse_args()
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
