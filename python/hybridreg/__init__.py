"""hybridreg: registration of a hybrid robot (serial robot + parallel manipulator)
to an external tracker, ``A_i X = Y B_i Z C_i``.

Frames, units and conventions are in the README. Public API:

- :func:`solve`: the recommended estimator, lock-structure maximum likelihood
  (a Gauss-Newton fit in the core), with error bars and a verdict.
- :func:`solve_pn`: the paper's purely nonlinear method (Levenberg-Marquardt on Ceres).
- :func:`solve_dk`: the paper's closed-form Degradation-Kronecker method.
- :func:`solve_ax_yb`: the AX = YB sub-problem (Li and Shah Kronecker methods).
- :func:`solve_hand_eye`: two devices (hand-eye, A X = Y B), with error bars and a verdict.
- :func:`simulate`: seeded simulated data with ground truth.
- :func:`solve_batch`, :func:`solve_pn_batch`, :func:`solve_dk_batch`: many problems
  on C++ threads.
- :func:`load`, :func:`save`: pose files (CSV, NPZ, JSON).
- :func:`load_streams`: one timestamped log per device (TUM, ethz-asl CSV,
  named columns), paired into measurements by time.
- :func:`suggest_measurements`, :func:`plan_measurements`: which candidate
  poses to measure next.
- :func:`analyze_solution`: observability and covariance at any X, Y, Z.
- :func:`diagnose`, :func:`correct`: which stream is faulty and how (inverted,
  quaternion order, length unit, pairing), and the data with the fix applied.
- :func:`write_report`: a self-contained HTML report (3D chain, residuals, error bars).
- :class:`Registration`, :class:`AxYbSolution`, :class:`Uncertainty`,
  :class:`Observability`, :class:`Verdict`, :class:`Finding`, :class:`Diagnosis`:
  result types (every Registration carries its verdict).
"""

from hybridreg.batch import solve_batch, solve_dk_batch, solve_pn_batch
from hybridreg.diagnosis import Diagnosis, correct, diagnose
from hybridreg.dk import solve_ax_yb, solve_dk
from hybridreg.errors import GaugeWarning, HybridregWarning
from hybridreg.hand_eye import HandEyeRegistration, solve_hand_eye
from hybridreg.io.association import StreamDataset
from hybridreg.io.files import Dataset, load, save
from hybridreg.io.streams import load_streams
from hybridreg.ml import solve
from hybridreg.plan import MeasurementPlan, plan_measurements, suggest_measurements
from hybridreg.pn import solve_pn
from hybridreg.registration import AxYbSolution, Registration
from hybridreg.report import write_report
from hybridreg.simulation import Simulation, simulate
from hybridreg.uncertainty import Observability, Uncertainty, analyze_solution
from hybridreg.verdict import CautionWarning, Finding, UnusableWarning, Verdict

__all__ = [
    "AxYbSolution",
    "CautionWarning",
    "Dataset",
    "Diagnosis",
    "Finding",
    "GaugeWarning",
    "HandEyeRegistration",
    "HybridregWarning",
    "MeasurementPlan",
    "Observability",
    "Registration",
    "Simulation",
    "StreamDataset",
    "Uncertainty",
    "UnusableWarning",
    "Verdict",
    "analyze_solution",
    "correct",
    "diagnose",
    "load",
    "load_streams",
    "plan_measurements",
    "save",
    "simulate",
    "solve",
    "solve_ax_yb",
    "solve_batch",
    "solve_dk",
    "solve_dk_batch",
    "solve_hand_eye",
    "solve_pn",
    "solve_pn_batch",
    "suggest_measurements",
    "write_report",
]
__version__ = "0.1.0"
