// The ML problem and its fit (ml_problem.hpp).
//
// Why not a Ceres problem: Ceres keeps the Jacobian of every residual row
// (6 rows per block, 24 columns: ~1.4 GB at n = 10^6 with DENSE_NORMAL_CHOLESKY)
// and a new problem per re-linearisation, and its autodiff Jets were most of
// the time. The unknowns are 18 + 6 per group whatever n is, so each pass
// linearises the blocks one at a time from the hand-derived Jacobians
// (ml_cost.hpp, tested against autodiff) and accumulates what it needs (the
// normal equations, the noise's sums): linear time, and no memory that grows
// with n beyond the readings (bench/scale.py measures both).

#include "ml_problem.hpp"

#include <algorithm>
#include <cmath>

#include "hybridreg/interrupt.hpp"

namespace hybridreg::ml {
namespace {

// Readings of a group repeat exactly when every one is within these of the
// first (radians; translation relative to 1 + its norm).
constexpr double kRepeatRotation = 1e-12;
constexpr double kRepeatTranslation = 1e-12;
// Settled: the step is below 1e-2 standard deviations (its squared norm in
// the metric of the normal matrix; the steps shrink by 10x or more per
// round, so the estimate is within about that of its optimum, far below
// its error), and the noise once an update moved the covariances by less
// than 1 % (VarianceUpdate::change). A step is line-searched unless it is
// below one standard deviation (kLineSearchStep) and moves no unknown by
// kLinearMove or more (radians, length scales): the residuals are then
// linear to far better than the step, and checking it cost an objective pass
// per round, a sixth of a solve. Every step below one standard deviation
// that the check halved in the tests, bench/ml_checks.py and
// bench/efficiency.py moved an unknown by 0.05 or more (badly determined
// problems of 3 or 6 measurements); larger steps were halved with moves
// down to 0.003.
constexpr double kStepSettled = 1e-4;
constexpr double kLineSearchStep = 1.0;
constexpr double kLinearMove = 1e-2;
constexpr double kNoiseSettled = 1e-2;
constexpr int kMaxHalvings = 30;
// Or settled, noise or not: no unknown moves by more than this (radians, and
// lengths in units of the data's length scale), as Ceres' parameter
// tolerance. On exact data the estimated noise is round-off, and so are the
// steps in its units.
constexpr double kStepPrecision = 1e-10;
// Noise updates (of the free components) per Gauss-Newton step: one, so
// that the unknowns and the noise move to their joint fixed point together
// (iterating the noise to its fixed point at every step was 1.5x the passes,
// most of them at unknowns the next step leaves).
constexpr int kNoiseUpdatesPerStep = 1;

bool Repeats(const Poses& stream, const std::vector<int>& members) {
  const Pose& first = stream[members.front()];
  for (int i : members) {
    const Pose& other = stream[i];
    if (RotationAngle(first.topLeftCorner<3, 3>(), other.topLeftCorner<3, 3>()) > kRepeatRotation)
      return false;
    const double length = 1.0 + first.topRightCorner<3, 1>().norm();
    if ((first.topRightCorner<3, 1>() - other.topRightCorner<3, 1>()).norm() >
        kRepeatTranslation * length)
      return false;
  }
  return true;
}

// pose (+) (phi, rho) = (R Exp(phi), t + rho).
Pose Moved(const Pose& pose, const Vector6& step) {
  Pose out = pose;
  out.topLeftCorner<3, 3>() = pose.topLeftCorner<3, 3>() * Exp(step.head<3>());
  out.topRightCorner<3, 1>() += step.tail<3>();
  return out;
}

Unknowns Moved(const Unknowns& unknowns, const Eigen::VectorXd& step) {
  Unknowns out(unknowns.size());
  for (size_t k = 0; k < unknowns.size(); ++k) {
    out[k] = Moved(unknowns[k], step.segment<6>(6 * k));
  }
  return out;
}

// Largest move of the step: radians for the rotations, lengths over `length`.
double LargestMove(const Eigen::VectorXd& step, double length) {
  double largest = 0.0;
  for (Eigen::Index k = 0; k < step.size(); ++k) {
    largest = std::max(largest, std::abs(step(k)) / (k % 6 < 3 ? 1.0 : length));
  }
  return largest;
}

}  // namespace

MlProblem::MlProblem(const Poses& A, const Poses& B, const Poses& C, const std::vector<Lock>& locks,
                     const MlOptions& options)
    : streams_{&A, &B, &C},
      locks_(locks),
      options_(options),
      group_of_(locks.size(), -1),
      scales_(ComputeRelativeScales(streams_)),
      length_scale_(LengthScale({&A, &B, &C})),
      active_(locks.size(), true) {
  for (Lock lock : {Lock::kC, Lock::kB, Lock::kA}) {
    Group group;
    group.lock = lock;
    group.stream = StreamOf(lock);
    group.members = Members(locks, lock);
    if (group.members.empty()) continue;
    group.repeated = Repeats(*streams_[group.stream], group.members);
    for (int i : group.members) group_of_[i] = static_cast<int>(groups_.size());
    groups_.push_back(group);
  }
  gauges_ = DetectGauges(A, B, C, locks);
}

Eigen::VectorXd MlProblem::WithoutGauges(const Eigen::VectorXd& step,
                                         const Unknowns& unknowns) const {
  if (gauges_.empty()) return step;
  Eigen::MatrixXd basis(kTangentSize, 3 * static_cast<int>(gauges_.size()));
  for (std::size_t k = 0; k < gauges_.size(); ++k) {
    basis.middleCols<3>(3 * static_cast<int>(k)) =
        GaugeBasis(gauges_[k], unknowns[0], unknowns[1], unknowns[2]);
  }
  // Orthogonal projection in the tangent metric of X, Y, Z (the gauges do not
  // move the group poses).
  const Eigen::MatrixXd q =
      basis.householderQr().householderQ() * Eigen::MatrixXd::Identity(kTangentSize, basis.cols());
  Eigen::VectorXd out = step;
  out.head<kTangentSize>() -= q * (q.transpose() * step.head<kTangentSize>());
  return out;
}

std::array<bool, kStreams> MlProblem::repeated() const {
  std::array<bool, kStreams> out{};
  for (const Group& group : groups_) out[group.stream] = out[group.stream] || group.repeated;
  return out;
}

Unknowns MlProblem::Start(const Pose& X, const Pose& Y, const Pose& Z) const {
  Unknowns unknowns{X, Y, Z};
  for (const Group& group : groups_) {
    Poses readings;
    for (int i : group.members) {
      if (active_[i]) readings.push_back(Reading(group.stream, i));
    }
    if (readings.empty()) readings.push_back(Reading(group.stream, group.members[0]));
    unknowns.push_back(ChordalMean(readings));
  }
  return unknowns;
}

BlockLinearization MlProblem::Chain(int i, const Unknowns& unknowns) const {
  const int g = group_of_[i];
  const Pose& group = g >= 0 ? unknowns[3 + g] : unknowns[0];  // unused for Lock::kNone
  BlockLinearization block = LinearizeChain(Reading(0, i), Reading(1, i), Reading(2, i), locks_[i],
                                            unknowns[0], unknowns[1], unknowns[2], group);
  block.measurement = i;
  block.group = g;
  AddNoiseFactors(options_.noise_model, scales_, {&Reading(0, i), &Reading(1, i), &Reading(2, i)},
                  &block);
  return block;
}

BlockLinearization MlProblem::Prior(int i, int g, const Unknowns& unknowns) const {
  const Pose& reading = Reading(groups_[g].stream, i);
  BlockLinearization block = LinearizePrior(reading, groups_[g].stream, unknowns[3 + g]);
  block.measurement = i;
  block.group = g;
  AddNoiseFactors(options_.noise_model, scales_, {&reading, &reading, &reading}, &block);
  return block;
}

Vector6 MlProblem::ResidualAt(const BlockLinearization& block, const Unknowns& unknowns) const {
  const int i = block.measurement;
  const int g = block.group;
  if (block.prior) return PriorResidual(Reading(groups_[g].stream, i), unknowns[3 + g]);
  return ChainResidual(Reading(0, i), Reading(1, i), Reading(2, i), locks_[i], unknowns[0],
                       unknowns[1], unknowns[2], g >= 0 ? unknowns[3 + g] : unknowns[0]);
}

void MlProblem::Visit(const Unknowns& unknowns, const UnitVisitor& visit) const {
  // Blocks built in place (2 KB each: an assignment's copy was 3 % of a solve).
  for (int i = 0; i < MeasurementCount(); ++i) {
    if (!active_[i]) continue;
    const int g = group_of_[i];
    if (g >= 0 && !groups_[g].repeated) {
      const BlockLinearization unit[2] = {Chain(i, unknowns), Prior(i, g, unknowns)};
      visit(i, unit, 2);
    } else {
      const BlockLinearization chain = Chain(i, unknowns);
      visit(i, &chain, 1);
    }
  }
  // A repeating group's readings are copies of one: one prior, of the first active.
  for (int g = 0; g < GroupCount(); ++g) {
    if (!groups_[g].repeated) continue;
    for (int i : groups_[g].members) {
      if (!active_[i]) continue;
      const BlockLinearization prior = Prior(i, g, unknowns);
      visit(-1, &prior, 1);
      break;
    }
  }
}

BlockSource MlProblem::Blocks(const Unknowns& unknowns) const {
  return [this, unknowns](const UnitVisitor& visit) { Visit(unknowns, visit); };
}

double MlProblem::Objective(const Unknowns& at, const Unknowns& trial,
                            const std::vector<double>& theta, double robust_scale) const {
  const double c2 = robust_scale * robust_scale;
  double sum = 0.0;
  Visit(at, [&](int, const BlockLinearization* blocks, int count) {
    CheckInterrupt();
    for (int j = 0; j < count; ++j) {
      const double s = (Whitening(blocks[j], theta) * ResidualAt(blocks[j], trial)).squaredNorm();
      sum += robust_scale > 0.0 ? c2 * std::log1p(s / c2) : s;
    }
  });
  return sum;
}

FitReport Fit(MlProblem* problem, bool estimate, bool robust, int max_rounds, Unknowns* unknowns,
              std::vector<double>* theta) {
  const int groups = problem->GroupCount();
  const double robust_scale = robust ? problem->loss_scale() : 0.0;
  auto estimate_noise = [&]() {
    return EstimateStreamVariancesReml(problem->noise_model(), problem->Blocks(*unknowns), groups,
                                       problem->repeated(), kNoiseUpdatesPerStep,
                                       problem->length_scale(), theta);
  };
  FitReport report;
  // The last noise pass's system, at the current unknowns and the theta
  // before that pass's update: the next step starts from it (one pass per
  // round while the noise is estimated). The step's weights lag the noise
  // by one update; the fixed point is the same.
  VarianceUpdate noise;
  bool reuse = false;
  if (estimate && theta->empty()) {
    noise = estimate_noise();
    report.noise_iterations += noise.updates;
    reuse = robust_scale == 0.0;  // the noise passes are plain squares
  }
  // A weakly determined component (a stream seen only through the chain
  // residuals) creeps for many rounds while moving the covariances, and so
  // the estimate, by far less than its standard deviation: the noise is held
  // once an update moves the covariances by less than kNoiseSettled.
  bool noise_settled = !estimate;
  for (int round = 0; round < max_rounds && !report.converged; ++round) {
    const bool at_theta = !reuse;
    const std::vector<double>& weights = reuse ? noise.system_theta : *theta;
    WhitenedSystem system = reuse
                                ? std::move(noise.system)
                                : Whiten(problem->Blocks(*unknowns), groups, *theta, robust_scale);
    reuse = false;
    const Eigen::VectorXd step =
        problem->WithoutGauges(-(system.normal_inverse * system.gradient), *unknowns);
    // step^T N step: the squared step in standard deviations.
    const double step_size = -step.dot(system.gradient);
    if (!std::isfinite(step_size)) break;  // diverged: not converged, the caller says so
    // Unknowns that no longer move are converged whatever the noise does (on
    // exact data it is round-off, and its updates need not settle).
    const double move = LargestMove(step, problem->length_scale());
    const bool still = move < kStepPrecision;
    // Settled with the system at theta: the step is not taken, so that the
    // estimate is where the system was evaluated and the caller can use it.
    if (at_theta && ((noise_settled && step_size < kStepSettled) || still)) {
      report.converged = true;
      report.system = std::move(system);
      break;
    }
    Unknowns trial = Moved(*unknowns, step);
    if (step_size > kLineSearchStep || move >= kLinearMove) {  // halve until it decreases
      double fraction = 1.0;
      for (int halving = 0; halving < kMaxHalvings; ++halving) {
        if (problem->Objective(*unknowns, trial, weights, robust_scale) <= system.objective) break;
        fraction *= 0.5;
        trial = Moved(*unknowns, fraction * step);
      }
    }
    *unknowns = trial;
    ++report.iterations;
    if (!noise_settled) {
      noise = estimate_noise();
      report.noise_iterations += noise.updates;
      noise_settled = noise.change < kNoiseSettled;
      reuse = robust_scale == 0.0;
    }
    report.converged = (noise_settled && step_size < kStepSettled) || still;
  }
  return report;
}

}  // namespace hybridreg::ml
