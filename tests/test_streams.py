"""Per-device logs: readers, time association, and one-line errors for bad files."""

from __future__ import annotations

import json
import re
import warnings

import hybridreg
import numpy as np
import pytest
from conftest import pose_errors, run
from hybridreg.io.rotations import euler_to_matrix, pose_to_translation_quaternion
from stream_data import (
    MM_PER_M,
    STREAMS,
    log_options,
    make_continuous_logs,
    make_logs,
    tum_lines,
    write_continuous,
    write_tum,
)

# The bar for three jittered logs: X, Y, Z within these of the truth.
TRUTH_DEG, TRUTH_M = 0.5, 5.0 / MM_PER_M
NOISE = dict(noise_deg=0.02, noise_mm=0.1)
# Readers of one data set in different formats agree to the printed digits.
SAME_POSE = 1e-8


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_three_jittered_tum_logs_solve_to_the_truth(capsys, tmp_path, seed):
    logs = make_logs(seed, **NOISE)
    paths = write_tum(tmp_path, logs)
    out_json = tmp_path / "out.json"
    code, out, err = run(
        capsys,
        "solve",
        *log_options(paths),
        "--format",
        "tum",
        "--json",
        out_json,
    )
    assert code == 0, err
    report = json.loads(out_json.read_text())
    assert report["n"] == logs.n_measurements
    assert report["association"]["skipped"] == {
        "tracker": logs.n_extra_tracker,
        "serial": 0,
        "parallel": 0,
    }
    assert report["length_unit"] == "m"
    for key in "XYZ":
        rot, trans = pose_errors(np.array(report[key]["matrix"]), logs.truth[key])
        assert rot < TRUTH_DEG and trans < TRUTH_M, (key, rot, trans)
    assert f"{logs.n_extra_tracker}" in out and "skipped" in out and "(m)" in out


def test_load_streams_returns_a_dataset_in_measurement_order(tmp_path):
    logs = make_logs(3)
    paths = write_tum(tmp_path, logs)
    data = hybridreg.load_streams(
        tracker=paths["tracker"], serial=paths["serial"], parallel=paths["parallel"], format="tum"
    )
    assert isinstance(data, hybridreg.Dataset) and data.fixed is None
    assert len(data) == logs.n_measurements and data.skipped["tracker"] == logs.n_extra_tracker
    np.testing.assert_allclose(data.B, logs.poses["serial"], atol=SAME_POSE)
    np.testing.assert_allclose(data.C, logs.poses["parallel"], atol=SAME_POSE)
    # Timestamps are written with microseconds.
    measured = np.abs(logs.times["tracker"][:, None] - data.times).min(axis=1) < 1e-6
    np.testing.assert_allclose(data.A, logs.poses["tracker"][measured], atol=SAME_POSE)


def test_a_tight_max_dt_drops_jittered_readings(tmp_path):
    logs = make_logs(4, jitter_s=0.002)
    paths = write_tum(tmp_path, logs)
    loose = hybridreg.load_streams(*paths.values(), max_dt=0.010)
    tight = hybridreg.load_streams(*paths.values(), max_dt=0.0015)
    assert len(loose) == logs.n_measurements
    assert 0 < len(tight) < logs.n_measurements
    assert tight.skipped["serial"] == logs.n_measurements - len(tight)


def _ethz(path, times, poses):
    t, q = pose_to_translation_quaternion(poses)
    rows = [
        f"{s:.6f}, " + ", ".join(f"{v:.10f}" for v in (*p, *r[1:], r[0]))
        for s, p, r in zip(times, t, q)
    ]
    path.write_text("t, x, y, z, q_x, q_y, q_z, q_w\n" + "\n".join(rows) + "\n")


