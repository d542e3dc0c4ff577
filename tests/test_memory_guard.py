"""A problem that cannot fit the memory available is refused before the core allocates, with
a ValueError (exit status 2 from the command line) that names its size and the limit. The
limit is capped here through HYBRIDREG_MEMORY_LIMIT_MIB so that a small input exceeds it."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import hybridreg
import numpy as np
import pytest

LIMIT = "HYBRIDREG_MEMORY_LIMIT_MIB"
SIM = hybridreg.simulate(1000, 1000, noise_deg=0.1, noise_mm=0.5, seed=3)
REFUSAL = re.compile(
    r"^(?P<method>D-K|PN|PN \(ML\)): 2000 measurements need about (?P<need>[0-9.]+) MiB "
    r"\((?P<each>[0-9]+) bytes each\), more than the 1 MiB available "
    r"\(HYBRIDREG_MEMORY_LIMIT_MIB\); solve a subset or free memory$"
)

SOLVES = {
    "D-K": lambda A, B, C, fixed: hybridreg.solve_dk(A, B, C, fixed=fixed),
    "PN": lambda A, B, C, fixed: hybridreg.solve_pn(A, B, C, fixed=fixed, weighting="auto"),
    "PN (ML)": lambda A, B, C, fixed: hybridreg.solve(A, B, C, fixed=fixed),
}


@pytest.mark.parametrize("method", SOLVES)
def test_refuses_what_exceeds_the_limit(monkeypatch, method):
    monkeypatch.setenv(LIMIT, "1")
    with pytest.raises(ValueError) as info:
        SOLVES[method](SIM.A, SIM.B, SIM.C, SIM.fixed)
    match = REFUSAL.match(str(info.value))
    assert match, str(info.value)
    assert match["method"] == method
    # The estimate is n times the bytes per measurement.
    expected_mib = 2000 * int(match["each"]) / 2**20
    assert float(match["need"]) == pytest.approx(expected_mib, rel=5e-3)


@pytest.mark.parametrize("method", SOLVES)
def test_refuses_before_reading_the_measurements(monkeypatch, method):
    """The check comes first: a broken pose deeper in the input is never reached."""
    monkeypatch.setenv(LIMIT, "1")
    A = SIM.A.copy()
    A[1500, 0, 0] = np.nan
    with pytest.raises(ValueError, match="more than the 1 MiB available"):
        SOLVES[method](A, SIM.B, SIM.C, SIM.fixed)


@pytest.mark.parametrize("method", SOLVES)
def test_solves_within_the_limit(monkeypatch, method):
    monkeypatch.setenv(LIMIT, "1000")
    reg = SOLVES[method](SIM.A, SIM.B, SIM.C, SIM.fixed)
    assert reg.converged


@pytest.mark.parametrize("value", ["abc", "-1", "", "12MiB"])
def test_names_a_bad_limit(monkeypatch, value):
    monkeypatch.setenv(LIMIT, value)
    with pytest.raises(ValueError, match=f"^{LIMIT} must be a number of MiB, got '{value}'$"):
        hybridreg.solve_dk(SIM.A, SIM.B, SIM.C, fixed=SIM.fixed)


def test_cli_exits_2_with_the_refusal(tmp_path):
    data = tmp_path / "data.npz"
    hybridreg.save(data, SIM.A, SIM.B, SIM.C, fixed=SIM.fixed)
    out = tmp_path / "out.json"
    process = subprocess.run(
        [sys.executable, "-m", "hybridreg", "solve", str(data), "--json", str(out)],
        capture_output=True,
        text=True,
        env={**os.environ, LIMIT: "1"},
    )
    assert process.returncode == 2, process.stderr
    lines = process.stderr.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("hybridreg: error: ")
    assert REFUSAL.match(lines[0].removeprefix("hybridreg: error: ")), lines[0]
    assert not out.exists()
