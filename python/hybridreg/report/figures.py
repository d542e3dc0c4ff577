"""The plotly figures of the registration report (as plain dicts).

:func:`chain_figure` draws both sides of ``A_i X = Y B_i Z C_i`` (``HYBRID``) or of
the hand-eye ``A_i X = Y B_i`` (``HAND_EYE``, two devices) in the tracker frame,
:func:`residual_figure` the residuals per measurement. Statistics come
from the Registration; only the frames' poses are composed here, for drawing.
"""

from __future__ import annotations

import math
from typing import Any, Dict, List, Mapping, Optional, Tuple

import numpy as np

from hybridreg.report.html import decimals_for, rounded
from hybridreg.report.models import HYBRID, LOCK_KINDS, ChainModel

# Lock groups: colours far from the axes' red, green and blue.
GROUP_COLORS = {"C": "#8e44ad", "B": "#e67e22", "A": "#8c564b", "": "#555555"}
AXIS_COLORS = ("#e8000b", "#00a050", "#0040ff")
GAP_COLOR = "#000000"
# Axis length of the per-measurement frames, as a share of the scene's size; the
# tracker and the serial base get BIG_AXES times that.
AXIS_SHARE = 0.035
BIG_AXES = 3.0
# The 3D view draws at most DRAWN_MEASUREMENTS measurements (5 frames each, so about 300
# frames with the tracker and the serial base): beyond that the axes merge into slabs of
# colour and the file grows by ~2 kB per measurement. The WORST_DRAWN worst-fitting come
# first, then an evenly thinned sample of each lock group. The residual plots keep all.
DRAWN_MEASUREMENTS = 60
WORST_DRAWN = 15
# The tracker's and the serial base's names: this many pixels from their origin.
LABEL_PIXELS = 60
# Further out and lower than plotly's default view (1.25, 1.25, 1.25): nothing cut off.
CAMERA_EYE = {"x": 1.7, "y": 1.7, "z": 1.0}
# Residual panels: log scale when the largest exceeds this multiple of the median
# (as the --plot PNG does).
LOG_SCALE_RATIO = 30.0


def screened(reg) -> Tuple[Optional[np.ndarray], Tuple[int, ...]]:
    """The outlier screen's standardised residuals (None without a screen: D-K) and the
    measurements it flags; the hand-eye fit has no screen."""
    return getattr(reg, "standardized_residuals", None), tuple(getattr(reg, "outliers", ()))


def misfit_score(reg) -> np.ndarray:
    """How badly each measurement fits: its standardised residual, else (D-K, hand-eye) the
    sum of its rotation and translation residuals, each over its median."""
    standardized, _ = screened(reg)
    if standardized is not None:
        return np.asarray(standardized, dtype=float)
    rot, trans = np.asarray(reg.rotation_residuals_deg), np.asarray(reg.translation_residuals)
    return rot / (np.median(rot) or 1.0) + trans / (np.median(trans) or 1.0)


