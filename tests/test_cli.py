"""The hybridreg command: simulate -> solve round trips, output, one-line errors."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import hybridreg
import numpy as np
import pytest
from conftest import run
from hybridreg.cli import solve as cli_solve
from hybridreg.cli.args import parse_noise
from hybridreg.io import files as io
from hybridreg.io import rotations
from hybridreg.io.rotations import rotation_angles_deg
from hybridreg.io.truth import load_truth

# Round trip with absolute noise on A of NOISE_DEG / NOISE_MM: ground-truth
# errors stay below ERROR_FACTOR times the noise (over 100 seeds D-K's
# largest X/Y/Z error was 8.8x the rotation and 9.9x the translation noise).
NOISE_DEG, NOISE_MM = 0.01, 0.05
ERROR_FACTOR = 15.0
MAX_PLOT_PIXELS = 2400  # the --plot PNG's width at any number of measurements
# Noise-free data: recovered to round-off (CSV goes through quaternions).
EXACT_DEG, EXACT_MM = 1e-6, 1e-6


def assert_one_line_error(code, out, err, pattern):
    assert code == 2
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("hybridreg: error: "), err
    assert re.search(pattern, lines[0]), lines[0]
    assert "Traceback" not in err


def simulate_file(capsys, tmp_path, name="data.csv", *extra):
    path = tmp_path / name
    code, out, err = run(capsys, "simulate", "--out", path, "--seed", 3, *extra)
    assert code == 0, err
    return path


def truth_errors(report_path, truth_path):
    report = json.loads(report_path.read_text())
    truth = load_truth(truth_path)
    errors = {}
    for key in "XYZ":
        T = np.array(report[key]["matrix"])
        errors[key] = (
            float(rotation_angles_deg(truth[key][:3, :3], T[:3, :3])),
            float(np.linalg.norm(truth[key][:3, 3] - T[:3, 3])),
        )
    return report, errors


# --- simulate -----------------------------------------------------------------


@pytest.mark.parametrize("fmt", ["csv", "npz", "json"])
def test_simulate_writes_data_and_truth(capsys, tmp_path, fmt):
    path = tmp_path / f"d.{fmt}"
    code, out, err = run(
        capsys,
        "simulate",
        "--out",
        path,
        "--noise",
        "1%",
        "--seed",
        4,
        "--outliers",
        2,
        "--n-parallel-locked",
        8,
        "--n-serial-locked",
        6,
    )
    assert code == 0 and err == ""
    data = io.load(path)
    sim = hybridreg.simulate(8, 6, noise_percent=1.0, outliers=2, seed=4)
    np.testing.assert_allclose(data.A, sim.A, atol=1e-9)
    truth = load_truth(tmp_path / "d.truth.json")
    np.testing.assert_array_equal(truth["Y"], sim.Y)
    assert truth["outliers"] == list(sim.outliers)
    assert truth["settings"]["noise"] == {"model": "relative", "percent": 1.0, "on": "ABC"}
    assert "Wrote 14 measurements" in out and "seed 4" in out
    assert f"outliers: {sim.outliers[0]}, {sim.outliers[1]}" in out


def test_simulate_records_a_fresh_seed(capsys, tmp_path):
    code, out, _ = run(capsys, "simulate", "--out", tmp_path / "d.npz")
    seed = int(re.search(r"seed (\d+)", out).group(1))
    assert json.loads((tmp_path / "d.truth.json").read_text())["settings"]["seed"] == seed
    np.testing.assert_array_equal(io.load(tmp_path / "d.npz").B, hybridreg.simulate(seed=seed).B)


# --- solve: round trips -------------------------------------------------------


@pytest.mark.parametrize("fmt", ["csv", "json"])
def test_round_trip_noise_free_dk(capsys, tmp_path, fmt):
    path = simulate_file(capsys, tmp_path, f"d.{fmt}")
    code, out, err = run(capsys, "solve", path, "--method", "dk", "--json", tmp_path / "r.json")
    assert code == 0, err
    report, errors = truth_errors(tmp_path / "r.json", tmp_path / "d.truth.json")
    for rot, trans in errors.values():
        assert rot < EXACT_DEG and trans < EXACT_MM


@pytest.mark.parametrize("seed", [1, 2])
def test_round_trip_noisy_dk_recovers_truth_within_the_noise(capsys, tmp_path, seed):
    path = tmp_path / "d.csv"
    code, _, err = run(
        capsys, "simulate", "--out", path, "--seed", seed, "--noise", f"{NOISE_DEG}deg,{NOISE_MM}mm"
    )
    assert code == 0, err
    code, out, err = run(
        capsys,
        "solve",
        path,
        "--method",
        "dk",
        "--json",
        tmp_path / "r.json",
        "--truth",
        tmp_path / "d.truth.json",
    )
    assert code == 0, err
    report, errors = truth_errors(tmp_path / "r.json", tmp_path / "d.truth.json")
    for rot, trans in errors.values():
        assert rot < ERROR_FACTOR * NOISE_DEG and trans < ERROR_FACTOR * NOISE_MM
    # The report's own ground-truth comparison agrees with ours.
    for key, (rot, trans) in errors.items():
        assert report["truth"]["errors"][key]["rotation_deg"] == pytest.approx(rot, abs=1e-9)
        assert report["truth"]["errors"][key]["translation"] == pytest.approx(trans, abs=1e-9)
    assert "Errors against the ground truth: X" in out


@pytest.mark.parametrize("seed", [1, 2])
def test_round_trip_noisy_pn(capsys, tmp_path, seed):
    path = tmp_path / "d.npz"
    run(
        capsys, "simulate", "--out", path, "--seed", seed, "--noise", f"{NOISE_DEG}deg,{NOISE_MM}mm"
    )
    code, out, err = run(capsys, "solve", path, "--json", tmp_path / "r.json")
    assert code == 0, err
    report, errors = truth_errors(tmp_path / "r.json", tmp_path / "d.truth.json")
    assert report["method"] == "ml" and report["converged"]
    for rot, trans in errors.values():
        assert rot < ERROR_FACTOR * NOISE_DEG and trans < ERROR_FACTOR * NOISE_MM


def test_pn_with_a_robust_loss_flags_the_injected_outliers(capsys, tmp_path):
    path = tmp_path / "d.csv"
    run(capsys, "simulate", "--out", path, "--seed", 5, "--noise", "0.05deg,0.2mm", "--outliers", 2)
    code, out, err = run(
        capsys,
        "solve",
        path,
        "--method",
        "pn",
        "--weighting",
        "auto",
        "--loss",
        "huber",
        "--json",
        tmp_path / "r.json",
    )
    assert code == 0, err
    report = json.loads((tmp_path / "r.json").read_text())
    truth = load_truth(tmp_path / "d.truth.json")
    assert report["outliers"] == truth["outliers"]
    assert "Outliers (" in out and ", ".join(f"#{i}" for i in truth["outliers"]) in out


# --- solve: what it prints and writes -----------------------------------------


def test_solve_prints_poses_residuals_and_diagnostics(capsys, tmp_path):
    path = simulate_file(capsys, tmp_path, "d.csv", "--noise", "0.1deg,0.5mm")
    code, out, err = run(capsys, "solve", path, "--method", "dk", "--json", tmp_path / "r.json")
    assert code == 0 and err == ""
    report = json.loads((tmp_path / "r.json").read_text())
    for header in (
        "X: tool -> tool marker",
        "Y: serial base -> tracker",
        "Z: parallel base -> serial flange",
        "quaternion (w, x, y, z)",
        "rotation (deg)",
        "translation (mm)",
        "Outliers: not assessed by D-K",
        f"D-K candidate {report['dk']['choice']}",
    ):
        assert header in out
    # The printed matrix is the JSON one; the quaternion encodes its rotation.
    printed = re.search(r"X: tool -> tool marker\n((?:.*\n){4})", out).group(1)
    np.testing.assert_allclose(np.loadtxt(printed.splitlines()), report["X"]["matrix"], atol=1e-6)
    for key in "XYZ":
        q = np.array(report[key]["quaternion_wxyz"])
        np.testing.assert_allclose(
            rotations.quaternion_to_matrix(q), np.array(report[key]["matrix"])[:3, :3], atol=1e-12
        )
    summary = report["residuals"]["summary"]
    assert summary["translation"]["median"] == pytest.approx(
        np.median(report["residuals"]["translation"])
    )
    assert summary["rotation_deg"]["max"] == pytest.approx(max(report["residuals"]["rotation_deg"]))
    assert f"{summary['rotation_deg']['median']:.4g}" in out
    # The D-K record's dataclasses became plain objects.
    assert report["dk"]["groups"]["C"]["method"] in ("li", "shah")
    assert report["dk"]["motion"]["B"]["kind"] == "B"
    assert "pn" not in report and "ml" not in report
    assert report["fixed"] == ["C"] * 10 + ["B"] * 10 and report["fixed_from"] == "file"


def test_solve_json_is_strict(capsys, tmp_path):
    path = simulate_file(capsys, tmp_path)
    run(capsys, "solve", path, "--method", "dk", "--json", tmp_path / "r.json")
    text = (tmp_path / "r.json").read_text()
    json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))


def test_solve_plot_writes_a_png(capsys, tmp_path):
    path = simulate_file(capsys, tmp_path, "d.csv", "--noise", "0.1deg,0.5mm")
    code, out, err = run(capsys, "solve", path, "--method", "dk", "--plot", tmp_path / "r.png")
    assert code == 0, err
    assert (tmp_path / "r.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"Wrote the plot to {tmp_path / 'r.png'}" in out


def png_width(path) -> int:
    header = path.read_bytes()[:24]
    assert header[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(header[16:20], "big")  # IHDR: width, then height, in pixels


def test_the_plot_of_thousands_of_measurements_stays_readable(tmp_path):
    from hybridreg.cli.text import plot_residuals

    n = 3000  # a continuous log's measurements
    rng = np.random.default_rng(3)
    residuals = {"rotation_deg": rng.uniform(0.01, 0.1, n), "translation": rng.uniform(0.1, 1, n)}
    report = {"residuals": residuals, "fixed": ["C"] * n, "outliers": [7], "method": "ml"}
    plot_residuals(str(tmp_path / "r.png"), {**report, "input": "d.csv", "length_unit": "mm"})
    assert png_width(tmp_path / "r.png") <= MAX_PLOT_PIXELS


def test_solve_a_hand_written_csv_with_detected_groups(capsys, tmp_path):
    sim = hybridreg.simulate(seed=7)
    lines = ["# measured by hand", ",".join(c for c in io.CSV_COLUMNS if c != "fixed")]
    for i in range(20):
        values = []
        for T in (sim.A, sim.B, sim.C):
            t, q = rotations.pose_to_translation_quaternion(T[i])
            values += [f"{v:.3f}" for v in t] + [f"{v:.5f}" for v in q]
        lines.append(", ".join(values))
    path = tmp_path / "hand.csv"
    path.write_text("\n".join(lines) + "\n")
    code, out, err = run(capsys, "solve", path, "--method", "dk", "--json", tmp_path / "r.json")
    assert code == 0, err
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["fixed_from"] == "detected" and report["fixed"] == list(sim.fixed)
    assert "lock groups (detected) C: 0-9, B: 10-19" in out
    # 5-decimal quaternions and 3-decimal positions: errors of that order.
    assert report["residuals"]["summary"]["rotation_deg"]["max"] < 0.05
    assert report["residuals"]["summary"]["translation"]["max"] < 0.5


def test_gauge_warnings_are_reported_not_raised(capsys, tmp_path):
    path = simulate_file(
        capsys, tmp_path, "d.csv", "--parallel", "translational", "--noise", "0.05deg,0.2mm"
    )
    code, out, err = run(
        capsys,
        "solve",
        path,
        "--method",
        "dk",
        "--json",
        tmp_path / "r.json",
        "--truth",
        tmp_path / "d.truth.json",
    )
    assert code == 0, err
    assert "hybridreg: warning: undetermined" in err and "hybridreg: warning" not in out
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["warnings"] and report["truth"]["gauge_removed"] is True
    assert "(translational gauge removed: X's translation matched" in out


def test_python_dash_m_works(tmp_path):
    env = dict(os.environ, PYTHONWARNINGS="error")
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "hybridreg",
            "simulate",
            "--out",
            str(tmp_path / "d.csv"),
            "--seed",
            "1",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    result = subprocess.run(
        [sys.executable, "-m", "hybridreg", "solve", str(tmp_path / "nope.csv")],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert result.returncode == 2
    expected = f"hybridreg: error: {tmp_path / 'nope.csv'}: No such file or directory\n"
    assert result.stderr == expected


# --- errors -------------------------------------------------------------------


def test_every_malformed_file_exits_2_with_one_line(capsys, tmp_path):
    from test_io import MALFORMED

    for _name, filename, content, regex in MALFORMED:
        path = tmp_path / filename
        path.write_bytes(content)
        code, out, err = run(capsys, "solve", path, "--method", "dk")
        assert_one_line_error(code, out, err, regex.replace(r"\{f\}", re.escape(str(path))))


@pytest.mark.parametrize(
    "argv, pattern",
    [
        ([], r"choose a command: demo, simulate, solve or plan"),
        (["bogus"], r"argument COMMAND: invalid choice: 'bogus'"),
        (["simulate"], r"the following arguments are required: --out"),
        (
            ["simulate", "--out", "d.csv", "--noise", "lots"],
            r"--noise: expected a percentage like 1% or absolute levels like 0\.1deg,0\.5mm",
        ),
        (
            ["simulate", "--out", "d.csv", "--noise", "1%", "--outliers", "-1"],
            r"argument --outliers: expected an integer >= 0, got '-1'",
        ),
        (
            ["simulate", "--out", "d.csv", "--outliers", "30"],
            r"outliers must be at most the number of measurements \(20\), got 30",
        ),
        (["simulate", "--out", "d.txt"], r"d\.txt: unknown file type"),
        (
            ["simulate", "--out", "d.csv", "--truth", "d.csv"],
            r"--truth and --out name the same file",
        ),
        (["solve", "d.csv", "--method", "lm"], r"argument --method: invalid choice: 'lm'"),
        (
            ["solve", "d.csv", "--method", "dk", "--loss", "huber"],
            r"--loss applies to --method ml or pn only",
        ),
        (["solve", "d.csv", "--ax-yb", "li"], r"--ax-yb applies to --method dk only"),
        (
            ["solve", "d.csv", "--method", "pn", "--weighting", "heavy"],
            r"--weighting: expected paper, auto, W_ROT or W_ROT,W_TRANS, got 'heavy'",
        ),
        (
            ["solve", "d.csv", "--method", "dk", "--json", "out.txt"],
            r"--json: expected a file name ending in \.json, got 'out\.txt'",
        ),
        (["solve", "missing.csv", "--method", "dk"], r"missing\.csv: No such file or directory"),
        (["demo", "--fast", "--trials", "3"], r"--fast and --trials exclude each other"),
        (["demo", "--trials", "0"], r"argument --trials: expected an integer >= 1, got '0'"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(capsys, tmp_path, monkeypatch, argv, pattern):
    monkeypatch.chdir(tmp_path)
    assert_one_line_error(*run(capsys, *argv), pattern)
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_solver_refusals_exit_2(capsys, tmp_path):
    sim = hybridreg.simulate(seed=0)
    path = tmp_path / "d.npz"
    io.save(path, sim.A, sim.B, sim.C, ["C"] * 20)
    assert_one_line_error(
        *run(capsys, "solve", path, "--method", "dk"),
        r"D-K needs lock groups of two different kinds",
    )


def test_a_failed_simulate_leaves_no_data_without_truth(capsys, tmp_path, monkeypatch):
    def failing(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("hybridreg.io.truth.save_truth", failing)
    assert_one_line_error(
        *run(capsys, "simulate", "--out", tmp_path / "d.csv"), r"No space left on device"
    )
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "text, expected",
    [
        ("1%", {"noise_percent": 1.0}),
        ("0.5 %", {"noise_percent": 0.5}),
        ("0.1deg,0.5mm", {"noise_deg": 0.1, "noise_mm": 0.5}),
        ("2mm", {"noise_mm": 2.0}),
        ("0.1 deg, 1e-1 mm", {"noise_deg": 0.1, "noise_mm": 0.1}),
        ("0", {}),
        ("none", {}),
    ],
)
def test_noise_spec(text, expected):
    assert parse_noise(text) == expected


def test_to_jsonable_handles_numpy_dataclasses_and_nan():
    from hybridreg.registration import GroupMotion

    value = {
        "a": np.float32(1.5),
        "b": np.array([[1, 2]]),
        "c": float("nan"),
        "d": GroupMotion("C", (0, 1, 2), 0.5, 0.0, 3.0),
        4: (np.int64(2),),
    }
    out = cli_solve.to_jsonable(value)
    assert out == {
        "a": 1.5,
        "b": [[1, 2]],
        "c": None,
        "d": {
            "kind": "C",
            "indices": [0, 1, 2],
            "max_rotation_deg": 0.5,
            "axis_spread_deg": 0.0,
            "translation_spread": 3.0,
            "pure_translation": True,
        },
        "4": [2],
    }
    json.dumps(out, allow_nan=False)


def test_missing_matplotlib_is_a_one_line_error(capsys, tmp_path, monkeypatch):
    path = simulate_file(capsys, tmp_path)
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    assert_one_line_error(
        *run(capsys, "solve", path, "--method", "dk", "--plot", tmp_path / "r.png"),
        r"plotting needs matplotlib, which is not installed",
    )
    assert not (tmp_path / "r.png").exists()
