"""The HTML report of a registration: the chain in 3D, the residuals, the answer.

``hybridreg.write_report(registration, A, B, C, path)`` writes one self-contained HTML
file (plotly.js inline, nothing loaded from elsewhere) that a user opens offline
to check a registration by eye: do both sides of the chain, ``A_i X`` (what the
tracker sees) and ``Y B_i Z C_i`` (what the robots' kinematics say), land on each
other? A stream given inverted or a wrong frame mapping shows as the two sides
apart, even where the residual numbers alone look plausible.

Every statistic shown comes from the Registration (residuals, outliers, error
bars, observability, noise); the input summary only describes the ranges of the
given poses.
"""

from __future__ import annotations

import math
from typing import Any, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from hybridreg.hand_eye import HandEyeRegistration
from hybridreg.io.rotations import pose_to_translation_quaternion
from hybridreg.io.units import check_length_unit, unit_label, with_unit
from hybridreg.report.figures import (
    AXIS_COLORS,
    chain_figure,
    drawn_measurements,
    residual_figure,
    screened,
)
from hybridreg.report.html import Page, decimals_for, esc, fmt, table
from hybridreg.report.models import HAND_EYE, HYBRID, LOCK_KINDS, ChainModel

SCENE_ID = "chain3d"
RESIDUALS_ID = "residuals"
PAIR_CHUNK = 1024  # rows per block of the pairwise rotation-angle search


def write_report(
    registration,
    A,
    B,
    C,
    path,
    *,
    fixed=None,
    warnings: Sequence[str] = (),
    title: Optional[str] = None,
    length_unit: str = "",
    streams=None,
) -> None:
    """Write the HTML report of ``registration`` for the data ``A``, ``B``, ``C``.

    Parameters
    ----------
    registration : hybridreg.Registration or hybridreg.HandEyeRegistration
        The result of :func:`hybridreg.solve`, :func:`hybridreg.solve_pn` or
        :func:`hybridreg.solve_dk` on these data, or of
        :func:`hybridreg.solve_hand_eye` (two devices, ``A_i X = Y B_i``).
    A, B, C : array_like, shape (n, 4, 4)
        The measurements the registration was solved from (A: marker ->
        tracker, B: flange -> serial base, C: tool -> parallel base); C is
        None for a hand-eye registration.
    path : str or os.PathLike
        The HTML file to write (atomically: an interrupted write leaves the old
        file).
    fixed : sequence of str, optional
        Lock labels ('C', 'B', 'A' or '') per measurement; default: the ones
        the solver used (``Registration.fixed``). Two devices have none.
    warnings : sequence of str
        Warnings the caller caught during the solve, listed with the solver's
        messages.
    title : str, optional
        The page's title (default: names the method).
    length_unit : str
        The unit of the translations (``Dataset.length_unit``: "mm", "m",
        "in"), for the labels; "" when it is not known, which the page says
        once and then labels lengths "length unit".
    streams : hybridreg.StreamDataset, optional
        The continuous logs the data came from: adds their time plot.

    Raises
    ------
    ValueError
        If the arrays do not match the registration, or plotly is missing.
    """
    model = HAND_EYE if isinstance(registration, HandEyeRegistration) else HYBRID
    n = len(registration.rotation_residuals_deg)
    A, B = _poses("A", A, n), _poses("B", B, n)
    if model is HAND_EYE:
        if C is not None:
            raise ValueError(
                "C: a hand-eye registration (two devices, A X = Y B) has no parallel "
                "stream; pass C=None"
            )
        if fixed is not None:
            raise ValueError("fixed: a hand-eye registration (two devices) has no lock labels")
        labels = np.full(n, "", dtype=object)
    else:
        if C is None:
            raise ValueError(
                "C is None, but the registration is of three devices (A X = Y B Z C): "
                "pass the parallel stream"
            )
        C = _poses("C", C, n)
        labels = _labels(registration, fixed, n)
    page = Page(
        title or f"hybridreg: {method_name(registration.method)} registration, {n} measurements"
    )
    page.add(f"<h1>{esc(page.title)}</h1>")
    if length_unit:
        check_length_unit("length_unit", length_unit)
    else:
        page.add(
            '<p class="muted">Length unit: not declared by the input; lengths are labelled '
            '"length unit" below (declare it with --length-unit or a '
            "# length_unit: line in the file).</p>"
        )
    length_unit = unit_label(length_unit)
    page.add(_verdict(registration, length_unit, warnings))
    page.add(_answer(registration, warnings, length_unit, model))
    page.add('<h2 id="chain">The chain in 3D (tracker frame)</h2>')
    drawn, what = drawn_measurements(registration, labels)
    page.add(_chain_caption(length_unit, what, model))
    chain = chain_figure(registration, A, B, C, labels, length_unit, drawn, model)
    page.add(page.figure(chain, SCENE_ID))
    page.add('<h2 id="residuals-section">Residuals per measurement</h2>')
    page.add(page.figure(residual_figure(registration, labels, length_unit, model), RESIDUALS_ID))
    page.add(_input_summary({"A": A, "B": B, "C": C}, labels, length_unit, model))
    if getattr(streams, "timeline", None) is not None:
        from hybridreg.report.streams import timeline_section

        timeline_section(page, streams)
    page.write(path)


