// The PN cost with its hand-derived Jacobian (the math is above
// HybridResidualAnalytic in pn_cost.hpp).

#include <ceres/manifold.h>

#include <Eigen/Geometry>

#include "hybridreg/pn_cost.hpp"

namespace hybridreg {
namespace {

using RowMatrix43 = Eigen::Matrix<double, 4, 3, Eigen::RowMajor>;
using RowMatrix123 = Eigen::Matrix<double, 12, 3, Eigen::RowMajor>;

// Writes s * vec([a]x M) (row-major vec) into column `col` of the block:
// entry 3 r + c is s * (a x M.col(c))(r).
template <typename Block>
void CrossColumn(const Eigen::Vector3d& a, const Eigen::Matrix3d& m, double s, Block&& block,
                 int col) {
  for (int c = 0; c < 3; ++c) {
    const Eigen::Vector3d product = s * a.cross(m.col(c));
    for (int r = 0; r < 3; ++r) block(3 * r + c, col) = product(r);
  }
}

}  // namespace

// flatten: inlines Eigen's 3 x 3 products, which GCC leaves as calls at -O2.
HYBRIDREG_FLATTEN void HybridTangentResidual::Evaluate(const double* q_x, const double* t_x, const double* q_y,
                                     const double* t_y, const double* q_z, const double* t_z,
                                     double* residual, TangentJacobian* jacobian,
                                     TangentMatrix* curvature) const {
  // Eigen's toRotationMatrix, as the autodiff functor uses it.
  const Eigen::Matrix3d rotation_x = Eigen::Map<const Eigen::Quaterniond>(q_x).toRotationMatrix();
  const Eigen::Matrix3d rotation_y = Eigen::Map<const Eigen::Quaterniond>(q_y).toRotationMatrix();
  const Eigen::Matrix3d rotation_z = Eigen::Map<const Eigen::Quaterniond>(q_z).toRotationMatrix();
  const Eigen::Map<const Eigen::Vector3d> marker_from_tool_t(t_x);
  const Eigen::Map<const Eigen::Vector3d> tracker_from_base_t(t_y);
  const Eigen::Map<const Eigen::Vector3d> flange_from_platform_t(t_z);

  // Left side A X, right side Y B Z C (tool -> tracker), in the order of
  // HybridResidual::operator().
  const Eigen::Matrix3d left_rotation = rotation_a_ * rotation_x;
  const Eigen::Vector3d left_translation = rotation_a_ * marker_from_tool_t + translation_a_;
  const Eigen::Matrix3d flange_from_tool_r = rotation_z * rotation_c_;
  const Eigen::Vector3d tool_offset_in_flange = rotation_z * translation_c_;
  const Eigen::Vector3d flange_from_tool_t = tool_offset_in_flange + flange_from_platform_t;
  const Eigen::Matrix3d base_from_tool_r = rotation_b_ * flange_from_tool_r;
  const Eigen::Vector3d base_from_tool_t = rotation_b_ * flange_from_tool_t + translation_b_;
  const Eigen::Matrix3d right_rotation = rotation_y * base_from_tool_r;
  const Eigen::Vector3d base_to_tool_in_tracker = rotation_y * base_from_tool_t;  // u
  const Eigen::Vector3d right_translation = base_to_tool_in_tracker + tracker_from_base_t;

  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) {
      residual[3 * row + col] = w_rot_ * (left_rotation(row, col) - right_rotation(row, col));
    }
    residual[9 + row] = w_trans_ * (left_translation(row) - right_translation(row));
  }
  if (jacobian == nullptr && curvature == nullptr) return;

  const Eigen::Matrix3d tracker_from_flange_r = rotation_y * rotation_b_;  // G
  const Eigen::Vector3d tool_offset_in_tracker = tracker_from_flange_r * tool_offset_in_flange;  // v
  if (curvature != nullptr) {
    const Eigen::Matrix3d& g = tracker_from_flange_r;
    const Eigen::Matrix3d error = left_rotation - right_rotation;  // E
    const Eigen::Vector3d e = left_translation - right_translation;
    const Eigen::Vector3d& u = base_to_tool_in_tracker;
    const Eigen::Vector3d& v = tool_offset_in_tracker;
    const Eigen::Matrix3d p = left_rotation * error.transpose();
    const Eigen::Matrix3d q = right_rotation * error.transpose();
    const Eigen::Matrix3d identity = Eigen::Matrix3d::Identity();
    const double rot2 = w_rot_ * w_rot_;
    const double trans2 = w_trans_ * w_trans_;
    const Eigen::Matrix3d q_sym = q + q.transpose();
    const Eigen::Matrix3d ev = e * v.transpose();
    TangentMatrix& s = *curvature;
    s.setZero();
    s.block<3, 3>(0, 0) = rot2 * (2.0 * rotation_a_.transpose() * (p + p.transpose()) * rotation_a_ -
                                  4.0 * p.trace() * identity);
    s.block<3, 3>(6, 6) =
        -rot2 * (2.0 * q_sym - 4.0 * q.trace() * identity) -
        2.0 * trans2 * (e * u.transpose() + u * e.transpose() - 2.0 * e.dot(u) * identity);
    s.block<3, 3>(12, 12) =
        -rot2 * (2.0 * g.transpose() * q_sym * g - 4.0 * q.trace() * identity) -
        2.0 * trans2 * (g.transpose() * (ev + ev.transpose()) * g - 2.0 * e.dot(v) * identity);
    const Eigen::Matrix3d s_yz = -4.0 * rot2 * (q - q.trace() * identity) * g -
                                 4.0 * trans2 * (ev.transpose() - e.dot(v) * identity) * g;
    s.block<3, 3>(6, 12) = s_yz;
    s.block<3, 3>(12, 6) = s_yz.transpose();
    Eigen::Matrix3d e_cross;
    e_cross << 0.0, -e(2), e(1), e(2), 0.0, -e(0), -e(1), e(0), 0.0;
    const Eigen::Matrix3d s_ytz = 2.0 * trans2 * e_cross * g;
    s.block<3, 3>(6, 15) = s_ytz;
    s.block<3, 3>(15, 6) = s_ytz.transpose();
  }
  if (jacobian == nullptr) return;

  TangentJacobian& j = *jacobian;
  j.setZero();
  const double two_w_rot = 2.0 * w_rot_;
  const double two_w_trans = 2.0 * w_trans_;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d e_k = Eigen::Vector3d::Unit(k);
    const Eigen::Vector3d a_k = rotation_a_.col(k);
    const Eigen::Vector3d g_k = tracker_from_flange_r.col(k);
    // q_x: columns 0-2.
    CrossColumn(a_k, left_rotation, two_w_rot, j, k);
    // q_y: columns 6-8.
    CrossColumn(e_k, right_rotation, -two_w_rot, j, 6 + k);
    j.block<3, 1>(9, 6 + k) = -two_w_trans * e_k.cross(base_to_tool_in_tracker);
    // q_z: columns 12-14.
    CrossColumn(g_k, right_rotation, -two_w_rot, j, 12 + k);
    j.block<3, 1>(9, 12 + k) = -two_w_trans * g_k.cross(tool_offset_in_tracker);
  }
  j.block<3, 3>(9, 3) = w_trans_ * rotation_a_;                 // t_x
  j.block<3, 3>(9, 9) = -w_trans_ * Eigen::Matrix3d::Identity();  // t_y
  j.block<3, 3>(9, 15) = -w_trans_ * tracker_from_flange_r;     // t_z
}

