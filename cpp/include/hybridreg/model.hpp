#pragma once
// The measurement model of A_i X = Y B_i Z C_i (paper eqs. 7-10), written once.
//
// Frames: A = tracker_from_marker, X = marker_from_tool, Y = tracker_from_base,
// B = base_from_flange, Z = flange_from_platform, C = platform_from_tool. Both
// sides of a measurement map the tool frame to the tracker frame:
//
//   lhs = A X          (through the marker)
//   rhs = Y B Z C      (through the robot)
//
// Every factor is a Rigid<S> whose scalar S is double for a known pose or a
// ceres::Jet for an unknown one, independently per factor: the PN cost has
// X, Y, Z unknown; a cost with one pose per lock group (C0 for the 'C'
// groups, B0 for 'B', A0 for 'A') passes that pose as a Jet in place of the
// locked reading. The chain multiplies in an order that pairs each constant
// factor with an unknown one, so a double factor never costs Jet arithmetic.
//
// Residuals of one measurement built on the chain:
//   HybridResidual12: the paper's eq. (9), 12 entries,
//     r[0..8]  = w_rot   vec(R_lhs - R_rhs)            (row-major)
//     r[9..11] = w_trans (t_lhs - t_rhs)
//     With w_rot = w_trans = 1 the sum of |r|^2 is eq. (10).
//   MinimalResidual6: [log(R_rhs^T R_lhs), t_lhs - t_rhs], a rotation vector
//     in the tool frame (radians) and a translation in the tracker frame;
//     whiten it by multiplying with a 6 x 6 square-root information matrix.

#include <ceres/jet.h>
#include <ceres/manifold.h>
#include <ceres/rotation.h>

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "hybridreg/se3.hpp"

namespace hybridreg {

template <typename S>
struct Rigid {
  Eigen::Matrix<S, 3, 3> rotation;
  Eigen::Matrix<S, 3, 1> translation;
};

// [v]x, the cross-product matrix: [v]x a = v x a.
inline Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v(2), v(1), v(2), 0.0, -v(0), -v(1), v(0), 0.0;
  return m;
}

// vee(m - m^T): 2 sin(theta) k for the rotation by theta about the unit k.
inline Eigen::Vector3d SkewPart(const Eigen::Matrix3d& m) {
  return {m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1)};
}

// atan2(sine, cosine) for sine >= 0, an angle in [0, pi], as atan of the
// ratio (1 ulp from the quotient; glibc's atan2 took 2.5x as long as atan).
inline double AngleOf(double sine, double cosine) {
  constexpr double kHalfPi = 1.57079632679489661923;
  if (cosine > 0.0) return std::atan(sine / cosine);
  if (sine == 0.0 && cosine == 0.0) return 0.0;  // as atan2(0, 0)
  return kHalfPi - std::atan(cosine / sine);
}

// The angle of a rotation in [0, pi], radians: from its sine and cosine it
// keeps full precision near 0 and pi, where acos((trace - 1) / 2) loses half
// the digits.
inline double GeodesicAngle(const Eigen::Matrix3d& rotation) {
  return AngleOf(SkewPart(rotation).norm() / 2.0, (rotation.trace() - 1.0) / 2.0);
}

// The angle (as GeodesicAngle) and the unit axis of a rotation: beyond pi / 2
// the axis comes from the symmetric part, where the skew part loses it; x
// below 1e-12 rad.
double AngleAxisOf(const Eigen::Matrix3d& rotation, Eigen::Vector3d* axis);

// Exp(v): the rotation by |v| about v / |v|.
inline Eigen::Matrix3d Exp(const Eigen::Vector3d& v) {
  const double angle = v.norm();
  if (angle == 0.0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, v / angle).toRotationMatrix();
}

