"""PN method: recovery, monotonicity, C++/SciPy parity, weighting, robust losses, errors."""

from __future__ import annotations

import re
import warnings

import hybridreg
import numpy as np
import pytest
import reference
from conftest import core_options
from hybridreg import _core
from hybridreg._core import _testing
from hybridreg.errors import GaugeWarning
from hybridreg.io.rotations import rotation_angles_deg, rotvec_to_matrix
from hybridreg.pn import solve_pn as _solve_pn
from hybridreg.solve_options import DEFAULT_LOSS_SCALE, OUTLIER_CHI_SQUARE

# These tests are about the numbers; the verdict's findings (few measurements, outliers,
# the multistart start) are tested in test_verdict.py.
pytestmark = pytest.mark.filterwarnings("ignore::hybridreg.verdict.CautionWarning")

# Noise-free recovery (degrees, length units).
RECOVERY_DEG = 1e-8
RECOVERY_LENGTH = 1e-8
# C++ (Ceres) and SciPy (MINPACK), each polished by Newton steps, reach the same
# zero-gradient point from the same start.
PARITY_DEG = 1e-8
PARITY_LENGTH = 1e-8
# "auto" from D-K and from multistart: the same minimum, up to the 1e-3
# tolerance at which the reweighting stops.
SAME_MINIMUM_DEG = 1e-3
SAME_MINIMUM_LENGTH = 1e-2
# Relative slack for "never higher cost than the start" (round-off).
COST_SLACK = 1e-12
# Weighting study: auto within this factor of the best grid weight.
BEST_GRID_FACTOR = 1.15
# Robust study: robust error within this factor of the clean solve's.
ROBUST_FACTOR = 2.0
# Huber and soft_l1 keep some pull from gross errors (bounded, not zero):
# they must still remove most of the least-squares damage.
BOUNDED_INFLUENCE_FACTOR = 0.25

WEIGHTING_SEEDS = range(12)
WEIGHT_GRID = (1.0, 10.0, 30.0, 100.0, 150.0, 200.0, 250.0, 300.0, 400.0, 600.0, 1000.0, 3000.0)
ROBUST_SEEDS = range(8)


def rotation_error_deg(T0, T):
    return float(rotation_angles_deg(T0[:3, :3], T[:3, :3]))


def gauge_free_translation(X, Z):
    """R_X^T t_X - R_Z^T t_Z: unchanged by X Trans(g), Z Trans(g)."""
    return X[:3, :3].T @ X[:3, 3] - Z[:3, :3].T @ Z[:3, 3]


def max_errors(reg, X, Y, Z, translational=False):
    """Largest rotation error (deg) and translation error over X, Y, Z."""
    rot = max(rotation_error_deg(T0, T) for T0, T in ((X, reg[0]), (Y, reg[1]), (Z, reg[2])))
    if translational:
        trans = max(
            np.linalg.norm(reg[1][:3, 3] - Y[:3, 3]),
            np.linalg.norm(gauge_free_translation(reg[0], reg[2]) - gauge_free_translation(X, Z)),
        )
    else:
        trans = max(
            np.linalg.norm(T[:3, 3] - T0[:3, 3])
            for T0, T in ((X, reg[0]), (Y, reg[1]), (Z, reg[2]))
        )
    return rot, float(trans)


def xyz(r):
    return (r.X, r.Y, r.Z)


def solve_pn(*args, **kwargs):
    """PN on Ceres over eqs. 7-10, this file's subject: weighting "auto" unless the test asks
    for another (the default, weighting "ml", is tested in test_ml.py and test_pn_ml.py)."""
    kwargs.setdefault("weighting", "auto")
    return _solve_pn(*args, **kwargs)


