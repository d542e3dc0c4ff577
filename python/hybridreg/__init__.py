"""hybridreg: registration of a hybrid robot (serial robot + parallel manipulator)
to an external tracker, ``A_i X = Y B_i Z C_i``.

Frames, units and conventions are in the README. Public API:

- :func:`solve_dk`: the closed-form Degradation-Kronecker method.
- :func:`solve_pn`: the purely nonlinear method (Levenberg-Marquardt on Ceres).
- :func:`solve_ax_yb`: the AX = YB sub-problem (Li and Shah Kronecker methods).
- :func:`simulate`: seeded simulated data with ground truth.
- :func:`load`, :func:`save`: pose files (CSV, NPZ, JSON).
- :class:`Registration`, :class:`AxYbSolution`: result types.
"""

from hybridreg.dk import solve_ax_yb, solve_dk
from hybridreg.errors import GaugeWarning, HybridregWarning
from hybridreg.io import Dataset, load, save
from hybridreg.pn import solve_pn
from hybridreg.registration import AxYbSolution, Registration
from hybridreg.simulate import Simulation, simulate

__all__ = [
    "AxYbSolution",
    "Dataset",
    "GaugeWarning",
    "HybridregWarning",
    "Registration",
    "Simulation",
    "load",
    "save",
    "simulate",
    "solve_ax_yb",
    "solve_dk",
    "solve_pn",
]
__version__ = "0.1.0"
