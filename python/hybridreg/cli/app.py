"""The ``hybridreg`` command: ``demo``, ``simulate``, ``solve`` and ``plan``.

This module parses the arguments and runs a command: ``solve`` (with ``text``) and
``hand_eye`` do ``solve``, ``commands`` the others; ``args`` holds what they share. Errors
(bad arguments, unreadable or malformed files) print one line, ``hybridreg: error: ...``, on
stderr and exit with status 2. Only the standard library is imported before ``main`` starts,
so Ctrl-C at any moment exits with status 130.
"""

from __future__ import annotations

import argparse
import sys
from typing import Optional, Sequence

from hybridreg.cli.args import (
    EXIT_USAGE,
    PROG,
    add_length_unit_argument,
    count,
    one_line,
    positive_count,
    positive_float,
    seed_number,
)


class _Parser(argparse.ArgumentParser):
    """argparse that raises instead of printing usage and exiting."""

    def error(self, message):  # noqa: D102 (argparse API)
        raise ValueError(f"{message} (see '{self.prog} --help')")


# --- parser -------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    from hybridreg import __version__
    from hybridreg.cli import commands
    from hybridreg.study.demo import DEFAULT_OUT
    from hybridreg.study.trials import DEFAULT_TRIALS, FAST_TRIALS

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
        type=positive_count,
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
    demo.add_argument(
        "--seed", type=seed_number, default=0, help="seed of the first trial (default 0)"
    )
    demo.add_argument("--no-plots", action="store_true", help="tables only")
    demo.add_argument(
        "--report",
        action="store_true",
        help="also write the study as one HTML page, DIR/report.html (needs plotly)",
    )
    demo.set_defaults(run=commands.run_demo)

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
        type=count,
        default=0,
        metavar="K",
        help="replace K measurements of A by gross errors",
    )
    sim.add_argument(
        "--n-parallel-locked",
        type=count,
        default=10,
        metavar="N",
        help="measurements with the parallel manipulator locked (default 10)",
    )
    sim.add_argument(
        "--n-serial-locked",
        type=count,
        default=10,
        metavar="N",
        help="measurements with the serial robot locked (default 10)",
    )
    sim.add_argument(
        "--n-tracker-locked",
        type=count,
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
        type=seed_number,
        default=None,
        help="random seed (default: a fresh one, printed and recorded)",
    )
    sim.set_defaults(run=commands.run_simulate)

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
        choices=("ml", "pn", "dk"),
        default="ml",
        help=(
            "ml: lock-structure maximum likelihood, started from D-K (default); "
            "pn: the paper's nonlinear least squares on Ceres; "
            "dk: the closed-form Degradation-Kronecker method"
        ),
    )
    solve.add_argument(
        "--weighting",
        type=str,
        default=None,
        metavar="W",
        help="pn: paper (default), auto (variance components), W_ROT or W_ROT,W_TRANS",
    )
    solve.add_argument(
        "--noise-model",
        choices=("absolute", "relative"),
        default=None,
        help="ml: isotropic noise per stream (default) or the paper's relative model",
    )
    solve.add_argument(
        "--loss",
        choices=("huber", "cauchy", "soft_l1", "auto"),
        default=None,
        help="ml: auto (the outlier screen, default) or cauchy; pn: huber, cauchy or soft_l1 "
        "(default none)",
    )
    solve.add_argument(
        "--loss-scale",
        type=positive_float,
        default=None,
        metavar="S",
        help="ml, pn: where the robust loss starts, in standardised units",
    )
    solve.add_argument(
        "--init",
        choices=("dk", "multistart"),
        default=None,
        help="ml, pn: start from D-K (default) or from the paper's random multistart",
    )
    solve.add_argument(
        "--seed",
        type=seed_number,
        default=None,
        help="ml, pn: seed of the multistart (default 0: the same input gives the same answer)",
    )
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
        help="ground-truth JSON with X, Y, Z (from hybridreg simulate; two devices: X, Y): "
        "report the errors",
    )
    from hybridreg.cli.inputs import add_check_arguments, add_stream_arguments

    add_length_unit_argument(solve)
    add_stream_arguments(solve)
    solve.add_argument(
        "--frames",
        metavar="X=PARENT:CHILD,...",
        help="--output-format: frame names and direction of X, Y, Z (a pair against the "
        "default inverts the transform); A=, B=, C= name the streams' frames",
    )
    add_check_arguments(solve)
    solve.set_defaults(run=_run_solve)
    _add_plan_parser(sub)
    return parser


def _add_plan_parser(sub) -> None:
    from hybridreg.cli import commands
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
        help="candidate poses: a CSV with the columns B_x..B_qz, C_x..C_qz (the combined "
        "CSV without A and fixed)",
    )
    plan.add_argument(
        "--out",
        metavar="PLAN.csv",
        help="also write the picks: their line in the candidates file, B, C and the "
        "error bars before and after each",
    )
    add_length_unit_argument(plan)
    plan.add_argument("-k", type=positive_count, default=5, help="how many (default 5)")
    plan.add_argument(
        "--criterion",
        choices=CRITERIA,
        default=DEFAULT_CRITERION,
        help=f"what to minimise (default {DEFAULT_CRITERION})",
    )
    plan.set_defaults(run=commands.run_plan)


def _run_solve(args) -> int:
    from hybridreg.cli.hand_eye import hand_eye_requested, run_hand_eye
    from hybridreg.cli.solve import run_solve

    if hand_eye_requested(args):  # --tracker and --serial only: A X = Y B
        return run_hand_eye(args)
    return run_solve(args)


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
        print(f"{PROG}: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
