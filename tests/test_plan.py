"""Which measurements to take next: suggest_measurements and `hybridreg plan`."""

from __future__ import annotations

import csv
import re

import hybridreg
import numpy as np
import pytest
from hybridreg.cli import app as cli
from hybridreg.io import files as io
from hybridreg.io import rotations
from hybridreg.io.candidates import CANDIDATE_COLUMNS
from hybridreg.io.rotations import rotvec_to_matrix
from hybridreg.plan import CRITERIA

# These tests are about the numbers; the verdict's findings (few measurements, outliers,
# the multistart start) are tested in test_verdict.py.
pytestmark = pytest.mark.filterwarnings("ignore::hybridreg.verdict.CautionWarning")

NOISE = dict(noise_deg=0.05, noise_mm=0.2)
# A predicted error bar and the one the solve reports after measuring differ
# by the noise of the new readings and of the noise estimate (seeds 2-9:
# ratios 0.91-1.35).
PREDICTION_FACTOR = 1.5


def _rotations(rng, n, low_deg, high_deg):
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    return rotvec_to_matrix(axis * np.radians(rng.uniform(low_deg, high_deg, size=(n, 1))))


def _poses(R, t):
    T = np.zeros((len(R), 4, 4))
    T[:, :3, :3], T[:, :3, 3], T[:, 3, 3] = R, t, 1.0
    return T


def _weak_start_and_pool(seed, n_useless=30):
    """6 + 6 small-motion measurements; a pool of n_useless more small motions, then 3 wide.

    Returns (measure, data, fixed, pool_B, pool_C, n_useless); ``measure(B, C)``
    gives noisy tracker readings at those poses.
    """
    sim = hybridreg.simulate(seed=seed)
    rng = np.random.default_rng(seed)
    home = _rotations(rng, 1, 0.0, 180.0)[0]

    def serial(n, low, high):
        return _poses(
            home @ _rotations(rng, n, low, high),
            rng.uniform(-300.0, 300.0, size=(n, 3)) + [0.0, 0.0, 500.0],
        )

    def parallel(n, low, high, half_mm):
        return _poses(
            _rotations(rng, n, low, high),
            rng.uniform(-half_mm, half_mm, size=(n, 3)) + [0.0, 0.0, 80.0],
        )

    def measure(B, C):
        A = sim.Y @ B @ sim.Z @ C @ np.linalg.inv(sim.X)
        A[:, :3, :3] = A[:, :3, :3] @ rotvec_to_matrix(
            rng.normal(scale=np.radians(NOISE["noise_deg"]), size=(len(A), 3))
        )
        A[:, :3, 3] += rng.normal(scale=NOISE["noise_mm"], size=(len(A), 3))
        return A

    B = np.concatenate([serial(6, 0.0, 12.0), np.repeat(serial(1, 0.0, 12.0), 6, axis=0)])
    C = np.concatenate(
        [np.repeat(parallel(1, 0.0, 4.0, 5.0), 6, axis=0), parallel(6, 0.0, 4.0, 5.0)]
    )
    pool_B = np.concatenate([serial(n_useless, 0.0, 3.0), serial(3, 60.0, 75.0)])
    pool_C = np.concatenate([parallel(n_useless, 0.0, 1.0, 1.0), parallel(3, 15.0, 20.0, 25.0)])
    fixed = np.array(["C"] * 6 + ["B"] * 6)
    return measure, (measure(B, C), B, C), fixed, pool_B, pool_C, n_useless


@pytest.mark.parametrize("criterion", CRITERIA)
@pytest.mark.parametrize("seed", [0, 1])
def test_the_informative_candidates_are_picked(seed, criterion):
    _, data, fixed, pool_B, pool_C, n_useless = _weak_start_and_pool(seed)
    picks = hybridreg.suggest_measurements(
        *data, pool_B, pool_C, fixed=fixed, k=3, criterion=criterion
    )
    assert sorted(picks.tolist()) == [n_useless, n_useless + 1, n_useless + 2]


