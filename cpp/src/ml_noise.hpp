#pragma once
// The noise side of the ML estimator (ml.hpp): reading covariances of the two
// noise models, their propagation into each residual block, whitening, the
// hat matrix, variance-component estimation and the chi-square test.

#include <array>
#include <functional>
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

// Fills block->factors from its reading Jacobians J_s of the streams whose
// noise enters it: absolute, J_s's rotation and translation columns (the
// components 2 s and 2 s + 1); relative, J_s L_s with S_s(reading_s) = L_s
// L_s^T in two 3-column halves (component s). Then the block's covariance is
// sum theta_k J_s S_s J_s^T = sum over factors of theta_k F F^T.
void AddNoiseFactors(MlNoiseModel model, const RelativeScales& scales,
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

// The residual blocks at fixed unknowns, one unit at a time: a unit is the
// blocks of one measurement (its chain block, then its prior) or, with
// measurement -1, a block of none (the one prior of a repeating group).
// Blocks are linearised as they are visited: nothing of size n is kept, so
// the memory does not grow with n (ml_problem.cpp).
using UnitVisitor =
    std::function<void(int measurement, const BlockLinearization* blocks, int count)>;
using BlockSource = std::function<void(const UnitVisitor&)>;

// A block whitened at theta: W with W S W^T = I for its covariance S, and W
// times its residual and Jacobians.
struct WhitenedBlock {
  Matrix6 W;
  Vector6 residual;
  Matrix6x18 xyz;  // zero for a prior
  Matrix6 group;
};
WhitenedBlock WhitenBlock(const BlockLinearization& block, const std::vector<double>& theta);
// W alone.
Matrix6 Whitening(const BlockLinearization& block, const std::vector<double>& theta);

// The whitened system at theta: the pseudo-inverse of the normal matrix
// N = sum w (W J)^T (W J) over P = 18 + 6 groups columns, the gradient
// sum w (W J)^T W r, and the objective sum rho(|W r|^2). robust_scale > 0:
// Cauchy's loss rho(s) = c^2 log(1 + s / c^2) by IRLS, w = rho'(s) of each
// block at theta; 0: plain squares, w = 1.
struct WhitenedSystem {
  Eigen::MatrixXd normal_inverse;
  Eigen::VectorXd gradient;
  double objective = 0.0;
};
WhitenedSystem Whiten(const BlockSource& blocks, int groups, const std::vector<double>& theta,
                      double robust_scale);

// Blocks of the hat matrix H = J N^+ J^T of the whitened system. HatLeft:
// (W_a J_a) N^+ in the columns of X, Y, Z and of `group`'s pose (the group
// of the blocks b it will meet; none when group < 0). HatBlock: the block
// (a, b) = (W_a J_a) N^+ (W_b J_b)^T from it, for a b in that group (or in
// none). One HatRow serves every b of the group.
struct HatRow {
  Matrix6x18 xyz;
  Matrix6 group;
};
HatRow HatLeft(const BlockLinearization& a, const WhitenedBlock& wa, int group,
               const Eigen::MatrixXd& normal_inverse);
Matrix6 HatBlock(const HatRow& row, const BlockLinearization& b, const WhitenedBlock& wb);

// The noise of each stream's readings (not of the residual rows, as PN's
// EstimateResidualSigmas): REML estimation at a fixed linearisation (from an empty theta: 1 rad^2
// and length_scale^2 per component, a start that scales with the unit), one pass per update. Its
// fixed point is Foerstner's, theta_k = theta_k (r^T W^T W Q_k W^T W r) / tr((I - H) W Q_k W^T)
// summed over the blocks: first one update with the components of each part tied (a common start),
// then free by Fisher scoring, floored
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
  // The whitened system of the last pass, at the blocks given and at
  // system_theta (the theta before the last update): a Gauss-Newton step
  // can start from it instead of a pass of its own.
  WhitenedSystem system;
  std::vector<double> system_theta;
};
VarianceUpdate EstimateStreamVariancesReml(MlNoiseModel model, const BlockSource& blocks,
                                           int groups, const std::array<bool, kStreams>& repeated,
                                           int max_updates, double length_scale,
                                           std::vector<double>* theta);

// Relative covariance of the estimated variance components, Cov(theta^_k /
// theta_k, theta^_l / theta_l): the inverse of their REML Fisher information
// F_kl = 1/2 tr((I - H) Q~_k (I - H) Q~_l), Q~_k = theta_k W Q_k W^T, over
// every row of the whitened system at theta (2 / (n - p) for one component).
// Components held at the floor are not estimates: their rows and columns are
// zero, as are all when the components cannot be told apart.
Eigen::MatrixXd VarianceComponentCovariance(MlNoiseModel model, const BlockSource& blocks,
                                            const WhitenedSystem& system,
                                            const std::vector<double>& theta);

// The covariance of the unknowns with the uncertainty of the estimated noise
// (C, from VarianceComponentCovariance): N^+ is only the conditional
// covariance given theta, and its inverse at an estimated theta is biased
// upwards, E[N(theta^)] = N(theta) + D to second order with
// D = sum_b (W J)_b^T sym(sum_kl C_kl Q~_k Q~_l) (W J)_b, Q~_k as there.
// Returns (N - D)^-1 (for one component P nu / (nu - 2), the covariance of
// Student's t), or N^+ + N^+ D N^+ where N - D is not positive definite.
Eigen::MatrixXd NoiseAwareCovariance(const BlockSource& blocks, const WhitenedSystem& system,
                                     const std::vector<double>& theta, double robust_scale,
                                     const Eigen::MatrixXd& component_covariance);

// Upper quantile x of chi-square(dof) with P(chi2 > x) = tail.
double ChiSquareUpperQuantile(int dof, double tail);

}  // namespace hybridreg::ml
