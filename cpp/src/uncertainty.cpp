// Observability, gauge fixing and covariance at a solution of
// A_i X = Y B_i Z C_i; conventions in uncertainty.hpp.
//
// Reference: the covariance is the usual first-order one of a weighted
// least-squares estimate, cov = N^+ J^T W S W J N^+ (e.g. Hartley and
// Zisserman, Multiple View Geometry, 2nd ed., Sec. 5.2); a gauge fixed by a
// rule is handled as a minimal constraint, the covariance moved onto it by
// the oblique projector I - G (D G)^-1 D (Triggs et al., Bundle Adjustment -
// A Modern Synthesis, Sec. 9; geodesy's S-transformation).

#include "hybridreg/uncertainty.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "hybridreg/validate.hpp"

namespace hybridreg {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kRows = 12;  // residual rows per measurement
using BlockJacobian = Eigen::Matrix<double, kRows, kTangentSize>;
using BlockResidual = Eigen::Matrix<double, kRows, 1>;

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v(2), v(1), v(2), 0.0, -v(0), -v(1), v(0), 0.0;
  return m;
}

// Row-major vec of a 3x3 matrix, the order of the residual rows.
Eigen::Matrix<double, 9, 1> Vec(const Eigen::Matrix3d& m) {
  Eigen::Matrix<double, 9, 1> v;
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) v(3 * row + col) = m(row, col);
  }
  return v;
}

// Residual and Jacobian of measurement i (weighted), columns as the tangent
// space: phi_X, rho_X, phi_Y, rho_Y, phi_Z, rho_Z.
void LinearizeMeasurement(const Pose& a, const Pose& b, const Pose& c, const Pose& x,
                          const Pose& y, const Pose& z, double w_rot, double w_trans,
                          BlockResidual* residual, BlockJacobian* jacobian) {
  const Eigen::Matrix3d r_a = a.topLeftCorner<3, 3>();
  const Eigen::Matrix3d r_b = b.topLeftCorner<3, 3>();
  const Eigen::Matrix3d r_c = c.topLeftCorner<3, 3>();
  const Eigen::Matrix3d r_x = x.topLeftCorner<3, 3>();
  const Eigen::Matrix3d r_y = y.topLeftCorner<3, 3>();
  const Eigen::Matrix3d r_z = z.topLeftCorner<3, 3>();
  const Eigen::Vector3d t_a = a.topRightCorner<3, 1>();
  const Eigen::Vector3d t_b = b.topRightCorner<3, 1>();
  const Eigen::Vector3d t_c = c.topRightCorner<3, 1>();
  const Eigen::Vector3d t_x = x.topRightCorner<3, 1>();
  const Eigen::Vector3d t_y = y.topRightCorner<3, 1>();
  const Eigen::Vector3d t_z = z.topRightCorner<3, 1>();

  // Rotations tool -> tracker through the marker (R_A R_X), and flange ->
  // tracker, platform -> tracker through the robot (R_Y R_B, R_Y R_B R_Z).
  const Eigen::Matrix3d tracker_from_tool_marker = r_a * r_x;
  const Eigen::Matrix3d tracker_from_flange = r_y * r_b;
  const Eigen::Matrix3d tracker_from_platform = tracker_from_flange * r_z;
  const Eigen::Vector3d flange_point = r_z * t_c + t_z;     // R_Z t_C + t_Z
  const Eigen::Vector3d base_point = r_b * flange_point + t_b;

  residual->head<9>() = w_rot * Vec(tracker_from_tool_marker - tracker_from_platform * r_c);
  residual->tail<3>() = w_trans * (r_a * t_x + t_a - r_y * base_point - t_y);

  jacobian->setZero();
  for (int k = 0; k < 3; ++k) {
    const Eigen::Matrix3d e = Skew(Eigen::Vector3d::Unit(k));
    // R_X Exp(phi): d(R_A R_X) = R_A R_X [e_k]x.
    jacobian->block<9, 1>(0, k) = w_rot * Vec(tracker_from_tool_marker * e);
    // R_Y Exp(phi): d(R_Y R_B R_Z R_C) = R_Y [e_k]x R_B R_Z R_C.
    jacobian->block<9, 1>(0, 6 + k) = -w_rot * Vec(r_y * e * r_b * r_z * r_c);
    // R_Z Exp(phi): d(...) = R_Y R_B R_Z [e_k]x R_C.
    jacobian->block<9, 1>(0, 12 + k) = -w_rot * Vec(tracker_from_platform * e * r_c);
  }
  jacobian->block<3, 3>(9, 3) = w_trans * r_a;
  jacobian->block<3, 3>(9, 6) = w_trans * r_y * Skew(base_point);
  jacobian->block<3, 3>(9, 9) = -w_trans * Eigen::Matrix3d::Identity();
  jacobian->block<3, 3>(9, 12) = w_trans * tracker_from_platform * Skew(t_c);
  jacobian->block<3, 3>(9, 15) = -w_trans * tracker_from_flange;
}

