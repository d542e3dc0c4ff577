"""The paper's Section 5 study (``hybridreg demo --report``) as one HTML page.

The Table I analogue as a table, Figs. 4 and 5 as interactive box plots, each
followed by the demo's PNG of it (embedded as a data: URI, so the page stays one
file), and the demo's text tables.
"""

from __future__ import annotations

import base64
import os
from typing import Dict, List, Sequence

import numpy as np

from hybridreg.report.html import Page, esc, table
from hybridreg.study import plots, tables, trials

SIGNIFICANT = 4  # digits kept of each residual embedded in the box plots


def significant(values, digits: int = SIGNIFICANT) -> List[float]:
    """Values rounded to ``digits`` significant digits, as a JSON-ready list."""
    a = np.asarray(values, dtype=float)
    with np.errstate(divide="ignore"):
        exponent = np.where(a != 0.0, np.floor(np.log10(np.abs(a))), 0.0)
    scale = 10.0 ** (digits - 1 - exponent)
    return (np.round(a * scale) / scale).tolist()


def _noise_label(p: float) -> str:
    return "No noise" if p == 0 else f"{p:g} %"


def write_study_report(study, path: str, figures: Sequence[str] = ()) -> None:
    """Write the study ``study`` (from :func:`hybridreg.study.trials.run_study`) to ``path``;
    ``figures`` are the demo's PNG files, shown beside the interactive plots."""
    pngs = {os.path.basename(f): f for f in figures}
    page = Page(
        f"hybridreg demo: the paper's Section 5 study, {study.trials} trials per noise level"
    )
    page.add(f"<h1>{esc(page.title)}</h1>")
    header, _, _ = tables.format_report(study).partition("\n\n")
    page.add(f"<pre>{esc(header)}</pre>")
    page.add('<h2 id="table1">Mean solve time per trial, ms (Table I analogue)</h2>')
    page.add(_time_table(study))
    for figure_no, what, unit, png in (
        (4, "rotation", "||R||_F", plots.PLOT_FILES[0]),
        (5, "translation", "||T|| (mm)", plots.PLOT_FILES[1]),
    ):
        page.add(f'<h2 id="fig{figure_no}">Fig. {figure_no}: {what} residuals</h2>')
        box = page.figure(_boxes(study, what, unit, figure_no), f"fig{figure_no}")
        page.add(box)
        page.add(
            f'<p class="muted">The same as the demo\'s {esc(png)}:</p>' + _image(pngs.get(png))
        )
    if plots.PLOT_FILES[2] in pngs:
        page.add('<h2 id="errors">Ground-truth errors (not in the paper)</h2>')
        page.add(_image(pngs[plots.PLOT_FILES[2]]))
    page.add('<h2 id="tables">All tables</h2>')
    page.add(f"<pre>{esc(tables.format_report(study))}</pre>")
    page.write(path)


def _time_table(study) -> str:
    levels = study.noise_percents
    rows = []
    for label, key, paper in (
        ("D-K", "dk", "dk"),
        ("PN (paper) from D-K", "pn_paper", None),
        ("PN (paper), multistart", trials.MULTISTART, "pn"),
        ("PN (auto) from D-K", "pn_auto", None),
        ("ML from D-K", "pn_ml", None),
    ):
        times = [study.get(p, key).times_s for p in levels]
        rows.append(
            [f"{label}, hybridreg"] + [f"{np.mean(t) * 1e3:.3g}" if t else "n/a" for t in times]
        )
        if paper is not None:
            theirs = [
                trials.PAPER_TIME_MS[paper][trials.NOISE_PERCENTS.index(p)]
                if p in trials.NOISE_PERCENTS
                else None
                for p in levels
            ]
            rows.append(
                [f"{label}, paper (MATLAB, 3.2 GHz Core i5-650)"]
                + ["n/a" if t is None else f"{t:.4g}" for t in theirs]
            )
    return table(["method"] + [_noise_label(p) for p in levels], rows)


def _boxes(study, what: str, unit: str, figure_no: int) -> Dict:
    """One panel per noise level, one box per solution, like the paper's figure."""
    levels = study.noise_percents
    traces: List[Dict] = []
    layout: Dict = {
        "height": 460,
        "margin": {"t": 70, "l": 60, "r": 10, "b": 90},
        "showlegend": False,
        "title": {
            "text": (
                f"Fig. {figure_no} style: {what} residuals, {study.trials} trials; "
                "box: quartiles, whiskers 1.5 IQR, dashed: mean"
            ),
            "x": 0.5,
            "font": {"size": 13},
        },
        "annotations": [],
    }
    width = 1.0 / len(levels)
    for k, p in enumerate(levels):
        axis = "" if k == 0 else str(k + 1)
        layout[f"xaxis{axis}"] = {
            "domain": [k * width + 0.02, (k + 1) * width - 0.02],
            "anchor": f"y{axis}",
            "tickangle": -30,
        }
        layout[f"yaxis{axis}"] = {
            "anchor": f"x{axis}",
            "exponentformat": "e",
            "title": {"text": unit if k == 0 else ""},
        }
        layout["annotations"].append(
            {
                "text": _noise_label(p),
                "showarrow": False,
                "xref": "paper",
                "yref": "paper",
                "y": 1.04,
                "x": (k + 0.5) * width,
                "xanchor": "center",
            }
        )
        for s in trials.SOLUTIONS:
            values = study.get(p, s).pooled(what)
            traces.append(
                {
                    "type": "box",
                    "y": significant(values),
                    "name": trials.LABELS[s],
                    "marker": {"color": plots.COLORS[s], "size": 3},
                    "boxmean": True,
                    "boxpoints": "outliers",
                    "xaxis": f"x{axis}",
                    "yaxis": f"y{axis}",
                }
            )
    return {"data": traces, "layout": layout}


def _image(path) -> str:
    if path is None:
        return '<p class="muted">(no PNG: the demo ran with --no-plots)</p>'
    with open(path, "rb") as f:
        data = base64.b64encode(f.read()).decode("ascii")
    return f'<img alt="{esc(os.path.basename(path))}" src="data:image/png;base64,{data}">'
