"""The demo: the paper's Section 5 study in fast mode, its tables, plots and progress line."""

from __future__ import annotations

import io as stdio
import json
import os

import numpy as np
import pytest
from hybridreg.cli import app as cli
from hybridreg.dk import solve_dk
from hybridreg.study import plots, trials

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
# Noise-free data: every solution fits to round-off and recovers the truth.
EXACT_RESIDUAL = 1e-9
EXACT_DEG, EXACT_MM = 1e-7, 1e-7
# PN starts from D-K and never ends above its start's cost (round-off slack).
COST_SLACK = 1e-9
STUDY_TRIALS = 3


def dk_as_pn(A, B, C, *, fixed=None, weighting="auto", seed=None, **_):
    """Stand-in for solve_pn where the demo's plumbing is tested without PN."""
    return solve_dk(A, B, C, fixed=fixed)


@pytest.fixture
def stub_pn(monkeypatch):
    monkeypatch.setattr("hybridreg.pn.solve_pn", dk_as_pn)


def check_outputs(out_dir, stdout):
    for name in plots.PLOT_FILES:
        assert (out_dir / name).read_bytes()[:8] == PNG_MAGIC, name
    tables = (out_dir / "tables.txt").read_text()
    for heading in (
        "(a) Mean solve time per trial, ms (Table I",
        "(b) Residuals of all 20 x",
        "(c) Ground-truth errors",
    ):
        assert heading in tables and heading in stdout
    for paper_ms in ("629.6", "720.0", "668.2", "698.5", "409.0", "5404.9", "15112.2", "24880.6"):
        assert paper_ms in tables
    results = json.loads((out_dir / "results.json").read_text())
    assert [level["noise_percent"] for level in results["levels"]] == list(trials.NOISE_PERCENTS)
    assert f"to {os.path.abspath(out_dir)}/" in stdout
    return results


def test_demo_plumbing_with_a_stand_in_solver(capsys, tmp_path, stub_pn):
    code = cli.main(["demo", "--trials", "2", "--out", str(tmp_path / "out")])
    out, err = capsys.readouterr()
    assert code == 0 and err == ""  # not a terminal: no progress line
    results = check_outputs(tmp_path / "out", out)
    level = results["levels"][2]
    assert level["solutions"]["dk"]["solved"] == 2
    # The stand-in is D-K: identical residual statistics prove the bookkeeping.
    assert (
        level["solutions"]["pn_auto"]["rotation_residual"]
        == level["solutions"]["dk"]["rotation_residual"]
    )


def test_demo_can_skip_the_plots(capsys, tmp_path, stub_pn):
    assert cli.main(["demo", "--trials", "1", "--no-plots", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    assert sorted(os.listdir(tmp_path)) == ["results.json", "tables.txt"]


def test_fast_demo_writes_pngs_and_tables(capsys, tmp_path):
    code = cli.main(["demo", "--fast", "--out", str(tmp_path / "out")])
    out, err = capsys.readouterr()
    assert code == 0 and err == ""
    results = check_outputs(tmp_path / "out", out)
    assert results["trials"] == trials.FAST_TRIALS


def test_study_properties():
    study = trials.run_study(trials=STUDY_TRIALS, seed=10)
    for s in trials.METHODS:
        run = study.get(0.0, s)
        assert not run.failures
        assert run.pooled("rotation").max() < EXACT_RESIDUAL
        assert run.pooled("translation").max() < EXACT_RESIDUAL
        errors = np.stack(run.errors)
        assert errors[:, :, 0].max() < EXACT_DEG and errors[:, :, 1].max() < EXACT_MM
    # The nominal residuals grow in proportion to the noise (the protocol is relative).
    means = [study.get(p, "nominal").pooled("translation").mean() for p in (0.5, 1.0, 2.0)]
    assert 1.5 < means[1] / means[0] < 2.5 and 1.5 < means[2] / means[1] < 2.5
    # PN with the paper's cost starts from D-K and minimises eq. (10).
    for p in study.noise_percents:
        dk, pn = study.get(p, "dk").costs, study.get(p, "pn_paper").costs
        assert len(dk) == len(pn) == STUDY_TRIALS
        assert all(c_pn <= c_dk * (1.0 + COST_SLACK) + COST_SLACK for c_dk, c_pn in zip(dk, pn))


def test_progress_line_only_on_a_terminal():
    class Terminal(stdio.StringIO):
        def isatty(self):
            return True

    quiet = stdio.StringIO()
    progress = trials.Progress(3, stream=quiet)
    for _ in range(3):
        progress.step("noise 1 %")
    progress.close()
    assert quiet.getvalue() == ""

    terminal = Terminal()
    progress = trials.Progress(3, stream=terminal)
    progress.step("noise 1 %")
    progress.step("noise 1 %")
    assert terminal.getvalue().startswith("\r") and "2/3 noise 1 %" in terminal.getvalue()
    progress.close()
    assert terminal.getvalue().endswith("\r")


def test_frobenius_and_degrees_are_inverse():
    deg = np.array([0.0, 0.1, 10.0, 90.0, 179.0])
    np.testing.assert_allclose(
        trials.frobenius_to_deg(trials.deg_to_frobenius(deg)), deg, atol=1e-9
    )
    # ||R||_F of a 90 degree rotation difference is 2 (2 sqrt 2 sin 45 deg).
    assert float(trials.deg_to_frobenius(90.0)) == pytest.approx(2.0)
