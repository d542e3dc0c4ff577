// SolveMl (ml.hpp): the lock-structure ML pipeline on Ceres.

#include "hybridreg/ml.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "hybridreg/interrupt.hpp"
#include "hybridreg/model.hpp"
#include "hybridreg/validate.hpp"
#include "interrupt_callback.hpp"
#include "ml_cost.hpp"
#include "ml_noise.hpp"

namespace hybridreg {
namespace {

using ml::BlockLinearization;
using ml::Matrix6;
using ml::Vector6;

// Readings of a group repeat exactly when every one is within these of the
// first (radians; translation relative to 1 + its norm).
constexpr double kRepeatRotation = 1e-12;
constexpr double kRepeatTranslation = 1e-12;
// The noise has settled when no component moved by more than this (relative).
constexpr double kNoiseSettled = 1e-3;
// Solves with given noise: the covariances are propagated at the start and
// re-linearised at the estimate before each further solve.
constexpr int kGivenNoiseSolves = 3;
constexpr int kMinEstimatedNoiseSolves = 3;
// Directions of (I - H) of a measurement's rows below this carry no test
// information (the rows are fitted exactly).
constexpr double kMinTestEigenvalue = 1e-8;
// Rounds of the outlier screen's fit-without / test-all loop.
constexpr int kMaxScreenRounds = 5;
const char kStreamNames[] = "ABC";

// One lock group: the measurements with one label, its pose's stream.
struct Group {
  Lock lock = Lock::kNone;
  int stream = -1;
  std::vector<int> members;
  bool repeated = false;
};

struct Layout {
  std::vector<Group> groups;
  std::vector<int> group_of;  // per measurement, -1 for none
};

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

Layout MakeLayout(const std::array<const Poses*, 3>& streams, const std::vector<Lock>& locks) {
  Layout layout;
  layout.group_of.assign(locks.size(), -1);
  for (Lock lock : {Lock::kC, Lock::kB, Lock::kA}) {
    Group group;
    group.lock = lock;
    group.stream = ml::StreamOf(lock);
    for (size_t i = 0; i < locks.size(); ++i) {
      CheckInterrupt();
      if (locks[i] == lock) group.members.push_back(static_cast<int>(i));
    }
    if (group.members.empty()) continue;
    group.repeated = Repeats(*streams[group.stream], group.members);
    for (int i : group.members) layout.group_of[i] = static_cast<int>(layout.groups.size());
    layout.groups.push_back(group);
  }
  return layout;
}

// The unknowns as Ceres parameter blocks: X, Y, Z, then the group poses;
// each a quaternion (x, y, z, w) and a translation.
struct PoseBlock {
  std::array<double, 4> q{};
  std::array<double, 3> t{};
};

PoseBlock ToBlock(const Pose& pose) {
  PoseBlock block;
  Eigen::Map<Eigen::Quaterniond>(block.q.data()) =
      Eigen::Quaterniond(Eigen::Matrix3d(pose.topLeftCorner<3, 3>())).normalized();
  Eigen::Map<Eigen::Vector3d>(block.t.data()) = pose.topRightCorner<3, 1>();
  return block;
}

Pose ToPose(const PoseBlock& block) {
  return MakePose(Eigen::Map<const Eigen::Quaterniond>(block.q.data()).toRotationMatrix(),
                  Eigen::Map<const Eigen::Vector3d>(block.t.data()));
}

// Everything one problem needs; `active` selects the measurements.
class MlProblem {
 public:
  MlProblem(const Poses& A, const Poses& B, const Poses& C, const std::vector<Lock>& locks,
            const MlOptions& options)
      : streams_{&A, &B, &C},
        locks_(locks),
        options_(options),
        layout_(MakeLayout(streams_, locks)),
        scales_(ml::ComputeRelativeScales(streams_)),
        active_(locks.size(), true) {}

  const Layout& layout() const { return layout_; }
  MlNoiseModel noise_model() const { return options_.noise_model; }
  // Per stream: one of its lock groups repeats exactly.
  std::array<bool, kStreams> repeated() const {
    std::array<bool, kStreams> out{};
    for (const Group& group : layout_.groups)
      out[group.stream] = out[group.stream] || group.repeated;
    return out;
  }
  int GroupCount() const { return static_cast<int>(layout_.groups.size()); }
  int ActiveCount() const {
    return static_cast<int>(std::count(active_.begin(), active_.end(), true));
  }
  void SetActive(std::vector<bool> active) { active_ = std::move(active); }

