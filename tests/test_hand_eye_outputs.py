"""Two devices (hand-eye, A X = Y B) get the three devices' outputs: --report, --plot, --truth."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from conftest import pose_errors, run
from hand_eye_data import hand_eye_data, with_fault
from stream_data import make_continuous_logs, tum_lines, write_continuous

OFFSET_S = 0.002  # the bound on a recovered clock offset
LOG_ERROR_DEG, LOG_ERROR_M = 0.02, 0.0002
EXACT = 1e-9  # errors against a truth built from the answer itself
TRUE_OFFSET_S = 0.04


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """A camera and a robot arm streaming, the robot's clock 40 ms behind, and its solve."""
    folder = tmp_path_factory.mktemp("hand_eye_logs")
    logs = make_continuous_logs(31, offsets=(TRUE_OFFSET_S,), hand_eye=True, duration_s=10.0)
    paths = write_continuous(folder, logs)
    argv = ["solve", "--tracker", paths["tracker"], "--serial", paths["serial"]]
    return logs, folder, argv


def _solved(capsys, argv, folder, *options):
    out_json = folder / "out.json"
    code, out, err = run(capsys, *argv, "--json", out_json, *options)
    assert code == 0, err
    return json.loads(out_json.read_text()), out, err


def _without_scripts(path) -> str:
    return re.sub(r"<script.*?</script>", "", path.read_text(encoding="utf-8"), flags=re.S)


def test_a_two_device_report_holds_the_answer_and_the_clock_offset(capsys, logs):
    pytest.importorskip("plotly")
    truth_logs, folder, argv = logs
    page = folder / "r.html"
    report, out, _ = _solved(capsys, argv, folder, "--report", page)
    assert f"Wrote the report to {page}" in out
    text = _without_scripts(page)
    for key, title in (("X", "X: flange → marker"), ("Y", "Y: robot base → tracker")):
        quaternion = " ".join(f"{v:.6f}" for v in report[key]["quaternion_wxyz"])
        assert f">{title}</td>" in text and f"<td>{quaternion}</td>" in text, key
    # What three devices only have is left out, not shown empty.
    for absent in ("Z:", "parallel", "lock group", "Observability", "outlier"):
        assert absent not in text, absent
    association = report["association"]
    found, std = association["time_offset"]["serial"], association["time_offset_std"]["serial"]
    assert abs(found - TRUE_OFFSET_S) < OFFSET_S
    assert f"serial {found * 1e3:+.2f} +- {std * 1e3:.2g} ms (estimated)" in text
    assert 'id="stream-timeline"' in page.read_text(encoding="utf-8")
    assert "Verdict: ok" in text and "hand-eye (A X = Y B) converged" in text


def test_the_report_of_an_inverted_log_gives_the_finding_and_its_fix(capsys, tmp_path):
    pytest.importorskip("plotly")
    A, B = with_fault(hand_eye_data(20, 0.1, 0.5, 2), "B inverted")
    times = 1.7e9 + 2.0 * np.arange(len(A))  # sparse logs: a pose every 2 s
    argv = ["solve"]
    for name, poses in (("tracker", A), ("serial", B)):
        metres = poses.copy()
        metres[:, :3, 3] /= 1000.0
        (tmp_path / f"{name}.txt").write_text("\n".join(tum_lines(times, metres)) + "\n")
        argv += [f"--{name}", tmp_path / f"{name}.txt"]
    page = tmp_path / "r.html"
    code, out, err = run(capsys, *argv, "--report", page)
    assert code == 0 and "misfit" in err, err
    text = _without_scripts(page)
    assert '<p class="verdict bad">Verdict: UNUSABLE: misfit;' in text
    finding = re.search(r'<li class="warn">warning: misfit: (.*?)</li>', text)
    assert finding and "The serial stream (B) fits when inverted" in finding.group(1)
    assert "rerun with --invert B" in finding.group(1)
    assert 'id="stream-timeline"' not in text  # sparse logs: no time plot


def test_a_two_device_plot_is_written_at_a_readable_size(capsys, logs):
    pytest.importorskip("matplotlib")
    _, folder, argv = logs
    plot = folder / "r.png"
    code, out, err = run(capsys, *argv, "--plot", plot)
    assert code == 0 and f"Wrote the plot to {plot}" in out, err
    header = plot.read_bytes()[:24]
    assert header[:8] == b"\x89PNG\r\n\x1a\n"
    width = int.from_bytes(header[16:20], "big")  # IHDR: width, height in pixels
    assert width <= 2400, width  # about 1000 measurements in one readable picture


