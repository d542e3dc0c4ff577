"""Time and peak memory of the public solves at large n.

    .venv/bin/python bench/scale.py                       # n = 2e3 ... 2e5
    .venv/bin/python bench/scale.py --sizes 2000,1000000  # any sizes
    .venv/bin/python bench/scale.py --methods dk,pn-ml    # dk, dk-detect, pn, pn-paper, pn-ml

Methods: dk is solve_dk with the lock labels given, dk-detect without them (detected); pn,
pn-paper and pn-ml are solve_pn with weighting "auto", "paper" and "ml", named in the header.

Each (n, method) runs in a fresh process that loads the data from an NPZ file (made once per n
under --cache, noise 0.1 deg / 0.5 mm on A, B and C, half the measurements per lock group) and
then solves. "Peak above baseline" is the largest resident set during the solve minus the
resident set once the inputs are loaded, also given per measurement (the constants of
cpp/include/hybridreg/memory.hpp): the kernel's high-water mark (VmHWM) is reset through
/proc/self/clear_refs after loading, so it measures the solve alone. Times are wall-clock
seconds with the process' CPU seconds in brackets: on a shared machine the CPU time is what
the solve costs (one thread) and the wall time includes waiting for a core; the load average
at the start is printed first.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

DEFAULT_SIZES = (2_000, 20_000, 200_000)
# solve_pn's weighting per method name (given explicitly, so a change of solve_pn's default
# does not change what a row measures).
PN_WEIGHTING = {"pn": "auto", "pn-paper": "paper", "pn-ml": "ml"}
METHODS = ("dk", "dk-detect", "pn", "pn-paper", "pn-ml")


def _status_kib(field: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    raise RuntimeError(f"{field} not in /proc/self/status")


def _child(path: str, method: str) -> None:
    import hybridreg

    data = hybridreg.load(path)
    arrays = (
        np.ascontiguousarray(data.A),
        np.ascontiguousarray(data.B),
        np.ascontiguousarray(data.C),
    )
    baseline = _status_kib("VmRSS")
    Path("/proc/self/clear_refs").write_text("5")  # reset VmHWM to the current RSS
    start, cpu_start = time.perf_counter(), time.process_time()
    if method in ("dk", "dk-detect"):  # dk-detect: the lock groups detected from the data
        reg = hybridreg.solve_dk(*arrays, fixed=data.fixed if method == "dk" else None)
    elif PN_WEIGHTING[method] == "ml":
        reg = hybridreg.solve(*arrays, fixed=data.fixed)
    else:
        reg = hybridreg.solve_pn(*arrays, fixed=data.fixed, weighting=PN_WEIGHTING[method])
    seconds = time.perf_counter() - start
    cpu_seconds = time.process_time() - cpu_start
    peak = _status_kib("VmHWM")
    print(
        json.dumps(
            {
                "seconds": seconds,
                "cpu_seconds": cpu_seconds,
                "peak_above_baseline_mib": (peak - baseline) / 1024,
                "baseline_mib": baseline / 1024,
                "converged": bool(reg.converged),
            }
        )
    )


def make_data(n: int, cache: Path) -> Path:
    import hybridreg

    path = cache / f"scale_{n}.npz"
    if not path.exists():
        sim = hybridreg.simulate(
            n // 2, n - n // 2, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=n
        )
        hybridreg.save(path, sim.A, sim.B, sim.C, fixed=sim.fixed)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default=",".join(map(str, DEFAULT_SIZES)))
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--cache", default="build/scale-data")
    parser.add_argument("--child", nargs=2, metavar=("PATH", "METHOD"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _child(*args.child)
        return
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    sizes = [int(float(s)) for s in args.sizes.split(",")]
    methods = args.methods.split(",")
    names = [f"pn weighting={PN_WEIGHTING[m]}" if m in PN_WEIGHTING else m for m in methods]
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(
        "| n | input MiB | " + " | ".join(f"{m} s | {m} MiB above baseline" for m in names) + " |"
    )
    print("|---" * (2 + 2 * len(methods)) + "|")
    for n in sizes:
        path = make_data(n, cache)
        input_mib = 3 * n * 16 * 8 / 2**20
        cells = []
        for method in methods:
            out = subprocess.run(
                [sys.executable, __file__, "--child", str(path), method],
                capture_output=True,
                text=True,
                env=os.environ,
            )
            if out.returncode != 0:
                cells += ["failed: " + out.stderr.strip().splitlines()[-1], ""]
                continue
            result = json.loads(out.stdout.strip().splitlines()[-1])
            flag = "" if result["converged"] else " (not converged)"
            peak = result["peak_above_baseline_mib"]
            per_measurement = peak * 2**20 / n
            cells += [
                f"{result['seconds']:.2f} (CPU {result['cpu_seconds']:.2f}){flag}",
                f"{peak:.0f} ({per_measurement:.0f} B each)",
            ]
        print(f"| {n} | {input_mib:.1f} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