// J_r(v): Exp(v + dv) = Exp(v) Exp(J_r(v) dv) to first order.
inline Eigen::Matrix3d RightJacobian(const Eigen::Vector3d& v) {
  const double theta = v.norm();
  const Eigen::Matrix3d K = Skew(v);
  if (theta < 1e-8) return Eigen::Matrix3d::Identity() - 0.5 * K;
  return Eigen::Matrix3d::Identity() - (1.0 - std::cos(theta)) / (theta * theta) * K +
         (theta - std::sin(theta)) / (theta * theta * theta) * K * K;
}

// J_r(v)^-1: log(Exp(v) Exp(d)) = v + J_r(v)^-1 d to first order.
inline Eigen::Matrix3d InverseRightJacobian(const Eigen::Vector3d& v) {
  const double theta = v.norm();
  const Eigen::Matrix3d K = Skew(v);
  const double c = theta < 1e-6 ? 1.0 / 12.0
                                : 1.0 / (theta * theta) -
                                      (1.0 + std::cos(theta)) / (2.0 * theta * std::sin(theta));
  return Eigen::Matrix3d::Identity() + 0.5 * K + c * K * K;
}

inline Rigid<double> ToRigid(const Pose& pose) {
  return {pose.topLeftCorner<3, 3>(), pose.topRightCorner<3, 1>()};
}

// A pose from a quaternion in Eigen's memory order (x, y, z, w), as Ceres'
// parameter blocks hold it, and a translation.
template <typename S>
Rigid<S> RigidFromBlocks(const S* quaternion_xyzw, const S* translation) {
  return {Eigen::Map<const Eigen::Quaternion<S>>(quaternion_xyzw).toRotationMatrix(),
          Eigen::Map<const Eigen::Matrix<S, 3, 1>>(translation)};
}

// A factor known to be the identity: the A X = Y B sub-problem is the chain
// with Z = C = I, and Compose skips the products with it.
struct IdentityFactor {};

// The scalar of a factor, and of a product of factors: a Jet as soon as one
// factor is.
template <typename F>
struct FactorScalar;
template <typename S>
struct FactorScalar<Rigid<S>> {
  using Type = S;
};
template <>
struct FactorScalar<IdentityFactor> {
  using Type = double;
};
template <typename F, typename... Rest>
struct PromoteScalar {
  using Type =
      typename Eigen::ScalarBinaryOpTraits<typename FactorScalar<F>::Type,
                                           typename PromoteScalar<Rest...>::Type>::ReturnType;
};
template <typename F>
struct PromoteScalar<F> {
  using Type = typename FactorScalar<F>::Type;
};
template <typename... F>
using Promoted = typename PromoteScalar<F...>::Type;

// first_from_second * second_from_third.
template <typename SA, typename SB>
Rigid<Promoted<Rigid<SA>, Rigid<SB>>> Compose(const Rigid<SA>& a, const Rigid<SB>& b) {
  return {a.rotation * b.rotation, a.rotation * b.translation + a.translation};
}
template <typename S>
const Rigid<S>& Compose(const Rigid<S>& a, IdentityFactor) {
  return a;
}
template <typename S>
const Rigid<S>& Compose(IdentityFactor, const Rigid<S>& b) {
  return b;
}
inline IdentityFactor Compose(IdentityFactor, IdentityFactor) { return {}; }

// Both sides of one measurement, tool -> tracker.
template <typename S>
struct MeasurementSides {
  Eigen::Matrix<S, 3, 3> lhs_rotation;     // R_A R_X
  Eigen::Matrix<S, 3, 1> lhs_translation;  // R_A t_X + t_A
  Eigen::Matrix<S, 3, 3> rhs_rotation;     // R_Y R_B R_Z R_C
  Eigen::Matrix<S, 3, 1> rhs_translation;  // R_Y (R_B (R_Z t_C + t_Z) + t_B) + t_Y
};