HYBRIDREG_FLATTEN bool HybridResidualAnalytic::Evaluate(double const* const* parameters, double* residuals,
                                      double** jacobians) const {
  if (jacobians == nullptr) {
    residual_.Evaluate(parameters[0], parameters[1], parameters[2], parameters[3],
                       parameters[4], parameters[5], residuals, nullptr);
    return true;
  }
  HybridTangentResidual::TangentJacobian tangent;
  residual_.Evaluate(parameters[0], parameters[1], parameters[2], parameters[3], parameters[4],
                     parameters[5], residuals, &tangent);
  const ceres::EigenQuaternionManifold manifold;
  for (int block = 0; block < 6; ++block) {
    if (jacobians[block] == nullptr) continue;
    const auto tangent_block = tangent.middleCols<3>(3 * block);
    if (block % 2 == 1) {  // translation: ambient = tangent
      Eigen::Map<RowMatrix123> ambient(jacobians[block]);
      ambient = tangent_block;
    } else {  // quaternion: J_tangent P^T, see the header
      RowMatrix43 plus_jacobian;
      manifold.PlusJacobian(parameters[block], plus_jacobian.data());
      Eigen::Map<Eigen::Matrix<double, 12, 4, Eigen::RowMajor>> ambient(jacobians[block]);
      ambient.noalias() = tangent_block * plus_jacobian.transpose();
    }
  }
  return true;
}

ceres::CostFunction* HybridResidualAnalytic::Create(const Pose& tracker_from_marker,
                                                    const Pose& base_from_flange,
                                                    const Pose& platform_from_tool,
                                                    double w_rot, double w_trans) {
  return new HybridResidualAnalytic(HybridTangentResidual(
      tracker_from_marker, base_from_flange, platform_from_tool, w_rot, w_trans));
}

}  // namespace hybridreg
