"""
C++ core of hybridreg (private; use the hybridreg package).
"""
from __future__ import annotations
import collections.abc
import numpy
import numpy.typing
import typing
from . import _testing
__all__: list[str] = ['Analysis', 'AnalysisOptions', 'AnalysisOutcome', 'AxYbMethod', 'AxYbOptions', 'AxYbOutcome', 'AxYbReport', 'AxYbResult', 'DETECT_ROTATION_DEG', 'DETECT_TRANSLATION_FRACTION', 'DkOptions', 'DkOutcome', 'DkResult', 'DkSubproblem', 'GAUGE_ROTATION_DEG', 'GaugeFix', 'GaugeRule', 'GroupConsistency', 'GroupMotion', 'HandEyeOptions', 'HandEyeOutcome', 'HandEyeResult', 'MAX_ANGLE_MISMATCH', 'MAX_FIT_NOISE_RATIO', 'MAX_LENGTH_RATIO', 'MIN_AXIS_SPREAD_DEG', 'MIN_GROUP_SIZE', 'MIN_PLANE_FRACTION', 'MIN_ROTATION_DEG', 'MISLABEL_SCATTER', 'Mislabel', 'MlLoss', 'MlNoiseModel', 'MlOptions', 'MlResult', 'ObservabilityReport', 'PN_DEFAULT_LOSS_SCALE', 'PN_OUTLIER_CHI_SQUARE', 'PnInit', 'PnJacobian', 'PnLinearSolver', 'PnLoss', 'PnMultistartOptions', 'PnOptions', 'PnOutcome', 'PnPipelineOptions', 'PnRegistration', 'PnRegistrationOptions', 'PnResult', 'PnWeighting', 'Residuals', 'StreamNoise', 'TranslationMode', 'UNOBSERVABLE_TOLERANCE', 'UnobservableSubspace', 'VarianceComponents', 'WEAK_AXIS_SPREAD_DEG', 'WEAK_PLANE_FRACTION', 'WEAK_ROTATION_DEG', 'WEAK_SECOND_AXIS_FRACTION', 'WEAK_TOLERANCE', 'Warning', 'WarningKind', 'analyze_solution', 'check_consistency', 'check_measurements', 'check_poses', 'compute_residuals', 'deg_to_frobenius', 'find_mislabels', 'format_indices', 'frobenius_to_deg', 'matrix_to_angle_axis', 'matrix_to_quaternion', 'quaternion_to_matrix', 'rotation_angles_deg', 'rotation_vector_to_matrix', 'solve_ax_yb', 'solve_dk', 'solve_dk_batch', 'solve_hand_eye', 'solve_pn', 'solve_pn_batch']
class AxYbMethod:
    """
    Members:
    
      auto
    
      li
    
      shah
    
      translations
    """
    __members__: typing.ClassVar[dict[str, AxYbMethod]]
    auto: typing.ClassVar[AxYbMethod]
    li: typing.ClassVar[AxYbMethod]
    shah: typing.ClassVar[AxYbMethod]
    translations: typing.ClassVar[AxYbMethod]
    @typing.overload
    def __eq__(self, other: AxYbMethod) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: AxYbMethod) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class TranslationMode:
    """
    Members:
    
      resolve
    
      paper
    """
    __members__: typing.ClassVar[dict[str, TranslationMode]]
    paper: typing.ClassVar[TranslationMode]
    resolve: typing.ClassVar[TranslationMode]
    @typing.overload
    def __eq__(self, other: TranslationMode) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: TranslationMode) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class WarningKind:
    """
    Members:
    
      hybridreg
    
      gauge
    """
    __members__: typing.ClassVar[dict[str, WarningKind]]
    gauge: typing.ClassVar[WarningKind]
    hybridreg: typing.ClassVar[WarningKind]
    @typing.overload
    def __eq__(self, other: WarningKind) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: WarningKind) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class AxYbOptions:
    method: AxYbMethod
    translation: TranslationMode
    def __init__(self) -> None:
        ...
class DkOptions:
    ax_yb: AxYbOptions
    def __init__(self) -> None:
        ...
class Warning:
    @property
    def kind(self) -> WarningKind:
        ...
    @property
    def message(self) -> str:
        ...
