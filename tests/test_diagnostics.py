"""Observability, gauges and motion diversity: what the data determine, in words."""

from __future__ import annotations

import re
import warnings

import hybridreg
import numpy as np
import pytest
import reference
from conftest import core_options, pose_errors, rotation_error_deg
from hybridreg import _core
from hybridreg._core import _testing
from hybridreg.errors import GaugeWarning, HybridregWarning
from hybridreg.io.rotations import rotvec_to_matrix
from hybridreg.registration import (
    MIN_PLANE_FRACTION,
    WEAK_AXIS_SPREAD_DEG,
    WEAK_ROTATION_DEG,
    WEAK_SECOND_AXIS_FRACTION,
    GroupDiversity,
)
from hybridreg.uncertainty import (
    TANGENT_LABELS,
    UNOBSERVABLE_TOLERANCE,
    analyze_solution,
    tangent_error,
)

# Finite-difference step and the agreement expected of the analytic Jacobian.
FD_STEP = 1e-6
FD_TOLERANCE = 1e-7
# The analysis is deterministic C++: equal to the last few bits.
EXACT = 1e-12
# Noise-free recovery, degrees and mm.
RECOVERY = 1e-7


def plus(T, d):
    """T (+) (phi, rho) of the tangent convention."""
    out = T.copy()
    out[:3, :3] = T[:3, :3] @ rotvec_to_matrix(d[:3])
    out[:3, 3] = T[:3, 3] + d[3:]
    return out


def solve_quietly(sim, **kwargs):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GaugeWarning)
        solve = hybridreg.solve_pn if "weighting" in kwargs else hybridreg.solve
        reg = solve(sim.A, sim.B, sim.C, fixed=sim.fixed, **kwargs)
    return reg, [str(w.message) for w in caught if issubclass(w.category, GaugeWarning)]


def min_norm_residual(reg, C):
    """R_X^T t_X + (R_Z R_C0)^T t_Z, zero under the minimum-norm rule."""
    mean_c = np.array(_testing.detect_gauges(C, C, C)[0][2])
    return reg.X[:3, :3].T @ reg.X[:3, 3] + (reg.Z[:3, :3] @ mean_c).T @ reg.Z[:3, 3]


@pytest.fixture(scope="module")
def general():
    return hybridreg.simulate(10, 10, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=21)


@pytest.fixture(scope="module")
def triglide():
    return hybridreg.simulate(
        10, 10, parallel="translational", noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=22
    )


# --- the Jacobian and its tangent space ---------------------------------------


def test_tangent_labels_order():
    assert TANGENT_LABELS[:6] == ("phi_X.x", "phi_X.y", "phi_X.z", "rho_X.x", "rho_X.y", "rho_X.z")
    assert TANGENT_LABELS[12] == "phi_Z.x" and len(TANGENT_LABELS) == 18


@pytest.mark.parametrize("weights", [(1.0, 1.0), (300.0, 0.7)])
def test_jacobian_matches_finite_differences_of_the_numpy_reference(general, weights):
    X, Y, Z = general.X, general.Y, general.Z
    r, J = _testing.linearize_hybrid(general.A, general.B, general.C, X, Y, Z, *weights)
    np.testing.assert_allclose(
        r,
        reference.pn_residuals(general.A, general.B, general.C, X, Y, Z, *weights).ravel(),
        atol=1e-10,
    )
    numeric = np.zeros_like(J)
    for k in range(18):
        d = np.zeros(18)
        d[k] = FD_STEP
        up = reference.pn_residuals(
            general.A,
            general.B,
            general.C,
            plus(X, d[:6]),
            plus(Y, d[6:12]),
            plus(Z, d[12:]),
            *weights,
        ).ravel()
        down = reference.pn_residuals(
            general.A,
            general.B,
            general.C,
            plus(X, -d[:6]),
            plus(Y, -d[6:12]),
            plus(Z, -d[12:]),
            *weights,
        ).ravel()
        numeric[:, k] = (up - down) / (2.0 * FD_STEP)
    assert np.abs(J - numeric).max() < FD_TOLERANCE * np.abs(J).max()


