"""Faulty inputs and clean controls through ``hybridreg solve --strict``, from files.

    .venv/bin/python bench/faults.py                 # the fault suite (and its fixes), then logs
    .venv/bin/python bench/faults.py --false-alarms 50

Each faulty input must be flagged (exit 2 or 3) with a message naming the
stream and the fault, or answered within 0.5 deg / 3 mm of the truth and 4 of
its own error bars. When the message names a fix, the fix is applied by
rerunning with it, and that answer must pass the same bars. Clean controls
must exit 0 with no finding. ``--false-alarms N`` solves N clean data sets
(5-40 measurements per group, absolute 0.02-0.5 deg / 0.1-2 mm or relative
0.5-1 % noise on every reading of A, B and C, labelled or not) and counts the
exits.
"""

from __future__ import annotations

import argparse
import contextlib
import io as _io
import json
import os
import re
import sys
import tempfile

import hybridreg
import numpy as np
from hybridreg.cli import app as cli
from hybridreg.diagnosis import invert, reorder_quaternions, scale_lengths
from hybridreg.io import files as io

MAX_DEG, MAX_MM, MAX_SIGMA = 0.5, 3.0, 4.0


def run_cli(*argv):
    out, err = _io.StringIO(), _io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


def errors(report, sim):
    """Worst rotation (deg), translation (mm) error and worst error in own sigmas."""
    worst_deg = worst_mm = worst_sigma = 0.0
    for key in "XYZ":
        T = np.array(report[key]["matrix"])
        truth = getattr(sim, key)
        dR = truth[:3, :3].T @ T[:3, :3]
        deg = np.degrees(np.arccos(np.clip((np.trace(dR) - 1) / 2, -1, 1)))
        dt = T[:3, 3] - truth[:3, 3]
        worst_deg, worst_mm = max(worst_deg, deg), max(worst_mm, float(np.linalg.norm(dt)))
        std = report[key].get("translation_std")
        if std is not None and all(s for s in std):
            worst_sigma = max(worst_sigma, float(np.max(np.abs(dt) / np.array(std))))
    return worst_deg, worst_mm, worst_sigma