@pytest.mark.parametrize("seed", [2, 3, 4])
def test_predicted_error_bars_match_those_after_measuring(seed):
    measure, data, fixed, pool_B, pool_C, _ = _weak_start_and_pool(seed)
    plan = hybridreg.plan_measurements(*data, pool_B, pool_C, fixed=fixed, k=3)
    assert np.all(plan.rotation_std_deg_after < plan.rotation_std_deg_before)
    picks = plan.indices
    new = (measure(pool_B[picks], pool_C[picks]), pool_B[picks], pool_C[picks])
    measured = [np.concatenate([T, extra]) for T, extra in zip(data, new)]
    after = hybridreg.solve(*measured, fixed=list(fixed) + [""] * len(picks))
    ratio = after.rotation_std_deg / plan.rotation_std_deg_after
    assert np.all(ratio < PREDICTION_FACTOR) and np.all(ratio > 1.0 / PREDICTION_FACTOR), ratio


def test_bad_arguments_are_named():
    _, data, fixed, pool_B, pool_C, _ = _weak_start_and_pool(0, n_useless=3)
    with pytest.raises(
        ValueError,
        match=r"k must be an integer from 1 to the number of "
        r"candidates \(6\), got 7",
    ):
        hybridreg.suggest_measurements(*data, pool_B, pool_C, fixed=fixed, k=7)
    with pytest.raises(ValueError, match="criterion must be one of"):
        hybridreg.suggest_measurements(*data, pool_B, pool_C, criterion="e_optimal")
    with pytest.raises(ValueError, match="same number of poses, got 6, 5"):
        hybridreg.suggest_measurements(*data, pool_B, pool_C[:5])


def _write_candidates(path, B, C, comment="# candidate poses", unit="mm"):
    """The candidates file, a comment line first (so that file lines are not row numbers)."""
    with open(path, "w", newline="") as handle:
        handle.write(f"{comment}\n# length_unit: {unit}\n")
        writer = csv.writer(handle)
        writer.writerow(CANDIDATE_COLUMNS)
        for b, c in zip(B, C):
            values = []
            for T in (b, c):
                t, q = rotations.pose_to_translation_quaternion(T)
                values += [*t, *q]
            writer.writerow([repr(float(v)) for v in values])


def test_plan_command_prints_picks_and_error_bars_before_and_after(capsys, tmp_path):
    _, data, fixed, pool_B, pool_C, n_useless = _weak_start_and_pool(5)
    io.save(tmp_path / "d.csv", *data, fixed, length_unit="mm")
    _write_candidates(tmp_path / "cand.csv", pool_B, pool_C)
    code = cli.main(
        ["plan", str(tmp_path / "d.csv"), "--candidates", str(tmp_path / "cand.csv"), "-k", "3"]
    )
    out, err = capsys.readouterr()
    assert code == 0, err
    picked = sorted(int(i) for i in re.findall(r"candidate #(\d+)", out))
    assert picked == [n_useless, n_useless + 1, n_useless + 2]
    lines = sorted(int(i) for i in re.findall(r"^\d\. line (\d+) ", out, re.M))
    assert lines == [i + 4 for i in picked]  # 2 comment lines and the header come first
    assert out.count("x, y, z (mm)") == 6 and "length unit" not in out
    rows = re.findall(r"^  ([XYZ]): (\S+) -> (\S+)\s+(\S+) -> (\S+)$", out, re.M)
    assert [r[0] for r in rows] == ["X", "Y", "Z"]
    assert all(float(r[2]) < float(r[1]) for r in rows)


def test_a_bad_candidates_file_is_one_line(capsys, tmp_path):
    _, data, fixed, pool_B, pool_C, _ = _weak_start_and_pool(6, n_useless=3)
    io.save(tmp_path / "d.csv", *data, fixed, length_unit="mm")
    _write_candidates(tmp_path / "cand.csv", pool_B, pool_C)
    lines = (tmp_path / "cand.csv").read_text().splitlines()
    lines[4] = lines[4].replace(lines[4].split(",")[3], "2.0", 1)
    (tmp_path / "cand.csv").write_text("\n".join(lines) + "\n")
    code = cli.main(["plan", str(tmp_path / "d.csv"), "--candidates", str(tmp_path / "cand.csv")])
    out, err = capsys.readouterr()
    assert code == 2 and len(err.splitlines()) == 1
    assert re.search(r"cand\.csv: line 5, columns B_qw\.\.B_qz: quaternion has norm", err), err


