"""``hybridreg solve``: its options, the solve, the report as a dict and the outputs."""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import warnings
from typing import Any, Dict

import numpy as np

from hybridreg.cli.args import EXIT_STRICT, option_flag, parse_weighting, print_findings
from hybridreg.cli.text import format_solve, plot_residuals

# Which of the method options each --method takes.
_OPTIONS = {
    "ml": ("loss", "loss_scale", "init", "seed", "noise_model"),
    "pn": ("weighting", "loss", "loss_scale", "init", "seed"),
    "dk": ("ax_yb", "translation"),
}


def _check_method_options(args) -> None:
    for name in sorted(set().union(*_OPTIONS.values()) - set(_OPTIONS[args.method])):
        if getattr(args, name) is not None:
            methods = " or ".join(m for m, names in _OPTIONS.items() if name in names)
            raise ValueError(f"{option_flag(name)} applies to --method {methods} only")
    if args.seed is not None and args.init != "multistart":
        raise ValueError("--seed applies to --init multistart only (the D-K start is not random)")


def _solve(args, data):
    from hybridreg.dk import solve_dk

    if args.method == "dk":
        return solve_dk(
            data.A,
            data.B,
            data.C,
            fixed=data.fixed,
            method=args.ax_yb or "auto",
            translation=args.translation or "resolve",
        )
    from hybridreg.ml import solve
    from hybridreg.pn import solve_pn
    from hybridreg.solve_options import DEFAULT_SEED

    start = {
        "fixed": data.fixed,
        "init": args.init or "dk",
        "loss_scale": args.loss_scale,
        "seed": DEFAULT_SEED if args.seed is None else args.seed,
    }
    if args.method == "pn":
        weighting = parse_weighting(args.weighting) if args.weighting is not None else "paper"
        return solve_pn(data.A, data.B, data.C, weighting=weighting, loss=args.loss, **start)
    noise_model = args.noise_model or "absolute"
    return solve(data.A, data.B, data.C, loss=args.loss or "auto", noise_model=noise_model, **start)


def to_jsonable(value: Any) -> Any:
    """Plain JSON types: arrays as lists, dataclasses as dicts, NaN/inf as None."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out = {f.name: to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
        for name in ("pure_translation",):  # GroupMotion's property
            if hasattr(value, name) and name not in out:
                out[name] = to_jsonable(getattr(value, name))
        return out
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        return to_jsonable(value.item())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if value is None or isinstance(value, (bool, int, str)):
        return value
    return str(value)


def _pose_summary(T: np.ndarray, error_bars=None, row: int = 0) -> Dict[str, Any]:
    from hybridreg.io.rotations import pose_to_translation_quaternion

    t, q = pose_to_translation_quaternion(T)
    summary = {"matrix": T.tolist(), "translation": t.tolist(), "quaternion_wxyz": q.tolist()}
    if error_bars is not None:
        summary["rotation_std_deg"] = error_bars.rotation_std_deg[row]
        summary["translation_std"] = error_bars.translation_std[row]
    return summary


def association_report(data) -> Dict[str, Any]:
    """How a StreamDataset's readings became measurements, for the JSON."""
    return {
        "sources": data.sources,
        "max_dt_s": data.max_dt,
        "skipped": data.skipped,
        "times": data.times,
        "segments": data.segments,
        "segments_reason": data.segments_reason,
        "moving": data.moving,
        "max_gap_s": data.max_gap,
        "time_offset": data.time_offset,
        "time_offset_std": data.time_offset_std,
        "time_offset_how": data.time_offset_how,
    }


def _verdict_summary(found) -> Dict[str, Any]:
    return {
        "ok": not found,
        "usable": not any(f.unusable for f in found),
        "findings": [
            {"code": f.code, "message": f.message, "fix": f.fix, "unusable": f.unusable}
            for f in found
        ],
    }


def solve_report(args, data, reg, found, truth=None, error_bars=None) -> Dict[str, Any]:
    """Everything ``solve`` prints, as a JSON-ready dict."""
    rot_deg = np.asarray(reg.rotation_residuals_deg)
    trans = np.asarray(reg.translation_residuals)
    report: Dict[str, Any] = {
        "input": os.path.abspath(data.path),
        "n": len(data),
        "fixed": reg.fixed,
        "fixed_from": "file" if data.fixed is not None else "detected",
        "method": reg.method,
        "verdict": _verdict_summary(found),
        "converged": reg.converged,
        "iterations": reg.iterations,
        "length_unit": data.length_unit or None,
        "X": _pose_summary(reg.X, error_bars, 0),
        "Y": _pose_summary(reg.Y, error_bars, 1),
        "Z": _pose_summary(reg.Z, error_bars, 2),
        "residuals": {
            "rotation_deg": rot_deg,
            "rotation_frobenius": reg.rotation_residuals,
            "translation": trans,
            "summary": {
                "rotation_deg": {
                    "median": float(np.median(rot_deg)),
                    "max": float(np.max(rot_deg)),
                },
                "translation": {"median": float(np.median(trans)), "max": float(np.max(trans))},
            },
        },
        "standardized_residuals": reg.standardized_residuals,
        "outliers": list(reg.outliers),
        "cost": reg.cost,
        "initial_cost": reg.initial_cost,
        "weights": reg.weights,
        "solve_time_s": reg.solve_time_s,
        "message": reg.message,
        "warnings": [str(f) for f in found],
    }
    for method in ("dk", "pn", "ml"):  # the solver's own record, under its name
        if getattr(reg, method) is not None:
            report[method] = getattr(reg, method)
    if reg.ml is not None:
        report["noise"] = reg.ml.noise_argument()
    if error_bars is not None:
        report["error_bars"] = {
            "from": "solve" if reg.method != "dk" else "analysis at the D-K answer (indicative)",
            "condition_number": error_bars.observability.determined_condition_number,
        }
    if hasattr(data, "skipped"):
        report["association"] = association_report(data)
    if truth is not None:
        report["truth"] = truth_report(args.truth, truth, reg)
    return to_jsonable(report)