def _columns(path, times, poses, kind):
    from scipy.spatial.transform import Rotation

    t = poses[:, :3, 3]
    R = Rotation.from_matrix(poses[:, :3, :3])
    if kind == "wxyz":
        header, values = "time,qw,qx,qy,qz,x,y,z", np.c_[times, R.as_quat(scalar_first=True), t]
    elif kind == "ns":
        header, values = "timestamp_ns,x,y,z,qx,qy,qz,qw", np.c_[times * 1e9, t, R.as_quat()]
    elif kind == "rotvec":
        header, values = "timestamp,tx,ty,tz,rx,ry,rz", np.c_[times, t, R.as_rotvec()]
    else:
        header = "t,x,y,z,e1_deg,e2_deg,e3_deg"
        values = np.c_[times, t, R.as_euler(kind, degrees=True)]
    path.write_text(
        header + "\n" + "\n".join(",".join(f"{v:.10f}" for v in row) for row in values) + "\n"
    )


@pytest.mark.parametrize("kind", ["ethz", "wxyz", "ns", "rotvec", "xyz", "ZYX"])
def test_other_formats_read_the_same_measurements(tmp_path, kind):
    logs = make_logs(5)
    reference = hybridreg.load_streams(*write_tum(tmp_path, logs).values())
    paths = []
    for name in ("tracker", "serial", "parallel"):
        path = tmp_path / f"{name}.csv"
        if kind == "ethz":
            _ethz(path, logs.times[name], logs.poses[name])
        else:
            _columns(path, logs.times[name], logs.poses[name], kind)
        paths.append(path)
    fmt = "ethz" if kind == "ethz" else "columns"
    euler = kind if kind in ("xyz", "ZYX") else None
    data = hybridreg.load_streams(*paths, format=fmt, euler=euler)
    for key in "ABC":
        np.testing.assert_allclose(getattr(data, key), getattr(reference, key), atol=1e-7)
    assert data.length_unit == ("m" if kind == "ethz" else "")


@pytest.mark.parametrize("sequence", ["xyz", "zyx", "XYZ", "ZYX", "zxz", "YXY"])
def test_euler_convention_matches_scipy(sequence):
    from scipy.spatial.transform import Rotation

    angles = np.random.default_rng(0).uniform(-3.0, 3.0, size=(8, 3))
    expected = Rotation.from_euler(sequence, angles).as_matrix()
    np.testing.assert_allclose(euler_to_matrix(angles, sequence), expected, atol=1e-12)


def _bad_logs(tmp_path, fault):
    logs = make_logs(6, extra_tracker=0)
    paths = write_tum(tmp_path, logs)
    lines = paths["serial"].read_text().splitlines()
    if fault == "timestamp":
        lines[4] = "12:30:01" + lines[4][lines[4].index(" ") :]
    elif fault == "order":
        lines[5] = lines[3]
    elif fault == "columns":
        lines[4] = lines[4].rsplit(" ", 1)[0]
    elif fault == "quaternion":
        fields = lines[4].split()
        fields[-1] = "0.2"
        lines[4] = " ".join(fields)
    elif fault == "overlap":
        shifted = logs.times["serial"] + 1e5
        lines = ["# late clock"] + tum_lines(shifted, logs.poses["serial"])
    paths["serial"].write_text("\n".join(lines) + "\n")
    return paths


@pytest.mark.parametrize(
    "fault, pattern",
    [
        ("timestamp", r"serial\.txt: line 5: timestamp '12:30:01' is not a number"),
        ("order", r"serial\.txt: line 6: timestamp .* does not increase \(line 5 has"),
        ("columns", r"serial\.txt: line 5: expected 8 fields .*got 7"),
        ("quaternion", r"serial\.txt: line 5: quaternion has norm .* not 1"),
        (
            "overlap",
            r"serial\.txt: the serial stream \(lines 2-21, .*\) does not overlap the "
            r"tracker stream's times \(.*tracker\.txt: lines 2-21",
        ),
    ],
)
def test_bad_stream_files_give_one_line_naming_file_line_and_fault(
    capsys, tmp_path, fault, pattern
):
    paths = _bad_logs(tmp_path, fault)
    code, out, err = run(
        capsys,
        "solve",
        *log_options(paths),
    )
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1 and err.startswith("hybridreg: error: "), err
    assert re.search(pattern, err), err