def test_plan_out_names_each_pick_by_its_file_line(capsys, tmp_path):
    _, data, fixed, pool_B, pool_C, _ = _weak_start_and_pool(7, n_useless=6)
    io.save(tmp_path / "d.csv", *data, fixed, length_unit="mm")
    cand = tmp_path / "cand.csv"
    _write_candidates(cand, pool_B, pool_C)
    code = cli.main(
        [
            "plan",
            str(tmp_path / "d.csv"),
            "--candidates",
            str(cand),
            "-k",
            "3",
            "--out",
            str(tmp_path / "plan.csv"),
        ]
    )
    out, err = capsys.readouterr()
    assert code == 0, err
    text = (tmp_path / "plan.csv").read_text().splitlines()
    assert text[0] == "# length_unit: mm"
    rows = list(csv.DictReader(line for line in text if not line.startswith("#")))
    file_lines = cand.read_text().splitlines()
    for step, row in enumerate(rows, start=1):
        assert int(row["step"]) == step
        given = dict(zip(CANDIDATE_COLUMNS, file_lines[int(row["line"]) - 1].split(",")))
        for name in CANDIDATE_COLUMNS:  # the pose written is the line's pose
            assert float(row[name]) == pytest.approx(float(given[name]), abs=1e-9)
        for key in "XYZ":
            assert float(row[f"{key}_rotation_std_deg_after"]) <= float(
                row[f"{key}_rotation_std_deg_before"]
            ) * (1 + 1e-12)
        if step > 1:  # one pick's after is the next one's before
            assert row["X_translation_std_before"] == rows[step - 2]["X_translation_std_after"]


def test_the_plan_steps_are_the_plans_of_fewer_picks():
    _, data, fixed, pool_B, pool_C, _ = _weak_start_and_pool(8, n_useless=5)
    lines = np.arange(len(pool_B)) + 10
    three = hybridreg.plan_measurements(
        *data, pool_B, pool_C, fixed=fixed, k=3, candidate_lines=lines
    )
    one = hybridreg.plan_measurements(*data, pool_B, pool_C, fixed=fixed, k=1)
    assert three.rotation_std_deg_steps.shape == (4, 3, 3) and one.lines is None
    assert three.indices[0] == one.indices[0]
    np.testing.assert_allclose(three.rotation_std_deg_steps[1], one.rotation_std_deg_after)
    np.testing.assert_allclose(three.translation_std_steps[0], one.translation_std_before)
    np.testing.assert_array_equal(three.lines, three.indices + 10)
    np.testing.assert_array_equal(three.B, pool_B[three.indices])
    np.testing.assert_array_equal(three.C, pool_C[three.indices])


@pytest.mark.parametrize(
    "column, reason",
    [
        (
            "A_x",
            r"column 'A_x' is not used by a plan \(the tracker reading A is what will be "
            r"measured",
        ),
        (
            "fixed",
            r"column 'fixed' is not used by a plan \(a plan's new measurements are "
            r"unlocked",
        ),
        ("B_w", r"unknown column 'B_w'; a candidates file has the columns B_x,"),
    ],
)
def test_a_candidates_file_with_unused_columns_is_refused(capsys, tmp_path, column, reason):
    _, data, fixed, pool_B, pool_C, _ = _weak_start_and_pool(6, n_useless=3)
    io.save(tmp_path / "d.csv", *data, fixed)
    cand = tmp_path / "cand.csv"
    _write_candidates(cand, pool_B, pool_C)
    lines = cand.read_text().splitlines()
    lines[2] += f",{column}"
    lines[3:] = [line + ",0" for line in lines[3:]]
    cand.write_text("\n".join(lines) + "\n")
    code = cli.main(["plan", str(tmp_path / "d.csv"), "--candidates", str(cand)])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert re.search(r"cand\.csv: line 3 \(header\): " + reason, err), err


def test_candidates_in_another_unit_than_the_data_are_refused(capsys, tmp_path):
    _, data, fixed, pool_B, pool_C, _ = _weak_start_and_pool(6, n_useless=3)
    io.save(tmp_path / "d.csv", *data, fixed, length_unit="mm")
    _write_candidates(tmp_path / "cand.csv", pool_B, pool_C, unit="m")
    code = cli.main(["plan", str(tmp_path / "d.csv"), "--candidates", str(tmp_path / "cand.csv")])
    out, err = capsys.readouterr()
    assert code == 2 and "length unit m differs from the data's" in err
