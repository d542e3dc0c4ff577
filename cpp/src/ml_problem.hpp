#pragma once
// The ML problem (ml.hpp): the lock groups, the residual blocks at an
// estimate, and the fit that solves, re-linearises and re-estimates the
// noise until both settle.

#include <array>
#include <optional>
#include <vector>

#include "hybridreg/ml.hpp"
#include "hybridreg/uncertainty.hpp"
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

  // The step without its components along the data's translational gauges
  // (uncertainty.hpp): along them every estimate fits equally well, so a step
  // there only drifts (it did, by ~75 mm a step on a triglide's data), and
  // the pipeline's gauge rule sets them afterwards.
  Eigen::VectorXd WithoutGauges(const Eigen::VectorXd& step, const Unknowns& unknowns) const;

  // The residual blocks at the unknowns (a copy is kept), unit by unit:
  // per active measurement its chain block and, when it is locked, its
  // reading's prior; then one prior per repeating group (measurement -1).
  BlockSource Blocks(const Unknowns& unknowns) const;

  // sum rho(|W r|^2) over the blocks at `trial`, W from their linearisation
  // at `at` (robust_scale as ml_noise.hpp's Whiten): the line search's
  // objective, in one metric for both points.
  double Objective(const Unknowns& at, const Unknowns& trial, const std::vector<double>& theta,
                   double robust_scale) const;

 private:
  void Visit(const Unknowns& unknowns, const UnitVisitor& visit) const;
  // The block of measurement i's chain, and of the prior of its reading of
  // group g's stream.
  BlockLinearization Chain(int i, const Unknowns& unknowns) const;
  BlockLinearization Prior(int i, int g, const Unknowns& unknowns) const;
  // A block's raw residual at other unknowns.
  Vector6 ResidualAt(const BlockLinearization& block, const Unknowns& unknowns) const;

  const std::array<const Poses*, 3> streams_;
  const std::vector<Lock> locks_;
  const MlOptions options_;
  std::vector<Group> groups_;
  std::vector<Gauge> gauges_;
  std::vector<int> group_of_;  // per measurement, -1 for none
  const RelativeScales scales_;
  const double length_scale_;  // se3.hpp's LengthScale of A, B, C
  std::vector<bool> active_;
};

struct FitReport {
  int iterations = 0;  // Gauss-Newton steps
  int noise_iterations = 0;
  bool converged = false;
  // The whitened system at the returned unknowns and theta, when the fit
  // ended with one (else the caller whitens).
  std::optional<WhitenedSystem> system;
};

// Gauss-Newton on the accumulated normal equations, each step re-linearising
// the residuals and their covariances at the estimate and (estimate: when the
// noise is not given) updating the noise once, until an update moves the
// covariances by less than 1 %; done when, with the noise settled, the step is
// below 1e-2 standard deviations (then not taken); at most max_rounds steps. robust: Cauchy
// loss by IRLS. theta: the noise in (given, a warm start, or empty to start
// from scratch) and out.
FitReport Fit(MlProblem* problem, bool estimate, bool robust, int max_rounds, Unknowns* unknowns,
              std::vector<double>* theta);

}  // namespace hybridreg::ml
