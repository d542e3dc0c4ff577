#include "hybridreg/residuals.hpp"

#include "hybridreg/validate.hpp"

namespace hybridreg {

Residuals ComputeResiduals(const Poses& A, const Poses& B, const Poses& C,
                           const Pose& X, const Pose& Y, const Pose& Z) {
  ValidateSameLength(A, B, C);
  const Eigen::Index n = static_cast<Eigen::Index>(A.size());
  Residuals residuals;
  residuals.rotation.resize(n);
  residuals.rotation_deg.resize(n);
  residuals.translation.resize(n);
  constexpr double kDegreesPerRadian = 180.0 / 3.14159265358979323846;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Pose lhs = A[i] * X;                 // tracker_from_tool via the marker
    const Pose rhs = Y * B[i] * Z * C[i];      // tracker_from_tool via the robot
    const Pose error = lhs - rhs;
    residuals.rotation(i) = error.topLeftCorner<3, 3>().norm();
    residuals.rotation_deg(i) =
        kDegreesPerRadian * RotationAngle(lhs.topLeftCorner<3, 3>(), rhs.topLeftCorner<3, 3>());
    residuals.translation(i) = error.topRightCorner<3, 1>().norm();
    // eq. (10): the squared rotation and translation entries, unweighted.
    residuals.cost += error.topRows<3>().squaredNorm();
  }
  return residuals;
}

}  // namespace hybridreg