bool IsPositive(double value) { return std::isfinite(value) && value > 0.0; }

void CheckInputs(const Poses& A, const Poses& B, const Poses& C, const Pose& X, const Pose& Y,
                 const Pose& Z, double w_rot, double w_trans) {
  ValidateSameLength(A, B, C);
  if (A.empty()) throw std::invalid_argument("the analysis needs at least one measurement, got 0");
  ValidatePoses("A", A);
  ValidatePoses("B", B);
  ValidatePoses("C", C);
  ValidatePoses("X", Poses{X});
  ValidatePoses("Y", Poses{Y});
  ValidatePoses("Z", Poses{Z});
  if (!IsPositive(w_rot) || !IsPositive(w_trans)) {
    throw std::invalid_argument("w_rot and w_trans must be positive and finite, got " +
                                std::to_string(w_rot) + ", " + std::to_string(w_trans));
  }
}

void CheckOptions(const AnalysisOptions& options) {
  if (options.loss != PnLoss::kNone && !IsPositive(options.loss_scale)) {
    throw std::invalid_argument("loss_scale must be positive and finite, got " +
                                std::to_string(options.loss_scale));
  }
  if (!std::isfinite(options.sigma_rot) || !std::isfinite(options.sigma_trans)) {
    throw std::invalid_argument("sigma_rot and sigma_trans must be finite");
  }
  if (!options.prior.allFinite()) throw std::invalid_argument("the gauge prior must be finite");
}

// rho(s) and rho'(s) of Ceres' losses, s the squared residual norm.
void EvaluateLoss(PnLoss loss, double scale, double s, double* rho, double* derivative) {
  const double b = scale * scale;
  switch (loss) {
    case PnLoss::kNone:
      *rho = s;
      *derivative = 1.0;
      return;
    case PnLoss::kHuber:
      if (s <= b) {
        *rho = s;
        *derivative = 1.0;
      } else {
        const double root = std::sqrt(s);
        *rho = 2.0 * scale * root - b;
        *derivative = scale / root;
      }
      return;
    case PnLoss::kCauchy:
      *rho = b * std::log1p(s / b);
      *derivative = 1.0 / (1.0 + s / b);
      return;
    case PnLoss::kSoftL1: {
      const double root = std::sqrt(1.0 + s / b);
      *rho = 2.0 * b * (root - 1.0);
      *derivative = 1.0 / root;
      return;
    }
  }
  throw std::invalid_argument("unknown loss");
}

// The linearization with each measurement's rows scaled by sqrt(rho'(s_i))
// (iteratively reweighted least squares at this point), and the objective.
struct WeightedSystem {
  Eigen::MatrixXd jacobian;    // 12 n x 18
  Eigen::VectorXd residuals;   // 12 n
  Eigen::VectorXd irls;        // rho'(s_i) per measurement
  double objective = 0.0;      // sum_i rho(s_i)
};

WeightedSystem BuildSystem(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                           const Pose& Y, const Pose& Z, const AnalysisOptions& options) {
  const Eigen::Index n = static_cast<Eigen::Index>(A.size());
  WeightedSystem system;
  system.jacobian.resize(kRows * n, kTangentSize);
  system.residuals.resize(kRows * n);
  system.irls.resize(n);
  BlockResidual r;
  BlockJacobian j;
  for (Eigen::Index i = 0; i < n; ++i) {
    LinearizeMeasurement(A[i], B[i], C[i], X, Y, Z, options.w_rot, options.w_trans, &r, &j);
    double rho = 0.0;
    double derivative = 1.0;
    EvaluateLoss(options.loss, options.loss_scale, r.squaredNorm(), &rho, &derivative);
    system.objective += rho;
    system.irls(i) = derivative;
    const double root = std::sqrt(derivative);
    system.jacobian.middleRows<kRows>(kRows * i) = root * j;
    system.residuals.segment<kRows>(kRows * i) = root * r;
  }
  return system;
}

