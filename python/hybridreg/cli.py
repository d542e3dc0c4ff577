"""The ``hybridreg`` command: ``demo``, ``simulate`` and ``solve``.

Errors (bad arguments, unreadable or malformed files) print one line,
``hybridreg: error: ...``, on stderr and exit with status 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import re
import secrets
import sys
import warnings
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

PROG = "hybridreg"
EXIT_USAGE = 2
EXIT_STRICT = 3  # --strict: a check against silent failure fired
# --plot: log scale when the largest residual exceeds this multiple of the median.
LOG_SCALE_RATIO = 30.0


class _Parser(argparse.ArgumentParser):
    """argparse that raises instead of printing usage and exiting."""

    def error(self, message):  # noqa: D102 (argparse API)
        raise ValueError(f"{message} (see '{self.prog} --help')")


# --- argument types -------------------------------------------------------------

_NOISE_ITEM = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(deg|mm)\s*$")


def parse_noise(text: str) -> Dict[str, float]:
    """'1%' -> {'noise_percent': 1}; '0.1deg,0.5mm' -> {'noise_deg': .., 'noise_mm': ..}."""
    spec = text.strip()
    bad = (
        f"--noise: expected a percentage like 1% or absolute levels like 0.1deg,0.5mm "
        f"(or 0 for none), got {text!r}"
    )
    if spec.lower() in ("0", "none"):
        return {}
    if spec.endswith("%"):
        try:
            value = float(spec[:-1])
        except ValueError:
            raise ValueError(bad) from None
        if not math.isfinite(value) or value < 0.0:
            raise ValueError(bad)
        return {"noise_percent": value}
    out: Dict[str, float] = {}
    for item in spec.split(","):
        match = _NOISE_ITEM.match(item)
        if not match:
            raise ValueError(bad)
        key = "noise_deg" if match.group(2) == "deg" else "noise_mm"
        if key in out:
            raise ValueError(f"--noise: {match.group(2)} given twice in {text!r}")
        out[key] = float(match.group(1))
    return out


def parse_weighting(text: str):
    """'auto', 'paper', 'ml', a float (w_rot) or 'w_rot,w_trans'."""
    if text in ("auto", "paper", "ml"):
        return text
    try:
        parts = [float(p) for p in text.split(",")]
    except ValueError:
        parts = []
    if len(parts) == 1:
        return parts[0]
    if len(parts) == 2:
        return (parts[0], parts[1])
    raise ValueError(f"--weighting: expected auto, paper, ml, W_ROT or W_ROT,W_TRANS, got {text!r}")


def _integer(text: str, minimum: int, what: str = "an integer") -> int:
    try:
        value = int(text)
    except ValueError:
        value = minimum - 1
    if value < minimum:
        raise argparse.ArgumentTypeError(f"expected {what} >= {minimum}, got {text!r}")
    return value


def _count(text: str) -> int:
    return _integer(text, 0)


def _positive_count(text: str) -> int:
    return _integer(text, 1)


def _seed(text: str) -> int:
    return _integer(text, 0, "an integer seed")


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


# --- parser ---------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    from hybridreg import __version__
    from hybridreg.demo import DEFAULT_OUT, DEFAULT_TRIALS, FAST_TRIALS

    parser = _Parser(
        prog=PROG,
        description=(
            "Registration of a hybrid robot (serial robot + parallel manipulator) to a tracker, "
            "A_i X = Y B_i Z C_i."
        ),
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    demo = sub.add_parser(
        "demo",
        help="the paper's Section 5 simulation study",
        description=(
            "Run the paper's Section 5 study (noise 0, 0.5, 1, 2 %; "
            "D-K and PN), print its tables and write box plots."
        ),
    )
    demo.add_argument(
        "--trials",
        type=_positive_count,
        default=None,
        help=f"trials per noise level (default {DEFAULT_TRIALS})",
    )
    demo.add_argument(
        "--fast", action="store_true", help=f"a quick run with {FAST_TRIALS} trials per noise level"
    )
    demo.add_argument(
        "--out",
        default=DEFAULT_OUT,
        metavar="DIR",
        help=f"folder for the plots and tables (default ./{DEFAULT_OUT}/)",
    )
    demo.add_argument("--seed", type=_seed, default=0, help="seed of the first trial (default 0)")
    demo.add_argument("--no-plots", action="store_true", help="tables only")
    demo.add_argument(
        "--report",
        action="store_true",
        help="also write the study as one HTML page, DIR/report.html (needs plotly)",
    )
    demo.set_defaults(run=_run_demo)

    sim = sub.add_parser(
        "simulate",
        help="write simulated measurements and their ground truth",
        description=(
            "Simulate a hybrid robot and write the measurements (CSV, "
            "NPZ or JSON, by extension) and the ground truth (JSON)."
        ),
    )
    sim.add_argument(
        "--out", required=True, metavar="FILE", help="data file to write: .csv, .npz or .json"
    )
    sim.add_argument(
        "--truth",
        metavar="FILE",
        help="ground-truth file (default: FILE with extension .truth.json)",
    )
    sim.add_argument(
        "--noise",
        default="0",
        metavar="SPEC",
        help=(
            "'1%%': the paper's relative noise (std 1 %% of each nominal value); "
            "'0.1deg,0.5mm': absolute noise; '0' none (default)"
        ),
    )
    sim.add_argument(
        "--noise-on",
        choices=("A", "ABC"),
        default=None,
        help="perturb A only or A, B and C (default: ABC for %%, A for absolute)",
    )
    sim.add_argument(
        "--outliers",
        type=_count,
        default=0,
        metavar="K",
        help="replace K measurements of A by gross errors",
    )
    sim.add_argument(
        "--n-parallel-locked",
        type=_count,
        default=10,
        metavar="N",
        help="measurements with the parallel manipulator locked (default 10)",
    )
    sim.add_argument(
        "--n-serial-locked",
        type=_count,
        default=10,
        metavar="N",
        help="measurements with the serial robot locked (default 10)",
    )
    sim.add_argument(
        "--n-tracker-locked",
        type=_count,
        default=0,
        metavar="N",
        help="measurements with the tool held still in the tracker (default 0)",
    )
    sim.add_argument(
        "--parallel",
        choices=("general", "translational"),
        default="general",
        help="6-DOF or purely translational parallel manipulator (default general)",
    )
    sim.add_argument(
        "--seed",
        type=_seed,
        default=None,
        help="random seed (default: a fresh one, printed and recorded)",
    )
    sim.set_defaults(run=_run_simulate)

    solve = sub.add_parser(
        "solve",
        help="solve for X, Y, Z from a file of measurements",
        description=(
            "Solve A_i X = Y B_i Z C_i for X, Y, Z from a CSV, NPZ or "
            "JSON file and report how well they fit."
        ),
    )
    solve.add_argument(
        "file",
        metavar="FILE",
        nargs="?",
        help="measurements: .csv, .npz or .json (or give --tracker ... or --bag)",
    )
    solve.add_argument(
        "--method",
        choices=("pn", "dk"),
        default="pn",
        help=(
            "pn: nonlinear least squares started from D-K (default); "
            "dk: the closed-form Degradation-Kronecker method"
        ),
    )
    solve.add_argument(
        "--weighting",
        type=str,
        default=None,
        metavar="W",
        help="PN: ml (lock-structure maximum likelihood, default), auto, paper, "
        "W_ROT or W_ROT,W_TRANS",
    )
    solve.add_argument(
        "--noise-model",
        choices=("absolute", "relative"),
        default=None,
        help="PN ml: isotropic noise per stream (default) or the paper's relative model",
    )
    solve.add_argument(
        "--loss",
        choices=("huber", "cauchy", "soft_l1", "auto"),
        default=None,
        help="PN: robust loss (default auto: PN ml's outlier screen; none for the other "
        "weightings)",
    )
    solve.add_argument(
        "--loss-scale",
        type=_positive_float,
        default=None,
        metavar="S",
        help="PN: where the robust loss starts, in standardised units",
    )
    solve.add_argument(
        "--init",
        choices=("dk", "multistart"),
        default=None,
        help="PN: start from D-K (default) or from the paper's random multistart",
    )
    solve.add_argument("--seed", type=_seed, default=None, help="PN: seed of the multistart")
    solve.add_argument(
        "--ax-yb",
        choices=("auto", "li", "shah"),
        default=None,
        help="D-K: how each lock group's AX=YB is solved (default auto)",
    )
    solve.add_argument(
        "--translation",
        choices=("resolve", "paper"),
        default=None,
        help="D-K: re-solve Li's translations (default) or keep the paper's",
    )
    solve.add_argument(
        "--json", metavar="OUT", help="write everything as JSON to OUT ('-': to stdout)"
    )
    solve.add_argument("--plot", metavar="OUT.png", help="draw the per-measurement residuals")
    solve.add_argument(
        "--report",
        metavar="OUT.html",
        help="write a self-contained HTML report: the chain in 3D, residuals, "
        "error bars (needs plotly)",
    )
    solve.add_argument(
        "--truth",
        metavar="FILE",
        help="ground-truth JSON (from hybridreg simulate): report the errors",
    )
    from hybridreg.cli_inputs import add_check_arguments, add_stream_arguments

    add_stream_arguments(solve)
    add_check_arguments(solve)
    solve.set_defaults(run=_run_solve)
    _add_plan_parser(sub)
    return parser


def _add_plan_parser(sub) -> None:
    from hybridreg.plan import CRITERIA, DEFAULT_CRITERION

    plan = sub.add_parser(
        "plan",
        help="which measurements to take next",
        description=(
            "Suggest which candidate (B, C) poses to measure next "
            "to shrink the error bars of X, Y, Z the most."
        ),
    )
    plan.add_argument("file", metavar="DATA", help="measurements so far: .csv, .npz or .json")
    plan.add_argument(
        "--candidates",
        required=True,
        metavar="FILE",
        help="candidate poses: the combined CSV without the A columns",
    )
    plan.add_argument("-k", type=_positive_count, default=5, help="how many (default 5)")
    plan.add_argument(
        "--criterion",
        choices=CRITERIA,
        default=DEFAULT_CRITERION,
        help=f"what to minimise (default {DEFAULT_CRITERION})",
    )
    plan.set_defaults(run=_run_plan)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of the console script and of ``python -m hybridreg``."""
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:
            raise ValueError(
                f"choose a command: demo, simulate, solve or plan (see '{PROG} --help')"
            )
        return int(args.run(args) or 0)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except (ValueError, OSError) as exc:
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        text = f"{exc.filename}: {exc.strerror}" if exc.filename else exc.strerror
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())


