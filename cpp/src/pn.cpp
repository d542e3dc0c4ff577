// Reference: the PN method of the paper (seed 000), Section 4: residual
// eqs. (7)-(9), cost eq. (10), solved by Levenberg-Marquardt; Section 5: random
// starts with translations in [-1000, 1000], repeated until the residual norms
// of the best solutions agree to 1e-6. The weighting (variance components)
// and the robust losses are this library's additions, see pn.hpp.

#include "hybridreg/pn.hpp"

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <cstdio>
#include <random>
#include <stdexcept>

#include "hybridreg/pn_cost.hpp"
#include "hybridreg/residuals.hpp"
#include "hybridreg/validate.hpp"
#include "min_norm.hpp"

namespace hybridreg {
namespace {

using Matrix18d = Eigen::Matrix<double, 18, 18>;
using Vector18d = Eigen::Matrix<double, 18, 1>;

// Eigenvalues of the Jacobi-scaled normal matrix below this fraction of the
// largest are directions the data do not determine (the gauge of a purely
// translational parallel manipulator: a common shift of t_X and t_Z).
constexpr double kHatRankTolerance = 1e-10;
// A polish step may raise the cost by rounding only: near the minimum the
// cost changes by less than 1e-12 of itself along a Newton step.
constexpr double kPolishCostSlack = 1e-12;
// A polish step whose Jacobi-scaled size (the residual change it causes) is
// below this fraction of the residual norm ends the polish.
constexpr double kPolishNegligibleStep = 1e-8;

// The six parameter blocks, quaternions in Eigen's order (x, y, z, w).
struct Parameters {
  double q_x[4], t_x[3], q_y[4], t_y[3], q_z[4], t_z[3];
};

void ToBlocks(const Pose& pose, double* q, double* t) {
  const Eigen::Quaterniond quaternion(Eigen::Matrix3d(pose.topLeftCorner<3, 3>()));
  Eigen::Map<Eigen::Vector4d> q_map(q);
  Eigen::Map<Eigen::Vector3d> t_map(t);
  q_map = quaternion.normalized().coeffs();
  t_map = pose.topRightCorner<3, 1>();
}

Pose FromBlocks(const double* q, const double* t) {
  const Eigen::Quaterniond quaternion = Eigen::Map<const Eigen::Quaterniond>(q).normalized();
  return MakePose(quaternion.toRotationMatrix(), Eigen::Map<const Eigen::Vector3d>(t));
}

Parameters MakeParameters(const Pose& X, const Pose& Y, const Pose& Z) {
  Parameters p;
  ToBlocks(X, p.q_x, p.t_x);
  ToBlocks(Y, p.q_y, p.t_y);
  ToBlocks(Z, p.q_z, p.t_z);
  return p;
}

bool IsPositive(double value) { return std::isfinite(value) && value > 0.0; }

void CheckData(const Poses& A, const Poses& B, const Poses& C) {
  ValidateSameLength(A, B, C);
  if (A.empty()) throw std::invalid_argument("PN needs at least one measurement, got 0");
  ValidatePoses("A", A);
  ValidatePoses("B", B);
  ValidatePoses("C", C);
}

void CheckStart(const Pose& X0, const Pose& Y0, const Pose& Z0) {
  ValidatePoses("X0", Poses{X0});
  ValidatePoses("Y0", Poses{Y0});
  ValidatePoses("Z0", Poses{Z0});
}

void CheckOptions(const PnOptions& options, bool check_weights) {
  if (check_weights && !IsPositive(options.w_rot)) {
    throw std::invalid_argument("w_rot must be positive and finite, got " +
                                std::to_string(options.w_rot));
  }
  if (check_weights && !IsPositive(options.w_trans)) {
    throw std::invalid_argument("w_trans must be positive and finite, got " +
                                std::to_string(options.w_trans));
  }
  if (options.loss != PnLoss::kNone && !IsPositive(options.loss_scale)) {
    throw std::invalid_argument("loss_scale must be positive and finite, got " +
                                std::to_string(options.loss_scale));
  }
  if (options.max_iterations < 0) {
    throw std::invalid_argument("max_iterations must be >= 0, got " +
                                std::to_string(options.max_iterations));
  }
  if (options.num_threads < 1) {
    throw std::invalid_argument("num_threads must be >= 1, got " +
                                std::to_string(options.num_threads));
  }
  if (options.max_polish_steps < 0) {
    throw std::invalid_argument("max_polish_steps must be >= 0, got " +
                                std::to_string(options.max_polish_steps));
  }
  if (options.jacobian != PnJacobian::kAnalytic && options.jacobian != PnJacobian::kAutodiff) {
    throw std::invalid_argument("unknown PnJacobian (enum value " +
                                std::to_string(static_cast<int>(options.jacobian)) + ")");
  }
  if (!(options.function_tolerance >= 0.0) || !(options.gradient_tolerance >= 0.0) ||
      !(options.parameter_tolerance >= 0.0) || !(options.polished_function_tolerance >= 0.0) ||
      !(options.polished_parameter_tolerance >= 0.0)) {
    throw std::invalid_argument("tolerances must be >= 0");
  }
}

// A new loss for Ceres to own; nullptr for plain least squares.
ceres::LossFunction* MakeLoss(PnLoss loss, double scale) {
  switch (loss) {
    case PnLoss::kNone: return nullptr;
    case PnLoss::kHuber: return new ceres::HuberLoss(scale);
    case PnLoss::kCauchy: return new ceres::CauchyLoss(scale);
    case PnLoss::kSoftL1: return new ceres::SoftLOneLoss(scale);
  }
  throw std::invalid_argument("unknown PnLoss");
}

// One residual block per measurement on the blocks of p; the problem owns
// the cost functions, the loss and the manifolds.
std::vector<ceres::ResidualBlockId> BuildProblem(const Poses& A, const Poses& B,
                                                 const Poses& C, const PnOptions& options,
                                                 bool with_loss, Parameters* p,
                                                 ceres::Problem* problem) {
  ceres::LossFunction* loss = with_loss ? MakeLoss(options.loss, options.loss_scale) : nullptr;
  std::vector<ceres::ResidualBlockId> ids;
  ids.reserve(A.size());
  for (std::size_t i = 0; i < A.size(); ++i) {
    ceres::CostFunction* cost =
        options.jacobian == PnJacobian::kAutodiff
            ? HybridResidual::Create(A[i], B[i], C[i], options.w_rot, options.w_trans)
            : HybridResidualAnalytic::Create(A[i], B[i], C[i], options.w_rot, options.w_trans);
    ids.push_back(problem->AddResidualBlock(cost, loss, p->q_x, p->t_x, p->q_y, p->t_y, p->q_z,
                                            p->t_z));
  }
  for (double* q : {p->q_x, p->q_y, p->q_z}) {
    problem->SetManifold(q, new ceres::EigenQuaternionManifold);
  }
  return ids;
}

std::vector<HybridTangentResidual> MakeTangentResiduals(const Poses& A, const Poses& B,
                                                       const Poses& C, double w_rot,
                                                       double w_trans) {
  std::vector<HybridTangentResidual> residuals;
  residuals.reserve(A.size());
  for (std::size_t i = 0; i < A.size(); ++i) residuals.emplace_back(A[i], B[i], C[i], w_rot, w_trans);
  return residuals;
}

// The normal equations of the weighted residuals at p, in the tangent space
// (columns dx, t_x, dy, t_y, dz, t_z): the normal matrices of the rotation
// rows and of the translation rows, J^T r, sum |r|^2 and, when asked for, the
// curvature term S of the Hessian J^T J + S (see HybridTangentResidual).
struct NormalEquations {
  Matrix18d normal_rot = Matrix18d::Zero();
  Matrix18d normal_trans = Matrix18d::Zero();
  Matrix18d curvature = Matrix18d::Zero();
  Vector18d gradient = Vector18d::Zero();
  double cost = 0.0;
};

// Tangent columns that the rotation rows touch (dx, dy, dz): the rotation
// residual does not depend on any translation.
constexpr int kRotationColumns[9] = {0, 1, 2, 6, 7, 8, 12, 13, 14};

NormalEquations Linearize(const std::vector<HybridTangentResidual>& residuals,
                          const Parameters& p, bool with_curvature = false) {
  // Sums over the measurements in compact form; small lazy products keep
  // Eigen off its general (blocked) matrix product, which costs more than
  // the arithmetic at these sizes.
  using Matrix9d = Eigen::Matrix<double, 9, 9>;
  Matrix9d normal_rot = Matrix9d::Zero();
  Matrix18d normal_trans = Matrix18d::Zero();
  NormalEquations equations;
  HybridTangentResidual::TangentJacobian jacobian;
  HybridTangentResidual::TangentMatrix curvature;
  Eigen::Matrix<double, 12, 1> residual;
  Eigen::Matrix<double, 9, 9> rotation_rows;  // rows 0-8, kRotationColumns
  for (const HybridTangentResidual& measurement : residuals) {
    measurement.Evaluate(p.q_x, p.t_x, p.q_y, p.t_y, p.q_z, p.t_z, residual.data(), &jacobian,
                         with_curvature ? &curvature : nullptr);
    for (int c = 0; c < 9; ++c) rotation_rows.col(c) = jacobian.block<9, 1>(0, kRotationColumns[c]);
    normal_rot.noalias() += rotation_rows.transpose().lazyProduct(rotation_rows);
    const auto translation_rows = jacobian.bottomRows<3>();
    normal_trans.noalias() += translation_rows.transpose().lazyProduct(translation_rows);
    equations.gradient.noalias() += jacobian.transpose().lazyProduct(residual);
    equations.cost += residual.squaredNorm();
    if (with_curvature) equations.curvature += curvature;
  }
  for (int r = 0; r < 9; ++r) {
    for (int c = 0; c < 9; ++c) {
      equations.normal_rot(kRotationColumns[r], kRotationColumns[c]) = normal_rot(r, c);
    }
  }
  equations.normal_trans = normal_trans;
  return equations;
}

// p moved by a tangent step (the manifold's Plus for the quaternions).
Parameters Plus(const Parameters& p, const Vector18d& step) {
  Parameters moved = p;
  const ceres::EigenQuaternionManifold manifold;
  manifold.Plus(p.q_x, step.data() + 0, moved.q_x);
  manifold.Plus(p.q_y, step.data() + 6, moved.q_y);
  manifold.Plus(p.q_z, step.data() + 12, moved.q_z);
  for (int k = 0; k < 3; ++k) {
    moved.t_x[k] += step(3 + k);
    moved.t_y[k] += step(9 + k);
    moved.t_z[k] += step(15 + k);
  }
  return moved;
}

struct Polish {
  int steps = 0;
  bool large_step = false;  // stopped because a step exceeded kPolishMaxStep
  double gradient_before = 0.0;
  double gradient_after = 0.0;
  double cost = 0.0;  // sum |r|^2 at the end
};

// Newton steps (J^T J + S) d = -J^T r from a converged LM solution (see
// SolvePn). S, the curvature of the residuals, matters along weakly
// determined directions (e.g. the near-gauge of a translational parallel
// manipulator with noisy C): there J^T J alone underestimates the curvature
// several fold and plain Gauss-Newton steps overshoot and diverge. The
// 18 x 18 system is Jacobi scaled (the paper's weights make the rotation
// columns tiny next to the millimetre ones) and solved by Cholesky, or
// minimum-norm when directions are undetermined (the exact gauge of a purely
// translational parallel manipulator stays where LM left it).
Polish PolishNewton(const std::vector<HybridTangentResidual>& residuals, double length,
                    int max_steps, Parameters* p) {
  NormalEquations current = Linearize(residuals, *p, /*with_curvature=*/true);
  Vector18d scale = (current.normal_rot + current.normal_trans).diagonal().cwiseSqrt();
  for (int k = 0; k < 18; ++k) {
    if (!(scale(k) > 0.0)) scale(k) = 1.0;
  }
  Polish polish;
  polish.gradient_before = current.gradient.cwiseQuotient(scale).norm();
  polish.gradient_after = polish.gradient_before;
  polish.cost = current.cost;
  for (int step = 0; step < max_steps; ++step) {
    const Matrix18d hessian = current.normal_rot + current.normal_trans + current.curvature;
    Vector18d d;
    SolveMinNorm<18>(hessian, Vector18d(-current.gradient), kHatRankTolerance, &d);
    if (!d.allFinite()) break;
    double rotation_step = 0.0;
    double translation_step = 0.0;
    for (int block = 0; block < 3; ++block) {
      rotation_step = std::max(rotation_step, d.segment<3>(6 * block).norm());
      translation_step = std::max(translation_step, d.segment<3>(6 * block + 3).norm());
    }
    if (rotation_step > kPolishMaxStep || translation_step > kPolishMaxStep * length) {
      polish.large_step = true;
      break;
    }
    const Parameters trial = Plus(*p, d);
    const NormalEquations next = Linearize(residuals, trial, /*with_curvature=*/true);
    const double gradient = next.gradient.cwiseQuotient(scale).norm();
    if (!(gradient < polish.gradient_after) ||
        !(next.cost <= current.cost * (1.0 + kPolishCostSlack))) {
      break;
    }
    *p = trial;
    current = next;
    polish.gradient_after = gradient;
    polish.cost = next.cost;
    ++polish.steps;
    // Newton converges quadratically: after a step this small against the
    // residual norm the next one is at the rounding floor.
    if (d.cwiseProduct(scale).lpNorm<Eigen::Infinity>() <=
        kPolishNegligibleStep * std::sqrt(polish.cost)) {
      break;
    }
  }
  return polish;
}

std::string FormatNumber(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.3g", value);
  return buffer;
}

// Unweighted squared rotation (9 entries) and translation (3) residual
// norms of every measurement.
void SquaredParts(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                  const Pose& Y, const Pose& Z, Eigen::VectorXd* rot, Eigen::VectorXd* trans) {
  const Eigen::Index n = static_cast<Eigen::Index>(A.size());
  rot->resize(n);
  trans->resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Pose error = A[i] * X - Y * B[i] * Z * C[i];
    (*rot)(i) = error.topLeftCorner<3, 3>().squaredNorm();
    (*trans)(i) = error.topRightCorner<3, 1>().squaredNorm();
  }
}

double Median(Eigen::VectorXd values) {
  const Eigen::Index n = values.size();
  double* begin = values.data();
  std::nth_element(begin, begin + n / 2, begin + n);
  const double upper = begin[n / 2];
  if (n % 2 == 1) return upper;
  return 0.5 * (upper + *std::max_element(begin, begin + n / 2));
}

double RelativeChange(double updated, double current) {
  return std::abs(updated - current) / std::abs(current);
}

// The factor that turns standardised block norms into weighted ones:
// median_i ||W r_i||^2 = factor^2 * median_i (standardised norm_i)^2.
double WeightedScale(const Eigen::VectorXd& rot, const Eigen::VectorXd& trans, double w_rot,
                     double w_trans, const VarianceComponents& sigmas) {
  const Eigen::VectorXd weighted = w_rot * w_rot * rot + w_trans * w_trans * trans;
  const Eigen::VectorXd standardized =
      rot / (sigmas.sigma_rot * sigmas.sigma_rot) +
      trans / (sigmas.sigma_trans * sigmas.sigma_trans);
  const double denominator = Median(standardized);
  if (!(denominator > 0.0)) return 1.0;
  return std::sqrt(Median(weighted) / denominator);
}

std::string LossName(PnLoss loss) {
  switch (loss) {
    case PnLoss::kNone: return "none";
    case PnLoss::kHuber: return "huber";
    case PnLoss::kCauchy: return "cauchy";
    case PnLoss::kSoftL1: return "soft_l1";
  }
  return "unknown";
}

}  // namespace

