#pragma once
// The ML problem (ml.hpp): the lock groups, the residual blocks at an
// estimate, and the fit that solves, re-linearises and re-estimates the
// noise until both settle.

#include <array>
#include <vector>

#include "hybridreg/ml.hpp"
#include "ml_cost.hpp"
#include "ml_noise.hpp"

namespace hybridreg::ml {

// One lock group: the measurements with one label, its pose's stream.
struct Group {
  Lock lock = Lock::kNone;
  int stream = -1;
  std::vector<int> members;
  bool repeated = false;  // its readings repeat exactly
};

// The unknowns: X, Y, Z, then one pose per group.
using Unknowns = Poses;

// Everything one problem needs; `active` selects the measurements.
class MlProblem {
 public:
  MlProblem(const Poses& A, const Poses& B, const Poses& C, const std::vector<Lock>& locks,
            const MlOptions& options);

  const std::vector<Group>& groups() const { return groups_; }
  int GroupCount() const { return static_cast<int>(groups_.size()); }
  int MeasurementCount() const { return static_cast<int>(locks_.size()); }
  MlNoiseModel noise_model() const { return options_.noise_model; }
  double loss_scale() const { return options_.loss_scale; }
  double length_scale() const { return length_scale_; }
  const Pose& Reading(int stream, int i) const { return (*streams_[stream])[i]; }
  // Per stream: one of its lock groups repeats exactly.
  std::array<bool, kStreams> repeated() const;
  void SetActive(std::vector<bool> active) { active_ = std::move(active); }

  // X, Y, Z given; each group at the chordal mean of its active readings.
  Unknowns Start(const Pose& X, const Pose& Y, const Pose& Z) const;

  // The residual blocks at the unknowns: per active measurement its chain
  // block, then the priors (one per locked reading, one per repeating
  // group). measurement_of()[b] says whose block b is (-1: a group's prior).
  std::vector<BlockLinearization> Linearize(const Unknowns& unknowns);
  const std::vector<int>& measurement_of() const { return measurement_of_; }

  // The raw residuals of the blocks of the last Linearize at other unknowns.
  std::vector<Vector6> Residuals(const Unknowns& unknowns) const;

 private:
  const std::array<const Poses*, 3> streams_;
  const std::vector<Lock> locks_;
  const MlOptions options_;
  std::vector<Group> groups_;
  std::vector<int> group_of_;  // per measurement, -1 for none
  const RelativeScales scales_;
  const double length_scale_;  // se3.hpp's LengthScale of A, B, C
  std::vector<bool> active_;
  std::vector<int> measurement_of_;
  std::vector<int> reading_of_;  // per block: -1 for a chain, the reading's measurement for a prior
};

// IRLS weights rho'(|W r|^2) of the Cauchy loss, per block.
std::vector<double> CauchyWeights(const std::vector<BlockLinearization>& blocks,
                                  const std::vector<double>& theta, double scale);

struct FitReport {
  int iterations = 0;  // Gauss-Newton steps
  int noise_iterations = 0;
  bool converged = false;
  std::vector<BlockLinearization> blocks;  // at the returned unknowns
  double objective = 0.0;                  // at the returned unknowns (with the loss)
};

// Gauss-Newton on the accumulated normal equations, each step re-linearising
// the residuals and their covariances at the estimate and (estimate: when the
// noise is not given) re-estimating the noise until an update moves the
// covariances by less than 1 %; done when, with the noise settled, the step is
// below 1e-3 standard deviations; at most max_rounds steps. robust: Cauchy
// loss by IRLS. theta: the noise in (given, a warm start, or empty to start
// from scratch) and out.
FitReport Fit(MlProblem* problem, bool estimate, bool robust, int max_rounds, Unknowns* unknowns,
              std::vector<double>* theta);

}  // namespace hybridreg::ml
