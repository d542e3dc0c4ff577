// Reference: the PN method of the paper (seed 000), Section 4: residual
// eqs. (7)-(9), cost eq. (10), solved by Levenberg-Marquardt. This file: the
// Ceres problem, one LM solve and the Newton polish after it.

#include <ceres/ceres.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>

#include "hybridreg/model.hpp"
#include "hybridreg/pn.hpp"
#include "hybridreg/pn_cost.hpp"
#include "hybridreg/validate.hpp"
#include "interrupt_callback.hpp"
#include "min_norm.hpp"
#include "noise.hpp"
#include "normal_equations.hpp"
#include "pn_internal.hpp"

namespace hybridreg {
namespace {

// A polish step may raise the cost by rounding only: near the minimum the
// cost changes by less than 1e-12 of itself along a Newton step.
constexpr double kPolishCostSlack = 1e-12;
// A polish step whose Jacobi-scaled size (the residual change it causes) is
// below this fraction of the residual norm ends the polish.
constexpr double kPolishNegligibleStep = 1e-8;

const LinearizeOptions kWithCurvature{/*curvature=*/true};

// One residual block per measurement on the blocks of p; the problem owns
// the cost functions, the loss and the manifolds.
void BuildProblem(const Poses& A, const Poses& B, const Poses& C, const PnOptions& options,
                  bool with_loss, Parameters* p, ceres::Problem* problem) {
  ceres::LossFunction* loss = with_loss ? MakeLoss(options.loss, options.loss_scale) : nullptr;
  for (std::size_t i = 0; i < A.size(); ++i) {
    const PnMeasurement measurement(A[i], B[i], C[i], options.w_rot, options.w_trans);
    ceres::CostFunction* cost = options.jacobian == PnJacobian::kAutodiff
                                    ? HybridResidual::Create(measurement)
                                    : HybridResidualAnalytic::Create(measurement);
    problem->AddResidualBlock(cost, loss, p->q_x, p->t_x, p->q_y, p->t_y, p->q_z, p->t_z);
  }
  for (double* q : {p->q_x, p->q_y, p->q_z}) {
    problem->SetManifold(q, new RightQuaternionManifold);
  }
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
  NormalEquations current = Linearize(residuals, *p, kWithCurvature);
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
    const NormalEquations next = Linearize(residuals, trial, kWithCurvature);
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

}  // namespace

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

PnResult SolvePnUnchecked(const Poses& A, const Poses& B, const Poses& C, const Pose& X0,
                          const Pose& Y0, const Pose& Z0, const PnOptions& options) {
  Parameters p = MakeParameters(X0, Y0, Z0);
  ceres::Problem problem;
  BuildProblem(A, B, C, options, /*with_loss=*/true, &p, &problem);

  ceres::Solver::Options solver_options;
  solver_options.minimizer_type = ceres::TRUST_REGION;
  solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver_options.linear_solver_type = options.linear_solver == PnLinearSolver::kDenseQr
                                          ? ceres::DENSE_QR
                                          : ceres::DENSE_NORMAL_CHOLESKY;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  solver_options.num_threads = options.num_threads;
  solver_options.gradient_tolerance = options.gradient_tolerance;
  // The paper-weighted cost has flat valleys where cost differences fall below
  // rounding before the gradient vanishes; non-monotonic steps let LM finish.
  solver_options.use_nonmonotonic_steps = true;
  InterruptCallback interrupt;
  solver_options.callbacks.push_back(&interrupt);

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
    CheckInterrupt();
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
                      " step(s), scaled gradient " + FormatG(outcome.gradient_before, 3) + " -> " +
                      FormatG(outcome.gradient_after, 3);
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
    HybridTangentResidual(PnMeasurement(A[i], B[i], C[i], options.w_rot, options.w_trans))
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

PnResult SolvePn(const Poses& A, const Poses& B, const Poses& C, const Pose& X0, const Pose& Y0,
                 const Pose& Z0, const PnOptions& options) {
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
      Linearize(MakeTangentResiduals(A, B, C, options.w_rot, options.w_trans), p, kWithCurvature)
          .curvature;
  return linearization;
}

double PnObjective(const Poses& A, const Poses& B, const Poses& C, const Pose& X, const Pose& Y,
                   const Pose& Z, const PnOptions& options) {
  CheckData(A, B, C);
  CheckOptions(options, /*check_weights=*/true);
  return PnObjectiveUnchecked(A, B, C, X, Y, Z, options);
}

}  // namespace hybridreg