def truth_report(path: str, truth: Dict[str, Any], reg) -> Dict[str, Any]:
    """The errors of X, Y (and Z, three devices) against a ground truth (io.truth.load_truth)."""
    from hybridreg.simulation import ground_truth_errors

    Z = getattr(reg, "Z", None)
    translational = Z is not None and truth.get("settings", {}).get("parallel") == "translational"
    errors = ground_truth_errors(
        reg.X, reg.Y, Z, truth["X"], truth["Y"], truth.get("Z"), translational=translational
    )
    return {
        "file": os.path.abspath(path),
        "gauge_removed": translational,
        "errors": {k: {"rotation_deg": r, "translation": t} for k, (r, t) in errors.items()},
    }


def _check_outputs(args) -> None:
    """Fail before solving on an output that cannot be written."""
    for option, path, kind in (
        ("--json", args.json, ".json"),
        ("--plot", args.plot, ".png"),
        ("--report", args.report, ".html"),
    ):
        if path is None or (option == "--json" and path == "-"):
            continue
        if not path.lower().endswith(kind):
            raise ValueError(f"{option}: expected a file name ending in {kind}, got {path!r}")
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise ValueError(f"{option}: the folder {folder} does not exist")
    if args.json == "-" and args.output_format:
        raise ValueError("--json - and --output-format both write to stdout; choose one")
    if args.frames is not None and not args.output_format:
        raise ValueError("--frames applies to --output-format only")
    if args.plot:
        from hybridreg.study.plots import pyplot

        pyplot()  # fail before solving, not after it
    if args.report:
        from hybridreg.report.html import plotly_io

        plotly_io()  # fail before solving, not after it


def write_outputs(args, data, reg, report, messages, C=None) -> None:
    """--json (to stdout for -), --plot and --report; ``C`` None for two devices (hand-eye)."""
    from hybridreg.io.writing import atomic_write, dumps_json

    if args.json:
        text = dumps_json(report)
        if args.json == "-":
            sys.stdout.write(text)
        else:
            atomic_write(args.json, lambda f: f.write(text))
    if args.plot:
        plot_residuals(args.plot, report)
    if args.report:
        from hybridreg.report import write_report

        sources = (
            [args.file or args.bag]
            if args.file or args.bag
            else [p for p in (args.tracker, args.serial, args.parallel) if p]
        )
        write_report(
            reg,
            data.A,
            data.B,
            C,
            args.report,
            fixed=None if C is None else data.fixed,
            warnings=messages,
            title="hybridreg solve " + ", ".join(os.path.basename(p) for p in sources),
            length_unit=data.length_unit,
            streams=data,
        )


def print_written(args) -> None:
    for option, path in (("JSON", args.json), ("plot", args.plot), ("report", args.report)):
        if path and path != "-":
            print(f"Wrote the {option} to {path}")


def run_solve(args) -> int:
    from hybridreg.cli.inputs import findings, load_input
    from hybridreg.io import files as io
    from hybridreg.io.truth import load_truth
    from hybridreg.io.units import with_unit
    from hybridreg.uncertainty import error_bars

    _check_method_options(args)
    if args.weighting is not None:
        parse_weighting(args.weighting)
    _check_outputs(args)
    data, read_as, frames = load_input(args)
    data = io.with_length_unit(data, args.length_unit)
    if args.output_format:
        from hybridreg.io.export import check_output

        chosen = check_output(args.output_format, data.length_unit, args.frames, frames)
    truth = load_truth(args.truth, data.length_unit) if args.truth else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # every warning is in the verdict's findings
        reg = _solve(args, data)
    bars = error_bars(reg, data.A, data.B, data.C)
    found = findings(data, reg, bars)
    unusable = print_findings(found, args.strict, data.length_unit)
    if args.strict and unusable:
        return EXIT_STRICT
    messages = [with_unit(str(f), data.length_unit) for f in found]
    report = solve_report(args, data, reg, found, truth, bars)
    write_outputs(args, data, reg, report, messages, data.C)
    if args.output_format:
        from hybridreg.io.export import format_output

        print(format_output(report, args.output_format, chosen, frames))
    elif args.json != "-":
        print(format_solve(report))
        print_written(args)
    return 0
