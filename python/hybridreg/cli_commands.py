"""The commands ``hybridreg demo``, ``simulate`` and ``plan``."""

from __future__ import annotations

import os
import secrets
import sys
import warnings
from typing import Any, Dict

from hybridreg.cli import PROG, _one_line, parse_noise

# --- demo ---------------------------------------------------------------------


def run_demo(args) -> int:
    from hybridreg import demo

    if args.fast and args.trials is not None:
        raise ValueError("--fast and --trials exclude each other")
    trials = demo.FAST_TRIALS if args.fast else (args.trials or demo.DEFAULT_TRIALS)
    demo.run(
        trials=trials, seed=args.seed, out_dir=args.out, plots=not args.no_plots, html=args.report
    )
    return 0


# --- simulate -----------------------------------------------------------------


def _describe_noise(noise: Dict[str, Any]) -> str:
    on = "A, B and C" if noise.get("on") == "ABC" else "A"
    if noise["model"] == "relative":
        return f"{noise['percent']:g} % of the nominal values on {on}"
    if noise["model"] == "absolute":
        return f"{noise['deg']:g} deg and {noise['mm']:g} mm per axis on {on}"
    return "none"


def run_simulate(args) -> int:
    from hybridreg import io
    from hybridreg.simulate import simulate

    io.file_format(args.out)
    truth = args.truth or io.truth_path(args.out)
    if os.path.abspath(truth) == os.path.abspath(args.out):
        raise ValueError(f"--truth and --out name the same file ({args.out})")
    seed = secrets.randbelow(2**32) if args.seed is None else args.seed
    sim = simulate(
        args.n_parallel_locked,
        args.n_serial_locked,
        args.n_tracker_locked,
        parallel=args.parallel,
        noise_on=args.noise_on,
        outliers=args.outliers,
        seed=seed,
        **parse_noise(args.noise),
    )
    io.save(args.out, sim.A, sim.B, sim.C, sim.fixed, length_unit=sim.settings["length_unit"])
    try:
        io.save_truth(truth, sim, data_path=args.out)
    except BaseException:
        os.unlink(args.out)  # a data file without its truth is half a result
        raise
    s = sim.settings
    groups = [
        f"{s['n_parallel_locked']} with the parallel manipulator locked",
        f"{s['n_serial_locked']} with the serial robot locked",
    ]
    if s["n_tracker_locked"]:
        groups.append(f"{s['n_tracker_locked']} with the tool held still")
    print(f"Wrote {len(sim.fixed)} measurements ({', '.join(groups)}) to {args.out}")
    print(f"  ground truth X, Y, Z: {truth}")
    print(
        f"  parallel manipulator: {args.parallel}; noise: {_describe_noise(s['noise'])}; "
        f"outliers: {', '.join(map(str, sim.outliers)) or 'none'}; seed {seed}"
    )
    return 0


# --- plan ---------------------------------------------------------------------


def run_plan(args) -> int:
    from hybridreg import io
    from hybridreg.plan import format_plan, load_candidates, plan_measurements

    data = io.load(args.file, length_unit=args.length_unit)
    candidates_B, candidates_C = load_candidates(args.candidates)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plan = plan_measurements(
            data.A,
            data.B,
            data.C,
            candidates_B,
            candidates_C,
            fixed=data.fixed,
            k=args.k,
            criterion=args.criterion,
        )
    for w in caught:
        print(f"{PROG}: warning: {w.category.__name__}: {_one_line(w.message)}", file=sys.stderr)
    print(format_plan(plan, args.candidates))
    return 0