def test_a_reading_written_twice_is_dropped_and_counted(tmp_path):
    # ethz-asl's Tango logs repeat some lines exactly: the copy is no new reading.
    from hybridreg.io.streams import read_stream

    logs = make_logs(6, extra_tracker=0)
    paths = write_tum(tmp_path, logs)
    lines = paths["serial"].read_text().splitlines()
    paths["serial"].write_text("\n".join(lines[:5] + [lines[4]] + lines[5:]) + "\n")
    stream = read_stream(paths["serial"])
    (tmp_path / "once").mkdir()
    once = read_stream(write_tum(tmp_path / "once", logs)["serial"])
    assert stream.duplicates == 1 and np.array_equal(stream.poses, once.poses)
    data = hybridreg.load_streams(**paths)
    (tmp_path / "again").mkdir()
    again = hybridreg.load_streams(**write_tum(tmp_path / "again", logs))
    assert data.skipped["serial"] == again.skipped["serial"] + 1
    np.testing.assert_array_equal(data.B, again.B)
    # The same time with another pose is no copy: refused as before.
    fields = lines[4].split()
    fields[1] = str(float(fields[1]) + 0.01)
    paths["serial"].write_text("\n".join(lines[:5] + [" ".join(fields)] + lines[5:]) + "\n")
    with pytest.raises(
        ValueError, match=r"line 6: timestamp [0-9.]+ does not increase \(line 5 has"
    ):
        read_stream(paths["serial"])


@pytest.mark.parametrize(
    "argv, pattern",
    [
        (["--format", "tum"], r"--format applies to --tracker/--serial/--parallel logs"),
        (["--time-offset", "auto"], r"--time-offset applies to --tracker/--serial/--parallel"),
        (["--time-offset", "soon"], r"--time-offset: expected auto, none or seconds, got 'soon'"),
        (["--tracker", "t.txt"], r"give one input"),
    ],
)
def test_input_options_that_do_not_fit_are_refused(capsys, tmp_path, argv, pattern):
    data = tmp_path / "d.csv"
    hybridreg.save(data, *(getattr(hybridreg.simulate(seed=1), k) for k in "ABC"))
    code, out, err = run(capsys, "solve", data, *argv)
    assert code == 2 and re.search(pattern, err), err


def test_missing_log_is_named(capsys, tmp_path):
    paths = write_tum(tmp_path, make_logs(7))
    code, out, err = run(
        capsys, "solve", "--tracker", paths["tracker"], "--parallel", paths["parallel"]
    )
    assert code == 2 and "missing --serial" in err


@pytest.mark.parametrize(
    "header, euler, pattern",
    [
        ("t,x,y,z,e1,e2,e3", None, r"line 1 \(header\): Euler angle columns need their convention"),
        ("t,x,y,z,qw,qx,qy,qz", "xyz", r"euler='xyz' given but the file has no Euler angle"),
        ("t,x,y,z,qw,qx,qy", None, r"expected one orientation: .* found none"),
        ("t,x,y,z,qw,qx,qy,qz,rx,ry,rz", None, r"found quaternion and rotation vector"),
        ("x,y,z,qw,qx,qy,qz", None, r"expected a time column"),
        ("t,x,y,z,e1,e2,e3", "xxz", r"euler must be 3 axes"),
    ],
)
def test_columns_header_faults_are_named(tmp_path, header, euler, pattern):
    path = tmp_path / "log.csv"
    width = len(header.split(","))
    path.write_text(header + "\n" + ",".join(["0.5"] * width) + "\n")
    with pytest.raises(ValueError, match=pattern):
        hybridreg.load_streams(path, path, path, format="columns", euler=euler)


# --- continuous logs: interpolation, still segments, clock offsets ---------------

# Interpolation of an exactly known motion agrees to rounding.
EXACT = 1e-9
# The bars: offsets within 2 ms; X, Y, Z within 2x the one-clock errors plus these.
OFFSET_S = 0.002
EXTRA_DEG, EXTRA_M = 0.02, 0.2 / MM_PER_M
# Stop-and-go logged continuously: worst error of X, Y, Z.
STILL_DEG, STILL_M = 0.05, 0.5 / MM_PER_M


