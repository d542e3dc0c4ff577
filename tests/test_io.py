"""Data files: round trips, the documented formats, one-line errors, atomic writes."""

from __future__ import annotations

import io as stdio
import json
import os
import re

import hybridreg
import numpy as np
import pytest
from hybridreg.io import files as io
from hybridreg.io import rotations
from hybridreg.io.rotations import rotation_angles_deg
from hybridreg.io.truth import load_truth, save_truth
from hybridreg.io.writing import atomic_write

# CSV goes through quaternions: the matrices come back to round-off.
CSV_ROUND_TRIP = 1e-12
FORMATS = ("csv", "npz", "json")


@pytest.fixture
def sim():
    return hybridreg.simulate(seed=0, noise_deg=0.1, noise_mm=0.5)


def write(path, text):
    path.write_text(text, encoding="utf-8")
    return str(path)


def csv_text(sim, rows=None, header=None):
    """A valid CSV of sim, as text lines (header first)."""
    lines = [",".join(header or io.CSV_COLUMNS)]
    for i in range(len(sim.fixed)) if rows is None else rows:
        values = [sim.fixed[i]]
        for T in (sim.A, sim.B, sim.C):
            t, q = rotations.pose_to_translation_quaternion(T[i])
            values += [repr(float(v)) for v in np.hstack([t, q])]
        lines.append(",".join(values))
    return lines


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("with_labels", [True, False])
def test_round_trip(tmp_path, sim, fmt, with_labels):
    path = tmp_path / f"data.{fmt}"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed if with_labels else None)
    data = io.load(path)
    assert len(data) == 20 and data.path == str(path)
    for name in "ABC":
        np.testing.assert_allclose(
            getattr(data, name), getattr(sim, name), rtol=0, atol=CSV_ROUND_TRIP * 2000
        )
    if with_labels:
        assert list(data.fixed) == list(sim.fixed)
    else:
        assert data.fixed is None


def test_csv_layout_is_the_documented_one(tmp_path, sim):
    path = tmp_path / "data.csv"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed)
    lines = path.read_text().splitlines()
    assert lines[0] == (
        "fixed,A_x,A_y,A_z,A_qw,A_qx,A_qy,A_qz,B_x,B_y,B_z,B_qw,B_qx,B_qy,B_qz,"
        "C_x,C_y,C_z,C_qw,C_qx,C_qy,C_qz"
    )
    first = lines[1].split(",")
    assert first[0] == "C"
    np.testing.assert_allclose([float(v) for v in first[1:4]], sim.A[0, :3, 3])
    w, x, y, z = (float(v) for v in first[4:8])
    assert w >= 0.0
    # Scalar first: w = cos(theta / 2).
    angle = float(rotation_angles_deg(np.eye(3), sim.A[0, :3, :3]))
    assert w == pytest.approx(np.cos(np.radians(angle) / 2.0), abs=1e-12)


def test_hand_written_csv(tmp_path, sim):
    """Columns in any order, spaces, comments, no fixed column, 4-decimal quaternions."""
    names = [c for c in io.CSV_COLUMNS if c != "fixed"][::-1]
    lines = ["# poses from the lab, mm", "  " + ", ".join(names), ""]
    for i in range(20):
        row = {}
        for key, T in zip("ABC", (sim.A, sim.B, sim.C)):
            t, q = rotations.pose_to_translation_quaternion(T[i])
            for field, v in zip(("x", "y", "z", "qw", "qx", "qy", "qz"), np.hstack([t, q])):
                row[f"{key}_{field}"] = f"{v:.4f}" if field.startswith("q") else f"{v:.3f}"
        lines.append(", ".join(row[n] for n in names))
    data = io.load(write(tmp_path / "lab.csv", "\n".join(lines) + "\n"))
    assert data.fixed is None
    err = rotation_angles_deg(sim.A[:, :3, :3], data.A[:, :3, :3])
    assert err.max() < 0.05  # 4 decimals of a quaternion: ~0.01 deg
    assert np.abs(data.B[:, :3, 3] - sim.B[:, :3, 3]).max() <= 0.0005 + 1e-9


def test_all_empty_labels_mean_no_labels(tmp_path, sim):
    path = tmp_path / "d.csv"
    io.save(path, sim.A, sim.B, sim.C, [""] * 20)
    assert io.load(path).fixed is None