def _poses(name: str, value, n: int) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (n, 4, 4):
        raise ValueError(
            f"expected {name} to have shape ({n}, 4, 4), the registration's "
            f"{n} measurements, got {array.shape}"
        )
    return array


def _labels(registration, fixed, n: int) -> np.ndarray:
    if fixed is None:
        fixed = registration.fixed
    labels = np.array([str(f) for f in fixed], dtype=object)
    if labels.shape != (n,):
        raise ValueError(f"expected {n} lock labels in fixed, got {labels.size}")
    bad = [i for i, f in enumerate(labels) if f not in LOCK_KINDS]
    if bad:
        raise ValueError(
            f"fixed[{bad[0]}]: lock label must be 'A', 'B', 'C' or '', got {labels[bad[0]]!r}"
        )
    return labels


_METHOD_NAMES = {
    "dk": "D-K",
    "pn": "PN",
    "ml": "ML",
    "refined": "hand-eye (A X = Y B)",
    "ax_yb": "hand-eye closed-form (A X = Y B)",
}
_CLOSED_FORMS = ("dk", "ax_yb")


def method_name(method: str) -> str:
    """A registration's method as the report and the residual plot name it."""
    return _METHOD_NAMES.get(method, method)


# --- the answer ------------------------------------------------------------------


def _verdict(reg, unit: str, warnings: Sequence[str] = ()) -> str:
    rot, trans = np.asarray(reg.rotation_residuals_deg), np.asarray(reg.translation_residuals)
    parts = [
        f"{method_name(reg.method)} "
        + ("converged" if reg.converged else "did NOT converge")
        + (
            f" in {reg.iterations} iterations"
            if reg.method not in _CLOSED_FORMS
            else " (closed form)"
        ),
        f"median residual {fmt(float(np.median(rot)), 3)} deg and "
        f"{fmt(float(np.median(trans)), 3)} {unit}, largest {fmt(float(rot.max()), 3)} deg "
        f"and {fmt(float(trans.max()), 3)} {unit}",
    ]
    standardized, outliers = screened(reg)
    if standardized is not None:
        parts.append(
            f"{len(outliers)} measurement(s) flagged as outliers"
            if outliers
            else "no outliers flagged"
        )
    obs = getattr(reg, "observability", None)
    if obs is not None:
        parts.append(
            f"{obs.rank_deficiency} parameter direction(s) undetermined"
            if obs.rank_deficiency
            else "the data determine all 18 parameters"
        )
    verdict = reg.verdict
    parts.insert(0, "Verdict: ok" if verdict.ok else f"Verdict: {verdict}")
    # Green only without any finding (the verdict's, and the caller's warnings).
    bad = not verdict.ok or bool(warnings)
    return f'<p class="verdict{" bad" if bad else ""}">' + esc("; ".join(parts)) + ".</p>"


def _pm(values, stds) -> str:
    """'v ± s' per component, v rounded to the precision of s (2 significant digits)."""
    out = []
    for k, v in enumerate(values):
        s = None if stds is None else float(stds[k])
        if s is None or not math.isfinite(s) or s <= 0.0:
            out.append(f"{fmt(float(v), 7)}" + ("" if s is None else f" ± {fmt(s)}"))
        else:
            digits = decimals_for(s, 2)
            out.append(f"{v:.{digits}f} ± {s:.{digits}f}")
    return ", ".join(out)


