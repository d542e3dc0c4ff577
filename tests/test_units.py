"""Length units: files declare them, --length-unit gives or checks them, outputs carry them."""

from __future__ import annotations

import json
import re

import hybridreg
import numpy as np
import pytest
from conftest import run
from hybridreg.io import files as io
from hybridreg.io.truth import load_truth, save_truth

FORMATS = ("csv", "npz", "json")


@pytest.fixture
def sim():
    return hybridreg.simulate(seed=3, noise_deg=0.05, noise_mm=0.2)


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("unit", ["mm", "m", "in"])
def test_the_declared_unit_round_trips(tmp_path, sim, fmt, unit):
    path = tmp_path / f"d.{fmt}"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed, length_unit=unit)
    assert io.load(path).length_unit == unit
    assert io.load(path, length_unit=unit).length_unit == unit


@pytest.mark.parametrize("fmt", FORMATS)
def test_an_undeclared_unit_is_unknown_until_given(tmp_path, sim, fmt):
    path = tmp_path / f"d.{fmt}"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed)
    assert io.load(path).length_unit == ""
    assert io.load(path, length_unit="in").length_unit == "in"


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_unit_that_disagrees_with_the_file_is_refused_naming_both(tmp_path, sim, fmt):
    path = tmp_path / f"d.{fmt}"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed, length_unit="mm")
    with pytest.raises(ValueError, match=r"--length-unit m disagrees with .* length unit mm"):
        io.load(path, length_unit="m")


def test_the_csv_declaration_is_a_comment_line(tmp_path, sim):
    path = tmp_path / "d.csv"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed, length_unit="mm")
    assert path.read_text().splitlines()[0] == "# length_unit: mm"


@pytest.mark.parametrize(
    "declaration, message",
    [
        ("# length_unit: cm", r"line 1: length unit must be one of m, mm, in, got 'cm'"),
        (
            "# length_unit: mm\n# length_unit: m",
            r"line 2: length unit m contradicts the earlier mm",
        ),
    ],
)
def test_a_bad_csv_declaration_is_refused(tmp_path, sim, declaration, message):
    path = tmp_path / "d.csv"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed)
    path.write_text(declaration + "\n" + path.read_text())
    with pytest.raises(ValueError, match=re.escape(str(path)) + ": " + message):
        io.load(path)


def test_a_bad_json_unit_is_refused(tmp_path, sim):
    path = tmp_path / "d.json"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed)
    document = json.loads(path.read_text())
    document["length_unit"] = "feet"
    path.write_text(json.dumps(document))
    with pytest.raises(ValueError, match=r"key 'length_unit': length unit must be one of"):
        io.load(path)


def test_simulate_declares_millimetres(capsys, tmp_path):
    code, _, err = run(capsys, "simulate", "--out", tmp_path / "d.csv", "--seed", "1")
    assert code == 0, err
    assert io.load(tmp_path / "d.csv").length_unit == "mm"


def _solve_text(capsys, *argv):
    code, out, err = run(capsys, "solve", *argv)
    assert code == 0, err
    return out


def test_every_printed_length_carries_the_declared_unit(capsys, tmp_path, sim):
    path = tmp_path / "d.csv"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed, length_unit="mm")
    save_truth(tmp_path / "t.json", sim)
    out = _solve_text(capsys, path, "--truth", tmp_path / "t.json", "--json", tmp_path / "r.json")
    assert json.loads((tmp_path / "r.json").read_text())["length_unit"] == "mm"
    assert "length unit" not in out
    assert out.count("translation (mm)") == 4  # X, Y, Z and the residuals
    worst = re.search(r"largest translation residuals: (.*)", out).group(1)
    assert worst.count(" mm)") == 5
    truth = re.search(r"Errors against the ground truth: (.*)", out).group(1)
    assert re.fullmatch(
        r"(X|Y|Z) \S+ deg, \S+ mm; (X|Y|Z) \S+ deg, \S+ mm; Z \S+ deg, \S+ mm", truth
    )
    noise = [line for line in out.splitlines() if "deg about each axis" in line]
    assert noise and all(" mm per component" in line for line in noise)


def test_an_unknown_unit_is_said_once_and_labelled_length_unit(capsys, tmp_path, sim):
    path = tmp_path / "d.csv"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed)
    out = _solve_text(capsys, path, "--json", tmp_path / "r.json")
    assert json.loads((tmp_path / "r.json").read_text())["length_unit"] is None
    assert out.count("not declared") == 1
    rest = [line for line in out.splitlines() if "not declared" not in line]
    assert "translation (length unit)" in out and not any(" mm" in line for line in rest)
    given = _solve_text(capsys, path, "--length-unit", "in")
    assert "not declared" not in given and "translation (in)" in given


def test_length_unit_disagreeing_with_the_file_exits_2(capsys, tmp_path, sim):
    path = tmp_path / "d.csv"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed, length_unit="mm")
    code, out, err = run(capsys, "solve", path, "--length-unit", "m")
    assert code == 2 and out == ""
    assert re.fullmatch(
        r"hybridreg: error: \S+d\.csv: --length-unit m disagrees with the input's length unit "
        r"mm .*\n",
        err,
    )


def test_a_stream_in_metres_refuses_another_unit(capsys, tmp_path):
    from stream_data import log_options, make_logs, write_tum

    paths = write_tum(tmp_path, make_logs(0))
    code, _, err = run(capsys, "solve", *log_options(paths), "--length-unit", "mm")
    assert code == 2 and "disagrees with the input's length unit m" in err


@pytest.mark.parametrize("unit", ["mm", ""])
def test_the_report_labels_lengths_with_the_unit(tmp_path, sim, unit):
    pytest.importorskip("plotly")
    reg = hybridreg.solve(sim.A, sim.B, sim.C, fixed=sim.fixed)
    path = tmp_path / "r.html"
    hybridreg.write_report(reg, sim.A, sim.B, sim.C, path, length_unit=unit)
    text = path.read_text(encoding="utf-8")
    assert text.count("Length unit: not declared") == (0 if unit else 1)
    label = unit or "length unit"
    assert f"translation x, y, z ({label}) ± 1 std" in text
    assert ("(length unit)" in text) == (not unit)


def test_the_report_refuses_an_unknown_unit_name(tmp_path, sim):
    pytest.importorskip("plotly")
    reg = hybridreg.solve(sim.A, sim.B, sim.C, fixed=sim.fixed)
    with pytest.raises(ValueError, match=r"length_unit: length unit must be one of m, mm, in"):
        hybridreg.write_report(reg, sim.A, sim.B, sim.C, tmp_path / "r.html", length_unit="cm")


def test_a_truth_in_millimetres_is_compared_in_the_data_unit(capsys, tmp_path, sim):
    from stream_data import log_options, make_logs, write_tum

    logs = make_logs(4)  # metres; the same simulation's truth file declares mm
    paths = write_tum(tmp_path, logs)
    truth = hybridreg.simulate(10, 10, seed=4)
    save_truth(tmp_path / "t.json", truth)
    out = _solve_text(capsys, *log_options(paths), "--truth", tmp_path / "t.json")
    errors = re.search(r"Errors against the ground truth: (.*)", out).group(1)
    lengths = [float(v) for v in re.findall(r"deg, (\S+) m\b", errors)]
    assert len(lengths) == 3 and max(lengths) < 1e-6  # noise-free: metres, not 1000x off
    loaded = load_truth(tmp_path / "t.json", "m")
    np.testing.assert_allclose(loaded["Y"][:3, 3], truth.Y[:3, 3] / 1000.0)
