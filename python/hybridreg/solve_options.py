"""The core's solve options from the solvers' arguments: weighting, loss, start, seed, noise."""

from __future__ import annotations

import numbers
from typing import Optional, Tuple, Union

import numpy as np

from hybridreg import _core
from hybridreg import uncertainty as _uncertainty
from hybridreg._validate import is_positive as _positive
from hybridreg._validate import parse_count
from hybridreg.registration import (
    Registration,
)

LOSSES = tuple(name for name in _core.PnLoss.__members__ if name != "none")
INITS = ("dk", "multistart")
NOISE_MODELS = ("absolute", "relative")
STREAMS = ("A", "B", "C")
# Losses of hybridreg.solve: "auto" screens for outliers and re-solves with Cauchy.
ML_LOSSES = {None: "none", "auto": "auto", "cauchy": "cauchy"}
# Default robust-loss scale in standardised units: sqrt of the 95 % quantile
# of chi-square(6) (a measurement's 3 rotation + 3 translation dof).
DEFAULT_LOSS_SCALE = float(_core.PN_DEFAULT_LOSS_SCALE)
# Outliers: standardised squared residual above chi-square(6)'s 99.9 % quantile.
OUTLIER_CHI_SQUARE = float(_core.PN_OUTLIER_CHI_SQUARE)
DEFAULT_MULTISTART = 50
# The multistart's default seed: a fixed one, so that the same input gives the
# same answer (also where D-K cannot start and the multistart takes over).
DEFAULT_SEED = 0


Weighting = Union[str, float, Tuple[float, float]]


def _parse_weighting(weighting) -> Tuple[str, float, float]:
    """("auto" | "fixed" | "ml", w_rot, w_trans)."""
    if isinstance(weighting, str):
        if weighting in ("auto", "ml"):
            return weighting, 1.0, 1.0
        if weighting == "paper":
            return "fixed", 1.0, 1.0
        message = (
            "weighting must be 'paper', 'auto', a positive rotation weight or a "
            f"pair (w_rot, w_trans), got {weighting!r}"
        )
        raise ValueError(message)
    if _positive(weighting):
        return "fixed", float(weighting), 1.0
    if isinstance(weighting, (tuple, list)) and len(weighting) == 2:
        if all(_positive(w) for w in weighting):
            return "fixed", float(weighting[0]), float(weighting[1])
        message = (
            f"weighting (w_rot, w_trans) must be two positive finite numbers, got {weighting!r}"
        )
        raise ValueError(message)
    message = (
        "weighting must be 'paper', 'auto', a positive rotation weight or a pair "
        f"(w_rot, w_trans), got {weighting!r}"
    )
    raise ValueError(message)


def _ml_options(noise, noise_model, loss, loss_scale):
    """The core's MlOptions from hybridreg.solve's arguments."""
    if noise_model not in NOISE_MODELS:
        raise ValueError(f"noise_model must be 'absolute' or 'relative', got {noise_model!r}")
    if loss not in ML_LOSSES:
        raise ValueError(f"loss must be None, 'auto' or 'cauchy', got {loss!r}")
    options = _core.MlOptions()
    options.noise_model = getattr(_core.MlNoiseModel, noise_model)
    options.loss = getattr(_core.MlLoss, ML_LOSSES[loss])
    if loss_scale is not None:
        if not _positive(loss_scale):
            raise ValueError(f"loss_scale must be a positive finite number, got {loss_scale!r}")
        options.loss_scale = float(loss_scale)
    if noise is not None:
        options.noise = _stream_noise(noise, noise_model)
        options.noise_given = True
    return options


def _stream_noise(noise, noise_model):
    """noise={"A": (deg, length), ...} (absolute) or {"A": proportion, ...} (relative)."""
    if not isinstance(noise, dict) or set(noise) != set(STREAMS):
        raise ValueError(f"noise must be a dict with the keys 'A', 'B' and 'C', got {noise!r}")
    out = []
    for stream in STREAMS:
        value = noise[stream]
        if noise_model == "relative":
            if not _positive(value):
                raise ValueError(
                    f"noise[{stream!r}]: a relative noise is one positive "
                    f"proportion (0.005 for 0.5 %), got {value!r}"
                )
            out.append(_core.StreamNoise(proportion=float(value)))
            continue
        if not (
            isinstance(value, (tuple, list))
            and len(value) == 2
            and all(_positive(v) for v in value)
        ):
            raise ValueError(
                f"noise[{stream!r}]: expected (rotation deg, translation), two "
                f"positive numbers, got {value!r}"
            )
        out.append(_core.StreamNoise(rotation_deg=float(value[0]), translation=float(value[1])))
    return out


