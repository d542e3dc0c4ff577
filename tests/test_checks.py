"""Checks against silent failure: warnings on stderr, --strict exits 3 writing nothing."""

from __future__ import annotations

import json

import hybridreg
import numpy as np
import pytest
from conftest import pose_errors, run
from hybridreg.cli.args import EXIT_STRICT
from hybridreg.diagnosis import reorder_quaternions
from hybridreg.io import files as io

NOISE = dict(noise_deg=0.05, noise_mm=0.2)
# Round trip bars for 0.05 deg / 0.2 mm noise on A (errors are a few times the noise).
TRUTH_DEG, TRUTH_MM = 0.5, 2.0


def _scalar_last_under_scalar_first_headers(tmp_path):
    sim = hybridreg.simulate(seed=11, **NOISE)
    path = tmp_path / "swapped.csv"
    # Poses whose w, x, y, z quaternion holds the true x, y, z, w.
    io.save(path, *(reorder_quaternions(getattr(sim, k), "xyzw") for k in "ABC"), sim.fixed)
    return path, sim


def _swapped_labels(tmp_path):
    sim = hybridreg.simulate(seed=12, **NOISE)
    fixed = sim.fixed.copy()
    fixed[[2, 13]] = fixed[[13, 2]]
    path = tmp_path / "labels.csv"
    io.save(path, sim.A, sim.B, sim.C, fixed)
    return path


def _triglide(tmp_path):
    sim = hybridreg.simulate(seed=13, parallel="translational", **NOISE)
    path = tmp_path / "triglide.csv"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed)
    return path


CASES = {
    "order": (
        _scalar_last_under_scalar_first_headers,
        [],
        ["misfit", "quaternions read as xyzw", "--quat-order xyzw"],
    ),
    "label": (_swapped_labels, ["--method", "dk"], ["lock_labels", "#2", "#13"]),
}


def _path(case, tmp_path):
    made = CASES[case][0](tmp_path)
    return made[0] if isinstance(made, tuple) else made


@pytest.mark.parametrize("case", sorted(CASES))
def test_strict_exits_3_with_the_cause_and_writes_nothing(capsys, tmp_path, case):
    path = _path(case, tmp_path)
    out_json = tmp_path / "out.json"
    code, out, err = run(capsys, "solve", path, *CASES[case][1], "--strict", "--json", out_json)
    assert code == EXIT_STRICT
    assert out == "" and not out_json.exists()
    for word in CASES[case][2]:
        assert word in err, err
    assert err.startswith("hybridreg: strict: ")
    assert all(line.startswith("hybridreg: ") for line in err.splitlines())


def test_a_gauge_fixed_by_its_rule_is_a_finding_but_not_unusable(capsys, tmp_path):
    path = _triglide(tmp_path)
    code, out, err = run(capsys, "solve", path, "--strict")
    assert code == 0, err
    line = next(li for li in err.splitlines() if "undetermined" in li)
    assert line.startswith("hybridreg: warning: ")
    for word in ("tool gauge", "only translates", "minimum-norm"):
        assert word in line, line
    assert "Verdict: usable with care (undetermined" in out


@pytest.mark.parametrize("case", sorted(CASES))
def test_without_strict_it_solves_and_warns_on_stderr(capsys, tmp_path, case):
    path = _path(case, tmp_path)
    code, out, err = run(capsys, "solve", path, *CASES[case][1])
    assert code == 0
    for word in CASES[case][2]:
        assert word in err, err
    assert "hybridreg: warning" not in out and "X: tool -> tool marker" in out


def test_the_named_fix_solves_the_swapped_order(capsys, tmp_path):
    path, sim = _scalar_last_under_scalar_first_headers(tmp_path)
    out_json = tmp_path / "out.json"
    code, out, err = run(
        capsys, "solve", path, "--quat-order", "xyzw", "--strict", "--json", out_json
    )
    assert code == 0, err
    report = json.loads(out_json.read_text())
    for key in "XYZ":
        rot, trans = pose_errors(np.array(report[key]["matrix"]), getattr(sim, key))
        assert rot < TRUTH_DEG and trans < TRUTH_MM


def test_clean_data_raise_no_check(capsys, tmp_path):
    sim = hybridreg.simulate(seed=14, **NOISE)
    path = tmp_path / "clean.csv"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed)
    for method in ("pn", "dk"):
        code, out, err = run(capsys, "solve", path, "--method", method, "--strict")
        assert code == 0 and err == "", err


def test_a_locked_parallel_manipulator_is_named_as_the_cause(capsys, tmp_path):
    sim = hybridreg.simulate(6, 0, seed=15, **NOISE)
    path = tmp_path / "locked.csv"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed)
    code, out, err = run(capsys, "solve", path, "--strict")
    assert code == EXIT_STRICT
    assert "a locked stream: the parallel manipulator (C) was locked in every measurement" in err
    assert "only translates" not in err


def test_three_locked_measurements_name_both_causes(capsys, tmp_path):
    sim = hybridreg.simulate(3, 0, seed=16, **NOISE)
    path = tmp_path / "three.csv"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed)
    # The count is the auto weights' warning (3 measurements leave them no redundancy).
    code, out, err = run(capsys, "solve", path, "--method", "pn", "--weighting", "auto")
    assert code == 0
    line = next(li for li in err.splitlines() if "undetermined" in li)
    assert line.startswith("hybridreg: warning: undetermined")
    assert "was locked in every measurement" in line and "too few measurements (3;" in line


def test_a_scalar_first_tum_log_is_caught(capsys, tmp_path):
    from stream_data import log_options, make_logs, write_tum

    logs = make_logs(17, noise_deg=0.02, noise_mm=0.1)
    for name in ("tracker", "serial", "parallel"):  # the quaternions written w, x, y, z
        logs.poses[name] = reorder_quaternions(logs.poses[name], "wxyz")
    paths = write_tum(tmp_path, logs)
    code, out, err = run(
        capsys,
        "solve",
        *log_options(paths),
        "--strict",
    )
    assert code == EXIT_STRICT and out == ""
    assert "Every stream fits with its quaternions read as wxyz" in err
    assert "--quat-order wxyz" in err
    code, out, err = run(capsys, "solve", *log_options(paths), "--quat-order", "wxyz", "--strict")
    assert code == 0, err
