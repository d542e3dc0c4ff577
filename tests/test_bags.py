"""ROS bags written with rosbags itself solve like the same data in TUM files."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import run
from hybridreg.io.rotations import pose_to_translation_quaternion
from stream_data import log_options, make_logs, write_tum

rosbags = pytest.importorskip("rosbags")
from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402

# TUM files carry 10 decimals of metres and microsecond stamps: both inputs
# give the same X, Y, Z to this (metres, and rotation matrix entries).
SAME_ANSWER = 1e-6
FRAMES = {
    "tracker": ("camera", "marker_link"),
    "serial": ("base_link", "tool0"),
    "parallel": ("hexapod_base", "platform"),
}


class _Bag:
    """Messages for one ROS version, serialised by rosbags."""

    def __init__(self, ros1: bool):
        self.ros1 = ros1
        self.store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
        if ros1:  # rosbags' Noetic store has no tf2_msgs
            self.store.register(
                get_types_from_msg(
                    "geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"
                )
            )
        self.types = self.store.types

    def header(self, t: float, frame: str):
        sec = math.floor(t)
        stamp = self.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((t - sec) * 1e9))
        extra = {"seq": 0} if self.ros1 else {}
        return self.types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame, **extra)

    def _parts(self, T):
        t, q = pose_to_translation_quaternion(T)
        return t, q

    def tf(self, t, T, parent, child):
        ty = self.types
        p, q = self._parts(T)
        transform = ty["geometry_msgs/msg/Transform"](
            translation=ty["geometry_msgs/msg/Vector3"](x=p[0], y=p[1], z=p[2]),
            rotation=ty["geometry_msgs/msg/Quaternion"](x=q[1], y=q[2], z=q[3], w=q[0]),
        )
        stamped = ty["geometry_msgs/msg/TransformStamped"](
            header=self.header(t, parent), child_frame_id=child, transform=transform
        )
        return ty["tf2_msgs/msg/TFMessage"](transforms=[stamped]), "tf2_msgs/msg/TFMessage"

    def pose(self, t, T, frame):
        ty = self.types
        p, q = self._parts(T)
        pose = ty["geometry_msgs/msg/Pose"](
            position=ty["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]),
            orientation=ty["geometry_msgs/msg/Quaternion"](x=q[1], y=q[2], z=q[3], w=q[0]),
        )
        return (
            ty["geometry_msgs/msg/PoseStamped"](header=self.header(t, frame), pose=pose),
            "geometry_msgs/msg/PoseStamped",
        )

    def serialize(self, message, typename):
        if self.ros1:
            return self.store.serialize_ros1(message, typename)
        return self.store.serialize_cdr(message, typename)


def write_bag(path, logs, ros1: bool, tracker_topic=None, reverse_serial=False):
    """All streams on /tf (the serial edge optionally published child -> parent), or
    the tracker as a PoseStamped topic."""
    bag = _Bag(ros1)
    writer = Writer1(path) if ros1 else Writer2(path, version=9)
    events = []
    for name in ("tracker", "serial", "parallel"):
        parent, child = FRAMES[name]
        for t, T in zip(logs.times[name], logs.poses[name]):
            if name == "tracker" and tracker_topic:
                events.append((t, tracker_topic, *bag.pose(t, T, parent)))
            elif name == "serial" and reverse_serial:
                events.append((t, "/tf", *bag.tf(t, np.linalg.inv(T), child, parent)))
            else:
                events.append((t, "/tf", *bag.tf(t, T, parent, child)))
    with writer:
        connections = {}
        for t, topic, message, typename in sorted(events, key=lambda e: e[0]):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, typename, typestore=bag.store)
            writer.write(connections[topic], int(t * 1e9), bag.serialize(message, typename))


def _solve_json(capsys, tmp_path, name, *argv):
    out_json = tmp_path / f"{name}.json"
    code, out, err = run(capsys, "solve", *argv, "--json", out_json)
    assert code == 0, err
    return json.loads(out_json.read_text())


@pytest.mark.parametrize(
    "ros1, tracker_topic, reverse_serial",
    [
        (True, None, False),
        (False, None, False),
        (True, "/tracker/pose", True),
        (False, "/tracker/pose", True),
    ],
)
def test_a_bag_solves_like_the_same_data_in_tum_files(
    capsys, tmp_path, ros1, tracker_topic, reverse_serial
):
    logs = make_logs(31, noise_deg=0.02, noise_mm=0.1)
    paths = write_tum(tmp_path, logs)
    tum = _solve_json(
        capsys,
        tmp_path,
        "tum",
        *log_options(paths),
    )
    bag_path = tmp_path / ("data.bag" if ros1 else "data_ros2")
    write_bag(bag_path, logs, ros1, tracker_topic, reverse_serial)
    tracker = (
        ["--tracker-topic", tracker_topic]
        if tracker_topic
        else ["--tracker-frames", *FRAMES["tracker"]]
    )
    bag = _solve_json(
        capsys,
        tmp_path,
        "bag",
        "--bag",
        bag_path,
        *tracker,
        "--serial-frames",
        *FRAMES["serial"],
        "--parallel-frames",
        *FRAMES["parallel"],
    )
    assert bag["n"] == tum["n"] == logs.n_measurements
    assert bag["association"]["skipped"] == tum["association"]["skipped"]
    assert bag["length_unit"] == "m"
    for key in "XYZ":
        np.testing.assert_allclose(bag[key]["matrix"], tum[key]["matrix"], atol=SAME_ANSWER)


def test_tf2_output_uses_the_bag_frame_names(capsys, tmp_path):
    logs = make_logs(32)
    bag_path = tmp_path / "data.bag"
    write_bag(bag_path, logs, ros1=True)
    code, out, err = run(
        capsys,
        "solve",
        "--bag",
        bag_path,
        "--output-format",
        "tf2",
        *sum((["--" + n + "-frames", *FRAMES[n]] for n in FRAMES), []),
    )
    assert code == 0, err
    assert "--frame-id platform --child-frame-id marker_link" in out  # X, tool <- marker
    assert "--frame-id camera --child-frame-id base_link" in out  # Y
    assert "--frame-id tool0 --child-frame-id hexapod_base" in out  # Z


def test_a_missing_tf_edge_names_the_edges_seen(capsys, tmp_path):
    logs = make_logs(33)
    bag_path = tmp_path / "data.bag"
    write_bag(bag_path, logs, ros1=True)
    code, out, err = run(
        capsys,
        "solve",
        "--bag",
        bag_path,
        "--tracker-frames",
        "camera",
        "nope",
        "--serial-frames",
        *FRAMES["serial"],
        "--parallel-frames",
        *FRAMES["parallel"],
    )
    assert code == 2 and len(err.splitlines()) == 1
    assert "the tracker stream has no tf transform camera <- nope" in err
    assert "camera <- marker_link" in err


def test_a_stream_on_tf_static_joins_every_measurement(tmp_path):
    from hybridreg.io.bags import load_bag

    logs = make_logs(34)
    bag = _Bag(ros1=False)
    path = tmp_path / "static_ros2"
    parent, child = FRAMES["parallel"]
    with Writer2(path, version=9) as writer:
        tf = writer.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=bag.store)
        static = writer.add_connection("/tf_static", "tf2_msgs/msg/TFMessage", typestore=bag.store)
        t0 = logs.times["serial"][0] - 1.0
        writer.write(
            static,
            int(t0 * 1e9),
            bag.serialize(*bag.tf(t0, logs.poses["parallel"][0], parent, child)),
        )
        events = sorted(
            (t, name, T)
            for name in ("tracker", "serial")
            for t, T in zip(logs.times[name], logs.poses[name])
        )
        for t, name, T in events:
            writer.write(tf, int(t * 1e9), bag.serialize(*bag.tf(t, T, *FRAMES[name])))
    sources = {name: ("tf", *FRAMES[name]) for name in FRAMES}
    data = load_bag(path, sources)
    assert len(data) == logs.n_measurements
    np.testing.assert_allclose(
        data.C, np.repeat(logs.poses["parallel"][:1], len(data), axis=0), atol=1e-12
    )
    np.testing.assert_allclose(data.B, logs.poses["serial"], atol=1e-12)


def test_a_continuous_bag_gets_its_clock_offsets(capsys, tmp_path):
    from stream_data import make_continuous_logs

    logs = make_continuous_logs(32, duration_s=12.0, offsets=(0.03, -0.05))
    bag_path = tmp_path / "continuous_ros2"
    write_bag(bag_path, logs, ros1=False)
    frames = [a for n in FRAMES for a in (f"--{n}-frames", *FRAMES[n])]
    report = _solve_json(capsys, tmp_path, "bag", "--bag", bag_path, *frames, "--method", "dk")
    association = report["association"]
    assert association["segments"] == "all"
    for name, true in logs.offsets.items():
        assert abs(association["time_offset"][name] - true) < 0.002, (name, association)