# --- demo -----------------------------------------------------------------------


def _run_demo(args) -> int:
    from hybridreg import demo

    if args.fast and args.trials is not None:
        raise ValueError("--fast and --trials exclude each other")
    trials = demo.FAST_TRIALS if args.fast else (args.trials or demo.DEFAULT_TRIALS)
    demo.run(
        trials=trials, seed=args.seed, out_dir=args.out, plots=not args.no_plots, html=args.report
    )
    return 0


# --- simulate -------------------------------------------------------------------


def _describe_noise(noise: Dict[str, Any]) -> str:
    on = "A, B and C" if noise.get("on") == "ABC" else "A"
    if noise["model"] == "relative":
        return f"{noise['percent']:g} % of the nominal values on {on}"
    if noise["model"] == "absolute":
        return f"{noise['deg']:g} deg and {noise['mm']:g} mm per axis on {on}"
    return "none"


def _run_simulate(args) -> int:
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
    io.save(args.out, sim.A, sim.B, sim.C, sim.fixed)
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


# --- solve ----------------------------------------------------------------------

_PN_ONLY = ("weighting", "loss", "loss_scale", "init", "seed", "noise_model")
_DK_ONLY = ("ax_yb", "translation")


def _option(name: str) -> str:
    return "--" + name.replace("_", "-")


