"""Clock offsets between continuous logs, relative to the tracker's clock.

The offset of a stream is the number of seconds to add to its stamps to put
them on the tracker's clock. It is found in two steps:

- coarse: the lag that best correlates the stream's angular speed with the
  tracker's (Furrer et al., FSR 2017, as ethz-asl ``hand_eye_calibration``):
  when one device moves and the others are locked, the marker turns exactly
  as fast as the moving device;
- fine: a 1-D minimisation of the misfit of a closed-form solve (D-K, or
  AX = YB for two devices) on the readings interpolated at the tracker's
  times, with the other streams' X, Y, Z re-solved at every trial offset.
  Its standard deviation comes from the curvature of that profile cost at
  the minimum (Gauss-Newton: var = 2 s^2 / S'', s^2 the misfit per residual
  component, six per measurement).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Dict, List, Mapping, Optional

import numpy as np

from hybridreg.io.interpolation import angular_speed, interpolate

if TYPE_CHECKING:
    from hybridreg.io.streams import Stream

MAX_OFFSET_S = 1.0  # default: the coarse search covers lags within +-1 s
MIN_SPEED = math.radians(2.0)  # rad/s: a stream that turns slower gives no offset
MIN_CORRELATION = 0.5  # a weaker match of angular speeds is no evidence of a lag
FINE_READINGS = 2000  # tracker readings the fine step solves on (evenly spaced)
# The fine step searches this far either side of the coarse lag: the correlation of
# slowly varying speeds has a broad peak, a few sample periods wide.
FINE_PERIODS = 4
FINE_HALF_WIDTH_S = 0.04
SMOOTHING_S = 0.05  # box filter of the angular speeds
MOVING_SHARE = 0.25  # of its fast speed: where a stream counts as moving for the correlation


@dataclass(frozen=True)
class ClockOffset:
    """The offset of one stream: seconds to add to its stamps for the tracker's clock.

    ``seconds`` and ``std_s`` are None when the offset could not be determined
    (``reason`` says why); ``how`` is "estimated", "given" or "none".
    """

    stream: str
    seconds: Optional[float]
    std_s: Optional[float]
    how: str
    reason: str = ""


def _speed_on_grid(times, poses, grid) -> np.ndarray:
    # The speed over readings SMOOTHING_S apart, not over consecutive ones: a reading's noise
    # adds about noise / period to the speed, which at 100 Hz and 0.2 deg per reading
    # swamped the motion's (the serial stream's correlation fell to 0.24-0.42).
    period = float(np.median(np.diff(times)))
    stride = int(np.clip(round(SMOOTHING_S / period), 1, max(1, times.size - 1)))
    mid, speed = angular_speed(times, poses, stride)
    on_grid = np.interp(grid, mid, speed, left=0.0, right=0.0)
    width = max(1, int(round(SMOOTHING_S / (grid[1] - grid[0]))))
    return np.convolve(on_grid, np.ones(width) / width, mode="same")


def coarse_offset(name: str, tracker, stream, max_offset: float = MAX_OFFSET_S) -> ClockOffset:
    """The lag (within +-max_offset) that maximises the correlation of angular speeds."""
    gap = max(stream.times[0] - tracker.times[-1], tracker.times[0] - stream.times[-1])
    if gap >= max_offset:
        reason = f"no lag within +-{max_offset:g} s brings its log to the tracker's"
        return ClockOffset(name, None, None, "estimated", reason)
    step = float(np.median(np.diff(tracker.times)))
    start = min(tracker.times[0], stream.times[0])
    stop = max(tracker.times[-1], stream.times[-1])
    # Lags beyond the logs' joint span leave no overlap: the grid need not reach them.
    reach = min(max_offset, stop - start)
    grid = np.arange(start - reach, stop + reach, step)
    lead = _speed_on_grid(tracker.times, tracker.poses, grid)
    other = _speed_on_grid(stream.times, stream.poses, grid)
    fast = float(np.percentile(other[other > 0], 95)) if np.any(other > 0) else 0.0
    if fast < MIN_SPEED:
        return ClockOffset(
            name,
            None,
            None,
            "estimated",
            f"it barely rotates (95th percentile of its angular speed "
            f"{math.degrees(fast):.2g} deg/s, below {math.degrees(MIN_SPEED):g})",
        )
    # Only where the stream moves: elsewhere the tracker sees the other devices' motion.
    moving = other > MOVING_SHARE * fast
    b = np.where(moving, other - other[moving].mean(), 0.0)
    a = lead - lead.mean()
    size = 1 << int(math.ceil(math.log2(2 * grid.size)))
    full = np.fft.irfft(np.fft.rfft(a, size) * np.conj(np.fft.rfft(b, size)), size)
    lags = int(reach / step)
    window = np.r_[full[-lags:], full[: lags + 1]]  # lag -lags .. +lags samples
    k = int(np.argmax(window))
    shift = k - lags
    n = np.flatnonzero(moving)
    n = n[(n + shift >= 0) & (n + shift < grid.size)]
    x, y = lead[n + shift], other[n]
    corr = float(np.corrcoef(x, y)[0, 1]) if x.std() > 0.0 and y.std() > 0.0 else 0.0
    if not corr >= MIN_CORRELATION:
        return ClockOffset(
            name,
            None,
            None,
            "estimated",
            f"its angular speed does not match the tracker's at any lag within "
            f"+-{max_offset:g} s (best correlation {corr:.2f})",
        )
    frac = 0.0
    if 0 < k < window.size - 1:  # parabola through the peak and its neighbours
        y0, y1, y2 = window[k - 1 : k + 2]
        denom = y0 - 2 * y1 + y2
        frac = 0.5 * (y0 - y2) / denom if denom < 0 else 0.0
    # The tracker's speed at t matches the stream's at t - lag: add the lag to its stamps.
    return ClockOffset(name, (shift + frac) * step, step, "estimated")


def _golden(cost: Callable[[float], float], lo: float, hi: float, tol: float):
    """Minimum of a unimodal function on [lo, hi] by golden-section search."""
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = cost(c), cost(d)
    while b - a > tol:
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = cost(c)
        else:
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = cost(d)
    return (c, fc) if fc < fd else (d, fd)


def fine_offset(
    name: str, coarse: float, half_width: float, count: int, cost: Callable[[float], float]
) -> ClockOffset:
    """Refine a coarse offset by minimising ``cost`` within +-half_width of it.

    ``cost(offset)`` is the misfit of a closed-form solve of the ``count``
    measurements built with that offset (the same measurements at every
    trial), a sum of squares over them.
    """
    best, s_min = _golden(cost, coarse - half_width, coarse + half_width, 5e-5)
    h = max(half_width / 20.0, 2e-4)
    curvature = (cost(best - h) - 2.0 * s_min + cost(best + h)) / h**2
    if not curvature > 0.0:
        reason = "the solve's misfit does not change with the offset"
        return ClockOffset(name, None, None, "estimated", reason)
    # Each measurement's misfit is a sum of squares of 3 rotation and 3 translation
    # components (a rotation's Frobenius distance squared is twice its angle's).
    dof = max(6 * count - 1, 1)
    return ClockOffset(name, best, math.sqrt(2.0 * s_min / dof / curvature), "estimated")


def measurements_at(others: Mapping[str, Stream], offsets: Dict[str, float], at, max_gap: float):
    """Each other stream's poses at the tracker times ``at`` with the given offsets, and
    where every one of them could be interpolated."""
    poses, valid = {}, np.ones(at.size, dtype=bool)
    for name, stream in others.items():
        poses[name], ok = interpolate(stream.times + offsets[name], stream.poses, at, max_gap)
        valid &= ok
    return poses, valid


def estimate_offsets(
    tracker: Stream,
    others: Mapping[str, Stream],
    max_gap: float,
    make_misfit,
    max_offset: float = MAX_OFFSET_S,
) -> Dict[str, ClockOffset]:
    """Coarse then fine offset of each stream of ``others`` relative to ``tracker``.

    ``make_misfit()`` gives, for each stream's fine step, a function
    ``misfit(A, poses)``: the cost (a sum of squares over the measurements)
    of a closed-form solve of the tracker poses A and the others' poses (a
    dict); it may keep what it learns at its first call (the lock groups).
    """
    # A stream that never changes (a locked device, a bag's /tf_static edge) reads the
    # same at any offset: it has none to estimate.
    constant = {name for name, s in others.items() if np.all(s.poses == s.poses[0])}
    coarse = {
        name: ClockOffset(name, 0.0, None, "none")
        if name in constant
        else coarse_offset(name, tracker, s, max_offset)
        for name, s in others.items()
    }
    current = {name: c.seconds or 0.0 for name, c in coarse.items()}
    every = max(1, tracker.times.size // FINE_READINGS)
    out = {}
    for name, first in coarse.items():
        if first.seconds is None or name in constant:
            out[name] = first
            continue
        period = max(float(np.median(np.diff(s.times))) for s in (tracker, others[name]))
        half = max(FINE_PERIODS * period, FINE_HALF_WIDTH_S)
        at = tracker.times[::every]
        valid = np.ones(at.size, dtype=bool)
        for trial in (first.seconds - half, first.seconds, first.seconds + half):
            valid &= measurements_at(others, {**current, name: trial}, at, max_gap)[1]
        at, A = at[valid], tracker.poses[::every][valid]
        fixed = measurements_at(others, current, at, max_gap)[0]
        stream, misfit = others[name], make_misfit()

        def trial_cost(offset: float) -> float:
            moved = interpolate(stream.times + offset, stream.poses, at, max_gap)[0]
            return misfit(A, {**fixed, name: moved})

        try:
            trial_cost(first.seconds)  # the misfit learns its lock groups at the coarse offset
            out[name] = fine_offset(name, first.seconds, half, at.size, trial_cost)
        except ValueError as exc:
            out[name] = ClockOffset(
                name,
                first.seconds,
                first.std_s,
                "estimated",
                f"from the angular-speed correlation only (the fine step's solve failed: {exc})",
            )
        seconds = out[name].seconds
        if seconds is not None:
            current[name] = seconds
    return out


def quiet(solve, *args, **kwargs):
    """A solve whose warnings are not the user's concern (the fit at a trial offset)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return solve(*args, **kwargs)