double Objective(const Poses& A, const Poses& B, const Poses& C, const Pose& X, const Pose& Y,
                 const Pose& Z, const AnalysisOptions& options) {
  double objective = 0.0;
  BlockResidual r;
  BlockJacobian j;
  for (std::size_t i = 0; i < A.size(); ++i) {
    LinearizeMeasurement(A[i], B[i], C[i], X, Y, Z, options.w_rot, options.w_trans, &r, &j);
    double rho = 0.0;
    double derivative = 1.0;
    EvaluateLoss(options.loss, options.loss_scale, r.squaredNorm(), &rho, &derivative);
    objective += rho;
  }
  return objective;
}

// Column norms of J, with 1 for an all-zero column.
TangentVector ColumnScale(const Eigen::MatrixXd& jacobian) {
  TangentVector scale = jacobian.colwise().norm().transpose();
  for (int k = 0; k < kTangentSize; ++k) {
    if (!(scale(k) > 0.0) || !std::isfinite(scale(k))) scale(k) = 1.0;
  }
  return scale;
}

// An 18 x 18 R with R^T R = M^T M (M has 18 columns), from a QR of M.
TangentMatrix SquareRoot(const Eigen::MatrixXd& m) {
  TangentMatrix r = TangentMatrix::Zero();
  if (m.rows() >= kTangentSize) {
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(m);
    r = qr.matrixQR().topRows<kTangentSize>().triangularView<Eigen::Upper>();
  } else {
    r.topRows(m.rows()) = m;
  }
  return r;
}

// Orthonormal basis of the null space of m (rows x cols), rank decided
// relative to the largest singular value.
Eigen::MatrixXd NullSpace(const Eigen::MatrixXd& m, double relative_tolerance) {
  const Eigen::Index cols = m.cols();
  if (m.rows() == 0) return Eigen::MatrixXd::Identity(cols, cols);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(m, Eigen::ComputeFullV);
  const Eigen::VectorXd& values = svd.singularValues();
  const double largest = values.size() > 0 ? values(0) : 0.0;
  Eigen::Index rank = 0;
  for (Eigen::Index k = 0; k < values.size(); ++k) {
    if (values(k) > relative_tolerance * largest && values(k) > 0.0) ++rank;
  }
  return svd.matrixV().rightCols(cols - rank);
}

const Gauge* FindGauge(const std::vector<Gauge>& gauges, GaugeKind kind) {
  for (const Gauge& gauge : gauges) {
    if (gauge.kind == kind) return &gauge;
  }
  return nullptr;
}

// The tool-gauge shift s (tool frame) that makes options.rule hold at X, Z.
Eigen::Vector3d RuleShift(const AnalysisOptions& options, const Eigen::Matrix3d& mean_rotation_c,
                          const Pose& X, const Pose& Z) {
  const Eigen::Matrix3d r_x = X.topLeftCorner<3, 3>();
  const Eigen::Matrix3d m = Z.topLeftCorner<3, 3>() * mean_rotation_c;  // R_Z R_C0
  const Eigen::Vector3d t_x = X.topRightCorner<3, 1>();
  const Eigen::Vector3d t_z = Z.topRightCorner<3, 1>();
  switch (options.rule) {
    case GaugeRule::kKeep: return Eigen::Vector3d::Zero();
    case GaugeRule::kMinimumNorm: return -0.5 * (r_x.transpose() * t_x + m.transpose() * t_z);
    case GaugeRule::kPriorX: return r_x.transpose() * (options.prior - t_x);
    case GaugeRule::kPriorZ: return m.transpose() * (options.prior - t_z);
  }
  throw std::invalid_argument("unknown gauge rule");
}

void ShiftToolGauge(const Eigen::Vector3d& s, const Eigen::Matrix3d& mean_rotation_c, Pose* X,
                    Pose* Z) {
  X->topRightCorner<3, 1>() += X->topLeftCorner<3, 3>() * s;
  Z->topRightCorner<3, 1>() += Z->topLeftCorner<3, 3>() * (mean_rotation_c * s);
}