namespace {

// SolvePn, PnObjective and EstimateVarianceComponents without the input
// checks, for RegisterPn, which checks once.
PnResult SolvePnUnchecked(const Poses& A, const Poses& B, const Poses& C, const Pose& X0,
                          const Pose& Y0, const Pose& Z0, const PnOptions& options) {
  Parameters p = MakeParameters(X0, Y0, Z0);
  ceres::Problem problem;
  BuildProblem(A, B, C, options, /*with_loss=*/true, &p, &problem);

  ceres::Solver::Options solver_options;
  solver_options.minimizer_type = ceres::TRUST_REGION;
  solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver_options.linear_solver_type =
      options.linear_solver == PnLinearSolver::kDenseQr ? ceres::DENSE_QR
                                                        : ceres::DENSE_NORMAL_CHOLESKY;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  solver_options.num_threads = options.num_threads;
  solver_options.gradient_tolerance = options.gradient_tolerance;
  // The paper-weighted cost has flat valleys where cost differences fall below
  // rounding before the gradient vanishes; non-monotonic steps let LM finish.
  solver_options.use_nonmonotonic_steps = true;

  const bool polish = options.loss == PnLoss::kNone && options.max_polish_steps > 0;
  PnResult result;
  ceres::Solver::Summary summary;
  // Runs LM from p at the given tolerances; false when Ceres failed before
  // any step (e.g. a non-finite cost at the start).
  const auto run_lm = [&](double function_tolerance, double parameter_tolerance) {
    solver_options.function_tolerance = function_tolerance;
    solver_options.parameter_tolerance = parameter_tolerance;
    solver_options.max_num_iterations = options.max_iterations - result.iterations;
    ceres::Solve(solver_options, &problem, &summary);
    if (result.iterations == 0) result.initial_cost = 2.0 * summary.initial_cost;
    result.iterations += summary.num_successful_steps + summary.num_unsuccessful_steps;
    result.final_cost = 2.0 * summary.final_cost;
    result.converged = summary.termination_type == ceres::CONVERGENCE;
    result.message = summary.message;
    return summary.termination_type != ceres::FAILURE;
  };

  if (!run_lm(polish ? options.polished_function_tolerance : options.function_tolerance,
              polish ? options.polished_parameter_tolerance : options.parameter_tolerance)) {
    // Report the start and its cost rather than whatever Ceres left behind.
    result.X = X0;
    result.Y = Y0;
    result.Z = Z0;
    result.final_cost = result.initial_cost;
    return result;
  }
  if (result.converged && polish) {
    const std::vector<HybridTangentResidual> residuals =
        MakeTangentResiduals(A, B, C, options.w_rot, options.w_trans);
    const double length = LengthScale({&A, &B, &C});
    Polish outcome = PolishNewton(residuals, length, options.max_polish_steps, &p);
    std::string resumed;
    if (outcome.steps == 0 && outcome.large_step) {
      // Not yet within the polish's reach: finish with LM alone, then polish.
      if (run_lm(options.function_tolerance, options.parameter_tolerance) && result.converged) {
        outcome = PolishNewton(residuals, length, options.max_polish_steps, &p);
      }
      resumed = " (after LM resumed at the tight tolerances)";
    }
    result.polish_steps = outcome.steps;
    result.gradient_before_polish = outcome.gradient_before;
    result.gradient_after_polish = outcome.gradient_after;
    if (outcome.steps > 0) result.final_cost = outcome.cost;
    result.message += "; Newton polish" + resumed + ": " + std::to_string(outcome.steps) +
                      " step(s), scaled gradient " + FormatNumber(outcome.gradient_before) +
                      " -> " + FormatNumber(outcome.gradient_after);
  }
  result.X = FromBlocks(p.q_x, p.t_x);
  result.Y = FromBlocks(p.q_y, p.t_y);
  result.Z = FromBlocks(p.q_z, p.t_z);
  return result;
}

double PnObjectiveUnchecked(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                            const Pose& Y, const Pose& Z, const PnOptions& options) {
  const Parameters p = MakeParameters(X, Y, Z);
  const std::unique_ptr<ceres::LossFunction> loss(MakeLoss(options.loss, options.loss_scale));
  double objective = 0.0;
  Eigen::Matrix<double, 12, 1> residual;
  for (std::size_t i = 0; i < A.size(); ++i) {
    HybridTangentResidual(A[i], B[i], C[i], options.w_rot, options.w_trans)
        .Evaluate(p.q_x, p.t_x, p.q_y, p.t_y, p.q_z, p.t_z, residual.data(), nullptr);
    const double squared = residual.squaredNorm();
    if (loss == nullptr) {
      objective += squared;
    } else {
      double rho[3];
      loss->Evaluate(squared, rho);
      objective += rho[0];
    }
  }
  return objective;
}

VarianceComponents EstimateVarianceComponentsUnchecked(const Poses& A, const Poses& B,
                                                       const Poses& C, const Pose& X,
                                                       const Pose& Y, const Pose& Z,
                                                       double w_rot, double w_trans,
                                                       bool robust);

}  // namespace