def test_lower_case_labels_are_accepted(tmp_path, sim):
    lines = csv_text(sim)
    lines[1] = "c" + lines[1][1:]
    assert io.load(write(tmp_path / "d.csv", "\n".join(lines))).fixed[0] == "C"


# --- malformed files: (file name, content, expected message) -----------------


def _csv_cases(sim):
    good = csv_text(sim, rows=range(4))
    header = good[0]

    def replace_field(line_index, column, value):
        lines = list(good)
        fields = lines[line_index].split(",")
        fields[io.CSV_COLUMNS.index(column)] = value
        lines[line_index] = ",".join(fields)
        return "\n".join(lines)

    unnormalised = list(good)
    fields = unnormalised[3].split(",")
    fields[io.CSV_COLUMNS.index("B_qw")] = repr(float(fields[io.CSV_COLUMNS.index("B_qw")]) * 1.5)
    unnormalised[3] = ",".join(fields)
    return [
        ("empty", "", r"\{f\}: file is empty \(expected a header line fixed,A_x,\.\.\.,C_qz\)"),
        ("blank", "\n  \n", r"\{f\}: file is empty"),
        ("header only", header + "\n", r"\{f\}: no measurements after the header \(line 1\)"),
        (
            "missing column",
            "\n".join(line.rsplit(",", 1)[0] for line in good),
            r"\{f\}: line 1 \(header\): missing column\(s\) C_qz",
        ),
        (
            "unknown column",
            header.replace("A_qw", "A_qW") + "\n" + "\n".join(good[1:]),
            r"\{f\}: line 1 \(header\): unknown column 'A_qW'; expected the columns fixed,A_x,",
        ),
        (
            "no header",
            "\n".join(good[1:]),
            r"\{f\}: line 1 \(header\): no column names in 'C,.*\.\.\.'; the first line must be "
            r"the header fixed,A_x,",
        ),
        (
            "duplicate",
            header + ",A_x\n" + "\n".join(good[1:]),
            r"\{f\}: line 1 \(header\): column 'A_x' appears twice",
        ),
        (
            "short row",
            "\n".join(good[:2] + [good[2].rsplit(",", 1)[0]] + good[3:]),
            r"\{f\}: line 3 \(measurement 1\): expected 22 fields like the header, got 21",
        ),
        (
            "bad number",
            replace_field(2, "B_y", "1.2.3"),
            r"\{f\}: line 3 \(measurement 1\), column B_y: '1\.2\.3' is not a number",
        ),
        (
            "empty number",
            replace_field(4, "C_x", ""),
            r"\{f\}: line 5 \(measurement 3\), column C_x: an empty field is not a number",
        ),
        (
            "nan",
            replace_field(1, "A_z", "nan"),
            r"\{f\}: line 2 \(measurement 0\), column A_z: 'nan' is not a finite number",
        ),
        (
            "non-unit quaternion",
            "\n".join(unnormalised),
            r"\{f\}: line 4 \(measurement 2\), columns B_qw\.\.B_qz: quaternion \(.*\) has norm "
            r"[0-9.]+, not 1 within 0\.001",
        ),
        (
            "bad label",
            replace_field(2, "fixed", "D"),
            r"\{f\}: line 3 \(measurement 1\), column fixed: expected A, B, C or empty, got 'D'",
        ),
    ]


