#include "hybridreg/se3.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <cmath>

namespace hybridreg {

Pose MakePose(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation) {
  Pose pose = Pose::Identity();
  pose.topLeftCorner<3, 3>() = rotation;
  pose.topRightCorner<3, 1>() = translation;
  return pose;
}

Pose Invert(const Pose& pose) {
  // The closed form keeps the inverse exactly rigid, which a general 4x4
  // inverse would not.
  const Eigen::Matrix3d rotation_t = pose.topLeftCorner<3, 3>().transpose();
  return MakePose(rotation_t, -rotation_t * pose.topRightCorner<3, 1>());
}

Eigen::Matrix3d ProjectToRotation(const Eigen::Matrix3d& m) { return ProjectToRotation(m, nullptr); }

Eigen::Matrix3d ProjectToRotation(const Eigen::Matrix3d& m, Eigen::Vector3d* singular_values) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& u = svd.matrixU();
  const Eigen::Matrix3d& v = svd.matrixV();
  if (singular_values != nullptr) *singular_values = svd.singularValues();
  // Flipping the weakest singular direction turns a reflection into the
  // nearest proper rotation.
  const double det = (u * v.transpose()).determinant();
  const Eigen::Vector3d d(1.0, 1.0, det < 0.0 ? -1.0 : 1.0);
  return u * d.asDiagonal() * v.transpose();
}

double RotationAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  // The half-angle form via atan2 keeps full precision near 0 and pi, where
  // acos((trace - 1) / 2) loses half the digits.
  const Eigen::Quaterniond q(Eigen::Matrix3d(a.transpose() * b));
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w()));
}

Pose ChordalMean(const Poses& poses) {
  Eigen::Matrix3d rotation_sum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d translation_sum = Eigen::Vector3d::Zero();
  for (const Pose& pose : poses) {
    rotation_sum += pose.topLeftCorner<3, 3>();
    translation_sum += pose.topRightCorner<3, 1>();
  }
  const double count = static_cast<double>(poses.size());
  return MakePose(ProjectToRotation(rotation_sum / count), translation_sum / count);
}

double LengthScale(std::initializer_list<const Poses*> streams) {
  double sum_sq = 0.0;
  std::size_t count = 0;
  for (const Poses* stream : streams) {
    for (const Pose& pose : *stream) sum_sq += pose.topRightCorner<3, 1>().squaredNorm();
    count += stream->size();
  }
  if (count == 0) return 1.0;
  const double scale = std::sqrt(sum_sq / static_cast<double>(count));
  return scale > 0.0 ? scale : 1.0;
}

}  // namespace hybridreg