PnResult SolvePn(const Poses& A, const Poses& B, const Poses& C, const Pose& X0,
                 const Pose& Y0, const Pose& Z0, const PnOptions& options) {
  CheckData(A, B, C);
  CheckStart(X0, Y0, Z0);
  CheckOptions(options, /*check_weights=*/true);
  return SolvePnUnchecked(A, B, C, X0, Y0, Z0, options);
}

PnLinearization LinearizePn(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                            const Pose& Y, const Pose& Z, const PnOptions& options) {
  CheckData(A, B, C);
  CheckStart(X, Y, Z);
  CheckOptions(options, /*check_weights=*/true);
  Parameters p = MakeParameters(X, Y, Z);
  ceres::Problem problem;
  BuildProblem(A, B, C, options, /*with_loss=*/false, &p, &problem);
  double cost = 0.0;
  std::vector<double> residuals;
  ceres::CRSMatrix crs;
  problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, &residuals, nullptr, &crs);
  PnLinearization linearization;
  linearization.residuals = Eigen::Map<const Eigen::VectorXd>(
      residuals.data(), static_cast<Eigen::Index>(residuals.size()));
  linearization.jacobian = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int row = 0; row < crs.num_rows; ++row) {
    for (int k = crs.rows[row]; k < crs.rows[row + 1]; ++k) {
      linearization.jacobian(row, crs.cols[k]) = crs.values[k];
    }
  }
  linearization.curvature =
      Linearize(MakeTangentResiduals(A, B, C, options.w_rot, options.w_trans), p,
                /*with_curvature=*/true)
          .curvature;
  return linearization;
}

