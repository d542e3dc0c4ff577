"""The study's box plots in the style of the paper's Figs. 4 and 5, as PNG files."""

from __future__ import annotations

import os
from typing import List, Sequence

import numpy as np

from hybridreg.study.tables import _noise_header
from hybridreg.study.trials import (
    LABELS,
    METHODS,
    N_PARALLEL_LOCKED,
    N_SERIAL_LOCKED,
    SOLUTIONS,
    Study,
    deg_to_frobenius,
    frobenius_to_deg,
)

NOMINAL_NOTE = (
    "Nominal: the residuals of the true X, Y, Z on the noisy data, i.e. what the "
    "noise alone leaves; a solution below it fits the noise. "
)
OFF_SCALE_NOTE = "Red ^n: n points above the top of the axis (clipped to keep the boxes readable)."
COLORS = {
    "nominal": "#9e9e9e",
    "dk": "#1f77b4",
    "pn_paper": "#d62728",
    "pn_auto": "#2ca02c",
    "pn_ml": "#9467bd",
}
PLOT_FILES = (
    "fig4_rotation_residuals.png",
    "fig5_translation_residuals.png",
    "ground_truth_errors.png",
)


FLIERS = {"marker": ".", "markersize": 2, "alpha": 0.4}
CLIP_FACTOR = 2.0


def _styled_boxplot(ax, data, positions, width: float, colors, mean_size: float) -> dict:
    """Box plots in the study's colours, the mean as a white diamond."""
    parts = ax.boxplot(
        data,
        positions=positions,
        widths=width,
        patch_artist=True,
        showmeans=True,
        flierprops=FLIERS,
        meanprops={
            "marker": "D",
            "markerfacecolor": "white",
            "markeredgecolor": "black",
            "markersize": mean_size,
        },
        medianprops={"color": "black"},
    )
    for patch, color in zip(parts["boxes"], colors):
        patch.set_facecolor(color)
        patch.set_alpha(0.85)
    return parts


def _boxes(ax, data: List[np.ndarray], keys: Sequence[str]) -> None:
    """Box plots (whiskers 1.5 IQR, points beyond) with the mean as a diamond."""
    positions = np.arange(len(data))
    present = [d if d.size else np.array([np.nan]) for d in data]
    parts = _styled_boxplot(ax, present, positions, 0.6, [COLORS[key] for key in keys], 4)
    ax.set_xticks(positions)
    ax.set_xticklabels([LABELS[k] for k in keys], rotation=30, ha="right")
    ax.grid(axis="y", alpha=0.3)
    _clip_far_points(ax, parts, data)


def _clip_far_points(ax, parts, data: List[np.ndarray]) -> None:
    """Keep the boxes readable: cut the y axis at CLIP_FACTOR x the highest
    whisker when single points lie far above it, and say how many."""
    whisker_tops = [max(w.get_ydata()) for w in parts["whiskers"]]
    finite = [w for w in whisker_tops if np.isfinite(w)]
    if not finite or max(finite) <= 0.0:
        return
    top = CLIP_FACTOR * max(finite)
    counts = [int(np.sum(d > top)) if d.size else 0 for d in data]
    if any(counts):
        ax.set_ylim(top=top)
        positions = [float(np.mean(box.get_xdata())) for box in parts["medians"]]
        for x, count in zip(positions, counts):
            if count:  # a mark at the top edge for the points off scale, with their number
                ax.annotate(
                    f"^{count}",
                    (x, top),
                    xytext=(0, -2),
                    textcoords="offset points",
                    ha="center",
                    va="top",
                    fontsize=7,
                    color="red",
                )


