"""The study's tables as text (Table I and the residual and error statistics) and as JSON."""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from hybridreg.study.trials import (
    LABELS,
    METHODS,
    MINIMUM_AGREEMENT,
    MINIMUM_AGREEMENT_ABS,
    MULTISTART,
    N_PARALLEL_LOCKED,
    N_SERIAL_LOCKED,
    NOISE_PERCENTS,
    PAPER_TIME_MS,
    SOLUTIONS,
    Study,
    frobenius_to_deg,
)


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
        "component weighting; ML: hybridreg.solve, the recommended lock-structure maximum "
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
    # (label, study key, the paper's key and label, or None where the paper has no row)
    rows: List[Tuple[str, str, Optional[Tuple[str, str]]]] = [
        ("D-K", "dk", ("dk", "D-K")),
        ("PN (paper) from D-K", "pn_paper", None),
        ("PN (paper) multistart", MULTISTART, ("pn", "PN multistart")),
        ("PN (auto) from D-K", "pn_auto", None),
        ("ML from D-K", "pn_ml", None),
    ]
    for label, key, paper_row in rows:
        ours = [
            np.mean(study.get(p, key).times_s) * 1e3 if study.get(p, key).times_s else np.nan
            for p in P
        ]
        lines.append(f"  {label + ', hybridreg':34}" + "".join(_fmt_ms(v) for v in ours))
        if paper_row is not None:
            paper, paper_label = paper_row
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
    out: Dict[str, Any] = {
        "trials": study.trials,
        "seed": study.seed,
        "wall_time_s": study.wall_time_s,
        "paper_time_ms": PAPER_TIME_MS,
        "levels": [],
    }
    for p in study.noise_percents:
        agree, total = _multistart_agreement(study, p)
        level: Dict[str, Any] = {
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
