"""Output for robot software: metres, frame names and directions, tf2 composing back."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET

import hybridreg
import numpy as np
import pytest
from conftest import pose_errors, run
from hybridreg.io import export, rotations
from hybridreg.io import files as io
from hybridreg.io.rotations import euler_to_matrix

MM_PER_M = 1000.0
# Printed with 9 significant digits; noise-free data solve to round-off.
PRINTED_DEG, PRINTED_M = 1e-5, 1e-6
KINDS = ("tum", "tf2", "yaml", "urdf")


@pytest.fixture
def sim():
    return hybridreg.simulate(seed=5)  # noise-free: the chain closes exactly


@pytest.fixture
def mm_file(tmp_path, sim):
    path = tmp_path / "d.csv"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed, length_unit="mm")
    return path


def _pose(t, q_xyzw):
    x, y, z, w = q_xyzw
    T = np.eye(4)
    T[:3, :3] = rotations.quaternion_to_matrix(np.array([w, x, y, z]))
    T[:3, 3] = t
    return T


def _tf2_edges(out):
    """(parent, child) -> parent_from_child, from static_transform_publisher commands."""
    edges = {}
    for line in out.splitlines():
        assert line.startswith("ros2 run tf2_ros static_transform_publisher "), line
        v = [float(re.search(rf"--{n} (\S+)", line).group(1)) for n in "x y z qx qy qz qw".split()]
        parent = re.search(r"--frame-id (\S+)", line).group(1)
        child = re.search(r"--child-frame-id (\S+)", line).group(1)
        edges[(parent, child)] = _pose(v[:3], v[3:])
    return edges


def _urdf_edges(out):
    root = ET.fromstring(f"<robot>{out}</robot>")
    edges = {}
    for joint in root.iter("joint"):
        assert joint.get("type") == "fixed"
        origin = joint.find("origin")
        T = np.eye(4)
        T[:3, :3] = _rotation(np.array([float(v) for v in origin.get("rpy").split()]))
        T[:3, 3] = [float(v) for v in origin.get("xyz").split()]
        edges[(joint.find("parent").get("link"), joint.find("child").get("link"))] = T
    return edges


def _rotation(rpy):
    """URDF's rotation of roll, pitch, yaw: Rz(yaw) Ry(pitch) Rx(roll), extrinsic x, y, z."""
    return euler_to_matrix(np.asarray(rpy, dtype=float)[None], "xyz")[0]


def _transform(edges, parent, child):
    """parent_from_child through a chain of edges, each usable either way."""
    frontier, seen = [(parent, np.eye(4))], {parent}
    while frontier:
        frame, T = frontier.pop()
        if frame == child:
            return T
        for (p, c), M in edges.items():
            for a, b, step in ((p, c, M), (c, p, np.linalg.inv(M))):
                if a == frame and b not in seen:
                    seen.add(b)
                    frontier.append((b, T @ step))
    raise AssertionError(f"no chain {parent} -> {child} in {list(edges)}")


def _metres(T):
    out = np.array(T, dtype=float)
    out[..., :3, 3] /= MM_PER_M
    return out


def test_tf2_of_a_millimetre_file_composes_back_into_the_chain(capsys, sim, mm_file):
    code, out, err = run(capsys, "solve", mm_file, "--output-format", "tf2")
    assert code == 0, err
    edges = _tf2_edges(out)
    # The default tree: tracker -Y-> serial_base, flange -Z-> parallel_base, tool -X^-1-> marker.
    assert set(edges) == {
        ("tracker", "serial_base"),
        ("flange", "parallel_base"),
        ("tool", "marker"),
    }
    A, B, C = (_metres(T) for T in (sim.A, sim.B, sim.C))
    for i in range(len(A)):  # the devices' own transforms, as their drivers publish them
        tree = dict(edges)
        tree[("serial_base", "flange")] = B[i]
        tree[("parallel_base", "tool")] = C[i]
        rot, trans = pose_errors(_transform(tree, "tracker", "marker"), A[i])
        assert rot < PRINTED_DEG and trans < PRINTED_M, (i, rot, trans)


def test_frames_rename_and_invert_in_every_format(capsys, tmp_path, mm_file):
    code, out, err = run(capsys, "solve", mm_file, "--json", tmp_path / "r.json")
    solved = {
        k: np.array(v["matrix"])
        for k, v in json.loads((tmp_path / "r.json").read_text()).items()
        if k in "XYZ"
    }
    spec = (
        "A=camera:marker_link,B=base_link:tool0,C=hexapod_base:platform,"
        "Y=base_link:camera,X=marker_link:platform"
    )
    expected = {  # parent_from_child in metres
        ("base_link", "camera"): np.linalg.inv(_metres(solved["Y"])),  # against Y's natural
        ("marker_link", "platform"): _metres(solved["X"]),  # X's natural marker <- tool
        ("tool0", "hexapod_base"): _metres(solved["Z"]),  # Z by default, the names from C and B
    }
    for kind in KINDS:
        code, out, err = run(capsys, "solve", mm_file, "--output-format", kind, "--frames", spec)
        assert code == 0, (kind, err)
        edges = _parsed(kind, out)
        wanted = (
            expected
            if kind != "urdf"
            else {k: v for k, v in expected.items() if k[0] != "base_link"}
        )
        assert set(edges) == set(wanted), kind
        for pair, T in wanted.items():
            rot, trans = pose_errors(edges[pair], T)
            assert rot < PRINTED_DEG and trans < PRINTED_M, (kind, pair, rot, trans)
        if kind == "urdf":  # Y places the tracker in the cell: written as a comment
            assert '<parent link="base_link"/>' in out.split("<!-- Y", 1)[1]


