"""``hybridreg solve``'s report as text, and its residual plot."""

from __future__ import annotations

import math
import os
from typing import Any, Dict, List

import numpy as np

# --plot: log scale when the largest residual exceeds this multiple of the median.
LOG_SCALE_RATIO = 30.0
# The residual plot widens by a quarter inch per measurement up to this (2200 pixels at
# its 110 dpi): the thousands of measurements of a continuous log made it 80,000 wide.
PLOT_MAX_WIDTH_IN = 20.0
# Beyond this many measurements a bar is a few pixels wide at that width: one vertical line
# per measurement (one LineCollection) looks the same and is drawn far faster than the bars'
# patches, and outliers are marked with a cross instead of a hatch.
BAR_LIMIT = 400


def _lock_groups(fixed) -> str:
    from hybridreg import _core

    names = {"C": "C", "B": "B", "A": "A", "": "unlocked"}
    return ", ".join(
        f"{names[kind]}: {_core.format_indices(np.flatnonzero(fixed == kind).tolist())}"
        for kind in names
        if np.any(fixed == kind)
    )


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


def _diagnostics(report: Dict[str, Any], unit: str) -> List[str]:
    """The short facts behind the answer; every counter stays in the JSON's dk, pn or ml."""
    fit = report.get("pn") or report.get("ml")
    lines = []
    if fit is not None:
        uncertainty = fit["residual_noise"]
        lines.append(
            f"  noise estimated from the residuals: {uncertainty['sigma_rot']:.3g} per "
            f"rotation entry, {uncertainty['sigma_trans']:.3g} {unit} per translation "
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
        how = {
            "readings": f"associated within {association['max_dt_s'] * 1e3:g} ms",
            "still": "from still segments (readings' means)",
            "all": "at the tracker's readings, the others interpolated",
        }[association["segments"]]
        lines.append(f"  {report['n']} measurements {how}; readings skipped: {skipped}")
        lines.append(f"  segments: {association['segments']}: {association['segments_reason']}")
        lines.extend(_offset_lines(association))
    return lines


def _verdict_line(verdict: Dict[str, Any]) -> str:
    if verdict["ok"]:
        return "Verdict: ok (no finding)"
    codes = ", ".join(f["code"] for f in verdict["findings"])
    state = "usable with care" if verdict["usable"] else "UNUSABLE"
    return f"Verdict: {state} ({codes}; each finding is on stderr)"


def _offset_lines(association: Dict[str, Any]) -> List[str]:
    """Each stream's clock offset to the tracker's, in ms with its error bar."""
    from hybridreg.report.streams import describe_offsets

    shown = describe_offsets(
        association["time_offset"], association["time_offset_std"], association["time_offset_how"]
    )
    return [f"  clock offset to the tracker: {', '.join(shown)}"] if shown else []


def truth_line(truth: Dict[str, Any], unit: str) -> str:
    """The errors of X, Y (and Z) against the ground truth (cli.solve.truth_report)."""
    errs = truth["errors"]
    note = (
        " (translational gauge removed: X's translation matched to the truth, Z shifted alike)"
        if truth["gauge_removed"]
        else ""
    )
    return (
        "Errors against the ground truth"
        + note
        + ": "
        + "; ".join(
            f"{k} {e['rotation_deg']:.4g} deg, {e['translation']:.4g} {unit}"
            for k, e in errs.items()
        )
    )


def format_solve(report: Dict[str, Any]) -> str:
    from hybridreg.io.units import LENGTH_UNITS, unit_label, with_unit
    from hybridreg.report.page import describe_noise

    lines = [_verdict_line(report["verdict"])]
    lines.append(
        f"{report['input']}: {report['n']} measurements; lock groups "
        f"({report['fixed_from']}) {_lock_groups(np.asarray(report['fixed']))}"
    )
    method = {
        "dk": "D-K (closed form)",
        "pn": "PN (nonlinear least squares)",
        "ml": "ML (lock-structure maximum likelihood)",
    }[report["method"]]
    ml = report["method"] == "ml"
    status = "converged" if report["converged"] else "NOT CONVERGED"
    extra = (
        f", {report['iterations']} iterations, {status}" if report["method"] in ("pn", "ml") else ""
    )
    lines.append(
        f"Method: {method}{extra}; solve time {report['solve_time_s'] * 1e3:.3g} ms (core)"
    )
    lines.append("")
    names = {
        "X": "X: tool -> tool marker",
        "Y": "Y: serial base -> tracker",
        "Z": "Z: parallel base -> serial flange",
    }
    unit = unit_label(report.get("length_unit") or "")
    if not report.get("length_unit"):
        lines.append(
            f"Length unit: not declared by the input; lengths below are in its {unit} "
            f"(declare it: --length-unit {'|'.join(LENGTH_UNITS)} or # length_unit: mm "
            "in the file)"
        )
        lines.append("")
    for key in "XYZ":
        lines.append(names[key])
        lines.extend(_matrix_lines(np.array(report[key]["matrix"])))
        lines.extend(_pose_with_error_bars(report[key], key, unit))
    lines.append("")
    if "noise" in report:
        lines.append("Sensor noise (estimated unless given):")
        lines.extend(f"  {line}" for line in describe_noise(report["noise"], unit))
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
        f"#{i} ({res['rotation_deg'][i]:.3g} deg, {res['translation'][i]:.3g} {unit})"
        for i in order
    )
    lines.append(f"  largest translation residuals: {worst}")
    if report["method"] in ("pn", "ml"):
        flagged = report["outliers"]
        threshold = report["pn"]["outlier_chi_square"] if "pn" in report else None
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
        lines.append(truth_line(report["truth"], unit))
    lines.append("")
    lines.append("Diagnostics")
    declared = report.get("length_unit") or ""
    for part in str(report["message"]).split("; "):
        if part:
            lines.append(f"  {with_unit(part, declared)}")
    fit = report.get("pn") or report.get("ml")
    start = fit["start"]["dk"] if fit is not None else None
    if start is not None and start.get("message"):
        lines.append(f"  D-K start: {with_unit(str(start['message']).split('; ')[0], declared)}")
    cost = report["cost"]
    initial = report["initial_cost"]
    if report["method"] in ("pn", "ml"):
        w_rot, w_trans = report["weights"]
        lines.append(
            f"  cost (eq. 10) {cost:.6g} (start {initial:.6g}); weights w_rot "
            f"{w_rot:.6g}, w_trans {w_trans:.6g}"
        )
    else:
        lines.append(f"  cost (eq. 10) {cost:.6g}")
    lines.extend(_diagnostics(report, unit))
    return "\n".join(lines)