  // The residual blocks at the given unknowns: per active measurement its
  // chain block, then the priors (one per locked reading, one per repeating
  // group). measurement_of_[b] says whose block b is (-1: a group's prior).
  std::vector<BlockLinearization> Linearize(const std::vector<PoseBlock>& unknowns) {
    std::vector<BlockLinearization> blocks;
    measurement_of_.clear();
    const Pose X = ToPose(unknowns[0]), Y = ToPose(unknowns[1]), Z = ToPose(unknowns[2]);
    for (size_t i = 0; i < locks_.size(); ++i) {
      CheckInterrupt();
      if (!active_[i]) continue;
      const int g = layout_.group_of[i];
      const Pose group = g >= 0 ? ToPose(unknowns[3 + g]) : Pose::Identity();
      BlockLinearization block = ml::LinearizeChain(Reading(0, i), Reading(1, i), Reading(2, i),
                                                    locks_[i], X, Y, Z, group);
      block.group = g;
      ml::AddComponents(options_.noise_model, scales_,
                        {&Reading(0, i), &Reading(1, i), &Reading(2, i)}, &block);
      blocks.push_back(block);
      measurement_of_.push_back(static_cast<int>(i));
    }
    for (int g = 0; g < GroupCount(); ++g) {
      const Group& group = layout_.groups[g];
      for (int i : group.members) {
        if (!active_[i]) continue;
        const Pose& reading = Reading(group.stream, i);
        BlockLinearization block =
            ml::LinearizePrior(reading, group.stream, ToPose(unknowns[3 + g]));
        block.group = g;
        ml::AddComponents(options_.noise_model, scales_, {&reading, &reading, &reading}, &block);
        blocks.push_back(block);
        measurement_of_.push_back(group.repeated ? -1 : i);
        if (group.repeated) break;
      }
    }
    return blocks;
  }

  const std::vector<int>& measurement_of() const { return measurement_of_; }

  // One Levenberg-Marquardt solve with the blocks' whitening fixed at theta.
  ceres::Solver::Summary Solve(const std::vector<BlockLinearization>& blocks,
                               const std::vector<double>& theta, bool robust,
                               std::vector<PoseBlock>* unknowns) const {
    ceres::Problem problem;
    auto* manifold = new RightQuaternionManifold;  // owned by the problem
    for (PoseBlock& block : *unknowns) {
      problem.AddParameterBlock(block.q.data(), 4, manifold);
      problem.AddParameterBlock(block.t.data(), 3);
    }
    for (size_t b = 0; b < blocks.size(); ++b) {
      CheckInterrupt();
      const Matrix6 W = ml::SqrtInformation(blocks[b], theta);
      ceres::LossFunction* loss = robust ? new ceres::CauchyLoss(options_.loss_scale) : nullptr;
      const int i = measurement_of_[b];
      const int g = blocks[b].group;
      const bool is_chain = b < static_cast<size_t>(ActiveCount());
      if (is_chain) {
        auto& u = *unknowns;
        if (g < 0) {
          problem.AddResidualBlock(ml::MlChainResidual::Create(Reading(0, i), Reading(1, i),
                                                               Reading(2, i), Lock::kNone, W),
                                   loss, u[0].q.data(), u[0].t.data(), u[1].q.data(), u[1].t.data(),
                                   u[2].q.data(), u[2].t.data());
        } else {
          problem.AddResidualBlock(ml::MlChainResidual::Create(Reading(0, i), Reading(1, i),
                                                               Reading(2, i), locks_[i], W),
                                   loss, u[0].q.data(), u[0].t.data(), u[1].q.data(), u[1].t.data(),
                                   u[2].q.data(), u[2].t.data(), u[3 + g].q.data(),
                                   u[3 + g].t.data());
        }
      } else {
        const Group& group = layout_.groups[g];
        const Pose& reading = Reading(group.stream, i >= 0 ? i : group.members.front());
        problem.AddResidualBlock(ml::MlPriorResidual::Create(reading, W), loss,
                                 (*unknowns)[3 + g].q.data(), (*unknowns)[3 + g].t.data());
      }
    }
    ceres::Solver::Options solver;
    // Eigen's Cholesky: LAPACK's QR ran on OpenBLAS threads (not one per problem).
    solver.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    solver.dense_linear_algebra_library_type = ceres::EIGEN;
    solver.max_num_iterations = options_.max_iterations;
    solver.num_threads = 1;
    solver.function_tolerance = 1e-12;
    solver.gradient_tolerance = 1e-12;
    solver.parameter_tolerance = 1e-12;
    solver.logging_type = ceres::SILENT;
    InterruptCallback interrupt;
    solver.callbacks.push_back(&interrupt);
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    CheckInterrupt();
    return summary;
  }

