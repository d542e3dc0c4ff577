"""solve_pn(weighting="ml"): the lock-structure ML estimator through the public API.

The estimator itself is tested in test_ml.py (through the core); here: that the public
call reaches it, returns its answer, noise and error bars, and refuses bad arguments.
"""

from __future__ import annotations

import hybridreg
import numpy as np
import pytest
from conftest import rotation_error_deg

EXACT_DEG = 1e-8
EXACT_LENGTH = 1e-7
SEEDS = range(8)


def _median_rotation_error(solve, **options):
    errors = []
    for seed in SEEDS:
        sim = hybridreg.simulate(seed=seed, noise_percent=0.5)
        reg = solve(sim.A, sim.B, sim.C, fixed=sim.fixed, **options)
        errors.append(rotation_error_deg(reg.X, sim.X) + rotation_error_deg(reg.Z, sim.Z))
    return float(np.median(errors))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_exact_data_give_the_truth_and_a_noise_estimate(seed):
    """On exact data the estimated noise is round-off: the fit must still say it converged."""
    sim = hybridreg.simulate(seed=seed)
    reg = hybridreg.solve(sim.A, sim.B, sim.C, fixed=sim.fixed)
    assert reg.converged, reg.message
    for T, truth in ((reg.X, sim.X), (reg.Y, sim.Y), (reg.Z, sim.Z)):
        assert rotation_error_deg(T, truth) < EXACT_DEG
        assert np.linalg.norm(T[:3, 3] - truth[:3, 3]) < EXACT_LENGTH
    assert set(reg.ml.noise) == {"A", "B", "C"}
    assert reg.method == "ml" and reg.pn is None and reg.dk is None
    assert reg.ml.group_labels == "CB"


def test_ml_beats_auto_weighting_under_the_papers_relative_noise():
    """The relative model gives each reading its own covariance; one weight per part
    (weighting="auto") cannot, so ML must be clearly more accurate (bench/efficiency.py
    measures both against the oracle)."""
    ml = _median_rotation_error(hybridreg.solve, noise_model="relative")
    auto = _median_rotation_error(hybridreg.solve_pn, weighting="auto")
    assert ml < 0.8 * auto


def test_noise_is_estimated_in_the_simulators_units():
    sim = hybridreg.simulate(60, 60, seed=5, noise_deg=0.1, noise_mm=0.5, noise_on="ABC")
    reg = hybridreg.solve(sim.A, sim.B, sim.C, fixed=sim.fixed)
    for stream in "ABC":
        assert reg.ml.noise[stream].rotation_deg == pytest.approx(0.1, rel=0.25)
        assert reg.ml.noise[stream].translation == pytest.approx(0.5, rel=0.25)
    assert reg.rotation_std_deg.shape == (3, 3) and np.all(np.isfinite(reg.rotation_std_deg))


def test_given_noise_is_used_and_reported():
    sim = hybridreg.simulate(seed=6, noise_deg=0.1, noise_mm=0.5, noise_on="ABC")
    noise = {"A": (0.1, 0.5), "B": (0.1, 0.5), "C": (0.1, 0.5)}
    reg = hybridreg.solve(sim.A, sim.B, sim.C, fixed=sim.fixed, noise=noise)
    for stream, value in noise.items():
        assert reg.ml.noise_argument()[stream] == pytest.approx(value)


@pytest.mark.parametrize(
    "options, match",
    [
        ({"noise_model": "percent"}, "noise_model must be 'absolute' or 'relative'"),
        ({"loss": "huber"}, "loss must be None, 'auto' or 'cauchy'"),
        ({"noise": {"A": (0.1, 0.5)}}, "noise must be a dict with the keys 'A', 'B' and 'C'"),
        ({"noise": {"A": (0.1, -1), "B": (1, 1), "C": (1, 1)}}, r"noise\['A'\]: expected"),
    ],
)
def test_bad_ml_arguments_are_named(options, match):
    sim = hybridreg.simulate(seed=0)
    with pytest.raises(ValueError, match=match):
        hybridreg.solve(sim.A, sim.B, sim.C, **options)


def test_solve_pn_sends_ml_to_solve():
    sim = hybridreg.simulate(seed=0)
    with pytest.raises(ValueError, match="weighting='ml' is hybridreg.solve"):
        hybridreg.solve_pn(sim.A, sim.B, sim.C, weighting="ml")


def test_cli_solves_with_ml_and_reports_the_noise(tmp_path, capsys):
    import json

    from hybridreg.cli import app as cli

    sim = hybridreg.simulate(seed=2, noise_deg=0.1, noise_mm=0.5, noise_on="ABC")
    data = tmp_path / "d.csv"
    hybridreg.save(data, sim.A, sim.B, sim.C, fixed=sim.fixed)
    out = tmp_path / "r.json"
    assert cli.main(["solve", str(data), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "ML (lock-structure maximum likelihood)" in text
    assert "Sensor noise" in text
    report = json.loads(out.read_text())
    assert set(report["noise"]) == {"A", "B", "C"}
    reg = hybridreg.solve(sim.A, sim.B, sim.C, fixed=sim.fixed)
    np.testing.assert_allclose(report["X"]["matrix"], reg.X, rtol=0, atol=1e-9)
