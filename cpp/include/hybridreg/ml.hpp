#pragma once
// Maximum-likelihood registration of A_i X = Y B_i Z C_i that knows the lock
// structure and estimates the sensor noise.
//
// Model. Each reading is its true pose perturbed in the project's tangent
// convention, M = M_true (+) (phi, rho) = (R Exp(phi), t + rho), with a 6 x 6
// covariance S_s(M) per stream s = A, B, C:
//   absolute  S_s = diag(sigma_rot_s^2 I3, sigma_trans_s^2 I3)
//   relative  (the paper's Section 5) std proportional to the nominal values:
//             angle theta and axis components k_j get p_s theta and p_s |k_j|,
//             each translation component p_s |t_j|; to first order
//             S_rot = p^2 theta^2 J_r (k k^T + P diag(k_j^2) P) J_r^T
//             (P = I - k k^T, J_r the right Jacobian of SO(3) at theta k),
//             S_trans = p^2 diag(t_j^2), evaluated at the reading itself.
// The readings of a lock group (label 'C', 'B' or 'A') are repeated readings of
// one true pose G (C0, B0 or A0), an unknown beside X, Y, Z. The residuals:
//   chain, per measurement: r_i = [log(R_R^T R_L), t_L - t_R], L = A X,
//     R = Y B Z C with G in place of the locked reading (model.hpp's
//     MinimalResidual6), whitened by S_i = sum_s J_s S_s J_s^T over the
//     streams that moved (J_s = d r_i / d reading s, autodiff of the same
//     model at the current estimate; all three streams for a label '');
//   prior, per locked reading M_j: [log(R_M^T R_G), t_G - t_M] whitened by S(M_j).
// Readings of a group that repeat exactly (a controller reporting the
// commanded pose) carry one prior, not one per copy: their scatter is zero
// and says nothing about the stream's noise.
//
// Pipeline (SolveMl): Gauss-Newton on the accumulated normal equations
// (18 + 6 per group unknowns, linear in n), each step re-linearising the
// residuals and their covariances at the estimate and re-estimating the noise
// by variance components (Foerstner's iteration on the whitened residuals,
// with the redundancy of each residual block from the hat matrix; the locked
// readings' priors carry their scatter), until the step and the noise settle.
// Then a chi-square test per measurement (chain + its prior) at a family-wise
// level; when some fail (loss kAuto), re-solve without them, then with a
// Cauchy loss on all from there, and flag the measurements the final test
// rejects.
// Single-threaded and deterministic.

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hybridreg/enum_names.hpp"
#include "hybridreg/se3.hpp"