def drawn_measurements(
    reg, labels, limit: int = DRAWN_MEASUREMENTS, worst: int = WORST_DRAWN
) -> Tuple[np.ndarray, str]:
    """The measurements the 3D view draws (sorted indices), and a sentence saying which."""
    n = len(labels)
    if n <= limit:
        return np.arange(n), f"all {n} measurements are drawn"
    score = misfit_score(reg)
    chosen = set(np.argsort(-score, kind="stable")[:worst].tolist())
    left = limit - len(chosen)
    groups = [np.flatnonzero(labels == kind) for kind in LOCK_KINDS]
    groups = [g for g in groups if g.size]
    for g in groups:  # evenly spaced, a share of the rest in proportion to the group's size
        share = max(1, left * g.size // n)
        chosen.update(g[np.linspace(0, g.size - 1, min(share, g.size)).round().astype(int)])
    idx = np.array(sorted(chosen))
    by = (
        "largest standardised residual"
        if screened(reg)[0] is not None
        else "largest residuals over their medians"
    )
    sample = "each lock group" if len(groups) > 1 else "the rest"
    return idx, (
        f"{idx.size} of the {n} measurements are drawn: the {worst} worst-fitting "
        f"({by}) and an evenly spaced sample of {sample}; "
        "the residual plots below show every measurement"
    )


def side_frames(model: ChainModel, factors: Mapping[str, np.ndarray], side: str):
    """Frame name -> (k, 4, 4) poses in the tracker frame along one side of the chain;
    ``factors`` holds the streams (k, 4, 4) and the unknowns (4, 4) by letter."""
    pose = np.asarray(factors["Y"]) if side == "robot" else np.eye(4)
    frames = {}
    for factor, name, _ in model.robot_side if side == "robot" else model.tracker_side:
        pose = pose @ factors[factor]
        frames[name] = pose
    return frames


def chain_figure(
    reg, A, B, C, labels, unit: str, drawn: Optional[np.ndarray] = None, model=HYBRID
) -> Dict:
    """The plotly figure (a dict) of both sides of the chain for the ``drawn`` measurements
    (default: :func:`drawn_measurements`); ``C`` is None for two devices (``HAND_EYE``)."""
    if drawn is None:
        drawn = drawn_measurements(reg, labels)[0]
    factors = {name: np.asarray(getattr(reg, name)) for name, _, _ in model.unknowns}
    for name, T in (("A", A), ("B", B), ("C", C)):
        if T is not None:
            factors[name] = T[drawn]
    Y, labels = factors["Y"], labels[drawn]
    robot = side_frames(model, factors, "robot")
    tracker = side_frames(model, factors, "tracker")
    frames = {**robot, **tracker}
    origins = np.concatenate(
        [np.zeros((1, 3)), Y[None, :3, 3]] + [F[:, :3, 3] for F in frames.values()]
    )
    size = float(np.max(np.ptp(origins, axis=0))) or 1.0
    digits = decimals_for(size, 5)
    length = AXIS_SHARE * size
    traces = _axes_traces([np.eye(4), Y], BIG_AXES * length, list(frames.values()), length, digits)
    robot_end = model.formula("robot", len(model.robot_side) - 1)
    tracker_end = model.formula("tracker", len(model.tracker_side) - 1)
    traces += [
        _legend_only(f"robot side {robot_end} (solid)", line="solid"),
        _legend_only(f"tracker side {tracker_end} (dotted)", line="dot"),
    ]
    traces += [
        _legend_only(f"{name.split(' (')[0]} {formula}", symbol=symbol)
        for name, (formula, symbol) in model.frames().items()
    ]
    rot = np.asarray(reg.rotation_residuals_deg)[drawn]
    trans = np.asarray(reg.translation_residuals)[drawn]
    for kind in LOCK_KINDS:
        idx = np.flatnonzero(labels == kind)
        if idx.size:
            traces += _group_traces(
                model, kind, idx, drawn, Y, (robot, tracker), (rot, trans), unit, digits
            )
    meeting = model.meeting_frame
    ends = robot[meeting][:, :3, 3], list(tracker.values())[-1][:, :3, 3]
    gap_name = f"{meeting} frame: {tracker_end} vs {robot_end} (the misfit)"
    traces.append(_gap_trace(gap_name, meeting, *ends, drawn, rot, trans, unit, digits))
    traces.append(
        {
            "type": "scatter3d",
            "mode": "markers",
            "name": f"tracker, {model.base}",
            "x": rounded([0.0, Y[0, 3]], digits),
            "y": rounded([0.0, Y[1, 3]], digits),
            "z": rounded([0.0, Y[2, 3]], digits),
            "hoverinfo": "text",
            "hovertext": [
                "tracker frame (origin of the picture)",
                f"{model.base}: Y ({model.base} -> tracker)",
            ],
            "marker": {"size": 6, "color": "#000000", "symbol": "square"},
            "showlegend": False,
        }
    )
    axis = {"showbackground": True, "backgroundcolor": "#f6f6f6"}
    every_rot, every_trans = reg.rotation_residuals_deg, reg.translation_residuals
    misfit = (
        f"median misfit of the {meeting} frame {np.median(every_rot):.3g} deg, "
        f"{np.median(every_trans):.3g} {unit}; largest {np.max(every_rot):.3g} deg, "
        f"{np.max(every_trans):.3g} {unit}"
    )
    layout = {
        "height": 720,
        "margin": {"l": 0, "r": 0, "t": 50, "b": 0},
        "legend": {"bgcolor": "rgba(255,255,255,0.8)"},
        "scene": {
            "aspectmode": "data",
            "camera": {"eye": CAMERA_EYE},
            "xaxis": dict(axis, title={"text": f"x ({unit})"}),
            "yaxis": dict(axis, title={"text": f"y ({unit})"}),
            "zaxis": dict(axis, title={"text": f"z ({unit})"}),
            "annotations": _big_frame_labels(Y, origins, digits, model.base),
        },
        "title": {
            "text": f"{meeting.capitalize()} frame from the tracker ({_html(tracker_end)}, "
            f"dotted lines) and from the robot{'s' if C is not None else ''} "
            f"({_html(robot_end)}, solid); "
            f"black: their misfit<br><sup>{misfit}</sup>",
            "x": 0.01,
            "xanchor": "left",
        },
    }
    return {"data": traces, "layout": layout}


def _html(formula: str) -> str:
    """'Y B_i Z' -> 'YB<sub>i</sub>Z' for plotly's titles."""
    return formula.replace("_i", "<sub>i</sub>").replace(" ", "")


def _screen_direction(v: np.ndarray) -> np.ndarray:
    """Unit direction on the screen (x right, y down, pixels) of a scene direction ``v``,
    as seen from CAMERA_EYE with z up (aspectmode "data" keeps the axes' proportions)."""
    eye = np.array([CAMERA_EYE[c] for c in "xyz"])
    right = np.cross(-eye, [0.0, 0.0, 1.0])
    up = np.cross(right, -eye)
    s = np.array([v @ right / np.linalg.norm(right), -(v @ up) / np.linalg.norm(up)])
    norm = np.linalg.norm(s)
    return s / norm if norm > 1e-9 else np.array([-0.8, -0.6])


def _big_frame_labels(Y: np.ndarray, cloud: np.ndarray, digits: int, base: str) -> List[Dict]:
    """The tracker's and the robot base's names, drawn over the scene at LABEL_PIXELS from
    their origin, pointing away from the middle of the frames drawn: so that they cover
    neither the frames nor each other."""
    middle = np.mean(cloud, axis=0)
    labels = []
    for text, point in (("tracker", np.zeros(3)), (f"{base} (Y)", Y[:3, 3])):
        ax, ay = LABEL_PIXELS * _screen_direction(point - middle)
        x, y, z = rounded(point, digits)
        labels.append(
            {
                "x": x,
                "y": y,
                "z": z,
                "text": text,
                "ax": round(float(ax)),
                "ay": round(float(ay)),
                "showarrow": True,
                "arrowhead": 0,
                "arrowcolor": "#000000",
                "bgcolor": "rgba(255,255,255,0.85)",
                "font": {"size": 12, "color": "#000000"},
            }
        )
    return labels


def _segments(starts: np.ndarray, ends: np.ndarray, digits: int) -> Dict[str, List]:
    """x, y, z of line segments start -> end, separated by gaps (None)."""
    k = len(starts)
    points = np.full((k, 3, 3), np.nan)
    points[:, 0], points[:, 1] = starts, ends
    flat = points.reshape(-1, 3)
    return {c: rounded(flat[:, j], digits) for j, c in enumerate("xyz")}


def _axes_traces(
    big: List[np.ndarray],
    big_length: float,
    per_measurement: List[np.ndarray],
    length: float,
    digits: int,
) -> List[Dict]:
    """One line trace per axis direction (x red, y green, z blue) for every frame."""
    poses = np.concatenate([np.stack(big)] + per_measurement)
    lengths = np.concatenate(
        [np.full(len(big), big_length), np.full(len(poses) - len(big), length)]
    )
    traces = []
    for j, (name, color) in enumerate(zip(("x axis", "y axis", "z axis"), AXIS_COLORS)):
        ends = poses[:, :3, 3] + poses[:, :3, j] * lengths[:, None]
        traces.append(
            dict(
                type="scatter3d",
                mode="lines",
                name=name,
                hoverinfo="skip",
                line={"color": color, "width": 3},
                **_segments(poses[:, :3, 3], ends, digits),
            )
        )
    return traces


def _group_traces(model, kind, idx, drawn, Y, sides, residuals, unit, digits) -> List[Dict]:
    """Lines and origins of the measurements ``drawn[idx]`` (rows ``idx`` of the frames of
    ``sides``: the robot's and the tracker's, each frame name -> poses)."""
    color, group = GROUP_COLORS[kind], model.groups[kind]
    robot, tracker = ({name: F[idx, :3, 3] for name, F in side.items()} for side in sides)
    base = np.repeat(Y[None, :3, 3], idx.size, axis=0)
    legend = f"{group}: {idx.size} measurement(s)"
    traces = [
        _polyline(
            np.stack([base, *robot.values()], axis=1), color, "solid", legend, kind, digits, True
        ),
        _polyline(
            np.stack([np.zeros_like(base), *tracker.values()], axis=1),
            color,
            "dot",
            legend,
            kind,
            digits,
            False,
        ),
    ]
    o = {**robot, **tracker}
    described = model.frames()
    names = list(o)
    points = np.concatenate([o[name] for name in names])
    rot, trans = residuals
    hover = [
        f"{name} frame, measurement {drawn[i]}<br>"
        f"{described[name][0].replace('_i', f'_{drawn[i]}')}"
        + (f"<br>{group}" if len(model.groups) > 1 else "")
        + f"<br>residual {rot[i]:.3g} deg, {trans[i]:.3g} {unit}"
        for name in names
        for i in idx
    ]
    traces.append(
        {
            "type": "scatter3d",
            "mode": "markers",
            "name": legend,
            "legendgroup": kind,
            "showlegend": False,
            "hoverinfo": "text",
            "hovertext": hover,
            "x": rounded(points[:, 0], digits),
            "y": rounded(points[:, 1], digits),
            "z": rounded(points[:, 2], digits),
            "marker": {
                "size": 4,
                "color": color,
                "line": {"color": color, "width": 2},
                "symbol": [described[name][1] for name in names for _ in idx],
            },
        }
    )
    return traces


def _polyline(points: np.ndarray, color, dash, name, group, digits, legend) -> Dict:
    """Polylines through points[k, 0], points[k, 1], ... for each k, gaps between them."""
    k, m, _ = points.shape
    padded = np.full((k, m + 1, 3), np.nan)
    padded[:, :m] = points
    flat = padded.reshape(-1, 3)
    return {
        "type": "scatter3d",
        "mode": "lines",
        "name": name,
        "legendgroup": group,
        "showlegend": legend,
        "hoverinfo": "skip",
        "opacity": 0.7,
        "line": {"color": color, "width": 2, "dash": dash},
        **{c: rounded(flat[:, j], digits) for j, c in enumerate("xyz")},
    }


def _gap_trace(name, frame, robot_end, tracker_end, drawn, rot, trans, unit, digits) -> Dict:
    segments = _segments(robot_end, tracker_end, digits)
    hover = [
        f"measurement {m}: the two {frame} frames differ by {r:.3g} deg, {t:.3g} {unit}"
        for m, r, t in zip(drawn, rot, trans)
    ]
    return {
        "type": "scatter3d",
        "mode": "lines",
        "hoverinfo": "text",
        "hovertext": [h for h in hover for _ in range(3)],
        "name": name,
        "line": {"color": GAP_COLOR, "width": 9},
        **segments,
    }


def _legend_only(name: str, line: Optional[str] = None, symbol: Optional[str] = None) -> Dict:
    """A legend entry explaining a line style or an origin symbol (no data)."""
    trace: Dict[str, Any] = {
        "type": "scatter3d",
        "name": name,
        "x": [None],
        "y": [None],
        "z": [None],
        "hoverinfo": "skip",
    }
    if line is not None:
        trace.update(mode="lines", line={"color": "#777777", "width": 2, "dash": line})
    else:
        trace.update(mode="markers", marker={"color": "#777777", "size": 8, "symbol": symbol})
    return trace


# --- residuals ---------------------------------------------------------------------


def residual_figure(reg, labels, unit: str, model: ChainModel = HYBRID) -> Dict:
    """Bars per measurement: rotation (deg), translation, and the outlier statistic."""
    n = len(labels)
    rot, trans = np.asarray(reg.rotation_residuals_deg), np.asarray(reg.translation_residuals)
    panels = [("rotation residual (deg)", rot), (f"translation residual ({unit})", trans)]
    std, outliers = screened(reg)
    if std is not None:
        panels.append(("standardised residual (noise sigmas)", np.asarray(std)))
    rows = len(panels)
    traces: List[Dict[str, Any]] = []
    layout: Dict[str, Any] = {
        "height": 240 * rows + 80,
        "barmode": "overlay",
        "bargap": 0.15,
        "margin": {"t": 60, "l": 70, "r": 20, "b": 50},
        "legend": {"orientation": "h", "y": 1.0, "yanchor": "bottom", "x": 0.0},
    }

    measurements = np.arange(n)
    for r, (title, values) in enumerate(panels):
        axis = "" if r == 0 else str(r + 1)
        top = 1.0 - r / rows
        layout[f"yaxis{axis}"] = {
            "title": {"text": title},
            "domain": [top - 1.0 / rows + 0.06, top],
        }
        median = float(np.median(values))
        if median > 0.0 and values.min() > 0.0 and values.max() > LOG_SCALE_RATIO * median:
            layout[f"yaxis{axis}"]["type"] = "log"  # a few gross errors would flatten the rest
        else:
            layout[f"yaxis{axis}"]["rangemode"] = "tozero"
        layout[f"xaxis{axis}"] = {"anchor": f"y{axis}", "showticklabels": r == rows - 1}
        if r:
            layout[f"xaxis{axis}"]["matches"] = "x"  # zoom all panels together
        digits = decimals_for(float(np.max(values)) if values.size else 1.0)
        for kind in LOCK_KINDS:
            idx = measurements[labels == kind]
            if idx.size:
                traces.append(
                    {
                        "type": "bar",
                        "x": idx.tolist(),
                        "y": rounded(values[idx], digits),
                        "marker": {"color": GROUP_COLORS[kind]},
                        "name": model.groups[kind],
                        "legendgroup": kind,
                        "showlegend": r == 0,
                        "xaxis": f"x{axis}",
                        "yaxis": f"y{axis}",
                        "hovertemplate": f"measurement %{{x}}<br>{title}: %{{y}}"
                        f"<extra>{model.groups[kind]}</extra>",
                    }
                )
        if outliers:
            out = list(outliers)
            traces.append(
                {
                    "type": "scatter",
                    "mode": "markers",
                    "x": out,
                    "y": rounded(values[out], digits),
                    "name": "flagged outlier",
                    "legendgroup": "outliers",
                    "showlegend": r == 0,
                    "marker": {"symbol": "x", "size": 11, "color": "#d00000", "line": {"width": 1}},
                    "xaxis": f"x{axis}",
                    "yaxis": f"y{axis}",
                    "hovertemplate": "measurement %{x}: flagged as an outlier<extra></extra>",
                }
            )
    layout["xaxis" + ("" if rows == 1 else str(rows))]["title"] = {"text": "measurement"}
    pn = getattr(reg, "pn", None)
    chi_square = pn.outlier_chi_square if pn is not None else None
    if std is not None and chi_square is not None:
        # The core flags a measurement when its standardised residual squared exceeds
        # chi_square; on the plotted norm the threshold is its square root.
        threshold = math.sqrt(float(chi_square))
        axis = str(rows)
        traces.append(
            {
                "type": "scatter",
                "mode": "lines",
                "x": [-0.5, n - 0.5],
                "y": [threshold] * 2,
                "name": f"outlier threshold {threshold:.3g} (chi-square, 6 dof, 99.9 %)",
                "line": {"color": "#d00000", "dash": "dash", "width": 1.5},
                "xaxis": f"x{axis}",
                "yaxis": f"y{axis}",
                "hoverinfo": "name",
            }
        )
    return {"data": traces, "layout": layout}
