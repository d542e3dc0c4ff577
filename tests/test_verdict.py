"""The verdict: model-free consistency checks, the diagnosis of faulty streams, findings."""

from __future__ import annotations

import re
import warnings

import hybridreg
import numpy as np
import pytest
from conftest import pose_errors
from hybridreg import _core
from hybridreg.cli.args import EXIT_STRICT
from hybridreg.diagnosis import correct, diagnose, invert, reorder_quaternions, scale_lengths
from hybridreg.verdict import CautionWarning, UnusableWarning
from scipy.spatial.transform import Rotation

NOISES = [
    dict(noise_deg=0.05, noise_mm=0.2),
    dict(noise_deg=0.3, noise_mm=1.0, noise_on="ABC"),
    dict(noise_percent=1.0),
]
TRUTH_DEG, TRUTH_MM = 0.5, 3.0


def _quiet(solve, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return solve(*args, **kwargs)


# --- the checks against an independent NumPy computation -------------------------------


def _angle(R):
    return np.arccos(np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0))


def _reference_invariants(P, Q):
    """Median relative angle (deg) and invariant noise (deg) over pairs (i, i + k), k <= 3."""
    n = len(P)
    unit = 1
    angles, squares = [], []
    for k in range(1, min(3, n // 2) + 1):
        shift = k * unit
        for i in range(n):
            if 2 * shift == n and i >= shift:
                continue
            j = (i + shift) % n
            tp = _angle(P[j][:3, :3].T @ P[i][:3, :3])
            tq = _angle(Q[j][:3, :3].T @ Q[i][:3, :3])
            angles.append((tp + tq) / 2)
            squares.append((tp - tq) ** 2)
    median_chi2_1 = 0.454936423119573
    return (
        np.degrees(np.median(angles)),
        np.degrees(np.sqrt(np.median(squares) / (2 * median_chi2_1))),
    )


@pytest.mark.parametrize("seed", [1, 2])
def test_the_invariants_match_a_numpy_computation(seed):
    sim = hybridreg.simulate(9, 24, seed=seed, noise_deg=0.2, noise_mm=0.5, noise_on="ABC")
    groups, _ = _core.check_consistency(sim.A, sim.B, sim.C, list(sim.fixed))
    streams = {"C": (sim.A, sim.B), "B": (sim.A, sim.C)}
    assert [g.group for g in groups] == ["C", "B"]
    for g in groups:
        idx = np.flatnonzero(sim.fixed == g.group)
        P, Q = (T[idx] for T in streams[g.group])
        motion, noise = _reference_invariants(P, Q)
        assert g.motion_deg == pytest.approx(motion, rel=1e-9)
        assert g.invariant_noise_deg == pytest.approx(noise, rel=1e-9)
        assert g.size == len(idx)


def test_the_angles_of_conjugate_motions_agree_exactly_without_noise():
    sim = hybridreg.simulate(10, 10, seed=3)
    groups, _ = _core.check_consistency(sim.A, sim.B, sim.C, list(sim.fixed))
    for g in groups:
        assert g.angle_mismatch < 1e-9 and abs(g.length_ratio - 1.0) < 1e-9
        assert g.fit_noise_ratio < 1.0 and g.motions_agree and g.fit_agrees


# --- clean data: no finding ----------------------------------------------------------------


@pytest.mark.parametrize("noise", range(len(NOISES)))
@pytest.mark.parametrize("labelled", [True, False])
def test_clean_data_get_an_ok_verdict(noise, labelled):
    for seed in (21, 22):
        sim = hybridreg.simulate(12, 14, seed=seed, **NOISES[noise])
        fixed = sim.fixed if labelled else None
        for solve in (hybridreg.solve_dk, hybridreg.solve):
            with warnings.catch_warnings():
                warnings.simplefilter("error", UnusableWarning)
                # Detection may split a noisy group (few_measurements): labels avoid that.
                warnings.simplefilter("error" if labelled else "ignore", CautionWarning)
                reg = solve(sim.A, sim.B, sim.C, fixed=fixed)
            assert reg.verdict.ok if labelled else reg.verdict.usable, str(reg.verdict)
            assert all(g.ok and g.answer_agrees for g in reg.verdict.consistency)


def test_noisy_locked_readings_are_not_a_label_fault():
    # Relative 1 % noise moves each locked reading by ~10 mm, beyond detection's tolerance.
    sim = hybridreg.simulate(30, 30, seed=4, noise_percent=1.0)
    assert _core.find_mislabels(sim.A, sim.B, sim.C, list(sim.fixed)) == []


def test_swapped_labels_are_named():
    sim = hybridreg.simulate(10, 10, seed=12, noise_deg=0.05, noise_mm=0.2)
    fixed = sim.fixed.copy()
    fixed[[2, 13]] = fixed[[13, 2]]
    with pytest.warns(UnusableWarning, match="lock_labels"):
        reg = hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=fixed)
    finding = next(f for f in reg.verdict.findings if f.code == "lock_labels")
    assert finding.unusable and "#2" in finding.message and "#13" in finding.message


# --- faults: flagged, diagnosed, and fixed ------------------------------------------------

FAULTS = {
    "inverted": (lambda T: invert(T), "inverted", ""),
    "quaternion_order": (lambda T: reorder_quaternions(T, "xyzw"), "quaternion_order", "xyzw"),
    "metres": (lambda T: scale_lengths(T, 0.001), "length_unit", "1000"),
    "inches": (lambda T: scale_lengths(T, 1 / 25.4), "length_unit", "25.4"),
}


def _quiet_cautions(solve, A, B, C, fixed):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CautionWarning)
        return solve(A, B, C, fixed=fixed)


