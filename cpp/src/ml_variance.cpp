// Variance-component estimation of the ML noise (ml_noise.hpp): Foerstner's
// updates and Fisher scoring.

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

#include "ml_noise_internal.hpp"

namespace hybridreg::ml {
namespace {

// An update that moves the covariances by less than this ends the iteration
// (as in the fit, ml_problem.cpp: the estimate barely depends on the rest).
constexpr double kVarianceTolerance = 1e-2;
// The tied stage gives the free one a common start of the right scale: one
// update does, and the fit's later updates refine it.
constexpr int kMaxTiedIterations = 1;
// A variance component of a stream whose locked readings repeat is kept
// only when it exceeds this many of its standard errors (one-sided 5 %).
constexpr double kSignificance = 1.645;
// Below this the denominator of a component holds no information.
constexpr double kMinRedundancy = 1e-9;
// Fisher scoring is used where Foerstner's update moves no component by
// more than this factor, and a scoring step moves none by more than it.
constexpr double kScoringRange = 2.0;

// Fisher scoring on the REML likelihood: theta + F^-1 s over the free
// components, with the score s_k = (num_k - den_k) / 2 of Foerstner's sums
// and F without its hat terms (a metric only: the fixed point s = 0 is
// Foerstner's). It takes a few updates where Foerstner's takes tens (its
// convergence is linear, slow for components that are hard to tell apart).
// Each component moves by at most a factor kScoringRange; empty when F is
// singular.
std::vector<double> ScoringStep(const Eigen::MatrixXd& information,
                                const std::vector<double>& numerator,
                                const std::vector<double>& denominator,
                                const std::vector<bool>& held, const std::vector<double>& theta) {
  std::vector<int> free;
  for (size_t k = 0; k < theta.size(); ++k) {
    if (!held[k] && denominator[k] > kMinRedundancy && information(k, k) > 0.0) {
      free.push_back(static_cast<int>(k));
    }
  }
  const int m = static_cast<int>(free.size());
  Eigen::MatrixXd F(m, m);
  Eigen::VectorXd score(m);
  for (int i = 0; i < m; ++i) {
    score(i) = 0.5 * (numerator[free[i]] - denominator[free[i]]);
    for (int j = 0; j < m; ++j) F(i, j) = information(free[i], free[j]);
  }
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(F);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return {};
  const Eigen::VectorXd step = ldlt.solve(score);
  std::vector<double> next = theta;
  for (int i = 0; i < m; ++i) {
    const double value = theta[free[i]];
    next[free[i]] = std::clamp(value + step(i), value / kScoringRange, value * kScoringRange);
  }
  return next;
}

// Foerstner's update theta_k num_k / den_k (tied: the sums of each part).
std::vector<double> FoerstnerStep(MlNoiseModel model, const std::vector<double>& numerator,
                                  const std::vector<double>& denominator, bool tied,
                                  const std::vector<double>& theta) {
  const int count = static_cast<int>(theta.size());
  std::vector<double> next = theta;
  for (int k = 0; k < count; ++k) {
    double num = numerator[k], den = denominator[k];
    if (tied) {
      num = den = 0.0;
      for (int j = 0; j < count; ++j) {
        if (ComponentPart(model, j) == ComponentPart(model, k)) {
          num += numerator[j];
          den += denominator[j];
        }
      }
    }
    if (den > kMinRedundancy) next[k] = theta[k] * num / den;
  }
  return next;
}

// One update from the sums of a pass at theta: a scoring step (Foerstner's
// when tied, far from the fixed point, or when scoring fails), floored, `held` components at the
// floor. share gets each component's share of the whitened variance, change
// how much the update moves the covariances.
std::vector<double> NextTheta(MlNoiseModel model, const ComponentSums& sums,
                              const WhitenedSystem& system, bool tied,
                              const std::vector<bool>& held, const std::vector<double>& theta,
                              std::vector<double>* share, double* change) {
  const int count = ComponentCount(model);
  std::vector<double> denominator(count, 0.0);
  for (int k = 0; k < count; ++k) {
    denominator[k] = sums.trace[k] - system.normal_inverse.cwiseProduct(sums.gram[k].Full()).sum();
  }
  // Scoring for the components near the fixed point (Foerstner's ratio within
  // a factor kScoringRange), Foerstner's for the rest: far from it, Newton's
  // step in theta is no guide, and Foerstner's multiplicative one stays
  // positive and robust. Per component, so that one component falling to
  // the floor does not hold the others to Foerstner's linear convergence.
  std::vector<double> next = FoerstnerStep(model, sums.numerator, denominator, tied, theta);
  if (!tied) {
    std::vector<bool> far = held;
    for (int k = 0; k < count; ++k) {
      if (next[k] > theta[k] * kScoringRange || next[k] < theta[k] / kScoringRange) far[k] = true;
    }
    const std::vector<double> scored =
        ScoringStep(sums.information, sums.numerator, denominator, far, theta);
    for (int k = 0; k < count && !scored.empty(); ++k) {
      if (!far[k]) next[k] = scored[k];
    }
  }
  ApplyFloor(model, &next);
  const std::vector<double> floored = next;
  for (int k = 0; k < count; ++k) {
    if (held[k]) next[k] = FloorOf(model, floored, k);
  }
  // They sum to 1.
  share->assign(count, 0.0);
  for (int k = 0; k < count; ++k) (*share)[k] = theta[k] * sums.trace[k] / (6.0 * sums.blocks);
  *change = WeightedChange(*share, theta, next);
  return next;
}

// Updates until theta settles (tied first when theta is empty: one factor
// per part); components marked `held` stay at the floor. `shares` gets each
// component's share of the whitened variance.
VarianceUpdate IterateComponents(MlNoiseModel model, const BlockSource& blocks, int groups,
                                 int max_updates, double length_scale,
                                 const std::vector<bool>& held, std::vector<double>* theta,
                                 std::vector<double>* shares) {
  const int count = ComponentCount(model);
  const bool tie_first = theta->empty();
  if (tie_first) {
    theta->assign(count, 1.0);
    for (int k = 0; k < count; ++k) {
      if (ComponentPart(model, k) == 1) (*theta)[k] = length_scale * length_scale;
    }
  }
  const std::vector<double> start = *theta;
  VarianceUpdate update;
  for (int stage = tie_first ? 0 : 1; stage < 2; ++stage) {
    const bool tied = stage == 0;
    const int max_iterations = tied ? kMaxTiedIterations : max_updates;
    for (int iteration = 0; iteration < max_iterations; ++iteration) {
      ComponentSums sums(count, groups);
      update.system = Accumulate(blocks, groups, *theta, 0.0, &sums);
      update.system_theta = *theta;
      double change = 0.0;
      *theta = NextTheta(model, sums, update.system, tied, held, *theta, shares, &change);
      ++update.updates;
      if (change < kVarianceTolerance) break;
    }
  }
  update.change = WeightedChange(*shares, start, *theta);
  return update;
}

}  // namespace

VarianceUpdate EstimateStreamVariancesReml(MlNoiseModel model, const BlockSource& blocks,
                                           int groups, const std::array<bool, kStreams>& repeated,
                                           int max_updates, double length_scale,
                                           std::vector<double>* theta) {
  const int count = ComponentCount(model);
  const std::vector<double> start = theta->empty() ? std::vector<double>{} : *theta;
  std::vector<double> shares;
  std::vector<bool> held(count, false);
  // The first estimate starts every stream at the tied value, so that a
  // repeating stream whose moving readings are noisy can show it (from the
  // floor, the others absorb its noise and it never rises); the test below
  // then holds the repeating streams whose estimate is not significant.
  VarianceUpdate update =
      IterateComponents(model, blocks, groups, max_updates, length_scale, held, theta, &shares);
  if (std::none_of(repeated.begin(), repeated.end(), [](bool r) { return r; })) return update;
  // A repeating stream is seen only through the chain residuals, where
  // its noise and that of the others are hard to tell apart: an estimate
  // within kSignificance standard errors of zero is noise of the others
  // assigned to it, and costs them weight. Such components are held at the floor.
  const Eigen::MatrixXd covariance =
      VarianceComponentCovariance(model, blocks, Whiten(blocks, groups, *theta, 0.0), *theta);
  bool any = false;
  for (int k = 0; k < count; ++k) {
    if (!repeated[StreamOfComponent(model, k)] || IsFloored(model, *theta, k)) continue;
    held[k] = 1.0 < kSignificance * std::sqrt(covariance(k, k));
    any = any || held[k];
  }
  if (!any) return update;
  const std::vector<double> before = *theta;
  for (int k = 0; k < count; ++k) {
    if (held[k]) (*theta)[k] = FloorOf(model, before, k);
  }
  const int updates = update.updates;
  update =
      IterateComponents(model, blocks, groups, max_updates, length_scale, held, theta, &shares);
  update.updates += updates;
  if (!start.empty()) update.change = WeightedChange(shares, start, *theta);
  return update;
}
}  // namespace hybridreg::ml