def test_ceres_solves_in_the_same_tangent_space(general):
    """PN's Ceres problem perturbs the quaternions as the analysis does, so its
    autodiff Jacobian is the analysis' Jacobian, column for column."""
    X, Y, Z = general.X, general.Y, general.Z
    _, J = _testing.linearize_hybrid(general.A, general.B, general.C, X, Y, Z, 300.0, 1.0)
    options = core_options(_core.PnOptions, w_rot=300.0, w_trans=1.0, jacobian="autodiff")
    _, J_ceres, _ = _testing.linearize_pn(general.A, general.B, general.C, X, Y, Z, options)
    assert np.abs(np.asarray(J_ceres) - J).max() < EXACT * np.abs(J_ceres).max()


def test_tangent_error_inverts_plus():
    rng = np.random.default_rng(3)
    T = hybridreg.simulate(seed=3).X
    for angle in (1e-9, 0.3, 3.0):
        d = np.r_[rng.normal(size=3), rng.normal(size=3)]
        d[:3] *= angle / np.linalg.norm(d[:3])
        np.testing.assert_allclose(tangent_error(plus(T, d), T), d, atol=1e-12)


# --- observability ------------------------------------------------------------


def test_general_data_determine_everything(general):
    reg = hybridreg.solve(general.A, general.B, general.C, fixed=general.fixed)
    obs = reg.observability
    assert obs.rank_deficiency == 0 and obs.unobservable == () and obs.gauge_rule is None
    s = obs.singular_values
    assert s.shape == (18,) and s[0] == pytest.approx(1.0) and np.all(np.diff(s) <= 0.0)
    assert s[-1] > 1e-3 and obs.condition_number == pytest.approx(1.0 / s[-1])
    assert obs.determined_condition_number == pytest.approx(obs.condition_number, rel=1e-6)
    assert "all 18 directions are determined" in obs.message
    assert np.isfinite(reg.rotation_std_deg).all() and np.isfinite(reg.translation_std).all()


def test_a_translating_stream_is_told_from_its_noise_by_its_locked_readings():
    # 0.5 deg per axis on every reading: a translating C's rotations spread beyond the
    # 1 deg rule, but no more than its locked readings scatter; a rotating C's spread far
    # beyond that.
    for parallel, translating in (("translational", True), ("general", False)):
        sim = hybridreg.simulate(
            10, 10, parallel=parallel, noise_deg=0.5, noise_mm=2.0, noise_on="ABC", seed=24
        )
        with_labels = _testing.detect_gauges(sim.A, sim.B, sim.C, list(sim.fixed))
        assert ("tool" in [kind for kind, _, _ in with_labels]) == translating
        by_spread = _testing.detect_gauges(sim.A, sim.B, sim.C)
        assert "tool" not in [kind for kind, _, _ in by_spread]
    # Locked readings that repeat exactly show no noise: the 1 deg rule alone.
    sim = hybridreg.simulate(
        10, 10, parallel="translational", noise_deg=0.5, noise_mm=2.0, noise_on="ABC", seed=24
    )
    C = sim.C.copy()
    C[sim.fixed == "C"] = C[0]
    assert "tool" not in [kind for kind, _, _ in _testing.detect_gauges(C, C, C, list(sim.fixed))]


