// Covariance of the estimate at a solution of A_i X = Y B_i Z C_i;
// conventions in uncertainty.hpp.
//
// Reference: the covariance is the usual first-order one of a weighted
// least-squares estimate, cov = N^+ J^T W S W J N^+ (e.g. Hartley and
// Zisserman, Multiple View Geometry, 2nd ed., Sec. 5.2); a gauge fixed by a
// rule is handled as a minimal constraint, the covariance moved onto it by
// the oblique projector I - G (D G)^-1 D (Triggs et al., Bundle Adjustment -
// A Modern Synthesis, Sec. 9; geodesy's S-transformation).
//
// Not ceres::Covariance: it gives (J^T J)^+ only (this needs the sandwich with
// IRLS weights and sigmas other than 1 / w, and a gauge rule's oblique
// projector), and it is slower and grows with n: `hybridreg-bench --method
// ceres-covariance` against `--method analysis` (DENSE_SVD, which a near-gauge
// needs) measured 223 us vs 58 us for the whole analysis at n = 20, and 375 ms
// and +212 MiB peak vs 16 ms and +5 MiB at n = 20000 (/usr/bin/time -f %M).

#include <Eigen/LU>
#include <cmath>
#include <limits>

#include "analysis_internal.hpp"

namespace hybridreg {

void ComputeCovariance(const NormalEquations& equations, bool with_loss,
                       const DeterminedSpace& determined, const std::vector<Gauge>& gauges,
                       const AnalysisOptions& options, const Pose& X, const Pose& Z,
                       Analysis* analysis) {
  const TangentVector inverse_scale = analysis->column_scale.cwiseInverse();
  // Sandwich N^+ M N^+ in scaled coordinates: N^+ = V S^-2 V^T, M = J^T
  // Cov(r) J with Cov(r) per measurement rho'_i^2 W diag(sigma^2) W (J
  // already carries sqrt(rho'_i)).
  const double noise_rot = options.w_rot * analysis->sigma_rot;
  const double noise_trans = options.w_trans * analysis->sigma_trans;
  const Matrix18d& meat_rot = with_loss ? equations.meat_rot : equations.normal_rot;
  const Matrix18d& meat_trans = with_loss ? equations.meat_trans : equations.normal_trans;
  const TangentMatrix meat =
      inverse_scale.asDiagonal() *
      (noise_rot * noise_rot * meat_rot + noise_trans * noise_trans * meat_trans) *
      inverse_scale.asDiagonal();
  const TangentMatrix normal_inverse = determined.directions *
                                       determined.values.cwiseAbs2().cwiseInverse().asDiagonal() *
                                       determined.directions.transpose();
  TangentMatrix covariance = normal_inverse * meat * normal_inverse;
  // Project the gauges out: a rule's oblique projector, else orthogonally.
  for (std::size_t g = 0; g < gauges.size(); ++g) {
    const UnobservableSubspace& subspace = analysis->unobservable[g];
    const Eigen::Matrix<double, kTangentSize, 3>& basis = determined.gauge_bases[g];
    TangentMatrix projector = TangentMatrix::Identity();
    if (subspace.fixed_by_rule) {
      const Eigen::Matrix<double, 3, kTangentSize> constraint =
          RuleConstraint(options, gauges[g].mean_rotation, X, Z) * inverse_scale.asDiagonal();
      const Eigen::Matrix3d dg = constraint * basis;
      projector -= basis * dg.fullPivLu().solve(constraint);
    } else {
      projector -= subspace.directions * subspace.directions.transpose();
    }
    covariance = (projector * covariance * projector.transpose()).eval();
  }
  for (const UnobservableSubspace& subspace : analysis->unobservable) {
    if (subspace.kind != "numerical") continue;
    const TangentMatrix projector =
        TangentMatrix::Identity() - subspace.directions * subspace.directions.transpose();
    covariance = (projector * covariance * projector).eval();
  }
  analysis->covariance = inverse_scale.asDiagonal() * covariance * inverse_scale.asDiagonal();
  analysis->covariance = 0.5 * (analysis->covariance + analysis->covariance.transpose()).eval();
  if (FindGauge(gauges, GaugeKind::kTool) != nullptr &&
      (options.rule == GaugeRule::kPriorX || options.rule == GaugeRule::kPriorZ)) {
    // The prior's translation is the user's value: exactly zero variance
    // (the projector leaves rounding there).
    const int first = options.rule == GaugeRule::kPriorX ? 3 : 15;
    analysis->covariance.middleRows<3>(first).setZero();
    analysis->covariance.middleCols<3>(first).setZero();
  }
  analysis->standard_deviation = analysis->covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
  for (const UnobservableSubspace& subspace : analysis->unobservable) {
    if (subspace.fixed_by_rule) continue;
    for (Eigen::Index j = 0; j < subspace.directions.cols(); ++j) {
      for (int k = 0; k < kTangentSize; ++k) {
        if (std::abs(subspace.directions(k, j)) >= kTouchedTolerance) {
          analysis->standard_deviation(k) = std::numeric_limits<double>::infinity();
        }
      }
    }
  }
}

}  // namespace hybridreg