def _answer(reg, warnings: Sequence[str], unit: str, model: ChainModel) -> str:
    rows = []
    for k, (name, source, target) in enumerate(model.unknowns):
        T = np.asarray(getattr(reg, name))
        t, q = pose_to_translation_quaternion(T)
        angle = math.degrees(2.0 * math.acos(min(1.0, abs(float(q[0])))))
        axis = q[1:] / np.linalg.norm(q[1:]) if angle > 0.0 else np.array([0.0, 0.0, 1.0])
        t_std = None if reg.translation_std is None else reg.translation_std[k]
        r_std = None if reg.rotation_std_deg is None else reg.rotation_std_deg[k]
        rows.append(
            (
                f"{name}: {source} → {target}",
                _pm(t, t_std),
                f"{fmt(angle, 6)} deg about ({', '.join(f'{a:.4f}' for a in axis)})",
                "n/a" if r_std is None else ", ".join(f"± {fmt(float(v), 2)}" for v in r_std),
                " ".join(f"{v:.6f}" for v in q),
            )
        )
    out = [
        '<h2 id="answer">The answer</h2>',
        table(
            [
                "unknown",
                f"translation x, y, z ({unit}) ± 1 std",
                "rotation",
                "rotation ± 1 std about the source frame's x, y, z (deg)",
                "quaternion w x y z",
            ],
            rows,
        ),
    ]
    if reg.translation_std is None:
        out.append(
            '<p class="muted">No error bars: the D-K method does not estimate them '
            "(solve with PN).</p>"
        )
    out.append(_noise(reg, unit))
    if model is HYBRID:  # the hand-eye verdict says what is undetermined
        out.append(_observability(reg))
    out.append(_messages(reg, warnings, unit))
    return "\n".join(out)


def describe_noise(noise: Mapping[str, Any], unit: str) -> List[str]:
    """The ML fit's noise (``MlInfo.noise_argument()``) in words, one line per stream (the CLI
    prints the same)."""
    return [
        f"{stream}: "
        + (
            f"{100 * value:.3g} % of each nominal value"
            if isinstance(value, (int, float))
            else f"{value[0]:.3g} deg about each axis, {value[1]:.3g} {unit} per component"
        )
        for stream, value in noise.items()
    ]


def _noise(reg, unit: str) -> str:
    """The noise the estimator used: per stream (ML), else the residuals' (as the CLI)."""
    if isinstance(reg, HandEyeRegistration):
        deg, length = reg.noise
        return (
            f"<p>Noise estimated from the residuals (the fit's weights): {esc(fmt(deg, 3))} "
            f"deg per rotation component, {esc(fmt(length, 3))} {esc(unit)} per translation "
            "component.</p>"
        )
    if reg.ml is not None:
        lines = describe_noise(reg.ml.noise_argument(), unit)
        items = "".join(f"<li>{esc(line)}</li>" for line in lines)
        return f"<p>Sensor noise (estimated unless given), per stream:</p><ul>{items}</ul>"
    if reg.fit is None:
        return "<p>Estimated sensor noise: not estimated by this method.</p>"
    sigmas = reg.fit.residual_noise
    return (
        f"<p>Noise estimated from the residuals: {esc(fmt(sigmas.sigma_rot, 3))} per "
        f"rotation-matrix entry (dimensionless), {esc(fmt(sigmas.sigma_trans, 3))} "
        f"{esc(unit)} per translation component; weights w_rot {esc(fmt(reg.weights[0], 4))}, "
        f"w_trans {esc(fmt(reg.weights[1], 4))}.</p>"
    )


def _observability(reg) -> str:
    obs = reg.observability
    if obs is None:
        return (
            "<p>Observability: not analysed by this method (PN reports which "
            "directions the data determine).</p>"
        )
    items = [
        f"<li>{esc(sub.dimension)} undetermined ({esc(sub.kind)}): "
        f"{esc(sub.description)}"
        + (" — fixed by the gauge rule." if sub.fixed_by_rule else " — not determined by the data.")
        + "</li>"
        for sub in obs.unobservable
    ]
    items += [f"<li>weak: {esc(w)}</li>" for w in obs.weak]
    return f"<p>Observability: {esc(obs.message)}.</p>" + (
        f"<ul>{''.join(items)}</ul>" if items else ""
    )


def _messages(reg, warnings: Sequence[str], unit: str) -> str:
    caught = [with_unit(str(w), unit) for w in warnings]
    fit = getattr(reg, "fit", None)
    start_warnings = fit.start.dk_warnings if fit is not None else ()
    caught += [f"D-K start: {w}" for w in start_warnings]
    parts = [
        with_unit(p, unit)
        for p in str(reg.message).split("; ")
        if p and not any(with_unit(p, unit) in w for w in caught)
    ]
    items = [f'<li class="warn">warning: {esc(w)}</li>' for w in caught]
    items += [f"<li>{esc(p)}</li>" for p in parts]
    head = (f"{len(caught)} warning(s)" if caught else "No warnings") + "; messages of the solve"
    return f"<p>{head}:</p><ul>" + "".join(items) + "</ul>"