def _check_method_options(args) -> None:
    wrong = _DK_ONLY if args.method == "pn" else _PN_ONLY
    for name in wrong:
        if getattr(args, name) is not None:
            other = "dk" if args.method == "pn" else "pn"
            raise ValueError(f"{_option(name)} applies to --method {other} only")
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
    from hybridreg.pn import solve_pn

    weighting = parse_weighting(args.weighting) if args.weighting is not None else "ml"
    return solve_pn(
        data.A,
        data.B,
        data.C,
        fixed=data.fixed,
        init=args.init or "dk",
        weighting=weighting,
        loss=args.loss or "auto",
        loss_scale=args.loss_scale,
        seed=args.seed,
        noise_model=args.noise_model or "absolute",
    )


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
    from hybridreg.io import pose_to_translation_quaternion

    t, q = pose_to_translation_quaternion(T)
    summary = {"matrix": T.tolist(), "translation": t.tolist(), "quaternion_wxyz": q.tolist()}
    if error_bars is not None:
        summary["rotation_std_deg"] = error_bars.rotation_std_deg[row]
        summary["translation_std"] = error_bars.translation_std[row]
    return summary


def _lock_groups(fixed) -> str:
    from hybridreg import _core

    names = {"C": "C", "B": "B", "A": "A", "": "unlocked"}
    return ", ".join(
        f"{names[kind]}: {_core.format_indices(np.flatnonzero(fixed == kind))}"
        for kind in names
        if np.any(fixed == kind)
    )


