"""The result types: values that compare, print short, and hold each solver's record in typed
fields whose contents are what their names say."""

from __future__ import annotations

import copy
import dataclasses
import warnings

import hybridreg
import numpy as np
import pytest

MAX_REPR = 600
# What a solve's per-method record must agree with, to round-off.
TIGHT = 1e-9


@pytest.fixture(scope="module")
def triglide():
    """A purely translational parallel manipulator, noise on A only: C's rotations are
    exact, so the tool gauge's mean rotation is C's."""
    return hybridreg.simulate(
        10, 10, parallel="translational", noise_deg=0.1, noise_mm=0.5, noise_on="A", seed=3
    )


def quiet(solve, sim, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return solve(sim.A, sim.B, sim.C, fixed=sim.fixed, **kwargs)


def results(sim):
    return {
        "ml": quiet(hybridreg.solve, sim),
        "pn": quiet(hybridreg.solve_pn, sim, weighting="auto"),
        "pn multistart": quiet(hybridreg.solve_pn, sim, init="multistart"),
        "dk": quiet(hybridreg.solve_dk, sim),
    }


@pytest.mark.parametrize("name", ["ml", "pn", "pn multistart", "dk"])
def test_a_result_equals_its_deep_copy_and_differs_when_a_value_does(triglide, name):
    reg = results(triglide)[name]
    assert reg == copy.deepcopy(reg)
    moved = reg.X.copy()
    moved[0, 3] += 1e-9
    assert reg != dataclasses.replace(reg, X=moved)
    assert reg != dataclasses.replace(reg, fixed=np.full(len(reg.fixed), ""))
    # A change deep inside the per-method record counts too.
    if reg.dk is not None:
        group = reg.dk.groups["C"]
        changed = dataclasses.replace(group, shah_gap=group.shah_gap + 1.0)
        info = dataclasses.replace(reg.dk, groups={**reg.dk.groups, "C": changed})
        assert reg != dataclasses.replace(reg, dk=info)
    else:
        start = dataclasses.replace(reg.fit.start, time_s=reg.fit.start.time_s + 1.0)
        fit = dataclasses.replace(reg.fit, start=start)
        assert reg != dataclasses.replace(reg, **{reg.method: fit})


def test_a_result_is_not_hashable_and_its_arrays_are_read_only(triglide):
    reg = results(triglide)["ml"]
    with pytest.raises(TypeError, match="unhashable"):
        hash(reg)
    for array in (reg.X, reg.fixed, reg.covariance, reg.ml.group_poses, reg.ml.screen.statistic):
        assert not array.flags.writeable


@pytest.mark.parametrize("n", [10, 300])
def test_repr_is_short_and_names_the_method_the_verdict_and_the_cost(n):
    sim = hybridreg.simulate(n, n, noise_deg=0.1, noise_mm=0.5, noise_on="ABC", seed=1)
    for reg in results(sim).values():
        text = repr(reg)
        assert len(text) <= MAX_REPR
        assert f"method={reg.method!r}" in text and f"verdict: {reg.verdict}" in text
        assert f"cost={reg.cost:.6g}" in text and f"n={2 * n}" in text
        # X's translation as printed.
        assert f"[{reg.X[0, 3]:.6g}, " in text


def test_each_method_fills_its_own_record_only(triglide):
    got = results(triglide)
    assert [r.method for r in got.values()] == ["ml", "pn", "pn", "dk"]
    for reg in got.values():
        records = {m: getattr(reg, m) for m in ("dk", "pn", "ml")}
        assert [m for m, r in records.items() if r is not None] == [reg.method]
        assert reg.fit is (reg.pn if reg.method == "pn" else reg.ml)
        assert list(reg.fixed) == list(triglide.fixed)


def test_dk_record_groups_and_motion(triglide):
    reg = results(triglide)["dk"]
    info = reg.dk
    assert set(info.groups) == set(info.motion) == {"C", "B"}
    for kind, motion in info.motion.items():
        assert motion.kind == kind
        assert motion.indices == tuple(int(i) for i in np.flatnonzero(reg.fixed == kind))
    # The paper's pairing: Y from the 'C' group, and the choice names the groups.
    assert info.choice.startswith("CB")
    np.testing.assert_array_equal(info.groups["C"].Y, reg.Y)


def test_fit_record_start_timings_and_residual_noise(triglide):
    got = results(triglide)
    dk = got["dk"]
    for name in ("ml", "pn"):
        reg = got[name]
        fit = reg.fit
        assert fit.start.kind == "dk" and fit.start.reason == "" and fit.start.multistart is None
        np.testing.assert_array_equal(fit.start.dk.X, dk.X)
        assert fit.start.dk.dk.choice == dk.dk.choice
        assert reg.initial_cost == pytest.approx(fit.start.dk.cost, rel=TIGHT)
        # The parts of the pipeline's time are within it.
        assert 0.0 < fit.start.time_s < fit.core_time_s
        assert 0.0 < fit.analysis_time_s < fit.core_time_s
        # The error bars linearise the residual with the solve's weights.
        assert fit.residual_noise.weights == reg.weights
    ms = got["pn multistart"].pn.start
    assert ms.kind == "multistart" and ms.dk is None and ms.dk_warnings == ()
    assert ms.multistart.seed == 0 and ms.multistart.objectives.shape == (ms.multistart.starts,)
    assert ms.multistart.agreeing <= ms.multistart.starts


def test_pn_record_sigmas_are_the_rotation_and_translation_ones(triglide):
    reg = results(triglide)["pn"]
    pn = reg.pn
    # Auto weighting: w = 1 / sigma at the fixed point; standardised rotation residuals
    # are the Frobenius residuals over sigma_rot.
    assert reg.weights == pytest.approx((1.0 / pn.sigma_rot, 1.0 / pn.sigma_trans), rel=2e-3)
    np.testing.assert_allclose(
        pn.standardized_rotation, reg.rotation_residuals / pn.sigma_rot, rtol=TIGHT
    )
    np.testing.assert_allclose(
        np.hypot(pn.standardized_rotation, pn.standardized_translation),
        reg.standardized_residuals,
        rtol=TIGHT,
    )
    assert pn.weighting == "auto" and pn.loss is None and pn.loss_scale_weighted == 0.0
    assert pn.objective < pn.initial_objective


def test_gauge_fix_record_is_the_shift_applied(triglide):
    reg = quiet(hybridreg.solve_pn, triglide, weighting="auto")
    keep = quiet(hybridreg.solve_pn, triglide, weighting="auto", gauge="keep")
    fix = reg.pn.gauge
    assert keep.pn.gauge is None and fix.rule == "min_norm" and fix.prior is None
    # X Trans(s): t_X moves by R_X s; R_C0 is C's (exact) rotation.
    np.testing.assert_allclose(reg.X[:3, 3] - keep.X[:3, 3], keep.X[:3, :3] @ fix.shift, atol=1e-9)
    np.testing.assert_allclose(fix.mean_rotation_c, triglide.C[0][:3, :3], atol=1e-12)
    prior = quiet(hybridreg.solve_pn, triglide, weighting="auto", gauge=("t_Z", [1.0, 2.0, 3.0]))
    assert prior.pn.gauge.rule == "prior_t_Z"
    np.testing.assert_allclose(prior.pn.gauge.prior, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(prior.Z[:3, 3], [1.0, 2.0, 3.0], atol=1e-9)


def test_ml_record_noise_screen_and_group_poses(triglide):
    # Given noise, different per stream and per part: each lands in its own field.
    noise = {"A": (0.1, 0.5), "B": (0.2, 0.3), "C": (0.05, 0.8)}
    reg = quiet(hybridreg.solve, triglide, noise=noise)
    ml = reg.ml
    assert ml.noise_model == "absolute" and ml.noise_argument() == noise
    for stream, (deg, length) in noise.items():
        assert (ml.noise[stream].rotation_deg, ml.noise[stream].translation) == (deg, length)
    np.testing.assert_allclose(
        reg.standardized_residuals, np.sqrt(np.maximum(ml.screen.statistic, 0.0)), rtol=TIGHT
    )
    assert ml.screen.dof.shape == (20,) and (ml.screen.dof > 0).all()
    # The group poses are the locked readings, within the noise given for them: C0 of
    # the 'C' group, B0 of the 'B' group (B and C carry no noise here).
    assert ml.group_labels == "CB"
    for pose, reading in ((ml.group_poses[0], triglide.C[0]), (ml.group_poses[1], triglide.B[10])):
        np.testing.assert_allclose(pose[:3, :3], reading[:3, :3], atol=1e-2)
        np.testing.assert_allclose(pose[:3, 3], reading[:3, 3], atol=1.0)