def _turned(T, axis, angle_deg, shift):
    """T with its rotation turned by angle_deg about axis (in its source frame) and its
    translation moved by shift."""
    from stream_data import _rodrigues

    out = np.array(T, dtype=float)
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    out[:3, :3] = out[:3, :3] @ _rodrigues(axis * np.radians(angle_deg))
    out[:3, 3] += shift
    return out


def test_truth_errors_are_the_known_perturbation_of_the_answer(capsys, logs):
    truth_logs, folder, argv = logs
    report, _, _ = _solved(capsys, argv, folder)
    X, Y = (np.array(report[k]["matrix"]) for k in "XY")
    moved = {
        "X": (_turned(X, [1, 2, 3], 0.3, [0.001, -0.002, 0.002]), 0.3, 0.003),
        "Y": (_turned(Y, [0, -1, 1], 0.5, [0.0, 0.004, 0.0]), 0.5, 0.004),
    }
    truth = {"settings": {"length_unit": "mm"}}  # the logs are in metres: converted
    for key, (T, _, _) in moved.items():
        T = T.copy()
        T[:3, 3] *= 1000.0
        truth[key] = T.tolist()
    path = folder / "perturbed.truth.json"
    path.write_text(json.dumps(truth))
    report, out, _ = _solved(capsys, argv, folder, "--truth", path)
    errors = report["truth"]["errors"]
    assert list(errors) == ["X", "Y"] and not report["truth"]["gauge_removed"]
    for key, (_, angle, length) in moved.items():
        assert errors[key]["rotation_deg"] == pytest.approx(angle, abs=EXACT)
        assert errors[key]["translation"] == pytest.approx(length, abs=EXACT)
    assert "Errors against the ground truth: X 0.3 deg, 0.003 m; Y 0.5 deg, 0.004 m" in out


def test_truth_errors_of_the_simulated_logs_are_small(capsys, logs):
    truth_logs, folder, argv = logs
    path = folder / "true.truth.json"
    path.write_text(json.dumps({k: truth_logs.truth[k].tolist() for k in "XY"}))
    report, _, _ = _solved(capsys, argv, folder, "--truth", path)
    for key in "XY":
        rot, trans = pose_errors(np.array(report[key]["matrix"]), truth_logs.truth[key])
        error = report["truth"]["errors"][key]
        assert error["rotation_deg"] == pytest.approx(rot, abs=1e-6) and rot < LOG_ERROR_DEG
        assert error["translation"] == pytest.approx(trans, abs=1e-9) and trans < LOG_ERROR_M


def test_a_truth_of_the_other_model_is_refused_in_one_line(capsys, logs, tmp_path):
    truth_logs, _, argv = logs
    three = tmp_path / "three.truth.json"
    three.write_text(json.dumps({k: np.eye(4).tolist() for k in "XYZ"}))
    code, out, err = run(capsys, *argv, "--truth", three)
    assert code == 2 and out == "" and err.count("\n") == 1, err
    assert err.strip() == (
        f"hybridreg: error: {three}: a ground truth of three devices (A X = Y B Z C) (keys "
        "X, Y, Z), but the data are of two devices (hand-eye, A X = Y B), which need X, Y"
    )
    data = tmp_path / "d.csv"
    assert run(capsys, "simulate", "--out", data, "--seed", "3")[0] == 0
    two = tmp_path / "two.truth.json"
    two.write_text(json.dumps({k: truth_logs.truth[k].tolist() for k in "XY"}))
    code, out, err = run(capsys, "solve", data, "--truth", two)
    assert code == 2 and out == "" and err.count("\n") == 1, err
    assert err.strip() == (
        f"hybridreg: error: {two}: a ground truth of two devices (hand-eye, A X = Y B) (keys "
        "X, Y), but the data are of three devices (A X = Y B Z C), which need X, Y, Z"
    )


def test_ground_truth_errors_need_both_zs_or_neither():
    from hybridreg.simulation import ground_truth_errors

    eye = np.eye(4)
    assert list(ground_truth_errors(eye, eye, None, eye, eye, None)) == ["X", "Y"]
    with pytest.raises(ValueError, match="Z and Z_true: give both"):
        ground_truth_errors(eye, eye, None, eye, eye, eye)