def solve_report(args, data, reg, caught: List[str], truth=None, error_bars=None) -> Dict[str, Any]:
    """Everything ``solve`` prints, as a JSON-ready dict."""
    rot_deg = np.asarray(reg.rotation_residuals_deg)
    trans = np.asarray(reg.translation_residuals)
    labels = reg.details.get("fixed")
    if labels is None:
        labels = data.fixed if data.fixed is not None else np.full(len(data), "")
    report: Dict[str, Any] = {
        "input": os.path.abspath(data.path),
        "n": len(data),
        "fixed": labels,
        "fixed_from": "file" if data.fixed is not None else "detected",
        "method": reg.method,
        "converged": reg.converged,
        "iterations": reg.iterations,
        "length_unit": getattr(data, "length_unit", ""),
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
        "warnings": caught,
        "details": reg.details,
    }
    if reg.noise is not None:
        report["noise"] = reg.noise
    if error_bars is not None:
        report["error_bars"] = {
            "from": "solve" if reg.method == "pn" else "analysis at the D-K answer (indicative)",
            "condition_number": error_bars.observability.determined_condition_number,
        }
    if hasattr(data, "skipped"):
        report["association"] = {
            "sources": data.sources,
            "max_dt_s": data.max_dt,
            "skipped": data.skipped,
            "times": data.times,
        }
    if truth is not None:
        from hybridreg.demo import ground_truth_errors

        translational = truth.get("settings", {}).get("parallel") == "translational"
        errors = ground_truth_errors(
            reg.X, reg.Y, reg.Z, truth["X"], truth["Y"], truth["Z"], translational=translational
        )
        report["truth"] = {
            "file": os.path.abspath(args.truth),
            "gauge_removed": translational,
            "errors": {k: {"rotation_deg": r, "translation": t} for k, (r, t) in errors.items()},
        }
    return to_jsonable(report)


def _matrix_lines(T: np.ndarray) -> List[str]:
    return ["    " + " ".join(f"{v:>14.6f}" for v in row) for row in np.asarray(T)]


_SOURCE_FRAMES = {"X": "tool", "Y": "serial-base", "Z": "parallel-base"}


