// The ML problem and its fit (ml_problem.hpp).
//
// Why not a Ceres problem: Ceres keeps the Jacobian of every residual row
// (6 rows per block, 24 columns: ~1.4 GB at n = 10^6 with DENSE_NORMAL_CHOLESKY)
// and a new problem per re-linearisation, and its autodiff Jets were most of
// the time. The unknowns are 18 + 6 per group whatever n is, so each step
// accumulates the normal equations from the hand-derived Jacobians
// (ml_cost.hpp, tested against autodiff) block by block, in linear time and
// constant extra memory (bench/compare.py has the timings).

#include "ml_problem.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "hybridreg/interrupt.hpp"

namespace hybridreg::ml {
namespace {

// Readings of a group repeat exactly when every one is within these of the
// first (radians; translation relative to 1 + its norm).
constexpr double kRepeatRotation = 1e-12;
constexpr double kRepeatTranslation = 1e-12;
// Settled: the step is below 1e-3 standard deviations (its squared norm in
// the metric of the normal matrix), and the noise once an update moved the
// covariances by less than 1 % (VarianceUpdate::change).
constexpr double kStepSettled = 1e-6;
constexpr double kNoiseSettled = 1e-2;
constexpr int kMaxHalvings = 30;
// Or settled: no unknown moves by more than this (radians, and lengths in
// units of the data's length scale), as Ceres' parameter tolerance. On exact
// data the estimated noise is round-off, and so are the steps in its units.
constexpr double kStepPrecision = 1e-10;
// Variance-component updates per step (the first estimate runs to the end).
constexpr int kNoiseUpdatesPerStep = 30;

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
  const Eigen::Vector3d phi = step.head<3>();
  const double angle = phi.norm();
  if (angle > 0.0) {
    out.topLeftCorner<3, 3>() =
        pose.topLeftCorner<3, 3>() * Eigen::AngleAxisd(angle, phi / angle).toRotationMatrix();
  }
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

// sum of rho(|W r|^2): the plain square, or Cauchy's c^2 log(1 + s / c^2).
double Objective(const std::vector<Vector6>& residuals, const std::vector<Matrix6>& W, bool robust,
                 double scale) {
  const double c2 = scale * scale;
  double sum = 0.0;
  for (size_t b = 0; b < residuals.size(); ++b) {
    const double s = (W[b] * residuals[b]).squaredNorm();
    sum += robust ? c2 * std::log1p(s / c2) : s;
  }
  return sum;
}

std::vector<Vector6> ResidualsOf(const std::vector<BlockLinearization>& blocks) {
  std::vector<Vector6> residuals;
  residuals.reserve(blocks.size());
  for (const BlockLinearization& block : blocks) residuals.push_back(block.residual);
  return residuals;
}

std::vector<Matrix6> SqrtInformations(const std::vector<BlockLinearization>& blocks,
                                      const std::vector<double>& theta) {
  std::vector<Matrix6> W;
  W.reserve(blocks.size());
  for (const BlockLinearization& block : blocks) W.push_back(SqrtInformation(block, theta));
  return W;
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
    for (size_t i = 0; i < locks.size(); ++i) {
      CheckInterrupt();
      if (locks[i] == lock) group.members.push_back(static_cast<int>(i));
    }
    if (group.members.empty()) continue;
    group.repeated = Repeats(*streams_[group.stream], group.members);
    for (int i : group.members) group_of_[i] = static_cast<int>(groups_.size());
    groups_.push_back(group);
  }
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

std::vector<BlockLinearization> MlProblem::Linearize(const Unknowns& unknowns) {
  std::vector<BlockLinearization> blocks;
  blocks.reserve(locks_.size() + locks_.size());
  measurement_of_.clear();
  reading_of_.clear();
  const Pose &X = unknowns[0], &Y = unknowns[1], &Z = unknowns[2];
  for (size_t i = 0; i < locks_.size(); ++i) {
    CheckInterrupt();
    if (!active_[i]) continue;
    const int g = group_of_[i];
    const Pose& group = g >= 0 ? unknowns[3 + g] : X;  // X: unused for Lock::kNone
    BlockLinearization block =
        LinearizeChain(Reading(0, i), Reading(1, i), Reading(2, i), locks_[i], X, Y, Z, group);
    block.group = g;
    AddComponents(options_.noise_model, scales_, {&Reading(0, i), &Reading(1, i), &Reading(2, i)},
                  &block);
    blocks.push_back(std::move(block));
    measurement_of_.push_back(static_cast<int>(i));
    reading_of_.push_back(-1);
  }
  for (int g = 0; g < GroupCount(); ++g) {
    const Group& group = groups_[g];
    for (int i : group.members) {
      if (!active_[i]) continue;
      const Pose& reading = Reading(group.stream, i);
      BlockLinearization block = LinearizePrior(reading, group.stream, unknowns[3 + g]);
      block.group = g;
      AddComponents(options_.noise_model, scales_, {&reading, &reading, &reading}, &block);
      blocks.push_back(std::move(block));
      measurement_of_.push_back(group.repeated ? -1 : i);
      reading_of_.push_back(i);
      if (group.repeated) break;
    }
  }
  return blocks;
}

std::vector<Vector6> MlProblem::Residuals(const Unknowns& unknowns) const {
  std::vector<Vector6> residuals;
  residuals.reserve(reading_of_.size());
  const Pose &X = unknowns[0], &Y = unknowns[1], &Z = unknowns[2];
  for (size_t b = 0; b < reading_of_.size(); ++b) {
    CheckInterrupt();
    if (reading_of_[b] < 0) {
      const int i = measurement_of_[b];
      const int g = group_of_[i];
      residuals.push_back(ChainResidual(Reading(0, i), Reading(1, i), Reading(2, i), locks_[i], X,
                                        Y, Z, g >= 0 ? unknowns[3 + g] : X));
    } else {
      const int i = reading_of_[b];
      const int g = group_of_[i];
      residuals.push_back(PriorResidual(Reading(groups_[g].stream, i), unknowns[3 + g]));
    }
  }
  return residuals;
}

std::vector<double> CauchyWeights(const std::vector<BlockLinearization>& blocks,
                                  const std::vector<double>& theta, double scale) {
  std::vector<double> weights;
  weights.reserve(blocks.size());
  for (const BlockLinearization& block : blocks) {
    const double s = (SqrtInformation(block, theta) * block.residual).squaredNorm();
    weights.push_back(1.0 / (1.0 + s / (scale * scale)));
  }
  return weights;
}

FitReport Fit(MlProblem* problem, bool estimate, bool robust, int max_rounds, Unknowns* unknowns,
              std::vector<double>* theta) {
  const int groups = problem->GroupCount();
  const double scale = problem->loss_scale();
  FitReport report;
  report.blocks = problem->Linearize(*unknowns);
  if (estimate && theta->empty()) {
    report.noise_iterations +=
        EstimateVarianceComponents(problem->noise_model(), report.blocks, groups,
                                   problem->repeated(), kNoiseUpdatesPerStep,
                                   problem->length_scale(), theta)
            .updates;
  }
  // A weakly determined component (a stream seen only through the chain
  // residuals) creeps for many rounds while moving the covariances, and so
  // the estimate, by far less than its standard deviation: the noise is held
  // once an update moves the covariances by less than kNoiseSettled.
  bool noise_settled = !estimate;
  for (int round = 0; round < max_rounds && !report.converged; ++round) {
    const std::vector<double> weights =
        robust ? CauchyWeights(report.blocks, *theta, scale) : std::vector<double>{};
    const WhitenedSystem system = Whiten(report.blocks, groups, *theta, weights);
    const Eigen::VectorXd step = -(system.normal_inverse * system.gradient);
    // step^T N step: the squared step in standard deviations.
    const double step_size = -step.dot(system.gradient);
    Unknowns trial = Moved(*unknowns, step);
    if (step_size > kStepSettled) {  // halve the step until the objective decreases
      const std::vector<Matrix6>& W = system.sqrt_information;
      const double before = Objective(ResidualsOf(report.blocks), W, robust, scale);
      double fraction = 1.0;
      for (int halving = 0; halving < kMaxHalvings; ++halving) {
        if (Objective(problem->Residuals(trial), W, robust, scale) <= before) break;
        fraction *= 0.5;
        trial = Moved(*unknowns, fraction * step);
      }
    }
    *unknowns = trial;
    ++report.iterations;
    report.blocks = {};  // freed first: two sets of blocks would double the peak memory
    report.blocks = problem->Linearize(*unknowns);
    if (!noise_settled) {
      const VarianceUpdate update = EstimateVarianceComponents(
          problem->noise_model(), report.blocks, groups, problem->repeated(), kNoiseUpdatesPerStep,
          problem->length_scale(), theta);
      report.noise_iterations += update.updates;
      noise_settled = update.change < kNoiseSettled;
    }
    report.converged =
        noise_settled &&
        (step_size < kStepSettled || LargestMove(step, problem->length_scale()) < kStepPrecision);
  }
  report.objective =
      Objective(ResidualsOf(report.blocks), SqrtInformations(report.blocks, *theta), robust, scale);
  return report;
}

}  // namespace hybridreg::ml