def _turning(times):
    """A pose turning at a constant rate about a fixed axis while moving in a line."""
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    angle = 0.7 * times  # rad, 0.7 rad/s
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R = np.eye(3) + np.sin(angle)[:, None, None] * K + (1 - np.cos(angle))[:, None, None] * (K @ K)
    T = np.tile(np.eye(4), (times.size, 1, 1))
    T[:, :3, :3] = R
    T[:, :3, 3] = np.c_[0.1 * times, -0.05 * times, 0.3 + 0.02 * times]
    return T


def test_interpolation_recovers_a_constant_rate_motion_and_refuses_gaps():
    from hybridreg.io.interpolation import interpolate

    times = np.arange(0.0, 10.0, 0.02)
    keep = (times < 4.0) | (times > 4.5)  # a 0.52 s dropout
    times = times[keep]
    at = np.random.default_rng(0).uniform(-1.0, 11.0, size=500)
    poses, valid = interpolate(times, _turning(times), at, max_gap=0.1)
    expected = (at >= 0.0) & (at <= times[-1]) & ~((at > 3.98) & (at < 4.52))
    np.testing.assert_array_equal(valid, expected)
    np.testing.assert_allclose(poses[valid], _turning(at[valid]), atol=EXACT)


def _solve_logs(capsys, tmp_path, logs, *options, method="dk"):
    """Solve through the CLI; D-K by default (PN's ML fit of 3000 measurements takes tens
    of seconds)."""
    paths = write_continuous(tmp_path, logs)
    out_json = tmp_path / "out.json"
    code, out, err = run(
        capsys, "solve", *log_options(paths), "--method", method, "--json", out_json, *options
    )
    assert code == 0, err
    report = json.loads(out_json.read_text())
    errors = {k: pose_errors(np.array(report[k]["matrix"]), logs.truth[k]) for k in "XYZ"}
    return report, errors, out, err


def test_continuous_motion_on_one_clock_is_every_tracker_reading_interpolated(capsys, tmp_path):
    logs = make_continuous_logs(0)
    report, errors, out, _ = _solve_logs(capsys, tmp_path, logs, "--time-offset", "none")
    association = report["association"]
    assert association["segments"] == "all" and "continuous motion" in out
    # Tracker readings outside the robots' span are dropped and counted.
    robots = [logs.times[n] for n in ("serial", "parallel")]
    inside = (logs.times["tracker"] >= max(t[0] for t in robots)) & (
        logs.times["tracker"] <= min(t[-1] for t in robots)
    )
    assert report["n"] == inside.sum()
    assert association["skipped"]["tracker"] == (~inside).sum() > 0
    for key, (rot, trans) in errors.items():
        assert rot < 2 * EXTRA_DEG and trans < 2 * EXTRA_M, (key, rot, trans)


@pytest.mark.parametrize("offsets", [(0.04, 0.04), (-0.08, -0.08), (0.15, 0.15), (0.04, -0.08)])
def test_clock_offsets_are_recovered_and_applied(capsys, tmp_path, offsets):
    one_clock = _solve_logs(capsys, tmp_path, make_continuous_logs(1), "--time-offset", "none")[1]
    logs = make_continuous_logs(1, offsets=offsets)
    report, errors, out, _ = _solve_logs(capsys, tmp_path, logs)
    association = report["association"]
    for name, true in logs.offsets.items():
        found, std = association["time_offset"][name], association["time_offset_std"][name]
        assert abs(found - true) < OFFSET_S, (name, found, true)
        assert 0.0 < std < OFFSET_S and abs(found - true) < 4 * std, (name, std)
        assert association["time_offset_how"][name] == "estimated"
        assert f"{name} {1e3 * found:+.2f} +- " in out
    for key, (rot, trans) in errors.items():
        rot_1, trans_1 = one_clock[key]
        assert rot < 2 * rot_1 + EXTRA_DEG and trans < 2 * trans_1 + EXTRA_M, (key, rot, trans)


def _worst_rotation_error(data, truth) -> float:
    reg = hybridreg.solve_dk(data.A, data.B, data.C)
    return max(pose_errors(getattr(reg, k), truth[k])[0] for k in "XYZ")