def _pm(value: float, std, digits: int) -> str:
    spread = "inf (undetermined)" if std is None or not math.isfinite(std) else f"{std:.2g}"
    return f"{value:.{digits}f} ± {spread}"


def _pose_with_error_bars(pose: Dict[str, Any], key: str, unit: str) -> List[str]:
    """Translation and rotation (angle about an axis) with ± one std."""
    t, (w, *v) = pose["translation"], pose["quaternion_wxyz"]
    angle = 2.0 * math.degrees(math.atan2(float(np.linalg.norm(v)), w))
    axis = np.asarray(v) / (np.linalg.norm(v) or 1.0)
    t_std = pose.get("translation_std") or [None] * 3
    r_std = pose.get("rotation_std_deg")
    lines = [
        "    translation ("
        + unit
        + ")  "
        + ", ".join(f"{a} {_pm(x, sx, 6)}" for a, x, sx in zip("xyz", t, t_std))
    ]
    text = f"    rotation  {angle:.6f} deg about ({', '.join(f'{a:.6f}' for a in axis)})"
    if r_std is not None:
        spreads = ", ".join(
            "inf" if s is None or not math.isfinite(s) else f"{s:.2g}" for s in r_std
        )
        text += f"; ± ({spreads}) deg about the {_SOURCE_FRAMES[key]} frame's x, y, z"
    lines.append(text)
    q = pose["quaternion_wxyz"]
    lines.append("    quaternion (w, x, y, z)  " + " ".join(f"{x:.9f}" for x in q))
    return lines


def _diagnostics(report: Dict[str, Any]) -> List[str]:
    """The short facts behind the answer; every counter stays in the JSON's details."""
    details = report["details"]
    lines = []
    uncertainty = details.get("uncertainty")
    if isinstance(uncertainty, dict):
        lines.append(
            f"  noise estimated from the residuals: {uncertainty['sigma_rot']:.3g} per "
            f"rotation entry, {uncertainty['sigma_trans']:.3g} per translation "
            "component"
        )
    bars = report.get("error_bars")
    if bars:
        cond = bars["condition_number"]
        shown = f"{cond:.3g}" if isinstance(cond, (int, float)) else "inf"
        lines.append(f"  error bars: {bars['from']}; condition number {shown}")
    association = report.get("association")
    if association:
        skipped = ", ".join(f"{k} {v}" for k, v in association["skipped"].items())
        lines.append(
            f"  {report['n']} measurements associated within "
            f"{association['max_dt_s'] * 1e3:g} ms; readings skipped: {skipped}"
        )
    return lines


