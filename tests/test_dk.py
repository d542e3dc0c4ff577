"""D-K and AX=YB: ground-truth recovery, C++/NumPy parity, OpenCV parity, fallbacks."""

from __future__ import annotations

import dataclasses
import warnings

import hybridreg
import numpy as np
import pytest
import reference
from conftest import pose_errors, remove_tool_gauge

EXACT_DEG = 1e-8
EXACT_MM = 1e-8
PARITY = 1e-9
SEEDS = range(12)
# (n_parallel_locked, n_serial_locked, n_tracker_locked): the three lock pairings.
PAIRINGS = {"C+B": (10, 10, 0), "A+C": (10, 0, 10), "A+B": (0, 10, 10), "A+B+C": (8, 8, 8)}


def simulate(pairing, parallel="general", **kwargs):
    n_c, n_b, n_a = PAIRINGS[pairing]
    return hybridreg.simulate(n_c, n_b, n_a, parallel=parallel, **kwargs)


def assert_recovers(reg, sim, gauge=False):
    X, Z = remove_tool_gauge(reg.X, reg.Z, sim.X) if gauge else (reg.X, reg.Z)
    for name, got, true in (("X", X, sim.X), ("Y", reg.Y, sim.Y), ("Z", Z, sim.Z)):
        deg, mm = pose_errors(got, true)
        assert deg < EXACT_DEG and mm < EXACT_MM, f"{name}: {deg:.3g} deg, {mm:.3g} mm"


@pytest.mark.parametrize("pairing", PAIRINGS)
@pytest.mark.parametrize("seed", SEEDS)
def test_noise_free_recovery_general(pairing, seed):
    sim = simulate(pairing, seed=seed)
    reg = hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed)
    assert_recovers(reg, sim)
    assert reg.rotation_residuals.max() < 1e-9 and reg.translation_residuals.max() < 1e-8


@pytest.mark.parametrize("pairing", ["C+B", "A+C"])
@pytest.mark.parametrize("seed", SEEDS)
def test_noise_free_recovery_translational_up_to_gauge(pairing, seed):
    sim = simulate(pairing, parallel="translational", seed=seed)
    with pytest.warns(hybridreg.GaugeWarning, match="not determined"):
        reg = hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed)
    assert_recovers(reg, sim, gauge=True)
    assert reg.translation_residuals.max() < 1e-8


@pytest.mark.parametrize("method", ["auto", "li", "shah"])
@pytest.mark.parametrize("seed", range(4))
def test_every_method_recovers_noise_free_data(method, seed):
    sim = simulate("C+B", seed=seed)
    reg = hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed, method=method)
    assert_recovers(reg, sim)


@pytest.mark.parametrize("translation", ["resolve", "paper"])
@pytest.mark.parametrize("method", ["auto", "li", "shah"])
@pytest.mark.parametrize("pairing", PAIRINGS)
@pytest.mark.parametrize("seed", range(3))
def test_cpp_matches_numpy_reference_on_noisy_data(seed, pairing, method, translation):
    sim = simulate(pairing, seed=seed, noise_deg=0.1, noise_mm=0.5, noise_on="ABC")
    reg = hybridreg.solve_dk(
        sim.A, sim.B, sim.C, fixed=sim.fixed, method=method, translation=translation
    )
    X, Y, Z, info = reference.solve_dk(sim.A, sim.B, sim.C, sim.fixed, method, translation)
    assert reg.dk.choice == info["choice"]
    for got, want in ((reg.X, X), (reg.Y, Y), (reg.Z, Z)):
        deg, mm = pose_errors(got, want)
        assert deg < PARITY and mm < PARITY
    for kind, sub in info["subproblems"].items():
        ours = reg.dk.groups[kind]
        assert ours.method == sub.method
        assert ours.rank_deficiency == sub.rank_deficiency
        np.testing.assert_allclose(ours.li_singular_values, sub.li_singular_values, atol=1e-9)
        assert ours.shah_gap == pytest.approx(sub.shah_gap, abs=1e-12)
    assert reg.dk.selection_cost == pytest.approx(info["cost"], rel=1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_cpp_matches_numpy_reference_translational(seed):
    sim = simulate(
        "C+B", parallel="translational", seed=seed, noise_deg=0.1, noise_mm=0.5, noise_on="ABC"
    )
    with pytest.warns(hybridreg.GaugeWarning):
        reg = hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed)
    X, Y, Z, info = reference.solve_dk(sim.A, sim.B, sim.C, sim.fixed)
    assert info["subproblems"]["B"].rank_deficiency == 3
    for got, want in ((reg.X, X), (reg.Y, Y), (reg.Z, Z)):
        deg, mm = pose_errors(got, want)
        assert deg < PARITY and mm < PARITY