// Each factor is a Rigid<S> or an IdentityFactor. Both sides must come out
// with the same scalar (an unknown on each side, or none).
template <typename FA, typename FB, typename FC, typename FX, typename FY, typename FZ>
MeasurementSides<Promoted<FA, FB, FC, FX, FY, FZ>> ChainMeasurement(
    const FA& tracker_from_marker, const FB& base_from_flange, const FC& platform_from_tool,
    const FX& marker_from_tool, const FY& tracker_from_base, const FZ& flange_from_platform) {
  const auto lhs = Compose(tracker_from_marker, marker_from_tool);
  // From the tool end: flange_from_tool, base_from_tool, tracker_from_tool.
  const auto rhs =
      Compose(tracker_from_base,
              Compose(base_from_flange, Compose(flange_from_platform, platform_from_tool)));
  return {lhs.rotation, lhs.translation, rhs.rotation, rhs.translation};
}

// The same for six known 4x4 poses.
inline MeasurementSides<double> ChainMeasurement(const Pose& A, const Pose& B, const Pose& C,
                                                 const Pose& X, const Pose& Y, const Pose& Z) {
  return ChainMeasurement(ToRigid(A), ToRigid(B), ToRigid(C), ToRigid(X), ToRigid(Y), ToRigid(Z));
}

inline constexpr int kHybridResidualSize = 12;
inline constexpr int kMinimalResidualSize = 6;

// eq. (9), see the top of this file; residual has 12 entries.
template <typename S>
void HybridResidual12(const MeasurementSides<S>& sides, double w_rot, double w_trans, S* residual) {
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) {
      residual[3 * row + col] =
          w_rot * (sides.lhs_rotation(row, col) - sides.rhs_rotation(row, col));
    }
    residual[9 + row] = w_trans * (sides.lhs_translation(row) - sides.rhs_translation(row));
  }
}

// [log(R_rhs^T R_lhs), t_lhs - t_rhs]; residual has 6 entries.
template <typename S>
void MinimalResidual6(const MeasurementSides<S>& sides, S* residual) {
  const Eigen::Matrix<S, 3, 3> difference = sides.rhs_rotation.transpose() * sides.lhs_rotation;
  // Column-major, as ceres::RotationMatrixToAngleAxis reads a plain pointer.
  ceres::RotationMatrixToAngleAxis(difference.data(), residual);
  for (int k = 0; k < 3; ++k) {
    residual[3 + k] = sides.lhs_translation(k) - sides.rhs_translation(k);
  }
}

// Unweighted squared norms of the rotation (9 entries) and translation (3)
// parts of eq. (9).
struct SquaredParts {
  double rotation = 0.0;
  double translation = 0.0;
};
inline SquaredParts SquaredResidualParts(const MeasurementSides<double>& sides) {
  return {(sides.lhs_rotation - sides.rhs_rotation).squaredNorm(),
          (sides.lhs_translation - sides.rhs_translation).squaredNorm()};
}

// Tangent space, one convention for the whole project (README "Tangent
// space"): a pose moves by T (+) (phi, rho) = (R Exp(phi), t + rho), phi a
// rotation vector in the transform's source frame, right-multiplied. This is
// that Plus for a quaternion parameter block in Eigen's order (x, y, z, w):
// q (+) phi = q * [sin(|phi|/2) phi/|phi|, cos(|phi|/2)]. Ceres'
// EigenQuaternionManifold perturbs on the left by half a rotation vector,
// delta = R phi / 2; every Ceres problem here uses this manifold instead, so
// no conversion is needed anywhere.
class RightQuaternionManifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 4; }
  int TangentSize() const override { return 3; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  // 4 x 3, row-major: 0.5 [w I + [v]x; -v^T] for q = (v, w).
  bool PlusJacobian(const double* x, double* jacobian) const override;
  // The rotation vector of conj(x) * y (the shorter way round).
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  // 3 x 4, row-major: 4 PlusJacobian^T, its left inverse at a unit quaternion.
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

}  // namespace hybridreg
