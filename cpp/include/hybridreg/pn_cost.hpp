#pragma once
// The PN cost of one measurement (paper eqs. 7-9) as a Ceres cost functor.
// Only pn_cost.cpp instantiates the autodiff cost function: it is the slow
// translation unit to compile.

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "hybridreg/config.hpp"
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
  HYBRIDREG_FLATTEN bool operator()(const T* const q_x, const T* const t_x, const T* const q_y,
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

// The same residual as HybridResidual with a hand-derived Jacobian, for
// speed; tests/test_pn_jacobian.py checks it against the autodiff one.
// HybridTangentResidual is the math (no Ceres, also used by PN's
// Gauss-Newton polish and variance estimation), HybridResidualAnalytic the
// Ceres cost function around it.
//
// Tangent space. ceres::EigenQuaternionManifold moves a quaternion by
// q' = [cos|d|, sin|d| d / |d|] (x) q, a rotation by 2|d| about d applied on
// the left, so R' = (I + 2 [d]x) R to first order. With [R a]x = R [a]x R^T
// the 9 rotation and 3 translation derivatives along d_k are cross products
// with quantities the residual needs anyway:
//
//   L = R_A R_X, Rr = R_Y R_B R_Z R_C, G = R_Y R_B,
//   u = R_Y (R_B (R_Z t_C + t_Z) + t_B), v = G R_Z t_C, a_k, g_k, e_k the
//   k-th columns of R_A, G, I:
//   d r_rot / d dx_k =  2 w_rot vec([a_k]x L)      d r_t / d t_x  =  w_trans R_A
//   d r_rot / d dy_k = -2 w_rot vec([e_k]x Rr)     d r_t / d dy_k = -2 w_trans e_k x u
//   d r_rot / d dz_k = -2 w_rot vec([g_k]x Rr)     d r_t / d dz_k = -2 w_trans g_k x v
//   d r_t / d t_y = -w_trans I                    d r_t / d t_z  = -w_trans G
//
// Second order (for PN's Newton polish): Exp(2d) = I + 2[d]x + 2[d]x^2 + ...
// and [a]x [b]x = b a^T - (a.b) I give the curvature term
// S = sum_m r_m d^2 r_m / (d_j d_k) of the Hessian J^T J + S in closed form.
// With E = L - Rr, e = the unweighted translation misfit, P = L E^T,
// Q = Rr E^T (blocks not listed are zero; S is symmetric):
//   S_xx   =  w_rot^2 (2 R_A^T (P + P^T) R_A - 4 tr(P) I)
//   S_yy   = -w_rot^2 (2 (Q + Q^T) - 4 tr(Q) I) - 2 w_trans^2 (e u^T + u e^T - 2 (e.u) I)
//   S_zz   = -w_rot^2 (2 G^T (Q + Q^T) G - 4 tr(Q) I)
//            - 2 w_trans^2 (G^T (e v^T + v e^T) G - 2 (e.v) I)
//   S_yz   = -4 w_rot^2 (Q - tr(Q) I) G - 4 w_trans^2 (v e^T - (e.v) I) G
//   S_y,tz =  2 w_trans^2 [e]x G
class HybridTangentResidual {
 public:
  // Row-major so that each 12 x 3 column block is contiguous, as Ceres wants.
  using TangentJacobian = Eigen::Matrix<double, 12, 18, Eigen::RowMajor>;

  HybridTangentResidual(const Pose& tracker_from_marker, const Pose& base_from_flange,
                        const Pose& platform_from_tool, double w_rot, double w_trans)
      : rotation_a_(tracker_from_marker.topLeftCorner<3, 3>()),
        translation_a_(tracker_from_marker.topRightCorner<3, 1>()),
        rotation_b_(base_from_flange.topLeftCorner<3, 3>()),
        translation_b_(base_from_flange.topRightCorner<3, 1>()),
        rotation_c_(platform_from_tool.topLeftCorner<3, 3>()),
        translation_c_(platform_from_tool.topRightCorner<3, 1>()),
        w_rot_(w_rot),
        w_trans_(w_trans) {}

  using TangentMatrix = Eigen::Matrix<double, 18, 18>;

  // The residual (12) and, when jacobian is not null, its Jacobian in the
  // tangent space: columns dx, t_x, dy, t_y, dz, t_z (3 each); when
  // curvature is not null, the curvature term S above (overwritten).
  // Quaternions in Eigen's order (x, y, z, w).
  void Evaluate(const double* q_x, const double* t_x, const double* q_y, const double* t_y,
                const double* q_z, const double* t_z, double* residual,
                TangentJacobian* jacobian, TangentMatrix* curvature = nullptr) const;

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

// Ceres multiplies the 12 x 4 Jacobian of each quaternion block by the
// manifold's 4 x 3 PlusJacobian P (orthonormal columns, P^T P = I at a unit
// quaternion). Evaluate() therefore hands Ceres J_tangent P^T, the tangent
// Jacobian mapped back to the ambient space: J_tangent P^T P = J_tangent is
// exactly what the solver uses. (It drops the radial component d/d|q|, along
// which Ceres never moves; the autodiff Jacobian has one.)
class HybridResidualAnalytic final : public ceres::SizedCostFunction<12, 4, 3, 4, 3, 4, 3> {
 public:
  explicit HybridResidualAnalytic(const HybridTangentResidual& residual) : residual_(residual) {}

  // parameters: q_x, t_x, q_y, t_y, q_z, t_z.
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  static ceres::CostFunction* Create(const Pose& tracker_from_marker,
                                     const Pose& base_from_flange,
                                     const Pose& platform_from_tool, double w_rot,
                                     double w_trans);

 private:
  const HybridTangentResidual residual_;
};

}  // namespace hybridreg