double PnObjective(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                   const Pose& Y, const Pose& Z, const PnOptions& options) {
  CheckData(A, B, C);
  CheckOptions(options, /*check_weights=*/true);
  return PnObjectiveUnchecked(A, B, C, X, Y, Z, options);
}

VarianceComponents EstimateVarianceComponents(const Poses& A, const Poses& B,
                                              const Poses& C, const Pose& X, const Pose& Y,
                                              const Pose& Z, double w_rot, double w_trans,
                                              bool robust) {
  CheckData(A, B, C);
  PnOptions options;
  options.w_rot = w_rot;
  options.w_trans = w_trans;
  CheckOptions(options, /*check_weights=*/true);
  return EstimateVarianceComponentsUnchecked(A, B, C, X, Y, Z, w_rot, w_trans, robust);
}

namespace {

VarianceComponents EstimateVarianceComponentsUnchecked(const Poses& A, const Poses& B,
                                                       const Poses& C, const Pose& X,
                                                       const Pose& Y, const Pose& Z,
                                                       double w_rot, double w_trans,
                                                       bool robust) {
  // Normal matrices of the rotation rows and of the translation rows of the
  // weighted Jacobian, in the tangent space of the quaternion manifolds.
  const NormalEquations equations =
      Linearize(MakeTangentResiduals(A, B, C, w_rot, w_trans), MakeParameters(X, Y, Z));
  const Matrix18d& normal_rot = equations.normal_rot;
  const Matrix18d& normal_trans = equations.normal_trans;

  // tr(H_k) = tr(N_k N^+), N^+ a generalised inverse from the Jacobi-scaled
  // N (units differ between the columns), undetermined directions dropped.
  const Eigen::Matrix<double, 18, 18> normal = normal_rot + normal_trans;
  Eigen::Matrix<double, 18, 1> scale = normal.diagonal().cwiseSqrt();
  for (int k = 0; k < 18; ++k) {
    if (!(scale(k) > 0.0)) scale(k) = 1.0;
  }
  const Eigen::Matrix<double, 18, 1> inverse_scale = scale.cwiseInverse();
  const Eigen::Matrix<double, 18, 18> scaled =
      inverse_scale.asDiagonal() * normal * inverse_scale.asDiagonal();
  // Full rank (the usual case): the inverse from a Cholesky, decided as in
  // SolveMinNorm (every eigenvalue above the tolerance); otherwise the
  // eigen-decomposition, undetermined directions dropped.
  Matrix18d scaled_inverse;
  int rank_deficiency = 0;
  const double gershgorin = scaled.cwiseAbs().rowwise().sum().maxCoeff();
  const Eigen::LLT<Matrix18d> shifted(
      scaled - (1.5 * kHatRankTolerance * gershgorin) * Matrix18d::Identity());
  const Eigen::LLT<Matrix18d> cholesky(scaled);
  if (shifted.info() == Eigen::Success && cholesky.info() == Eigen::Success) {
    scaled_inverse = cholesky.solve(Matrix18d::Identity());
  } else {
    const Eigen::SelfAdjointEigenSolver<Matrix18d> eigen(scaled);
    const Vector18d& values = eigen.eigenvalues();
    const double threshold = kHatRankTolerance * values.maxCoeff();
    Vector18d inverse_values = Vector18d::Zero();
    for (int k = 0; k < 18; ++k) {
      if (values(k) > threshold) {
        inverse_values(k) = 1.0 / values(k);
      } else {
        ++rank_deficiency;
      }
    }
    scaled_inverse =
        eigen.eigenvectors() * inverse_values.asDiagonal() * eigen.eigenvectors().transpose();
  }
  const Matrix18d scaled_rot = inverse_scale.asDiagonal() * normal_rot * inverse_scale.asDiagonal();
  const Matrix18d scaled_trans =
      inverse_scale.asDiagonal() * normal_trans * inverse_scale.asDiagonal();
  // tr(M S) = sum_ij M_ij S_ji, S symmetric.
  const double trace_rot = scaled_rot.cwiseProduct(scaled_inverse).sum();
  const double trace_trans = scaled_trans.cwiseProduct(scaled_inverse).sum();

  const double n = static_cast<double>(A.size());
  VarianceComponents sigmas;
  sigmas.rank_deficiency = rank_deficiency;
  // A redundancy below 1 (n <= 3: no redundancy at all) would divide by ~0.
  sigmas.redundancy_rot = std::max(kDofPerMeasurementRotation * n - trace_rot, 1.0);
  sigmas.redundancy_trans = std::max(kDofPerMeasurementTranslation * n - trace_trans, 1.0);

  Eigen::VectorXd rot, trans;
  SquaredParts(A, B, C, X, Y, Z, &rot, &trans);
  double variance_rot = 0.0;
  double variance_trans = 0.0;
  if (robust) {
    variance_rot = Median(rot) / kChiSquare3Median * kDofPerMeasurementRotation * n /
                   sigmas.redundancy_rot;
    variance_trans = Median(trans) / kChiSquare3Median * kDofPerMeasurementTranslation * n /
                     sigmas.redundancy_trans;
  } else {
    variance_rot = rot.sum() / sigmas.redundancy_rot;
    variance_trans = trans.sum() / sigmas.redundancy_trans;
  }
  const double length = LengthScale({&A, &B, &C});
  sigmas.sigma_rot = std::max(std::sqrt(variance_rot), kMinSigmaRotation);
  sigmas.sigma_trans =
      std::max(std::sqrt(variance_trans), kMinSigmaTranslationRelative * length);
  return sigmas;
}

}  // namespace