// Jacobian (3 x 18, natural units) of the rule's constraint c(x) = 0.
Eigen::Matrix<double, 3, kTangentSize> RuleConstraint(const AnalysisOptions& options,
                                                      const Eigen::Matrix3d& mean_rotation_c,
                                                      const Pose& X, const Pose& Z) {
  Eigen::Matrix<double, 3, kTangentSize> d = Eigen::Matrix<double, 3, kTangentSize>::Zero();
  const Eigen::Matrix3d r_x = X.topLeftCorner<3, 3>();
  const Eigen::Matrix3d r_z = Z.topLeftCorner<3, 3>();
  switch (options.rule) {
    case GaugeRule::kKeep: break;
    case GaugeRule::kMinimumNorm: {
      // c = R_X^T t_X + (R_Z R_C0)^T t_Z; with R Exp(phi),
      // d(R^T t) = [R^T t]x phi.
      const Eigen::Vector3d u = r_x.transpose() * X.topRightCorner<3, 1>();
      const Eigen::Vector3d w = r_z.transpose() * Z.topRightCorner<3, 1>();
      d.block<3, 3>(0, 0) = Skew(u);
      d.block<3, 3>(0, 3) = r_x.transpose();
      d.block<3, 3>(0, 12) = mean_rotation_c.transpose() * Skew(w);
      d.block<3, 3>(0, 15) = (r_z * mean_rotation_c).transpose();
      break;
    }
    case GaugeRule::kPriorX: d.block<3, 3>(0, 3).setIdentity(); break;
    case GaugeRule::kPriorZ: d.block<3, 3>(0, 15).setIdentity(); break;
  }
  return d;
}

double Median(Eigen::VectorXd values) {
  const Eigen::Index n = values.size();
  double* begin = values.data();
  std::nth_element(begin, begin + n / 2, begin + n);
  const double upper = begin[n / 2];
  if (n % 2 == 1) return upper;
  return 0.5 * (upper + *std::max_element(begin, begin + n / 2));
}

std::string GaugeName(GaugeKind kind) {
  switch (kind) {
    case GaugeKind::kTool: return "tool";
    case GaugeKind::kBase: return "base";
    case GaugeKind::kTracker: return "tracker";
  }
  return "unknown";
}

}  // namespace

Linearization LinearizeHybrid(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                              const Pose& Y, const Pose& Z, double w_rot, double w_trans) {
  CheckInputs(A, B, C, X, Y, Z, w_rot, w_trans);
  AnalysisOptions options;
  options.w_rot = w_rot;
  options.w_trans = w_trans;
  WeightedSystem system = BuildSystem(A, B, C, X, Y, Z, options);
  Linearization result;
  result.residuals = std::move(system.residuals);
  result.jacobian = std::move(system.jacobian);
  return result;
}

std::vector<Gauge> DetectGauges(const Poses& A, const Poses& B, const Poses& C,
                                double tolerance_deg) {
  std::vector<Gauge> gauges;
  const std::pair<GaugeKind, const Poses*> streams[3] = {
      {GaugeKind::kTool, &C}, {GaugeKind::kBase, &B}, {GaugeKind::kTracker, &A}};
  for (const auto& [kind, poses] : streams) {
    if (poses->empty()) continue;
    const Eigen::Matrix3d mean = ChordalMean(*poses).topLeftCorner<3, 3>();
    double spread = 0.0;
    for (const Pose& pose : *poses) {
      spread = std::max(spread, RotationAngle(mean, pose.topLeftCorner<3, 3>()));
    }
    spread *= 180.0 / kPi;
    if (spread < tolerance_deg) gauges.push_back(Gauge{kind, spread, mean});
  }
  return gauges;
}