  const Pose& Reading(int stream, int i) const { return (*streams_[stream])[i]; }

 private:
  const std::array<const Poses*, 3> streams_;
  const std::vector<Lock> locks_;
  const MlOptions options_;
  const Layout layout_;
  const ml::RelativeScales scales_;
  std::vector<bool> active_;
  std::vector<int> measurement_of_;
};

// IRLS weights rho'(|r|^2) of the Cauchy loss, per block.
std::vector<double> CauchyWeights(const std::vector<BlockLinearization>& blocks,
                                  const std::vector<double>& theta, double scale) {
  std::vector<double> weights;
  for (const BlockLinearization& block : blocks) {
    const double s = (ml::SqrtInformation(block, theta) * block.residual).squaredNorm();
    weights.push_back(1.0 / (1.0 + s / (scale * scale)));
  }
  return weights;
}

// Per measurement: its chain and prior rows, standardised by (I - H).
struct TestStatistics {
  Eigen::VectorXd statistic;
  Eigen::VectorXi dof;
};

TestStatistics Standardize(const std::vector<BlockLinearization>& blocks,
                           const std::vector<int>& measurement_of, int n, int groups,
                           const std::vector<double>& theta, const std::vector<double>& weights) {
  const ml::WhitenedSystem system = ml::Whiten(blocks, groups, theta, weights);
  std::vector<std::vector<int>> rows_of(n);
  for (size_t b = 0; b < blocks.size(); ++b) {
    CheckInterrupt();
    if (measurement_of[b] >= 0) rows_of[measurement_of[b]].push_back(static_cast<int>(b));
  }
  TestStatistics test{Eigen::VectorXd::Zero(n), Eigen::VectorXi::Zero(n)};
  for (int i = 0; i < n; ++i) {
    const int count = static_cast<int>(rows_of[i].size());
    if (count == 0) continue;
    const int size = 6 * count;
    Eigen::MatrixXd residual_projector = Eigen::MatrixXd::Identity(size, size);
    Eigen::VectorXd r(size);
    for (int k = 0; k < count; ++k) {
      const int b = rows_of[i][k];
      const Matrix6& W = system.sqrt_information[b];
      r.segment<6>(6 * k) = W * blocks[b].residual;
      for (int l = 0; l < count; ++l) {
        const int c = rows_of[i][l];
        residual_projector.block<6, 6>(6 * k, 6 * l) -= ml::HatCross(
            blocks[b], W, blocks[c], system.sqrt_information[c], system.normal_inverse);
      }
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(residual_projector);
    for (int k = 0; k < size; ++k) {
      const double value = eigen.eigenvalues()(k);
      if (value < kMinTestEigenvalue) continue;
      const double projection = eigen.eigenvectors().col(k).dot(r);
      test.statistic(i) += projection * projection / value;
      ++test.dof(i);
    }
  }
  return test;
}

std::string FormatNoise(MlNoiseModel model, const std::array<StreamNoise, kStreams>& noise) {
  std::string text;
  char buffer[96];
  for (int s = 0; s < kStreams; ++s) {
    if (model == MlNoiseModel::kAbsolute) {
      std::snprintf(buffer, sizeof buffer, "%s%c %.4g deg / %.4g", s ? ", " : "", kStreamNames[s],
                    noise[s].rotation_deg, noise[s].translation);
    } else {
      std::snprintf(buffer, sizeof buffer, "%s%c %.4g %%", s ? ", " : "", kStreamNames[s],
                    100.0 * noise[s].proportion);
    }
    text += buffer;
  }
  return text;
}

void Validate(const Poses& A, const Poses& B, const Poses& C, const std::vector<Lock>& locks,
              const MlOptions& options) {
  ValidateSameLength(A, B, C);
  ValidatePoses("A", A);
  ValidatePoses("B", B);
  ValidatePoses("C", C);
  if (locks.size() != A.size()) {
    throw std::invalid_argument("ML: expected one lock label per measurement (" +
                                std::to_string(A.size()) + "), got " +
                                std::to_string(locks.size()));
  }
  if (A.size() < 3) {
    throw std::invalid_argument("ML needs at least 3 measurements, got " +
                                std::to_string(A.size()));
  }
  if (!(options.loss_scale > 0.0) || !std::isfinite(options.loss_scale)) {
    throw std::invalid_argument("ML: loss_scale must be a positive finite number");
  }
  if (options.max_iterations < 1 || options.max_relinearizations < 1) {
    throw std::invalid_argument("ML: max_iterations and max_relinearizations must be >= 1");
  }
  if (!options.noise_given) return;
  for (int s = 0; s < kStreams; ++s) {
    const StreamNoise& noise = options.noise[s];
    const bool relative = options.noise_model == MlNoiseModel::kRelative;
    const double first = relative ? noise.proportion : noise.rotation_deg;
    const double second = relative ? noise.proportion : noise.translation;
    if (!std::isfinite(first) || !std::isfinite(second) || first < 0.0 || second < 0.0) {
      throw std::invalid_argument(std::string("ML: noise of stream ") + kStreamNames[s] +
                                  " must be finite and >= 0");
    }
  }
  const std::vector<double> theta = ml::ThetaFromNoise(options.noise_model, options.noise);
  for (int k = 0; k < ml::ComponentCount(options.noise_model); ++k) {
    double largest = 0.0;
    for (int j = 0; j < ml::ComponentCount(options.noise_model); ++j) {
      if (ml::ComponentPart(options.noise_model, j) == ml::ComponentPart(options.noise_model, k))
        largest = std::max(largest, theta[j]);
    }
    if (!(largest > 0.0)) {
      throw std::invalid_argument(
          "ML: the given noise is zero for every stream in rotation or in translation; "
          "give a positive value for at least one stream");
    }
  }
}

// Solves, re-linearises and (when not given) re-estimates the noise until
// both settle. theta: the noise in (given or a warm start) and out.
struct FitReport {
  int iterations = 0;
  int solves = 0;
  int noise_iterations = 0;
  bool converged = true;
  std::vector<BlockLinearization> blocks;  // at the returned unknowns
  double objective = 0.0;
};

FitReport Fit(MlProblem* problem, bool estimate, bool robust, int max_rounds,
              std::vector<PoseBlock>* unknowns, std::vector<double>* theta) {
  FitReport report;
  report.blocks = problem->Linearize(*unknowns);
  if (estimate && theta->empty()) {
    report.noise_iterations += ml::EstimateVarianceComponents(
        problem->noise_model(), report.blocks, problem->GroupCount(), problem->repeated(), theta);
  }
  const int min_rounds = estimate ? kMinEstimatedNoiseSolves : kGivenNoiseSolves;
  for (int round = 0; round < std::max(min_rounds, estimate ? max_rounds : min_rounds); ++round) {
    const ceres::Solver::Summary summary = problem->Solve(report.blocks, *theta, robust, unknowns);
    report.iterations += static_cast<int>(summary.iterations.size()) - 1;
    ++report.solves;
    report.converged = summary.termination_type == ceres::CONVERGENCE;
    report.objective = 2.0 * summary.final_cost;
    report.blocks = problem->Linearize(*unknowns);
    if (!estimate) continue;
    const std::vector<double> before = *theta;
    report.noise_iterations += ml::EstimateVarianceComponents(
        problem->noise_model(), report.blocks, problem->GroupCount(), problem->repeated(), theta);
    double change = 0.0;
    for (size_t k = 0; k < before.size(); ++k) {
      change = std::max(change, std::abs((*theta)[k] - before[k]) / before[k]);
    }
    if (round + 1 >= min_rounds && change < kNoiseSettled) break;
  }
  return report;
}

}  // namespace

MlChainLinearization LinearizeMlChain(const Pose& A, const Pose& B, const Pose& C, Lock locked,
                                      const Pose& X, const Pose& Y, const Pose& Z,
                                      const Pose& group, bool autodiff) {
  const BlockLinearization block = autodiff
                                       ? ml::LinearizeChainAutodiff(A, B, C, locked, X, Y, Z, group)
                                       : ml::LinearizeChain(A, B, C, locked, X, Y, Z, group);
  return {block.residual, block.jacobian_xyz, block.jacobian_group, block.reading};
}

MlResult SolveMl(const Poses& A, const Poses& B, const Poses& C, const std::vector<Lock>& locks,
                 const Pose& X0, const Pose& Y0, const Pose& Z0, const MlOptions& options) {
  Validate(A, B, C, locks, options);
  MlProblem problem(A, B, C, locks, options);
  const int n = static_cast<int>(A.size());
  const int groups = problem.GroupCount();
  std::vector<PoseBlock> unknowns{ToBlock(X0), ToBlock(Y0), ToBlock(Z0)};
  auto group_starts = [&](const std::vector<bool>& active) {
    unknowns.resize(3);
    for (const Group& group : problem.layout().groups) {
      Poses readings;
      for (int i : group.members) {
        if (active[i]) readings.push_back(problem.Reading(group.stream, i));
      }
      if (readings.empty()) readings.push_back(problem.Reading(group.stream, group.members[0]));
      unknowns.push_back(ToBlock(ChordalMean(readings)));
    }
  };
  group_starts(std::vector<bool>(n, true));

  const bool estimate = !options.noise_given;
  std::vector<double> theta;
  if (!estimate) {
    theta = ml::ThetaFromNoise(options.noise_model, options.noise);
    ml::ApplyFloor(options.noise_model, &theta);
  }
  MlResult result;
  FitReport fit = Fit(&problem, estimate, false, options.max_relinearizations, &unknowns, &theta);
  result.iterations = fit.iterations;
  result.solves = fit.solves;
  result.noise_iterations = fit.noise_iterations;

  // Sidak: P(no clean measurement fails) = 1 - kMlFamilyLevel for any n.
  const double family_tail = -std::expm1(std::log1p(-kMlFamilyLevel) / n);
  std::vector<double> critical(13, 0.0), median(13, 0.0);  // by dof (at most 12)
  for (int dof = 1; dof <= 12; ++dof) {
    critical[dof] = ml::ChiSquareUpperQuantile(dof, family_tail);
    median[dof] = ml::ChiSquareUpperQuantile(dof, 0.5);
  }
  auto fails = [&](const TestStatistics& test, double scale) {
    std::vector<int> failing;
    for (int i = 0; i < n; ++i) {
      if (test.dof(i) > 0 && test.statistic(i) / scale > critical[test.dof(i)])
        failing.push_back(i);
    }
    return failing;
  };
  TestStatistics test = Standardize(fit.blocks, problem.measurement_of(), n, groups, theta, {});
  std::vector<double> weights;
  std::vector<int> failing;
  if (options.loss != MlLoss::kNone) {
    // The first solve is dragged by any outliers and its noise inflated by
    // them, so the screen standardises by the majority: the median of the
    // statistics against chi-square's median, when that is below 1.
    std::vector<double> ratios;
    for (int i = 0; i < n; ++i) {
      if (test.dof(i) > 0) ratios.push_back(test.statistic(i) / median[test.dof(i)]);
    }
    std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
    const double scale = ratios.empty() ? 1.0 : std::min(1.0, ratios[ratios.size() / 2]);
    failing = fails(test, scale);
  }
  if (options.loss == MlLoss::kCauchy || (options.loss == MlLoss::kAuto && !failing.empty())) {
    // A start the outliers cannot drag: fit without the failing measurements
    // (noise re-estimated from scratch), test every measurement against that
    // fit (the left-out ones by their whitened prediction residual), and
    // repeat with the new failing set until it stays; then Cauchy on all.
    std::vector<bool> active(n, true);
    for (int round = 0; round < kMaxScreenRounds && !failing.empty(); ++round) {
      std::vector<bool> next(n, true);
      for (int i : failing) next[i] = false;
      if (round > 0 && next == active) break;
      active = next;
      problem.SetActive(active);
      group_starts(active);  // X, Y, Z stay where the last fit left them
      if (estimate) theta.clear();
      fit = Fit(&problem, estimate, false, options.max_relinearizations, &unknowns, &theta);
      result.iterations += fit.iterations;
      result.solves += fit.solves;
      result.noise_iterations += fit.noise_iterations;
      TestStatistics screen =
          Standardize(fit.blocks, problem.measurement_of(), n, groups, theta, {});
      problem.SetActive(std::vector<bool>(n, true));
      const std::vector<BlockLinearization> all = problem.Linearize(unknowns);
      for (size_t b = 0; b < all.size(); ++b) {
        CheckInterrupt();
        const int i = problem.measurement_of()[b];
        if (i < 0 || active[i]) continue;
        screen.statistic(i) += (ml::SqrtInformation(all[b], theta) * all[b].residual).squaredNorm();
        screen.dof(i) += 6;
      }
      failing = fails(screen, 1.0);
      test = screen;
    }
    problem.SetActive(std::vector<bool>(n, true));
    fit = Fit(&problem, false, true, 2, &unknowns, &theta);
    result.iterations += fit.iterations;
    result.solves += fit.solves;
    result.robust = true;
    weights = CauchyWeights(fit.blocks, theta, options.loss_scale);
  }
  // The measurements that fail against the fit without them (or, without a
  // re-solve, against the plain fit).
  result.outliers = fails(test, 1.0);
  result.test_statistic = test.statistic;
  result.test_dof = test.dof;
  result.converged = fit.converged;
  result.objective = fit.objective;

  const ml::WhitenedSystem system = ml::Whiten(fit.blocks, groups, theta, weights);
  // With the noise estimated, the covariance includes that estimate's uncertainty.
  result.covariance =
      (estimate ? ml::NoiseAwareCovariance(fit.blocks, system, theta, weights,
                                           ml::VarianceComponentCovariance(
                                               options.noise_model, fit.blocks, system, theta))
                : system.normal_inverse)
          .topLeftCorner<kMlTangentSize, kMlTangentSize>();
  result.X = ToPose(unknowns[0]);
  result.Y = ToPose(unknowns[1]);
  result.Z = ToPose(unknowns[2]);
  for (int g = 0; g < groups; ++g) {
    result.group_labels += static_cast<char>(problem.layout().groups[g].lock);
    result.group_poses.push_back(ToPose(unknowns[3 + g]));
    if (problem.layout().groups[g].repeated)
      result.repeated[problem.layout().groups[g].stream] = true;
  }
  result.noise = ml::NoiseFromTheta(options.noise_model, theta);
  if (estimate) result.noise_floored = ml::AtFloor(options.noise_model, theta);

  std::string message = "ML (lock structure";
  message +=
      options.noise_model == MlNoiseModel::kAbsolute ? ", absolute noise" : ", relative noise";
  message += estimate ? " estimated: " : " given: ";
  message += FormatNoise(options.noise_model, result.noise) + ")";
  message += "; " + std::to_string(result.solves) + " solves, " +
             std::to_string(result.iterations) + " LM iterations";
  for (int s = 0; s < kStreams; ++s) {
    if (result.repeated[s] && estimate) {
      message += std::string("; the locked readings of ") + kStreamNames[s] +
                 " repeat exactly (no scatter): its noise is estimated from the chain residuals" +
                 (result.noise_floored[s] ? ", held at the floor (1 % of the largest stream)" : "");
    } else if (result.noise_floored[s] && estimate) {
      message += std::string("; the noise of ") + kStreamNames[s] +
                 " is at the floor (1 % of the largest stream)";
    }
  }
  if (result.robust) {
    message += "; outlier test failed (family-wise 5 %), re-solved with a Cauchy loss";
    if (result.outliers.empty()) {
      message += ", no measurement down-weighted";
    } else {
      message += ", down-weighted measurements:";
      for (int i : result.outliers) message += " " + std::to_string(i);
    }
  } else if (!result.outliers.empty()) {
    message += "; measurements failing the chi-square test (family-wise 5 %):";
    for (int i : result.outliers) message += " " + std::to_string(i);
  }
  if (!result.converged) message += "; the last solve did not converge";
  result.message = message;
  return result;
}

}  // namespace hybridreg
