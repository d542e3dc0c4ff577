"""ROS 1 and ROS 2 bags through ``rosbags`` (``pip install hybridreg[ros]``).

Each stream is a tf edge PARENT <- CHILD read from ``/tf`` and ``/tf_static``
(published either way round; the reverse edge is inverted), or a
``geometry_msgs/PoseStamped`` topic. Readings are timed by their header
stamps. A stream found on ``/tf_static`` only is constant: it joins every
measurement. ROS lengths are metres.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Dict, List, Tuple

import numpy as np

from hybridreg.io.association import (
    DEFAULT_MAX_DT,
    DEFAULT_MAX_GAP,
    MAX_OFFSET_S,
    STREAM_NAMES,
    Stream,
    StreamDataset,
    combine,
)
from hybridreg.io.files import QUATERNION_TOLERANCE
from hybridreg.io.rotations import quaternion_to_matrix

TF_TOPICS = ("/tf", "/tf_static")


def _reader(path: str):
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise ValueError(
            "reading bags needs the rosbags package: pip install 'hybridreg[ros]'"
        ) from None
    if not os.path.exists(path):
        raise ValueError(f"{path}: no such bag (a .bag file or a ROS 2 bag folder)")
    store = Stores.ROS1_NOETIC if path.endswith(".bag") else Stores.ROS2_HUMBLE
    return AnyReader([Path(path)], default_typestore=get_typestore(store))


def _pose(translation, rotation, where: str) -> np.ndarray:
    """The pose of a message; ``where`` names it in the error of a non-unit quaternion
    (an all-zero one is a common uninitialised message) or a non-finite value."""
    T = np.eye(4)
    q = np.array([rotation.w, rotation.x, rotation.y, rotation.z], dtype=float)
    t = np.array([translation.x, translation.y, translation.z], dtype=float)
    norm = float(np.linalg.norm(q))
    if not (np.isfinite(t).all() and abs(norm - 1.0) <= QUATERNION_TOLERANCE):
        raise ValueError(
            f"{where}: expected a finite position and a unit quaternion, got "
            f"position {t.tolist()}, quaternion (w, x, y, z) {q.tolist()}"
        )
    T[:3, :3] = quaternion_to_matrix(q / norm)
    T[:3, 3] = t
    return T


def _stamp(header) -> float:
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


def _collect(
    path: str, sources: Dict[str, tuple]
) -> Dict[str, List[Tuple[float, np.ndarray, bool]]]:
    """Per stream: (time, pose, from /tf_static) of every reading in the bag."""
    found: Dict[str, list] = {name: [] for name in STREAM_NAMES}
    edges = set()
    try:
        with _reader(path) as reader:
            topics = {c.topic for c in reader.connections}
            wanted = [s[1] for s in sources.values() if s[0] == "topic"]
            for topic in wanted:
                if topic not in topics:
                    raise ValueError(
                        f"{path}: no topic {topic} in the bag (topics: {', '.join(sorted(topics))})"
                    )
            connections = [
                c for c in reader.connections if c.topic in TF_TOPICS or c.topic in wanted
            ]
            for connection, _, raw in reader.messages(connections=connections):
                message = reader.deserialize(raw, connection.msgtype)
                if connection.topic in TF_TOPICS:
                    for tf in message.transforms:
                        edge = (tf.header.frame_id.lstrip("/"), tf.child_frame_id.lstrip("/"))
                        edges.add(edge)
                        where = (
                            f"{path}: {connection.topic} {edge[0]} <- {edge[1]} at "
                            f"{_stamp(tf.header):.9f} s"
                        )
                        pose = _pose(tf.transform.translation, tf.transform.rotation, where)
                        for name, source in sources.items():
                            if source[0] != "tf":
                                continue
                            static = connection.topic == "/tf_static"
                            if edge == source[1:]:
                                found[name].append((_stamp(tf.header), pose, static))
                            elif edge == source[:0:-1]:
                                found[name].append((_stamp(tf.header), np.linalg.inv(pose), static))
                for name, source in sources.items():
                    if source == ("topic", connection.topic):
                        stamp = _stamp(message.header)
                        where = f"{path}: {connection.topic} at {stamp:.9f} s"
                        found[name].append(
                            (
                                stamp,
                                _pose(message.pose.position, message.pose.orientation, where),
                                False,
                            )
                        )
    except ValueError:
        raise
    except Exception as exc:  # rosbags' own errors: unreadable or unknown bag
        raise ValueError(f"{path}: cannot read the bag ({type(exc).__name__}: {exc})") from None
    for name, source in sources.items():
        if not found[name]:
            what = (
                f"tf transform {source[1]} <- {source[2]} on /tf or /tf_static (edges: "
                + ", ".join(f"{p} <- {c}" for p, c in sorted(edges))
                + ")"
                if source[0] == "tf"
                else f"message on {source[1]}"
            )
            raise ValueError(f"{path}: the {name} stream has no {what}")
    return found


def load_bag(
    path,
    sources: Dict[str, tuple],
    max_dt: float = DEFAULT_MAX_DT,
    *,
    segments: str = "auto",
    time_offset=None,
    max_gap: float = DEFAULT_MAX_GAP,
    max_offset: float = MAX_OFFSET_S,
) -> StreamDataset:
    """Read the tracker, serial and parallel streams from a bag and pair them by time.

    Parameters
    ----------
    path : path
        A ROS 1 ``.bag`` file or a ROS 2 bag folder.
    sources : dict
        For each of "tracker", "serial", "parallel": ``("tf", parent, child)``
        or ``("topic", name)`` of a PoseStamped topic.
    max_dt, segments, time_offset, max_gap, max_offset
        As for :func:`hybridreg.load_streams`.
    """
    path = os.fspath(path)
    found = _collect(path, sources)
    streams: Dict[str, Stream] = {}
    static = {name: all(r[2] for r in readings) for name, readings in found.items()}
    moving = [name for name in STREAM_NAMES if not static[name]]
    if not moving:
        raise ValueError(f"{path}: every stream is on /tf_static: no measurements to pair")
    lead = min(moving, key=lambda name: len(found[name]))
    for name in STREAM_NAMES:
        readings = sorted(found[name], key=lambda r: r[0])
        label = f"{path} ({' '.join(sources[name][1:])})"
        if static[name]:  # one constant pose, stamped at each of the lead's readings
            times = np.array(sorted(r[0] for r in found[lead]))
            poses = np.repeat(readings[-1][1][None], times.size, axis=0)
        else:
            times = np.array([r[0] for r in readings])
            poses = np.array([r[1] for r in readings])
            repeated = np.flatnonzero(np.diff(times) <= 0.0)
            if repeated.size:
                raise ValueError(
                    f"{label}: header stamp {times[repeated[0] + 1]:.9f} s does not increase"
                )
        streams[name] = Stream(label, times, poses, np.zeros(times.size, dtype=int), "m")
    return combine(
        streams,
        max_dt,
        segments=segments,
        time_offset=time_offset,
        max_gap=max_gap,
        max_offset=max_offset,
    )
