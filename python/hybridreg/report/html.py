"""Self-contained HTML pages with plotly figures (shared by the report modules).

A page embeds plotly.js once, inline, and refers to nothing outside itself, so it
opens offline and can be mailed as one file. plotly.js (4.8 MB) goes in gzip-compressed
and base64-encoded (2.0 MB; the browser unpacks it with DecompressionStream, in every
browser since 2023): a report of 3000 measurements would otherwise exceed 4 MB on the
library alone. Each figure is its JSON, drawn once plotly.js is unpacked.
"""

from __future__ import annotations

import base64
import functools
import gzip
import html
import json
import math
from typing import Any, Dict, Iterable, List, Optional, Sequence, Tuple

import numpy as np

from hybridreg.io.writing import atomic_write

# The figures' interactive tool bar, without the links to plotly's web site.
PLOTLY_CONFIG = {
    "displaylogo": False,
    "responsive": True,
    "modeBarButtonsToRemove": ["sendDataToCloud"],
}
CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif;
       margin: 0 auto; max-width: 1280px; padding: 0 16px 32px; color: #222; }
h1 { font-size: 1.45em; margin: 18px 0 4px; }
h2 { font-size: 1.15em; margin: 28px 0 6px; border-bottom: 1px solid #ccc; }
p, li { line-height: 1.4; }
table { border-collapse: collapse; margin: 6px 0 12px; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: right; vertical-align: top; }
th { background: #f2f2f2; } td.l, th.l { text-align: left; }
.verdict { padding: 8px 12px; border-radius: 4px; background: #eef5ee; border: 1px solid #9c9; }
.verdict.bad { background: #fbeeee; border-color: #d99; }
.warn { color: #8a1c00; }
.muted { color: #666; font-size: 0.9em; }
.swatch { display: inline-block; width: 0.9em; height: 0.9em; border-radius: 50%;
          vertical-align: -0.1em; margin-right: 3px; }
img { max-width: 100%; }
pre { background: #f7f7f7; padding: 8px; overflow-x: auto; font-size: 0.85em; }
"""


def plotly_io():
    """plotly.io, or a ValueError saying how to install plotly."""
    try:
        import plotly.io as pio
    except ImportError:
        raise ValueError(
            "the HTML report needs plotly, which is not installed: "
            "pip install 'hybridreg[report]' (or plotly)"
        ) from None
    return pio


# Unpacks plotly.js, then draws every figure of the page in order.
_LOADER_JS = """window.PlotlyConfig = {MathJaxConfig: 'local'};
(async () => {
  const figures = [...document.querySelectorAll('script[data-plotly-figure]')];
  if (typeof DecompressionStream === 'undefined') {
    for (const f of figures) document.getElementById(f.dataset.plotlyFigure).textContent =
      'This browser cannot unpack the embedded plotly.js (no DecompressionStream): ' +
      'open the page in a browser from 2023 or later.';
    return;
  }
  const packed = atob(document.getElementById('plotly-js-gzip').textContent.trim());
  const bytes = Uint8Array.from(packed, c => c.charCodeAt(0));
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream('gzip'));
  (0, eval)(await new Response(stream).text());
  const config = %s;
  for (const f of figures) {
    const fig = JSON.parse(f.textContent);
    await Plotly.newPlot(f.dataset.plotlyFigure, fig.data, fig.layout, config);
  }
})().catch(error => console.error('hybridreg report: ' + error));"""


@functools.lru_cache(maxsize=1)
def _packed_plotly_js() -> Tuple[str, str]:
    """(version, plotly.min.js gzip-compressed and base64-encoded), once per process."""
    from plotly.offline import get_plotlyjs, get_plotlyjs_version

    packed = gzip.compress(get_plotlyjs().encode("utf-8"), compresslevel=9, mtime=0)
    return get_plotlyjs_version(), base64.b64encode(packed).decode("ascii")


def _script_json(text: str) -> str:
    """JSON that can stand inside a <script> element."""
    return text.replace("</", "<\\/")


class Page:
    """An HTML page built section by section; plotly.js goes in once, at the end."""

    def __init__(self, title: str):
        self.title = title
        self.parts: List[str] = []
        self._pio = plotly_io()
        self._figures = 0

    def add(self, markup: str) -> None:
        self.parts.append(markup)

    def figure(self, fig: Dict[str, Any], div_id: str) -> str:
        """The markup of one figure (a dict of data and layout), validated by plotly."""
        self._figures += 1
        text = self._pio.to_json(fig, validate=True, remove_uids=False)
        height = fig.get("layout", {}).get("height")
        style = f"height:{height}px; width:100%;" if height else "width:100%;"
        return (
            f'<div id="{esc(div_id)}" class="plotly-graph-div" style="{style}"></div>\n'
            f'<script type="application/json" data-plotly-figure="{esc(div_id)}">'
            f"{_script_json(text)}</script>"
        )

    def write(self, path: str) -> None:
        scripts = ""
        if self._figures:
            version, packed = _packed_plotly_js()
            scripts = (
                f"<!-- plotly.js v{version} (MIT license), gzip-compressed and base64-encoded "
                "-->\n"
                f'<script type="application/octet-stream" id="plotly-js-gzip">{packed}</script>\n'
                f"<script>{_LOADER_JS % json.dumps(PLOTLY_CONFIG)}</script>\n"
            )
        text = (
            '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f"<title>{html.escape(self.title)}</title>\n<style>{CSS}</style>\n</head>\n"
            "<body>\n" + "\n".join(self.parts) + "\n" + scripts + "</body>\n</html>\n"
        )
        atomic_write(path, lambda f: f.write(text))


def esc(value: Any) -> str:
    return html.escape(str(value))


def table(head: Sequence[str], rows: Iterable[Sequence[Any]], left: int = 1) -> str:
    """An HTML table; the first ``left`` columns are left-aligned. Cells are escaped."""

    def cell(tag, i, value):
        cls = ' class="l"' if i < left else ""
        return f"<{tag}{cls}>{esc(value)}</{tag}>"

    out = ["<table>", "<tr>" + "".join(cell("th", i, h) for i, h in enumerate(head)) + "</tr>"]
    for row in rows:
        out.append("<tr>" + "".join(cell("td", i, v) for i, v in enumerate(row)) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def rounded(values, digits: int) -> List[Optional[float]]:
    """Values rounded to ``digits`` decimals as a JSON-ready list (NaN/inf as None).

    Rounding keeps the embedded data small: plotly would otherwise write 17 digits.
    """
    a = np.round(np.asarray(values, dtype=float), digits)
    return [float(v) if math.isfinite(v) else None for v in a.ravel()]


def decimals_for(scale: float, significant: int = 4) -> int:
    """Decimals that keep ``significant`` digits of numbers of magnitude ``scale``."""
    if not (math.isfinite(scale) and scale > 0.0):
        return significant
    return max(0, significant - 1 - int(math.floor(math.log10(scale))))


def fmt(value: float, digits: int = 4) -> str:
    """A number with ``digits`` significant digits; inf as 'undetermined'."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    if math.isinf(value):
        return "undetermined"
    return f"{value:.{digits}g}"
