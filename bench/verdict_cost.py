"""What the verdict costs a solve on clean data (the checks run on every solve).

    .venv/bin/python bench/verdict_cost.py [--n 20] [--repeats 300]

Times, in one process and interleaved: the public default solve (ML) and
solve_dk with their verdict, the same with the verdict's Python side replaced
by an empty one, and the core's consistency checks alone (which solve each
group's A X = Y B themselves; inside a solve they reuse D-K's fits). Medians.
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import hybridreg  # noqa: E402
import numpy as np  # noqa: E402
from hybridreg import _core, findings  # noqa: E402
from hybridreg.verdict import Verdict  # noqa: E402


def median_time(call, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=300)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    sim = hybridreg.simulate(
        args.n // 2, args.n - args.n // 2, seed=1, noise_deg=0.1, noise_mm=0.5, noise_on="ABC"
    )
    data = (sim.A, sim.B, sim.C)
    fixed = list(sim.fixed)
    real = findings.assess

    def empty(*_, consistency, **__):
        return Verdict()

    rows = {}
    for name, solve in (("default solve", hybridreg.solve), ("solve_dk", hybridreg.solve_dk)):
        with_verdict, without = [], []
        for _ in range(5):
            findings.assess = real
            with_verdict.append(median_time(lambda: solve(*data, fixed=fixed), args.repeats // 5))
            findings.assess = empty
            without.append(median_time(lambda: solve(*data, fixed=fixed), args.repeats // 5))
        findings.assess = real
        rows[name] = (float(np.median(with_verdict)), float(np.median(without)))
    checks = median_time(lambda: _core.check_consistency(*data, fixed), args.repeats)
    dk_core = float(
        np.median(
            [
                _core.solve_dk(*data, fixed, _core.DkOptions()).solve_time_s
                for _ in range(args.repeats)
            ]
        )
    )
    print(f"n = {args.n}, clean data (0.1 deg / 0.5 mm on A, B, C), medians:")
    for name, (a, b) in rows.items():
        print(
            f"  {name:14s} {a * 1e6:9.1f} us with the verdict, {b * 1e6:9.1f} us with an empty "
            f"one: the verdict's Python side adds {100 * (a / b - 1):5.1f} %"
        )
    print(
        f"  core consistency checks alone (solving both groups): {checks * 1e6:.1f} us; "
        f"core D-K pipeline (checks included): {dk_core * 1e6:.1f} us"
    )


if __name__ == "__main__":
    main()