Eigen::Matrix<double, kTangentSize, 3> GaugeBasis(const Gauge& gauge, const Pose& X,
                                                  const Pose& Y, const Pose& Z) {
  Eigen::Matrix<double, kTangentSize, 3> basis = Eigen::Matrix<double, kTangentSize, 3>::Zero();
  switch (gauge.kind) {
    case GaugeKind::kTool:  // X Trans(s), Z Trans(R_C0 s)
      basis.block<3, 3>(3, 0) = X.topLeftCorner<3, 3>();
      basis.block<3, 3>(15, 0) = Z.topLeftCorner<3, 3>() * gauge.mean_rotation;
      break;
    case GaugeKind::kBase:  // Y Trans(s), Trans(-R_B0^T s) Z
      basis.block<3, 3>(9, 0) = Y.topLeftCorner<3, 3>();
      basis.block<3, 3>(15, 0) = -gauge.mean_rotation.transpose();
      break;
    case GaugeKind::kTracker:  // Trans(s) X, Trans(R_A0 s) Y
      basis.block<3, 3>(3, 0) = Eigen::Matrix3d::Identity();
      basis.block<3, 3>(9, 0) = gauge.mean_rotation;
      break;
  }
  return basis;
}

GaugeFix FixToolGauge(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                      const Pose& Y, const Pose& Z, const AnalysisOptions& options) {
  CheckInputs(A, B, C, X, Y, Z, options.w_rot, options.w_trans);
  CheckOptions(options);
  GaugeFix fix;
  fix.X = X;
  fix.Y = Y;
  fix.Z = Z;
  fix.initial_objective = Objective(A, B, C, X, Y, Z, options);
  fix.objective = fix.initial_objective;
  const std::vector<Gauge> gauges = DetectGauges(A, B, C);
  const Gauge* tool = FindGauge(gauges, GaugeKind::kTool);
  if (tool == nullptr || options.rule == GaugeRule::kKeep) return fix;
  fix.applied = true;
  fix.mean_rotation_c = tool->mean_rotation;
  fix.shift = RuleShift(options, tool->mean_rotation, X, Z);
  ShiftToolGauge(fix.shift, tool->mean_rotation, &fix.X, &fix.Z);
  fix.objective = Objective(A, B, C, fix.X, fix.Y, fix.Z, options);
  return fix;
}