def _fix(suspect):
    if suspect.fault == "inverted":
        return dict(invert_streams=[suspect.stream])
    if suspect.fault == "quaternion_order":
        return dict(quat_order={suspect.stream: suspect.detail})
    return dict(length_scale={suspect.stream: float(suspect.detail)})


@pytest.mark.parametrize("fault", sorted(FAULTS))
@pytest.mark.parametrize("stream", "ABC")
def test_a_faulty_stream_is_named_and_its_fix_recovers_the_truth(fault, stream):
    sim = hybridreg.simulate(10, 10, seed=5, noise_deg=0.05, noise_mm=0.2, noise_on="ABC")
    apply, kind, detail = FAULTS[fault]
    poses = {"A": sim.A, "B": sim.B, "C": sim.C}
    poses[stream] = apply(poses[stream])
    with pytest.warns(UnusableWarning, match="misfit"):
        reg = _quiet_cautions(hybridreg.solve, poses["A"], poses["B"], poses["C"], sim.fixed)
    assert not reg.verdict.usable and "misfit" in reg.verdict.codes
    suspect = reg.verdict.diagnosis.suspect
    assert (suspect.stream, suspect.fault, suspect.detail) == (stream, kind, detail)
    assert suspect.after[0] < suspect.before[0] or suspect.after[1] < suspect.before[1]
    A, B, C = correct(poses["A"], poses["B"], poses["C"], **_fix(suspect))
    fixed = hybridreg.solve(A, B, C, fixed=sim.fixed)
    assert fixed.verdict.ok, str(fixed.verdict)
    for key in "XYZ":
        rot, trans = pose_errors(getattr(fixed, key), getattr(sim, key))
        assert rot < TRUTH_DEG and trans < TRUTH_MM


def test_readings_paired_off_by_one_are_named():
    sim = hybridreg.simulate(10, 10, seed=6, noise_deg=0.05, noise_mm=0.2)
    A, B, C, fixed = sim.A[:-1], sim.B[1:], sim.C[:-1], sim.fixed[:-1]
    diagnosis = diagnose(A, B, C, fixed=fixed)
    assert not diagnosis.consistent
    suspect = diagnosis.suspect
    assert (suspect.stream, suspect.fault, suspect.detail) == ("B", "pairing", "-1")
    assert any(not g.motions_agree for g in diagnosis.consistency)


def test_every_quaternion_in_the_other_order_is_named():
    sim = hybridreg.simulate(10, 10, seed=7, noise_deg=0.05, noise_mm=0.2)
    A, B, C = (reorder_quaternions(T, "xyzw") for T in (sim.A, sim.B, sim.C))
    diagnosis = diagnose(A, B, C, fixed=sim.fixed, read_as=dict.fromkeys("ABC", "wxyz"))
    assert (diagnosis.suspect.stream, diagnosis.suspect.fault) == ("ABC", "quaternion_order")


def test_a_fault_outside_the_suspects_is_still_a_misfit():
    sim = hybridreg.simulate(10, 10, seed=8, noise_deg=0.05, noise_mm=0.2)
    B = sim.B.copy()
    B[:, :3, :3] = np.swapaxes(B[:, :3, :3], 1, 2)  # JPL-convention quaternions: R^T, t kept
    reg = _quiet(hybridreg.solve_dk, sim.A, B, sim.C, fixed=sim.fixed)
    assert "misfit" in reg.verdict.codes and not reg.verdict.usable