def _npz_cases(sim):
    def npz(name, **arrays):
        buffer = stdio.BytesIO()
        np.savez(buffer, **arrays)
        return buffer.getvalue()

    A, B, C = sim.A, sim.B, sim.C
    bad_row = A.copy()
    bad_row[4, 3, 2] = 0.5
    return [
        ("npz empty", b"", r"\{f\}: file is empty \(expected an NPZ archive of A, B, C\)"),
        ("npz text", b"fixed,A_x\n", r"\{f\}: not an NPZ archive \(no zip signature\)"),
        ("npz npy", _npy_bytes(A), r"\{f\}: a single \.npy array, not an NPZ archive"),
        (
            "npz missing",
            npz("m", A=A, B=B),
            r"\{f\}: missing key\(s\) 'C' \(the archive has 'A', 'B'\)",
        ),
        (
            "npz unknown",
            npz("u", A=A, B=B, C=C, D=C),
            r"\{f\}: unknown key 'D'; expected 'A', 'B', 'C' and optionally 'fixed'",
        ),
        (
            "npz shape",
            npz("s", A=A, B=B[:, :3, :], C=C),
            r"\{f\}: key 'B': expected shape \(n, 4, 4\), got \(20, 3, 4\)",
        ),
        (
            "npz flat",
            npz("f", A=A, B=B, C=C[0]),
            r"\{f\}: key 'C': expected shape \(n, 4, 4\), got \(4, 4\)",
        ),
        (
            "npz dtype",
            npz("t", A=A.astype(str), B=B, C=C),
            r"\{f\}: key 'A': expected numbers, got dtype <U",
        ),
        (
            "npz objects",
            npz("o", A=A, B=B, C=C, fixed=np.array(list(sim.fixed), dtype=object)),
            r"\{f\}: key 'fixed': stored as Python objects, which are not loaded",
        ),
        (
            "npz count",
            npz("c", A=A, B=B, C=C[:-1]),
            r"\{f\}: A, B and C must have the same number of measurements, got 20, 20, 19",
        ),
        (
            "npz last row",
            npz("r", A=bad_row, B=B, C=C),
            r"\{f\}: A\[4\]: last row must be 0 0 0 1, got 0 0 0\.5 1",
        ),
        (
            "npz labels",
            npz("l", A=A, B=B, C=C, fixed=np.array(["C"] * 19)),
            r"\{f\}: fixed: expected 20 labels \(one per measurement\), got 19",
        ),
        (
            "npz bad label",
            npz("b", A=A, B=B, C=C, fixed=np.array(["X"] * 20)),
            r"\{f\}: fixed\[0\]: expected 'A', 'B', 'C' or '', got 'X'",
        ),
    ]


def _npy_bytes(array):
    buffer = stdio.BytesIO()
    np.save(buffer, array)
    return buffer.getvalue()


def _json_cases(sim):
    good = {"fixed": list(sim.fixed), "A": sim.A.tolist(), "B": sim.B.tolist(), "C": sim.C.tolist()}

    def changed(**changes):
        doc = dict(good)
        doc.update(changes)
        return json.dumps(doc)

    three_rows = sim.A.tolist()
    three_rows[2] = three_rows[2][:3]
    return [
        ("json empty", "", r"\{f\}: file is empty \(expected a JSON object with keys A, B, C\)"),
        ("json invalid", '{"A": [1, 2,\n ]}', r"\{f\}: line 2 column 2: invalid JSON"),
        ("json list", "[1, 2]", r"\{f\}: expected a JSON object with keys A, B, C, got a list"),
        (
            "json missing",
            json.dumps({"A": good["A"], "C": good["C"]}),
            r"\{f\}: missing key\(s\) 'B' \(the object has 'A', 'C'\)",
        ),
        ("json unknown", changed(fixd=good["fixed"]), r"\{f\}: unknown key 'fixd'"),
        (
            "json rows",
            changed(A=three_rows),
            r"\{f\}: key 'A', measurement 2: expected a 4x4 matrix \(4 lists of 4 numbers\), got",
        ),
        (
            "json string",
            changed(C="poses"),
            r"\{f\}: key 'C': expected a list of 4x4 matrices, got a str",
        ),
        ("json empty list", changed(B=[]), r"\{f\}: key 'B': no measurements \(empty list\)"),
        (
            "json label",
            changed(fixed=["C"] * 19 + [3]),
            r"\{f\}: key 'fixed', measurement 19: expected 'A', 'B', 'C' or '', got 3",
        ),
    ]


def malformed_cases(sim):
    """(id, file name, bytes, message regex with {f} for the file name)."""
    cases = [
        (name, f"{name.replace(' ', '_')}.csv", text.encode(), regex)
        for name, text, regex in _csv_cases(sim)
    ]
    cases += [
        (name, f"{name.replace(' ', '_')}.npz", data, regex)
        for name, data, regex in _npz_cases(sim)
    ]
    cases += [
        (name, f"{name.replace(' ', '_')}.json", text.encode(), regex)
        for name, text, regex in _json_cases(sim)
    ]
    cases.append(
        (
            "binary csv",
            "binary.csv",
            b"\xff\xfe\x00garbage",
            r"\{f\}: not a UTF-8 text file \(undecodable byte at offset 0\)",
        )
    )
    cases.append(
        (
            "unknown type",
            "data.txt",
            b"1,2,3",
            r"\{f\}: unknown file type \('\.txt'\); use \.csv, \.npz or \.json",
        )
    )
    return cases


