#pragma once
// The steps of AnalyzeSolution (uncertainty.cpp): gauges (gauge.cpp),
// observability (observability.cpp) and covariance (covariance.cpp), all on
// the 18 x 18 normal equations of normal_equations.hpp. Internal header.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "hybridreg/uncertainty.hpp"
#include "normal_equations.hpp"

namespace hybridreg {

// Input checks of the analysis entry points (std::invalid_argument).
void CheckAnalysisInputs(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                         const Pose& Y, const Pose& Z, double w_rot, double w_trans);
void CheckAnalysisOptions(const AnalysisOptions& options);

// sum_i rho(|r_i|^2) of the weighted residuals at X, Y, Z.
double AnalysisObjective(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                         const Pose& Y, const Pose& Z, const AnalysisOptions& options);

const Gauge* FindGauge(const std::vector<Gauge>& gauges, GaugeKind kind);

// Jacobian (3 x 18, natural units) of the gauge rule's constraint c(x) = 0.
Eigen::Matrix<double, 3, kTangentSize> RuleConstraint(const AnalysisOptions& options,
                                                      const Eigen::Matrix3d& mean_rotation_c,
                                                      const Pose& X, const Pose& Z);

// What the covariance needs from the observability step, in column-scaled
// coordinates (every column of J scaled to unit norm).
struct DeterminedSpace {
  Eigen::MatrixXd directions;  // singular vectors above kUnobservableTolerance
  Eigen::VectorXd values;      // their singular values (absolute)
  std::vector<Eigen::Matrix<double, kTangentSize, 3>> gauge_bases;  // one per gauge
};

// Fills the observability fields of the analysis (column_scale, singular
// values, condition numbers, unobservable subspaces, weak directions,
// rank_deficiency) from N = J^T J.
DeterminedSpace AnalyzeObservability(const Matrix18d& normal, const std::vector<Gauge>& gauges,
                                     const Pose& X, const Pose& Y, const Pose& Z, GaugeRule rule,
                                     Analysis* analysis);

// Fills covariance and standard_deviation (needs the sigmas and the
// observability fields).
void ComputeCovariance(const NormalEquations& equations, bool with_loss,
                       const DeterminedSpace& determined, const std::vector<Gauge>& gauges,
                       const AnalysisOptions& options, const Pose& X, const Pose& Z,
                       Analysis* analysis);

}  // namespace hybridreg
