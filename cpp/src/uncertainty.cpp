// Observability, noise and covariance at a solution of A_i X = Y B_i Z C_i:
// the entry points; the steps are in observability.cpp, noise.cpp and
// covariance.cpp, the gauges in gauge.cpp. Conventions in uncertainty.hpp.

#include "hybridreg/uncertainty.hpp"

#include <cmath>
#include <memory>
#include <stdexcept>

#include "analysis_internal.hpp"
#include "hybridreg/validate.hpp"
#include "noise.hpp"
#include "normal_equations.hpp"
#include "pn_internal.hpp"

namespace hybridreg {

void CheckAnalysisInputs(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                         const Pose& Y, const Pose& Z, double w_rot, double w_trans) {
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

void CheckAnalysisOptions(const AnalysisOptions& options) {
  if (options.loss != PnLoss::kNone && !IsPositive(options.loss_scale)) {
    throw std::invalid_argument("loss_scale must be positive and finite, got " +
                                std::to_string(options.loss_scale));
  }
  if (!std::isfinite(options.sigma_rot) || !std::isfinite(options.sigma_trans)) {
    throw std::invalid_argument("sigma_rot and sigma_trans must be finite");
  }
  if (!options.prior.allFinite()) throw std::invalid_argument("the gauge prior must be finite");
}

double AnalysisObjective(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                         const Pose& Y, const Pose& Z, const AnalysisOptions& options) {
  PnOptions objective;
  objective.w_rot = options.w_rot;
  objective.w_trans = options.w_trans;
  objective.loss = options.loss;
  objective.loss_scale = options.loss_scale;
  return PnObjectiveUnchecked(A, B, C, X, Y, Z, objective);
}

Linearization LinearizeHybrid(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                              const Pose& Y, const Pose& Z, double w_rot, double w_trans) {
  CheckAnalysisInputs(A, B, C, X, Y, Z, w_rot, w_trans);
  constexpr int kRows = kHybridResidualSize;
  const Eigen::Index n = static_cast<Eigen::Index>(A.size());
  const Parameters p = MakeParameters(X, Y, Z);
  Linearization result;
  result.residuals.resize(kRows * n);
  result.jacobian.resize(kRows * n, kTangentSize);
  HybridTangentResidual::TangentJacobian jacobian;
  for (Eigen::Index i = 0; i < n; ++i) {
    HybridTangentResidual(PnMeasurement(A[i], B[i], C[i], w_rot, w_trans))
        .Evaluate(p.q_x, p.t_x, p.q_y, p.t_y, p.q_z, p.t_z, result.residuals.data() + kRows * i,
                  &jacobian);
    result.jacobian.middleRows<kRows>(kRows * i) = jacobian;
  }
  return result;
}

Analysis AnalyzeSolution(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                         const Pose& Y, const Pose& Z, const AnalysisOptions& options) {
  CheckAnalysisInputs(A, B, C, X, Y, Z, options.w_rot, options.w_trans);
  CheckAnalysisOptions(options);
  // The weighted (and, with a loss, IRLS-weighted) normal equations.
  const std::unique_ptr<ceres::LossFunction> loss(MakeLoss(options.loss, options.loss_scale));
  LinearizeOptions linearize;
  linearize.loss = loss.get();
  const NormalEquations equations =
      Linearize(MakeTangentResiduals(A, B, C, options.w_rot, options.w_trans),
                MakeParameters(X, Y, Z), linearize);
  Analysis analysis;
  analysis.objective = equations.cost;

  const std::vector<Gauge> gauges = DetectGauges(A, B, C, options.locks);
  const DeterminedSpace determined = AnalyzeObservability(
      equations.normal_rot + equations.normal_trans, gauges, X, Y, Z, options.rule, &analysis);

  // Noise: redundancies from the hat matrix as PN's variance components;
  // the sigmas as given, or estimated (robust, from medians, with a loss).
  Eigen::VectorXd rot, trans;
  ComputeSquaredParts(A, B, C, X, Y, Z, &rot, &trans);
  const VarianceComponents noise =
      ResidualSigmasFromParts(ComputeHatTraces(equations.normal_rot, equations.normal_trans), rot,
                              trans, options.loss != PnLoss::kNone, LengthScale({&A, &B, &C}));
  analysis.redundancy_rot = noise.redundancy_rot;
  analysis.redundancy_trans = noise.redundancy_trans;
  const bool given = options.sigma_rot > 0.0 && options.sigma_trans > 0.0;
  analysis.sigma_rot = given ? options.sigma_rot : noise.sigma_rot;
  analysis.sigma_trans = given ? options.sigma_trans : noise.sigma_trans;

  ComputeCovariance(equations, loss != nullptr, determined, gauges, options, X, Z, &analysis);
  return analysis;
}

}  // namespace hybridreg
