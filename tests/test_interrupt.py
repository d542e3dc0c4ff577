"""Ctrl-C: SIGINT during a long solve stops it promptly with KeyboardInterrupt (exit status
130 from the command line) and leaves no output file behind."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time

import hybridreg
import pytest


def _default_sigint() -> None:
    """The child's own SIGINT disposition: a shell or CI that ignores SIGINT (nohup, a
    background job) hands the ignore on to its children, and Python then never sees it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


# Generous for a loaded CI machine; the core polls the flag in every loop step and Ceres
# iteration, measured at ~30 ms.
PROMPT_S = 2.0
# Long enough that every delay below falls inside the solve on an idle machine: the default
# PN takes about 3 s here (0.7 s at 2 x 10,000, which the faster ML outran).
LONG_SOLVE = dict(
    n_parallel_locked=50000,
    n_serial_locked=50000,
    noise_deg=0.1,
    noise_mm=0.5,
    noise_on="ABC",
    seed=1,
)


def _interrupt(command, delay_s):
    """Start command, wait for its 'ready' line and delay_s, send SIGINT; (rc, output, s)."""
    process = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        preexec_fn=_default_sigint,
    )
    assert process.stdout.readline().strip() == "ready"
    time.sleep(delay_s)
    assert process.poll() is None, "the command ended before the signal: make LONG_SOLVE longer"
    sent = time.perf_counter()
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=60)
    return process.returncode, output, time.perf_counter() - sent


def test_api_raises_keyboard_interrupt_promptly():
    child = textwrap.dedent(f"""
        import sys, time
        import hybridreg
        sim = hybridreg.simulate(**{LONG_SOLVE!r})
        print("ready", flush=True)
        try:
            hybridreg.solve(sim.A, sim.B, sim.C, fixed=sim.fixed)
        except KeyboardInterrupt:
            sys.exit(130)
        print("finished", flush=True)
    """)
    process = subprocess.Popen(
        [sys.executable, "-c", child], stdout=subprocess.PIPE, text=True, preexec_fn=_default_sigint
    )
    assert process.stdout.readline().strip() == "ready"
    time.sleep(0.5)
    sent = time.perf_counter()
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 130, output
    assert time.perf_counter() - sent < PROMPT_S


# From the moment main() starts (a SIGINT during the interpreter's start-up, while it imports
# NumPy and the core, ends Python by the signal, as any Python program): while parsing,
# reading and checking the file, detecting the groups, and solving. bench/sigint_scale.py
# does the same from outside at n = 200,000.
# The first delay is not 0: between the child's "ready" and its call of main() a SIGINT ends
# Python by the signal (KeyboardInterrupt outside main), which a loaded machine showed.
@pytest.mark.parametrize("delay_s", [0.05, 0.3, 1.0])
def test_cli_exits_130_and_writes_nothing(tmp_path, delay_s):
    sim = hybridreg.simulate(**LONG_SOLVE)
    data = tmp_path / "big.npz"
    hybridreg.save(data, sim.A, sim.B, sim.C, fixed=sim.fixed)
    out = tmp_path / "result.json"
    argv = ["solve", str(data), "--json", str(out)]
    child = f"""
import sys
from hybridreg.cli.app import main
print("ready", flush=True)
sys.exit(main({argv!r}))
"""
    rc, output, seconds = _interrupt([sys.executable, "-c", child], delay_s)
    assert rc == 130, output
    assert output.strip().splitlines()[-1] == "hybridreg: interrupted"
    assert seconds < PROMPT_S
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.npz"]
