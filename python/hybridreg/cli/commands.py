"""The commands ``hybridreg demo``, ``simulate`` and ``plan``."""

from __future__ import annotations

import os
import secrets
import sys
import warnings
from typing import Any, Dict, List

from hybridreg.cli.args import PROG, one_line, parse_noise

# --- demo ---------------------------------------------------------------------


def run_demo(args) -> int:
    from hybridreg.study import demo
    from hybridreg.study.trials import DEFAULT_TRIALS, FAST_TRIALS

    if args.fast and args.trials is not None:
        raise ValueError("--fast and --trials exclude each other")
    trials = FAST_TRIALS if args.fast else (args.trials or DEFAULT_TRIALS)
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
    from hybridreg.io import files as io
    from hybridreg.io.truth import save_truth, truth_path
    from hybridreg.simulation import simulate

    io.file_format(args.out)
    truth = args.truth or truth_path(args.out)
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
        save_truth(truth, sim, data_path=args.out)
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
    from hybridreg.io import files as io
    from hybridreg.io.candidates import load_candidates
    from hybridreg.io.writing import atomic_write
    from hybridreg.plan import plan_measurements

    if args.out is not None and not args.out.lower().endswith(".csv"):
        raise ValueError(f"--out: expected a file name ending in .csv, got {args.out!r}")
    data = io.load(args.file, length_unit=args.length_unit)
    candidates = load_candidates(args.candidates, length_unit=args.length_unit)
    unit = _plan_unit(data, candidates)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plan = plan_measurements(
            data.A,
            data.B,
            data.C,
            candidates.B,
            candidates.C,
            fixed=data.fixed,
            k=args.k,
            criterion=args.criterion,
            candidate_lines=candidates.lines,
            length_unit=unit,
        )
    for w in caught:
        print(f"{PROG}: warning: {w.category.__name__}: {one_line(w.message)}", file=sys.stderr)
    print(format_plan(plan, args.candidates, len(candidates.lines)))
    if args.out is not None:
        atomic_write(args.out, lambda f: write_plan(f, plan))
        print(f"Wrote the plan to {args.out}")
    return 0


def _plan_unit(data, candidates) -> str:
    if data.length_unit and candidates.length_unit and data.length_unit != candidates.length_unit:
        raise ValueError(
            f"{candidates.path}: length unit {candidates.length_unit} differs from the "
            f"data's ({data.path}: {data.length_unit}); give both in one unit"
        )
    return data.length_unit or candidates.length_unit


def _rms(std) -> List[float]:
    """Per row X, Y, Z: the RMS over the three axes."""
    import numpy as np

    return [float(v) for v in np.sqrt(np.mean(np.asarray(std) ** 2, axis=1))]


def _pose_text(T, unit: str) -> str:
    from hybridreg.io.rotations import pose_to_translation_quaternion

    t, q = pose_to_translation_quaternion(T)
    return (
        f"x, y, z ({unit}) {', '.join(f'{v:.6g}' for v in t)}; "
        f"quaternion (w, x, y, z) {' '.join(f'{v:.6f}' for v in q)}"
    )


def _bars(plan, step: int, unit: str) -> str:
    rot = _rms(plan.rotation_std_deg_steps[step])
    trans = _rms(plan.translation_std_steps[step])
    return "; ".join(f"{k} {r:.3g} deg, {t:.3g} {unit}" for k, r, t in zip("XYZ", rot, trans))


def format_plan(plan, source: str, m: int) -> str:
    """The picks with their file lines, poses and error bars before and after each, as text."""
    from hybridreg.io.units import LENGTH_UNITS, unit_label

    unit = unit_label(plan.length_unit)
    lines = []
    if not plan.length_unit:
        lines.append(
            f"Length unit: not declared by the inputs; lengths are in their {unit} "
            f"(--length-unit {'|'.join(LENGTH_UNITS)})"
        )
    lines += [
        f"Measure next ({plan.criterion}): {len(plan.indices)} of the {m} candidates of "
        f"{source}, in this order; each a new, unlocked measurement (label '').",
        "Predicted one-sigma error bars are the RMS over the three axes.",
        f"  now: {_bars(plan, 0, unit)}",
    ]
    for step, index in enumerate(plan.indices, start=1):
        where = f"line {plan.lines[step - 1]}" if plan.lines is not None else "candidate"
        lines += [
            f"{step}. {where} (candidate #{index}, 0-based)",
            f"     B (flange -> serial base): {_pose_text(plan.B[step - 1], unit)}",
            f"     C (tool -> parallel base): {_pose_text(plan.C[step - 1], unit)}",
            f"     after it: {_bars(plan, step, unit)}",
        ]
    lines += [
        "Predicted one-sigma error bars   before -> after",
        f"  rotation (deg, RMS over axes)    translation ({unit}, RMS)",
    ]
    last = len(plan.indices)
    for row, key in enumerate("XYZ"):
        rot = [_rms(plan.rotation_std_deg_steps[s])[row] for s in (0, last)]
        trans = [_rms(plan.translation_std_steps[s])[row] for s in (0, last)]
        lines.append(
            f"  {key}: {rot[0]:.3g} -> {rot[1]:.3g}".ljust(36) + f"{trans[0]:.3g} -> {trans[1]:.3g}"
        )
    return "\n".join(lines)


PLAN_BARS = tuple(
    f"{key}_{kind}_{when}"
    for key in "XYZ"
    for kind in ("rotation_std_deg", "translation_std")
    for when in ("before", "after")
)


def write_plan(handle, plan) -> None:
    """The plan as CSV: one row per pick, in order (``--out``)."""
    import csv

    from hybridreg.io.candidates import CANDIDATE_COLUMNS
    from hybridreg.io.rotations import pose_to_translation_quaternion

    if plan.length_unit:
        handle.write(f"# length_unit: {plan.length_unit}\n")
    handle.write("# error bars: predicted one-sigma, RMS over the three axes\n")
    writer = csv.writer(handle, lineterminator="\n")
    writer.writerow(("step", "line", "candidate") + CANDIDATE_COLUMNS + PLAN_BARS)
    for step, index in enumerate(plan.indices, start=1):
        pose = []
        for T in (plan.B[step - 1], plan.C[step - 1]):
            t, q = pose_to_translation_quaternion(T)
            pose += [repr(float(v)) for v in (*t, *q)]
        bars = []
        for key in range(3):
            for steps in (plan.rotation_std_deg_steps, plan.translation_std_steps):
                bars += [repr(_rms(steps[s])[key]) for s in (step - 1, step)]
        line = "" if plan.lines is None else int(plan.lines[step - 1])
        writer.writerow([step, line, int(index)] + pose + bars)
