"""Faults found by `make fuzz` (tests/fuzz/, cpp/fuzz/), each pinned by the smallest input.

Each test fails on the code before its fix.
"""

from __future__ import annotations

import gc
import os
import re
import warnings

import hybridreg
import numpy as np
import pytest


@pytest.fixture(scope="module")
def sim():
    return hybridreg.simulate(5, 5, seed=3)


@pytest.mark.parametrize("fixed", [1, 2.5])
def test_labels_of_a_wrong_type_are_a_value_error(sim, fixed):
    with pytest.raises(ValueError, match="fixed"):
        hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=fixed)


def test_complex_poses_are_a_value_error(sim):
    A = sim.A.astype(complex)
    A[0, 0, 3] += 1j
    with pytest.raises(ValueError, match="A"):
        hybridreg.solve_dk(A, sim.B, sim.C, fixed=sim.fixed)


def test_damaged_npz_is_a_value_error(tmp_path, sim):
    path = tmp_path / "d.npz"
    hybridreg.save(path, sim.A, sim.B, sim.C, fixed=sim.fixed)
    data = bytearray(path.read_bytes())
    data[200] ^= 1  # inside A.npy's stored bytes: its CRC-32 no longer matches
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="d.npz"):
        hybridreg.load(path)


def test_overflowing_rotation_vector_names_its_line(tmp_path):
    # Was a RuntimeWarning (overflow) and a NaN rotation handed on to the solvers.
    path = tmp_path / "parallel.csv"
    path.write_text("t,x,y,z,rx,ry,rz\n1,0,0,0,0.1,0,0\n2,0,0,0,1e200,0,0\n")
    with pytest.raises(
        ValueError,
        match=r"parallel.csv: line 3: rotation vector \(1e\+200, "
        r"0, 0\) is too large",
    ):
        hybridreg.load_streams(path, path, path, format="columns")


def test_unreadable_npz_closes_its_file(tmp_path):
    path = tmp_path / "d.npz"
    path.write_bytes(b"PK\x03\x04" + bytes(40))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(ValueError, match="not a readable NPZ archive"):
            hybridreg.load(path)
        gc.collect()
    assert not [w for w in caught if issubclass(w.category, ResourceWarning)]


def test_a_bag_tf_with_a_zero_quaternion_names_the_message(tmp_path):
    # Was a RuntimeWarning (0 / 0) and a NaN pose handed on to the solvers.
    pytest.importorskip("rosbags")
    from hybridreg.io.bags import load_bag
    from rosbags.rosbag2 import Writer
    from test_bags import FRAMES, _Bag

    bag = _Bag(ros1=False)
    path = tmp_path / "zero_quaternion"
    with Writer(path, version=9) as writer:
        tf = writer.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=bag.store)
        for k in range(4):
            for name in FRAMES:
                message, typename = bag.tf(10.0 + k, np.eye(4), *FRAMES[name])
                if name == "serial" and k == 2:
                    rotation = message.transforms[0].transform.rotation
                    rotation.w = rotation.x = rotation.y = rotation.z = 0.0
                writer.write(tf, int((10.0 + k) * 1e9), bag.serialize(message, typename))
    sources = {name: ("tf", *FRAMES[name]) for name in FRAMES}
    with pytest.raises(
        ValueError,
        match=r"zero_quaternion: /tf base_link <- tool0 at "
        r"12.000000000 s: expected a finite position and a "
        r"unit quaternion",
    ):
        load_bag(path, sources)


def test_huge_log_quaternion_is_refused_without_a_warning(tmp_path):
    # Was a RuntimeWarning (overflow in the norm) before the refusal.
    path = tmp_path / "tracker.txt"
    path.write_text("1 0 0 0 0 0 4e307 1\n2 0 0 0 0 0 0 1\n")
    with pytest.raises(ValueError, match=r"tracker.txt: line 1: quaternion has norm inf"):
        hybridreg.load_streams(path, path, path)


def test_huge_csv_quaternion_is_refused_without_a_warning(tmp_path, sim):
    path = tmp_path / "d.csv"
    hybridreg.save(path, sim.A, sim.B, sim.C, fixed=sim.fixed)
    lines = path.read_text().splitlines()
    fields = lines[1].split(",")
    fields[6] = "4e307"  # A_qy
    lines[1] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"line 2 \(measurement 0\), columns A_qw..A_qz"):
        hybridreg.load(path)


def test_json_integer_beyond_float_is_a_value_error(tmp_path, sim):
    path = tmp_path / "d.json"
    hybridreg.save(path, sim.A, sim.B, sim.C, fixed=sim.fixed)
    text = path.read_text()
    path.write_text(re.sub(r"\[\[[-0-9.e]+", "[[" + "9" * 400, text, count=1))
    with pytest.raises(ValueError, match="d.json"):
        hybridreg.load(path)


def test_a_diverging_ml_estimate_is_not_blamed_on_the_caller():
    # Consistent data at a translation scale of 1e-12 (2 B-locked, 6 C-locked): with
    # seed 0 the ML estimate became NaN after 100 iterations (seconds at n = 8), and the
    # analysis then refused it as "X[0]: entries must be finite", naming an X the caller
    # never gave.
    data = hybridreg.load(os.path.join(os.path.dirname(__file__), "data", "ml_diverges_n8.npz"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            reg = hybridreg.solve(data.A, data.B, data.C, fixed=data.fixed, seed=0)
        except ValueError as exc:
            assert not re.match(r"[XYZ]\[", str(exc)), str(exc)
            return
    assert all(np.all(np.isfinite(getattr(reg, name))) for name in "XYZ")