def format_solve(report: Dict[str, Any]) -> str:
    lines = []
    lines.append(
        f"{report['input']}: {report['n']} measurements; lock groups "
        f"({report['fixed_from']}) {_lock_groups(np.asarray(report['fixed']))}"
    )
    method = {"dk": "D-K (closed form)", "pn": "PN (nonlinear least squares)"}[report["method"]]
    ml = report["details"].get("weighting") == "ml"
    if ml:
        method = "PN ml (lock-structure maximum likelihood)"
    status = "converged" if report["converged"] else "NOT CONVERGED"
    extra = f", {report['iterations']} iterations, {status}" if report["method"] == "pn" else ""
    lines.append(
        f"Method: {method}{extra}; solve time {report['solve_time_s'] * 1e3:.3g} ms (core)"
    )
    lines.append("")
    names = {
        "X": "X: tool -> tool marker",
        "Y": "Y: serial base -> tracker",
        "Z": "Z: parallel base -> serial flange",
    }
    unit = report.get("length_unit") or "length unit of the input"
    for key in "XYZ":
        lines.append(names[key])
        lines.extend(_matrix_lines(np.array(report[key]["matrix"])))
        lines.extend(_pose_with_error_bars(report[key], key, unit))
    lines.append("")
    if "noise" in report:
        lines.append("Sensor noise (estimated unless given):")
        for stream, value in report["noise"].items():
            text = (
                f"{100 * value:.3g} % of each nominal value"
                if np.isscalar(value)
                else f"{value[0]:.3g} deg about each axis, {value[1]:.3g} {unit} per component"
            )
            lines.append(f"  {stream}: {text}")
        lines.append("")
    res = report["residuals"]
    s = res["summary"]
    lines.append("Residuals per measurement, A_i X vs Y B_i Z C_i:   median        max")
    lines.append(
        f"  rotation (deg)                                  "
        f"{s['rotation_deg']['median']:>9.4g}  {s['rotation_deg']['max']:>9.4g}"
    )
    lines.append(
        f"  translation ({unit})".ljust(50)
        + f"{s['translation']['median']:>9.4g}  {s['translation']['max']:>9.4g}"
    )
    order = np.argsort(-np.asarray(res["translation"]))[:5]
    worst = ", ".join(
        f"#{i} ({res['rotation_deg'][i]:.3g} deg, {res['translation'][i]:.3g})" for i in order
    )
    lines.append(f"  largest translation residuals: {worst}")
    if report["method"] == "pn":
        flagged = report["outliers"]
        threshold = report["details"].get("outlier_chi_square")
        rule = (
            f"standardised squared residual > {threshold:.4g}, chi-square(6) 99.9 %"
            if isinstance(threshold, (int, float))
            else "the solver's test"
        )
        if ml:
            rule = "chi-square test of each measurement, family-wise 5 %"
        lines.append(
            f"Outliers ({rule}): "
            + (", ".join(f"#{i}" for i in flagged) if flagged else "none flagged")
        )
    else:
        lines.append(
            "Outliers: not assessed by D-K (use --method pn, optionally with --loss huber)"
        )
    if "truth" in report:
        errs = report["truth"]["errors"]
        note = (
            " (translational gauge removed: X's translation matched to the truth, Z shifted alike)"
            if report["truth"]["gauge_removed"]
            else ""
        )
        lines.append(
            "Errors against the ground truth"
            + note
            + ": "
            + "; ".join(
                f"{k} {errs[k]['rotation_deg']:.4g} deg, {errs[k]['translation']:.4g}"
                for k in "XYZ"
            )
        )
    lines.append("")
    lines.append("Diagnostics")
    for part in str(report["message"]).split("; "):
        if part:
            lines.append(f"  {part}")
    start = report["details"].get("dk")
    if isinstance(start, dict) and start.get("message"):
        lines.append(f"  D-K start: {str(start['message']).split('; ')[0]}")
    cost = report["cost"]
    initial = report["initial_cost"]
    if report["method"] == "pn":
        w_rot, w_trans = report["weights"]
        lines.append(
            f"  cost (eq. 10) {cost:.6g} (start {initial:.6g}); weights w_rot "
            f"{w_rot:.6g}, w_trans {w_trans:.6g}"
        )
    else:
        lines.append(f"  cost (eq. 10) {cost:.6g}")
    lines.extend(_diagnostics(report))
    return "\n".join(lines)