def pyplot():
    """matplotlib.pyplot on the Agg backend, or a ValueError saying how to get it."""
    try:
        import matplotlib
    except ImportError:
        message = (
            "plotting needs matplotlib, which is not installed: "
            "pip install 'hybridreg[demo]' (or matplotlib)"
        )
        raise ValueError(message) from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def write_plots(study: Study, out_dir: str) -> List[str]:
    """Figs. 4 and 5 analogues and a ground-truth error plot, as PNG files."""
    plt = pyplot()

    from hybridreg.io.writing import atomic_write

    os.makedirs(out_dir, exist_ok=True)
    P = study.noise_percents
    n = N_PARALLEL_LOCKED + N_SERIAL_LOCKED
    written = []

    def save(fig, name):
        path = os.path.join(out_dir, name)
        atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=110), binary=True)
        plt.close(fig)
        written.append(path)

    for name, what, ylabel, figure in (
        (PLOT_FILES[0], "rotation", "rotation residual ||R||", "Fig. 4"),
        (PLOT_FILES[1], "translation", "translation residual ||T|| (mm)", "Fig. 5"),
    ):
        fig, axes = plt.subplots(1, len(P), figsize=(3.2 * len(P), 4.2), squeeze=False)
        for ax, p in zip(axes[0], P):
            _boxes(ax, [study.get(p, s).pooled(what) for s in SOLUTIONS], SOLUTIONS)
            ax.set_ylim(bottom=0.0)  # residuals are norms
            ax.set_title("no noise" if p == 0 else f"noise {p:g} %")
            ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
            ax.set_ylabel(ylabel)
            if what == "rotation":
                sec = ax.secondary_yaxis("right", functions=(frobenius_to_deg, deg_to_frobenius))
                sec.set_ylabel("angle (deg)")
        fig.suptitle(
            f"{what.capitalize()} residuals of the nominal values and the D-K and PN "
            f"solutions ({figure} style; {n} measurements x {study.trials} trials; "
            "box: quartiles, whiskers: 1.5 IQR, diamond: mean)",
            fontsize=10,
        )
        fig.text(
            0.5,
            0.01,
            NOMINAL_NOTE + OFF_SCALE_NOTE,
            ha="center",
            va="bottom",
            fontsize=8,
            color="0.25",
        )
        fig.tight_layout(rect=(0, 0.05, 1, 1))
        save(fig, name)

    noisy = [p for p in P if p > 0.0]
    if noisy:
        fig, axes = plt.subplots(2, 3, figsize=(12, 6.5), squeeze=False)
        group_width = len(METHODS) + 1
        for j, target in enumerate("XYZ"):
            for u, unit in enumerate(("deg", "mm")):
                ax = axes[u][j]
                data, positions, colors = [], [], []
                for i, p in enumerate(noisy):
                    for m, s in enumerate(METHODS):
                        errs = study.get(p, s).errors
                        data.append(np.stack(errs)[:, j, u] if errs else np.array([np.nan]))
                        positions.append(i * group_width + m)
                        colors.append(COLORS[s])
                parts = _styled_boxplot(ax, data, positions, 0.7, colors, 3)
                _clip_far_points(ax, parts, data)
                ax.set_xticks([i * group_width + (len(METHODS) - 1) / 2 for i in range(len(noisy))])
                ax.set_xticklabels(_noise_header(noisy))
                ax.set_ylim(bottom=0.0)
                kind = "rotation" if unit == "deg" else "translation"
                ax.set_title(f"{target} {kind} error ({unit})")
                ax.grid(axis="y", alpha=0.3)
        handles = [plt.Rectangle((0, 0), 1, 1, color=COLORS[s], alpha=0.85) for s in METHODS]
        fig.legend(handles, [LABELS[s] for s in METHODS], loc="upper right", ncol=len(METHODS))
        fig.suptitle(
            f"Ground-truth errors of X, Y, Z over {study.trials} trials (not in the "
            "paper; without noise they are round-off)",
            fontsize=10,
            x=0.35,
        )
        fig.text(0.5, 0.01, OFF_SCALE_NOTE, ha="center", va="bottom", fontsize=8, color="0.25")
        fig.tight_layout(rect=(0, 0.03, 1, 0.95))
        save(fig, PLOT_FILES[2])
    return written
