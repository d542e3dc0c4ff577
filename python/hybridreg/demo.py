"""The paper's Section 5 simulation study, as ``hybridreg demo`` runs it.

For noise of 0, 0.5, 1 and 2 % (the paper's relative protocol, see
:func:`hybridreg.simulate`), many seeded trials of 20 measurements (10 with
the parallel manipulator locked, 10 with the serial robot locked), each solved
by D-K, by PN with the paper's unweighted cost (eq. 10), by PN with
variance-component weighting and by PN ml (the default). Reports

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
import time
import warnings
from collections import Counter
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from hybridreg import _core
from hybridreg.io.rotations import rotation_angles_deg
from hybridreg.simulate import simulate

NOISE_PERCENTS = (0.0, 0.5, 1.0, 2.0)
# Table I of the paper: average computation time (ms), MATLAB on a 3.2 GHz
# Core i5-650, 100 runs per noise level.
PAPER_TIME_MS = {"dk": (629.6, 720.0, 668.2, 698.5), "pn": (409.0, 5404.9, 15112.2, 24880.6)}
DEFAULT_TRIALS = 100
FAST_TRIALS = 4
DEFAULT_OUT = "hybridreg-demo"
N_PARALLEL_LOCKED = 10
N_SERIAL_LOCKED = 10
# Solutions compared: the truth, D-K, PN as in the paper, PN as hybridreg does it, and
# the lock-structure maximum-likelihood PN with the study's (relative) noise model.
SOLUTIONS = ("nominal", "dk", "pn_paper", "pn_auto", "pn_ml")
METHODS = SOLUTIONS[1:]
# Also timed: PN with the paper's cost from the paper's random multistart (the
# protocol behind its Table I); its minimum is compared with PN (paper)'s.
MULTISTART = "pn_multistart"
# Costs (eq. 10) of two solves agree when they differ by less than this
# fraction (plus MINIMUM_AGREEMENT_ABS for noise-free data at round-off).
MINIMUM_AGREEMENT = 1e-6
MINIMUM_AGREEMENT_ABS = 1e-12
LABELS = {
    "nominal": "Nominal",
    "dk": "D-K",
    "pn_paper": "PN (paper)",
    "pn_auto": "PN (auto)",
    "pn_ml": "PN (ml)",
    MULTISTART: "PN (paper), multistart",
}
# What the "Nominal" box is, printed under Figs. 4 and 5.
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
REPORT_FILE = "report.html"


def frobenius_to_deg(r):
    """Rotation residual ||R_1 - R_2||_F as the angle between them, degrees.

    Odd and monotone over [-2 sqrt 2, 2 sqrt 2], so that a plot's degree axis
    (which maps the whole axis range, margins below 0 included) stays exact.
    """
    r = np.asarray(r, dtype=float)
    return _core.frobenius_to_deg(r.reshape(-1)).reshape(r.shape)


def deg_to_frobenius(deg):
    deg = np.asarray(deg, dtype=float)
    return _core.deg_to_frobenius(deg.reshape(-1)).reshape(deg.shape)


def ground_truth_errors(
    X, Y, Z, X_true, Y_true, Z_true, translational: bool = False
) -> Dict[str, Tuple[float, float]]:
    """Rotation (deg) and translation (length unit) error of X, Y and Z.

    With a purely translational parallel manipulator ``X Trans(g)``,
    ``Z Trans(g)`` fit the data for any ``g``: the ``g`` that maps X's
    translation onto the truth is applied to X and Z first, so the
    translation errors measure only what the data determine.
    """
    X, Z = np.asarray(X, dtype=float), np.asarray(Z, dtype=float)
    if translational:
        g = X[:3, :3].T @ (X_true[:3, 3] - X[:3, 3])
        shift = np.eye(4)
        shift[:3, 3] = g
        X, Z = X @ shift, Z @ shift
    out = {}
    for name, T, T0 in (("X", X, X_true), ("Y", Y, Y_true), ("Z", Z, Z_true)):
        rot = float(rotation_angles_deg(T0[:3, :3], np.asarray(T)[:3, :3]))
        out[name] = (rot, float(np.linalg.norm(np.asarray(T)[:3, 3] - T0[:3, 3])))
    return out


@dataclass
class Runs:
    """One solution (nominal or a method) at one noise level, over all trials."""

    times_s: List[float] = field(default_factory=list)
    rotation: List[np.ndarray] = field(default_factory=list)  # ||R||_F per measurement
    translation: List[np.ndarray] = field(default_factory=list)
    errors: List[np.ndarray] = field(default_factory=list)  # (3, 2): X, Y, Z x (deg, mm)
    iterations: List[int] = field(default_factory=list)
    costs: List[float] = field(default_factory=list)  # eq. (10) per trial
    not_converged: int = 0
    failures: List[str] = field(default_factory=list)
    warnings: Counter = field(default_factory=Counter)

    def pooled(self, name: str) -> np.ndarray:
        values = getattr(self, name)
        return np.concatenate(values) if values else np.zeros(0)


@dataclass
class Study:
    trials: int
    seed: int
    noise_percents: Tuple[float, ...]
    runs: Dict[Tuple[float, str], Runs]
    wall_time_s: float = 0.0

    def get(self, noise: float, solution: str) -> Runs:
        return self.runs[(noise, solution)]


class Progress:
    """A one-line progress bar on a terminal (stderr); silent otherwise."""

    def __init__(self, total: int, stream=None, enabled: Optional[bool] = None):
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = bool(isatty and isatty()) if enabled is None else enabled
        self.total = max(total, 1)
        self.done = 0
        self.began = time.perf_counter()

    def step(self, label: str) -> None:
        self.done += 1
        if not self.enabled:
            return
        width = 30
        filled = int(width * self.done / self.total)
        elapsed = time.perf_counter() - self.began
        eta = elapsed / self.done * (self.total - self.done)
        bar = "#" * filled + "-" * (width - filled)
        self.stream.write(
            f"\r  [{bar}] {self.done}/{self.total} {label:<12}{elapsed:4.0f} s, ~{eta:3.0f} s left "
        )
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\r" + " " * 79 + "\r")
            self.stream.flush()


def _solve(run: Runs, solver: Callable, errors_of: Callable) -> None:
    began = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            reg = solver()
        except ValueError as exc:
            run.failures.append(str(exc))
            return
    run.times_s.append(time.perf_counter() - began)
    for w in caught:
        run.warnings[w.category.__name__] += 1
    run.rotation.append(np.asarray(reg.rotation_residuals))
    run.translation.append(np.asarray(reg.translation_residuals))
    run.errors.append(errors_of(reg.X, reg.Y, reg.Z))
    run.iterations.append(int(reg.iterations))
    run.costs.append(float(reg.cost))
    if not reg.converged:
        run.not_converged += 1


def run_study(
    trials: int = DEFAULT_TRIALS,
    seed: int = 0,
    noise_percents: Sequence[float] = NOISE_PERCENTS,
    progress: Optional[Progress] = None,
) -> Study:
    """Run the study: ``trials`` seeded simulations per noise level.

    Trial ``t`` uses ``seed + t`` at every noise level, so the levels share
    their nominal data (the noise is drawn after it) and differ in noise only.
    """
    from hybridreg.dk import solve_dk
    from hybridreg.pn import solve_pn

    runs = {(p, s): Runs() for p in noise_percents for s in SOLUTIONS + (MULTISTART,)}
    began = time.perf_counter()
    for p in noise_percents:
        for t in range(trials):
            sim = simulate(
                N_PARALLEL_LOCKED, N_SERIAL_LOCKED, noise_percent=p, noise_on="ABC", seed=seed + t
            )

            def errors_of(X, Y, Z, sim=sim):
                e = ground_truth_errors(X, Y, Z, sim.X, sim.Y, sim.Z)
                return np.array([e["X"], e["Y"], e["Z"]])

            residuals = _core.compute_residuals(sim.A, sim.B, sim.C, sim.X, sim.Y, sim.Z)
            nominal = runs[(p, "nominal")]
            nominal.costs.append(residuals.cost)
            nominal.rotation.append(np.array(residuals.rotation))
            nominal.translation.append(np.array(residuals.translation))
            nominal.errors.append(np.zeros((3, 2)))
            args = (sim.A, sim.B, sim.C)
            _solve(runs[(p, "dk")], lambda: solve_dk(*args, fixed=sim.fixed), errors_of)
            _solve(
                runs[(p, "pn_paper")],
                lambda: solve_pn(*args, fixed=sim.fixed, weighting="paper", seed=seed + t),
                errors_of,
            )
            _solve(
                runs[(p, "pn_auto")],
                lambda: solve_pn(*args, fixed=sim.fixed, weighting="auto", seed=seed + t),
                errors_of,
            )
            _solve(
                runs[(p, "pn_ml")],
                lambda: solve_pn(
                    *args, fixed=sim.fixed, weighting="ml", noise_model="relative", seed=seed + t
                ),
                errors_of,
            )
            _solve(
                runs[(p, MULTISTART)],
                lambda: solve_pn(
                    *args, fixed=sim.fixed, init="multistart", weighting="paper", seed=seed + t
                ),
                errors_of,
            )
            if progress is not None:
                progress.step(f"noise {p:g} %")
    return Study(trials, seed, tuple(noise_percents), runs, time.perf_counter() - began)


# --- tables ---------------------------------------------------------------------


def _noise_header(noise_percents) -> List[str]:
    return ["No noise" if p == 0 else f"{p:g} %" for p in noise_percents]


def _fmt(value: float, width: int = 9) -> str:
    if not np.isfinite(value):
        return f"{'-':>{width}}"
    if value != 0.0 and (abs(value) < 1e-3 or abs(value) >= 1e5):
        return f"{value:>{width}.2e}"
    return f"{value:>{width}.4g}"


def _fmt_ms(value: float, width: int = 11) -> str:
    if not np.isfinite(value):
        return f"{'-':>{width}}"
    return f"{value:>{width}.1f}" if value >= 100.0 else f"{value:>{width}.3f}"


def _multistart_agreement(study: Study, noise: float) -> Tuple[int, int]:
    """Trials where the multistart and the D-K start reach the same cost."""
    ms, dk = study.get(noise, MULTISTART), study.get(noise, "pn_paper")
    if len(ms.costs) != len(dk.costs):  # a failure somewhere: no pairing
        return 0, 0
    agree = sum(
        abs(a - b) <= MINIMUM_AGREEMENT * max(a, b) + MINIMUM_AGREEMENT_ABS
        for a, b in zip(ms.costs, dk.costs)
    )
    return int(agree), len(ms.costs)


def format_report(study: Study) -> str:
    """The three tables (a), (b), (c) as plain text."""
    P = study.noise_percents
    lines = []
    n = N_PARALLEL_LOCKED + N_SERIAL_LOCKED
    lines.append(
        f"hybridreg demo: the paper's Section 5 study, {study.trials} trials per noise "
        f"level, seeds {study.seed}..{study.seed + study.trials - 1}"
    )
    lines.append(
        f"  {n} measurements per trial ({N_PARALLEL_LOCKED} with the parallel manipulator "
        f"locked, {N_SERIAL_LOCKED} with the serial robot locked), 6-DOF parallel "
        "manipulator, mm"
    )
    lines.append(
        "  noise: normal, std = 0.5/1/2 % of each nominal value (rotation angle, axis "
        "components, translation components) on A, B and C"
    )
    lines.append(
        "  PN (paper): the paper's unweighted cost, eq. (10); PN (auto): variance-"
        "component weighting; PN (ml): hybridreg's default, lock-structure maximum "
        "likelihood, here with the relative noise model; all start from D-K;"
    )
    lines.append(
        "  PN (paper), multistart: the paper's cost from the paper's random starts "
        "(its Table I protocol)"
    )
    lines.append("")
    head = "".join(f"{h:>11}" for h in _noise_header(P))
    lines.append(
        "(a) Mean solve time per trial, ms (Table I): wall time of the Python call "
        '("from D-K" includes the D-K solve);'
    )
    lines.append("    the paper's: MATLAB on a 3.2 GHz Core i5-650 (2010)")
    lines.append(f"  {'':34}{head}")
    rows = [
        ("D-K", "dk", "dk", "D-K"),
        ("PN (paper) from D-K", "pn_paper", None, None),
        ("PN (paper) multistart", MULTISTART, "pn", "PN multistart"),
        ("PN (auto) from D-K", "pn_auto", None, None),
        ("PN (ml) from D-K", "pn_ml", None, None),
    ]
    for label, key, paper, paper_label in rows:
        ours = [
            np.mean(study.get(p, key).times_s) * 1e3 if study.get(p, key).times_s else np.nan
            for p in P
        ]
        lines.append(f"  {label + ', hybridreg':34}" + "".join(_fmt_ms(v) for v in ours))
        if paper is not None:
            theirs = [
                PAPER_TIME_MS[paper][NOISE_PERCENTS.index(p)] if p in NOISE_PERCENTS else np.nan
                for p in P
            ]
            lines.append(
                f"  {paper_label + ', paper (MATLAB)':34}" + "".join(_fmt_ms(v) for v in theirs)
            )
    lines.append("")
    lines.append(
        f"(b) Residuals of all {n} x {study.trials} measurements per noise level "
        "(Figs. 4 and 5): mean, min, max"
    )
    lines.append(
        f"  {'noise':>8}  {'solution':<11}{'||R|| mean':>11}{'min':>10}{'max':>10}"
        f"{'(deg mean)':>11}{'|T| mean':>11}{'min':>10}{'max':>10}  mm"
    )
    for p in P:
        for s in SOLUTIONS:
            run = study.get(p, s)
            rot, trans = run.pooled("rotation"), run.pooled("translation")
            label = _noise_header([p])[0] if s == "nominal" else ""
            if rot.size == 0:
                lines.append(f"  {label:>8}  {LABELS[s]:<11}  (no solution)")
                continue
            lines.append(
                f"  {label:>8}  {LABELS[s]:<11}{_fmt(rot.mean(), 11)}{_fmt(rot.min(), 10)}"
                f"{_fmt(rot.max(), 10)}{_fmt(float(frobenius_to_deg(rot).mean()), 11)}"
                f"{_fmt(trans.mean(), 11)}{_fmt(trans.min(), 10)}{_fmt(trans.max(), 10)}"
            )
    lines.append("")
    lines.append(f"(c) Ground-truth errors, median over {study.trials} trials (not in the paper)")
    lines.append(
        f"  {'noise':>8}  {'method':<11}"
        + "".join(f"{name + ' ' + unit:>9}" for name in "XYZ" for unit in ("deg", "mm"))
    )
    for p in P:
        for s in METHODS:
            run = study.get(p, s)
            label = _noise_header([p])[0] if s == METHODS[0] else ""
            if not run.errors:
                lines.append(f"  {label:>8}  {LABELS[s]:<11}  (no solution)")
                continue
            med = np.median(np.stack(run.errors), axis=0)
            lines.append(
                f"  {label:>8}  {LABELS[s]:<11}"
                + "".join(_fmt(med[k, u]) for k in range(3) for u in range(2))
            )
    notes = []
    agreement = [(_noise_header([p])[0], *_multistart_agreement(study, p)) for p in P]
    agreement = [(name, a, t) for name, a, t in agreement if t]
    if agreement:
        notes.append(
            "PN (paper) from the paper's random multistart reached the D-K-started "
            f"minimum (eq. 10 within {MINIMUM_AGREEMENT:g}) in "
            + ", ".join(f"{a}/{t} ({name})" for name, a, t in agreement)
            + " trials"
        )
    for p in P:
        for s in METHODS + (MULTISTART,):
            run = study.get(p, s)
            if run.failures:
                notes.append(
                    f"{LABELS[s]} at {_noise_header([p])[0]}: {len(run.failures)} "
                    f"trial(s) failed, e.g. {run.failures[0]}"
                )
            if run.not_converged:
                notes.append(
                    f"{LABELS[s]} at {_noise_header([p])[0]}: {run.not_converged} "
                    "trial(s) stopped without converging"
                )
            for category, count in sorted(run.warnings.items()):
                notes.append(f"{LABELS[s]} at {_noise_header([p])[0]}: {count} {category}(s)")
    if notes:
        lines.append("")
        lines.append("Notes")
        lines.extend(f"  {note}" for note in notes)
    return "\n".join(lines)


def study_to_json(study: Study) -> dict:
    """Summary numbers for programs (what the tables show, per noise level)."""
    out = {
        "trials": study.trials,
        "seed": study.seed,
        "wall_time_s": study.wall_time_s,
        "paper_time_ms": PAPER_TIME_MS,
        "levels": [],
    }
    for p in study.noise_percents:
        agree, total = _multistart_agreement(study, p)
        level = {
            "noise_percent": p,
            "multistart_agrees": {"trials": total, "agree": agree},
            "solutions": {},
        }
        for s in SOLUTIONS + (MULTISTART,):
            run = study.get(p, s)
            rot, trans = run.pooled("rotation"), run.pooled("translation")
            entry = {
                "solved": len(run.rotation),
                "failures": run.failures,
                "not_converged": run.not_converged,
                "warnings": dict(run.warnings),
            }
            if rot.size:
                entry.update(
                    {
                        "rotation_residual": {
                            "mean": float(rot.mean()),
                            "min": float(rot.min()),
                            "max": float(rot.max()),
                        },
                        "translation_residual": {
                            "mean": float(trans.mean()),
                            "min": float(trans.min()),
                            "max": float(trans.max()),
                        },
                    }
                )
            if s != "nominal" and run.times_s:
                med = np.median(np.stack(run.errors), axis=0)
                entry["mean_time_ms"] = float(np.mean(run.times_s) * 1e3)
                entry["median_errors"] = {
                    k: {"deg": float(med[i, 0]), "mm": float(med[i, 1])}
                    for i, k in enumerate("XYZ")
                }
            level["solutions"][s] = entry
        out["levels"].append(level)
    return out


# --- plots ----------------------------------------------------------------------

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

    from hybridreg.io.files import atomic_write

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
    from hybridreg.io.files import atomic_write, dumps_json

    os.makedirs(out_dir, exist_ok=True)
    written = [os.path.join(out_dir, "tables.txt"), os.path.join(out_dir, "results.json")]
    atomic_write(written[0], lambda f: f.write(report + "\n"))
    text = dumps_json(study_to_json(study))
    atomic_write(written[1], lambda f: f.write(text))
    if plots:
        written += write_plots(study, out_dir)
    if html:
        from hybridreg.study_report import write_study_report

        write_study_report(study, os.path.join(out_dir, REPORT_FILE), written)
        written.append(os.path.join(out_dir, REPORT_FILE))
    stream.write(report + "\n\n")
    stream.write(
        f"Wrote {', '.join(os.path.basename(w) for w in written)} to "
        f"{os.path.abspath(out_dir)}/ ({study.wall_time_s:.1f} s of solving)\n"
    )
    return study
