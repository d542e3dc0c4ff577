"""The paper's Section 5 simulation study, as ``hybridreg demo`` runs it.

For noise of 0, 0.5, 1 and 2 % (the paper's relative protocol, see
:func:`hybridreg.simulate`), many seeded trials of 20 measurements (10 with
the parallel manipulator locked, 10 with the serial robot locked), each solved
by D-K, by PN with the paper's unweighted cost (eq. 10), by PN with
variance-component weighting and by ML (hybridreg.solve, the recommended). Reports

(a) the mean solve time per method and noise level beside the paper's
    MATLAB figures (Table I),
(b) the residual statistics behind Figs. 4 and 5: mean, min and max of the
    rotation residual ``||R||_F`` and of the translation residual for the
    nominal X, Y, Z and for each method,
(c) the ground-truth errors of X, Y and Z per method (not in the paper),

and draws box plots in the style of Figs. 4 and 5.
"""

from __future__ import annotations

import os
import sys

from hybridreg.study.plots import pyplot, write_plots
from hybridreg.study.tables import format_report, study_to_json
from hybridreg.study.trials import DEFAULT_TRIALS, NOISE_PERCENTS, Progress, Study, run_study

DEFAULT_OUT = "hybridreg-demo"
REPORT_FILE = "report.html"


def run(
    trials: int = DEFAULT_TRIALS,
    seed: int = 0,
    out_dir: str = DEFAULT_OUT,
    plots: bool = True,
    stream=None,
    progress_stream=None,
    html: bool = False,
) -> Study:
    """The whole demo: study, tables on ``stream``, files into ``out_dir``
    (with ``html``, also the whole study as one HTML page, REPORT_FILE)."""
    stream = sys.stdout if stream is None else stream
    if plots:
        pyplot()  # fail before the study, not after it
    if html:
        from hybridreg.report.html import plotly_io

        plotly_io()
    progress = Progress(trials * len(NOISE_PERCENTS), stream=progress_stream)
    try:
        study = run_study(trials, seed, progress=progress)
    finally:
        progress.close()
    report = format_report(study)
    from hybridreg.io.writing import atomic_write, dumps_json

    os.makedirs(out_dir, exist_ok=True)
    written = [os.path.join(out_dir, "tables.txt"), os.path.join(out_dir, "results.json")]
    atomic_write(written[0], lambda f: f.write(report + "\n"))
    text = dumps_json(study_to_json(study))
    atomic_write(written[1], lambda f: f.write(text))
    if plots:
        written += write_plots(study, out_dir)
    if html:
        from hybridreg.study.page import write_study_report

        write_study_report(study, os.path.join(out_dir, REPORT_FILE), written)
        written.append(os.path.join(out_dir, REPORT_FILE))
    stream.write(report + "\n\n")
    stream.write(
        f"Wrote {', '.join(os.path.basename(w) for w in written)} to "
        f"{os.path.abspath(out_dir)}/ ({study.wall_time_s:.1f} s of solving)\n"
    )
    return study