namespace hybridreg {

enum class MlNoiseModel { kAbsolute, kRelative };
constexpr EnumNames<MlNoiseModel, 2> Names(MlNoiseModel) {
  return {{{MlNoiseModel::kAbsolute, "absolute"}, {MlNoiseModel::kRelative, "relative"}}};
}
enum class MlLoss { kAuto, kNone, kCauchy };
constexpr EnumNames<MlLoss, 3> Names(MlLoss) {
  return {{{MlLoss::kAuto, "auto"}, {MlLoss::kNone, "none"}, {MlLoss::kCauchy, "cauchy"}}};
}

// Noise of one stream. Absolute: std of the rotation about each axis
// (degrees) and of each translation component (the input's length unit).
// Relative: `proportion`, the std as a fraction of each nominal value (0.005
// for the paper's 0.5 %).
struct StreamNoise {
  double rotation_deg = 0.0;
  double translation = 0.0;
  double proportion = 0.0;
};

inline constexpr int kStreams = 3;  // A, B, C, in this order everywhere
inline constexpr int kMlTangentSize = 18;

// Family-wise level of the outlier test: the probability that a clean data
// set of any size has a measurement flagged (Sidak-corrected per measurement).
inline constexpr double kMlFamilyLevel = 0.05;
// Estimated noise never falls below this fraction of the largest estimate of
// the same part over the streams: a stream whose readings are exact (or
// repeat) would otherwise get an infinite weight.
inline constexpr double kMlNoiseFloor = 1e-2;

struct MlOptions {
  MlNoiseModel noise_model = MlNoiseModel::kAbsolute;
  // Given noise per stream (A, B, C); estimated from the data when false.
  bool noise_given = false;
  std::array<StreamNoise, kStreams> noise{};
  MlLoss loss = MlLoss::kAuto;
  // Cauchy scale in whitened units (chain residual of 6 dof).
  double loss_scale = 3.5484810269778;  // sqrt(chi-square(6) 95 %)
  int max_iterations = 100;             // Gauss-Newton steps per fit, each re-linearising
};

struct MlResult {
  Pose X = Pose::Identity();
  Pose Y = Pose::Identity();
  Pose Z = Pose::Identity();
  std::string group_labels;                    // one character per group pose, e.g. "CB"
  Poses group_poses;                           // C0 / B0 / A0 as estimated
  std::array<StreamNoise, kStreams> noise{};   // estimated (or given)
  std::array<bool, kStreams> noise_floored{};  // estimate held at kMlNoiseFloor
  std::array<bool, kStreams> repeated{};       // a lock group of it repeats exactly
  // 18 x 18 of [phi_X, rho_X, phi_Y, rho_Y, phi_Z, rho_Z] (uncertainty.hpp's
  // tangent), group poses marginalised.
  Eigen::Matrix<double, kMlTangentSize, kMlTangentSize> covariance =
      Eigen::Matrix<double, kMlTangentSize, kMlTangentSize>::Zero();
  // Per measurement: the test statistic (chain + prior, standardised by
  // their redundancy), its degrees of freedom and the critical value.
  Eigen::VectorXd test_statistic;
  Eigen::VectorXi test_dof;
  std::vector<int> outliers;  // rejected by the final test (down-weighted)
  bool robust = false;        // the Cauchy re-solve ran
  bool converged = false;
  int iterations = 0;        // Gauss-Newton steps over every fit
  int solves = 0;            // fits: the first, the screen's without the outliers, the robust one
  int noise_iterations = 0;  // variance-component updates
  double objective = 0.0;    // sum of squared whitened residuals (with loss)
  std::string message;
};

// The chain residual of one measurement and its Jacobians, as SolveMl uses
// them: residual [log(R_R^T R_L), t_L - t_R] with `group` in place of the
// reading of the locked stream, d r / d [phi, rho] of X, Y, Z (6 x 18), of
// the group pose and of each reading (A, B, C; zero for the locked one).
// autodiff: by Jets of model.hpp's chain instead of the hand-derived form
// (for tests).
struct MlChainLinearization {
  Eigen::Matrix<double, 6, 1> residual;
  Eigen::Matrix<double, 6, 18> jacobian_xyz;
  Eigen::Matrix<double, 6, 6> jacobian_group;
  std::array<Eigen::Matrix<double, 6, 6>, kStreams> reading;
};
MlChainLinearization LinearizeMlChain(const Pose& A, const Pose& B, const Pose& C, Lock locked,
                                      const Pose& X, const Pose& Y, const Pose& Z,
                                      const Pose& group, bool autodiff);
// The same for the prior of a locked reading of stream `stream` (0 A, 1 B,
// 2 C) on its group pose (jacobian_xyz zero).
MlChainLinearization LinearizeMlPrior(const Pose& reading, int stream, const Pose& group,
                                      bool autodiff);

// X0, Y0, Z0: the start (e.g. D-K). locks: one per measurement. Throws
// std::invalid_argument for inconsistent sizes, bad noise or options.
MlResult SolveMl(const Poses& A, const Poses& B, const Poses& C, const std::vector<Lock>& locks,
                 const Pose& X0, const Pose& Y0, const Pose& Z0, const MlOptions& options);

}  // namespace hybridreg
