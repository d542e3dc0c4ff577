#include "hybridreg/validate.hpp"

#include <Eigen/LU>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace hybridreg {
namespace {

// printf formats are Python's format specs, so both layers print the same
// words: "%g" is f"{x:g}", "%.3g" is f"{x:.3g}".
std::string FormatNumber(double value, const char* format = "%g") {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

}  // namespace

void ValidatePoses(const std::string& name, const Poses& poses) {
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Pose& pose = poses[i];
    const std::string where = name + "[" + std::to_string(i) + "]: ";
    if (!pose.allFinite()) throw std::invalid_argument(where + "entries must be finite");
    const Eigen::RowVector4d last_row = pose.row(3);
    if (last_row != Eigen::RowVector4d(0.0, 0.0, 0.0, 1.0)) {
      throw std::invalid_argument(where + "last row must be 0 0 0 1, got " +
                                  FormatNumber(last_row(0)) + " " + FormatNumber(last_row(1)) +
                                  " " + FormatNumber(last_row(2)) + " " +
                                  FormatNumber(last_row(3)));
    }
    const Eigen::Matrix3d rotation = pose.topLeftCorner<3, 3>();
    const double deviation =
        (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (deviation > kOrthonormalTolerance) {
      throw std::invalid_argument(where + "rotation block is not orthonormal (max |R^T R - I| = " +
                                  FormatNumber(deviation, "%.3g") + " > " +
                                  FormatNumber(kOrthonormalTolerance) + ")");
    }
    const double det = rotation.determinant();
    if (det < 0.0) {
      // Orthonormal to kOrthonormalTolerance, so det is -1 to three digits.
      throw std::invalid_argument(where + "rotation block has det " + FormatNumber(det, "%.3g") +
                                  " (a reflection)");
    }
  }
}

void ValidateSameLength(const Poses& A, const Poses& B, const Poses& C) {
  if (A.size() != B.size() || A.size() != C.size()) {
    throw std::invalid_argument("A, B and C must have the same number of measurements, got " +
                                std::to_string(A.size()) + ", " + std::to_string(B.size()) +
                                ", " + std::to_string(C.size()));
  }
}

}  // namespace hybridreg
