"""Two devices, hand-eye A X = Y B: the verdict (hybridreg.solve_hand_eye)."""

from __future__ import annotations

import warnings

import hybridreg
import numpy as np
import pytest
from conftest import pose_errors, run
from hand_eye_data import FAULTS, hand_eye_data, with_fault
from stream_data import tum_lines

# Worst errors of X and Y at 20 poses with 0.1 deg / 0.5 mm on both streams.
MAX_ERROR_DEG, MAX_ERROR_MM = 0.5, 5.0
EXPECTED = {  # fault -> (stream named, fault named)
    "A inverted": ("A", "inverted"),
    "B inverted": ("B", "inverted"),
    "A xyzw": ("A", "quaternion_order"),
    "B xyzw": ("B", "quaternion_order"),
    "A metres": ("AB", "length_unit"),  # either stream can be in the other unit
    "B metres": ("AB", "length_unit"),
    "paired +1": ("AB", "pairing"),
}


def _solve_quietly(A, B, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return hybridreg.solve_hand_eye(A, B, **kwargs)


@pytest.mark.parametrize("seed", range(4))
def test_clean_hand_eye_data_get_an_ok_verdict_and_the_truth(seed):
    data = hand_eye_data(20, 0.1, 0.5, seed)
    reg = _solve_quietly(data.A, data.B)
    assert reg.verdict.ok, reg.verdict.findings
    for key in "XY":
        rot, trans = pose_errors(getattr(reg, key), getattr(data, key))
        assert rot < MAX_ERROR_DEG and trans < MAX_ERROR_MM, (key, rot, trans)


@pytest.mark.parametrize("fault", FAULTS)
def test_each_fault_is_unusable_and_names_the_stream(fault):
    A, B = with_fault(hand_eye_data(20, 0.1, 0.5, 1), fault)
    with pytest.warns(hybridreg.UnusableWarning, match="misfit"):
        reg = hybridreg.solve_hand_eye(A, B)
    assert not reg.verdict.usable and reg.verdict.codes[0] == "misfit"
    suspect = reg.verdict.diagnosis.suspect
    streams, kind = EXPECTED[fault]
    assert suspect.fault == kind and suspect.stream in streams, suspect
    if kind == "length_unit":  # both explanations are named
        assert suspect.or_instead.startswith("--length-scale ")
    # The fix it names makes the data fit again (a pairing only its author can mend).
    if kind != "pairing":
        fixed = hybridreg.correct(A, B, np.tile(np.eye(4), (len(A), 1, 1)), **_fix(suspect))
        assert _solve_quietly(fixed[0], fixed[1]).verdict.ok


def _fix(suspect):
    streams = list(suspect.stream)
    if suspect.fault == "inverted":
        return {"invert_streams": streams}
    if suspect.fault == "quaternion_order":  # with_fault re-read them as xyzw
        return {
            "quat_order": dict.fromkeys(streams, suspect.detail),
            "read_as": dict.fromkeys(streams, "xyzw"),
        }
    return {"length_scale": dict.fromkeys(streams, float(suspect.detail))}


def test_few_poses_are_a_caution():
    data = hand_eye_data(5, 0.05, 0.2, 3)
    reg = _solve_quietly(data.A, data.B)
    assert reg.verdict.usable and "few_measurements" in reg.verdict.codes


def _write_logs(tmp_path, A, B):
    times = 1.7e9 + 2.0 * np.arange(len(A))
    paths = {}
    for name, poses in (("tracker", A), ("serial", B)):
        metres = poses.copy()
        metres[:, :3, 3] /= 1000.0
        paths[name] = tmp_path / f"{name}.txt"
        paths[name].write_text("\n".join(tum_lines(times, metres)) + "\n")
    return ["solve", "--tracker", paths["tracker"], "--serial", paths["serial"]]


def test_the_command_line_prints_the_verdict_and_strict_fails_an_inverted_log(capsys, tmp_path):
    data = hand_eye_data(20, 0.1, 0.5, 2)
    argv = _write_logs(tmp_path, *with_fault(data, "B inverted"))
    code, out, err = run(capsys, *argv, "--strict")
    assert code == 3 and out == ""
    assert "strict: misfit" in err and "--invert B" in err, err
    code, out, err = run(capsys, *argv)
    assert code == 0 and out.startswith("Verdict: UNUSABLE (misfit")
    code, out, err = run(capsys, *argv, "--strict", "--invert", "serial")
    assert code == 0 and err == "" and out.startswith("Verdict: ok"), err
