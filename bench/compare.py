"""Side-by-side timings on the same data: hybridreg (C++ core from Python), the NumPy/SciPy
reference (tests/reference.py) and OpenCV's calibrateRobotWorldHandEye (LI, SHAH) on the
AX=YB sub-problem, and each public call against the core's own timing of the same calls.
Prints markdown tables of median times and ratios (with the targets), and the machine.

    .venv/bin/python bench/compare.py                 # n = 20, 200, 2000, 20000
    .venv/bin/python bench/compare.py --sizes 20 200 --budget 0.5

Data: hybridreg.simulate(n/2, n/2, noise_percent=1, seed=1), the paper's protocol (1 % on A,
B and C). The public PN rows include their D-K start; SciPy's PN starts from the D-K answer
(not timed). The ML default is also timed on absolute noise (0.1 deg / 0.5 mm on A, B and C,
the noise its default model assumes): on the paper's relative noise its outlier test flags
the largest motions at large n (the absolute model misfits them) and it re-solves. The AX=YB
rows solve the 'C' group (n/2 measurements: A X_t = Y B). Times are medians over
repetitions within a time budget per cell; the machine may be shared, so read the ratios,
which come from one run.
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

# One BLAS thread, set before NumPy loads it: every timed call is single-threaded, and
# OpenBLAS's workers keep spinning after each NumPy reference call. On this 2-core machine
# that slowed the calls timed after them: the core's n = 20 D-K took 28 us instead of 21 and
# the n = 20000 ML solve 1.25 s instead of 0.97 s (one run each way).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

# The NumPy reference lives next to the tests that check the core against it.
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))

import hybridreg  # noqa: E402
import numpy as np  # noqa: E402
import reference  # noqa: E402


def solve_with(A, B, C, fixed, weighting):
    """hybridreg.solve for "ml", else solve_pn with that weighting."""
    if weighting == "ml":
        return hybridreg.solve(A, B, C, fixed=fixed)
    return hybridreg.solve_pn(A, B, C, fixed=fixed, weighting=weighting)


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
    return (
        f"{model}, {os.cpu_count()} logical cores, {platform.system()} "
        f"{platform.release()}, Python {platform.python_version()}, "
        f"NumPy {np.__version__}" + (f", OpenCV {cv2.__version__}" if cv2 else "")
    )


def median_time(fn, budget: float, max_repeats: int = 1000, min_repeats: int = 3) -> float:
    """Median wall time of fn() in seconds, after one warm-up call."""
    return median_times(lambda: (fn(), 0.0)[1], budget, max_repeats, min_repeats)[0]


def median_times(fn, budget: float, max_repeats: int = 1000, min_repeats: int = 3):
    """Medians of the wall time of fn() and of the core time fn() returns, in seconds."""
    fn()
    walls, cores = [], []
    started = time.perf_counter()
    while len(walls) < max_repeats and (
        len(walls) < min_repeats or time.perf_counter() - started < budget
    ):
        t = time.perf_counter()
        core = fn()
        walls.append(time.perf_counter() - t)
        cores.append(core)
    return statistics.median(walls), statistics.median(cores)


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
    memory = {}  # n -> peak resident memory (KiB) before and after the PN rows

    def put(name, n, value):
        rows.setdefault(name, {})[n] = value

    def put_pair(name, n, times):
        put(f"{name}: hybridreg", n, times[0])
        put(f"{name}: core's own time", n, times[1])

    for n in sizes:
        sim = hybridreg.simulate(n // 2, n - n // 2, noise_percent=1.0, seed=1)
        A, B, C, fixed = sim.A, sim.B, sim.C, sim.fixed
        group = fixed == "C"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            put_pair(
                "D-K",
                n,
                median_times(lambda: hybridreg.solve_dk(A, B, C, fixed=fixed).solve_time_s, budget),
            )
            put(
                "D-K: reference (NumPy)",
                n,
                median_time(lambda: reference.solve_dk(A, B, C, fixed), budget),
            )
            dk = hybridreg.solve_dk(A, B, C, fixed=fixed)

            Ag, Bg = A[group], B[group]
            put(
                "AX=YB: hybridreg.solve_ax_yb",
                n,
                median_time(lambda: hybridreg.solve_ax_yb(Ag, Bg), budget),
            )
            put(
                "AX=YB: reference (NumPy)",
                n,
                median_time(lambda: reference.solve_ax_yb(Ag, Bg), budget),
            )
            if cv2 is not None:
                put(
                    "AX=YB: OpenCV LI",
                    n,
                    median_time(opencv_call(Ag, Bg, cv2.CALIB_ROBOT_WORLD_HAND_EYE_LI), budget),
                )
                put(
                    "AX=YB: OpenCV SHAH",
                    n,
                    median_time(opencv_call(Ag, Bg, cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH), budget),
                )

            before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
            repeats = 200 if n <= 2000 else 20
            for weighting, label in (
                ("paper", "PN paper"),
                ("auto", "PN auto + covariance"),
                ("ml", "PN default (ML) + covariance"),
            ):
                put_pair(
                    label,
                    n,
                    median_times(
                        lambda: solve_with(A, B, C, fixed, weighting).fit.core_time_s,
                        budget,
                        max_repeats=repeats,
                    ),
                )
            absolute = hybridreg.simulate(
                n // 2, n - n // 2, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=1
            )
            put_pair(
                ML_ABSOLUTE,
                n,
                median_times(
                    lambda: (
                        hybridreg.solve(
                            absolute.A, absolute.B, absolute.C, fixed=absolute.fixed
                        ).fit.core_time_s
                    ),
                    budget,
                    max_repeats=repeats,
                ),
            )
            memory[n] = (before, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
            if n <= SCIPY_PN_MAX_N:
                put(
                    "PN paper: reference (SciPy, from D-K)",
                    n,
                    median_time(
                        lambda: reference.solve_pn(A, B, C, dk.X, dk.Y, dk.Z),
                        budget,
                        max_repeats=1000 if n <= 200 else 1,
                        min_repeats=1 if n > 200 else 3,
                    ),
                )
        print(f"  n = {n} done", file=sys.stderr)
    return rows, memory


def batch_throughput(budget):
    """Problems per second of the public batch calls (n = 20, 1 % noise), 1 and all threads."""
    sims = [hybridreg.simulate(10, 10, noise_percent=1.0, seed=s) for s in range(BATCH_PROBLEMS)]
    A, B, C = (np.stack([getattr(s, k) for s in sims]) for k in "ABC")
    fixed = [s.fixed for s in sims]
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for threads in sorted({1, os.cpu_count() or 1}):
            t_dk = median_time(
                lambda: hybridreg.solve_dk_batch(A, B, C, fixed=fixed, num_threads=threads), budget
            )
            t_pn = median_time(
                lambda: hybridreg.solve_batch(A, B, C, fixed=fixed, num_threads=threads), budget
            )
            out[threads] = (BATCH_PROBLEMS / t_dk, BATCH_PROBLEMS / t_pn)
    return out


ML_ABSOLUTE = "PN default (ML) + covariance, absolute noise"

# (label, numerator row, denominator row, target, True when the ratio must reach the target)
RATIOS = [
    ("D-K: public call / core's own time", "D-K: hybridreg", "D-K: core's own time", 2.0, False),
    ("D-K: NumPy reference / public call", "D-K: reference (NumPy)", "D-K: hybridreg", 20.0, True),
    ("OpenCV LI (AX=YB, n/2) / public D-K (n)", "AX=YB: OpenCV LI", "D-K: hybridreg", 8.0, True),
    (
        "OpenCV SHAH (AX=YB, n/2) / public D-K (n)",
        "AX=YB: OpenCV SHAH",
        "D-K: hybridreg",
        None,
        True,
    ),
    (
        "AX=YB: NumPy reference / public call",
        "AX=YB: reference (NumPy)",
        "AX=YB: hybridreg.solve_ax_yb",
        None,
        True,
    ),
    (
        "PN paper: SciPy reference / public call",
        "PN paper: reference (SciPy, from D-K)",
        "PN paper: hybridreg",
        40.0,
        True,
    ),
    (
        "PN paper: public call / core's own time",
        "PN paper: hybridreg",
        "PN paper: core's own time",
        None,
        False,
    ),
    (
        "PN auto + covariance: public call / core's own time",
        "PN auto + covariance: hybridreg",
        "PN auto + covariance: core's own time",
        1.3,
        False,
    ),
    (
        "PN default (ML) + covariance: public call / core's own time",
        "PN default (ML) + covariance: hybridreg",
        "PN default (ML) + covariance: core's own time",
        1.3,
        False,
    ),
]
# Absolute targets at the largest size: (row, seconds).
LARGE_N = 20000
LARGE_TARGETS = [
    ("D-K: hybridreg", 0.025),
    ("PN paper: hybridreg", 0.6),
    ("PN default (ML) + covariance: hybridreg", 1.0),
    (f"{ML_ABSOLUTE}: hybridreg", 1.0),
]
# Absolute targets at n = 20 (seconds), the core's own D-K time at n = 20, and the batch's
# speed-up on all threads.
SMALL_N = 20
SMALL_TARGETS = [
    ("PN default (ML) + covariance: hybridreg", 1.5e-3),
    (f"{ML_ABSOLUTE}: hybridreg", 1.5e-3),
]
CORE_DK_TARGET = 20e-6
BATCH_SPEEDUP_TARGET = 1.7


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[20, 200, 2000, 20000])
    parser.add_argument(
        "--budget", type=float, default=1.0, help="seconds of repetitions per cell (default 1)"
    )
    args = parser.parse_args(argv)
    if any(n < 6 for n in args.sizes):
        parser.error("every size must be >= 6 (two lock groups of >= 3)")

    rows, memory = run(args.sizes, args.budget)
    sizes = args.sizes
    print(f"Machine: {machine()}\n")
    print(
        "Median time per call (1 % noise, seed 1; AX=YB on the n/2 measurements of the "
        "'C' group):\n"
    )
    print("| method | " + " | ".join(f"n = {n}" for n in sizes) + " |")
    print("|---|" + "---|" * len(sizes))
    for name, cells in rows.items():
        print(f"| {name} | " + " | ".join(fmt(cells.get(n)) for n in sizes) + " |")

    def row(name):
        return rows.get(name, {})

    def verdict(value, target, at_least):
        if value is None or target is None:
            return ""
        return " (met)" if (value >= target if at_least else value <= target) else " (MISSED)"

    print(
        "\nRatios (same run; the core's own time is the pipeline's solve_time_s for D-K and "
        "fit.core_time_s for PN and ML, both measured in C++):\n"
    )
    print("| ratio | target | " + " | ".join(f"n = {n}" for n in sizes) + " |")
    print("|---|---|" + "---|" * len(sizes))
    for label, num, den, target, at_least in RATIOS:
        goal = "-" if target is None else (">= " if at_least else "<= ") + f"{target:g}x"
        cells = []
        for n in sizes:
            a, b = row(num).get(n), row(den).get(n)
            value = None if a is None or b is None else a / b
            cells.append(ratio(a, b) + (verdict(value, target, at_least) if n == sizes[0] else ""))
        print(f"| {label} | {goal} (n = {sizes[0]}) | " + " | ".join(cells) + " |")
    core_dk = row("D-K: core's own time").get(SMALL_N)
    if core_dk is not None:
        print(
            f"\n- n = {SMALL_N}, D-K: core's own time: {fmt(core_dk)} "
            f"(target <= {fmt(CORE_DK_TARGET)})" + verdict(core_dk, CORE_DK_TARGET, False)
        )
    for name, limit in SMALL_TARGETS:
        value = row(name).get(SMALL_N)
        if value is not None:
            print(
                f"- n = {SMALL_N}, {name}: {fmt(value)} (target <= {fmt(limit)})"
                + verdict(value, limit, False)
            )
    if LARGE_N in sizes:
        print()
        for name, limit in LARGE_TARGETS:
            value = row(name).get(LARGE_N)
            print(
                f"- n = {LARGE_N}, {name}: {fmt(value)} (target <= {fmt(limit)})"
                + verdict(value, limit, False)
            )
    print(
        "\nPeak resident memory (ru_maxrss) before and after the PN rows, MiB: "
        + ", ".join(
            f"n = {n}: {memory[n][0] / 1024:.0f} -> {memory[n][1] / 1024:.0f}" for n in sizes
        )
    )
    if max(sizes) > SCIPY_PN_MAX_N:
        print(
            f"\nSciPy PN is skipped for n > {SCIPY_PN_MAX_N} (seconds to minutes per solve) "
            "and run once at n > 200."
        )

    load = os.getloadavg()[0]
    throughput = batch_throughput(args.budget)
    (dk1, pn1), threads = throughput[1], max(throughput)
    dkN, pnN = throughput[threads]
    speedup = pnN / pn1
    print(
        f"\nPublic batch of {BATCH_PROBLEMS} problems (n = 20), whole pipeline per problem on "
        f"C++ threads, problems per second: solve_dk_batch {dk1:.0f} on 1 thread, {dkN:.0f} "
        f"on {threads} ({dkN / dk1:.2f}x); solve_batch {pn1:.0f} on 1 thread, {pnN:.0f} "
        f"on {threads} ({speedup:.2f}x, target >= {BATCH_SPEEDUP_TARGET:g}x on an idle machine"
        + (verdict(speedup, BATCH_SPEEDUP_TARGET, True) if threads > 1 else "")
        + f"). Load average before the batch: {load:.2f} (1 min)."
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
