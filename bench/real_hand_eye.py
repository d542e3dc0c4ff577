"""Hand-eye (A X = Y B) on two real logs: the estimated clock offset against a sweep.

    .venv/bin/python bench/real_hand_eye.py CAMERA.csv ROBOT.csv [--format ethz]
        [--max-offset S] [--center S] [--half-width S] [--step S]

Solves the two logs as ``hybridreg solve --tracker CAMERA --serial ROBOT`` does
(the clock offset estimated, ``time_offset="auto"``), then sweeps fixed offsets
(``time_offset=`` each, the closed form ``solve_ax_yb`` at each, via
``solve_hand_eye(refine=False)`` for its residuals), first every ``--step``
within ``--half-width`` of ``--center`` (default: the estimate rounded to 0.1 s,
so the grid does not depend on the fine step), then ten times finer around the
sweep's best. It prints the estimate with its error bar, the sweep's best
offset (the smallest median rotation residual), the median residuals of the
estimated solve and of the closed form at the sweep's best and at offset 0,
the verdict, the number of measurements and the time taken.

Public recordings in this format (t, x, y, z, qx, qy, qz, qw; metres): ethz-asl
``hand_eye_calibration`` (github.com/ethz-asl/hand_eye_calibration), folder
``datasets/``: ``TANGO_exCALIBur_easy/`` and ``TANGO_exCALIBur_hard/`` (three
Google Tango devices on one rig, each logging its own pose on its own clock, so
any two form A X = Y B; their clocks are about two minutes apart: give
``--max-offset 300``), and ``tango_{caligula,mars,nero}_sos_to_device.csv``.
"""

from __future__ import annotations

import argparse
import time
import warnings

import hybridreg
import numpy as np


def load(args, offset):
    return hybridreg.load_streams(
        tracker=args.camera,
        serial=args.robot,
        format=args.format,
        segments="all",
        time_offset=offset,
        max_offset=args.max_offset,
    )


def medians(reg) -> tuple:
    return float(np.median(reg.rotation_residuals_deg)), float(np.median(reg.translation_residuals))


def closed_form(args, offset: float):
    """(median rotation deg, median translation) of the closed form at a fixed offset,
    or None where the logs do not overlap."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            data = load(args, offset)
            return medians(hybridreg.solve_hand_eye(data.A, data.B, refine=False))
        except ValueError:
            return None


def sweep(args, center: float, half: float, step: float) -> dict:
    grid = center + step * np.arange(-round(half / step), round(half / step) + 1)
    return {float(o): closed_form(args, float(o)) for o in grid}


def best(results: dict) -> float:
    scored = {o: r[0] for o, r in results.items() if r is not None}
    if not scored:
        raise SystemExit("no offset of the sweep gives overlapping logs: give --center")
    return min(scored, key=scored.get)


def fmt(result) -> str:
    if result is None:
        return "logs do not overlap"
    rotation, translation = result
    return f"{rotation:.4f} deg, {translation:.5f} (length unit)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("camera", help="the tracker or camera log (A)")
    parser.add_argument("robot", help="the robot or second device's log (B)")
    parser.add_argument("--format", default="ethz", choices=("tum", "ethz", "columns"))
    parser.add_argument("--max-offset", type=float, default=1.0, help="auto's search, s")
    parser.add_argument("--center", type=float, help="sweep centre, s (default: see above)")
    parser.add_argument("--half-width", type=float, default=0.1, help="sweep half-width, s")
    parser.add_argument("--step", type=float, default=0.002, help="sweep step, s")
    args = parser.parse_args()

    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        data = load(args, "auto")
        reg = hybridreg.solve_hand_eye(data.A, data.B)
    solve_s = time.perf_counter() - start
    auto, std = data.time_offset["serial"], data.time_offset_std["serial"]
    if auto is None:
        raise SystemExit(f"the offset was not determined: {'; '.join(data.warnings)}")
    center = round(auto, 1) if args.center is None else args.center

    start = time.perf_counter()
    coarse = sweep(args, center, args.half_width, args.step)
    fine = sweep(args, best(coarse), args.step, args.step / 10)
    found = best({**coarse, **fine})
    sweep_s = time.perf_counter() - start

    rows = [
        ("logs", f"{args.camera} (A), {args.robot} (B)"),
        ("measurements (auto offset)", f"{len(data.A)} ({data.segments_reason})"),
        ("auto offset", f"{1e3 * auto:+.2f} +- {1e3 * std:.2f} ms"),
        ("sweep's best offset", f"{1e3 * found:+.2f} ms (step {1e3 * args.step / 10:g} ms)"),
        ("auto - best", f"{1e3 * (auto - found):+.2f} ms"),
        ("auto solve (refined): median rot, trans", fmt(medians(reg))),
        ("closed form at the auto offset", fmt(closed_form(args, auto))),
        ("closed form at the best offset", fmt({**coarse, **fine}[found])),
        ("closed form at offset 0", fmt(closed_form(args, 0.0))),
        ("verdict", str(reg.verdict)),
        ("findings on stderr", "; ".join(str(w.message) for w in caught) or "none"),
        ("time: load + auto offset + solve", f"{solve_s:.2f} s"),
        ("time: sweep", f"{sweep_s:.1f} s ({len(coarse) + len(fine)} solves)"),
    ]
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"{key:<{width}}  {value}")


if __name__ == "__main__":
    main()