def _parsed(kind, out):
    if kind == "tf2":
        return _tf2_edges(out)
    if kind == "urdf":
        return _urdf_edges(out)
    edges = {}
    if kind == "tum":
        rows = [line for line in out.splitlines() if not line.startswith("#")]
        pairs = re.findall(r"^# [XYZ]: (\S+) <- (\S+)$", out, re.M)
        for pair, row in zip(pairs, rows):
            v = [float(x) for x in row.split()]
            edges[pair] = _pose(v[:3], v[3:])
        assert "translations in m)" in out
        return edges
    assert out.startswith("length_unit: m\n")
    for key in "XYZ":
        block = out.split(f"\n{key}:\n", 1)[1]
        parent = re.search(r"parent_frame: (\S+)", block).group(1)
        child = re.search(r"child_frame: (\S+)", block).group(1)
        t = re.search(r"translation: \{x: (\S+), y: (\S+), z: (\S+)\}", block).groups()
        q = re.search(r"rotation: \{x: (\S+), y: (\S+), z: (\S+), w: (\S+)\}", block).groups()
        edges[(parent, child)] = _pose([float(v) for v in t], [float(v) for v in q])
    return edges


@pytest.mark.parametrize("kind", ["tf2", "urdf"])
def test_metres_only_formats_refuse_an_unknown_unit_naming_the_fix(capsys, tmp_path, sim, kind):
    path = tmp_path / "d.csv"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed)
    code, out, err = run(capsys, "solve", path, "--output-format", kind)
    assert code == 2 and out == ""
    assert f"--output-format {kind} writes metres; give --length-unit m|mm|in" in err
    code, out, err = run(capsys, "solve", path, "--output-format", kind, "--length-unit", "mm")
    assert code == 0, err


def test_yaml_of_an_unknown_unit_keeps_it_and_says_so(capsys, tmp_path, sim):
    path = tmp_path / "d.csv"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed)
    code, out, err = run(capsys, "solve", path, "--output-format", "yaml")
    assert code == 0, err
    assert out.startswith("length_unit: null\n")
    y = re.search(r"Y:\n(?:.*\n)*?  translation: \{x: (\S+),", out).group(1)
    assert abs(float(y) - sim.Y[0, 3]) < 1e-6 * abs(sim.Y[0, 3])  # unconverted


@pytest.mark.parametrize(
    "spec, message",
    [
        ("X=a", r"expected KEY=PARENT:CHILD items"),
        ("W=a:b", r"'W' is not one of X, Y, Z, A, B, C"),
        ("X=a:b,X=c:d", r"X given twice"),
        ("X=a:a", r"X=a:a names one frame twice"),
        ("A=cam:x,C=hb:x,X=x:y", r"X=x:y is ambiguous"),
    ],
)
def test_bad_frames_are_refused_before_solving(capsys, mm_file, spec, message):
    code, out, err = run(capsys, "solve", mm_file, "--output-format", "tf2", "--frames", spec)
    assert code == 2 and out == "" and re.search(message, err), err


def test_frames_without_an_output_format_are_refused(capsys, mm_file):
    code, _, err = run(capsys, "solve", mm_file, "--frames", "X=a:b")
    assert code == 2 and "--frames applies to --output-format only" in err


@pytest.mark.parametrize("seed", range(4))
def test_urdf_rpy_rebuilds_the_rotation(seed):
    rng = np.random.default_rng(seed)
    R = hybridreg.simulate(seed=seed).X[:3, :3] @ _rotation(rng.normal(size=3))
    np.testing.assert_allclose(_rotation(export.urdf_rpy(R)), R, atol=1e-12)
    gimbal = _rotation([0.0, np.pi / 2, 0.3])
    np.testing.assert_allclose(_rotation(export.urdf_rpy(gimbal)), gimbal, atol=1e-9)


def test_the_api_gives_the_same_transforms(sim):
    reg = hybridreg.solve(sim.A, sim.B, sim.C, fixed=sim.fixed)
    out = export.robot_transforms(reg.X, reg.Y, reg.Z, "mm", {"Y": ("serial_base", "tracker")})
    assert (out["Y"].parent, out["Y"].child, out["Y"].inverted) == ("serial_base", "tracker", True)
    assert (out["X"].parent, out["X"].child, out["X"].inverted) == ("tool", "marker", True)
    rot, trans = pose_errors(out["Y"].matrix, np.linalg.inv(_metres(reg.Y)))
    assert rot < 1e-9 and trans < 1e-12
