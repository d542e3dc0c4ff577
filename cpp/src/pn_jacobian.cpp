// The PN cost with its hand-derived Jacobian (the math is above
// HybridTangentResidual in pn_cost.hpp).

#include <Eigen/Geometry>

#include "hybridreg/config.hpp"
#include "hybridreg/model.hpp"
#include "hybridreg/pn_cost.hpp"

namespace hybridreg {
namespace {

using RowMatrix34 = Eigen::Matrix<double, 3, 4, Eigen::RowMajor>;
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
HYBRIDREG_FLATTEN void HybridTangentResidual::Evaluate(const double* q_x, const double* t_x,
                                                       const double* q_y, const double* t_y,
                                                       const double* q_z, const double* t_z,
                                                       double* residual, TangentJacobian* jacobian,
                                                       TangentMatrix* curvature) const {
  const Rigid<double> marker_from_tool = RigidFromBlocks(q_x, t_x);
  const Rigid<double> tracker_from_base = RigidFromBlocks(q_y, t_y);
  const Rigid<double> flange_from_platform = RigidFromBlocks(q_z, t_z);
  const MeasurementSides<double> sides = ChainMeasurement(
      measurement_.tracker_from_marker, measurement_.base_from_flange,
      measurement_.platform_from_tool, marker_from_tool, tracker_from_base, flange_from_platform);
  const double w_rot = measurement_.w_rot;
  const double w_trans = measurement_.w_trans;
  HybridResidual12(sides, w_rot, w_trans, residual);
  if (jacobian == nullptr && curvature == nullptr) return;

  const Eigen::Matrix3d& r_y = tracker_from_base.rotation;
  const Eigen::Matrix3d& left_rotation = sides.lhs_rotation;                                   // L
  const Eigen::Matrix3d& right_rotation = sides.rhs_rotation;                                  // Rr
  const Eigen::Matrix3d tracker_from_flange_r = r_y * measurement_.base_from_flange.rotation;  // G
  const Eigen::Matrix3d tracker_from_platform_r =
      tracker_from_flange_r * flange_from_platform.rotation;  // H
  const Eigen::Vector3d u = sides.rhs_translation - tracker_from_base.translation;
  const Eigen::Vector3d v = tracker_from_platform_r * measurement_.platform_from_tool.translation;
  if (curvature != nullptr) {
    const Eigen::Matrix3d& g = tracker_from_flange_r;
    const Eigen::Matrix3d& h = tracker_from_platform_r;
    const Eigen::Matrix3d error = left_rotation - right_rotation;  // E
    const Eigen::Vector3d e = sides.lhs_translation - sides.rhs_translation;
    const Eigen::Matrix3d p = left_rotation * error.transpose();
    const Eigen::Matrix3d q = right_rotation * error.transpose();
    const Eigen::Matrix3d identity = Eigen::Matrix3d::Identity();
    const double rot2 = w_rot * w_rot;
    const double trans2 = w_trans * w_trans;
    const Eigen::Matrix3d q_sym = q + q.transpose();
    const Eigen::Matrix3d eu = e * u.transpose();
    const Eigen::Matrix3d ev = e * v.transpose();
    TangentMatrix& s = *curvature;
    s.setZero();
    s.block<3, 3>(0, 0) =
        rot2 * (0.5 * left_rotation.transpose() * (p + p.transpose()) * left_rotation -
                p.trace() * identity);
    s.block<3, 3>(6, 6) =
        -rot2 * (0.5 * r_y.transpose() * q_sym * r_y - q.trace() * identity) -
        trans2 * (0.5 * r_y.transpose() * (eu + eu.transpose()) * r_y - e.dot(u) * identity);
    s.block<3, 3>(12, 12) =
        -rot2 * (0.5 * h.transpose() * q_sym * h - q.trace() * identity) -
        trans2 * (0.5 * h.transpose() * (ev + ev.transpose()) * h - e.dot(v) * identity);
    const Eigen::Matrix3d s_yz =
        -rot2 * r_y.transpose() * (q - q.trace() * identity) * h -
        trans2 * r_y.transpose() * (ev.transpose() - e.dot(v) * identity) * h;
    s.block<3, 3>(6, 12) = s_yz;
    s.block<3, 3>(12, 6) = s_yz.transpose();
    const Eigen::Matrix3d s_yrz = trans2 * r_y.transpose() * Skew(e) * g;
    s.block<3, 3>(6, 15) = s_yrz;
    s.block<3, 3>(15, 6) = s_yrz.transpose();
  }
  if (jacobian == nullptr) return;

  TangentJacobian& j = *jacobian;
  j.setZero();
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d l_k = left_rotation.col(k);
    const Eigen::Vector3d y_k = r_y.col(k);
    const Eigen::Vector3d h_k = tracker_from_platform_r.col(k);
    CrossColumn(l_k, left_rotation, w_rot, j, k);        // phi_x: columns 0-2
    CrossColumn(y_k, right_rotation, -w_rot, j, 6 + k);  // phi_y: columns 6-8
    j.block<3, 1>(9, 6 + k) = -w_trans * y_k.cross(u);
    CrossColumn(h_k, right_rotation, -w_rot, j, 12 + k);  // phi_z: columns 12-14
    j.block<3, 1>(9, 12 + k) = -w_trans * h_k.cross(v);
  }
  j.block<3, 3>(9, 3) = w_trans * measurement_.tracker_from_marker.rotation;  // rho_x
  j.block<3, 3>(9, 9) = -w_trans * Eigen::Matrix3d::Identity();               // rho_y
  j.block<3, 3>(9, 15) = -w_trans * tracker_from_flange_r;                    // rho_z
}

HYBRIDREG_FLATTEN bool HybridResidualAnalytic::Evaluate(double const* const* parameters,
                                                        double* residuals,
                                                        double** jacobians) const {
  if (jacobians == nullptr) {
    residual_.Evaluate(parameters[0], parameters[1], parameters[2], parameters[3], parameters[4],
                       parameters[5], residuals, nullptr);
    return true;
  }
  HybridTangentResidual::TangentJacobian tangent;
  residual_.Evaluate(parameters[0], parameters[1], parameters[2], parameters[3], parameters[4],
                     parameters[5], residuals, &tangent);
  const RightQuaternionManifold manifold;
  for (int block = 0; block < 6; ++block) {
    if (jacobians[block] == nullptr) continue;
    const auto tangent_block = tangent.middleCols<3>(3 * block);
    if (block % 2 == 1) {  // translation: ambient = tangent
      Eigen::Map<RowMatrix123> ambient(jacobians[block]);
      ambient = tangent_block;
    } else {  // quaternion: J_tangent P^+, see the header
      RowMatrix34 lift;
      manifold.MinusJacobian(parameters[block], lift.data());
      Eigen::Map<Eigen::Matrix<double, 12, 4, Eigen::RowMajor>> ambient(jacobians[block]);
      ambient.noalias() = tangent_block * lift;
    }
  }
  return true;
}

ceres::CostFunction* HybridResidualAnalytic::Create(const PnMeasurement& measurement) {
  return new HybridResidualAnalytic(HybridTangentResidual(measurement));
}

}  // namespace hybridreg
