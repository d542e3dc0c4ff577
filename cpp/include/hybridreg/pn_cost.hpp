#pragma once
// The PN cost of one measurement (paper eqs. 7-9) as a Ceres cost functor.
// Only pn_cost.cpp instantiates the autodiff cost function: it is the slow
// translation unit to compile.

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "hybridreg/config.hpp"
#include "hybridreg/model.hpp"
#include "hybridreg/se3.hpp"

namespace hybridreg {

// The known poses of one measurement and the row weights, held by value.
struct PnMeasurement {
  PnMeasurement(const Pose& tracker_from_marker, const Pose& base_from_flange,
                const Pose& platform_from_tool, double w_rot, double w_trans)
      : tracker_from_marker(ToRigid(tracker_from_marker)),
        base_from_flange(ToRigid(base_from_flange)),
        platform_from_tool(ToRigid(platform_from_tool)),
        w_rot(w_rot),
        w_trans(w_trans) {}

  Rigid<double> tracker_from_marker;
  Rigid<double> base_from_flange;
  Rigid<double> platform_from_tool;
  double w_rot;
  double w_trans;
};

// The PN residual of one measurement, eq. (9) of model.hpp (HybridResidual12),
// with A, B, C known and X, Y, Z the unknowns. Parameter blocks: q_x, t_x, q_y,
// t_y, q_z, t_z, each quaternion in Eigen's memory order (x, y, z, w) on
// RightQuaternionManifold (see below).
class HybridResidual {
 public:
  static constexpr int kNumResiduals = kHybridResidualSize;

  explicit HybridResidual(const PnMeasurement& measurement) : measurement_(measurement) {}

  // flatten: at -O2 GCC leaves the Jet arithmetic and Eigen's small loops as
  // calls; inlining them into the functor speeds the Jacobian up.
  template <typename T>
  HYBRIDREG_FLATTEN bool operator()(const T* const q_x, const T* const t_x, const T* const q_y,
                                    const T* const t_y, const T* const q_z, const T* const t_z,
                                    T* residual) const {
    const MeasurementSides<T> sides =
        ChainMeasurement(measurement_.tracker_from_marker, measurement_.base_from_flange,
                         measurement_.platform_from_tool, RigidFromBlocks(q_x, t_x),
                         RigidFromBlocks(q_y, t_y), RigidFromBlocks(q_z, t_z));
    HybridResidual12(sides, measurement_.w_rot, measurement_.w_trans, residual);
    return true;
  }

  // An AutoDiffCostFunction over q_x, t_x, q_y, t_y, q_z, t_z (4, 3, 4, 3, 4, 3).
  static ceres::CostFunction* Create(const PnMeasurement& measurement);

 private:
  const PnMeasurement measurement_;
};

// The same residual as HybridResidual with a hand-derived Jacobian, for
// speed (docs/performance.md); tests/test_pn_jacobian.py
// checks it against the autodiff one. HybridTangentResidual is the math (no
// Ceres, also used by PN's Newton polish, the noise estimates and the
// analysis), HybridResidualAnalytic the Ceres cost function around it.
//
// Tangent space: model.hpp's, R (+) phi = R Exp(phi), so dR = R [phi]x =
// [R phi]x R to first order. With L = R_A R_X, Rr = R_Y R_B R_Z R_C,
// G = R_Y R_B, H = G R_Z, u = R_Y (R_B (R_Z t_C + t_Z) + t_B), v = H t_C and
// l_k, y_k, h_k the k-th columns of L, R_Y, H:
//   d r_rot / d phi_x,k =  w_rot vec([l_k]x L)     d r_t / d rho_x = w_trans R_A
//   d r_rot / d phi_y,k = -w_rot vec([y_k]x Rr)    d r_t / d phi_y,k = -w_trans y_k x u
//   d r_rot / d phi_z,k = -w_rot vec([h_k]x Rr)    d r_t / d phi_z,k = -w_trans h_k x v
//   d r_t / d rho_y = -w_trans I                   d r_t / d rho_z = -w_trans G
//
// Second order (for PN's Newton polish): Exp(phi) = I + [phi]x + [phi]x^2 / 2
// + ... and [a]x [b]x = b a^T - (a.b) I give the curvature term
// S = sum_m r_m d^2 r_m / (d_j d_k) of the Hessian J^T J + S in closed form.
// With E = L - Rr, e = the unweighted translation misfit, P = L E^T,
// Q = Rr E^T (blocks not listed are zero; S is symmetric):
//   S_xx    =  w_rot^2 (L^T (P + P^T) L / 2 - tr(P) I)
//   S_yy    = -w_rot^2 (R_Y^T (Q + Q^T) R_Y / 2 - tr(Q) I)
//             - w_trans^2 (R_Y^T (e u^T + u e^T) R_Y / 2 - (e.u) I)
//   S_zz    = -w_rot^2 (H^T (Q + Q^T) H / 2 - tr(Q) I)
//             - w_trans^2 (H^T (e v^T + v e^T) H / 2 - (e.v) I)
//   S_yz    = -w_rot^2 R_Y^T (Q - tr(Q) I) H - w_trans^2 R_Y^T (v e^T - (e.v) I) H
//   S_y,rz  =  w_trans^2 R_Y^T [e]x G
class HybridTangentResidual {
 public:
  // Row-major so that each 12 x 3 column block is contiguous, as Ceres wants.
  using TangentJacobian = Eigen::Matrix<double, 12, 18, Eigen::RowMajor>;
  using TangentMatrix = Eigen::Matrix<double, 18, 18>;

  explicit HybridTangentResidual(const PnMeasurement& measurement) : measurement_(measurement) {}

  // The residual (12) and, when jacobian is not null, its Jacobian in the
  // tangent space: columns phi_x, rho_x, phi_y, rho_y, phi_z, rho_z (3 each);
  // when curvature is not null, the curvature term S above (overwritten).
  // Quaternions in Eigen's order (x, y, z, w).
  void Evaluate(const double* q_x, const double* t_x, const double* q_y, const double* t_y,
                const double* q_z, const double* t_z, double* residual, TangentJacobian* jacobian,
                TangentMatrix* curvature = nullptr) const;

 private:
  const PnMeasurement measurement_;
};

// Ceres multiplies the 12 x 4 Jacobian of each quaternion block by the
// manifold's 4 x 3 PlusJacobian P. Evaluate() therefore hands Ceres
// J_tangent P^+, with P^+ = RightQuaternionManifold's MinusJacobian (a left
// inverse of P): J_tangent P^+ P = J_tangent is exactly what the solver uses.
// (It drops the radial component d/d|q|, along which Ceres never moves; the
// autodiff Jacobian has one.)
class HybridResidualAnalytic final : public ceres::SizedCostFunction<12, 4, 3, 4, 3, 4, 3> {
 public:
  explicit HybridResidualAnalytic(const HybridTangentResidual& residual) : residual_(residual) {}

  // parameters: q_x, t_x, q_y, t_y, q_z, t_z.
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  static ceres::CostFunction* Create(const PnMeasurement& measurement);

 private:
  const HybridTangentResidual residual_;
};

}  // namespace hybridreg
