"""What solve writes: error bars, --json -, --output-format; newcomer fixes."""

from __future__ import annotations

import json
import re

import hybridreg
import numpy as np
import pytest
from conftest import pose_errors, run
from hybridreg.io import files as io
from hybridreg.io import rotations

NOISE = dict(noise_deg=0.05, noise_mm=0.2)
# Printed with 9 significant digits: the exported poses match the JSON to this.
PRINTED = 1e-6


@pytest.fixture
def data_file(tmp_path):
    sim = hybridreg.simulate(seed=21, **NOISE)
    path = tmp_path / "d.csv"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed, length_unit="mm")
    return path


@pytest.mark.parametrize("method", ["ml", "dk"])
def test_error_bars_in_text_and_json(capsys, tmp_path, data_file, method):
    out_json = tmp_path / "r.json"
    code, out, err = run(capsys, "solve", data_file, "--method", method, "--json", out_json)
    assert code == 0, err
    report = json.loads(out_json.read_text())
    data = io.load(data_file)
    poses = (data.A, data.B, data.C)
    if method == "ml":
        expected = hybridreg.solve(*poses, fixed=data.fixed)
    else:  # D-K has no error bars of its own: the analysis at its answer
        reg = hybridreg.solve_dk(*poses, fixed=data.fixed)
        expected = hybridreg.analyze_solution(*poses, reg.X, reg.Y, reg.Z)
    expected = (expected.rotation_std_deg, expected.translation_std)
    for row, key in enumerate("XYZ"):
        np.testing.assert_allclose(report[key]["rotation_std_deg"], expected[0][row], rtol=1e-6)
        np.testing.assert_allclose(report[key]["translation_std"], expected[1][row], rtol=1e-6)
        assert {"matrix", "translation", "quaternion_wxyz"} <= set(report[key])
    assert report["n"] == 20
    lines = [line for line in out.splitlines() if "±" in line]
    assert len(lines) == 6  # translation and rotation of X, Y, Z
    first = f"{report['X']['translation_std'][0]:.2g}"
    assert re.search(rf"translation \(mm\)  x -?[0-9.]+ ± {first}", out)
    assert "deg about the tool frame's x, y, z" in out
    assert "reweightings" not in out and "polish_steps" not in out  # counters: JSON only


def test_json_dash_writes_the_report_to_stdout(capsys, data_file):
    code, out, err = run(capsys, "solve", data_file, "--json", "-")
    assert code == 0, err
    report = json.loads(out)
    assert report["n"] == 20 and "rotation_std_deg" in report["Y"]


def test_json_into_a_missing_folder_names_the_folder(capsys, tmp_path, data_file):
    target = tmp_path / "nope" / "r.json"
    code, out, err = run(capsys, "solve", data_file, "--json", target)
    assert code == 2 and out == ""
    assert err.strip() == f"hybridreg: error: --json: the folder {tmp_path / 'nope'} does not exist"


def test_seed_without_multistart_is_refused(capsys, data_file):
    code, out, err = run(capsys, "solve", data_file, "--seed", 3)
    assert code == 2 and "--seed applies to --init multistart only" in err
    code, out, err = run(capsys, "solve", data_file, "--init", "multistart", "--seed", 3)
    assert code == 0, err


def _quaternion_matrix(xyzw):
    x, y, z, w = xyzw
    return rotations.quaternion_to_matrix(np.array([w, x, y, z]))


def _exported(kind, out):
    """X, Y, Z (4x4) and frame pairs parsed back from an --output-format text."""
    poses, frames = {}, {}
    if kind == "tum":
        rows = [line for line in out.splitlines() if line and not line.startswith("#")]
        keys = re.findall(r"^# ([XYZ]): (\S+) <- (\S+)$", out, re.M)
        for (key, parent, child), row in zip(keys, rows):
            values = [float(v) for v in row.split()]
            poses[key], frames[key] = values, (parent, child)
    elif kind == "tf2":
        commands = [line for line in out.splitlines() if not line.startswith("#")]
        for key, line in zip("XYZ", commands):
            values = [
                float(re.search(rf"--{n} (\S+)", line).group(1))
                for n in ("x", "y", "z", "qx", "qy", "qz", "qw")
            ]
            frames[key] = (
                re.search(r"--frame-id (\S+)", line).group(1),
                re.search(r"--child-frame-id (\S+)", line).group(1),
            )
            poses[key] = values
    else:
        for key in "XYZ":
            block = out.split(f"{key}:\n", 1)[1]
            t = [
                float(v)
                for v in re.search(r"translation: \{x: (\S+), y: (\S+), z: (\S+)\}", block).groups()
            ]
            q = [
                float(v)
                for v in re.search(
                    r"rotation: \{x: (\S+), y: (\S+), z: (\S+), w: (\S+)\}", block
                ).groups()
            ]
            frames[key] = (
                re.search(r"parent_frame: (\S+)", block).group(1),
                re.search(r"child_frame: (\S+)", block).group(1),
            )
            poses[key] = t + q
    out_poses = {}
    for key, values in poses.items():
        T = np.eye(4)
        T[:3, :3] = _quaternion_matrix(values[3:])
        T[:3, 3] = values[:3]
        out_poses[key] = T
    return out_poses, frames


@pytest.mark.parametrize("kind", ["tum", "tf2", "yaml"])
def test_output_formats_carry_x_y_z_with_frames(capsys, data_file, kind):
    code, out, err = run(capsys, "solve", data_file, "--json", "-")
    report = json.loads(out)
    code, out, err = run(capsys, "solve", data_file, "--output-format", kind)
    assert code == 0, err
    poses, frames = _exported(kind, out)
    assert frames == {  # X as tool <- marker: one tf tree with the devices' transforms
        "X": ("tool", "marker"),
        "Y": ("tracker", "serial_base"),
        "Z": ("flange", "parallel_base"),
    }
    for key in "XYZ":
        solved = np.array(report[key]["matrix"])
        solved[:3, 3] /= 1000.0  # metres
        expected = np.linalg.inv(solved) if key == "X" else solved
        rot, trans = pose_errors(poses[key], expected)
        assert rot < PRINTED and trans < PRINTED
    if kind == "tf2":
        assert all(
            line.startswith("ros2 run tf2_ros static_transform_publisher ")
            for line in out.splitlines()
            if not line.startswith("#")
        )


def test_output_format_and_json_to_stdout_exclude_each_other(capsys, data_file):
    code, out, err = run(capsys, "solve", data_file, "--output-format", "tum", "--json", "-")
    assert code == 2 and "choose one" in err


@pytest.mark.parametrize("counts", [(10, 0, 0), (10, 0, 5), (0, 10, 5)])
def test_simulate_with_an_empty_lock_group(capsys, tmp_path, counts):
    sim = hybridreg.simulate(*counts, seed=2)
    assert len(sim.fixed) == sum(counts)
    assert list(sim.fixed) == ["C"] * counts[0] + ["B"] * counts[1] + ["A"] * counts[2]
    np.testing.assert_allclose(sim.A @ sim.X, sim.Y @ sim.B @ sim.Z @ sim.C, atol=1e-9)
    code, out, err = run(
        capsys,
        "simulate",
        "--out",
        tmp_path / "s.csv",
        "--seed",
        2,
        "--n-parallel-locked",
        counts[0],
        "--n-serial-locked",
        counts[1],
        "--n-tracker-locked",
        counts[2],
    )
    assert code == 0, err