@pytest.mark.parametrize("hand_eye", [False, True])
def test_offsets_are_found_under_a_noisy_tracker(tmp_path, hand_eye):
    # 0.2 deg per reading at 100 Hz: between consecutive readings the noise alone turns the
    # marker at about 50 deg/s, which hid the motion from the coarse correlation.
    logs = make_continuous_logs(
        7201,
        offsets=(0.137, -0.084),
        duration_s=10.0,
        noise_deg=0.2,
        noise_mm=1.0,
        hand_eye=hand_eye,
    )
    data = hybridreg.load_streams(*write_continuous(tmp_path, logs).values())
    for name, true in logs.offsets.items():
        assert data.time_offset_how[name] == "estimated"
        assert abs(data.time_offset[name] - true) < OFFSET_S, (name, data.time_offset[name], true)


def test_a_given_offset_is_applied_as_given(tmp_path):
    logs = make_continuous_logs(2, offsets=(0.05, 0.05))
    paths = write_continuous(tmp_path, logs)
    given = hybridreg.load_streams(*paths.values(), time_offset=0.05)
    per_stream = hybridreg.load_streams(*paths.values(), time_offset={"serial": 0.05})
    none = hybridreg.load_streams(*paths.values(), segments="all", time_offset="none")
    assert given.time_offset == {"serial": 0.05, "parallel": 0.05}
    assert given.time_offset_how == {"serial": "given", "parallel": "given"}
    assert given.time_offset_std == {"serial": None, "parallel": None}
    assert per_stream.time_offset == {"serial": 0.05, "parallel": 0.0}
    # Shifted by the true 50 ms, the robots' readings meet the tracker's at their true times.
    assert _worst_rotation_error(given, logs.truth) < 2 * EXTRA_DEG
    # Without the offset the answer is off, and its verdict says the data do not fit.
    with pytest.warns(hybridreg.UnusableWarning, match="misfit"):
        assert _worst_rotation_error(none, logs.truth) > 10 * EXTRA_DEG


def test_stop_and_go_gives_one_measurement_per_station(capsys, tmp_path):
    logs = make_continuous_logs(3, stations=20, offsets=(0.15, -0.08))
    report, errors, out, err = _solve_logs(capsys, tmp_path, logs, "--strict", method="pn")
    association = report["association"]
    assert association["segments"] == "still" and "stop-and-go" in association["segments_reason"]
    assert logs.stations <= report["n"] <= 2 * logs.stations
    assert association["time_offset_how"] == {"serial": "none", "parallel": "none"}
    assert all(association["moving"][n] > 0 for n in STREAMS)
    for key, (rot, trans) in errors.items():
        assert rot < STILL_DEG and trans < STILL_M, (key, rot, trans)
    assert err == ""


def test_still_segments_carry_their_scatter(tmp_path):
    logs = make_continuous_logs(4, stations=8, noise_deg=0.1, noise_mm=0.5)
    data = hybridreg.load_streams(*write_continuous(tmp_path, logs).values(), segments="still")
    rot_deg, trans_m = data.scatter["tracker"].T
    # Per axis 0.1 deg -> RMS angle 0.1 sqrt(3); 0.5 mm per axis -> RMS 0.5 sqrt(3) mm.
    np.testing.assert_allclose(np.median(rot_deg), 0.1 * np.sqrt(3), rtol=0.15)
    np.testing.assert_allclose(np.median(trans_m), 0.5e-3 * np.sqrt(3), rtol=0.15)
    assert np.all(data.scatter["serial"] < 1e-6)  # the robots' readings are exact


