#pragma once
// The ML residual blocks (ml.hpp) on model.hpp's chain: their values and
// their linearisation, which the solve, the noise estimation and the
// covariance share. Only ml_cost.cpp instantiates the Jet code.

#include <array>

#include <Eigen/Core>

#include "hybridreg/model.hpp"
#include "hybridreg/se3.hpp"

namespace hybridreg::ml {

using Vector6 = Eigen::Matrix<double, 6, 1>;
using Matrix6 = Eigen::Matrix<double, 6, 6>;
using Matrix6x18 = Eigen::Matrix<double, 6, 18>;
using Matrix6x3 = Eigen::Matrix<double, 6, 3>;

// One term of a block's noise: theta[component] factor factor^T.
struct NoiseFactor {
  int component = 0;
  Matrix6x3 factor;  // set with factor_count (not zeroed: a block is built per visit)
};

// Stream index of a lock (A 0, B 1, C 2), -1 for Lock::kNone.
int StreamOf(Lock lock);

// A residual block linearised at the current unknowns, unwhitened, in the
// project's tangent convention T (+) (phi, rho) = (R Exp(phi), t + rho):
// columns of jacobian_xyz are [phi_X, rho_X, phi_Y, rho_Y, phi_Z, rho_Z],
// of jacobian_group [phi_G, rho_G]; reading[s] = d r / d (phi, rho) of the
// reading of stream s (A, B, C), zero for the locked stream.
struct BlockLinearization {
  bool prior = false;    // a locked reading's prior (no X, Y, Z columns), else a chain block
  int measurement = -1;  // whose reading(s) it holds
  Vector6 residual = Vector6::Zero();
  Matrix6x18 jacobian_xyz = Matrix6x18::Zero();
  Matrix6 jacobian_group = Matrix6::Zero();
  int group = -1;  // index of the group pose, -1 for none
  std::array<Matrix6, 3> reading{Matrix6::Zero(), Matrix6::Zero(), Matrix6::Zero()};
  std::array<bool, 3> noisy{};  // which readings' noise enters the residual
  // Covariance of the raw residual: the sum of its noise factors' terms
  // (ml_noise.cpp's AddNoiseFactors; at most 2 per stream).
  std::array<NoiseFactor, 6> factors;
  int factor_count = 0;
};

// The chain block of one measurement; group is the G of `locked` (ignored
// for Lock::kNone). Hand-derived Jacobians (docs/ml.md) for speed;
// LinearizeChainAutodiff is the same by forward-mode Jets of model.hpp's
// chain, and tests/test_ml.py checks that they agree.
BlockLinearization LinearizeChainAutodiff(const Pose& A, const Pose& B, const Pose& C, Lock locked,
                                          const Pose& X, const Pose& Y, const Pose& Z,
                                          const Pose& group);
BlockLinearization LinearizeChain(const Pose& A, const Pose& B, const Pose& C, Lock locked,
                                  const Pose& X, const Pose& Y, const Pose& Z, const Pose& group);

// The prior block of a locked reading of stream `stream` on group pose G:
// [log(R_M^T R_G), t_G - t_M] for the reading M. Hand-derived; the Autodiff
// one by Jets, and tests/test_ml.py checks that they agree.
BlockLinearization LinearizePrior(const Pose& reading, int stream, const Pose& group);
BlockLinearization LinearizePriorAutodiff(const Pose& reading, int stream, const Pose& group);

// The raw residuals alone (no Jacobians), as the line search needs them.
Vector6 ChainResidual(const Pose& A, const Pose& B, const Pose& C, Lock locked, const Pose& X,
                      const Pose& Y, const Pose& Z, const Pose& group);
Vector6 PriorResidual(const Pose& reading, const Pose& group);

}  // namespace hybridreg::ml
