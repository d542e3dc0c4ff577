// Reference: the paper (seed 000), Section 5: random starts with translations
// in [-1000, 1000], repeated until the residual norms of the best solutions
// agree to 1e-6. The weighting (variance components) and the robust losses
// are this library's additions, see pn.hpp. This file: reweighting and
// multistart around SolvePn.

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include "hybridreg/pn.hpp"
#include "hybridreg/residuals.hpp"
#include "noise.hpp"
#include "pn_internal.hpp"

namespace hybridreg {
namespace {

double RelativeChange(double updated, double current) {
  return std::abs(updated - current) / std::abs(current);
}

}  // namespace

PnRegistration RegisterPn(const Poses& A, const Poses& B, const Poses& C, const Pose& X0,
                          const Pose& Y0, const Pose& Z0, const PnRegistrationOptions& options) {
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
        EstimateResidualSigmasUnchecked(A, B, C, X0, Y0, Z0, w_rot0, w_trans0, robust);
    if (automatic) {
      solve.w_rot = 1.0 / start.sigma_rot;
      solve.w_trans = 1.0 / start.sigma_trans;
    }
    if (robust) {
      ComputeSquaredParts(A, B, C, X0, Y0, Z0, &rot, &trans);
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
    sigmas = EstimateResidualSigmasUnchecked(A, B, C, X, Y, Z, solve.w_rot, solve.w_trans, robust);
    if (!iterate) break;

    const double w_rot = automatic ? 1.0 / sigmas.sigma_rot : solve.w_rot;
    const double w_trans = automatic ? 1.0 / sigmas.sigma_trans : solve.w_trans;
    double change =
        std::max(RelativeChange(w_rot, solve.w_rot), RelativeChange(w_trans, solve.w_trans));
    double loss_scale = solve.loss_scale;
    if (robust) {
      ComputeSquaredParts(A, B, C, X, Y, Z, &rot, &trans);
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

  ComputeSquaredParts(A, B, C, X, Y, Z, &rot, &trans);
  reg.standardized_rotation = rot.cwiseSqrt() / sigmas.sigma_rot;
  reg.standardized_translation = trans.cwiseSqrt() / sigmas.sigma_trans;
  reg.standardized =
      (reg.standardized_rotation.cwiseAbs2() + reg.standardized_translation.cwiseAbs2())
          .cwiseSqrt();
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
  if (robust) reg.message.append("; loss ").append(Name(options.solve.loss));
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
    throw std::invalid_argument("agreement_tolerance must be >= 0 and translation_range finite");
  }

  const double length = LengthScale({&A, &B, &C});
  const double range = ms.translation_range > 0.0 ? ms.translation_range : length;
  PnOptions solve = options.solve;
  solve.loss = PnLoss::kNone;
  if (automatic) {
    solve.w_rot = 1.0;
    solve.w_trans = 1.0 / length;
  }
  const double floor =
      1e-9 * std::sqrt(static_cast<double>(A.size())) * (solve.w_rot + solve.w_trans * length);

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