def test_an_offset_of_a_stream_that_barely_moves_is_reported_undetermined(tmp_path):
    logs = make_continuous_logs(5, offsets=(0.03, 0.03))
    count = len(logs.times["parallel"])
    logs.poses["parallel"] = np.repeat(logs.poses["parallel"][:1], count, 0)
    logs.poses["parallel"][:, :3, 3] += np.random.default_rng(5).normal(0, 1e-5, (count, 3))
    paths = write_continuous(tmp_path, logs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        data = hybridreg.load_streams(*paths.values(), segments="all", time_offset="auto")
    assert [str(w.message) for w in caught] == list(data.warnings)
    serial, parallel = data.warnings
    assert data.time_offset["parallel"] is None and data.time_offset_std["parallel"] is None
    assert re.match(r"the parallel stream's clock offset cannot be determined: it barely", parallel)
    # With the parallel manipulator never moving, D-K has one lock group: no fine step.
    assert serial.startswith("the serial stream's clock offset comes from the angular-speed")
    assert abs(data.time_offset["serial"] - 0.03) <= data.time_offset_std["serial"]


def test_a_stream_that_never_changes_needs_no_offset(tmp_path):
    logs = make_continuous_logs(5, offsets=(0.03, 0.03))
    count = len(logs.times["parallel"])
    logs.poses["parallel"] = np.repeat(logs.poses["parallel"][:1], count, 0)
    paths = write_continuous(tmp_path, logs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        data = hybridreg.load_streams(*paths.values(), segments="all", time_offset="auto")
    assert data.time_offset["parallel"] == 0.0 and data.time_offset_how["parallel"] == "none"
    assert not any("parallel" in str(w.message) for w in caught)


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        (dict(time_offset=1e4), r"serial\.txt: the serial stream .* once shifted \(the serial "),
        (dict(time_offset="soon"), r"time_offset must be 'auto', 'none' or seconds"),
        (dict(time_offset={"hexapod": 0.1}), r"time_offset names streams \['hexapod'\]"),
        (dict(segments="some"), r"segments"),
        (dict(segments="still"), r"tracker\.txt: no interval of at least 0\.5 s where every "),
        (dict(max_gap=0.0), r"max_gap must be a positive number"),
    ],
)
def test_continuous_options_that_cannot_work_are_named(tmp_path, kwargs, pattern):
    paths = write_continuous(tmp_path, make_continuous_logs(6, duration_s=4.0))
    with pytest.raises(ValueError, match=pattern):
        hybridreg.load_streams(*paths.values(), **kwargs)


def test_still_segments_of_sparse_logs_are_refused(capsys, tmp_path):
    paths = write_tum(tmp_path, make_logs(7))
    code, out, err = run(capsys, "solve", *log_options(paths), "--segments", "still")
    assert code == 2 and re.search(r"tracker\.txt: segments='still' needs continuous logs", err)


# --- two devices: hand-eye, A X = Y B -------------------------------------------

HAND_EYE_DEG, HAND_EYE_M = 0.02, 0.1 / MM_PER_M


def test_a_camera_and_a_robot_log_solve_a_x_equals_y_b(capsys, tmp_path):
    logs = make_continuous_logs(11, offsets=(0.04,), hand_eye=True)
    paths = write_continuous(tmp_path, logs)
    out_json = tmp_path / "out.json"
    argv = ["solve", "--tracker", paths["tracker"], "--serial", paths["serial"]]
    code, out, err = run(capsys, *argv, "--json", out_json, "--strict")
    assert code == 0 and err == "", err
    report = json.loads(out_json.read_text())
    assert report["method"] == "refined" and "A X = Y B" in out
    assert abs(report["association"]["time_offset"]["serial"] - 0.04) < OFFSET_S
    for key in "XY":
        rot, trans = pose_errors(np.array(report[key]["matrix"]), logs.truth[key])
        assert rot < HAND_EYE_DEG and trans < HAND_EYE_M, (key, rot, trans)
        # The error bars are finite and of the size of the errors (within 10x).
        bar_deg, bar_m = (
            np.max(report[key]["rotation_std_deg"]),
            np.max(report[key]["translation_std"]),
        )
        assert rot < 10 * bar_deg < 100 * HAND_EYE_DEG and trans < 10 * bar_m, (key, bar_deg, bar_m)