def plot_residuals(path: str, report: Dict[str, Any]) -> None:
    """Per-measurement residual bars, coloured by lock group, outliers marked."""
    from hybridreg.demo import pyplot
    from hybridreg.io import atomic_write

    plt = pyplot()

    res = report["residuals"]
    rot, trans = np.asarray(res["rotation_deg"]), np.asarray(res["translation"])
    fixed = np.asarray(report["fixed"])
    idx = np.arange(rot.size)
    colors = {"C": "#1f77b4", "B": "#ff7f0e", "A": "#2ca02c", "": "#7f7f7f"}
    names = {
        "C": "parallel locked (C)",
        "B": "serial locked (B)",
        "A": "tool still (A)",
        "": "unlocked",
    }
    fig, axes = plt.subplots(2, 1, figsize=(max(6.0, 0.25 * rot.size + 2.0), 5.5), sharex=True)
    for ax, values, label in (
        (axes[0], rot, "rotation (deg)"),
        (axes[1], trans, "translation (input unit)"),
    ):
        bars = ax.bar(idx, values, color=[colors.get(str(f), "#7f7f7f") for f in fixed])
        for i in report["outliers"]:
            bars[i].set_hatch("//")
            bars[i].set_edgecolor("red")
        median = float(np.median(values))
        ax.axhline(median, color="black", lw=0.8, ls="--")
        if median > 0.0 and values.min() > 0.0 and values.max() > LOG_SCALE_RATIO * median:
            ax.set_yscale("log")  # a few gross errors would flatten the rest
            ax.text(
                0.01, 0.97, "log scale", transform=ax.transAxes, va="top", fontsize=7, color="0.3"
            )
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    handles = [plt.Rectangle((0, 0), 1, 1, color=colors[k]) for k in colors if np.any(fixed == k)]
    labels = [names[k] for k in colors if np.any(fixed == k)]
    if report["outliers"]:
        handles.append(plt.Rectangle((0, 0), 1, 1, facecolor="white", edgecolor="red", hatch="//"))
        labels.append("flagged outlier")
    handles.append(plt.Line2D([], [], color="black", lw=0.8, ls="--"))
    labels.append("median")
    axes[1].set_xlabel("measurement")
    axes[1].set_xticks(idx if rot.size <= 60 else idx[:: max(1, rot.size // 30)])
    method = {"dk": "D-K", "pn": "PN"}.get(report["method"], report["method"])
    fig.suptitle(
        f"{os.path.basename(report['input'])}: {method} residuals per measurement", fontsize=11
    )
    fig.legend(
        handles,
        labels,
        fontsize=8,
        loc="upper center",
        ncol=len(labels),
        bbox_to_anchor=(0.5, 0.955),
        frameon=False,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    try:
        atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=110), binary=True)
    finally:
        plt.close(fig)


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


def _run_solve(args) -> int:
    from hybridreg import io
    from hybridreg.cli_inputs import check_messages, error_bars, load_input

    _check_method_options(args)
    if args.weighting is not None:
        parse_weighting(args.weighting)
    _check_outputs(args)
    if args.plot:
        from hybridreg.demo import pyplot

        pyplot()  # fail before solving, not after it
    if args.report:
        from hybridreg._html import plotly_io

        plotly_io()  # fail before solving, not after it
    data, read_as, fix, frames = load_input(args)
    truth = io.load_truth(args.truth) if args.truth else None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        reg = _solve(args, data)
    bars = error_bars(data, reg)
    messages = check_messages(data, reg, bars, read_as, fix, caught)
    tag = "strict" if args.strict else "warning"
    for message in messages:
        print(f"{PROG}: {tag}: {message}", file=sys.stderr)
    if args.strict and messages:
        return EXIT_STRICT
    report = solve_report(args, data, reg, messages, truth, bars)
    if args.json:
        text = io.dumps_json(report)
        if args.json == "-":
            sys.stdout.write(text)
        else:
            io.atomic_write(args.json, lambda f: f.write(text))
    if args.plot:
        plot_residuals(args.plot, report)
    if args.report:
        from hybridreg.report import report as html_report

        source = args.file or args.bag or args.tracker
        html_report(
            reg,
            data.A,
            data.B,
            data.C,
            args.report,
            fixed=data.fixed,
            warnings=messages,
            title=f"hybridreg solve {os.path.basename(source)}",
            length_unit=getattr(data, "length_unit", None) or "length unit",
        )
    if args.output_format:
        from hybridreg.export import format_output

        print(format_output(report, args.output_format, frames))
    elif args.json != "-":
        print(format_solve(report))
        for option, path in (("JSON", args.json), ("plot", args.plot), ("report", args.report)):
            if path:
                print(f"Wrote the {option} to {path}")
    return 0


# --- plan -----------------------------------------------------------------------


def _run_plan(args) -> int:
    from hybridreg import io
    from hybridreg.plan import format_plan, load_candidates, plan_measurements

    data = io.load(args.file)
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
