#pragma once
// The noise side of the ML estimator (ml.hpp): reading covariances of the two
// noise models, their propagation into each residual block, whitening, the
// hat matrix, variance-component estimation and the chi-square test.

#include <array>
#include <vector>

#include <Eigen/Core>

#include "hybridreg/ml.hpp"
#include "ml_cost.hpp"

namespace hybridreg::ml {

// Variance components theta_k. Absolute: k = 2 s + part (part 0 rotation,
// rad^2; 1 translation, length^2); relative: k = s (the squared proportion).
int ComponentCount(MlNoiseModel model);
int ComponentPart(MlNoiseModel model, int component);  // 0 rotation, 1 translation, -1 both

// Per stream, the mean per-axis variance of the relative model at p = 1 over
// its readings (rotation, translation): the scale of the floor that keeps a
// reading with a zero angle or a zero translation component invertible.
using RelativeScales = std::array<Eigen::Vector2d, 3>;
RelativeScales ComputeRelativeScales(const std::array<const Poses*, 3>& streams);

// Fills block->components from its reading Jacobians: sum over the streams
// whose reading Jacobian is set of J_s S_s(reading_s) J_s^T, split by
// component.
void AddComponents(MlNoiseModel model, const RelativeScales& scales,
                   const std::array<const Pose*, 3>& readings, BlockLinearization* block);

// Per stream: whether one of its components is at the floor.
std::array<bool, kStreams> AtFloor(MlNoiseModel model, const std::vector<double>& theta);

// theta from given noise, and the noise a theta stands for.
std::vector<double> ThetaFromNoise(MlNoiseModel model,
                                   const std::array<StreamNoise, kStreams>& noise);
std::array<StreamNoise, kStreams> NoiseFromTheta(MlNoiseModel model,
                                                 const std::vector<double>& theta);

// Raises every component to kMlNoiseFloor^2 times the largest of its part.
void ApplyFloor(MlNoiseModel model, std::vector<double>* theta);

// W with W S W^T = I for the block's covariance S = sum theta_k Q_k.
Matrix6 SqrtInformation(const BlockLinearization& block, const std::vector<double>& theta);

// The whitened system at theta: per block W, the pseudo-inverse of the
// normal matrix N = sum (W J)^T (W J) and the gradient (weights: IRLS weights
// per block, or empty for 1), P = 18 + 6 groups columns. The normal equations
// are accumulated block by block: no 6n-row matrix.
struct WhitenedSystem {
  std::vector<Matrix6> sqrt_information;
  Eigen::MatrixXd normal_inverse;
  Eigen::VectorXd gradient;  // sum weight (W J)^T W r
};
WhitenedSystem Whiten(const std::vector<BlockLinearization>& blocks, int groups,
                      const std::vector<double>& theta, const std::vector<double>& weights);

// The block (a, b) of the hat matrix H = J N^+ J^T of the whitened system:
// (W_a J_a) N^+ (W_b J_b)^T.
Matrix6 HatCross(const BlockLinearization& a, const Matrix6& wa, const BlockLinearization& b,
                 const Matrix6& wb, const Eigen::MatrixXd& normal_inverse);

// Foerstner's iteration at a fixed linearisation (from an empty theta: 1 rad^2
// and length_scale^2 per component, a start that scales with the unit): theta_k <- theta_k
// (r^T W^T W Q_k W^T W r) / tr((I - H) W Q_k W^T) summed over the blocks, first
// with the components of each part tied (a common start), then free, floored
// (ApplyFloor) after each update, until the covariances move by less than
// 1e-2 (VarianceUpdate::change of one update) or for max_updates updates of
// the free stage. Components no block depends on keep their value. A
// component of a stream marked in `repeated` (its locked readings repeat, so
// only the chain residuals see its noise) is then held at the floor unless it
// exceeds 1.645 of its standard errors, and the rest re-estimated. Returns
// the number of updates.
struct VarianceUpdate {
  int updates = 0;
  // How much the covariances moved from the theta given to the one returned:
  // sum over k of (k's share of the whitened variance) |d theta_k| / theta_k.
  double change = 0.0;
};
VarianceUpdate EstimateVarianceComponents(MlNoiseModel model,
                                          const std::vector<BlockLinearization>& blocks, int groups,
                                          const std::array<bool, kStreams>& repeated,
                                          int max_updates, double length_scale,
                                          std::vector<double>* theta);

// Relative covariance of the estimated variance components, Cov(theta^_k /
// theta_k, theta^_l / theta_l): the inverse of their REML Fisher information
// F_kl = 1/2 tr((I - H) Q~_k (I - H) Q~_l), Q~_k = theta_k W Q_k W^T, over
// every row of the whitened system at theta (2 / (n - p) for one component).
// Components held at the floor are not estimates: their rows and columns are
// zero, as are all when the components cannot be told apart.
Eigen::MatrixXd VarianceComponentCovariance(MlNoiseModel model,
                                            const std::vector<BlockLinearization>& blocks,
                                            const WhitenedSystem& system,
                                            const std::vector<double>& theta);

// The covariance of the unknowns with the uncertainty of the estimated noise
// (C, from VarianceComponentCovariance): N^+ is only the conditional
// covariance given theta, and its inverse at an estimated theta is biased
// upwards, E[N(theta^)] = N(theta) + D to second order with
// D = sum_b (W J)_b^T sym(sum_kl C_kl Q~_k Q~_l) (W J)_b, Q~_k as there.
// Returns (N - D)^-1 (for one component P nu / (nu - 2), the covariance of
// Student's t), or N^+ + N^+ D N^+ where N - D is not positive definite.
Eigen::MatrixXd NoiseAwareCovariance(const std::vector<BlockLinearization>& blocks,
                                     const WhitenedSystem& system, const std::vector<double>& theta,
                                     const std::vector<double>& weights,
                                     const Eigen::MatrixXd& component_covariance);

// Upper quantile x of chi-square(dof) with P(chi2 > x) = tail.
double ChiSquareUpperQuantile(int dof, double tail);

}  // namespace hybridreg::ml