def test_residuals_match_their_definition():
    sim = simulate("C+B", seed=0, noise_deg=0.1, noise_mm=0.5)
    reg = hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed)
    E = sim.A @ reg.X - reg.Y @ sim.B @ reg.Z @ sim.C
    np.testing.assert_allclose(
        reg.rotation_residuals, np.linalg.norm(E[:, :3, :3], axis=(1, 2)), rtol=1e-12
    )
    np.testing.assert_allclose(
        reg.translation_residuals, np.linalg.norm(E[:, :3, 3], axis=1), rtol=1e-12
    )
    assert reg.cost == pytest.approx(np.sum(E[:, :3, :] ** 2), rel=1e-12)
    # ||dR||_F = 2 sqrt(2) sin(theta / 2) for a rotation misfit of angle theta.
    theta = np.radians(reg.rotation_residuals_deg)
    np.testing.assert_allclose(
        reg.rotation_residuals, 2 * np.sqrt(2) * np.sin(theta / 2), rtol=1e-6
    )


def test_results_are_read_only_and_outlive_the_solve():
    # The core hands out views into its result: none may be writeable, and
    # they must stay valid after the call (the views keep the result alive).
    sim = simulate("C+B", seed=0, noise_deg=0.1, noise_mm=0.5)
    reg = hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed)
    arrays = {
        "X": reg.X,
        "Y": reg.Y,
        "Z": reg.Z,
        "rotation_residuals": reg.rotation_residuals,
        "rotation_residuals_deg": reg.rotation_residuals_deg,
        "translation_residuals": reg.translation_residuals,
    }
    for group, solution in reg.dk.groups.items():
        arrays.update({f"{group}.X": solution.X, f"{group}.Y": solution.Y})
        arrays[f"{group}.li_singular_values"] = solution.li_singular_values
    for name, array in arrays.items():
        assert not array.flags.writeable, name
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 0.0
    X = reg.X.copy()
    del reg
    for _ in range(3):  # reuse the freed memory, if the views did not hold it
        hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed)
    np.testing.assert_array_equal(arrays["X"], X)
    assert np.linalg.det(arrays["X"][:3, :3]) == pytest.approx(1.0)


def test_result_objects_hold_exactly_their_fields():
    # The D-K results are built from the core's field dicts without their __init__
    # (hybridreg._values.build): no field may be missing or extra.
    sim = simulate("A+B+C", seed=0, noise_deg=0.1, noise_mm=0.5)
    reg = hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed)
    objects = [reg, reg.dk, *reg.dk.groups.values(), *reg.dk.motion.values()]
    assert len(objects) == 8
    for obj in objects:
        names = {f.name for f in dataclasses.fields(obj)}
        assert set(vars(obj)) == names, type(obj).__name__


@pytest.mark.parametrize("sizes", [None, (200, 200, 200)])
def test_detected_groups_match_the_simulation(sizes):
    """Small and large (from 256 readings the core finds candidates on a grid) data sets."""
    if sizes is None:
        sim = simulate("A+B+C", seed=4, noise_deg=0.05, noise_mm=0.2, noise_on="ABC")
    else:
        sim = hybridreg.simulate(*sizes, seed=4, noise_deg=0.05, noise_mm=0.2, noise_on="ABC")
    reg = hybridreg.solve_dk(sim.A, sim.B, sim.C)
    assert list(reg.fixed) == list(sim.fixed)


def test_resolved_translations_beat_the_paper_variant():
    """The default re-solves Li's translations; on noisy data that is more accurate."""
    errors = {"resolve": [], "paper": []}
    for seed in range(30):
        sim = simulate("C+B", seed=seed, noise_deg=0.1, noise_mm=0.5, noise_on="ABC")
        for mode in errors:
            reg = hybridreg.solve_dk(
                sim.A, sim.B, sim.C, fixed=sim.fixed, method="li", translation=mode
            )
            errors[mode].append(
                sum(
                    pose_errors(r, t)[1]
                    for r, t in ((reg.X, sim.X), (reg.Y, sim.Y), (reg.Z, sim.Z))
                )
            )
    assert np.median(errors["resolve"]) < np.median(errors["paper"])


# --- AX = YB ----------------------------------------------------------------


def ax_yb_data(seed, noise_mm=0.0, noise_deg=0.0):
    """The 'C' group of a simulation: A X_t = Y B."""
    sim = simulate("C+B", seed=seed, noise_deg=noise_deg, noise_mm=noise_mm)
    c = sim.fixed == "C"
    Xt = sim.X @ np.linalg.inv(sim.C[c][0]) @ np.linalg.inv(sim.Z)
    return sim.A[c], sim.B[c], Xt, sim.Y


