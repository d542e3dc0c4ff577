// Hand-eye A_i X = Y B_i (hand_eye.hpp): the weighted fit on Ceres and its pipeline.
//
// Reference: the weighted least-squares refinement of a closed-form hand-eye
// start, as in Strobl and Hirzinger (IROS 2006), with the two row weights
// estimated from the residuals as PN's weighting="auto" does (pn.hpp).

#include "hybridreg/hand_eye.hpp"

#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>

#include "hybridreg/groups.hpp"
#include "hybridreg/interrupt.hpp"
#include "hybridreg/model.hpp"
#include "interrupt_callback.hpp"
#include "linalg.hpp"

namespace hybridreg {
namespace {

constexpr double kDeg = 180.0 / M_PI;
constexpr int kUnknownsPerPart = 6;  // rotations of X and Y; translations of X and Y
// Noise below these (radians; fraction of the length scale) is rounding: the
// weights of noise-free data stay finite.
constexpr double kMinRotationNoise = 1e-10;
constexpr double kMinTranslationNoiseFraction = 1e-10;
// Directions of the normal matrix weaker than this, relative to its strongest, are not
// determined (ceres::Covariance's default min_reciprocal_condition_number).
constexpr double kMinReciprocalCondition = 1e-14;

// One measurement's residual: MinimalResidual6 of the chain A X = Y B (Z =
// C = I), rotation rows times w_rot, translation rows times w_trans.
// Parameter blocks q_x, t_x, q_y, t_y; quaternions in Eigen's memory order
// (x, y, z, w) on RightQuaternionManifold.
class HandEyeResidual {
 public:
  HandEyeResidual(const Pose& tracker_from_marker, const Pose& base_from_flange, double w_rot,
                  double w_trans)
      : tracker_from_marker_(ToRigid(tracker_from_marker)),
        base_from_flange_(ToRigid(base_from_flange)),
        w_rot_(w_rot),
        w_trans_(w_trans) {}

  template <typename T>
  bool operator()(const T* const q_x, const T* const t_x, const T* const q_y, const T* const t_y,
                  T* residual) const {
    const MeasurementSides<T> sides =
        ChainMeasurement(tracker_from_marker_, base_from_flange_, IdentityFactor{},
                         RigidFromBlocks(q_x, t_x), RigidFromBlocks(q_y, t_y), IdentityFactor{});
    MinimalResidual6(sides, residual);
    for (int k = 0; k < 3; ++k) {
      residual[k] *= w_rot_;
      residual[3 + k] *= w_trans_;
    }
    return true;
  }

  static ceres::CostFunction* Create(const Pose& A, const Pose& B, double w_rot, double w_trans) {
    return new ceres::AutoDiffCostFunction<HandEyeResidual, 6, 4, 3, 4, 3>(
        new HandEyeResidual(A, B, w_rot, w_trans));
  }