PnRegistration RegisterPn(const Poses& A, const Poses& B, const Poses& C, const Pose& X0,
                          const Pose& Y0, const Pose& Z0,
                          const PnRegistrationOptions& options) {
  CheckData(A, B, C);
  CheckStart(X0, Y0, Z0);
  const bool automatic = options.weighting == PnWeighting::kAuto;
  CheckOptions(options.solve, /*check_weights=*/!automatic);
  if (options.max_reweightings < 0) {
    throw std::invalid_argument("max_reweightings must be >= 0, got " +
                                std::to_string(options.max_reweightings));
  }
  if (!IsPositive(options.weight_tolerance)) {
    throw std::invalid_argument("weight_tolerance must be positive and finite, got " +
                                std::to_string(options.weight_tolerance));
  }
  const bool robust = options.solve.loss != PnLoss::kNone;
  const double length = LengthScale({&A, &B, &C});
  const double standardized_scale = options.solve.loss_scale;

  PnRegistration reg;
  reg.initial_cost = ComputeResiduals(A, B, C, X0, Y0, Z0).cost;

  // Weights and loss scale for the first solve, from the start.
  PnOptions solve = options.solve;
  Eigen::VectorXd rot, trans;
  if (automatic || robust) {
    const double w_rot0 = automatic ? 1.0 : solve.w_rot;
    const double w_trans0 = automatic ? 1.0 / length : solve.w_trans;
    const VarianceComponents start =
        EstimateVarianceComponentsUnchecked(A, B, C, X0, Y0, Z0, w_rot0, w_trans0, robust);
    if (automatic) {
      solve.w_rot = 1.0 / start.sigma_rot;
      solve.w_trans = 1.0 / start.sigma_trans;
    }
    if (robust) {
      SquaredParts(A, B, C, X0, Y0, Z0, &rot, &trans);
      solve.loss_scale =
          standardized_scale * WeightedScale(rot, trans, solve.w_rot, solve.w_trans, start);
    }
  }

  Pose X = X0, Y = Y0, Z = Z0;
  PnResult last;
  VarianceComponents sigmas;
  const bool iterate = automatic || robust;
  reg.weights_converged = !iterate;
  for (int pass = 0;; ++pass) {
    last = SolvePnUnchecked(A, B, C, X, Y, Z, solve);
    X = last.X;
    Y = last.Y;
    Z = last.Z;
    reg.iterations += last.iterations;
    reg.polish_steps += last.polish_steps;
    ++reg.solves;
    sigmas = EstimateVarianceComponentsUnchecked(A, B, C, X, Y, Z, solve.w_rot, solve.w_trans,
                                                 robust);
    if (!iterate) break;

    const double w_rot = automatic ? 1.0 / sigmas.sigma_rot : solve.w_rot;
    const double w_trans = automatic ? 1.0 / sigmas.sigma_trans : solve.w_trans;
    double change = std::max(RelativeChange(w_rot, solve.w_rot),
                             RelativeChange(w_trans, solve.w_trans));
    double loss_scale = solve.loss_scale;
    if (robust) {
      SquaredParts(A, B, C, X, Y, Z, &rot, &trans);
      loss_scale = standardized_scale * WeightedScale(rot, trans, w_rot, w_trans, sigmas);
      change = std::max(change, RelativeChange(loss_scale, solve.loss_scale));
    }
    if (change <= options.weight_tolerance) {
      reg.weights_converged = true;
      break;
    }
    if (pass >= options.max_reweightings) break;
    solve.w_rot = w_rot;
    solve.w_trans = w_trans;
    solve.loss_scale = loss_scale;
    ++reg.reweightings;
  }

  reg.X = X;
  reg.Y = Y;
  reg.Z = Z;
  reg.cost = ComputeResiduals(A, B, C, X, Y, Z).cost;
  reg.objective = last.final_cost;
  reg.initial_objective = PnObjectiveUnchecked(A, B, C, X0, Y0, Z0, solve);
  reg.w_rot = solve.w_rot;
  reg.w_trans = solve.w_trans;
  reg.loss_scale = robust ? solve.loss_scale : 0.0;
  reg.sigmas = sigmas;
  reg.converged = last.converged && reg.weights_converged;

  SquaredParts(A, B, C, X, Y, Z, &rot, &trans);
  reg.standardized_rotation = rot.cwiseSqrt() / sigmas.sigma_rot;
  reg.standardized_translation = trans.cwiseSqrt() / sigmas.sigma_trans;
  reg.standardized = (reg.standardized_rotation.cwiseAbs2() +
                      reg.standardized_translation.cwiseAbs2()).cwiseSqrt();
  for (Eigen::Index i = 0; i < reg.standardized.size(); ++i) {
    if (reg.standardized(i) * reg.standardized(i) > kOutlierChiSquare) {
      reg.outliers.push_back(static_cast<int>(i));
    }
  }

  reg.message = last.message;
  if (iterate) {
    reg.message += "; " + std::to_string(reg.reweightings) + " reweighting(s)";
    if (!reg.weights_converged) {
      reg.message += ", weights not stable to " + std::to_string(options.weight_tolerance) +
                     " after " + std::to_string(options.max_reweightings) + " reweightings";
    }
  }
  if (robust) reg.message += "; loss " + LossName(options.solve.loss);
  return reg;
}