@pytest.mark.parametrize("method", ["li", "shah", "auto"])
@pytest.mark.parametrize("seed", range(5))
def test_ax_yb_recovers_noise_free(method, seed):
    A, B, X, Y = ax_yb_data(seed)
    sol = hybridreg.solve_ax_yb(A, B, method=method)
    for got, want in ((sol.X, X), (sol.Y, Y)):
        deg, mm = pose_errors(got, want)
        assert deg < EXACT_DEG and mm < EXACT_MM
    np.testing.assert_allclose(sol.li_singular_values, 1.0, atol=1e-9)


@pytest.mark.parametrize("method", ["li", "shah"])
@pytest.mark.parametrize("seed", range(3))
def test_ax_yb_matches_opencv(method, seed):
    """cv2.calibrateRobotWorldHandEye solves cTw wTb = cTg gTb, i.e. A X = Y B with
    A = world->cam (R_world2cam), B = base->gripper (R_base2gripper),
    X = base->world (returned first) and Y = gripper->cam (returned second)."""
    cv2 = pytest.importorskip("cv2")
    A, B, X, Y = ax_yb_data(seed)
    flag = {"li": cv2.CALIB_ROBOT_WORLD_HAND_EYE_LI, "shah": cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH}
    R_x, t_x, R_y, t_y = cv2.calibrateRobotWorldHandEye(
        list(A[:, :3, :3]),
        list(A[:, :3, 3:]),
        list(B[:, :3, :3]),
        list(B[:, :3, 3:]),
        method=flag[method],
    )
    sol = hybridreg.solve_ax_yb(A, B, method=method)
    cv_X, cv_Y = np.eye(4), np.eye(4)
    cv_X[:3, :3], cv_X[:3, 3] = R_x, t_x.ravel()
    cv_Y[:3, :3], cv_Y[:3, 3] = R_y, t_y.ravel()
    for ours, theirs, true in ((sol.X, cv_X, X), (sol.Y, cv_Y, Y)):
        deg, mm = pose_errors(theirs, true)  # the mapping itself is right
        assert deg < 1e-6 and mm < 1e-6
        deg, mm = pose_errors(ours, theirs)
        assert deg < 1e-6 and mm < 1e-6


def test_ax_yb_matches_reference_on_noisy_data():
    A, B, _, _ = ax_yb_data(7, noise_mm=0.5, noise_deg=0.1)
    for method in ("li", "shah", "auto"):
        ours = hybridreg.solve_ax_yb(A, B, method=method)
        ref = reference.solve_ax_yb(A, B, method)
        assert ours.method == ref.method
        for got, want in ((ours.X, ref.X), (ours.Y, ref.Y)):
            deg, mm = pose_errors(got, want)
            assert deg < PARITY and mm < PARITY


def test_ax_yb_falls_back_to_li_without_rotation():
    """A purely translating second stream: Shah's Kronecker sum has no gap."""
    sim = simulate("C+B", parallel="translational", seed=2)
    b = sim.fixed == "B"
    with pytest.warns(hybridreg.GaugeWarning, match="not determined"):
        sol = hybridreg.solve_ax_yb(sim.A[b], sim.C[b])
    assert sol.method == "li" and not sol.shah_reliable and sol.shah_gap < 1e-8
    assert sol.rank_deficiency == 3
    assert pose_errors(sol.X, sim.X)[0] < EXACT_DEG  # rotation comes from translations


def test_ax_yb_falls_back_to_shah_when_li_blocks_are_not_rotations():
    """Grossly inconsistent translations distort Li's joint solve, not Shah's rotation."""
    A, B, X, Y = ax_yb_data(3)
    rng = np.random.default_rng(0)
    A = A.copy()
    A[:, :3, 3] += rng.normal(scale=1000.0, size=(A.shape[0], 3))
    sol = hybridreg.solve_ax_yb(A, B)
    assert sol.method == "shah"
    assert pose_errors(sol.X, X)[0] < EXACT_DEG and pose_errors(sol.Y, Y)[0] < EXACT_DEG
    # The paper's rows (method="li": translations in the input unit) fail the reliability
    # test; "auto" takes Li's rows in units of L, where it is less distorted.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert not hybridreg.solve_ax_yb(A, B, method="li").li_reliable


def test_forced_unreliable_method_warns():
    sim = simulate("C+B", parallel="translational", seed=2)
    b = sim.fixed == "B"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sol = hybridreg.solve_ax_yb(sim.A[b], sim.C[b], method="shah")
    assert sol.method == "shah" and not sol.shah_reliable
    assert any(
        "reliability test failed" in str(w.message) or "not determined" in str(w.message)
        for w in caught
    )
