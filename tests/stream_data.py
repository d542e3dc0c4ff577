"""Simulated per-device logs: timed tracker, serial and parallel readings in metres."""

from __future__ import annotations

from dataclasses import dataclass

import hybridreg
import numpy as np
from hybridreg.io.rotations import pose_to_translation_quaternion

MM_PER_M = 1000.0
MEASUREMENT_SPACING_S = 2.0
START_S = 1_700_000_000.0  # epoch-like stamps: float64 must keep their milliseconds


@dataclass
class Logs:
    """Three streams with the simulation's truth (lengths in metres)."""

    times: dict  # stream name -> (n,)
    poses: dict  # stream name -> (n, 4, 4)
    truth: dict  # "X", "Y", "Z" -> (4, 4)
    n_measurements: int
    n_extra_tracker: int


def _metres(T: np.ndarray) -> np.ndarray:
    out = np.array(T, dtype=float)
    out[..., :3, 3] /= MM_PER_M
    return out


def make_logs(
    seed: int = 0,
    jitter_s: float = 0.002,
    extra_tracker: int = 25,
    parallel: str = "general",
    **noise,
) -> Logs:
    """A lock-protocol run: measurements every 2 s, each stream's stamp jittered.

    The tracker also logs ``extra_tracker`` readings between measurements
    (while the robots move: random poses, nothing measured).
    """
    sim = hybridreg.simulate(10, 10, parallel=parallel, seed=seed, **noise)
    rng = np.random.default_rng(seed + 1000)
    n = len(sim.fixed)
    base = START_S + MEASUREMENT_SPACING_S * np.arange(n)
    times, poses = {}, {}
    for name, T in (("tracker", sim.A), ("serial", sim.B), ("parallel", sim.C)):
        times[name] = base + rng.uniform(-jitter_s, jitter_s, size=n)
        poses[name] = _metres(T)
    if extra_tracker:
        slots = rng.choice(n - 1, size=extra_tracker, replace=extra_tracker > n - 1)
        offsets = rng.uniform(0.2, 1.8, size=extra_tracker)
        extra_t = base[slots] + offsets
        extra = _metres(sim.A[rng.integers(0, n, size=extra_tracker)])
        extra[:, :3, 3] += rng.uniform(-0.2, 0.2, size=(extra_tracker, 3))
        order = np.argsort(np.r_[times["tracker"], extra_t])
        times["tracker"] = np.r_[times["tracker"], extra_t][order]
        poses["tracker"] = np.concatenate([poses["tracker"], extra])[order]
    truth = {k: _metres(getattr(sim, k)) for k in "XYZ"}
    return Logs(times, poses, truth, n, extra_tracker)


def tum_lines(times: np.ndarray, poses: np.ndarray) -> list:
    t, q = pose_to_translation_quaternion(poses)
    return [
        f"{s:.6f} " + " ".join(f"{v:.10f}" for v in (*p, *r[1:], r[0]))
        for s, p, r in zip(times, t, q)
    ]


def write_tum(folder, logs: Logs) -> dict:
    """tracker.txt, serial.txt, parallel.txt in TUM format; returns the paths."""
    paths = {}
    for name in ("tracker", "serial", "parallel"):
        path = folder / f"{name}.txt"
        path.write_text(
            "# timestamp tx ty tz qx qy qz qw\n"
            + "\n".join(tum_lines(logs.times[name], logs.poses[name]))
            + "\n"
        )
        paths[name] = path
    return paths


def log_options(paths: dict) -> list:
    """The command-line options that give the three logs of write_tum (or any such dict)."""
    return [
        "--tracker",
        paths["tracker"],
        "--serial",
        paths["serial"],
        "--parallel",
        paths["parallel"],
    ]


# --- continuous logs ------------------------------------------------------------
# Written independently of hybridreg.simulate: its own rotations, trajectories and noise.

STREAMS = ("tracker", "serial", "parallel")
DEG = np.pi / 180.0