def test_a_clean_diagnosis_costs_one_check():
    sim = hybridreg.simulate(10, 10, seed=9, noise_deg=0.05, noise_mm=0.2)
    diagnosis = diagnose(sim.A, sim.B, sim.C, fixed=sim.fixed)
    assert diagnosis.consistent and diagnosis.suspect is None and diagnosis.tried == 0


# --- the other findings ---------------------------------------------------------------------


def test_a_solve_stopped_early_is_not_converged():
    sim = hybridreg.simulate(10, 10, seed=10, noise_deg=0.1, noise_mm=0.5)
    reg = _quiet(hybridreg.solve_pn, sim.A, sim.B, sim.C, weighting="auto", max_iterations=1)
    assert not reg.converged
    finding = next(f for f in reg.verdict.findings if f.code == "not_converged")
    assert finding.unusable


def test_many_outliers_are_a_finding():
    sim = hybridreg.simulate(10, 10, seed=11, noise_deg=0.05, noise_mm=0.2, outliers=4)
    reg = _quiet(hybridreg.solve, sim.A, sim.B, sim.C, fixed=sim.fixed)
    assert len(reg.outliers) > 2 and "outliers" in reg.verdict.codes
    assert reg.verdict.usable or "misfit" in reg.verdict.codes


def test_the_multistart_start_is_named_with_its_seed_and_repeats_bit_for_bit():
    sim = hybridreg.simulate(2, 8, seed=12, noise_deg=0.05, noise_mm=0.2)
    runs = [_quiet(hybridreg.solve, sim.A, sim.B, sim.C, fixed=sim.fixed) for _ in range(2)]
    finding = next(f for f in runs[0].verdict.findings if f.code == "multistart")
    assert "seed 0" in finding.message and not finding.unusable
    for key in "XYZ":
        assert np.array_equal(getattr(runs[0], key), getattr(runs[1], key))


def test_small_groups_say_the_error_bars_are_first_order():
    sim = hybridreg.simulate(5, 5, seed=13, noise_deg=0.05, noise_mm=0.2)
    reg = _quiet(hybridreg.solve, sim.A, sim.B, sim.C, fixed=sim.fixed)
    assert "few_measurements" in reg.verdict.codes and reg.verdict.usable


# --- translation-only parallel manipulators -----------------------------------------------


def test_dk_solves_every_translation_only_data_set():
    # The 'B' group's rotations are constant: R_Y comes from its translations when the
    # Kronecker methods cannot give it.
    methods = set()
    for seed in range(40):
        sim = hybridreg.simulate(10, 10, seed=seed, parallel="translational")
        reg = _quiet(hybridreg.solve_dk, sim.A, sim.B, sim.C, fixed=sim.fixed)
        methods.add(reg.dk.groups["B"].method)
        assert np.median(reg.rotation_residuals_deg) < 1e-6
        rot, _ = pose_errors(reg.Y, sim.Y)
        assert rot < 1e-6
    assert "translations" in methods


def test_dk_takes_a_group_from_its_translations_when_one_stream_only_translates():
    # 1 % relative noise: C's rotations are exact, A's spread by the noise of a large
    # rotation, beyond 5 deg over 40 readings; Li and Shah found nothing in them (4 of 100).
    for seed in range(9000, 9100):
        sim = hybridreg.simulate(40, 40, seed=seed, parallel="translational", noise_percent=1.0)
        reg = _quiet(hybridreg.solve_dk, sim.A, sim.B, sim.C, fixed=sim.fixed)
        rot, _ = pose_errors(reg.Y, sim.Y)
        assert rot < 2.0  # 0.4 deg median, 1.4 deg at worst


def test_a_translating_group_is_not_called_a_misfit():
    # Its rotations are fitted to its translations, so their residuals are the translations'
    # noise (0.03 deg here) against an angle noise of 0.006 deg: a fit ratio of 16-29.
    for seed in (20030, 20055, 20161, 20181):
        sim = hybridreg.simulate(
            5, 5, seed=seed, parallel="translational", noise_deg=0.02, noise_mm=0.1, noise_on="ABC"
        )
        reg = _quiet(hybridreg.solve, sim.A, sim.B, sim.C, fixed=sim.fixed)
        assert reg.verdict.usable and "misfit" not in reg.verdict.codes
        (translating,) = [g for g in reg.verdict.consistency if g.group == "B"]
        assert np.isnan(translating.fit_noise_deg) and translating.fit_agrees


