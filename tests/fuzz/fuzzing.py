"""The `fuzz` hypothesis profile and the outcome rules shared by the fuzz_*.py properties.

Only `make fuzz` collects tests/fuzz/fuzz_*.py (they do not match pytest's test_*.py
pattern), so CI keeps the bounded examples of tests/. HYBRIDREG_FUZZ_EXAMPLES sets the
examples per property (make fuzz: 10^4).

An outcome is acceptable when it is a ValueError, or a finite result whose `converged`
flag is honest. A hang is caught twice: hypothesis' per-example deadline, and a watchdog
(faulthandler) that dumps every thread's stack and ends the run when an example outlives
HANG_S, which also catches a hang inside C++ that never returns to Python.
"""

from __future__ import annotations

import contextlib
import faulthandler
import os
import re
import sys
import warnings
from datetime import timedelta

import numpy as np
from hybridreg import HybridregWarning
from hypothesis import HealthCheck, settings

EXAMPLES = int(os.environ.get("HYBRIDREG_FUZZ_EXAMPLES", "10000"))
DEADLINE_S = 20.0  # a loaded 2-core machine: generous, a true hang is far longer
HANG_S = 120.0
# Rotation blocks of a result must be rotations to this accuracy.
ROTATION_TOLERANCE = 1e-6

settings.register_profile(
    "fuzz",
    max_examples=EXAMPLES,
    deadline=timedelta(seconds=DEADLINE_S),
    suppress_health_check=list(HealthCheck),
    print_blob=True,
)
settings.load_profile("fuzz")


@contextlib.contextmanager
def guarded():
    """Watchdog against hangs; solver warnings allowed, any other warning an error."""
    faulthandler.dump_traceback_later(HANG_S, exit=True, file=sys.stderr)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            warnings.simplefilter("ignore", HybridregWarning)
            # Known: an NPZ that np.load refuses leaves its file open (reported, pinned by
            # test_unreadable_npz_closes_its_file); fuzz_readers.py ignores it outside too.
            warnings.simplefilter("ignore", ResourceWarning)
            yield
    finally:
        faulthandler.cancel_dump_traceback_later()


def is_rigid(T) -> bool:
    T = np.asarray(T)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        return False
    R = T[:3, :3]
    return (
        np.abs(R.T @ R - np.eye(3)).max() < ROTATION_TOLERANCE
        and np.linalg.det(R) > 0
        and np.array_equal(T[3], [0.0, 0.0, 0.0, 1.0])
    )


def check_registration(reg, n: int) -> None:
    """A Registration is finite and rigid, unless PN honestly says it did not converge."""
    assert isinstance(reg.converged, bool)
    if reg.method.startswith("pn") and not reg.converged:
        return
    for name in "XYZ":
        assert is_rigid(getattr(reg, name)), (name, getattr(reg, name))
    for name in ("rotation_residuals_deg", "translation_residuals"):
        values = np.asarray(getattr(reg, name))
        assert values.shape == (n,) and np.all(np.isfinite(values)), (name, values)
    assert np.isfinite(reg.cost)


# Findings reported to the owners of the code and pinned by an xfail(strict=True) test in
# tests/test_fuzz_regressions.py (named here): (exception type, message regex). They are let
# through, so that one known fault does not stop the search for others; delete an entry
# when its fix lands (the pinned test then XPASSes and fails until its xfail goes too).
KNOWN: dict = {}  # findings not fixed yet: test name -> (exception type, message regex)
found_known: dict = {}


@contextlib.contextmanager
def refusal_allowed():
    """Lets a ValueError (with a message) or a KNOWN finding end the example."""
    try:
        yield
    except ValueError as exc:
        assert str(exc).strip(), "empty ValueError message"
    except Exception as exc:
        for name, (kind, pattern) in KNOWN.items():
            if type(exc) is kind and re.match(pattern, str(exc)):
                found_known[name] = found_known.get(name, 0) + 1
                return
        raise
