"""Side-by-side timings on the same data: hybridreg (C++ core from Python), the NumPy/SciPy
reference (hybridreg.reference) and OpenCV's calibrateRobotWorldHandEye (LI, SHAH) on the
AX=YB sub-problem. Prints markdown tables of median times and ratios, and the machine.

    .venv/bin/python bench/compare.py                 # n = 20, 200, 2000, 20000
    .venv/bin/python bench/compare.py --sizes 20 200 --budget 0.5

Data: hybridreg.simulate(n/2, n/2, noise_percent=1, seed=1), the paper's protocol (1 % on A,
B and C). PN starts from the D-K answer (not timed in the PN rows). The AX=YB rows solve the
'C' group (n/2 measurements: A X_t = Y B). Times are medians over repetitions within a time
budget per cell; the machine may be shared, so read the ratios, which come from one run.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import sys
import time
import warnings

import numpy as np

import hybridreg
from hybridreg import _core, reference

try:
    import cv2
except ImportError:  # OpenCV is a test extra
    cv2 = None

# SciPy's PN (MINPACK + a differenced Hessian for the polish) takes seconds at n = 2000;
# at larger n it is run at most this many times, and skipped beyond SCIPY_PN_MAX_N.
SCIPY_PN_MAX_N = 2000
BATCH_PROBLEMS = 64


def machine() -> str:
    model = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (f"{model}, {os.cpu_count()} logical cores, {platform.system()} "
            f"{platform.release()}, Python {platform.python_version()}, "
            f"NumPy {np.__version__}" + (f", OpenCV {cv2.__version__}" if cv2 else ""))


def median_time(fn, budget: float, max_repeats: int = 1000, min_repeats: int = 3) -> float:
    """Median wall time of fn() in seconds, after one warm-up call."""
    fn()
    times = []
    started = time.perf_counter()
    while len(times) < max_repeats and (len(times) < min_repeats
                                         or time.perf_counter() - started < budget):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def opencv_call(A, B, method):
    """calibrateRobotWorldHandEye on A X = Y B (translations shaped (3, 1) for OpenCV 5)."""
    RA = [np.ascontiguousarray(T[:3, :3]) for T in A]
    tA = [np.ascontiguousarray(T[:3, 3:4]) for T in A]
    RB = [np.ascontiguousarray(T[:3, :3]) for T in B]
    tB = [np.ascontiguousarray(T[:3, 3:4]) for T in B]
    return lambda: cv2.calibrateRobotWorldHandEye(RA, tA, RB, tB, method=method)


def fmt(seconds) -> str:
    if seconds is None:
        return "-"
    if seconds < 1e-3:
        return f"{seconds * 1e6:.1f} us"
    if seconds < 1.0:
        return f"{seconds * 1e3:.2f} ms"
    return f"{seconds:.2f} s"


def ratio(a, b) -> str:
    return "-" if a is None or b is None else f"{a / b:.1f}x"


def run(sizes, budget):
    rows = {}  # name -> {n: seconds}

    def put(name, n, value):
        rows.setdefault(name, {})[n] = value

    memory = {}
    for n in sizes:
        sim = hybridreg.simulate(n // 2, n - n // 2, noise_percent=1.0, seed=1)
        A, B, C, fixed = sim.A, sim.B, sim.C, sim.fixed
        labels = "".join(fixed)
        group = fixed == "C"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            put("D-K: hybridreg.solve_dk", n,
                median_time(lambda: hybridreg.solve_dk(A, B, C, fixed=fixed), budget))
            put("D-K: _core.solve_dk (binding only)", n,
                median_time(lambda: _core.solve_dk(A, B, C, labels), budget))
            put("D-K: reference (NumPy)", n,
                median_time(lambda: reference.solve_dk(A, B, C, fixed), budget))
            dk = _core.solve_dk(A, B, C, labels)
            Xd, Yd, Zd = np.array(dk.X), np.array(dk.Y), np.array(dk.Z)

            Ag, Bg = A[group], B[group]
            put("AX=YB: hybridreg.solve_ax_yb", n,
                median_time(lambda: hybridreg.solve_ax_yb(Ag, Bg), budget))
            put("AX=YB: reference (NumPy)", n,
                median_time(lambda: reference.solve_ax_yb(Ag, Bg), budget))
            if cv2 is not None:
                put("AX=YB: OpenCV LI", n, median_time(
                    opencv_call(Ag, Bg, cv2.CALIB_ROBOT_WORLD_HAND_EYE_LI), budget))
                put("AX=YB: OpenCV SHAH", n, median_time(
                    opencv_call(Ag, Bg, cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH), budget))

            put("PN paper: _core.register_pn", n, median_time(
                lambda: _core.register_pn(A, B, C, Xd, Yd, Zd, weighting="fixed"), budget))
            put("PN auto: _core.register_pn", n, median_time(
                lambda: _core.register_pn(A, B, C, Xd, Yd, Zd), budget))
            put("PN auto: hybridreg.solve_pn (D-K start incl.)", n, median_time(
                lambda: hybridreg.solve_pn(A, B, C, fixed=fixed), budget, max_repeats=200))
            if n <= SCIPY_PN_MAX_N:
                put("PN paper: reference (SciPy)", n, median_time(
                    lambda: reference.solve_pn(A, B, C, Xd, Yd, Zd), budget,
                    max_repeats=1000 if n <= 200 else 1, min_repeats=1 if n > 200 else 3))
        memory[n] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        print(f"  n = {n} done", file=sys.stderr)
    return rows, memory


def batch_throughput(budget):
    """Problems per second of the C++ batch (n = 20, 1 % noise) on 1 thread and on all."""
    sims = [hybridreg.simulate(10, 10, noise_percent=1.0, seed=s) for s in range(BATCH_PROBLEMS)]
    A, B, C = (np.stack([getattr(s, k) for s in sims]) for k in "ABC")
    labels = ["".join(s.fixed) for s in sims]
    dk = _core.solve_dk_batch(A, B, C, labels)
    X0, Y0, Z0 = (np.stack([np.array(getattr(r, k)) for r in dk]) for k in "XYZ")
    out = {}
    for threads in (1, os.cpu_count() or 1):
        t_dk = median_time(lambda: _core.solve_dk_batch(A, B, C, labels, num_threads=threads),
                           budget)
        t_pn = median_time(lambda: _core.register_pn_batch(A, B, C, X0, Y0, Z0,
                                                           num_threads=threads), budget)
        out[threads] = (BATCH_PROBLEMS / t_dk, BATCH_PROBLEMS / t_pn)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[20, 200, 2000, 20000])
    parser.add_argument("--budget", type=float, default=1.0,
                        help="seconds of repetitions per cell (default 1)")
    args = parser.parse_args(argv)
    if any(n < 6 for n in args.sizes):
        parser.error("every size must be >= 6 (two lock groups of >= 3)")

    rows, memory = run(args.sizes, args.budget)
    sizes = args.sizes
    print(f"Machine: {machine()}\n")
    print("Median time per call (1 % noise, seed 1; AX=YB on the n/2 measurements of the "
          "'C' group):\n")
    print("| method | " + " | ".join(f"n = {n}" for n in sizes) + " |")
    print("|---|" + "---|" * len(sizes))
    for name, cells in rows.items():
        print(f"| {name} | " + " | ".join(fmt(cells.get(n)) for n in sizes) + " |")

    def row(name):
        return rows.get(name, {})

    print("\nRatios (how many times slower than hybridreg's C++ core, same run):\n")
    print("| ratio | " + " | ".join(f"n = {n}" for n in sizes) + " |")
    print("|---|" + "---|" * len(sizes))
    pairs = [
        ("D-K: NumPy reference / hybridreg", "D-K: reference (NumPy)",
         "D-K: _core.solve_dk (binding only)"),
        ("OpenCV LI (AX=YB, n/2) / hybridreg D-K (n)", "AX=YB: OpenCV LI",
         "D-K: _core.solve_dk (binding only)"),
        ("OpenCV SHAH (AX=YB, n/2) / hybridreg D-K (n)", "AX=YB: OpenCV SHAH",
         "D-K: _core.solve_dk (binding only)"),
        ("AX=YB: OpenCV LI / hybridreg", "AX=YB: OpenCV LI", "AX=YB: hybridreg.solve_ax_yb"),
        ("AX=YB: NumPy reference / hybridreg", "AX=YB: reference (NumPy)",
         "AX=YB: hybridreg.solve_ax_yb"),
        ("PN paper: SciPy reference / hybridreg", "PN paper: reference (SciPy)",
         "PN paper: _core.register_pn"),
        ("D-K: Python API / binding", "D-K: hybridreg.solve_dk",
         "D-K: _core.solve_dk (binding only)"),
    ]
    for label, num, den in pairs:
        print(f"| {label} | " + " | ".join(ratio(row(num).get(n), row(den).get(n))
                                           for n in sizes) + " |")
    print("\nScaling (time at n / time at the smallest n, against n / smallest n):\n")
    print("| method | " + " | ".join(f"n = {n}" for n in sizes) + " |")
    print("|---|" + "---|" * len(sizes))
    for name in ("D-K: _core.solve_dk (binding only)", "PN paper: _core.register_pn",
                 "PN auto: _core.register_pn"):
        base = row(name).get(sizes[0])
        print(f"| {name} | " + " | ".join(
            f"{row(name)[n] / base:.0f} ({n // sizes[0]})" if n in row(name) else "-"
            for n in sizes) + " |")
    print("\nPeak resident memory after each size (ru_maxrss, MiB): " +
          ", ".join(f"n = {n}: {memory[n] / 1024:.0f}" for n in sizes))
    if max(sizes) > SCIPY_PN_MAX_N:
        print(f"\nSciPy PN is skipped for n > {SCIPY_PN_MAX_N} (seconds to minutes per solve) "
              "and run once at n > 200.")

    throughput = batch_throughput(args.budget)
    (dk1, pn1), threads = throughput[1], max(throughput)
    dkN, pnN = throughput[threads]
    print(f"\nBatch of {BATCH_PROBLEMS} problems (n = 20), C++ threads, problems per second: "
          f"D-K {dk1:.0f} on 1 thread, {dkN:.0f} on {threads} ({dkN / dk1:.2f}x); "
          f"PN auto {pn1:.0f} on 1 thread, {pnN:.0f} on {threads} ({pnN / pn1:.2f}x).")
    return 0


if __name__ == "__main__":
    sys.exit(main())
