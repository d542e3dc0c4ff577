"""``hybridreg solve --tracker CAM --serial ROBOT``: two devices, hand-eye ``A_i X = Y B_i``.

The logs go through the same association as three devices (still segments,
interpolation, clock offsets); the closed form ``solve_ax_yb`` (Li / Shah)
solves them; :func:`hybridreg.uncertainty.hand_eye_error_bars` gives its error bars.
"""

from __future__ import annotations

import os
import sys
import warnings
from typing import Any, Dict, List

import numpy as np

from hybridreg.cli.args import EXIT_STRICT, PROG, one_line, option_flag

# Options of the three-device solve that the closed-form AX = YB does not have.
_NOT_HERE = ("weighting", "loss", "loss_scale", "init", "seed", "noise_model")
_NOT_HERE_OUTPUTS = ("plot", "report", "output_format", "truth")


def hand_eye_requested(args) -> bool:
    """--tracker and --serial logs without --parallel."""
    return bool(
        getattr(args, "tracker", None)
        and getattr(args, "serial", None)
        and not getattr(args, "parallel", None)
        and args.file is None
        and args.bag is None
    )


def _check_options(args) -> None:
    for name in _NOT_HERE + _NOT_HERE_OUTPUTS:
        if getattr(args, name, None) is not None:
            raise ValueError(
                f"{option_flag(name)} applies to three devices (--parallel); two logs are "
                "solved by the closed-form AX = YB"
            )


def _report(args, data, sol, residuals, bars, messages: List[str]) -> Dict[str, Any]:
    from hybridreg.cli.solve import _pose_summary, association_report, to_jsonable

    rot_deg = np.asarray(residuals.rotation_deg).ravel()
    trans = np.asarray(residuals.translation).ravel()
    report = {
        "input": os.path.abspath(data.path),
        "n": len(data),
        "model": "A X = Y B (hand-eye)",
        "method": "ax_yb",
        "ax_yb_method": sol.method,
        "length_unit": data.length_unit,
        "X": _pose_summary(sol.X, bars, 0),
        "Y": _pose_summary(sol.Y, bars, 1),
        "residuals": {
            "rotation_deg": rot_deg,
            "translation": trans,
            "summary": {
                "rotation_deg": {"median": float(np.median(rot_deg)), "max": float(rot_deg.max())},
                "translation": {"median": float(np.median(trans)), "max": float(trans.max())},
            },
        },
        "cost": sol.cost,
        "message": sol.message,
        "warnings": messages,
        "association": association_report(data),
    }
    if bars is not None:
        report["error_bars"] = {"from": "analysis at the AX = YB answer (indicative)"}
    return to_jsonable(report)


def _format(report: Dict[str, Any]) -> str:
    from hybridreg.cli.text import _offset_lines

    unit = report["length_unit"] or "length unit"
    lines = [
        f"{report['input']}: {report['n']} measurements; two devices, A X = Y B (hand-eye)",
        f"Method: AX = YB closed form ({report['ax_yb_method']})",
    ]
    names = {"X": "X: flange -> marker (camera)", "Y": "Y: robot base -> tracker (world)"}
    for key, title in names.items():
        pose = report[key]
        lines.append(title)
        lines.extend("    " + "  ".join(f"{v:12.6f}" for v in row) for row in pose["matrix"])
        bars = pose.get("translation_std")
        shown = ", ".join(
            f"{axis} {value:.6f}" + (f" ± {bar:.2g}" if bars else "")
            for axis, value, bar in zip("xyz", pose["translation"], bars or [0, 0, 0])
        )
        lines.append(f"    translation ({unit})  {shown}")
        if pose.get("rotation_std_deg"):
            spread = ", ".join(f"{v:.2g}" for v in pose["rotation_std_deg"])
            lines.append(f"    rotation ± ({spread}) deg about the source frame's x, y, z")
    summary = report["residuals"]["summary"]
    lines.append(
        f"Residuals: rotation median {summary['rotation_deg']['median']:.4g} deg, max "
        f"{summary['rotation_deg']['max']:.4g}; translation median "
        f"{summary['translation']['median']:.4g}, max {summary['translation']['max']:.4g} ({unit})"
    )
    association = report["association"]
    skipped = ", ".join(f"{k} {v}" for k, v in association["skipped"].items())
    lines.append(
        f"  segments: {association['segments']}: {association['segments_reason']}; "
        f"readings skipped: {skipped}"
    )
    lines.extend(_offset_lines(association))
    return "\n".join(lines)


def run_hand_eye(args) -> int:
    from hybridreg import _core
    from hybridreg.cli.inputs import load_input
    from hybridreg.cli.solve import _check_outputs
    from hybridreg.dk import solve_ax_yb
    from hybridreg.io.writing import atomic_write, dumps_json
    from hybridreg.uncertainty import hand_eye_error_bars

    _check_options(args)
    _check_outputs(args)
    data = load_input(args).data
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sol = solve_ax_yb(
            data.A, data.B, method=args.ax_yb or "auto", translation=args.translation or "resolve"
        )
    identity = np.eye(4)
    residuals = _core.compute_residuals(data.A, data.B, data.C, sol.X, sol.Y, identity)
    bars = hand_eye_error_bars(data.A, data.B, sol.X, sol.Y)
    messages = list(data.warnings) + [
        f"{w.category.__name__}: {one_line(w.message)}" for w in caught
    ]
    tag = "strict" if args.strict else "warning"
    for message in messages:
        print(f"{PROG}: {tag}: {message}", file=sys.stderr)
    if args.strict and messages:
        return EXIT_STRICT
    report = _report(args, data, sol, residuals, bars, messages)
    if args.json:
        text = dumps_json(report)
        if args.json == "-":
            sys.stdout.write(text)
            return 0
        atomic_write(args.json, lambda f: f.write(text))
    print(_format(report))
    if args.json:
        print(f"Wrote the JSON to {args.json}")
    return 0
