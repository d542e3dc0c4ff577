#pragma once
// The ML cost (ml.hpp) as Ceres cost functors on model.hpp's chain, and the
// linearisation the noise estimation and the covariance need. Only
// ml_cost.cpp instantiates the autodiff code (the slow unit to compile).

#include <ceres/ceres.h>

#include <array>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "hybridreg/model.hpp"
#include "hybridreg/se3.hpp"

namespace hybridreg::ml {

using Vector6 = Eigen::Matrix<double, 6, 1>;
using Matrix6 = Eigen::Matrix<double, 6, 6>;
using Matrix6x18 = Eigen::Matrix<double, 6, 18>;

// Stream index of a lock (A 0, B 1, C 2), -1 for Lock::kNone.
int StreamOf(Lock lock);

// The chain residual of one measurement, model.hpp's MinimalResidual6 of
// A X = Y B Z C, whitened: r = W [log(R_R^T R_L), t_L - t_R] with W the 6 x 6
// square-root information (W S W^T = I for the residual's covariance S).
// `locked` names the stream whose reading is replaced by the lock group's
// pose G (parameter blocks q_g, t_g); Lock::kNone uses all three readings and
// Create() then builds a cost function without G. Quaternions are in Eigen's
// order (x, y, z, w), on hybridreg::RightQuaternionManifold.
class MlChainResidual {
 public:
  MlChainResidual(const Pose& tracker_from_marker, const Pose& base_from_flange,
                  const Pose& platform_from_tool, Lock locked, const Matrix6& sqrt_information)
      : tracker_from_marker_(ToRigid(tracker_from_marker)),
        base_from_flange_(ToRigid(base_from_flange)),
        platform_from_tool_(ToRigid(platform_from_tool)),
        locked_(locked),
        sqrt_information_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* const q_x, const T* const t_x, const T* const q_y, const T* const t_y,
                  const T* const q_z, const T* const t_z, const T* const q_g, const T* const t_g,
                  T* residual) const {
    const Rigid<T> x = RigidFromBlocks(q_x, t_x);
    const Rigid<T> y = RigidFromBlocks(q_y, t_y);
    const Rigid<T> z = RigidFromBlocks(q_z, t_z);
    T raw[6];
    if (locked_ == Lock::kNone) {
      MinimalResidual6(
          ChainMeasurement(tracker_from_marker_, base_from_flange_, platform_from_tool_, x, y, z),
          raw);
    } else {
      const Rigid<T> g = RigidFromBlocks(q_g, t_g);
      if (locked_ == Lock::kA) {
        MinimalResidual6(ChainMeasurement(g, base_from_flange_, platform_from_tool_, x, y, z), raw);
      } else if (locked_ == Lock::kB) {
        MinimalResidual6(ChainMeasurement(tracker_from_marker_, g, platform_from_tool_, x, y, z),
                         raw);
      } else {
        MinimalResidual6(ChainMeasurement(tracker_from_marker_, base_from_flange_, g, x, y, z),
                         raw);
      }
    }
    Whiten(raw, residual);
    return true;
  }

  // Without a group pose (locked == Lock::kNone).
  template <typename T>
  bool operator()(const T* const q_x, const T* const t_x, const T* const q_y, const T* const t_y,
                  const T* const q_z, const T* const t_z, T* residual) const {
    return (*this)(q_x, t_x, q_y, t_y, q_z, t_z, static_cast<const T*>(nullptr),
                   static_cast<const T*>(nullptr), residual);
  }

  // Blocks q_x, t_x, q_y, t_y, q_z, t_z (4, 3, 4, 3, 4, 3), then q_g, t_g
  // (4, 3) unless locked is Lock::kNone.
  static ceres::CostFunction* Create(const Pose& tracker_from_marker, const Pose& base_from_flange,
                                     const Pose& platform_from_tool, Lock locked,
                                     const Matrix6& sqrt_information);

 private:
  template <typename T>
  void Whiten(const T* raw, T* residual) const {
    for (int row = 0; row < 6; ++row) {
      residual[row] = T(0.0);
      for (int col = 0; col < 6; ++col) residual[row] += sqrt_information_(row, col) * raw[col];
    }
  }

  const Rigid<double> tracker_from_marker_;
  const Rigid<double> base_from_flange_;
  const Rigid<double> platform_from_tool_;
  const Lock locked_;
  const Matrix6 sqrt_information_;
};

// The prior of one locked reading M on its group's pose G:
// r = W [log(R_M^T R_G), t_G - t_M], W the reading's square-root information.
class MlPriorResidual {
 public:
  MlPriorResidual(const Pose& reading, const Matrix6& sqrt_information)
      : reading_(ToRigid(reading)), sqrt_information_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* const q_g, const T* const t_g, T* residual) const {
    const Rigid<T> g = RigidFromBlocks(q_g, t_g);
    const Eigen::Matrix<T, 3, 3> difference = reading_.rotation.transpose() * g.rotation;
    T raw[6];
    ceres::RotationMatrixToAngleAxis(difference.data(), raw);
    for (int k = 0; k < 3; ++k) raw[3 + k] = g.translation(k) - reading_.translation(k);
    for (int row = 0; row < 6; ++row) {
      residual[row] = T(0.0);
      for (int col = 0; col < 6; ++col) residual[row] += sqrt_information_(row, col) * raw[col];
    }
    return true;
  }

  // Blocks q_g, t_g (4, 3).
  static ceres::CostFunction* Create(const Pose& reading, const Matrix6& sqrt_information);

 private:
  const Rigid<double> reading_;
  const Matrix6 sqrt_information_;
};

// A residual block linearised at the current unknowns, unwhitened, in the
// project's tangent convention T (+) (phi, rho) = (R Exp(phi), t + rho):
// columns of jacobian_xyz are [phi_X, rho_X, phi_Y, rho_Y, phi_Z, rho_Z],
// of jacobian_group [phi_G, rho_G]; reading[s] = d r / d (phi, rho) of the
// reading of stream s (A, B, C), zero for the locked stream.
struct BlockLinearization {
  Vector6 residual = Vector6::Zero();
  Matrix6x18 jacobian_xyz = Matrix6x18::Zero();
  Matrix6 jacobian_group = Matrix6::Zero();
  int group = -1;  // index of the group pose, -1 for none
  std::array<Matrix6, 3> reading{Matrix6::Zero(), Matrix6::Zero(), Matrix6::Zero()};
  std::array<bool, 3> noisy{};  // which readings' noise enters the residual
  // Covariance of the raw residual: sum over k of theta_k Q_k (ml_noise.cpp).
  std::vector<std::pair<int, Matrix6>> components;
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

// The prior block of a locked reading of stream `stream` on group pose G.
BlockLinearization LinearizePrior(const Pose& reading, int stream, const Pose& group);

}  // namespace hybridreg::ml
