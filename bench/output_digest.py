"""A digest of every output of many solves, to show that a change keeps results bit-identical.

    .venv/bin/python bench/output_digest.py > before.txt   # on the old build
    .venv/bin/python bench/output_digest.py > after.txt    # on the new one
    diff before.txt after.txt                              # no output: identical

Runs hybridreg.solve, solve_pn (each weighting, loss, gauge rule and the multistart),
solve_dk, solve_ax_yb, analyze_solution, the batches and a few refused inputs on simulated
data (general and translation-only manipulators, an outlier, n = 10000 with the ML warm
start). Per case it prints one line: a SHA-1 of every field of the result, arrays by their
bytes and floats by repr (times left out), then the result's messages or the error.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import warnings

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import hybridreg  # noqa: E402
import numpy as np  # noqa: E402


def walk(value, out: list, path: str = "") -> None:
    """Appends one line per leaf of value (dataclass, dict, sequence, array or scalar)."""
    if "time_s" in path:
        return
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            walk(getattr(value, f.name), out, f"{path}.{f.name}")
    elif isinstance(value, dict):
        for key in sorted(value, key=str):
            walk(value[key], out, f"{path}[{key}]")
    elif isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            walk(item, out, f"{path}[{i}]")
    elif isinstance(value, np.ndarray):
        data = np.ascontiguousarray(value).tobytes()
        out.append(f"{path} {value.dtype} {value.shape} {hashlib.sha1(data).hexdigest()[:16]}")
    elif isinstance(value, (float, int, str, bool, type(None))):
        out.append(f"{path} {value!r}")
    elif hasattr(value, "__dict__"):
        for key in sorted(vars(value)):
            walk(getattr(value, key), out, f"{path}.{key}")
    else:
        out.append(f"{path} {type(value).__name__} {value}")


def case(name: str, call) -> None:
    out: list = []
    try:
        walk(call(), out)
    except ValueError as error:
        out = [f"ValueError: {error}"]
    print(f"== {name} {hashlib.sha1(chr(10).join(out).encode()).hexdigest()[:16]}")
    for line in out:
        if "message" in line or line.startswith("ValueError"):
            print("   ", line)


def main() -> None:
    warnings.simplefilter("ignore")
    absolute = dict(noise_deg=0.1, noise_mm=0.5, noise_on="ABC")
    data = {
        "general": hybridreg.simulate(seed=1, noise_percent=1),
        "absolute": hybridreg.simulate(seed=2, **absolute),
        "translational": hybridreg.simulate(seed=3, parallel="translational", **absolute),
        "outlier": hybridreg.simulate(seed=5, **absolute),
        "n=10000": hybridreg.simulate(5000, 5000, seed=4, **absolute),
    }
    data["outlier"].A[3, :3, 3] += 50.0
    noise = {stream: (0.1, 0.5) for stream in "ABC"}
    for name, s in data.items():
        A, B, C, fixed = s.A, s.B, s.C, s.fixed
        case(f"{name} solve", lambda: hybridreg.solve(A, B, C, fixed=fixed))
        case(f"{name} solve, groups detected", lambda: hybridreg.solve(A, B, C))
        case(f"{name} solve_dk", lambda: hybridreg.solve_dk(A, B, C, fixed=fixed))
        if name == "n=10000":
            continue
        for options in (
            dict(noise_model="relative"),
            dict(loss="cauchy"),
            dict(loss=None),
            dict(noise=noise),
        ):
            case(
                f"{name} solve {options}", lambda: hybridreg.solve(A, B, C, fixed=fixed, **options)
            )
        for weighting in ("paper", "auto", 300.0, (2.0, 0.5)):
            case(
                f"{name} solve_pn {weighting}",
                lambda: hybridreg.solve_pn(A, B, C, fixed=fixed, weighting=weighting),
            )
        for loss in ("huber", "cauchy", "soft_l1"):
            case(
                f"{name} solve_pn auto {loss}",
                lambda: hybridreg.solve_pn(A, B, C, fixed=fixed, weighting="auto", loss=loss),
            )
        for gauge in ("keep", "min_norm", ("t_X", [1.0, 2.0, 3.0]), ("t_Z", [0.0, 5.0, 1.0])):
            case(
                f"{name} solve_pn gauge {gauge}",
                lambda: hybridreg.solve_pn(A, B, C, fixed=fixed, gauge=gauge),
            )
            case(
                f"{name} solve gauge {gauge}",
                lambda: hybridreg.solve(A, B, C, fixed=fixed, gauge=gauge),
            )
        case(
            f"{name} solve_pn multistart",
            lambda: hybridreg.solve_pn(
                A, B, C, fixed=fixed, init="multistart", multistart=5, seed=3
            ),
        )
        case(
            f"{name} solve_dk paper",
            lambda: hybridreg.solve_dk(A, B, C, fixed=fixed, translation="paper"),
        )
        for method in ("auto", "li", "shah"):
            case(
                f"{name} solve_ax_yb {method}",
                lambda: hybridreg.solve_ax_yb(A[:20], B[:20], method=method),
            )
        for weights in ("auto", (1.0, 0.01)):
            for loss in (None, "cauchy"):
                for gauge in ("min_norm", "keep", ("t_Z", [1.0, 1.0, 1.0])):
                    case(
                        f"{name} analyze_solution {weights} {loss} {gauge}",
                        lambda: hybridreg.analyze_solution(
                            A, B, C, s.X, s.Y, s.Z, weights=weights, loss=loss, gauge=gauge
                        ),
                    )
        case(
            f"{name} solve_batch",
            lambda: hybridreg.solve_batch([A, A], [B, B], [C, C], fixed=fixed),
        )
        case(f"{name} solve_pn_batch", lambda: hybridreg.solve_pn_batch([A], [B], [C], fixed=fixed))
    s = data["general"]
    case("refused: AX=YB sizes", lambda: hybridreg.solve_ax_yb(s.A[:5], s.B[:4]))
    case("refused: AX=YB n = 2", lambda: hybridreg.solve_ax_yb(s.A[:2], s.B[:2]))
    case("refused: solve n = 2", lambda: hybridreg.solve(s.A[:2], s.B[:2], s.C[:2]))
    case("refused: loss", lambda: hybridreg.solve_pn(s.A, s.B, s.C, loss="bogus"))
    case("refused: gauge", lambda: hybridreg.solve_pn(s.A, s.B, s.C, gauge="bogus"))
    case(
        "refused: weights",
        lambda: hybridreg.analyze_solution(s.A, s.B, s.C, s.X, s.Y, s.Z, weights="x"),
    )


if __name__ == "__main__":
    main()