def check_seconds(name: str, value, positive: bool = True) -> float:
    """A number of seconds given by the user (time_offset, max_dt, max_gap), as a float."""
    ok = (
        isinstance(value, (int, float))
        and not isinstance(value, bool)
        and math.isfinite(value)
        and (value > 0.0 or not positive)
    )
    if not ok:
        kind = "a positive number" if positive else "a finite number"
        raise ValueError(f"{name} must be {kind} of seconds, got {value!r}")
    return float(value)


def parse_time_offset(time_offset, others):
    """None (the mode's default), "auto", "none" or seconds per stream."""
    if time_offset is None or time_offset in ("auto", "none"):
        return time_offset
    if isinstance(time_offset, dict):
        unknown = set(time_offset) - set(others)
        if unknown:
            raise ValueError(
                f"time_offset names streams {sorted(unknown)}; expected some of {list(others)}"
            )
        given = {k: check_seconds(f"time_offset[{k!r}]", v, False) for k, v in time_offset.items()}
        return {name: given.get(name, 0.0) for name in others}
    if isinstance(time_offset, str):
        raise ValueError(f"time_offset must be 'auto', 'none' or seconds, got {time_offset!r}")
    seconds = check_seconds("time_offset", time_offset, False)
    return {name: seconds for name in others}


