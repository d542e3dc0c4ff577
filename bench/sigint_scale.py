"""Ctrl-C into the command line at scale: SIGINT at several moments of a running
`hybridreg solve FILE --json out.json` on a 200,000-measurement NPZ file.

    .venv/bin/python bench/sigint_scale.py                      # SIGINT at 1, 3 and 6 s
    .venv/bin/python bench/sigint_scale.py --delays 0.5,2 --n 20000 --weighting auto

Each run starts the command in a fresh folder holding only the NPZ file, sends SIGINT after the
delay and checks that the process exits with status 130 within --within seconds and that the
folder holds nothing but the NPZ file afterwards (no --json file, no temporary file). It prints
one line per delay and exits 1 when any run fails. A run that finishes before its signal is
reported as such (the delay was too long for this machine), not as a pass. The data are
bench/scale.py's (noise 0.1 deg / 0.5 mm, half the measurements per lock group).
"""

from __future__ import annotations

import argparse
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from scale import make_data  # bench/scale.py: the same data, cached under --cache

HYBRIDREG = [sys.executable, "-m", "hybridreg"]


def _interrupt_once(data: Path, delay_s: float, within_s: float, extra: list) -> tuple:
    """(passed, description) of one run with SIGINT after delay_s."""
    with tempfile.TemporaryDirectory(prefix="hybridreg-sigint-") as folder:
        folder = Path(folder)
        shutil.copy(data, folder / data.name)
        command = HYBRIDREG + ["solve", data.name, "--json", "out.json"] + extra
        process = subprocess.Popen(
            command, cwd=folder, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        time.sleep(delay_s)
        if process.poll() is not None:
            return False, f"finished (status {process.returncode}) before the signal"
        sent = time.perf_counter()
        process.send_signal(signal.SIGINT)
        try:
            output, _ = process.communicate(timeout=within_s)
        except subprocess.TimeoutExpired:
            process.kill()
            process.communicate()
            return False, f"still running {within_s} s after SIGINT"
        seconds = time.perf_counter() - sent
        left = sorted(p.name for p in folder.iterdir() if p.name != data.name)
        last = output.strip().splitlines()[-1] if output.strip() else ""
        passed = process.returncode == 130 and not left
        return passed, (
            f"status {process.returncode} after {seconds:.2f} s, files left {left}, said {last!r}"
        )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200_000)
    parser.add_argument(
        "--delays", default="1,3,6", help="seconds after the start, comma-separated"
    )
    parser.add_argument("--within", type=float, default=2.0, help="seconds allowed to exit")
    parser.add_argument("--cache", default="build/scale-data")
    parser.add_argument("--weighting", help="hybridreg solve --method pn --weighting W")
    args = parser.parse_args()
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    data = make_data(args.n, cache)
    extra = ["--method", "pn", "--weighting", args.weighting] if args.weighting else []
    start = time.perf_counter()
    process = subprocess.run(HYBRIDREG + ["solve", str(data)] + extra, capture_output=True)
    print(
        f"n = {args.n}: the whole solve takes {time.perf_counter() - start:.1f} s "
        f"(status {process.returncode})"
    )
    failures = 0
    for delay in (float(d) for d in args.delays.split(",")):
        passed, description = _interrupt_once(data, delay, args.within, extra)
        failures += not passed
        print(f"SIGINT at {delay:g} s: {'ok' if passed else 'FAILED'}: {description}", flush=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