def test_clocks_minutes_apart_are_refused_by_default_and_found_when_searched_that_far(tmp_path):
    # Unsynchronised devices (phones, VIO devices, separate computers): the camera's log
    # ends 70 s before the robot's clock says its log starts.
    logs = make_continuous_logs(13, offsets=(100.0,), hand_eye=True)
    paths = write_continuous(tmp_path, logs)
    two = dict(tracker=paths["tracker"], serial=paths["serial"])
    refused = r"they are 70.02 s apart; the serial stream's clock offset could not be determined "
    with pytest.raises(ValueError, match=refused + r"\(no lag within \+-1 s .*--max-offset S"):
        hybridreg.load_streams(**two)
    data = hybridreg.load_streams(**two, max_offset=300.0)
    assert abs(data.time_offset["serial"] - 100.0) < OFFSET_S
    reg = hybridreg.solve_hand_eye(data.A, data.B)
    for key in "XY":
        rot, trans = pose_errors(getattr(reg, key), logs.truth[key])
        assert rot < HAND_EYE_DEG and trans < HAND_EYE_M, (key, rot, trans)


def test_logs_apart_whose_offset_is_not_searched_are_not_told_to_search_further(tmp_path):
    # Sparse logs (5 readings a second, above max_gap) are paired reading by reading, with no
    # offset estimated: a wider search (--max-offset) would change nothing, giving the
    # offset would. (The public Tango logs read at 7 Hz were told to search further.)
    logs = make_continuous_logs(13, offsets=(100.0,), hand_eye=True, rates_hz=(5.0, 5.0, 5.0))
    paths = write_continuous(tmp_path, logs)
    two = dict(tracker=paths["tracker"], serial=paths["serial"])
    for kwargs in ({}, dict(max_offset=300.0)):
        with pytest.raises(ValueError, match=r"s apart; .*--time-offset SECONDS\)$") as refused:
            hybridreg.load_streams(**two, **kwargs)
        assert "--max-offset" not in str(refused.value)
    data = hybridreg.load_streams(**two, time_offset=100.0)
    assert data.A.shape[0] > 100


def test_the_hand_eye_offset_weighs_rotations_and_translations_by_their_noise(tmp_path):
    # Precise rotations (0.01 deg) and noisy positions (10 mm): the fine step must lean on
    # the rotations. Weighing the translations by the motion's extent instead (the AX = YB
    # solve's own cost) gave errors of 0.2-0.6 ms on these logs.
    errors = []
    for seed in range(20, 26):
        logs = make_continuous_logs(
            seed, offsets=(0.03,), hand_eye=True, noise_deg=0.01, noise_mm=10.0, duration_s=20.0
        )
        paths = write_continuous(tmp_path, logs)
        data = hybridreg.load_streams(paths["tracker"], paths["serial"])
        errors.append(data.time_offset["serial"] - 0.03)
    assert np.max(np.abs(errors)) < 0.0002, errors


def test_load_streams_of_two_devices_gives_identity_c(tmp_path):
    logs = make_continuous_logs(12, hand_eye=True, duration_s=6.0)
    paths = write_continuous(tmp_path, logs)
    data = hybridreg.load_streams(tracker=paths["tracker"], serial=paths["serial"])
    assert set(data.sources) == {"tracker", "serial"} and set(data.time_offset) == {"serial"}
    np.testing.assert_array_equal(data.C, np.tile(np.eye(4), (len(data), 1, 1)))
    solution = hybridreg.solve_ax_yb(data.A, data.B)
    assert pose_errors(solution.X, logs.truth["X"])[0] < HAND_EYE_DEG


def test_eye_in_hand_frames_are_opencvs_inverted():
    """docs/streams.md: eye-in-hand, the tracker log is target_from_camera (OpenCV's
    target2cam inverted), the serial log OpenCV's gripper2base, and X^-1 is cam2gripper."""
    cv2 = pytest.importorskip("cv2")
    from stream_data import _random_pose

    rng = np.random.default_rng(13)
    gripper_from_camera, base_from_target = _random_pose(rng, 0.1), _random_pose(rng, 1.0)
    base_from_gripper = np.array(
        [_random_pose(rng, 0.5) for _ in range(12)]
    )  # gripper2base: maps gripper coordinates to base coordinates
    camera_from_target = np.linalg.inv(gripper_from_camera) @ np.linalg.inv(base_from_gripper)
    camera_from_target = camera_from_target @ base_from_target  # target2cam
    solution = hybridreg.solve_ax_yb(np.linalg.inv(camera_from_target), base_from_gripper)
    R, t = cv2.calibrateHandEye(
        base_from_gripper[:, :3, :3],
        base_from_gripper[:, :3, 3],
        camera_from_target[:, :3, :3],
        camera_from_target[:, :3, 3],
        method=cv2.CALIB_HAND_EYE_PARK,
    )
    cam2gripper = np.eye(4)
    cam2gripper[:3, :3], cam2gripper[:3, 3] = R, t.ravel()
    for estimate in (np.linalg.inv(solution.X), cam2gripper):
        rot, trans = pose_errors(estimate, gripper_from_camera)
        assert rot < 1e-6 and trans < 1e-6, (rot, trans)
    rot, trans = pose_errors(solution.Y, np.linalg.inv(base_from_target))  # target_from_base
    assert rot < 1e-6 and trans < 1e-6, (rot, trans)