MALFORMED = malformed_cases(hybridreg.simulate(seed=0, noise_deg=0.1, noise_mm=0.5))


def test_the_malformed_cases_cover_every_format():
    assert {os.path.splitext(c[1])[1] for c in MALFORMED} == {".csv", ".npz", ".json", ".txt"}
    assert len(MALFORMED) >= 30


@pytest.mark.parametrize("name, filename, content, regex", MALFORMED, ids=[c[0] for c in MALFORMED])
def test_malformed_file_gets_one_line_naming_the_file(tmp_path, name, filename, content, regex):
    path = tmp_path / filename
    path.write_bytes(content)
    with pytest.raises(ValueError) as info:
        io.load(path)
    message = str(info.value)
    assert "\n" not in message
    assert re.search(regex.replace(r"\{f\}", re.escape(str(path))), message), message


def test_missing_file_is_an_oserror(tmp_path):
    with pytest.raises(FileNotFoundError):
        io.load(tmp_path / "nope.csv")


# --- writes -------------------------------------------------------------------


def test_save_checks_before_writing(tmp_path, sim):
    B = sim.B.copy()
    B[2, :3, :3] *= 1.1
    path = tmp_path / "d.csv"
    with pytest.raises(ValueError, match=r"B\[2\]: rotation block is not orthonormal"):
        io.save(path, sim.A, B, sim.C, sim.fixed)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path, sim, monkeypatch, fmt):
    path = tmp_path / f"d.{fmt}"
    path.write_bytes(b"old contents")

    def failing_writer(handle):
        handle.write(b"partial" if "b" in handle.mode else "partial")
        raise OSError(28, "No space left on device")

    real = atomic_write
    monkeypatch.setattr(
        io, "atomic_write", lambda p, write, binary=False: real(p, failing_writer, binary)
    )
    with pytest.raises(OSError, match="No space left"):
        io.save(path, sim.A, sim.B, sim.C, sim.fixed)
    assert path.read_bytes() == b"old contents"
    assert sorted(os.listdir(tmp_path)) == [path.name]


def test_written_files_follow_the_umask(tmp_path, sim):
    path = tmp_path / "d.json"
    io.save(path, sim.A, sim.B, sim.C)
    mask = os.umask(0)
    os.umask(mask)
    assert os.stat(path).st_mode & 0o777 == 0o666 & ~mask


def test_truth_round_trip(tmp_path):
    sim = hybridreg.simulate(seed=3, noise_percent=1.0, outliers=2)
    path = tmp_path / "d.truth.json"
    save_truth(path, sim, data_path=tmp_path / "d.csv")
    truth = load_truth(path)
    for name in "XYZ":
        np.testing.assert_array_equal(truth[name], getattr(sim, name))
    assert truth["outliers"] == list(sim.outliers)
    assert truth["settings"]["noise"] == {"model": "relative", "percent": 1.0, "on": "ABC"}
    assert truth["data"] == "d.csv"
    json.loads(path.read_text(), parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))


def test_truth_file_errors(tmp_path):
    path = write(tmp_path / "t.json", json.dumps({"X": np.eye(4).tolist(), "Y": [[1, 0]]}))
    with pytest.raises(ValueError, match=re.escape(f"{path}: key 'Y': expected Y to have shape")):
        load_truth(path)


def test_quaternion_conversions_agree():
    rng = np.random.default_rng(2)
    sim = hybridreg.simulate(seed=9)
    R = np.concatenate(
        [
            sim.A[:, :3, :3],
            sim.B[:, :3, :3],
            np.eye(3)[None],
            np.diag([1.0, -1.0, -1.0])[None],
            np.diag([-1.0, 1.0, -1.0])[None],
            np.diag([-1.0, -1.0, 1.0])[None],
        ]
    )
    q = rotations.matrix_to_quaternion(R)
    assert np.all(q[:, 0] >= 0.0)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(rotations.quaternion_to_matrix(q), R, atol=1e-14)
    q_random = rng.normal(size=(50, 4))
    q_random /= np.linalg.norm(q_random, axis=1, keepdims=True)
    q_random[q_random[:, 0] < 0] *= -1
    np.testing.assert_allclose(
        rotations.matrix_to_quaternion(rotations.quaternion_to_matrix(q_random)),
        q_random,
        atol=1e-14,
    )