def _in_first_units(first: dict, residuals: np.ndarray) -> float:
    """The sum of squares of the (n, 2) rotation and translation residuals, each column in
    units of its RMS at the first call (the coarse offset), which ``first`` keeps."""
    if "scale" not in first:
        first["scale"] = np.sqrt(np.mean(residuals**2, axis=0)) + 1e-300
    return float(np.sum((residuals / first["scale"]) ** 2))


def _dk_misfit():
    """The fine step's cost for three devices: D-K's residuals, each kind in units of its
    RMS at the coarse offset, with the lock groups found there."""
    first = {}

    def misfit(A: np.ndarray, poses: Dict[str, np.ndarray]) -> float:
        from hybridreg.dk import solve_dk

        reg = quiet(solve_dk, A, poses["serial"], poses["parallel"], fixed=first.get("groups"))
        first.setdefault("groups", reg.fixed)
        return _in_first_units(first, np.c_[reg.rotation_residuals, reg.translation_residuals])

    return misfit


def _ax_yb_misfit():
    """The fine step's cost for two devices: the AX = YB solve's residuals, each kind in
    units of its RMS at the coarse offset, as for three devices (the solve's own cost
    divides lengths by the motion's extent, so noisy positions outweighed precise
    rotations)."""
    first = {}

    def misfit(A: np.ndarray, poses: Dict[str, np.ndarray]) -> float:
        from hybridreg import _core
        from hybridreg.dk import solve_ax_yb

        B, eye = poses["serial"], np.eye(4)
        fit = quiet(solve_ax_yb, A, B)
        res = _core.compute_residuals(A, B, np.broadcast_to(eye, B.shape), fit.X, fit.Y, eye)
        return _in_first_units(first, np.c_[res.rotation, res.translation])

    return misfit


def clock_offsets(
    choice,
    streams: Mapping[str, Stream],
    max_gap: float,
    sparse: bool,
    max_offset: float = MAX_OFFSET_S,
):
    """Each non-tracker stream's ClockOffset for a parsed time_offset choice; "auto"
    searches lags within +-max_offset seconds."""
    others = {n: s for n, s in streams.items() if n != "tracker"}
    if isinstance(choice, dict):
        return {n: ClockOffset(n, v, None, "given") for n, v in choice.items()}
    if choice == "none":
        return {n: ClockOffset(n, 0.0, None, "none") for n in others}
    if sparse:
        why = "the logs are sparse (single readings, no motion logged)"
        return {n: ClockOffset(n, None, None, "estimated", why) for n in others}
    make_misfit = _dk_misfit if "parallel" in streams else _ax_yb_misfit
    return estimate_offsets(streams["tracker"], others, max_gap, make_misfit, max_offset)


def offset_warnings(offsets: Dict[str, ClockOffset]) -> List[str]:
    """What the user must be told about estimated offsets, one line per stream."""
    out = []
    for name, offset in offsets.items():
        if offset.seconds is None:
            out.append(
                f"the {name} stream's clock offset cannot be determined: {offset.reason}; "
                "its stamps are used as they are (give --time-offset SECONDS if it is known)"
            )
        elif offset.reason:
            out.append(f"the {name} stream's clock offset comes {offset.reason}")
    return out
