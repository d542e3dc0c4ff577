// RightQuaternionManifold; the model itself is templated in model.hpp.

#include "hybridreg/model.hpp"

#include <cmath>

namespace hybridreg {
namespace {

using RowMatrix43 = Eigen::Matrix<double, 4, 3, Eigen::RowMajor>;
using RowMatrix34 = Eigen::Matrix<double, 3, 4, Eigen::RowMajor>;

RowMatrix43 RightPlusJacobian(const double* x) {
  const double v0 = x[0], v1 = x[1], v2 = x[2], w = x[3];
  RowMatrix43 jacobian;
  jacobian << w, -v2, v1,  //
      v2, w, -v0,          //
      -v1, v0, w,          //
      -v0, -v1, -v2;
  return 0.5 * jacobian;
}

}  // namespace

bool RightQuaternionManifold::Plus(const double* x, const double* delta,
                                   double* x_plus_delta) const {
  const Eigen::Map<const Eigen::Vector3d> phi(delta);
  const double angle = phi.norm();
  Eigen::Quaterniond step;
  if (angle > 0.0) {
    step.vec() = std::sin(0.5 * angle) / angle * phi;
    step.w() = std::cos(0.5 * angle);
  } else {
    step = Eigen::Quaterniond::Identity();
  }
  Eigen::Map<Eigen::Quaterniond> out(x_plus_delta);
  out = Eigen::Map<const Eigen::Quaterniond>(x) * step;
  return true;
}

bool RightQuaternionManifold::PlusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<RowMatrix43> out(jacobian);
  out = RightPlusJacobian(x);
  return true;
}

bool RightQuaternionManifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  Eigen::Quaterniond difference =
      Eigen::Map<const Eigen::Quaterniond>(x).conjugate() * Eigen::Map<const Eigen::Quaterniond>(y);
  if (difference.w() < 0.0) difference.coeffs() = -difference.coeffs();
  const double sine = difference.vec().norm();
  Eigen::Map<Eigen::Vector3d> phi(y_minus_x);
  // 2 atan2(sin, cos) / sin -> 2 as the angle goes to 0.
  const double factor = sine > 0.0 ? 2.0 * AngleOf(sine, difference.w()) / sine : 2.0;
  phi = factor * difference.vec();
  return true;
}

bool RightQuaternionManifold::MinusJacobian(const double* x, double* jacobian) const {
  Eigen::Map<RowMatrix34> out(jacobian);
  out = 4.0 * RightPlusJacobian(x).transpose();
  return true;
}

double AngleAxisOf(const Eigen::Matrix3d& rotation, Eigen::Vector3d* axis) {
  constexpr double kSmallAngle = 1e-12;
  const Eigen::Vector3d skew = SkewPart(rotation);  // 2 sin(theta) k
  const double cos = (rotation.trace() - 1.0) / 2.0;
  const double sin_norm = skew.norm();
  const double angle = AngleOf(sin_norm / 2.0, cos);
  *axis = sin_norm > 1e-300 ? Eigen::Vector3d(skew / sin_norm) : Eigen::Vector3d::UnitX();
  if (angle > M_PI / 2.0) {
    // (R + R^T) / 2 = cos I + (1 - cos) k k^T: k from the column with the
    // largest diagonal, signed like the skew part.
    const Eigen::Matrix3d kk =
        ((rotation + rotation.transpose()) / 2.0 - cos * Eigen::Matrix3d::Identity()) / (1.0 - cos);
    Eigen::Index column = 0;
    kk.diagonal().maxCoeff(&column);
    const Eigen::Vector3d k = kk.col(column).normalized();
    *axis = k.dot(skew) < 0.0 ? Eigen::Vector3d(-k) : k;
  }
  if (angle < kSmallAngle) *axis = Eigen::Vector3d::UnitX();
  return angle;
}

}  // namespace hybridreg