def _residual_bars(ax, values: np.ndarray, colours: List[str], outliers: List[int]) -> None:
    """One bar per measurement, flagged outliers hatched; one line each beyond BAR_LIMIT."""
    idx = np.arange(values.size)
    if values.size <= BAR_LIMIT:
        bars = ax.bar(idx, values, color=colours)
        for i in outliers:
            bars[i].set_hatch("//")
            bars[i].set_edgecolor("red")
        return
    ax.vlines(idx, 0.0, values, colors=colours, lw=0.6)
    if outliers:
        ax.plot(outliers, values[outliers], ls="", marker="x", color="red", ms=5)


def plot_residuals(path: str, report: Dict[str, Any]) -> None:
    """Per-measurement residual bars, coloured by lock group, outliers marked."""
    from hybridreg.io.units import unit_label
    from hybridreg.io.writing import atomic_write
    from hybridreg.report.page import method_name
    from hybridreg.study.plots import pyplot

    plt = pyplot()

    res = report["residuals"]
    rot, trans = np.asarray(res["rotation_deg"]), np.asarray(res["translation"])
    # Two devices (hand-eye) have no lock groups and no outlier screen.
    grouped = "fixed" in report
    fixed = np.asarray(report["fixed"]) if grouped else np.full(rot.size, "")
    outliers = report.get("outliers", [])
    idx = np.arange(rot.size)
    colors = {"C": "#1f77b4", "B": "#ff7f0e", "A": "#2ca02c", "": "#7f7f7f"}
    names = {
        "C": "parallel locked (C)",
        "B": "serial locked (B)",
        "A": "tool still (A)",
        "": "unlocked",
    }
    width = min(PLOT_MAX_WIDTH_IN, max(6.0, 0.25 * rot.size + 2.0))
    fig, axes = plt.subplots(2, 1, figsize=(width, 5.5), sharex=True)
    for ax, values, label in (
        (axes[0], rot, "rotation (deg)"),
        (axes[1], trans, f"translation ({unit_label(report.get('length_unit') or '')})"),
    ):
        _residual_bars(ax, values, [colors.get(str(f), "#7f7f7f") for f in fixed], outliers)
        median = float(np.median(values))
        ax.axhline(median, color="black", lw=0.8, ls="--")
        if median > 0.0 and values.min() > 0.0 and values.max() > LOG_SCALE_RATIO * median:
            ax.set_yscale("log")  # a few gross errors would flatten the rest
            ax.text(
                0.01, 0.97, "log scale", transform=ax.transAxes, va="top", fontsize=7, color="0.3"
            )
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    shown = [k for k in colors if grouped and np.any(fixed == k)]
    handles = [plt.Rectangle((0, 0), 1, 1, color=colors[k]) for k in shown]
    labels = [names[k] for k in shown]
    if outliers:
        handles.append(
            plt.Rectangle((0, 0), 1, 1, facecolor="white", edgecolor="red", hatch="//")
            if rot.size <= BAR_LIMIT
            else plt.Line2D([], [], color="red", marker="x", ls="")
        )
        labels.append("flagged outlier")
    handles.append(plt.Line2D([], [], color="black", lw=0.8, ls="--"))
    labels.append("median")
    axes[1].set_xlabel("measurement")
    axes[1].set_xticks(idx if rot.size <= 60 else idx[:: max(1, rot.size // 30)])
    fig.suptitle(
        f"{os.path.basename(report['input'])}: {method_name(report['method'])} residuals per "
        "measurement",
        fontsize=11,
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
