#include "hybridreg/convert.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "hybridreg/model.hpp"

namespace hybridreg {
namespace {

constexpr double kDegPerRad = 180.0 / M_PI;

}  // namespace

QuaternionRows MatrixToQuaternion(const RotationStack& rotations) {
  QuaternionRows out(static_cast<Eigen::Index>(rotations.size()), 4);
  for (std::size_t i = 0; i < rotations.size(); ++i) {
    const Eigen::Matrix3d& m = rotations[i];
    const double trace = m.trace();
    Eigen::Vector4d q;
    if (trace > 0.0) {
      const double s = 2.0 * std::sqrt(1.0 + trace);
      q << 0.25 * s, (m(2, 1) - m(1, 2)) / s, (m(0, 2) - m(2, 0)) / s, (m(1, 0) - m(0, 1)) / s;
    } else if (m(0, 0) > m(1, 1) && m(0, 0) > m(2, 2)) {
      const double s = 2.0 * std::sqrt(1.0 + m(0, 0) - m(1, 1) - m(2, 2));
      q << (m(2, 1) - m(1, 2)) / s, 0.25 * s, (m(0, 1) + m(1, 0)) / s, (m(0, 2) + m(2, 0)) / s;
    } else if (m(1, 1) > m(2, 2)) {
      const double s = 2.0 * std::sqrt(1.0 + m(1, 1) - m(0, 0) - m(2, 2));
      q << (m(0, 2) - m(2, 0)) / s, (m(0, 1) + m(1, 0)) / s, 0.25 * s, (m(1, 2) + m(2, 1)) / s;
    } else {
      const double s = 2.0 * std::sqrt(1.0 + m(2, 2) - m(0, 0) - m(1, 1));
      q << (m(1, 0) - m(0, 1)) / s, (m(0, 2) + m(2, 0)) / s, (m(1, 2) + m(2, 1)) / s, 0.25 * s;
    }
    q.normalize();
    if (q(0) < 0.0) q = -q;
    out.row(static_cast<Eigen::Index>(i)) = q.transpose();
  }
  return out;
}

RotationStack QuaternionToMatrix(const QuaternionRows& quaternions) {
  RotationStack out(static_cast<std::size_t>(quaternions.rows()));
  for (Eigen::Index i = 0; i < quaternions.rows(); ++i) {
    const double w = quaternions(i, 0), x = quaternions(i, 1), y = quaternions(i, 2),
                 z = quaternions(i, 3);
    out[static_cast<std::size_t>(i)] << 1 - 2 * (y * y + z * z), 2 * (x * y - w * z),
        2 * (x * z + w * y), 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y);
  }
  return out;
}

RotationStack RotationVectorToMatrix(const VectorRows& vectors) {
  RotationStack out(static_cast<std::size_t>(vectors.rows()));
  for (Eigen::Index i = 0; i < vectors.rows(); ++i) {
    out[static_cast<std::size_t>(i)] = Exp(vectors.row(i).transpose());
  }
  return out;
}

void MatrixToAngleAxis(const RotationStack& rotations, Eigen::VectorXd* angles, VectorRows* axes) {
  const auto n = static_cast<Eigen::Index>(rotations.size());
  angles->resize(n);
  axes->resize(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::Vector3d axis;
    const double angle = AngleAxisOf(rotations[static_cast<std::size_t>(i)], &axis);
    (*angles)(i) = angle;
    axes->row(i) = axis.transpose();
  }
}

Eigen::VectorXd RotationAnglesDeg(const RotationStack& a, const RotationStack& b) {
  if (a.size() != b.size() && a.size() != 1 && b.size() != 1) {
    throw std::invalid_argument("rotation stacks of " + std::to_string(a.size()) + " and " +
                                std::to_string(b.size()) + " cannot be paired");
  }
  const std::size_t n = std::max(a.size(), b.size());
  Eigen::VectorXd out(static_cast<Eigen::Index>(n));
  for (std::size_t k = 0; k < n; ++k) {
    out(static_cast<Eigen::Index>(k)) =
        kDegPerRad * RotationAngle(a[a.size() == 1 ? 0 : k], b[b.size() == 1 ? 0 : k]);
  }
  return out;
}

// Both are odd and monotone (clipped at +-2 sqrt 2 and +-180 deg), so a plot's
// degree axis, whose range includes margins below 0, maps exactly.
Eigen::ArrayXd FrobeniusToDeg(const Eigen::ArrayXd& frobenius) {
  return kDegPerRad * 2.0 * (frobenius / (2.0 * std::sqrt(2.0))).max(-1.0).min(1.0).asin();
}

Eigen::ArrayXd DegToFrobenius(const Eigen::ArrayXd& degrees) {
  return 2.0 * std::sqrt(2.0) * (degrees.max(-180.0).min(180.0) / kDegPerRad / 2.0).sin();
}

}  // namespace hybridreg