def test_an_inverted_translating_stream_mirrors_its_translations():
    # Inverting a translating C keeps every distance and angle: only the handedness of its
    # translations (t -> -R0^T t) shows it.
    for seed in range(5):
        sim = hybridreg.simulate(
            10, 10, seed=seed, parallel="translational", noise_deg=0.1, noise_mm=0.5, noise_on="ABC"
        )
        reg = _quiet(hybridreg.solve, sim.A, sim.B, invert(sim.C), fixed=sim.fixed)
        (finding,) = [f for f in reg.verdict.findings if f.code == "misfit"]
        assert "translations are mirrored" in finding.message
        assert "The parallel stream (C) fits when inverted" in finding.message
        clean = _quiet(hybridreg.solve, sim.A, sim.B, sim.C, fixed=sim.fixed)
        assert clean.verdict.usable


def test_a_small_rotation_stream_in_another_unit_is_seen_in_its_translations():
    # C turns by 2-3 deg (a hexapod's tilt): too little for screw axes, so the scale
    # comes from the translations of the group that only translates.
    sim = hybridreg.simulate(10, 10, seed=3, parallel="translational")
    rng = np.random.default_rng(0)
    C = sim.C.copy()
    for i in np.flatnonzero(sim.fixed == "B"):
        axis = rng.normal(size=3)
        turn = np.radians(rng.uniform(2.0, 3.0)) * axis / np.linalg.norm(axis)
        C[i, :3, :3] = C[i, :3, :3] @ Rotation.from_rotvec(turn).as_matrix()
    A = sim.Y @ sim.B @ sim.Z @ C @ np.linalg.inv(sim.X)
    clean = _quiet(hybridreg.solve, A, sim.B, C, fixed=sim.fixed)
    assert clean.verdict.usable
    reg = _quiet(hybridreg.solve, A, sim.B, scale_lengths(C, 0.001), fixed=sim.fixed)
    (finding,) = [f for f in reg.verdict.findings if f.code == "misfit"]
    assert "differ in scale" in finding.message and "(C)" in finding.message


def test_dk_takes_noisy_translation_only_groups_from_their_translations():
    # 0.5 deg per axis on C's readings: the 'B' group's relative rotations (noise, one or
    # two beyond 1 deg) used to be refused as "all relative rotations share one axis".
    for seed in (7005, 7008, 7011, 7019):
        sim = hybridreg.simulate(
            5, 5, seed=seed, parallel="translational", noise_deg=0.5, noise_mm=2.0, noise_on="ABC"
        )
        reg = _quiet(hybridreg.solve_dk, sim.A, sim.B, sim.C, fixed=sim.fixed)
        rot, _ = pose_errors(reg.Y, sim.Y)
        assert rot < 3.0  # 0.5 deg median over 240 such sets, 2.9 deg at worst


@pytest.mark.parametrize(
    "noise",
    [
        dict(noise_deg=0.1, noise_mm=0.5),
        # Noise on C's readings too: its rotations scatter by ~1.5 deg, beyond the 1 deg
        # rule, and the gauge is found from the scatter of its locked readings.
        dict(noise_deg=0.5, noise_mm=2.0, noise_on="ABC"),
    ],
)
def test_the_default_solve_converges_on_translation_only_data(noise):
    for seed in range(10):
        sim = hybridreg.simulate(10, 10, seed=seed, parallel="translational", **noise)
        reg = _quiet(hybridreg.solve, sim.A, sim.B, sim.C, fixed=sim.fixed)
        auto = _quiet(hybridreg.solve_pn, sim.A, sim.B, sim.C, fixed=sim.fixed, weighting="auto")
        assert reg.converged and reg.verdict.usable
        for row in (0, 2):  # X and Z rotations
            assert reg.rotation_std_deg[row].max() <= 1.5 * auto.rotation_std_deg[row].max()


# --- the command line -----------------------------------------------------------------------


def _write(tmp_path, A, B, C, fixed, name="data.csv"):
    from hybridreg.io import files as io

    path = tmp_path / name
    io.save(path, A, B, C, fixed)
    return path