def test_eye_to_hand_frames_are_opencvs():
    """docs/streams.md: eye-to-hand, the tracker log is OpenCV's target2cam as it is, the
    serial log gripper2base, Y is camera_from_base (OpenCV's cam2base inverted)."""
    cv2 = pytest.importorskip("cv2")
    from stream_data import _random_pose

    rng = np.random.default_rng(14)
    gripper_from_target, camera_from_base = _random_pose(rng, 0.1), _random_pose(rng, 1.0)
    base_from_gripper = np.array([_random_pose(rng, 0.5) for _ in range(12)])
    camera_from_target = camera_from_base @ base_from_gripper @ gripper_from_target
    solution = hybridreg.solve_ax_yb(camera_from_target, base_from_gripper)
    base2gripper = np.linalg.inv(base_from_gripper)  # OpenCV's eye-to-hand input
    R, t = cv2.calibrateHandEye(
        base2gripper[:, :3, :3],
        base2gripper[:, :3, 3],
        camera_from_target[:, :3, :3],
        camera_from_target[:, :3, 3],
        method=cv2.CALIB_HAND_EYE_PARK,
    )
    cam2base = np.eye(4)
    cam2base[:3, :3], cam2base[:3, 3] = R, t.ravel()
    for estimate in (solution.Y, np.linalg.inv(cam2base)):
        rot, trans = pose_errors(estimate, camera_from_base)
        assert rot < 1e-6 and trans < 1e-6, (rot, trans)
    rot, trans = pose_errors(solution.X, np.linalg.inv(gripper_from_target))
    assert rot < 1e-6 and trans < 1e-6, (rot, trans)


@pytest.mark.filterwarnings("ignore:few_measurements:hybridreg.verdict.CautionWarning")
def test_the_report_plots_the_streams_before_and_after_their_offsets(tmp_path):
    pytest.importorskip("plotly")
    from hybridreg.report.streams import timeline_figure

    logs = make_continuous_logs(3, stations=10, offsets=(0.15, -0.08))
    paths = write_continuous(tmp_path, logs)
    data = hybridreg.load_streams(*paths.values(), time_offset="auto")
    figure = timeline_figure(data)
    traces = {t["name"]: t for t in figure["data"]}
    for name, true in logs.offsets.items():
        found = data.time_offset[name]
        before, after = (
            traces[f"{name}, stamps as logged"],
            traces[f"{name} + {found * 1e3:.2f} ms"],
        )
        np.testing.assert_allclose(np.subtract(after["x"], before["x"]), found, atol=1e-6)
        assert abs(found - true) < OFFSET_S
    # One shaded still segment per measurement, each around the measurement's time.
    shapes = figure["layout"]["shapes"]
    assert len(shapes) == len(data) == logs.stations
    start = data.timeline.speeds["tracker"][0][0]
    mid = [0.5 * (s["x0"] + s["x1"]) + start for s in shapes]
    np.testing.assert_allclose(mid, data.times, atol=1e-6)
    report = tmp_path / "r.html"
    reg = hybridreg.solve_dk(data.A, data.B, data.C)
    hybridreg.write_report(reg, data.A, data.B, data.C, report, streams=data, length_unit="m")
    assert 'id="stream-timeline"' in report.read_text()