def solve_quietly(*args, **kwargs):
    """solve_pn that tolerates (and returns) GaugeWarnings."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GaugeWarning)
        reg = solve_pn(*args, **kwargs)
    return reg, caught


# --- noise-free recovery -----------------------------------------------------


@pytest.mark.parametrize("parallel", ["general", "translational"])
@pytest.mark.parametrize("init", ["dk", "multistart"])
@pytest.mark.parametrize("weighting", ["auto", "paper"])
def test_noise_free_recovery(parallel, init, weighting):
    sim = hybridreg.simulate(10, 10, parallel=parallel, seed=11)
    reg, caught = solve_quietly(
        sim.A, sim.B, sim.C, fixed=sim.fixed, init=init, weighting=weighting, seed=5
    )
    rot, trans = max_errors(xyz(reg), sim.X, sim.Y, sim.Z, parallel == "translational")
    assert rot < RECOVERY_DEG
    assert trans < RECOVERY_LENGTH
    assert reg.converged
    assert reg.method == "pn"
    assert reg.pn.start.kind == init
    assert reg.outliers == ()
    # The purely translational manipulator leaves a common shift of t_X, t_Z.
    assert reg.pn.rank_deficiency == (3 if parallel == "translational" else 0)
    assert bool(caught) == (parallel == "translational")


def test_dk_init_falls_back_to_multistart_without_lock_groups():
    sim = hybridreg.simulate(10, 10, seed=12)
    reg = solve_pn(sim.A, sim.B, sim.C, fixed=[""] * 20, seed=3)
    assert reg.pn.start.kind == "multistart"
    assert "D-K not possible" in reg.pn.start.reason
    rot, trans = max_errors(xyz(reg), sim.X, sim.Y, sim.Z)
    assert rot < RECOVERY_DEG and trans < RECOVERY_LENGTH


def test_translational_gauge_warning():
    sim = hybridreg.simulate(10, 10, parallel="translational", seed=13)
    with pytest.warns(GaugeWarning, match="common shift in the tool frame"):
        solve_pn(sim.A, sim.B, sim.C, fixed=sim.fixed)


# --- the cost never rises ----------------------------------------------------


@pytest.mark.parametrize("weighting", ["paper", 300.0, (50.0, 0.5)])
@pytest.mark.parametrize("max_iterations", [1, 3, 100])
@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.filterwarnings("ignore:not_converged:hybridreg.verdict.UnusableWarning")
def test_never_ends_above_start(weighting, max_iterations, seed):
    sim = hybridreg.simulate(10, 10, noise_deg=0.5, noise_mm=2.0, noise_on="ABC", seed=seed)
    rng = np.random.default_rng(seed)
    # A start some way off, so that the solves have work to do.
    start = []
    for T in (sim.X, sim.Y, sim.Z):
        S = T.copy()
        S[:3, :3] = S[:3, :3] @ rotvec_to_matrix(rng.normal(scale=0.2, size=3))
        S[:3, 3] += rng.normal(scale=30.0, size=3)
        start.append(S)
    reg = solve_pn(
        sim.A, sim.B, sim.C, init=tuple(start), weighting=weighting, max_iterations=max_iterations
    )
    d = reg.pn
    assert d.objective <= d.initial_objective * (1.0 + COST_SLACK)
    assert d.objective < d.initial_objective
    if weighting == "paper":
        assert reg.cost <= reg.initial_cost * (1.0 + COST_SLACK)
    # Stopping at the iteration cap is reported as not converged (one
    # iteration from this far never suffices).
    assert reg.converged == ("Maximum number of iterations" not in reg.message)
    if max_iterations == 1:
        assert not reg.converged


@pytest.mark.parametrize("loss", [None, "huber", "cauchy", "soft_l1"])
def test_auto_objective_below_start(loss):
    sim = hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=4)
    reg = solve_pn(sim.A, sim.B, sim.C, fixed=sim.fixed, loss=loss)
    assert reg.pn.objective < reg.pn.initial_objective


# --- C++ and SciPy parity ----------------------------------------------------


@pytest.mark.parametrize("weights", [(1.0, 1.0), (300.0, 1.0), (1.0, 1e-3)])
@pytest.mark.parametrize("parallel", ["general", "translational"])
@pytest.mark.parametrize("seed", [0, 1])
def test_cpp_scipy_parity(weights, parallel, seed):
    sim = hybridreg.simulate(
        10, 10, parallel=parallel, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=seed
    )
    X0, Y0, Z0, _ = reference.solve_dk(sim.A, sim.B, sim.C, sim.fixed)
    # gauge="keep": the raw minimiser (the default shifts a triglide's t_X, t_Z
    # onto the minimum-norm rule after the solve).
    reg, _ = solve_quietly(sim.A, sim.B, sim.C, init=(X0, Y0, Z0), weighting=weights, gauge="keep")
    X, Y, Z, info = reference.solve_pn(sim.A, sim.B, sim.C, X0, Y0, Z0, *weights)
    rot, trans = max_errors(xyz(reg), X, Y, Z, parallel == "translational")
    assert rot < PARITY_DEG
    assert trans < PARITY_LENGTH
    assert reg.pn.objective == pytest.approx(info["cost"], rel=1e-9)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 0.5, np.pi - 1e-9, np.pi])
def test_reference_quaternion_round_trip(angle):
    rng = np.random.default_rng(21)
    for _ in range(20):
        axis = rng.normal(size=3)
        R = rotvec_to_matrix(angle * axis / np.linalg.norm(axis))
        q = reference.rotation_to_quaternion(R)
        assert q[0] >= 0.0
        assert np.abs(reference.quaternion_to_rotation(q) - R).max() < 1e-14


def test_scipy_reference_residuals_match_core_cost():
    sim = hybridreg.simulate(10, 10, noise_deg=0.3, noise_mm=1.0, seed=7)
    r = reference.pn_residuals(sim.A, sim.B, sim.C, sim.X, sim.Y, sim.Z)
    cost = _core.compute_residuals(sim.A, sim.B, sim.C, sim.X, sim.Y, sim.Z).cost
    assert np.sum(r**2) == pytest.approx(cost, rel=1e-12)


# --- weighting ---------------------------------------------------------------


def _weighting_study():
    errors = {}
    same_minimum = []
    for seed in WEIGHTING_SEEDS:
        sim = hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=seed)
        dk = hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed)
        for weighting in ("auto", "paper") + WEIGHT_GRID:
            reg = solve_pn(sim.A, sim.B, sim.C, init=dk, weighting=weighting)
            errors.setdefault(weighting, []).append(
                [rotation_error_deg(sim.X, reg.X), rotation_error_deg(sim.Z, reg.Z)]
                + [
                    np.linalg.norm(T[:3, 3] - T0[:3, 3])
                    for T0, T in ((sim.X, reg.X), (sim.Y, reg.Y), (sim.Z, reg.Z))
                ]
            )
            if weighting == "auto" and seed < 4:
                ms = solve_pn(sim.A, sim.B, sim.C, init="multistart", seed=seed)
                same_minimum.append(max_errors(xyz(ms), reg.X, reg.Y, reg.Z))
    return {k: np.median(np.array(v), axis=0) for k, v in errors.items()}, same_minimum


@pytest.fixture(scope="module")
def weighting_study():
    return _weighting_study()


def test_auto_weighting_close_to_best_grid_weight(weighting_study):
    medians, _ = weighting_study
    grid = np.array([medians[w] for w in WEIGHT_GRID])
    auto = medians["auto"]
    assert auto[0] <= BEST_GRID_FACTOR * grid[:, 0].min()  # X rotation
    assert auto[1] <= BEST_GRID_FACTOR * grid[:, 1].min()  # Z rotation


def test_auto_weighting_beats_paper(weighting_study):
    medians, _ = weighting_study
    auto, paper = medians["auto"], medians["paper"]
    assert np.all(auto[2:] <= paper[2:])  # X, Y, Z translations no worse
    assert np.all(auto[:2] < 0.6 * paper[:2])  # and clearly better rotations


def test_auto_same_minimum_from_dk_and_multistart(weighting_study):
    _, same_minimum = weighting_study
    for rot, trans in same_minimum:
        assert rot < SAME_MINIMUM_DEG
        assert trans < SAME_MINIMUM_LENGTH


def test_auto_weights_reported_and_standardised():
    sim = hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=3)
    reg = solve_pn(sim.A, sim.B, sim.C, fixed=sim.fixed)
    d = reg.pn
    assert reg.weights == pytest.approx((1.0 / d.sigma_rot, 1.0 / d.sigma_trans), rel=2e-3)
    assert d.weights_converged and reg.converged
    # At the variance-component fixed point the weighted objective equals the
    # total redundancy (6n minus the 18 parameters).
    assert d.objective == pytest.approx(sum(d.redundancy), rel=5e-3)
    assert sum(d.redundancy) == pytest.approx(6 * 20 - 18, abs=1e-6)


def test_paper_weighting_is_unit_weights():
    sim = hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, seed=3)
    reg = solve_pn(sim.A, sim.B, sim.C, fixed=sim.fixed, weighting="paper")
    assert reg.weights == (1.0, 1.0)
    assert reg.cost == pytest.approx(reg.pn.objective, rel=1e-12)


# --- robust losses -----------------------------------------------------------


def _corrupt(sim, rng):
    """Gross errors in A for 20 % of the measurements (2 per lock group)."""
    bad = np.sort(
        np.concatenate([rng.choice(10, 2, replace=False), 10 + rng.choice(10, 2, replace=False)])
    )
    A = sim.A.copy()
    for i in bad:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        A[i, :3, :3] = A[i, :3, :3] @ rotvec_to_matrix(np.deg2rad(rng.uniform(10, 30)) * axis)
        direction = rng.normal(size=3)
        A[i, :3, 3] += rng.uniform(50.0, 200.0) * direction / np.linalg.norm(direction)
    return A, tuple(int(i) for i in bad)


def _mean_errors(reg, sim):
    rot = np.mean([rotation_error_deg(T0, T) for T0, T in zip(xyz(sim), xyz(reg))])
    trans = np.mean([np.linalg.norm(T[:3, 3] - T0[:3, 3]) for T0, T in zip(xyz(sim), xyz(reg))])
    return [rot, trans]


@pytest.fixture(scope="module")
def robust_study():
    errors = {}
    flagged = {}
    for seed in ROBUST_SEEDS:
        sim = hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=seed)
        A_bad, bad = _corrupt(sim, np.random.default_rng(1000 + seed))
        with warnings.catch_warnings():  # the outliers pull a fit without a robust loss
            warnings.filterwarnings("ignore", "answer_misfit", hybridreg.UnusableWarning)
            runs = {
                "clean": solve_pn(sim.A, sim.B, sim.C, fixed=sim.fixed),
                "none": solve_pn(A_bad, sim.B, sim.C, fixed=sim.fixed),
            }
        for loss in ("huber", "cauchy", "soft_l1"):
            runs[loss] = solve_pn(A_bad, sim.B, sim.C, fixed=sim.fixed, loss=loss)
        for name, reg in runs.items():
            errors.setdefault(name, []).append(_mean_errors(reg, sim))
            if name not in ("clean", "none"):
                flagged.setdefault(name, []).append(reg.outliers == bad)
    return {k: np.median(np.array(v), axis=0) for k, v in errors.items()}, flagged


def test_cauchy_recovers_within_twice_the_clean_error(robust_study):
    medians, _ = robust_study
    assert np.all(medians["cauchy"] <= ROBUST_FACTOR * medians["clean"])


@pytest.mark.parametrize("loss", ["huber", "soft_l1"])
def test_bounded_influence_losses_remove_most_damage(robust_study, loss):
    medians, _ = robust_study
    assert np.all(medians[loss] <= BOUNDED_INFLUENCE_FACTOR * medians["none"])


@pytest.mark.parametrize("loss", ["huber", "cauchy", "soft_l1"])
def test_robust_solves_flag_exactly_the_gross_errors(robust_study, loss):
    _, flagged = robust_study
    assert all(flagged[loss])


def test_clean_data_has_no_outliers_and_standardised_residuals():
    sim = hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=2)
    reg = solve_pn(sim.A, sim.B, sim.C, fixed=sim.fixed, loss="cauchy")
    s = reg.standardized_residuals
    assert s.shape == (20,)
    assert reg.outliers == tuple(int(i) for i in np.flatnonzero(s**2 > OUTLIER_CHI_SQUARE))
    assert reg.outliers == ()
    assert reg.pn.loss_scale == DEFAULT_LOSS_SCALE
    # Standardised: rotation and translation parts combine to the total.
    d = reg.pn
    assert np.allclose(np.hypot(d.standardized_rotation, d.standardized_translation), s)


# --- seeding -----------------------------------------------------------------


def test_multistart_is_seeded():
    sim = hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, seed=9)
    a = solve_pn(sim.A, sim.B, sim.C, init="multistart", seed=42)
    b = solve_pn(sim.A, sim.B, sim.C, init="multistart", seed=42)
    assert np.array_equal(a.X, b.X) and np.array_equal(a.Z, b.Z)
    assert np.array_equal(a.pn.start.multistart.objectives, b.pn.start.multistart.objectives)
    drawn = solve_pn(sim.A, sim.B, sim.C, init="multistart")
    again = solve_pn(sim.A, sim.B, sim.C, init="multistart", seed=drawn.pn.start.multistart.seed)
    assert np.array_equal(drawn.X, again.X)
    ms = a.pn.start.multistart
    assert ms.agreeing >= 2 and ms.starts <= 50
    assert ms.translation_range == pytest.approx(
        reference.length_scale(sim.A, sim.B, sim.C), rel=1e-12
    )


def test_init_accepts_registration_and_tuple():
    sim = hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, seed=8)
    dk = hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed)
    a = solve_pn(sim.A, sim.B, sim.C, init=dk, weighting="paper")
    b = solve_pn(sim.A, sim.B, sim.C, init=[dk.X.tolist(), dk.Y, dk.Z], weighting="paper")
    c = solve_pn(sim.A, sim.B, sim.C, fixed=sim.fixed, weighting="paper")
    assert a.pn.start.kind == b.pn.start.kind == "given"
    assert c.pn.start.kind == "dk"
    assert np.array_equal(a.X, b.X) and np.array_equal(a.X, c.X)
    assert a.initial_cost == pytest.approx(dk.cost, rel=1e-12)


# --- argument errors ---------------------------------------------------------


@pytest.fixture(scope="module")
def data():
    return hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, seed=1)


BAD_ARGUMENTS = [
    (
        dict(weighting="equal"),
        "weighting must be 'paper', 'auto', a positive rotation weight "
        "or a pair (w_rot, w_trans), got 'equal'",
    ),
    (
        dict(weighting=-2.0),
        "weighting must be 'paper', 'auto', a positive rotation weight or "
        "a pair (w_rot, w_trans), got -2.0",
    ),
    (
        dict(weighting=True),
        "weighting must be 'paper', 'auto', a positive rotation weight or "
        "a pair (w_rot, w_trans), got True",
    ),
    (dict(weighting=(1.0,)), "weighting must be 'paper', 'auto'"),
    (
        dict(weighting=(1.0, 0.0)),
        "weighting (w_rot, w_trans) must be two positive finite numbers, got (1.0, 0.0)",
    ),
    (dict(weighting=(np.inf, 1.0)), "weighting (w_rot, w_trans) must be two positive finite"),
    (dict(loss="l2"), "loss must be None or one of 'huber', 'cauchy', 'soft_l1', got 'l2'"),
    (dict(loss=1), "loss must be None or one of 'huber', 'cauchy', 'soft_l1', got 1"),
    (dict(loss="huber", loss_scale=-1.0), "loss_scale must be a positive finite number, got -1.0"),
    (dict(loss="cauchy", loss_scale=float("nan")), "loss_scale must be a positive finite number"),
    (dict(loss_scale=2.0), "loss_scale=2.0 given but loss is None"),
    (
        dict(init="random"),
        "init must be 'dk', 'multistart', a Registration or a tuple (X, Y, Z), got 'random'",
    ),
    (
        dict(init=42),
        "init must be 'dk', 'multistart', a Registration or a tuple (X, Y, Z), got int",
    ),
    (
        dict(init=(np.eye(4), np.eye(4))),
        "init must be 'dk', 'multistart', a Registration or a tuple (X, Y, Z), got tuple",
    ),
    (
        dict(init=(np.eye(3), np.eye(4), np.eye(4))),
        "expected init X to have shape (4, 4), got (3, 3)",
    ),
    (
        dict(init=(np.eye(4), np.diag([1.0, 1.0, -1.0, 1.0]), np.eye(4))),
        "init Y[0]: rotation block has det -1 (a reflection)",
    ),
    (dict(init=(np.eye(4), np.eye(4), "x")), "init Z: cannot convert to a float array"),
    (dict(max_iterations=0), "max_iterations must be a positive integer, got 0"),
    (dict(max_iterations=2.5), "max_iterations must be a positive integer, got 2.5"),
    (dict(multistart=0), "multistart must be a positive integer, got 0"),
    (dict(seed=-1), "seed must be None or an integer in [0, 2**64), got -1"),
    (dict(seed=1.5), "seed must be None or an integer in [0, 2**64), got 1.5"),
    (dict(fixed=["C"] * 3), "fixed: expected 20 labels (one per measurement), got 3"),
]


@pytest.mark.parametrize("kwargs, message", BAD_ARGUMENTS)
def test_argument_errors(data, kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        solve_pn(data.A, data.B, data.C, **kwargs)


def test_data_errors(data):
    with pytest.raises(
        ValueError, match=re.escape("expected A to have shape (n, 4, 4), got (20, 3, 4)")
    ):
        solve_pn(data.A[:, :3], data.B, data.C)
    with pytest.raises(ValueError, match="PN needs at least 3 measurements, got 2"):
        solve_pn(data.A[:2], data.B[:2], data.C[:2], init="multistart")


def _reg_options(**fields):
    return core_options(_core.PnRegistrationOptions, **fields)


def _pn_options(**fields):
    return core_options(_core.PnOptions, **fields)


@pytest.mark.parametrize(
    "call, message",
    [
        (
            lambda d: _testing.register_pn(
                d.A, d.B, d.C, d.X, d.Y, d.Z, _reg_options(weighting="fixed", solve__w_rot=-1.0)
            ),
            "w_rot must be positive and finite",
        ),
        (
            lambda d: _testing.register_pn(
                d.A,
                d.B,
                d.C,
                d.X,
                d.Y,
                d.Z,
                _reg_options(solve__loss="huber", solve__loss_scale=0.0),
            ),
            "loss_scale must be positive and finite",
        ),
        (
            lambda d: _testing.solve_pn(d.A, d.B, d.C, d.X, d.Y, d.Z, _pn_options(num_threads=0)),
            "num_threads must be >= 1, got 0",
        ),
        (
            lambda d: _testing.register_pn_multistart(
                d.A, d.B, d.C, _reg_options(multistart__max_starts=0)
            ),
            "max_starts must be >= 1, got 0",
        ),
        (
            lambda d: _testing.register_pn(d.A, d.B[:5], d.C, d.X, d.Y, d.Z, _reg_options()),
            "A, B and C must have the same number of measurements, got 20, 5, 20",
        ),
        (
            lambda d: _testing.register_pn(d.A, d.B, d.C, 2.0 * d.X, d.Y, d.Z, _reg_options()),
            "X0[0]: last row must be 0 0 0 1",
        ),
    ],
)
def test_core_backstop_errors(data, call, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        call(data)


def test_both_linear_solvers_agree(data):
    dk = hybridreg.solve_dk(data.A, data.B, data.C, fixed=data.fixed)
    a = _testing.solve_pn(data.A, data.B, data.C, dk.X, dk.Y, dk.Z, _pn_options(w_rot=300.0))
    b = _testing.solve_pn(
        data.A, data.B, data.C, dk.X, dk.Y, dk.Z, _pn_options(w_rot=300.0, linear_solver="dense_qr")
    )
    rot, trans = max_errors(
        (np.array(a.X), np.array(a.Y), np.array(a.Z)), np.array(b.X), np.array(b.Y), np.array(b.Z)
    )
    assert rot < PARITY_DEG and trans < PARITY_LENGTH
    assert a.converged and b.converged