PnRegistration RegisterPnMultistart(const Poses& A, const Poses& B, const Poses& C,
                                    const PnRegistrationOptions& options) {
  CheckData(A, B, C);
  const bool automatic = options.weighting == PnWeighting::kAuto;
  CheckOptions(options.solve, /*check_weights=*/!automatic);
  const PnMultistartOptions& ms = options.multistart;
  if (ms.max_starts < 1) {
    throw std::invalid_argument("max_starts must be >= 1, got " + std::to_string(ms.max_starts));
  }
  if (ms.min_agreeing < 1) {
    throw std::invalid_argument("min_agreeing must be >= 1, got " +
                                std::to_string(ms.min_agreeing));
  }
  if (!(ms.agreement_tolerance >= 0.0) || !std::isfinite(ms.translation_range)) {
    throw std::invalid_argument(
        "agreement_tolerance must be >= 0 and translation_range finite");
  }

  const double length = LengthScale({&A, &B, &C});
  const double range = ms.translation_range > 0.0 ? ms.translation_range : length;
  PnOptions solve = options.solve;
  solve.loss = PnLoss::kNone;
  if (automatic) {
    solve.w_rot = 1.0;
    solve.w_trans = 1.0 / length;
  }
  const double floor = 1e-9 * std::sqrt(static_cast<double>(A.size())) *
                       (solve.w_rot + solve.w_trans * length);

  std::mt19937_64 engine(ms.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(-range, range);
  const auto random_pose = [&]() {
    // A normalised 4-d Gaussian is a uniformly distributed rotation.
    Eigen::Quaterniond q(normal(engine), normal(engine), normal(engine), normal(engine));
    q.normalize();
    const Eigen::Vector3d t(uniform(engine), uniform(engine), uniform(engine));
    return MakePose(q.toRotationMatrix(), t);
  };

  std::vector<double> objectives;
  PnResult best;
  best.final_cost = std::numeric_limits<double>::infinity();
  int agreeing = 0;
  int iterations = 0;
  for (int start = 0; start < ms.max_starts; ++start) {
    const Pose X0 = random_pose();
    const Pose Y0 = random_pose();
    const Pose Z0 = random_pose();
    PnResult result = SolvePnUnchecked(A, B, C, X0, Y0, Z0, solve);
    iterations += result.iterations;
    objectives.push_back(result.final_cost);
    if (result.final_cost < best.final_cost) best = std::move(result);
    const double best_norm = std::sqrt(best.final_cost);
    agreeing = 0;
    for (double objective : objectives) {
      if (std::sqrt(objective) - best_norm <= ms.agreement_tolerance * best_norm + floor) {
        ++agreeing;
      }
    }
    if (agreeing >= ms.min_agreeing) break;
  }

  PnRegistration reg = RegisterPn(A, B, C, best.X, best.Y, best.Z, options);
  reg.starts = static_cast<int>(objectives.size());
  reg.agreeing = agreeing;
  reg.multistart_iterations = iterations;
  reg.translation_range = range;
  reg.start_objectives = std::move(objectives);
  if (agreeing < ms.min_agreeing) {
    reg.converged = false;
    reg.message += "; multistart: only " + std::to_string(agreeing) + " of " +
                   std::to_string(reg.starts) + " starts reached the best minimum (wanted " +
                   std::to_string(ms.min_agreeing) + ")";
  } else {
    reg.message += "; multistart: " + std::to_string(agreeing) + " of " +
                   std::to_string(reg.starts) + " starts reached the best minimum";
  }
  return reg;
}

}  // namespace hybridreg
