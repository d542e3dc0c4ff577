"""Two devices, hand-eye A X = Y B: the verdict (hybridreg.solve_hand_eye)."""

from __future__ import annotations

import json
import warnings

import hybridreg
import numpy as np
import pytest
from conftest import pose_errors, run
from hand_eye_data import FAULTS, hand_eye_data, with_fault
from hybridreg.diagnosis import invert
from stream_data import tum_lines

# Continuous logs: the clock offset within 2 ms (issue 23), X and Y within 0.02 deg / 0.2 mm.
OFFSET_S, LOG_ERROR_DEG, LOG_ERROR_M = 0.002, 0.02, 0.0002
# Worst errors of X and Y at 20 poses with 0.1 deg / 0.5 mm on both streams.
MAX_ERROR_DEG, MAX_ERROR_MM = 0.5, 5.0
EXPECTED = {  # fault -> (stream named, fault named)
    "A inverted": ("AB", "inverted"),  # A^-1 Y = X B: either stream, X and Y swapped
    "B inverted": ("AB", "inverted"),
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
    if kind in ("length_unit", "inverted"):  # both explanations are named
        assert suspect.or_instead.startswith(suspect.fix.split()[0])
        assert fault[0] in suspect.fix + suspect.or_instead
    # The fix it names makes the data fit again (a pairing only its author can mend).
    if kind != "pairing":
        assert "hybridreg.correct(A, B, None, " in suspect.advice()
        fixed_a, fixed_b, none = hybridreg.correct(A, B, None, **_fix(suspect))
        assert none is None and _solve_quietly(fixed_a, fixed_b).verdict.ok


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


@pytest.mark.parametrize("fault", ["A inverted", "B inverted"])
def test_an_inverted_stream_is_unusable_at_five_poses_too(fault):
    """With 5 poses the data's own fit (trimmed to 3) can absorb an inversion; the refined
    answer then misfits them, and that is unusable."""
    for seed in range(10):
        A, B = with_fault(hand_eye_data(5, 0.02, 0.1, seed), fault)
        verdict = _solve_quietly(A, B).verdict
        assert not verdict.usable and verdict.codes[0] in ("misfit", "answer_misfit"), seed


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
    code, out, err = run(capsys, *argv, "--invert", "parallel")
    assert code == 2 and "name C (parallel), but two logs have only A" in err, err


def test_two_devices_publish_y_and_the_marker_on_the_flange_in_metres(capsys, tmp_path):
    # tracker -Y-> serial_base -B-> flange -X^-1-> marker, as the three-device tree.
    from hybridreg.io.rotations import quaternion_to_matrix

    data = hand_eye_data(20, 0.05, 0.2, 4)
    argv = _write_logs(tmp_path, data.A, data.B)
    code, out, err = run(capsys, *argv, "--output-format", "tf2")
    assert code == 0, err
    lines = out.strip().splitlines()
    assert len(lines) == 2
    published = {}
    for line in lines:
        words = line.split()
        value = {words[k][2:]: float(words[k + 1]) for k in range(4, 18, 2)}
        pose = np.eye(4)
        pose[:3, :3] = quaternion_to_matrix(
            np.array([[value["qw"], value["qx"], value["qy"], value["qz"]]])
        )[0]
        pose[:3, 3] = [value["x"], value["y"], value["z"]]
        published[(words[-3], words[-1])] = pose
    truth = {("tracker", "serial_base"): data.Y, ("flange", "marker"): np.linalg.inv(data.X)}
    for frames, want in truth.items():
        want = want.copy()
        want[:3, 3] /= 1000.0  # the logs' millimetres, published in metres
        rot, trans = pose_errors(published[frames], want)
        assert rot < 0.1 and trans < 1e-3, frames
    code, out, err = run(capsys, *argv, "--output-format", "tf2", "--frames", "Z=a:b")
    assert code == 2 and "'Z' is not one of X, Y, A, B" in err, err


def test_a_fault_in_a_continuous_log_is_named_and_its_fix_applies_before_the_offset(
    capsys, tmp_path
):
    """The clock offset estimated on an inverted robot log is off; the diagnosis reads the
    logs again with each suspect applied, and --invert fixes the log before pairing, so the
    offset and the answer come out right."""
    from stream_data import make_continuous_logs, write_continuous

    logs = make_continuous_logs(23, offsets=(0.04,), hand_eye=True, duration_s=12.0)
    poses = {**logs.poses, "serial": invert(logs.poses["serial"])}
    paths = write_continuous(tmp_path, type(logs)(logs.times, poses, logs.truth, logs.offsets, 0))
    argv = ["solve", "--tracker", paths["tracker"], "--serial", paths["serial"], "--strict"]
    code, out, err = run(capsys, *argv)
    assert code == 3 and "fits when inverted" in err and "--invert B" in err, err
    code, out, err = run(capsys, *argv, "--invert", "serial", "--json", tmp_path / "out.json")
    assert code == 0, err
    report = json.loads((tmp_path / "out.json").read_text())
    assert abs(report["association"]["time_offset"]["serial"] - 0.04) < OFFSET_S
    for key in "XY":
        rot, trans = pose_errors(np.array(report[key]["matrix"]), logs.truth[key])
        assert rot < LOG_ERROR_DEG and trans < LOG_ERROR_M, (key, rot, trans)


# --- the refined fit (the default) --------------------------------------------

EXACT_DEG, EXACT_MM = 1e-7, 1e-6
SEEDS = 30


def _errors(T, T_true):
    return np.array(pose_errors(T, T_true))


def test_the_refined_fit_is_closer_to_the_truth_than_the_closed_form_on_average():
    closed, refined = [], []
    for seed in range(SEEDS):
        data = hand_eye_data(20, 0.5, 2.0, seed)
        reg = _solve_quietly(data.A, data.B)
        assert reg.method == "refined" and reg.converged
        for key in "XY":
            truth = getattr(data, key)
            closed.append(_errors(getattr(reg.closed_form, key), truth))
            refined.append(_errors(getattr(reg, key), truth))
    closed, refined = np.mean(closed, axis=0), np.mean(refined, axis=0)
    assert refined[0] < 0.9 * closed[0] and refined[1] < closed[1], (closed, refined)


def test_noise_free_data_are_fitted_exactly():
    data = hand_eye_data(10, 0.0, 0.0, 5)
    reg = _solve_quietly(data.A, data.B)
    for key in "XY":
        rot, trans = pose_errors(getattr(reg, key), getattr(data, key))
        assert rot < EXACT_DEG and trans < EXACT_MM, (key, rot, trans)


def test_without_refinement_the_answer_is_the_closed_form():
    data = hand_eye_data(12, 0.1, 0.5, 6)
    reg = _solve_quietly(data.A, data.B, refine=False)
    closed = hybridreg.solve_ax_yb(data.A, data.B)
    assert reg.method == "ax_yb" and reg.iterations == 0
    np.testing.assert_array_equal(reg.X, closed.X)
    assert np.all(np.isfinite(reg.rotation_std_deg))


def test_the_error_bars_cover_the_truth():
    """The truth inside the 95 % ellipsoid of X and of Y in most data sets, and the
    normalised errors of chi-square(6) size (error bars neither too small nor too wide)."""
    from hybridreg.uncertainty import tangent_error
    from scipy.stats import chi2

    nees = []
    for seed in range(3 * SEEDS):
        data = hand_eye_data(20, 0.1, 0.5, 100 + seed)
        reg = _solve_quietly(data.A, data.B)
        for k, key in enumerate("XY"):
            e = tangent_error(getattr(reg, key), getattr(data, key))
            block = reg.covariance[6 * k : 6 * k + 6, 6 * k : 6 * k + 6]
            nees.append(e @ np.linalg.solve(block, e))
    nees = np.array(nees)
    assert np.mean(nees <= chi2.ppf(0.95, 6)) > 0.85 and 4.0 < np.mean(nees) < 9.0, (
        np.mean(nees <= chi2.ppf(0.95, 6)),
        np.mean(nees),
    )


def test_rotations_about_one_axis_leave_the_answer_undetermined():
    data = hand_eye_data(10, 0.0, 0.0, 7)
    axis_z = np.tile(np.eye(4), (10, 1, 1))
    angles = np.linspace(0.2, 2.0, 10)
    axis_z[:, 0, 0] = axis_z[:, 1, 1] = np.cos(angles)
    axis_z[:, 1, 0], axis_z[:, 0, 1] = np.sin(angles), -np.sin(angles)
    axis_z[:, :3, 3] = np.random.default_rng(7).normal(size=(10, 3)) * 100.0
    A = data.Y @ axis_z @ np.linalg.inv(data.X)
    reg = _solve_quietly(A, axis_z)
    assert "undetermined" in reg.verdict.codes and not reg.verdict.usable


def _residuals(A, B, X, Y):
    """NumPy (SciPy) residuals of A X = Y B: rotation vectors, flange frame; translations."""
    from scipy.spatial.transform import Rotation

    lhs, rhs = A @ X, Y @ B
    rotation = Rotation.from_matrix(np.swapaxes(rhs[:, :3, :3], 1, 2) @ lhs[:, :3, :3])
    return rotation.as_rotvec(), lhs[:, :3, 3] - rhs[:, :3, 3]


def _moved(T, step):
    from scipy.spatial.transform import Rotation

    out = T.copy()
    out[:3, :3] = T[:3, :3] @ Rotation.from_rotvec(step[:3]).as_matrix()
    out[:3, 3] += step[3:]
    return out


def test_the_fit_minimises_its_weighted_cost_with_the_noise_it_reports():
    """Against a NumPy cost: the reported noise is the residuals' RMS over 3 n - 6, and one
    standard deviation along any tangent direction of X or Y raises the weighted cost."""
    n = 15
    data = hand_eye_data(n, 0.3, 1.0, 8)
    reg = _solve_quietly(data.A, data.B)
    rotation, translation = _residuals(data.A, data.B, reg.X, reg.Y)
    dof = 3 * n - 6
    np.testing.assert_allclose(np.degrees(np.sqrt(np.sum(rotation**2) / dof)), reg.noise[0])
    np.testing.assert_allclose(np.sqrt(np.sum(translation**2) / dof), reg.noise[1])
    sigma_rot, sigma_trans = np.radians(reg.noise[0]), reg.noise[1]

    def cost(X, Y):
        r, t = _residuals(data.A, data.B, X, Y)
        return np.sum(r**2) / sigma_rot**2 + np.sum(t**2) / sigma_trans**2

    best = cost(reg.X, reg.Y)
    for k in range(12):
        for sign in (1.0, -1.0):
            step = np.zeros(12)
            step[k] = sign * np.sqrt(reg.covariance[k, k])
            X, Y = _moved(reg.X, step[:6]), _moved(reg.Y, step[6:])
            assert cost(X, Y) > best, (k, sign)


def test_a_hand_eye_result_is_a_value_with_a_short_repr():
    import copy
    import dataclasses

    data = hand_eye_data(20, 0.05, 0.2, 1)
    reg = _solve_quietly(data.A, data.B)
    assert reg == copy.deepcopy(reg)
    other = dataclasses.replace(reg, iterations=reg.iterations + 1)
    assert reg != other
    with pytest.raises(TypeError):
        hash(reg)
    with pytest.raises(ValueError):
        reg.X[0, 0] = 1.0  # read-only
    assert len(repr(reg)) <= 600 and repr(reg).startswith("HandEyeRegistration(method=")


@pytest.mark.parametrize("seed", [0, 2])
def test_a_suspect_that_makes_the_fit_worse_explains_nothing(tmp_path, seed):
    """A camera whose error drifts slowly (filtered, as a visual-inertial device's: 0.3 deg
    and 5 mm averaged over 6 s, 7 readings a second) makes neighbouring readings agree
    better than the fit does. Pairing each reading with the next measurement's passes the
    model-free checks there only by adding noise: its fit's rotation residuals grow 7-11
    fold. Such a suspect is not named (the real Tango logs, subsampled to 7 Hz, showed it)."""
    from hybridreg.diagnosis import diagnose_hand_eye
    from stream_data import make_continuous_logs, write_continuous

    logs = make_continuous_logs(
        seed,
        duration_s=40,
        rates_hz=(7.0, 7.0, 7.0),
        noise_deg=0.3,
        noise_mm=5,
        hand_eye=True,
        noise_smoothing_s=6.0,
    )
    paths = write_continuous(tmp_path, logs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        data = hybridreg.load_streams(
            tracker=paths["tracker"], serial=paths["serial"], segments="all", max_gap=0.5
        )
    diagnosis = diagnose_hand_eye(data.A, data.B)
    assert not diagnosis.consistent
    suspect = diagnosis.suspect
    assert suspect is None or any(a < b for a, b in zip(suspect.after, suspect.before))
    assert "none of" in diagnosis.message