class Residuals:
    @property
    def cost(self) -> float:
        ...
    @property
    def rotation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        ...
    @property
    def rotation_deg(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        ...
    @property
    def translation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        ...
class AxYbResult:
    @property
    def X(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def Y(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def cost(self) -> float:
        ...
    @property
    def li_reliable(self) -> bool:
        ...
    @property
    def li_singular_values(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[6, 1]"]:
        ...
    @property
    def method(self) -> AxYbMethod:
        ...
    @property
    def rank_deficiency(self) -> int:
        ...
    @property
    def shah_gap(self) -> float:
        ...
    @property
    def shah_reliable(self) -> bool:
        ...
class AxYbReport:
    @property
    def fields(self) -> dict:
        """
        The solution and message as a dict, keys as hybridreg.AxYbSolution's fields (the method by name).
        """
    @property
    def message(self) -> str:
        ...
    @property
    def solution(self) -> AxYbResult:
        ...
class AxYbOutcome:
    @property
    def report(self) -> AxYbReport:
        ...
    @property
    def solve_time_s(self) -> float:
        ...
    @property
    def warnings(self) -> list[Warning]:
        ...
class DkSubproblem:
    @property
    def group(self) -> str:
        ...
    @property
    def indices(self) -> numpy.typing.NDArray[numpy.int32]:
        ...
    @property
    def solution(self) -> AxYbResult:
        ...
class DkResult:
    @property
    def X(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def Y(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def Z(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def choice(self) -> str:
        ...
    @property
    def selection_cost(self) -> float:
        ...
    @property
    def subproblems(self) -> list[DkSubproblem]:
        ...
class GroupMotion:
    @property
    def axis_spread_deg(self) -> float:
        ...
    @property
    def indices(self) -> tuple:
        ...
    @property
    def kind(self) -> str:
        ...
    @property
    def max_rotation_deg(self) -> float:
        ...
    @property
    def notes(self) -> tuple:
        ...
    @property
    def rotation_extent_deg(self) -> tuple[float, float, float]:
        ...
    @property
    def translation_extent(self) -> tuple[float, float, float]:
        ...
    @property
    def translation_spread(self) -> float:
        ...
class GroupConsistency:
    @property
    def angle_mismatch(self) -> float:
        ...
    @property
    def answer_agrees(self) -> bool:
        ...
    @property
    def answer_noise_deg(self) -> float:
        ...
    @property
    def answer_noise_ratio(self) -> float:
        ...
    @property
    def fit_agrees(self) -> bool:
        ...
    @property
    def fit_noise_deg(self) -> float:
        ...
    @property
    def fit_noise_ratio(self) -> float:
        ...
    @property
    def group(self) -> str:
        ...
    @property
    def invariant_noise_deg(self) -> float:
        ...
    @property
    def length_ratio(self) -> float:
        ...
    @property
    def lengths_agree(self) -> bool:
        ...
    @property
    def motion_deg(self) -> float:
        ...
    @property
    def motions_agree(self) -> bool:
        ...
    @property
    def pairs(self) -> int:
        ...
    @property
    def size(self) -> int:
        ...
class Mislabel:
    @property
    def index(self) -> int:
        ...
    @property
    def label(self) -> str:
        ...
    @property
    def rotation_deg(self) -> float:
        ...
    @property
    def translation(self) -> float:
        ...
class DkOutcome:
    @property
    def consistency(self) -> list[GroupConsistency]:
        ...
    @property
    def fields(self) -> dict:
        """
        hybridreg.Registration's fields as a dict; dk: DkInfo's, its groups and motion as field dicts (AxYbReport.fields, GroupMotion's).
        """
    @property
    def fixed(self) -> str:
        """
        One character per measurement: 'A', 'B', 'C' or ' '.
        """
    @property
    def groups(self) -> list[AxYbReport]:
        ...
    @property
    def message(self) -> str:
        ...
    @property
    def mislabels(self) -> list[Mislabel]:
        ...
    @property
    def motions(self) -> list[GroupMotion]:
        ...
    @property
    def residuals(self) -> Residuals:
        ...
    @property
    def result(self) -> DkResult:
        ...
    @property
    def solve_time_s(self) -> float:
        ...
    @property
    def warnings(self) -> list[Warning]:
        ...
class HandEyeOptions:
    closed_form: AxYbOptions
    refine: bool
    def __init__(self) -> None:
        ...
    @property
    def max_iterations(self) -> int:
        ...
    @max_iterations.setter
    def max_iterations(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_weight_passes(self) -> int:
        ...
    @max_weight_passes.setter
    def max_weight_passes(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
class HandEyeResult:
    @property
    def X(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def Y(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def converged(self) -> bool:
        ...
    @property
    def covariance(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[12, 12]"]:
        ...
    @property
    def covariance_ok(self) -> bool:
        ...
    @property
    def iterations(self) -> int:
        ...
    @property
    def refined(self) -> bool:
        ...
    @property
    def rotation_noise_deg(self) -> float:
        ...
    @property
    def translation_noise(self) -> float:
        ...
class HandEyeOutcome:
    @property
    def closed_form(self) -> AxYbReport:
        ...
    @property
    def consistency(self) -> list[GroupConsistency]:
        ...
    @property
    def message(self) -> str:
        ...
    @property
    def residuals(self) -> Residuals:
        ...
    @property
    def result(self) -> HandEyeResult:
        ...
    @property
    def solve_time_s(self) -> float:
        ...
    @property
    def warnings(self) -> list[Warning]:
        ...
class PnLoss:
    """
    Members:
    
      none
    
      huber
    
      cauchy
    
      soft_l1
    """
    __members__: typing.ClassVar[dict[str, PnLoss]]
    cauchy: typing.ClassVar[PnLoss]
    huber: typing.ClassVar[PnLoss]
    none: typing.ClassVar[PnLoss]
    soft_l1: typing.ClassVar[PnLoss]
    @typing.overload
    def __eq__(self, other: PnLoss) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: PnLoss) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class GaugeRule:
    """
    Members:
    
      keep
    
      min_norm
    
      prior_t_X
    
      prior_t_Z
    """
    __members__: typing.ClassVar[dict[str, GaugeRule]]
    keep: typing.ClassVar[GaugeRule]
    min_norm: typing.ClassVar[GaugeRule]
    prior_t_X: typing.ClassVar[GaugeRule]
    prior_t_Z: typing.ClassVar[GaugeRule]
    @typing.overload
    def __eq__(self, other: GaugeRule) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: GaugeRule) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class AnalysisOptions:
    automatic_weights: bool
    loss: PnLoss
    rule: GaugeRule
    def __init__(self) -> None:
        ...
    @property
    def loss_scale(self) -> float:
        ...
    @loss_scale.setter
    def loss_scale(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_reweightings(self) -> int:
        ...
    @max_reweightings.setter
    def max_reweightings(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def prior(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @prior.setter
    def prior(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"]) -> None:
        ...
    @property
    def sigma_rot(self) -> float:
        ...
    @sigma_rot.setter
    def sigma_rot(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def sigma_trans(self) -> float:
        ...
    @sigma_trans.setter
    def sigma_trans(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def w_rot(self) -> float:
        ...
    @w_rot.setter
    def w_rot(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def w_trans(self) -> float:
        ...
    @w_trans.setter
    def w_trans(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def weight_tolerance(self) -> float:
        ...
    @weight_tolerance.setter
    def weight_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class GaugeFix:
    @property
    def X(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def Y(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def Z(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def applied(self) -> bool:
        ...
    @property
    def initial_objective(self) -> float:
        ...
    @property
    def mean_rotation_c(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 3]"]:
        ...
    @property
    def objective(self) -> float:
        ...
    @property
    def shift(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
class UnobservableSubspace:
    @property
    def directions(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[18, n]"]:
        ...
    @property
    def fixed_by_rule(self) -> bool:
        ...
    @property
    def kind(self) -> str:
        ...
    @property
    def rotation_spread_deg(self) -> float:
        ...
    @property
    def singular_values(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        ...
class Analysis:
    @property
    def column_scale(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[18, 1]"]:
        ...
    @property
    def condition_number(self) -> float:
        ...
    @property
    def covariance(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[18, 18]"]:
        ...
    @property
    def determined_condition_number(self) -> float:
        ...
    @property
    def determined_singular_values(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        ...
    @property
    def objective(self) -> float:
        ...
    @property
    def rank_deficiency(self) -> int:
        ...
    @property
    def redundancy_rot(self) -> float:
        ...
    @property
    def redundancy_trans(self) -> float:
        ...
    @property
    def sigma_rot(self) -> float:
        ...
    @property
    def sigma_trans(self) -> float:
        ...
    @property
    def singular_values(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[18, 1]"]:
        ...
    @property
    def standard_deviation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[18, 1]"]:
        ...
    @property
    def unobservable(self) -> list[UnobservableSubspace]:
        ...
    @property
    def weak_directions(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[18, n]"]:
        ...
    @property
    def weak_singular_values(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        ...
class ObservabilityReport:
    @property
    def descriptions(self) -> list[str]:
        ...
    @property
    def gauge_warning(self) -> str:
        ...
    @property
    def message(self) -> str:
        ...
    @property
    def tool_gauge(self) -> bool:
        ...
    @property
    def weak(self) -> list[str]:
        ...
class AnalysisOutcome:
    @property
    def analysis(self) -> Analysis:
        ...
    @property
    def observability(self) -> ObservabilityReport:
        ...
    @property
    def w_rot(self) -> float:
        ...
    @property
    def w_trans(self) -> float:
        ...
class MlNoiseModel:
    """
    Members:
    
      absolute
    
      relative
    """
    __members__: typing.ClassVar[dict[str, MlNoiseModel]]
    absolute: typing.ClassVar[MlNoiseModel]
    relative: typing.ClassVar[MlNoiseModel]
    @typing.overload
    def __eq__(self, other: MlNoiseModel) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: MlNoiseModel) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class MlLoss:
    """
    Members:
    
      auto
    
      none
    
      cauchy
    """
    __members__: typing.ClassVar[dict[str, MlLoss]]
    auto: typing.ClassVar[MlLoss]
    cauchy: typing.ClassVar[MlLoss]
    none: typing.ClassVar[MlLoss]
    @typing.overload
    def __eq__(self, other: MlLoss) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: MlLoss) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class StreamNoise:
    @typing.overload
    def __init__(self) -> None:
        ...
    @typing.overload
    def __init__(self, rotation_deg: typing.SupportsFloat | typing.SupportsIndex = 0.0, translation: typing.SupportsFloat | typing.SupportsIndex = 0.0, proportion: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> None:
        ...
    @property
    def proportion(self) -> float:
        ...
    @proportion.setter
    def proportion(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def rotation_deg(self) -> float:
        ...
    @rotation_deg.setter
    def rotation_deg(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def translation(self) -> float:
        ...
    @translation.setter
    def translation(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class MlOptions:
    loss: MlLoss
    noise_given: bool
    noise_model: MlNoiseModel
    def __init__(self) -> None:
        ...
    @property
    def loss_scale(self) -> float:
        ...
    @loss_scale.setter
    def loss_scale(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_iterations(self) -> int:
        ...
    @max_iterations.setter
    def max_iterations(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def noise(self) -> typing.Annotated[list[StreamNoise], "FixedSize(3)"]:
        ...
    @noise.setter
    def noise(self, arg0: typing.Annotated[collections.abc.Sequence[StreamNoise], "FixedSize(3)"]) -> None:
        ...
class MlResult:
    @property
    def X(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def Y(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def Z(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def converged(self) -> bool:
        ...
    @property
    def covariance(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[18, 18]"]:
        ...
    @property
    def group_labels(self) -> str:
        ...
    @property
    def group_poses(self) -> list[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]]:
        ...
    @property
    def iterations(self) -> int:
        ...
    @property
    def message(self) -> str:
        ...
    @property
    def noise(self) -> typing.Annotated[list[StreamNoise], "FixedSize(3)"]:
        ...
    @property
    def noise_floored(self) -> typing.Annotated[list[bool], "FixedSize(3)"]:
        ...
    @property
    def noise_iterations(self) -> int:
        ...
    @property
    def objective(self) -> float:
        ...
    @property
    def outliers(self) -> list[int]:
        ...
    @property
    def repeated(self) -> typing.Annotated[list[bool], "FixedSize(3)"]:
        ...
    @property
    def robust(self) -> bool:
        ...
    @property
    def solves(self) -> int:
        ...
    @property
    def test_dof(self) -> typing.Annotated[numpy.typing.NDArray[numpy.int32], "[m, 1]"]:
        ...
    @property
    def test_statistic(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        ...
class PnWeighting:
    """
    Members:
    
      fixed
    
      auto
    """
    __members__: typing.ClassVar[dict[str, PnWeighting]]
    auto: typing.ClassVar[PnWeighting]
    fixed: typing.ClassVar[PnWeighting]
    @typing.overload
    def __eq__(self, other: PnWeighting) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: PnWeighting) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class PnLinearSolver:
    """
    Members:
    
      dense_normal_cholesky
    
      dense_qr
    """
    __members__: typing.ClassVar[dict[str, PnLinearSolver]]
    dense_normal_cholesky: typing.ClassVar[PnLinearSolver]
    dense_qr: typing.ClassVar[PnLinearSolver]
    @typing.overload
    def __eq__(self, other: PnLinearSolver) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: PnLinearSolver) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class PnJacobian:
    """
    Members:
    
      analytic
    
      autodiff
    """
    __members__: typing.ClassVar[dict[str, PnJacobian]]
    analytic: typing.ClassVar[PnJacobian]
    autodiff: typing.ClassVar[PnJacobian]
    @typing.overload
    def __eq__(self, other: PnJacobian) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: PnJacobian) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class PnInit:
    """
    Members:
    
      dk
    
      multistart
    
      given
    """
    __members__: typing.ClassVar[dict[str, PnInit]]
    dk: typing.ClassVar[PnInit]
    given: typing.ClassVar[PnInit]
    multistart: typing.ClassVar[PnInit]
    @typing.overload
    def __eq__(self, other: PnInit) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: PnInit) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class PnOptions:
    jacobian: PnJacobian
    linear_solver: PnLinearSolver
    loss: PnLoss
    def __init__(self) -> None:
        ...
    @property
    def function_tolerance(self) -> float:
        ...
    @function_tolerance.setter
    def function_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def gradient_tolerance(self) -> float:
        ...
    @gradient_tolerance.setter
    def gradient_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def loss_scale(self) -> float:
        ...
    @loss_scale.setter
    def loss_scale(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_iterations(self) -> int:
        ...
    @max_iterations.setter
    def max_iterations(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_polish_steps(self) -> int:
        ...
    @max_polish_steps.setter
    def max_polish_steps(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def num_threads(self) -> int:
        ...
    @num_threads.setter
    def num_threads(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def parameter_tolerance(self) -> float:
        ...
    @parameter_tolerance.setter
    def parameter_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def w_rot(self) -> float:
        ...
    @w_rot.setter
    def w_rot(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def w_trans(self) -> float:
        ...
    @w_trans.setter
    def w_trans(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class PnMultistartOptions:
    def __init__(self) -> None:
        ...
    @property
    def agreement_tolerance(self) -> float:
        ...
    @agreement_tolerance.setter
    def agreement_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_starts(self) -> int:
        ...
    @max_starts.setter
    def max_starts(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def min_agreeing(self) -> int:
        ...
    @min_agreeing.setter
    def min_agreeing(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def seed(self) -> int:
        ...
    @seed.setter
    def seed(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def translation_range(self) -> float:
        ...
    @translation_range.setter
    def translation_range(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class PnRegistrationOptions:
    multistart: PnMultistartOptions
    solve: PnOptions
    weighting: PnWeighting
    def __init__(self) -> None:
        ...
    @property
    def max_reweightings(self) -> int:
        ...
    @max_reweightings.setter
    def max_reweightings(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def weight_tolerance(self) -> float:
        ...
    @weight_tolerance.setter
    def weight_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class PnPipelineOptions:
    draw_seed: bool
    gauge_rule: GaugeRule
    init: PnInit
    ml: bool
    ml_options: MlOptions
    registration: PnRegistrationOptions
    require_dk: bool
    def __init__(self) -> None:
        ...
    @property
    def gauge_prior(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        ...
    @gauge_prior.setter
    def gauge_prior(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"]) -> None:
        ...
class PnResult:
    @property
    def X(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def Y(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def Z(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def converged(self) -> bool:
        ...
    @property
    def final_cost(self) -> float:
        ...
    @property
    def gradient_after_polish(self) -> float:
        ...
    @property
    def gradient_before_polish(self) -> float:
        ...
    @property
    def initial_cost(self) -> float:
        ...
    @property
    def iterations(self) -> int:
        ...
    @property
    def message(self) -> str:
        ...
    @property
    def polish_steps(self) -> int:
        ...
class VarianceComponents:
    @property
    def rank_deficiency(self) -> int:
        ...
    @property
    def redundancy_rot(self) -> float:
        ...
    @property
    def redundancy_trans(self) -> float:
        ...
    @property
    def sigma_rot(self) -> float:
        ...
    @property
    def sigma_trans(self) -> float:
        ...
class PnRegistration:
    @property
    def X(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def Y(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def Z(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def agreeing(self) -> int:
        ...
    @property
    def converged(self) -> bool:
        ...
    @property
    def cost(self) -> float:
        ...
    @property
    def initial_cost(self) -> float:
        ...
    @property
    def initial_objective(self) -> float:
        ...
    @property
    def iterations(self) -> int:
        ...
    @property
    def loss_scale(self) -> float:
        ...
    @property
    def message(self) -> str:
        ...
    @property
    def multistart_iterations(self) -> int:
        ...
    @property
    def objective(self) -> float:
        ...
    @property
    def outliers(self) -> list[int]:
        ...
    @property
    def polish_steps(self) -> int:
        ...
    @property
    def reweightings(self) -> int:
        ...
    @property
    def sigmas(self) -> VarianceComponents:
        ...
    @property
    def solves(self) -> int:
        ...
    @property
    def standardized(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        ...
    @property
    def standardized_rotation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        ...
    @property
    def standardized_translation(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        ...
    @property
    def start_objectives(self) -> list[float]:
        ...
    @property
    def starts(self) -> int:
        ...
    @property
    def translation_range(self) -> float:
        ...
    @property
    def w_rot(self) -> float:
        ...
    @property
    def w_trans(self) -> float:
        ...
    @property
    def weights_converged(self) -> bool:
        ...
class PnOutcome:
    @property
    def X(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def Y(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def Z(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"]:
        ...
    @property
    def analysis(self) -> AnalysisOutcome:
        ...
    @property
    def analysis_time_s(self) -> float:
        ...
    @property
    def consistency(self) -> list[GroupConsistency]:
        ...
    @property
    def dk(self) -> DkOutcome:
        ...
    @property
    def fixed(self) -> str:
        ...
    @property
    def gauge(self) -> GaugeFix:
        ...
    @property
    def has_dk(self) -> bool:
        ...
    @property
    def has_ml(self) -> bool:
        ...
    @property
    def init(self) -> PnInit:
        ...
    @property
    def init_reason(self) -> str:
        ...
    @property
    def init_time_s(self) -> float:
        ...
    @property
    def message(self) -> str:
        ...
    @property
    def mislabels(self) -> list[Mislabel]:
        ...
    @property
    def ml(self) -> MlResult:
        ...
    @property
    def objective(self) -> float:
        ...
    @property
    def pipeline_time_s(self) -> float:
        ...
    @property
    def registration(self) -> PnRegistration:
        ...
    @property
    def residuals(self) -> Residuals:
        ...
    @property
    def seed(self) -> int:
        ...
    @property
    def solve_time_s(self) -> float:
        ...
    @property
    def warnings(self) -> list[Warning]:
        ...
def analyze_solution(A: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], B: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], C: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], X: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], Y: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], Z: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], options: AnalysisOptions, fixed: collections.abc.Sequence[str] | None = None) -> AnalysisOutcome:
    """
    The analysis pipeline at X, Y, Z: checks, weights (estimated when automatic), observability, covariance and their words.
    """
def check_consistency(A: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], B: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], C: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], fixed: collections.abc.Sequence[str] | None) -> tuple[list[GroupConsistency], str]:
    """
    The model-free consistency checks of each lock group (consistency.hpp), each group's A X = Y B fit solved here, and the labels used (detected when fixed is None).
    """
def check_measurements(A: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], B: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], C: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], fixed: collections.abc.Sequence[str] | None, detect: bool) -> tuple[numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.float64], str]:
    """
    The checks of every solve: checked (n, 4, 4) copies of A, B, C and the labels (one character per measurement, ' ' for none; detected when fixed is None and detect).
    """
def check_poses(name: str, poses: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> numpy.typing.NDArray[numpy.float64]:
    """
    A checked (n, 4, 4) copy of poses; messages name them `name`.
    """
def compute_residuals(A: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], B: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], C: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], X: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[4, 4]"], Y: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[4, 4]"], Z: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[4, 4]"]) -> Residuals:
    """
    Per-measurement residuals and the eq. (10) cost.
    """
def deg_to_frobenius(deg: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
    """
    The inverse of frobenius_to_deg (flat).
    """
def find_mislabels(A: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], B: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], C: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], fixed: collections.abc.Sequence[str]) -> list[Mislabel]:
    """
    The measurements whose locked reading the data contradict (consistency.hpp).
    """
def format_indices(indices: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex]) -> str:
    """
    Sorted indices as runs, e.g. '0-9, 12, 15-17' (as the core's messages write them).
    """
def frobenius_to_deg(r: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
    """
    ||R_1 - R_2||_F as the angle between the rotations, degrees (flat).
    """
def matrix_to_angle_axis(R: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> tuple[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"], typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 3]"]]:
    """
    Angles (n,) in [0, pi] and unit axes (n, 3) of (n, 3, 3) rotations.
    """
def matrix_to_quaternion(R: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 4]"]:
    """
    Unit quaternions (w, x, y, z), w >= 0, of (n, 3, 3) rotations (Shepperd).
    """
def quaternion_to_matrix(q: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> numpy.typing.NDArray[numpy.float64]:
    """
    Rotations (n, 3, 3) of (n, 4) quaternions (w, x, y, z).
    """
def rotation_angles_deg(R0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], R: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
    """
    Geodesic angles (degrees) between R0[k] and R[k] ((1, 3, 3) stacks broadcast).
    """
def rotation_vector_to_matrix(v: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> numpy.typing.NDArray[numpy.float64]:
    """
    Rotations (n, 3, 3) of (n, 3) rotation vectors in radians (Rodrigues).
    """
def solve_ax_yb(A: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], B: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], options: AxYbOptions) -> AxYbOutcome:
    """
    The AX=YB pipeline: checks, solve, message and warnings.
    """
def solve_dk(A: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], B: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], C: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], fixed: collections.abc.Sequence[str] | None, options: DkOptions) -> DkOutcome:
    """
    The D-K pipeline: checks, lock groups (detected when fixed is None), their motion, solve, residuals, message and warnings.
    """
def solve_dk_batch(A: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], B: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], C: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], fixed: collections.abc.Sequence[collections.abc.Sequence[str]], options: DkOptions, num_threads: typing.SupportsInt | typing.SupportsIndex) -> list[DkOutcome]:
    """
    solve_dk for each problem of (k, n, 4, 4) stacks (fixed: empty, or one label list per problem) on num_threads std::threads (0: hardware concurrency).
    """
def solve_hand_eye(A: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], B: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], options: HandEyeOptions) -> HandEyeOutcome:
    """
    Hand-eye A X = Y B: checks, closed form, the data's consistency, the weighted fit, its covariance, residuals, message and warnings.
    """
def solve_pn(A: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], B: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], C: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], fixed: collections.abc.Sequence[str] | None, options: PnPipelineOptions, X0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None = None, Y0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None = None, Z0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64] | None = None) -> PnOutcome:
    """
    The PN pipeline: checks, lock groups, the start (D-K, multistart or X0, Y0, Z0), PN with reweighting, the gauge rule, the analysis, residuals, message and warnings.
    """
def solve_pn_batch(A: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], B: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], C: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], fixed: collections.abc.Sequence[collections.abc.Sequence[str]], options: PnPipelineOptions, num_threads: typing.SupportsInt | typing.SupportsIndex) -> list[PnOutcome]:
    """
    solve_pn for each problem of (k, n, 4, 4) stacks on num_threads std::threads.
    """
DETECT_ROTATION_DEG: float = 2.0
DETECT_TRANSLATION_FRACTION: float = 0.02
GAUGE_ROTATION_DEG: float = 1.0
MAX_ANGLE_MISMATCH: float = 0.15
MAX_FIT_NOISE_RATIO: float = 12.0
MAX_LENGTH_RATIO: float = 2.0
MIN_AXIS_SPREAD_DEG: float = 1.0
MIN_GROUP_SIZE: int = 3
MIN_PLANE_FRACTION: float = 0.02
MIN_ROTATION_DEG: float = 1.0
MISLABEL_SCATTER: float = 10.0
PN_DEFAULT_LOSS_SCALE: float = 3.5484810269778
PN_OUTLIER_CHI_SQUARE: float = 22.457744484825323
UNOBSERVABLE_TOLERANCE: float = 1e-05
WEAK_AXIS_SPREAD_DEG: float = 5.0
WEAK_PLANE_FRACTION: float = 0.1
WEAK_ROTATION_DEG: float = 5.0
WEAK_SECOND_AXIS_FRACTION: float = 0.05
WEAK_TOLERANCE: float = 0.001
