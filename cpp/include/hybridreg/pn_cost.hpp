#pragma once
// The PN cost of one measurement (paper eqs. 7-9) as a Ceres cost functor.
// Only pn_cost.cpp instantiates the autodiff cost function: it is the slow
// translation unit to compile.

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "hybridreg/se3.hpp"

namespace hybridreg {

// Residual of measurement i of A_i X = Y B_i Z C_i, the top 3x4 block of
//   E_i = A_i X - Y B_i Z C_i                                   (eq. 7, 9)
// with frames A = tracker_from_marker, X = marker_from_tool,
// Y = tracker_from_base, B = base_from_flange, Z = flange_from_platform,
// C = platform_from_tool; so E_i maps the tool frame to the tracker frame:
//
//   r[0..8]  = w_rot   * vec(R_A R_X - R_Y R_B R_Z R_C)          (row-major)
//   r[9..11] = w_trans * (R_A t_X + t_A - R_Y (R_B (R_Z t_C + t_Z) + t_B) - t_Y)
//
// With w_rot = w_trans = 1 the squared norm summed over i is the paper's
// eq. (10). Parameter blocks: q_x, t_x, q_y, t_y, q_z, t_z, each quaternion in
// Eigen's memory order (x, y, z, w) for ceres::EigenQuaternionManifold.
class HybridResidual {
 public:
  static constexpr int kNumResiduals = 12;

  HybridResidual(const Pose& tracker_from_marker, const Pose& base_from_flange,
                 const Pose& platform_from_tool, double w_rot, double w_trans)
      : rotation_a_(tracker_from_marker.topLeftCorner<3, 3>()),
        translation_a_(tracker_from_marker.topRightCorner<3, 1>()),
        rotation_b_(base_from_flange.topLeftCorner<3, 3>()),
        translation_b_(base_from_flange.topRightCorner<3, 1>()),
        rotation_c_(platform_from_tool.topLeftCorner<3, 3>()),
        translation_c_(platform_from_tool.topRightCorner<3, 1>()),
        w_rot_(w_rot),
        w_trans_(w_trans) {}

  // flatten: at -O2 GCC leaves the Jet arithmetic and Eigen's small loops as
  // calls; inlining them into the functor halves the Jacobian time.
  template <typename T>
  [[gnu::flatten]] bool operator()(const T* const q_x, const T* const t_x, const T* const q_y,
                  const T* const t_y, const T* const q_z, const T* const t_z,
                  T* residual) const {
    using Matrix3T = Eigen::Matrix<T, 3, 3>;
    using Vector3T = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Eigen::Quaternion<T>> marker_from_tool_q(q_x);
    const Eigen::Map<const Vector3T> marker_from_tool_t(t_x);
    const Eigen::Map<const Eigen::Quaternion<T>> tracker_from_base_q(q_y);
    const Eigen::Map<const Vector3T> tracker_from_base_t(t_y);
    const Eigen::Map<const Eigen::Quaternion<T>> flange_from_platform_q(q_z);
    const Eigen::Map<const Vector3T> flange_from_platform_t(t_z);

    const Matrix3T rotation_x = marker_from_tool_q.toRotationMatrix();
    const Matrix3T rotation_y = tracker_from_base_q.toRotationMatrix();
    const Matrix3T rotation_z = flange_from_platform_q.toRotationMatrix();
    // Each product pairs a constant (double) factor with an unknown one; the
    // mixed products skip the derivative arithmetic of a lifted constant.
    // Left side A X (tool -> tracker through the marker).
    const Matrix3T left_rotation = rotation_a_ * rotation_x;
    const Vector3T left_translation = rotation_a_ * marker_from_tool_t + translation_a_;
    // Right side Y B Z C (tool -> tracker through the robot), from the tool end.
    const Matrix3T flange_from_tool_r = rotation_z * rotation_c_;
    const Vector3T flange_from_tool_t = rotation_z * translation_c_ + flange_from_platform_t;
    const Matrix3T base_from_tool_r = rotation_b_ * flange_from_tool_r;
    const Vector3T base_from_tool_t = rotation_b_ * flange_from_tool_t + translation_b_;
    const Matrix3T right_rotation = rotation_y * base_from_tool_r;
    const Vector3T right_translation = rotation_y * base_from_tool_t + tracker_from_base_t;

    const T w_rot(w_rot_);
    const T w_trans(w_trans_);
    for (int row = 0; row < 3; ++row) {
      for (int col = 0; col < 3; ++col) {
        residual[3 * row + col] = w_rot * (left_rotation(row, col) - right_rotation(row, col));
      }
      residual[9 + row] = w_trans * (left_translation(row) - right_translation(row));
    }
    return true;
  }

  // An AutoDiffCostFunction over q_x, t_x, q_y, t_y, q_z, t_z (4, 3, 4, 3, 4, 3).
  static ceres::CostFunction* Create(const Pose& tracker_from_marker,
                                     const Pose& base_from_flange,
                                     const Pose& platform_from_tool, double w_rot,
                                     double w_trans);

 private:
  const Eigen::Matrix3d rotation_a_;
  const Eigen::Vector3d translation_a_;
  const Eigen::Matrix3d rotation_b_;
  const Eigen::Vector3d translation_b_;
  const Eigen::Matrix3d rotation_c_;
  const Eigen::Vector3d translation_c_;
  const double w_rot_;
  const double w_trans_;
};

}  // namespace hybridreg