def test_the_cli_names_the_fix_and_the_fix_solves(capsys, tmp_path):
    import json

    from conftest import run

    sim = hybridreg.simulate(10, 10, seed=14, noise_deg=0.05, noise_mm=0.2)
    path = _write(tmp_path, sim.A, invert(sim.B), scale_lengths(sim.C, 0.001), sim.fixed)
    code, out, err = run(capsys, "solve", path, "--strict")
    assert code == EXIT_STRICT and out == ""
    assert err.startswith("hybridreg: strict: misfit: the fit does not explain the data")
    out_json = tmp_path / "out.json"
    # Two faults: one named at a time; after its fix the other is named.
    fixes = []
    for _ in range(3):
        code, out, err = run(capsys, "solve", path, *fixes, "--strict", "--json", out_json)
        if code == 0:
            break
        option = err.split("rerun with ")[-1].split(" (in Python")[0].split()
        fixes += option[:2]
    assert code == 0, err
    assert sorted(fixes[1::2]) == ["B", "C=1000"]
    report = json.loads(out_json.read_text())
    assert report["verdict"] == {"ok": True, "usable": True, "findings": []}
    for key in "XYZ":
        rot, trans = pose_errors(np.array(report[key]["matrix"]), getattr(sim, key))
        assert rot < TRUTH_DEG and trans < TRUTH_MM
        assert all(np.isfinite(report[key]["rotation_std_deg"]))
        assert all(np.isfinite(report[key]["translation_std"]))


@pytest.mark.parametrize(
    "option, message",
    [
        (["--invert", "D"], "--invert: unknown stream 'D': expected A (tracker)"),
        (["--length-scale", "C"], "--length-scale: expected STREAM=VALUE"),
        (["--length-scale", "C=-2"], "--length-scale C=-2: expected a positive factor"),
        (["--quat-order", "B=wzyx"], "--quat-order B=wzyx: expected wxyz or xyzw"),
    ],
)
def test_bad_fix_options_are_one_line_errors(capsys, tmp_path, option, message):
    from conftest import run

    sim = hybridreg.simulate(10, 10, seed=15)
    path = _write(tmp_path, sim.A, sim.B, sim.C, sim.fixed)
    code, out, err = run(capsys, "solve", path, *option)
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1 and message in err, err


def test_quat_order_needs_quaternions(capsys, tmp_path):
    from conftest import run
    from hybridreg.io import files as io

    sim = hybridreg.simulate(10, 10, seed=16)
    path = tmp_path / "data.npz"
    io.save(path, sim.A, sim.B, sim.C, sim.fixed)
    code, _, err = run(capsys, "solve", path, "--quat-order", "B=xyzw")
    assert code == 2 and "--quat-order applies to inputs read from quaternions" in err


def test_an_answer_that_does_not_fit_consistent_data_is_a_answer_misfit():
    sim = hybridreg.simulate(10, 10, seed=17, noise_deg=0.05, noise_mm=0.2)
    off = sim.X.copy()
    off[:3, :3] = (
        off[:3, :3]
        @ hybridreg.io.rotations.quaternion_to_matrix(
            np.array([[np.cos(0.3), 0.0, np.sin(0.3), 0.0]])
        )[0]
    )
    reg = _quiet(
        hybridreg.solve_pn,
        sim.A,
        sim.B,
        sim.C,
        fixed=sim.fixed,
        init=(off, sim.Y, sim.Z),
        weighting="paper",
        max_iterations=1,
    )
    assert all(g.ok for g in reg.verdict.consistency)  # the data are fine
    finding = next(f for f in reg.verdict.findings if f.code == "answer_misfit")
    assert finding.unusable
    good = _quiet(hybridreg.solve, sim.A, sim.B, sim.C, fixed=sim.fixed)
    assert all(g.answer_agrees for g in good.verdict.consistency)


def test_messages_name_the_declared_length_unit(capsys, tmp_path):
    from conftest import run
    from hybridreg.io import files as io

    sim = hybridreg.simulate(10, 10, seed=18, noise_deg=0.05, noise_mm=0.2)
    path = tmp_path / "data.csv"
    io.save(path, sim.A, invert(sim.B), sim.C, sim.fixed, length_unit="mm")
    code, out, err = run(capsys, "solve", path)
    assert code == 0 and "misfit" in err
    assert "input length unit" not in err + out
    assert re.search(r"deg and \S+ mm to \S+ deg and \S+ mm", err), err
    assert re.search(r"A \S+ deg / \S+ mm", out), out
