"""``hybridreg solve --tracker CAM --serial ROBOT``: two devices, hand-eye ``A_i X = Y B_i``.

The logs go through the same association as three devices (still segments,
interpolation, clock offsets); :func:`hybridreg.solve_hand_eye` solves them,
with error bars and the verdict, which is printed first (findings on stderr).
The outputs are the three devices' (--json, --plot, --report, --truth,
--output-format) for X and Y.
"""

from __future__ import annotations

import os
import warnings
from typing import Any, Dict

import numpy as np

from hybridreg.cli.args import EXIT_STRICT, option_flag, print_findings

# Options of the three-device solve that the closed-form AX = YB does not have.
_NOT_HERE = ("weighting", "loss", "loss_scale", "init", "seed", "noise_model")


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
    from hybridreg.cli.inputs import stream_fixes

    _, orders, inverted, scales = stream_fixes(args)
    if "C" in set(orders) | set(inverted) | set(scales):
        raise ValueError(
            "--invert, --quat-order and --length-scale name C (parallel), but two logs have "
            "only A (tracker) and B (serial)"
        )
    for name in _NOT_HERE:
        if getattr(args, name, None) is not None:
            raise ValueError(
                f"{option_flag(name)} applies to three devices (--parallel); two logs are "
                "solved by the hand-eye fit of A X = Y B"
            )


def _report(args, data, reg, found, truth) -> Dict[str, Any]:
    from hybridreg.cli.solve import (
        _pose_summary,
        _verdict_summary,
        association_report,
        to_jsonable,
        truth_report,
    )

    rot_deg = reg.rotation_residuals_deg
    trans = reg.translation_residuals
    report = {
        "input": os.path.abspath(data.path),
        "n": len(data),
        "model": "A X = Y B (hand-eye)",
        "method": reg.method,
        "ax_yb_method": reg.closed_form.method,
        "verdict": _verdict_summary(found),
        "length_unit": data.length_unit,
        "X": _pose_summary(reg.X, reg, 0),  # reg's error bars: rows X, Y
        "Y": _pose_summary(reg.Y, reg, 1),
        "residuals": {
            "rotation_deg": rot_deg,
            "translation": trans,
            "summary": {
                "rotation_deg": {"median": float(np.median(rot_deg)), "max": float(rot_deg.max())},
                "translation": {"median": float(np.median(trans)), "max": float(trans.max())},
            },
        },
        "message": reg.message,
        "warnings": [str(f) for f in found],
        "association": association_report(data),
    }
    report["error_bars"] = {"from": "the weighted fit's covariance"}
    report["noise"] = {"rotation_deg": reg.noise[0], "translation": reg.noise[1]}
    report["converged"] = reg.converged
    report["iterations"] = reg.iterations
    if truth is not None:
        report["truth"] = truth_report(args.truth, truth, reg)
    return to_jsonable(report)


def _format(report: Dict[str, Any]) -> str:
    from hybridreg.cli.text import _offset_lines, _verdict_line, truth_line

    unit = report["length_unit"] or "length unit"
    method = f"Method: AX = YB closed form ({report['ax_yb_method']})"
    if report["method"] == "refined":
        state = "" if report["converged"] else ", NOT converged"
        method += f", refined by the weighted fit ({report['iterations']} steps{state})"
    lines = [
        _verdict_line(report["verdict"]),
        f"{report['input']}: {report['n']} measurements; two devices, A X = Y B (hand-eye)",
        method,
    ]
    names = {"X": "X: flange -> marker (camera)", "Y": "Y: robot base -> tracker (world)"}
    for key, title in names.items():
        pose = report[key]
        lines.append(title)
        lines.extend("    " + "  ".join(f"{v:12.6f}" for v in row) for row in pose["matrix"])
        bars = pose.get("translation_std")
        bars = bars if bars and None not in bars else None  # None: not determined
        shown = ", ".join(
            f"{axis} {value:.6f}" + (f" ± {bar:.2g}" if bars else "")
            for axis, value, bar in zip("xyz", pose["translation"], bars or [0, 0, 0])
        )
        lines.append(f"    translation ({unit})  {shown}")
        if bars is None:
            lines.append("    no error bars: the data do not determine every direction")
        elif None not in pose["rotation_std_deg"]:
            spread = ", ".join(f"{v:.2g}" for v in pose["rotation_std_deg"])
            lines.append(f"    rotation ± ({spread}) deg about the source frame's x, y, z")
    summary = report["residuals"]["summary"]
    lines.append(
        f"Residuals: rotation median {summary['rotation_deg']['median']:.4g} deg, max "
        f"{summary['rotation_deg']['max']:.4g}; translation median "
        f"{summary['translation']['median']:.4g}, max {summary['translation']['max']:.4g} ({unit})"
    )
    if "truth" in report:
        lines.append(truth_line(report["truth"], unit))
    association = report["association"]
    skipped = ", ".join(f"{k} {v}" for k, v in association["skipped"].items())
    lines.append(
        f"  segments: {association['segments']}: {association['segments_reason']}; "
        f"readings skipped: {skipped}"
    )
    lines.extend(_offset_lines(association))
    return "\n".join(lines)


def _with_log_diagnosis(args, loaded, reg, found):
    """A misfit that no suspect explains, on logs whose clock offset was estimated: the
    suspects tried on the logs before pairing (hybridreg.hand_eye.diagnose_hand_eye_logs)."""
    from hybridreg.cli.inputs import reload_logs
    from hybridreg.hand_eye import diagnose_hand_eye_logs
    from hybridreg.verdict import Finding

    diagnosis = reg.verdict.diagnosis
    estimated = "estimated" in getattr(loaded.data, "time_offset_how", {}).values()
    if diagnosis is None or diagnosis.suspect is not None or not estimated:
        return found
    suspect = diagnose_hand_eye_logs(
        lambda fix: reload_logs(args, fix), loaded.data, loaded.read_as
    )
    if suspect is None:
        return found
    return [
        Finding("misfit", f"{f.message}. {suspect.description()}", suspect.advice(), True)
        if f.code == "misfit"
        else f
        for f in found
    ]


def run_hand_eye(args) -> int:
    from hybridreg.cli.inputs import load_input
    from hybridreg.cli.solve import _check_outputs, print_written, write_outputs
    from hybridreg.hand_eye import solve_hand_eye
    from hybridreg.io.truth import TWO_DEVICES, load_truth
    from hybridreg.io.units import with_unit
    from hybridreg.verdict import Finding

    _check_options(args)
    _check_outputs(args)
    loaded = load_input(args)
    data = loaded.data
    if args.output_format:
        from hybridreg.io.export import HAND_EYE, check_output, format_output

        chosen = check_output(args.output_format, data.length_unit, args.frames, None, HAND_EYE)
    truth = load_truth(args.truth, data.length_unit, TWO_DEVICES) if args.truth else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # every warning is in the verdict's findings
        reg = solve_hand_eye(
            data.A, data.B, method=args.ax_yb or "auto", translation=args.translation or "resolve"
        )
    found = [Finding("input", w, "", True) for w in getattr(data, "warnings", ())] + list(
        reg.verdict.findings
    )
    found = _with_log_diagnosis(args, loaded, reg, found)
    unusable = print_findings(found, args.strict, data.length_unit)
    if args.strict and unusable:
        return EXIT_STRICT
    report = _report(args, data, reg, found, truth)
    messages = [with_unit(str(f), data.length_unit) for f in found]
    write_outputs(args, data, reg, report, messages)
    if args.output_format:
        print(format_output(report, args.output_format, chosen))
    elif args.json != "-":
        print(_format(report))
        print_written(args)
    return 0
