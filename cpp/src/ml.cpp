// SolveMl (ml.hpp): the lock-structure ML pipeline: the fit, the outlier
// screen and its robust re-solve, the covariance and the message.

#include "hybridreg/ml.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "hybridreg/interrupt.hpp"
#include "hybridreg/validate.hpp"
#include "ml_cost.hpp"
#include "ml_noise.hpp"
#include "ml_problem.hpp"
#include "ml_screen.hpp"

namespace hybridreg {
namespace {

using ml::BlockLinearization;
using ml::TestStatistics;

// Rounds of the outlier screen's fit-without / test-all loop.
constexpr int kMaxScreenRounds = 5;
// From kWarmStartMinimum measurements on, the first fit starts from a fit of
// about kWarmStartSize of them (every k-th): from the D-K start a fit of all
// takes several Gauss-Newton steps, each with its line search and noise
// update over every measurement; from the subsample's answer (a few standard
// deviations away), one or two.
constexpr int kWarmStartSize = 2000;
constexpr int kWarmStartMinimum = 4 * kWarmStartSize;
const char kStreamNames[] = "ABC";

std::string FormatNoise(MlNoiseModel model, const std::array<StreamNoise, kStreams>& noise) {
  std::string text;
  char buffer[96];
  for (int s = 0; s < kStreams; ++s) {
    if (model == MlNoiseModel::kAbsolute) {
      std::snprintf(buffer, sizeof buffer, "%s%c %.4g deg / %.4g %s", s ? ", " : "",
                    kStreamNames[s], noise[s].rotation_deg, noise[s].translation, kInputLengthUnit);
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
  if (options.max_iterations < 1) {
    throw std::invalid_argument("ML: max_iterations must be >= 1");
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

// X, Y, Z and the noise from a fit of every k-th measurement; the number of
// measurements fitted, or 0 (the caller keeps its start) when that fit does
// not converge.
int WarmStart(const Poses& A, const Poses& B, const Poses& C, const std::vector<Lock>& locks,
              const Pose& X0, const Pose& Y0, const Pose& Z0, const MlOptions& options,
              std::array<Pose, 3>* xyz, std::vector<double>* theta) {
  const std::size_t stride = A.size() / kWarmStartSize;
  Poses a, b, c;
  std::vector<Lock> sub_locks;
  for (std::size_t i = 0; i < A.size(); i += stride) {
    a.push_back(A[i]);
    b.push_back(B[i]);
    c.push_back(C[i]);
    sub_locks.push_back(locks[i]);
  }
  ml::MlProblem problem(a, b, c, sub_locks, options);
  ml::Unknowns unknowns = problem.Start(X0, Y0, Z0);
  std::vector<double> sub_theta = *theta;
  const ml::FitReport fit =
      ml::Fit(&problem, !options.noise_given, false, options.max_iterations, &unknowns, &sub_theta);
  if (!fit.converged) return 0;
  *xyz = {unknowns[0], unknowns[1], unknowns[2]};
  *theta = sub_theta;
  return static_cast<int>(a.size());
}

// The screen's chi-square test of each measurement at the family-wise level
// kMlFamilyLevel (Sidak: P(no clean measurement fails) = 1 - kMlFamilyLevel
// for any n). Quantiles by dof (at most 12), computed when a dof first occurs.
class OutlierTest {
 public:
  explicit OutlierTest(int n) : n_(n), family_tail_(-std::expm1(std::log1p(-kMlFamilyLevel) / n)) {}

  // The measurements whose statistic / scale exceeds its critical value.
  std::vector<int> Failing(const TestStatistics& test, double scale) {
    std::vector<int> failing;
    for (int i = 0; i < n_; ++i) {
      if (test.dof(i) > 0 &&
          test.statistic(i) / scale > Quantile(&critical_, test.dof(i), family_tail_))
        failing.push_back(i);
    }
    return failing;
  }

  // The first solve is dragged by any outliers and its noise inflated by
  // them, so the screen standardises by the majority: the median of the
  // statistics against chi-square's median, when that is below 1.
  double MajorityScale(const TestStatistics& test) {
    std::vector<double> ratios;
    for (int i = 0; i < n_; ++i) {
      if (test.dof(i) > 0) {
        ratios.push_back(test.statistic(i) / Quantile(&median_, test.dof(i), 0.5));
      }
    }
    std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
    return ratios.empty() ? 1.0 : std::min(1.0, ratios[ratios.size() / 2]);
  }

 private:
  static double Quantile(std::vector<double>* table, int dof, double tail) {
    if ((*table)[dof] < 0.0) (*table)[dof] = ml::ChiSquareUpperQuantile(dof, tail);
    return (*table)[dof];
  }

  int n_;
  double family_tail_;
  std::vector<double> critical_ = std::vector<double>(13, -1.0);
  std::vector<double> median_ = std::vector<double>(13, -1.0);
};

// A fit's system at its estimate: the one it ended with, or a pass.
ml::WhitenedSystem SystemOf(ml::FitReport* fit, const ml::BlockSource& blocks, int groups,
                            const std::vector<double>& theta, double robust_scale) {
  return fit->system ? std::move(*fit->system) : ml::Whiten(blocks, groups, theta, robust_scale);
}

// A fit without a loss (the noise estimated unless given) of the problem's
// active measurements from `unknowns`, counted in result.
ml::FitReport PlainFit(const MlOptions& options, ml::MlProblem* problem, ml::Unknowns* unknowns,
                       std::vector<double>* theta, MlResult* result) {
  ml::FitReport fit =
      ml::Fit(problem, !options.noise_given, false, options.max_iterations, unknowns, theta);
  result->iterations += fit.iterations;
  ++result->solves;
  result->noise_iterations += fit.noise_iterations;
  return fit;
}

// The outlier screen of the fit `fit` ended and, when it fails (or for
// MlLoss::kCauchy), the robust re-solve: result's outliers, test, robust flag
// and counts. `fit` becomes the last fit. Returns the plain fit's system,
// for its covariance when there is no re-solve.
ml::WhitenedSystem Screen(const MlOptions& options, ml::MlProblem* problem, ml::Unknowns* unknowns,
                          std::vector<double>* theta, ml::FitReport* fit, MlResult* result) {
  const int n = problem->MeasurementCount();
  const int groups = problem->GroupCount();
  OutlierTest outlier_test(n);
  // The plain fit's system, for its test and (without a re-solve) its covariance.
  ml::WhitenedSystem system = SystemOf(fit, problem->Blocks(*unknowns), groups, *theta, 0.0);
  TestStatistics test = ml::Standardize(problem->Blocks(*unknowns), system, n, *theta);
  std::vector<int> failing;
  if (options.loss != MlLoss::kNone) {
    failing = outlier_test.Failing(test, outlier_test.MajorityScale(test));
  }
  if (options.loss == MlLoss::kCauchy || (options.loss == MlLoss::kAuto && !failing.empty())) {
    // A start the outliers cannot drag: fit without the failing measurements
    // (its noise re-estimated), test every measurement against that
    // fit (the left-out ones by their whitened prediction residual), and
    // repeat until every measurement that fails was left out of the fit
    // (left-out ones that pass fit the rest: refitting with them would only
    // confirm it); then Cauchy on all.
    std::vector<bool> active(n, true);
    for (int round = 0; round < kMaxScreenRounds && !failing.empty(); ++round) {
      if (round > 0 &&
          std::none_of(failing.begin(), failing.end(), [&](int i) { return active[i]; }))
        break;
      std::vector<bool> next(n, true);
      for (int i : failing) next[i] = false;
      active = next;
      problem->SetActive(active);
      // X, Y, Z stay where the last fit left them.
      *unknowns = problem->Start((*unknowns)[0], (*unknowns)[1], (*unknowns)[2]);
      // The noise from where the last fit left it (inflated by the outliers it fitted:
      // the fit re-estimates it from there).
      *fit = PlainFit(options, problem, unknowns, theta, result);
      const ml::WhitenedSystem kept =
          SystemOf(fit, problem->Blocks(*unknowns), groups, *theta, 0.0);
      problem->SetActive(std::vector<bool>(n, true));
      test = ml::Standardize(problem->Blocks(*unknowns), kept, n, *theta, &active);
      failing = outlier_test.Failing(test, 1.0);
    }
    problem->SetActive(std::vector<bool>(n, true));
    *fit = ml::Fit(problem, false, true, options.max_iterations, unknowns, theta);
    result->iterations += fit->iterations;
    ++result->solves;
    result->robust = true;
  }
  // The measurements that fail against the fit without them (or, without a
  // re-solve, against the plain fit).
  result->outliers = outlier_test.Failing(test, 1.0);
  result->test_statistic = test.statistic;
  result->test_dof = test.dof;
  return system;
}

// The answer at the last fit: X, Y, Z, the group poses, the noise and the
// covariance (with the noise estimated, including that estimate's
// uncertainty). system: the plain fit's, used unless the answer is robust.
void Estimate(const MlOptions& options, const ml::MlProblem& problem, const ml::Unknowns& unknowns,
              const std::vector<double>& theta, ml::FitReport* fit, ml::WhitenedSystem system,
              MlResult* result) {
  const int groups = problem.GroupCount();
  const bool estimate = !options.noise_given;
  result->converged = fit->converged;
  const ml::BlockSource blocks = problem.Blocks(unknowns);
  const double robust_scale = result->robust ? options.loss_scale : 0.0;
  if (result->robust) system = SystemOf(fit, blocks, groups, theta, robust_scale);
  result->objective = system.objective;
  result->covariance =
      (estimate ? ml::NoiseAwareCovariance(
                      blocks, system, theta, robust_scale,
                      ml::VarianceComponentCovariance(options.noise_model, blocks, system, theta))
                : system.normal_inverse)
          .topLeftCorner<kMlTangentSize, kMlTangentSize>();
  result->X = unknowns[0];
  result->Y = unknowns[1];
  result->Z = unknowns[2];
  for (int g = 0; g < groups; ++g) {
    const ml::Group& group = problem.groups()[g];
    result->group_labels += static_cast<char>(group.lock);
    result->group_poses.push_back(unknowns[3 + g]);
    if (group.repeated) result->repeated[group.stream] = true;
  }
  result->noise = ml::NoiseFromTheta(options.noise_model, theta);
  if (estimate) result->noise_floored = ml::AtFloor(options.noise_model, theta);
}

// What the solve did, in one line: the noise, the start, the solves, the
// streams whose noise the data barely show, the screen and convergence.
std::string Message(const MlOptions& options, const MlResult& result, int warm_start) {
  const bool estimate = !options.noise_given;
  std::string message = "ML (lock structure";
  message +=
      options.noise_model == MlNoiseModel::kAbsolute ? ", absolute noise" : ", relative noise";
  message += estimate ? " estimated: " : " given: ";
  message += FormatNoise(options.noise_model, result.noise) + ")";
  if (warm_start > 0) {
    message +=
        "; started from a fit of " + std::to_string(warm_start) + " evenly spaced measurements";
  }
  message += "; " + std::to_string(result.solves) + " solves, " +
             std::to_string(result.iterations) + " Gauss-Newton steps";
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
  return message;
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

MlChainLinearization LinearizeMlPrior(const Pose& reading, int stream, const Pose& group,
                                      bool autodiff) {
  if (stream < 0 || stream >= kStreams) throw std::invalid_argument("stream must be 0, 1 or 2");
  const BlockLinearization block = autodiff ? ml::LinearizePriorAutodiff(reading, stream, group)
                                            : ml::LinearizePrior(reading, stream, group);
  return {block.residual, block.jacobian_xyz, block.jacobian_group, block.reading};
}

MlResult SolveMl(const Poses& A, const Poses& B, const Poses& C, const std::vector<Lock>& locks,
                 const Pose& X0, const Pose& Y0, const Pose& Z0, const MlOptions& options) {
  Validate(A, B, C, locks, options);
  ml::MlProblem problem(A, B, C, locks, options);
  std::vector<double> theta;  // empty: estimated from the start
  if (options.noise_given) {
    theta = ml::ThetaFromNoise(options.noise_model, options.noise);
    ml::ApplyFloor(options.noise_model, &theta);
  }
  std::array<Pose, 3> start{X0, Y0, Z0};
  const int warm_start = static_cast<int>(A.size()) >= kWarmStartMinimum
                             ? WarmStart(A, B, C, locks, X0, Y0, Z0, options, &start, &theta)
                             : 0;
  ml::Unknowns unknowns = problem.Start(start[0], start[1], start[2]);
  MlResult result;
  ml::FitReport fit = PlainFit(options, &problem, &unknowns, &theta, &result);
  ml::WhitenedSystem system = Screen(options, &problem, &unknowns, &theta, &fit, &result);
  Estimate(options, problem, unknowns, theta, &fit, std::move(system), &result);
  result.message = Message(options, result, warm_start);
  return result;
}

}  // namespace hybridreg
