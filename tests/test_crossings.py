"""Each public solve crosses into the C++ core once, and the checked-in stub of the
core is the one pybind11-stubgen makes of it."""

from __future__ import annotations

import pathlib
import subprocess
import sys

import hybridreg
import numpy as np
import pytest
from hybridreg import _core

ROOT = pathlib.Path(__file__).resolve().parents[1]
STUB = ROOT / "python" / "hybridreg" / "_core.pyi"


def _from_core(function) -> bool:
    """Whether a C function of a c_call event belongs to hybridreg._core."""
    owner = getattr(function, "__self__", None)
    module = getattr(function, "__module__", None) or type(owner).__module__
    return isinstance(module, str) and module.startswith("hybridreg._core")


def core_calls(call) -> list:
    """Names of the functions and methods of hybridreg._core that call() invokes."""
    seen = []

    def profile(frame, event, arg):
        if event == "c_call" and _from_core(arg):
            seen.append(getattr(arg, "__name__", repr(arg)))

    sys.setprofile(profile)
    try:
        call()
    finally:
        sys.setprofile(None)
    return seen


@pytest.fixture(scope="module")
def sim():
    return hybridreg.simulate(seed=3, noise_deg=0.05, noise_mm=0.2)


def test_the_counter_sees_core_calls(sim):
    calls = core_calls(lambda: _core.compute_residuals(sim.A, sim.B, sim.C, sim.X, sim.Y, sim.Z))
    assert calls == ["compute_residuals"]


@pytest.mark.parametrize("detected", [False, True])
@pytest.mark.parametrize("solve", ["solve_dk", "solve_pn"])
def test_one_call_per_solve(sim, solve, detected):
    fixed = None if detected else sim.fixed
    function = getattr(hybridreg, solve)
    assert core_calls(lambda: function(sim.A, sim.B, sim.C, fixed=fixed)) == [solve]


@pytest.mark.parametrize("init", ["multistart", "given"])
def test_one_call_per_pn_start(sim, init):
    start = (sim.X, sim.Y, sim.Z) if init == "given" else init
    calls = core_calls(
        lambda: hybridreg.solve(sim.A, sim.B, sim.C, init=start, seed=1, multistart=5)
    )
    assert calls == ["solve_pn"]


def test_one_call_per_ax_yb_and_analysis(sim):
    c = sim.fixed == "C"
    assert core_calls(lambda: hybridreg.solve_ax_yb(sim.A[c], sim.B[c])) == ["solve_ax_yb"]
    hand_eye = core_calls(lambda: hybridreg.solve_hand_eye(sim.A[c], sim.B[c]))
    assert hand_eye == ["solve_hand_eye"]
    assert core_calls(
        lambda: hybridreg.analyze_solution(sim.A, sim.B, sim.C, sim.X, sim.Y, sim.Z)
    ) == ["analyze_solution"]


def test_checked_in_stub_is_generated(tmp_path):
    """The stub is checked in (readable in the tree, no import of the module during
    the build, which cross and sanitizer builds cannot do) and must equal a fresh one:
    regenerate it with the command below when the bindings change."""
    pytest.importorskip("pybind11_stubgen")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pybind11_stubgen",
            "hybridreg._core",
            "-o",
            str(tmp_path),
            "--numpy-array-remove-parameters",
        ],
        check=True,
        capture_output=True,
    )
    fresh = tmp_path / "hybridreg" / "_core" / "__init__.pyi"
    assert fresh.read_text() == STUB.read_text(), (
        "python/hybridreg/_core.pyi is stale: run tools/stubgen.sh"
    )


def test_one_call_per_batch(sim):
    A, B, C = (np.stack([getattr(sim, name)] * 3) for name in "ABC")
    assert core_calls(lambda: hybridreg.solve_dk_batch(A, B, C)) == ["solve_dk_batch"]
    assert core_calls(lambda: hybridreg.solve_batch(A, B, C, fixed=sim.fixed)) == ["solve_pn_batch"]