def _parse_loss(loss, loss_scale) -> Tuple[str, float]:
    if loss is None:
        if loss_scale is not None:
            raise ValueError(
                f"loss_scale={loss_scale!r} given but loss is None; "
                f"choose a loss from {', '.join(map(repr, LOSSES))}"
            )
        return "none", DEFAULT_LOSS_SCALE
    if not isinstance(loss, str) or loss not in LOSSES:
        options = ", ".join(repr(name) for name in LOSSES)
        raise ValueError(f"loss must be None or one of {options}, got {loss!r}")
    if loss_scale is None:
        return loss, DEFAULT_LOSS_SCALE
    if not _positive(loss_scale):
        raise ValueError(f"loss_scale must be a positive finite number, got {loss_scale!r}")
    return loss, float(loss_scale)


def parse_seed(seed) -> Optional[int]:
    """The seed, or None: the core draws one (reported in the start's multistart.seed)."""
    if seed is None:
        return None
    if (
        not isinstance(seed, numbers.Integral)
        or isinstance(seed, bool)
        or not 0 <= int(seed) < 2**64
    ):
        raise ValueError(f"seed must be None or an integer in [0, 2**64), got {seed!r}")
    return int(seed)


def parse_init(init):
    """ "dk", "multistart" or (X, Y, Z) as float arrays (the core checks them)."""
    if isinstance(init, str):
        if init not in INITS:
            message = (
                "init must be 'dk', 'multistart', a Registration or a tuple "
                f"(X, Y, Z), got {init!r}"
            )
            raise ValueError(message)
        return init
    if isinstance(init, Registration):
        return init.X, init.Y, init.Z
    if isinstance(init, (tuple, list)) and len(init) == 3:
        start = []
        for name, value in zip(("X", "Y", "Z"), init):
            try:
                start.append(np.asarray(value, dtype=np.float64))
            except (TypeError, ValueError):
                raise ValueError(f"init {name}: cannot convert to a float array") from None
        return tuple(start)
    message = (
        "init must be 'dk', 'multistart', a Registration or a tuple (X, Y, Z), "
        f"got {type(init).__name__}"
    )
    raise ValueError(message)


def pn_options(
    weighting,
    loss,
    loss_scale,
    max_iterations,
    gauge,
    init="dk",
    multistart=1,
    seed: Optional[int] = 0,
    noise=None,
    noise_model="absolute",
):
    """The core's pipeline options from solve_pn's arguments (weighting "ml": hybridreg.solve's)."""
    mode, w_rot, w_trans = _parse_weighting(weighting)
    options = _core.PnPipelineOptions()
    if mode == "ml":
        options.ml = True
        options.ml_options = _ml_options(noise, noise_model, loss, loss_scale)
        options.ml_options.max_iterations = parse_count("max_iterations", max_iterations)
        mode, loss, loss_scale = "auto", None, None  # the multistart's settings, if it runs
    elif noise is not None or noise_model != "absolute":
        raise ValueError("noise and noise_model are for hybridreg.solve")
    loss_name, scale = _parse_loss(loss, loss_scale)
    registration = options.registration
    registration.weighting = getattr(_core.PnWeighting, mode)
    solve = registration.solve
    solve.w_rot, solve.w_trans = w_rot, w_trans
    solve.loss = getattr(_core.PnLoss, loss_name)
    solve.loss_scale = scale
    solve.max_iterations = parse_count("max_iterations", max_iterations)
    registration.multistart.max_starts = parse_count("multistart", multistart)
    options.draw_seed = seed is None
    registration.multistart.seed = 0 if seed is None else seed
    options.init = getattr(_core.PnInit, "given" if not isinstance(init, str) else init)
    options.gauge_rule, options.gauge_prior = _uncertainty.parse_gauge(gauge)
    return options