def test_analyze_solution_with_the_labels_finds_the_gauge_the_solve_found():
    sim = hybridreg.simulate(
        10, 10, parallel="translational", noise_deg=0.5, noise_mm=2.0, noise_on="ABC", seed=3
    )
    reg, _ = solve_quietly(sim)
    kinds = [u.kind for u in reg.observability.unobservable]
    assert kinds == ["tool gauge"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        labelled = analyze_solution(sim.A, sim.B, sim.C, reg.X, reg.Y, reg.Z, fixed=sim.fixed)
        unlabelled = analyze_solution(sim.A, sim.B, sim.C, reg.X, reg.Y, reg.Z)
    assert [u.kind for u in labelled.observability.unobservable] == kinds
    assert unlabelled.observability.unobservable == ()  # C spreads beyond the 1 deg rule
    with pytest.raises(ValueError, match=r"fixed: expected 20 labels"):
        analyze_solution(sim.A, sim.B, sim.C, reg.X, reg.Y, reg.Z, fixed=sim.fixed[:5])


@pytest.mark.parametrize("noise", [0.0, 0.1])
def test_triglide_gauge_detected_and_fixed_by_min_norm(noise):
    sim = hybridreg.simulate(
        10,
        10,
        parallel="translational",
        noise_deg=noise,
        noise_mm=5 * noise,
        noise_on="ABC",
        seed=23,
    )
    reg, caught = solve_quietly(sim)
    keep, _ = solve_quietly(sim, gauge="keep")
    obs = reg.observability
    assert [(u.kind, u.dimension, u.fixed_by_rule) for u in obs.unobservable] == [
        ("tool gauge", 3, True)
    ]
    assert obs.rank_deficiency == 3 and obs.gauge_rule == "min_norm"
    assert len(caught) == 1
    assert "common shift in the tool frame" in caught[0] and "minimum-norm rule" in caught[0]
    assert "minimum-norm rule" in reg.message
    np.testing.assert_allclose(min_norm_residual(reg, sim.C), 0.0, atol=1e-9)
    # The shift moves t_X and t_Z only: everything the data determine is PN's.
    for got, want in ((reg.X, keep.X), (reg.Y, keep.Y), (reg.Z, keep.Z)):
        np.testing.assert_array_equal(got[:3, :3], want[:3, :3])
    np.testing.assert_array_equal(reg.Y, keep.Y)
    assert np.isfinite(reg.translation_std).all()
    # At PN auto's minimum the shift cannot lower its objective (the default ML
    # minimises another one).
    auto, _ = solve_quietly(sim, weighting="auto")
    assert auto.pn.gauge.objective >= auto.pn.gauge.objective_before * (1.0 - 1e-12)


def test_triglide_prior_recovers_the_truth_exactly():
    sim = hybridreg.simulate(10, 10, parallel="translational", seed=24)
    reg, caught = solve_quietly(sim, gauge=("t_Z", sim.Z[:3, 3]))
    assert "t_Z set to the given prior" in caught[0]
    assert reg.observability.gauge_rule == "prior_t_Z"
    for T, T0 in ((reg.X, sim.X), (reg.Y, sim.Y), (reg.Z, sim.Z)):
        assert rotation_error_deg(T, T0) < RECOVERY
        assert np.linalg.norm(T[:3, 3] - T0[:3, 3]) < RECOVERY
    # t_Z is the user's value: zero variance; t_X follows from it.
    assert np.all(reg.translation_std[2] == 0.0)
    assert np.all(reg.translation_std[0] > 0.0)


def test_triglide_prior_on_t_X():
    sim = hybridreg.simulate(10, 10, parallel="translational", noise_deg=0.1, noise_mm=0.5, seed=25)
    prior = sim.X[:3, 3] + [1.0, -2.0, 0.5]
    reg, _ = solve_quietly(sim, gauge=("t_X", prior))
    np.testing.assert_allclose(reg.X[:3, 3], prior, atol=1e-9)
    assert np.all(reg.translation_std[0] == 0.0) and np.all(reg.translation_std[2] > 0.0)


def test_triglide_keep_reports_infinite_error_bars(triglide):
    reg, caught = solve_quietly(triglide, gauge="keep")
    assert "not determined by the data" in caught[0]
    assert reg.observability.gauge_rule == "keep"
    assert not reg.observability.unobservable[0].fixed_by_rule
    assert np.isinf(reg.translation_std[0]).all() and np.isinf(reg.translation_std[2]).all()
    assert np.isfinite(reg.translation_std[1]).all()
    assert np.isfinite(reg.rotation_std_deg).all()


def test_unknown_gauge_argument_is_refused(triglide):
    for gauge, message in [
        (
            "minimum",
            "gauge must be 'min_norm', 'keep', ('t_X', [x, y, z]) or ('t_Z', "
            "[x, y, z]), got 'minimum'",
        ),
        (("t_Y", [0, 0, 0]), "gauge must be 'min_norm'"),
        (("t_Z", [0, 0]), "gauge prior t_Z must be 3 finite numbers"),
        (("t_Z", [0, np.nan, 0]), "gauge prior t_Z must be 3 finite numbers"),
    ]:
        with pytest.raises(ValueError, match=re.escape(message)):
            hybridreg.solve(triglide.A, triglide.B, triglide.C, gauge=gauge)


def test_gauge_is_ignored_when_c_rotates(general):
    a = hybridreg.solve(general.A, general.B, general.C, fixed=general.fixed)
    b = hybridreg.solve(general.A, general.B, general.C, fixed=general.fixed, gauge="keep")
    np.testing.assert_array_equal(a.X, b.X)
    assert a.ml.gauge is None


def test_serial_robot_that_only_translates_has_a_base_gauge():
    """A Cartesian serial robot: t_Y and t_Z only up to a common shift."""
    sim = hybridreg.simulate(10, 10, seed=26)
    B = sim.B.copy()
    B[:, :3, :3] = sim.B[0, :3, :3]
    A = sim.Y @ B @ sim.Z @ sim.C @ np.linalg.inv(sim.X)
    with pytest.warns(GaugeWarning, match="t_Y and t_Z shift together"):
        reg = hybridreg.solve(A, B, sim.C, init=(sim.X, sim.Y, sim.Z))
    assert [u.kind for u in reg.observability.unobservable] == ["base gauge"]
    assert np.isinf(reg.translation_std[1:]).all() and np.isfinite(reg.translation_std[0]).all()


def test_single_axis_serial_rotation_named_in_words():
    """B turning about one axis only (and C varied): the classic hand-eye
    degeneracy, a translation along that axis, found by the singular values."""
    sim = hybridreg.simulate(10, 10, seed=27)
    rng = np.random.default_rng(0)
    axis = np.array([0.0, 0.6, 0.8])
    B = sim.B.copy()
    for k in range(20):
        B[k, :3, :3] = sim.B[0, :3, :3] @ rotvec_to_matrix(axis * rng.uniform(-1.0, 1.0))
    C = np.concatenate([sim.C[10:], sim.C[10:]])
    A = sim.Y @ B @ sim.Z @ C @ np.linalg.inv(sim.X)
    analysis = analyze_solution(A, B, C, sim.X, sim.Y, sim.Z, weights=(1.0, 1.0))
    (sub,) = analysis.observability.unobservable
    assert sub.kind == "numerical" and sub.dimension == 1
    assert sub.singular_values[0] < UNOBSERVABLE_TOLERANCE
    assert "translation of Z along (" in sub.description and "flange frame" in sub.description
    # The direction is t_Z along the joint axis (flange frame, = axis here
    # because B's axis is expressed at the flange).
    direction = sub.directions[:, 0] / analysis.observability.column_scale
    t_z = direction[15:18] / np.linalg.norm(direction[15:18])
    assert abs(abs(t_z @ axis) - 1.0) < 1e-9
    assert np.isinf(analysis.translation_std[2]).any()


def test_repeated_single_measurement_leaves_most_undetermined():
    sim = hybridreg.simulate(10, 10, seed=28)
    i = [0, 0, 0]
    analysis = analyze_solution(
        sim.A[i], sim.B[i], sim.C[i], sim.X, sim.Y, sim.Z, weights=(1.0, 1.0)
    )
    obs = analysis.observability
    # 12 residual rows of rank 6 fit 18 unknowns: 12 directions are free.
    assert obs.rank_deficiency == 12
    assert {u.kind for u in obs.unobservable} >= {"tool gauge", "base gauge", "tracker gauge"}
    assert np.isinf(analysis.rotation_std_deg).all()


def test_analyze_solution_at_a_dk_answer(general):
    dk = hybridreg.solve_dk(general.A, general.B, general.C, fixed=general.fixed)
    pn = hybridreg.solve_pn(general.A, general.B, general.C, init=dk, weighting="auto")
    at_dk = analyze_solution(general.A, general.B, general.C, dk.X, dk.Y, dk.Z)
    at_pn = analyze_solution(general.A, general.B, general.C, pn.X, pn.Y, pn.Z)
    # At PN's minimum, auto weights reproduce solve_pn's error bars.
    np.testing.assert_allclose(
        at_pn.covariance, pn.covariance, rtol=5e-3, atol=1e-3 * np.abs(pn.covariance).max()
    )
    assert at_pn.weights == pytest.approx(pn.weights, rel=5e-3)
    # D-K is not the minimum: larger residuals, larger sigmas.
    assert at_dk.sigma_trans > at_pn.sigma_trans
    assert at_dk.observability.rank_deficiency == 0


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(weights="equal"), "weights must be 'auto' or a pair (w_rot, w_trans)"),
        (dict(weights=(1.0, -1.0)), "weights must be 'auto' or a pair (w_rot, w_trans)"),
        (dict(loss="l1"), "loss must be None or one of 'huber', 'cauchy', 'soft_l1', got 'l1'"),
        (dict(loss_scale=2.0), "loss_scale=2.0 given but loss is None"),
        (dict(loss="huber", loss_scale=0.0), "loss_scale must be a positive finite number"),
        (dict(gauge="none"), "gauge must be 'min_norm', 'keep'"),
    ],
)
def test_analyze_solution_argument_errors(general, kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        analyze_solution(general.A, general.B, general.C, general.X, general.Y, general.Z, **kwargs)


def test_analyze_solution_data_errors(general):
    g = general
    with pytest.raises(ValueError, match=re.escape("expected X to have shape (4, 4), got (3, 3)")):
        analyze_solution(g.A, g.B, g.C, np.eye(3), g.Y, g.Z)
    reflected = g.Y.copy()
    reflected[:3, 0] *= -1.0
    with pytest.raises(ValueError, match=re.escape("Y[0]: rotation block has det -1")):
        analyze_solution(g.A, g.B, g.C, g.X, reflected, g.Z)
    with pytest.raises(ValueError, match="A, B and C must have the same number of measurements"):
        analyze_solution(g.A, g.B[:5], g.C, g.X, g.Y, g.Z)
    with pytest.raises(ValueError, match=re.escape("C[3]: entries must be finite")):
        C = g.C.copy()
        C[3, 0, 3] = np.inf
        analyze_solution(g.A, g.B, C, g.X, g.Y, g.Z)


def test_core_backstop_errors(general):
    g = general
    options = _core.AnalysisOptions()
    with pytest.raises(ValueError, match="w_rot and w_trans must be positive and finite"):
        _testing.analyze_solution(
            g.A, g.B, g.C, g.X, g.Y, g.Z, core_options(_core.AnalysisOptions, w_rot=0.0)
        )
    with pytest.raises(ValueError, match=re.escape("X[0]: last row must be 0 0 0 1")):
        _testing.fix_tool_gauge(g.A, g.B, g.C, 2.0 * g.X, g.Y, g.Z, options)
    with pytest.raises(ValueError, match="at least one measurement"):
        _testing.analyze_solution(g.A[:0], g.B[:0], g.C[:0], g.X, g.Y, g.Z, options)


# --- motion diversity before solving -------------------------------------------


def _with_serial_motion(sim, rotvecs):
    """Data whose 'C' group moves B by the given rotation vectors (noise-free)."""
    B = sim.B.copy()
    c = np.flatnonzero(sim.fixed == "C")
    for k, i in enumerate(c):
        B[i, :3, :3] = B[c[0], :3, :3] @ rotvec_to_matrix(rotvecs[k])
    A = sim.Y @ B @ sim.Z @ sim.C @ np.linalg.inv(sim.X)
    return A, B


def test_group_diversity_is_reported(general):
    reg = hybridreg.solve_dk(general.A, general.B, general.C, fixed=general.fixed)
    motion = reg.dk.motion
    for kind in ("C", "B"):
        m = motion[kind]
        assert isinstance(m, GroupDiversity) and m.assessment == "ok" and m.notes == ()
        assert m.max_rotation_deg > WEAK_ROTATION_DEG and m.axis_spread_deg > WEAK_AXIS_SPREAD_DEG
        e1, e2, e3 = m.translation_extent
        assert e1 >= e2 >= e3 >= 0.0
    # The serial robot's flange moves ~+-300 mm, the platform ~+-40 mm.
    assert motion["C"].translation_extent[2] > 100.0
    assert 10.0 < motion["B"].translation_extent[0] < 40.0


def test_small_rotations_are_weak():
    sim = hybridreg.simulate(10, 10, seed=29)
    rng = np.random.default_rng(1)
    A, B = _with_serial_motion(sim, rng.normal(size=(10, 3)) * np.deg2rad(0.8))
    with pytest.warns(
        HybridregWarning,
        match=r"group 'C' \(measurements 0-9\): weak motion "
        r"\(largest relative rotation",
    ):
        reg = hybridreg.solve_dk(A, B, sim.C, fixed=sim.fixed)
    assert reg.dk.motion["C"].assessment == "weak"


def test_nearly_one_axis_is_weak():
    """One joint turning, with a little wobble: the axes of the small relative
    rotations are noisy (wide axis spread), the principal extents are not."""
    sim = hybridreg.simulate(10, 10, seed=30)
    rng = np.random.default_rng(2)
    axis = np.array([0.0, 0.6, 0.8])
    wobble = rng.normal(size=(10, 3)) * np.deg2rad(0.3)
    rotvecs = np.outer(rng.uniform(-0.6, 0.6, size=10), axis) + wobble
    A, B = _with_serial_motion(sim, rotvecs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        motions = hybridreg.solve_dk(A, B, sim.C, fixed=sim.fixed).dk.motion
    assert motions["C"].axis_spread_deg > WEAK_AXIS_SPREAD_DEG
    e1, e2, _ = motions["C"].rotation_extent_deg
    assert e2 < WEAK_SECOND_AXIS_FRACTION * e1
    assert any("rotation mostly about one axis" in str(w.message) for w in caught)


def test_translations_on_a_line_are_refused():
    """Triglide group moving along one line: the rotation about it is free."""
    sim = hybridreg.simulate(10, 10, parallel="translational", seed=31)
    C = sim.C.copy()
    b = np.flatnonzero(sim.fixed == "B")
    direction = np.array([0.6, 0.0, 0.8])
    C[b, :3, 3] = C[b[0], :3, 3] + np.outer(np.linspace(-30.0, 30.0, b.size), direction)
    A = sim.Y @ sim.B @ sim.Z @ C @ np.linalg.inv(sim.X)
    message = (
        r"group 'B' \(measurements 10-19\): C only translates, and along one line "
        r"\(principal extents"
    )
    with pytest.raises(ValueError, match=message):
        hybridreg.solve_dk(A, sim.B, C, fixed=sim.fixed)
    # Spread sideways in a plane it passes the motion check with a warning that it
    # is weak; Li's reliability test refuses its linear solve, and the rotation comes
    # from the translations (both streams of the group only translate).
    side = np.cross(direction, [0.0, 1.0, 0.0])
    C[b, :3, 3] += np.outer(np.tile([-1.0, 1.0], b.size // 2), side) * 30.0 * 0.05
    A = sim.Y @ sim.B @ sim.Z @ C @ np.linalg.inv(sim.X)
    assert 0.05 > MIN_PLANE_FRACTION
    with pytest.warns(GaugeWarning, match="rotations from the translations"):
        with pytest.warns(
            HybridregWarning,
            match=r"group 'B' \(measurements 10-19\): weak motion "
            r"\(translations nearly in a plane or on a line",
        ):
            reg = hybridreg.solve_dk(A, sim.B, C, fixed=sim.fixed)
    assert reg.dk.groups["B"].method == "translations"
    assert pose_errors(reg.Y, sim.Y)[0] < 1e-6


def test_group_that_does_not_move_is_refused():
    sim = hybridreg.simulate(10, 10, seed=32)
    B = sim.B.copy()
    c = np.flatnonzero(sim.fixed == "C")
    B[c] = B[c[0]]
    with pytest.raises(
        ValueError,
        match=r"group 'C' \(measurements 0-9\): B neither rotates "
        r"\(largest relative rotation 0 deg\) nor translates",
    ):
        hybridreg.solve_dk(
            sim.Y @ B @ sim.Z @ sim.C @ np.linalg.inv(sim.X), B, sim.C, fixed=sim.fixed
        )