def _rodrigues(v: np.ndarray) -> np.ndarray:
    """Rotation matrices of rotation vectors, shape (..., 3) -> (..., 3, 3)."""
    angle = np.linalg.norm(v, axis=-1)[..., None, None]
    K = np.zeros(v.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    K = K - np.swapaxes(K, -1, -2)
    safe = np.where(angle < 1e-12, 1.0, angle)
    a = np.where(angle < 1e-12, 1.0, np.sin(safe) / safe)
    b = np.where(angle < 1e-12, 0.5, (1.0 - np.cos(safe)) / safe**2)
    return np.eye(3) + a * K + b * (K @ K)


def _log(R: np.ndarray) -> np.ndarray:
    """Rotation vectors of rotation matrices (angles below pi), shape (..., 3, 3) -> (..., 3)."""
    cos = ((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0).clip(-1.0, 1.0)
    angle = np.arccos(cos)[..., None]
    w = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1
    )
    return w * np.where(angle < 1e-12, 0.5, angle / (2.0 * np.sin(np.maximum(angle, 1e-12))))


def _rigid(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3], T[..., :3, 3], T[..., 3, 3] = R, t, 1.0
    return T


def _random_pose(rng, spread_m: float) -> np.ndarray:
    axis = rng.normal(size=3)
    angle = rng.uniform(0.0, 0.9 * np.pi)
    R = _rodrigues(axis / np.linalg.norm(axis) * angle)
    return _rigid(R, rng.uniform(-1.0, 1.0, 3) * spread_m)


@dataclass
class ContinuousLogs:
    """Three continuously logged streams, their true clock offsets and the truth (metres)."""

    times: dict  # stream name -> stamps on the stream's own clock, (n,)
    poses: dict  # stream name -> (n, 4, 4)
    truth: dict  # "X", "Y", "Z" -> (4, 4)
    offsets: dict  # "serial", "parallel" -> seconds to add to their stamps for tracker time
    stations: int  # still stations (stop-and-go), 0 for continuous motion


def _wave(rng, tau: np.ndarray, window_s: float, amplitude: float) -> np.ndarray:
    """(m, 3) smooth motion over a window of window_s seconds (tau = 0 .. 1 across it):
    sines of 0.15-0.4 Hz times sin^2, so zero with zero speed at both ends."""
    freq = rng.uniform(0.15, 0.4, size=3) * window_s  # cycles over the window
    phase = rng.uniform(0, 2 * np.pi, size=3)
    window = np.sin(np.pi * tau) ** 2
    return amplitude * window[:, None] * np.sin(2 * np.pi * freq * tau[:, None] + phase)


def _hand_eye_motion(rng, t: np.ndarray, duration: float):
    """A robot arm moving for the whole log; no parallel manipulator (C = I)."""
    tau = (t / duration).clip(0.0, 1.0)
    B0 = _random_pose(rng, 0.3)
    B = _rigid(B0[:3, :3] @ _rodrigues(_wave(rng, tau, duration, 0.5)), B0[:3, 3])
    B[:, :3, 3] += _wave(rng, tau, duration, 0.15)
    return B, np.tile(np.eye(4), (t.size, 1, 1))


def _continuous_motion(rng, t: np.ndarray, duration: float):
    """Serial robot moving in the first half (parallel locked), parallel in the second."""
    half = duration / 2.0
    tau_b = (t / half).clip(0.0, 1.0)
    tau_c = ((t - half) / half).clip(0.0, 1.0)
    B0, C0 = _random_pose(rng, 0.3), _random_pose(rng, 0.02)
    B_turn = _rodrigues(_wave(rng, tau_b, half, 0.5))
    B = _rigid(B0[:3, :3] @ B_turn, B0[:3, 3] + _wave(rng, tau_b, half, 0.15))
    C_turn = _rodrigues(_wave(rng, tau_c, half, 0.25))
    C = _rigid(C0[:3, :3] @ C_turn, C0[:3, 3] + _wave(rng, tau_c, half, 0.02))
    return B, C


def _stop_and_go(rng, t: np.ndarray, stations: int, still_s: float, move_s: float):
    """Stations held still for still_s, joined by smooth moves of move_s: the serial robot
    moves between the first half of the stations, the parallel manipulator between the rest."""
    period = still_s + move_s
    B_at, C_at = [_random_pose(rng, 0.3)], [_random_pose(rng, 0.02)]
    for k in range(1, stations):
        serial_moves = k < stations // 2
        step = _rigid(_rodrigues(rng.normal(size=3) * (0.4 if serial_moves else 0.15)), np.zeros(3))
        step[:3, 3] = rng.normal(size=3) * (0.1 if serial_moves else 0.01)
        moved, kept = (B_at, C_at) if serial_moves else (C_at, B_at)
        moved.append(moved[-1] @ step)
        kept.append(kept[-1])
    k = np.clip((t // period).astype(int), 0, stations - 1)
    nxt = np.minimum(k + 1, stations - 1)
    s = ((t - k * period - still_s) / move_s).clip(0.0, 1.0)
    s = s * s * (3.0 - 2.0 * s)  # smoothstep: still at both ends of a move

    def path(at):
        P0, P1 = np.array(at)[k], np.array(at)[nxt]
        step = np.einsum("nji,njk->nik", P0[:, :3, :3], P1[:, :3, :3])
        R = P0[:, :3, :3] @ _rodrigues(_log(step) * s[:, None])
        return _rigid(R, (1 - s)[:, None] * P0[:, :3, 3] + s[:, None] * P1[:, :3, 3])

    return path(B_at), path(C_at)


def _smoothed(white: np.ndarray, window: float) -> np.ndarray:
    """(n, 3) unit-variance noise averaged over ``window`` readings (none below 2)."""
    width = int(round(window))
    if width < 2:
        return white
    kernel = np.ones(width) / np.sqrt(width)  # a sum of width unit normals over sqrt(width)
    return np.stack([np.convolve(w, kernel, mode="same") for w in white.T], axis=1)


def make_continuous_logs(
    seed: int = 0,
    *,
    duration_s: float = 30.0,
    rates_hz=(100.0, 50.0, 50.0),
    jitter_s: float = 0.002,
    noise_deg: float = 0.05,
    noise_mm: float = 0.2,
    offsets=(0.0, 0.0),
    stations: int = 0,
    still_s: float = 2.0,
    move_s: float = 1.0,
    hand_eye: bool = False,
    noise_smoothing_s: float = 0.0,
) -> ContinuousLogs:
    """Tracker, serial and parallel logs streaming at ``rates_hz`` (stamps jittered).

    ``offsets`` (serial, parallel): each robot clock reads that many seconds
    behind the tracker's, so a reading stamped t happened at tracker time
    t + offset. ``stations`` > 0 gives stop-and-go (``still_s`` still,
    ``move_s`` moving); otherwise continuous motion for ``duration_s``.
    Tracker noise: ``noise_deg`` per axis, ``noise_mm`` per coordinate; the
    robots' readings are exact. ``hand_eye``: a camera and a robot arm only
    (A X = Y B: no parallel stream, Z = I). ``noise_smoothing_s`` > 0: the tracker's
    noise is a moving average over that many seconds (as a filtering tracker's or a
    visual-inertial device's), rescaled to the same per-reading size.
    """
    rng = np.random.default_rng(seed)
    X, Y, Z = (_random_pose(rng, 0.1) for _ in range(3))
    names = STREAMS[:2] if hand_eye else STREAMS
    if hand_eye:
        Z = np.eye(4)
    if stations:
        duration_s = stations * (still_s + move_s) - move_s
    clock = dict(zip(STREAMS, (0.0, *offsets)))
    times, poses = {}, {}
    motion = None
    for name, rate in zip(names, rates_hz):
        true_t = np.arange(0.0, duration_s, 1.0 / rate)
        true_t = (true_t + rng.uniform(-jitter_s, jitter_s, true_t.size)).clip(0.0, duration_s)
        true_t.sort()
        motion_rng = np.random.default_rng(seed + 7)  # one motion, sampled by every stream
        if hand_eye:
            B, C = _hand_eye_motion(motion_rng, true_t, duration_s)
        elif stations:
            B, C = _stop_and_go(motion_rng, true_t, stations, still_s, move_s)
        else:
            B, C = _continuous_motion(motion_rng, true_t, duration_s)
        if name == "tracker":
            A = Y @ B @ Z @ C @ np.linalg.inv(X)
            turn, shift = (
                _smoothed(rng.normal(size=(true_t.size, 3)), rate * noise_smoothing_s)
                for _ in range(2)
            )
            noise = _rigid(_rodrigues(turn * noise_deg * DEG), shift * noise_mm / MM_PER_M)
            motion = A @ noise
        else:
            motion = B if name == "serial" else C
        # The stream's own clock reads `clock` seconds behind the tracker's.
        times[name] = START_S + true_t - clock[name]
        poses[name] = motion
    truth = {"X": X, "Y": Y, "Z": Z}
    return ContinuousLogs(times, poses, truth, dict(zip(names[1:], offsets)), stations)


def write_continuous(folder, logs: ContinuousLogs) -> dict:
    """The logs as TUM files (stamps with microseconds); returns the paths."""
    paths = {}
    for name in logs.times:
        path = folder / f"{name}.txt"
        path.write_text("\n".join(tum_lines(logs.times[name], logs.poses[name])) + "\n")
        paths[name] = path
    return paths
