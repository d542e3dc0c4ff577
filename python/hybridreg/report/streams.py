"""The report's time plot of continuous logs: each stream's angular speed on the tracker's
clock before and after its clock offset, the still segments found and the readings used.

When one device moves and the others are locked the marker turns exactly as fast as that
device, so after the right offset its curve lies on the tracker's; a lag between them that
stays is a clock offset the association did not remove.
"""

from __future__ import annotations

from typing import Any, Dict, List, Mapping, Optional

import numpy as np

from hybridreg.report.html import esc

TIMELINE_ID = "stream-timeline"
_COLOURS = {"tracker": "#444444", "serial": "#1f77b4", "parallel": "#d62728"}


def describe_offsets(
    seconds: Mapping[str, Optional[float]],
    std: Mapping[str, Optional[float]],
    how: Mapping[str, str],
) -> List[str]:
    """Each stream's clock offset to the tracker's in words, in ms with its error bar
    (``StreamDataset.time_offset``, ``time_offset_std``, ``time_offset_how``); the command
    line prints the same."""
    shown = []
    for name, offset in seconds.items():
        if offset is None:
            shown.append(f"{name} undetermined (not applied)")
        elif how[name] == "none":
            shown.append(f"{name} none")
        else:
            spread = std[name]
            bar = f" +- {spread * 1e3:.2g}" if spread is not None else ""
            shown.append(f"{name} {offset * 1e3:+.2f}{bar} ms ({how[name]})")
    return shown


def timeline_figure(data) -> Dict[str, Any]:
    """Angular speed (deg/s) against seconds from the tracker's first reading."""
    timeline = data.timeline
    start = float(timeline.speeds["tracker"][0][0])
    traces: List[Dict[str, Any]] = []
    for name, (times, speed) in timeline.speeds.items():
        offset = data.time_offset.get(name) or 0.0
        colour = _COLOURS.get(name, "#2ca02c")
        if offset:
            traces.append(
                {
                    "type": "scattergl",
                    "mode": "lines",
                    "name": f"{name}, stamps as logged",
                    "x": (times - start).tolist(),
                    "y": speed.tolist(),
                    "line": {"color": colour, "width": 1, "dash": "dot"},
                    "opacity": 0.6,
                }
            )
        shift = f" + {offset * 1e3:.2f} ms" if offset else ""
        traces.append(
            {
                "type": "scattergl",
                "mode": "lines",
                "name": f"{name}{shift}" if name != "tracker" else "tracker",
                "x": (times + offset - start).tolist(),
                "y": speed.tolist(),
                "line": {"color": colour, "width": 1.5},
            }
        )
    used = np.asarray(data.times) - start
    every = max(1, used.size // 2000)
    traces.append(
        {
            "type": "scattergl",
            "mode": "markers",
            "name": "measurements",
            "x": used[::every].tolist(),
            "y": [0.0] * used[::every].size,
            "marker": {"symbol": "line-ns-open", "size": 8, "color": "#2ca02c"},
        }
    )
    shapes = [
        {
            "type": "rect",
            "xref": "x",
            "yref": "paper",
            "x0": lo - start,
            "x1": hi - start,
            "y0": 0.0,
            "y1": 1.0,
            "fillcolor": "#2ca02c",
            "opacity": 0.12,
            "line": {"width": 0},
        }
        for lo, hi in timeline.still
    ]
    layout = {
        "height": 420,
        "margin": {"t": 40, "l": 70, "r": 20, "b": 50},
        "xaxis": {"title": {"text": "tracker time (s from its first reading)"}},
        "yaxis": {"title": {"text": "angular speed (deg/s)"}},
        "legend": {"orientation": "h", "y": 1.0, "yanchor": "bottom", "x": 0.0},
        "shapes": shapes,
    }
    return {"data": traces, "layout": layout}


def timeline_section(page, data) -> None:
    """Add the time plot of a StreamDataset of continuous logs to ``page``."""
    page.add('<h2 id="streams">The streams in time</h2>')
    page.add(
        f"<p>{esc(data.segments_reason)}. Each stream's angular speed on the tracker's clock: "
        "dotted as logged, solid after its clock offset; shaded: the still segments, each "
        "one measurement; ticks at the bottom: the measurements' times.</p>"
    )
    offsets = describe_offsets(data.time_offset, data.time_offset_std, data.time_offset_how)
    skipped = ", ".join(f"{name} {count}" for name, count in data.skipped.items())
    moving = (
        " (taken while a device moved: "
        + ", ".join(f"{name} {count}" for name, count in data.moving.items())
        + ")"
        if data.moving
        else ""
    )
    page.add(
        f"<p>{len(data)} measurements. Clock offset to the tracker: "
        f"{esc(', '.join(offsets) or 'none')}. Readings in no measurement: "
        f"{esc(skipped)}{esc(moving)}.</p>"
    )
    page.add(page.figure(timeline_figure(data), TIMELINE_ID))