# --- the chain in 3D -------------------------------------------------------------


_SYMBOL_GLYPHS = {
    "square": "■",
    "diamond": "◆",
    "circle": "●",
    "cross": "✚",
    "circle-open": "○",
    "square-open": "□",
}


def _side_words(model: ChainModel, side: str) -> str:
    """'flange Y·B<sub>i</sub> ■ → ...': the frames along one side of the chain."""
    steps = model.robot_side if side == "robot" else model.tracker_side
    words = []
    for k, (_, name, symbol) in enumerate(steps):
        formula = model.formula(side, k).replace("_i", "<sub>i</sub>").replace(" ", "·")
        words.append(f"{esc(name.split(' (')[0])} {formula} {_SYMBOL_GLYPHS[symbol]}")
    return " → ".join(words)


def _chain_caption(unit: str, what: str, model: ChainModel) -> str:
    swatches = " ".join(
        f'<span class="swatch" style="background:{c}"></span>{esc(n)}'
        for n, c in zip(("x", "y", "z"), AXIS_COLORS)
    )
    meeting = esc(model.meeting_frame)
    groups = (
        " The colour of the origins and chain lines is the lock group."
        if len(model.groups) > 1
        else ""
    )
    return (
        "<p>Every frame is drawn with its axes " + swatches + " in the tracker frame "
        f"({esc(unit)}). Per measurement i the robot side (solid lines: {esc(model.base)} "
        f"Y → {_side_words(model, 'robot')}) and the tracker side (dotted lines: tracker → "
        f"{_side_words(model, 'tracker')}) must meet at the same {meeting} frame. "
        f"A black line joins the two {meeting} frames where they do not: a long black line, or "
        f"two {meeting} frames turned against each other, is where to look (a bad measurement, "
        f"or for all of them a stream given inverted or in the wrong frame).{groups} Hover a "
        "frame for its name and measurement; drag to turn, scroll to zoom, click a legend "
        "entry to hide it.</p>"
        f'<p class="drawn">{esc(what[0].upper() + what[1:])}.</p>'
    )


# --- the input ---------------------------------------------------------------------


def motion_ranges(T: np.ndarray) -> Tuple[float, np.ndarray]:
    """Largest rotation between any two of the poses (deg) and the translations'
    extent along x, y, z (max - min), as a description of the input."""
    if len(T) == 0:
        return float("nan"), np.full(3, np.nan)
    flat = T[:, :3, :3].reshape(len(T), 9)
    smallest_trace = 3.0
    for start in range(0, len(T), PAIR_CHUNK):
        # trace(R_i^T R_j) = 1 + 2 cos(angle between R_i and R_j)
        smallest_trace = min(
            smallest_trace, float(np.min(flat[start : start + PAIR_CHUNK] @ flat.T))
        )
    angle = math.degrees(math.acos(max(-1.0, min(1.0, (smallest_trace - 1.0) / 2.0))))
    return angle, np.ptp(T[:, :3, 3], axis=0)


def _input_summary(poses, labels, unit: str, model: ChainModel) -> str:
    # Per lock group and for all; one group (two devices) is all of them.
    groups = [k for k in LOCK_KINDS if np.any(labels == k)] if len(model.groups) > 1 else []
    head = ["stream"] + [f"{model.groups[k]}" for k in groups] + ["all measurements"]
    rows = []
    for name, what in model.streams:
        T = poses[name]
        cells = [f"{name}: {what}"]
        for idx in [np.flatnonzero(labels == k) for k in groups] + [np.arange(len(T))]:
            angle, extent = motion_ranges(T[idx])
            cells.append(f"{angle:.3g} deg; " + " x ".join(f"{e:.4g}" for e in extent))
        rows.append(cells)
    members = "; ".join(f"{model.groups[k]}: {int(np.sum(labels == k))}" for k in groups)
    return (
        '<h2 id="input">The input</h2>'
        f"<p>{len(labels)} measurements"
        + (f"; lock groups: {esc(members)}" if groups else "")
        + f"; lengths in {esc(unit)}.</p><p>Motion of each stream: the largest rotation "
        "between any two of its readings, and the extent of its translations along x, y and "
        f"z ({esc(unit)}). {esc(model.motion_advice)}</p>" + table(head, rows)
    )