def faulty_inputs(sim):
    """(name, A, B, C, fixed, words the message must hold)."""
    A, B, C, f = sim.A, sim.B, sim.C, sim.fixed
    names = {"A": "tracker", "B": "serial", "C": "parallel"}
    streams = {"A": A, "B": B, "C": C}
    for s in "ABC":
        other = {**streams, s: invert(streams[s])}
        yield f"{s} inverted", other["A"], other["B"], other["C"], f, [names[s], "inverted"]
        other = {**streams, s: reorder_quaternions(streams[s], "xyzw")}
        yield (
            f"{s} quaternions xyzw",
            other["A"],
            other["B"],
            other["C"],
            f,
            [
                names[s],
                "quaternions read as",
            ],
        )
        for factor, unit in ((0.001, "m"), (1 / 25.4, "in")):
            other = {**streams, s: scale_lengths(streams[s], factor)}
            yield (
                f"{s} in {unit}",
                other["A"],
                other["B"],
                other["C"],
                f,
                [
                    names[s],
                    "lengths multiplied",
                ],
            )
    yield (
        "every quaternion xyzw",
        *(reorder_quaternions(T, "xyzw") for T in (A, B, C)),
        f,
        [
            "every stream",
            "quaternions read as",
        ],
    )
    yield "B paired off by one", A[:-1], B[1:], C[:-1], f[:-1], ["serial", "paired"]
    swapped = f.copy()
    swapped[[2, len(f) - 3]] = swapped[[len(f) - 3, 2]]
    yield "two lock labels swapped", A, B, C, swapped, ["lock_labels", "#2"]
    # Outside the suspects' list: only the fit finding can catch these.
    jpl = B.copy()
    jpl[:, :3, :3] = np.swapaxes(B[:, :3, :3], 1, 2)
    yield "B rotations conjugated (JPL quaternions)", A, jpl, C, f, ["misfit"]
    slipped = A.copy()
    kick = np.eye(4)
    kick[:3, :3] = hybridreg.io.rotations.quaternion_to_matrix(
        np.array([[np.cos(0.05), np.sin(0.05), 0, 0]])
    )[0]
    kick[:3, 3] = [10.0, 0, 0]
    half = np.flatnonzero(f == "C")[len(np.flatnonzero(f == "C")) // 2 :]
    slipped[half] = slipped[half] @ kick  # the marker slipped on the tool mid-group
    yield "marker slipped mid-group", slipped, B, C, f, ["misfit"]


def fix_of(err):
    match = re.search(
        r"rerun with (--invert \w+|--quat-order [\w=]+|--length-scale \w+=[\d.e+-]+)", err
    )
    return match.group(1).split(" ", 1) if match else None


def fault_suite(seed: int, folder: str) -> int:
    sim = hybridreg.simulate(10, 10, seed=seed, noise_deg=0.05, noise_mm=0.2, noise_on="ABC")
    failures = 0
    print(f"{'input':42s} exit  outcome")
    cases = [("clean control", sim.A, sim.B, sim.C, sim.fixed, [])] + list(faulty_inputs(sim))
    for name, A, B, C, fixed, words in cases:
        path = os.path.join(folder, "data.csv")
        io.save(path, A, B, C, fixed)
        out_json = os.path.join(folder, "out.json")
        if os.path.exists(out_json):
            os.remove(out_json)
        code, out, err = run_cli("solve", path, "--strict", "--json", out_json)
        verdict = ""
        if code == 0:
            deg, mm, sig = errors(json.load(open(out_json)), sim)
            good = deg < MAX_DEG and mm < MAX_MM and sig < MAX_SIGMA and (words or not err)
            verdict = f"answered: {deg:.3f} deg, {mm:.3f} mm, {sig:.2f} sigma"
        else:
            named = all(w.lower() in err.lower() for w in words) and words
            good = bool(named)
            verdict = "flagged, naming " + ("the stream and the fault" if named else "NOT it")
            fix = fix_of(err)
            if fix is not None:
                code2, _, err2 = run_cli("solve", path, *fix, "--strict", "--json", out_json)
                if code2 == 0:
                    deg, mm, sig = errors(json.load(open(out_json)), sim)
                    ok = deg < MAX_DEG and mm < MAX_MM and sig < MAX_SIGMA
                    verdict += (
                        f"; with {' '.join(fix)}: {deg:.3f} deg, {mm:.3f} mm, {sig:.2f} sigma"
                    )
                    good = good and ok
                else:
                    verdict += f"; with {' '.join(fix)}: exit {code2}"
                    good = False
        failures += not good
        print(f"{name:42s} {code:4d}  {'ok  ' if good else 'FAIL'} {verdict}")
    return failures


def _log_cases(folder: str):
    """(name, paths, extra options, truth in metres, words) for per-device logs."""
    import pathlib

    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))
    from stream_data import make_continuous_logs, make_logs, write_continuous, write_tum

    base = pathlib.Path(folder)
    logs = make_logs(21, noise_deg=0.05, noise_mm=0.2)
    (base / "clean").mkdir()
    yield "TUM logs: clean control", write_tum(base / "clean", logs), [], logs.truth, []
    for stream, name, fault, words in (
        ("tracker", "tracker written w, x, y, z", "order", ["tracker", "quaternions read as"]),
        ("serial", "serial log inverted (base <- flange)", "invert", ["serial", "inverted"]),
    ):
        poses = dict(logs.poses)
        poses[stream] = (
            reorder_quaternions(poses[stream], "wxyz")
            if fault == "order"
            else invert(poses[stream])
        )
        faulty = type(logs)(logs.times, poses, logs.truth, logs.n_measurements, 0)
        (base / stream).mkdir()
        yield f"TUM logs: {name}", write_tum(base / stream, faulty), [], logs.truth, words
    moving = make_continuous_logs(22, offsets=(0.04, 0.04))
    (base / "moving").mkdir()
    paths = write_continuous(base / "moving", moving)
    yield "continuous logs, robots' clocks 40 ms off", paths, [], moving.truth, []
    yield (
        "the same with --time-offset none",
        paths,
        ["--time-offset", "none"],
        moving.truth,
        ["misfit"],
    )
    # Two devices (hand-eye, A X = Y B): a camera and a robot arm, the robot's clock 40 ms off.
    camera = make_continuous_logs(23, offsets=(0.04,), hand_eye=True)
    truth = {k: camera.truth[k] for k in "XY"}
    for name, stream, fault, words in (
        ("clean control", None, None, []),
        ("robot log inverted", "serial", invert, ["serial", "inverted"]),
        ("camera written w, x, y, z", "tracker", "order", ["tracker", "quaternions read as"]),
        ("camera in mm", "tracker", "mm", ["tracker", "lengths multiplied by 0.001"]),
    ):
        poses = dict(camera.poses)
        if fault == "order":
            poses[stream] = reorder_quaternions(poses[stream], "wxyz")
        elif fault == "mm":
            poses[stream] = scale_lengths(poses[stream], 1000.0)
        elif fault is not None:
            poses[stream] = fault(poses[stream])
        faulty = type(camera)(camera.times, poses, camera.truth, camera.offsets, 0)
        folder_of = base / f"hand_eye_{len(name)}_{stream}"
        folder_of.mkdir()
        yield f"hand-eye logs: {name}", write_continuous(folder_of, faulty), [], truth, words


