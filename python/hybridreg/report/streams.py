"""The report's time plot of continuous logs: each stream's angular speed on the tracker's
clock before and after its clock offset, the still segments found and the readings used.

When one device moves and the others are locked the marker turns exactly as fast as that
device, so after the right offset its curve lies on the tracker's; a lag between them that
stays is a clock offset the association did not remove.
"""

from __future__ import annotations

from typing import Any, Dict, List

import numpy as np

from hybridreg.report.html import esc

TIMELINE_ID = "stream-timeline"
_COLOURS = {"tracker": "#444444", "serial": "#1f77b4", "parallel": "#d62728"}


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
    page.add(page.figure(timeline_figure(data), TIMELINE_ID))