 private:
  const Rigid<double> tracker_from_marker_;
  const Rigid<double> base_from_flange_;
  const double w_rot_;
  const double w_trans_;
};

// The unknowns as Ceres parameter blocks.
struct Blocks {
  Eigen::Vector4d q_x, q_y;  // x, y, z, w
  Eigen::Vector3d t_x, t_y;
};

Blocks ToBlocks(const Pose& X, const Pose& Y) {
  Blocks b;
  b.q_x = Eigen::Quaterniond(Eigen::Matrix3d(X.topLeftCorner<3, 3>())).normalized().coeffs();
  b.q_y = Eigen::Quaterniond(Eigen::Matrix3d(Y.topLeftCorner<3, 3>())).normalized().coeffs();
  b.t_x = X.topRightCorner<3, 1>();
  b.t_y = Y.topRightCorner<3, 1>();
  return b;
}

Pose ToPose(const Eigen::Vector4d& q, const Eigen::Vector3d& t) {
  Pose pose = Pose::Identity();
  pose.topLeftCorner<3, 3>() = Eigen::Quaterniond(q).normalized().toRotationMatrix();
  pose.topRightCorner<3, 1>() = t;
  return pose;
}

// Per-component noise of the unweighted residuals (radians, length unit).
std::pair<double, double> ResidualNoise(const Poses& A, const Poses& B, const Pose& X,
                                        const Pose& Y, double length) {
  double rotation = 0.0, translation = 0.0;
  for (std::size_t i = 0; i < A.size(); ++i) {
    double r[6];
    MinimalResidual6(ChainMeasurement(ToRigid(A[i]), ToRigid(B[i]), IdentityFactor{}, ToRigid(X),
                                      ToRigid(Y), IdentityFactor{}),
                     r);
    rotation += r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    translation += r[3] * r[3] + r[4] * r[4] + r[5] * r[5];
  }
  const double dof = std::max(1.0, 3.0 * static_cast<double>(A.size()) - kUnknownsPerPart);
  return {std::max(std::sqrt(rotation / dof), kMinRotationNoise),
          std::max(std::sqrt(translation / dof), kMinTranslationNoiseFraction * length)};
}

// The fit with fixed weights from (and into) blocks; its covariance when asked.
struct Fit {
  bool converged = false;
  int iterations = 0;
  bool covariance_ok = false;
  Eigen::Matrix<double, 12, 12> covariance = Eigen::Matrix<double, 12, 12>::Zero();
};

Fit FitWeighted(const Poses& A, const Poses& B, double w_rot, double w_trans, int max_iterations,
                bool with_covariance, Blocks* blocks) {
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  RightQuaternionManifold manifold;
  for (std::size_t i = 0; i < A.size(); ++i) {
    problem.AddResidualBlock(HandEyeResidual::Create(A[i], B[i], w_rot, w_trans), nullptr,
                             blocks->q_x.data(), blocks->t_x.data(), blocks->q_y.data(),
                             blocks->t_y.data());
  }
  problem.SetManifold(blocks->q_x.data(), &manifold);
  problem.SetManifold(blocks->q_y.data(), &manifold);
  Fit fit;
  if (max_iterations > 0) {
    ceres::Solver::Options options;
    options.linear_solver_type = ceres::DENSE_QR;
    options.logging_type = ceres::SILENT;
    options.max_num_iterations = max_iterations;
    InterruptCallback interrupt;
    options.callbacks.push_back(&interrupt);
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    CheckInterrupt();
    fit.converged = summary.termination_type == ceres::CONVERGENCE;
    fit.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
  }
  if (!with_covariance) return fit;
  // (J^T J)^-1 of the whitened residuals from Problem::Evaluate's tangent-space Jacobian:
  // ceres::Covariance gave the same matrices, but with it solve_hand_eye took 906 us at 20
  // poses and 516 us without (bench/hand_eye_accuracy.py's timing, the closed form 17 us).
  std::vector<double*> order = {blocks->q_x.data(), blocks->t_x.data(), blocks->q_y.data(),
                                blocks->t_y.data()};
  ceres::Problem::EvaluateOptions evaluate;
  evaluate.parameter_blocks = order;
  ceres::CRSMatrix crs;
  problem.Evaluate(evaluate, nullptr, nullptr, nullptr, &crs);
  Eigen::Matrix<double, Eigen::Dynamic, 12> jacobian =
      Eigen::Matrix<double, Eigen::Dynamic, 12>::Zero(crs.num_rows, 12);
  for (int row = 0; row < crs.num_rows; ++row) {
    for (int k = crs.rows[row]; k < crs.rows[row + 1]; ++k)
      jacobian(row, crs.cols[k]) = crs.values[k];
  }
  const SymmetricEigen normal = EigenDecompose(jacobian.transpose() * jacobian);
  const Eigen::Matrix<double, 12, 1> values = normal.eigenvalues();  // ascending
  fit.covariance_ok = values(0) > kMinReciprocalCondition * values(11);
  if (fit.covariance_ok) {
    fit.covariance = normal.eigenvectors() * values.cwiseInverse().asDiagonal() *
                     normal.eigenvectors().transpose();
  }
  return fit;
}

}  // namespace

HandEyeResult RefineHandEye(const Poses& A, const Poses& B, const Pose& X0, const Pose& Y0,
                            const HandEyeOptions& options) {
  const double length = LengthScale({&A, &B});
  HandEyeResult result;
  result.X = X0;
  result.Y = Y0;
  auto [sigma_rot, sigma_trans] = ResidualNoise(A, B, X0, Y0, length);
  Blocks blocks = ToBlocks(X0, Y0);
  Fit fit;
  const int passes = options.refine ? std::max(1, options.max_weight_passes) : 1;
  for (int pass = 0; pass < passes; ++pass) {
    fit = FitWeighted(A, B, 1.0 / sigma_rot, 1.0 / sigma_trans,
                      options.refine ? options.max_iterations : 0, !options.refine, &blocks);
    result.iterations += fit.iterations;
    if (!options.refine) break;
    const Pose X = ToPose(blocks.q_x, blocks.t_x), Y = ToPose(blocks.q_y, blocks.t_y);
    const auto [rot, trans] = ResidualNoise(A, B, X, Y, length);
    const bool settled = std::abs(rot / sigma_rot - 1.0) < kHandEyeWeightTolerance &&
                         std::abs(trans / sigma_trans - 1.0) < kHandEyeWeightTolerance;
    sigma_rot = rot;
    sigma_trans = trans;
    if (settled) break;
  }
  if (options.refine) {
    result.X = ToPose(blocks.q_x, blocks.t_x);
    result.Y = ToPose(blocks.q_y, blocks.t_y);
    result.refined = true;
    // The covariance at the final weights (the last fit's were the previous pass's).
    const bool converged = fit.converged;
    fit = FitWeighted(A, B, 1.0 / sigma_rot, 1.0 / sigma_trans, 0, true, &blocks);
    result.converged = converged;
  }
  result.rotation_noise_deg = sigma_rot * kDeg;
  result.translation_noise = sigma_trans;
  result.covariance_ok = fit.covariance_ok;
  result.covariance =
      fit.covariance_ok
          ? fit.covariance
          : Eigen::Matrix<double, 12, 12>::Constant(std::numeric_limits<double>::quiet_NaN());
  return result;
}

HandEyeOutcome RunHandEye(const ArrayView& A, const ArrayView& B, const HandEyeOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  AxYbOutcome closed = RunAxYb(A, B, options.closed_form);  // checks the poses
  HandEyeOutcome outcome;
  outcome.closed_form = closed.report;
  outcome.warnings = std::move(closed.warnings);
  const Poses a = CheckPoses("A", A);
  const Poses b = CheckPoses("B", B);
  const Poses identities(a.size(), Pose::Identity());
  const std::vector<Lock> labels(a.size(), Lock::kC);
  const AxYbResult& start_fit = outcome.closed_form.solution;
  // The closed form is the group's own fit (lock group 'C': A X_t = Y B).
  const std::vector<DkSubproblem> solved = {{Lock::kC, {}, start_fit}};
  outcome.consistency = CheckConsistency(a, b, identities, labels, &solved);
  outcome.result = RefineHandEye(a, b, start_fit.X, start_fit.Y, options);
  CheckAnswer(a, b, identities, labels, outcome.result.X, outcome.result.Y, Pose::Identity(),
              &outcome.consistency);
  outcome.residuals =
      ComputeResiduals(a, b, identities, outcome.result.X, outcome.result.Y, Pose::Identity());
  std::ostringstream message;
  message << outcome.closed_form.message;
  if (outcome.result.refined) {
    message << "; refined by the weighted fit (" << outcome.result.iterations << " steps, "
            << (outcome.result.converged ? "converged" : "NOT converged") << ")";
  }
  if (!outcome.result.covariance_ok) {
    message << "; the data do not determine every direction of X and Y (no error bars)";
  }
  outcome.message = message.str();
  outcome.solve_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return outcome;
}

}  // namespace hybridreg
