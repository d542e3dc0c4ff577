"""hybridreg: registration of a hybrid robot (serial robot + parallel manipulator)
to an external tracker, ``A_i X = Y B_i Z C_i``.

Frames, units and conventions are in the README. Public API:

- :func:`solve_dk`: the closed-form Degradation-Kronecker method.
- :func:`solve_pn`: the purely nonlinear method (Levenberg-Marquardt on Ceres).
- :func:`solve_ax_yb`: the AX = YB sub-problem (Li and Shah Kronecker methods).
- :func:`simulate`: seeded simulated data with ground truth.
- :func:`solve_dk_batch`, :func:`solve_pn_batch`: many problems on C++ threads.
- :func:`load`, :func:`save`: pose files (CSV, NPZ, JSON).
- :func:`analyze_solution`: observability and covariance at any X, Y, Z.
- :func:`report`: a self-contained HTML report (3D chain, residuals, error bars).
- :class:`Registration`, :class:`AxYbSolution`, :class:`Uncertainty`,
  :class:`Observability`: result types.
"""

from hybridreg.batch import solve_dk_batch, solve_pn_batch
from hybridreg.dk import solve_ax_yb, solve_dk
from hybridreg.errors import GaugeWarning, HybridregWarning
from hybridreg.io import Dataset, load, save
from hybridreg.pn import solve_pn
from hybridreg.report import report
from hybridreg.registration import AxYbSolution, Registration
from hybridreg.simulate import Simulation, simulate
from hybridreg.uncertainty import Observability, Uncertainty, analyze_solution

__all__ = [
    "AxYbSolution",
    "Dataset",
    "GaugeWarning",
    "HybridregWarning",
    "Observability",
    "Registration",
    "Simulation",
    "Uncertainty",
    "analyze_solution",
    "load",
    "report",
    "save",
    "simulate",
    "solve_ax_yb",
    "solve_dk",
    "solve_dk_batch",
    "solve_pn",
    "solve_pn_batch",
]
__version__ = "0.1.0"
