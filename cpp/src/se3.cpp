#include "hybridreg/se3.hpp"

#include "hybridreg/model.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace hybridreg {

std::vector<int> Members(const std::vector<Lock>& labels, Lock lock) {
  std::vector<int> members;
  members.reserve(static_cast<std::size_t>(std::count(labels.begin(), labels.end(), lock)));
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] == lock) members.push_back(static_cast<int>(i));
  }
  return members;
}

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

namespace {

// Newton's iteration for the orthogonal polar factor, X <- (g X + X^-T / g) / 2
// with the determinant scaling g = |det X|^(-1/3) while |det X - 1| >
// kPolarScaledDistance (Higham, "Computing the polar decomposition", 1986).
// It converges quadratically to U V^T of the SVD M = U S V^T; when det M > 0
// that is the closest rotation. Near it, X = Q (I + H) with H symmetric, a
// step changes X by about H and leaves an error of about H^2 / 2, so a change
// of at most kPolarTolerance leaves the step's result within ~1e-16 of Q
// (waiting for a change at rounding level took one more step). Returns false
// (the caller takes the SVD) for det M <= 0, a badly conditioned M, or no
// convergence within kMaxPolarIterations.
constexpr int kMaxPolarIterations = 12;
constexpr double kPolarTolerance = 3e-9;
constexpr double kPolarScaledDistance = 0.1;
constexpr double kPolarMinDeterminant = 0.05;  // of sqrt(3) M / ||M||_F (a rotation: 1)

bool PolarRotation(const Eigen::Matrix3d& m, Eigen::Matrix3d* rotation) {
  const double norm = m.norm();
  if (!(norm > 0.0) || !std::isfinite(norm)) return false;
  // A multiple of a rotation comes out as that rotation, det 1: no scaling.
  Eigen::Matrix3d x = (std::sqrt(3.0) / norm) * m;
  double det = x.determinant();
  if (!(det > kPolarMinDeterminant)) return false;
  for (int iteration = 0; iteration < kMaxPolarIterations; ++iteration) {
    // X^-T = cofactor(X) / det(X).
    Eigen::Matrix3d cofactor;
    cofactor.col(0) = x.col(1).cross(x.col(2));
    cofactor.col(1) = x.col(2).cross(x.col(0));
    cofactor.col(2) = x.col(0).cross(x.col(1));
    // Scaled while det X is far from 1 (the first step brings it close): from
    // there the unscaled iteration converges as fast, and a cube root per
    // step was ~3 % of the D-K pipeline.
    const double gamma = std::abs(det - 1.0) > kPolarScaledDistance ? std::cbrt(1.0 / det) : 1.0;
    const Eigen::Matrix3d next = 0.5 * (gamma * x + cofactor / (gamma * det));
    const double change = (next - x).cwiseAbs().maxCoeff();
    x = next;
    if (change <= kPolarTolerance) {
      *rotation = x;
      return true;
    }
    det = x.determinant();
    if (!(det > 0.0)) return false;
  }
  return false;
}

}  // namespace

Eigen::Matrix3d ProjectToRotation(const Eigen::Matrix3d& m) {
  Eigen::Matrix3d rotation;
  if (PolarRotation(m, &rotation)) return rotation;
  return ProjectToRotation(m, nullptr);
}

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
  return GeodesicAngle(a.transpose() * b);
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