Analysis AnalyzeSolution(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                         const Pose& Y, const Pose& Z, const AnalysisOptions& options) {
  CheckInputs(A, B, C, X, Y, Z, options.w_rot, options.w_trans);
  CheckOptions(options);
  const Eigen::Index n = static_cast<Eigen::Index>(A.size());
  const WeightedSystem system = BuildSystem(A, B, C, X, Y, Z, options);

  Analysis analysis;
  analysis.objective = system.objective;
  analysis.column_scale = ColumnScale(system.jacobian);
  const TangentVector inverse_scale = analysis.column_scale.cwiseInverse();
  const Eigen::MatrixXd scaled = system.jacobian * inverse_scale.asDiagonal();
  const TangentMatrix root = SquareRoot(scaled);  // root^T root = scaled^T scaled

  // Singular values of the whole column-scaled Jacobian; the directions
  // above tolerance are what the covariance inverts.
  const Eigen::JacobiSVD<TangentMatrix> full_svd(root, Eigen::ComputeFullV);
  const TangentVector& full_values = full_svd.singularValues();
  const double reference = full_values(0) > 0.0 ? full_values(0) : 1.0;
  analysis.singular_values = full_values / reference;
  const double smallest = analysis.singular_values(kTangentSize - 1);
  analysis.condition_number =
      smallest > 0.0 ? 1.0 / smallest : std::numeric_limits<double>::infinity();
  int full_rank = 0;
  while (full_rank < kTangentSize &&
         analysis.singular_values(full_rank) >= kUnobservableTolerance) {
    ++full_rank;
  }
  const Eigen::MatrixXd good_directions = full_svd.matrixV().leftCols(full_rank);
  const Eigen::VectorXd good_values = full_values.head(full_rank);

  // Undetermined subspaces: the declared gauges, then what the singular
  // values leave undetermined in their complement (column-scaled).
  Eigen::MatrixXd kept = Eigen::MatrixXd::Identity(kTangentSize, kTangentSize);
  const std::vector<Gauge> gauges = DetectGauges(A, B, C);
  std::vector<Eigen::Matrix<double, kTangentSize, 3>> gauge_bases;  // scaled
  for (const Gauge& gauge : gauges) {
    const Eigen::Matrix<double, kTangentSize, 3> basis =
        analysis.column_scale.asDiagonal() * GaugeBasis(gauge, X, Y, Z);
    gauge_bases.push_back(basis);
    UnobservableSubspace subspace;
    subspace.kind = GaugeName(gauge.kind);
    subspace.rotation_spread_deg = gauge.rotation_spread_deg;
    subspace.fixed_by_rule = gauge.kind == GaugeKind::kTool && options.rule != GaugeRule::kKeep;
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(basis);
    subspace.directions = qr.householderQ() * Eigen::MatrixXd::Identity(kTangentSize, 3);
    const Eigen::Index before = kept.cols();
    kept = kept * NullSpace(subspace.directions.transpose() * kept, 1e-8);
    analysis.rank_deficiency += static_cast<int>(before - kept.cols());
    analysis.unobservable.push_back(std::move(subspace));
  }
  Eigen::VectorXd values(0);
  if (kept.cols() > 0) {
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(root * kept, Eigen::ComputeThinV);
    const Eigen::VectorXd& s = svd.singularValues();
    const Eigen::MatrixXd directions = kept * svd.matrixV();
    std::vector<Eigen::Index> good, null, weak;
    for (Eigen::Index k = 0; k < s.size(); ++k) {
      const double relative = s(k) / reference;
      if (relative < kUnobservableTolerance) {
        null.push_back(k);
      } else {
        good.push_back(k);
        if (relative < kWeakTolerance) weak.push_back(k);
      }
    }
    values.resize(static_cast<Eigen::Index>(good.size()));
    for (std::size_t k = 0; k < good.size(); ++k) values(k) = s(good[k]);
    if (!null.empty()) {
      UnobservableSubspace subspace;
      subspace.kind = "numerical";
      subspace.directions.resize(kTangentSize, static_cast<Eigen::Index>(null.size()));
      subspace.singular_values.resize(static_cast<Eigen::Index>(null.size()));
      for (std::size_t k = 0; k < null.size(); ++k) {
        subspace.directions.col(k) = directions.col(null[k]);
        subspace.singular_values(k) = s(null[k]) / reference;
      }
      analysis.rank_deficiency += static_cast<int>(null.size());
      analysis.unobservable.push_back(std::move(subspace));
    }
    analysis.weak_directions.resize(kTangentSize, static_cast<Eigen::Index>(weak.size()));
    analysis.weak_singular_values.resize(static_cast<Eigen::Index>(weak.size()));
    for (std::size_t k = 0; k < weak.size(); ++k) {
      analysis.weak_directions.col(k) = directions.col(weak[k]);
      analysis.weak_singular_values(k) = s(weak[k]) / reference;
    }
  }
  analysis.determined_singular_values = values / reference;
  analysis.determined_condition_number =
      values.size() > 0 ? values(0) / values(values.size() - 1)
                        : std::numeric_limits<double>::infinity();

  // Redundancies from the hat matrix J N^+ J^T (as PN's variance
  // components): the leverage of a row is |row of J D^-1 V S^-1|^2.
  const Eigen::MatrixXd leverage_factor =
      scaled * good_directions * good_values.cwiseInverse().asDiagonal();
  const Eigen::VectorXd leverage = leverage_factor.rowwise().squaredNorm();
  double trace_rot = 0.0;
  double trace_trans = 0.0;
  Eigen::VectorXd rot(n), trans(n);
  BlockResidual r;
  BlockJacobian unused;
  for (Eigen::Index i = 0; i < n; ++i) {
    trace_rot += leverage.segment<9>(kRows * i).sum();
    trace_trans += leverage.segment<3>(kRows * i + 9).sum();
    LinearizeMeasurement(A[i], B[i], C[i], X, Y, Z, 1.0, 1.0, &r, &unused);
    rot(i) = r.head<9>().squaredNorm();
    trans(i) = r.tail<3>().squaredNorm();
  }
  const double count = static_cast<double>(n);
  analysis.redundancy_rot = std::max(kDofPerMeasurementRotation * count - trace_rot, 1.0);
  analysis.redundancy_trans =
      std::max(kDofPerMeasurementTranslation * count - trace_trans, 1.0);
  if (options.sigma_rot > 0.0 && options.sigma_trans > 0.0) {
    analysis.sigma_rot = options.sigma_rot;
    analysis.sigma_trans = options.sigma_trans;
  } else {
    double variance_rot = 0.0;
    double variance_trans = 0.0;
    if (options.loss != PnLoss::kNone) {
      variance_rot = Median(rot) / kChiSquare3Median * kDofPerMeasurementRotation * count /
                     analysis.redundancy_rot;
      variance_trans = Median(trans) / kChiSquare3Median * kDofPerMeasurementTranslation *
                       count / analysis.redundancy_trans;
    } else {
      variance_rot = rot.sum() / analysis.redundancy_rot;
      variance_trans = trans.sum() / analysis.redundancy_trans;
    }
    analysis.sigma_rot = std::max(std::sqrt(variance_rot), kMinSigmaRotation);
    analysis.sigma_trans = std::max(std::sqrt(variance_trans),
                                    kMinSigmaTranslationRelative * LengthScale({&A, &B, &C}));
  }

  // Sandwich N^+ M N^+ in scaled coordinates: N^+ = V S^-2 V^T, M = J^T
  // Cov(r) J with Cov(r) per measurement rho'_i W diag(sigma^2) W.
  const double noise_rot = options.w_rot * analysis.sigma_rot;
  const double noise_trans = options.w_trans * analysis.sigma_trans;
  Eigen::MatrixXd meat_rows = scaled;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double root_irls = std::sqrt(system.irls(i));
    meat_rows.middleRows<9>(kRows * i) *= root_irls * noise_rot;
    meat_rows.middleRows<3>(kRows * i + 9) *= root_irls * noise_trans;
  }
  const TangentMatrix meat_root = SquareRoot(meat_rows);
  const TangentMatrix normal_inverse = good_directions *
                                       good_values.cwiseAbs2().cwiseInverse().asDiagonal() *
                                       good_directions.transpose();
  const TangentMatrix half = meat_root * normal_inverse;
  TangentMatrix covariance = half.transpose() * half;
  // Project the gauges out: a rule's oblique projector, else orthogonally.
  for (std::size_t g = 0; g < gauges.size(); ++g) {
    const UnobservableSubspace& subspace = analysis.unobservable[g];
    TangentMatrix projector = TangentMatrix::Identity();
    if (subspace.fixed_by_rule) {
      const Eigen::Matrix<double, 3, kTangentSize> constraint =
          RuleConstraint(options, gauges[g].mean_rotation, X, Z) * inverse_scale.asDiagonal();
      const Eigen::Matrix3d dg = constraint * gauge_bases[g];
      projector -= gauge_bases[g] * dg.fullPivLu().solve(constraint);
    } else {
      projector -= subspace.directions * subspace.directions.transpose();
    }
    covariance = (projector * covariance * projector.transpose()).eval();
  }
  for (const UnobservableSubspace& subspace : analysis.unobservable) {
    if (subspace.kind != "numerical") continue;
    const TangentMatrix projector =
        TangentMatrix::Identity() - subspace.directions * subspace.directions.transpose();
    covariance = (projector * covariance * projector).eval();
  }
  analysis.covariance = inverse_scale.asDiagonal() * covariance * inverse_scale.asDiagonal();
  analysis.covariance = 0.5 * (analysis.covariance + analysis.covariance.transpose()).eval();
  if (FindGauge(gauges, GaugeKind::kTool) != nullptr &&
      (options.rule == GaugeRule::kPriorX || options.rule == GaugeRule::kPriorZ)) {
    // The prior's translation is the user's value: exactly zero variance
    // (the projector leaves rounding there).
    const int first = options.rule == GaugeRule::kPriorX ? 3 : 15;
    analysis.covariance.middleRows<3>(first).setZero();
    analysis.covariance.middleCols<3>(first).setZero();
  }
  analysis.standard_deviation = analysis.covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
  for (const UnobservableSubspace& subspace : analysis.unobservable) {
    if (subspace.fixed_by_rule) continue;
    for (Eigen::Index j = 0; j < subspace.directions.cols(); ++j) {
      for (int k = 0; k < kTangentSize; ++k) {
        if (std::abs(subspace.directions(k, j)) >= kTouchedTolerance) {
          analysis.standard_deviation(k) = std::numeric_limits<double>::infinity();
        }
      }
    }
  }
  return analysis;
}

}  // namespace hybridreg