def log_suite(folder: str) -> int:
    failures = 0
    for name, paths, extra, truth, words in _log_cases(folder):
        out_json = os.path.join(folder, "out.json")
        if os.path.exists(out_json):
            os.remove(out_json)
        options = ["--tracker", paths["tracker"], "--serial", paths["serial"]]
        if "parallel" in paths:
            options += ["--parallel", paths["parallel"], "--method", "dk"]
        options += extra
        code, _, err = run_cli("solve", *options, "--strict", "--json", out_json)
        fix = fix_of(err) if code != 0 and "parallel" not in paths else None
        if fix is not None:  # two devices: the fix they name must give the truth
            named = bool(words) and all(w.lower() in err.lower() for w in words)
            code, _, err = run_cli("solve", *options, *fix, "--strict", "--json", out_json)
            words = [] if named else ["(the fault was not named)"]
        if code == 0:
            report = json.load(open(out_json))
            worst = [
                (
                    np.degrees(
                        np.arccos(
                            np.clip(
                                (
                                    np.trace(
                                        truth[k][:3, :3].T @ np.array(report[k]["matrix"])[:3, :3]
                                    )
                                    - 1
                                )
                                / 2,
                                -1,
                                1,
                            )
                        )
                    ),
                    1000 * np.linalg.norm(np.array(report[k]["matrix"])[:3, 3] - truth[k][:3, 3]),
                )
                for k in truth
            ]
            deg, mm = max(w[0] for w in worst), max(w[1] for w in worst)
            good = not words and deg < MAX_DEG and mm < MAX_MM
            outcome = f"answered: {deg:.3f} deg, {mm:.3f} mm"
            if fix is not None:
                outcome = (
                    f"flagged, naming the stream and the fault; with {' '.join(fix)}, {outcome}"
                )
        else:
            good = bool(words) and all(w.lower() in err.lower() for w in words)
            outcome = "flagged, naming " + ("the stream and the fault" if good else "NOT it")
        failures += not good
        print(f"{name:42s} {code:4d}  {'ok  ' if good else 'FAIL'} {outcome}")
    return failures


def false_alarms(count: int, folder: str) -> int:
    rng = np.random.default_rng(2026)
    exits = {}
    for trial in range(count):
        n_c, n_b = (int(k) for k in rng.integers(5, 41, 2))
        if trial % 3 == 1:
            noise = dict(noise_percent=float(rng.uniform(0.5, 1.0)))
        else:
            noise = dict(
                noise_deg=float(np.exp(rng.uniform(np.log(0.02), np.log(0.5)))),
                noise_mm=float(np.exp(rng.uniform(np.log(0.1), np.log(2.0)))),
                noise_on="ABC",
            )
        sim = hybridreg.simulate(n_c, n_b, seed=1000 + trial, **noise)
        labelled = trial % 2 == 0
        path = os.path.join(folder, "clean.csv")
        io.save(path, sim.A, sim.B, sim.C, sim.fixed if labelled else None)
        code, _, err = run_cli("solve", path, "--strict")
        exits[code] = exits.get(code, 0) + 1
        if code != 0:
            print(
                f"  trial {trial}: exit {code} ({n_c} + {n_b}, {noise}, labelled {labelled}): "
                f"{err.strip()[:300]}"
            )
    print(f"clean data sets, --strict exit codes: {exits} (of {count})")
    return count - exits.get(0, 0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--false-alarms", type=int, default=0, metavar="N")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        if args.false_alarms:
            return int(false_alarms(args.false_alarms, folder) > args.false_alarms // 50)
        failures = fault_suite(args.seed, folder)
        return int(failures + log_suite(folder) > 0)


if __name__ == "__main__":
    sys.exit(main())
