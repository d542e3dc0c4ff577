#include "hybridreg/residuals.hpp"

#include <cmath>

#include "hybridreg/config.hpp"
#include "hybridreg/interrupt.hpp"
#include "hybridreg/model.hpp"
#include "hybridreg/validate.hpp"

namespace hybridreg {

// flatten: GCC -O2 leaves the chain's 3 x 3 products as calls otherwise.
HYBRIDREG_FLATTEN Residuals ComputeResiduals(const Poses& A, const Poses& B, const Poses& C,
                                             const Pose& X, const Pose& Y, const Pose& Z) {
  ValidateSameLength(A, B, C);
  const Eigen::Index n = static_cast<Eigen::Index>(A.size());
  Residuals residuals;
  residuals.rotation.resize(n);
  residuals.rotation_deg.resize(n);
  residuals.translation.resize(n);
  constexpr double kDegreesPerRadian = 180.0 / 3.14159265358979323846;
  for (Eigen::Index i = 0; i < n; ++i) {
    CheckInterrupt();
    const MeasurementSides<double> sides = ChainMeasurement(A[i], B[i], C[i], X, Y, Z);
    const SquaredParts parts = SquaredResidualParts(sides);
    residuals.rotation(i) = std::sqrt(parts.rotation);
    // |log(R_rhs^T R_lhs)|, the norm of MinimalResidual6's rotation part.
    residuals.rotation_deg(i) =
        kDegreesPerRadian * RotationAngle(sides.rhs_rotation, sides.lhs_rotation);
    residuals.translation(i) = std::sqrt(parts.translation);
    residuals.cost += parts.rotation + parts.translation;  // eq. (10), unweighted
  }
  return residuals;
}

}  // namespace hybridreg
