#pragma once
// Per-measurement residuals of A_i X = Y B_i Z C_i (paper eqs. 7, 10).

#include <Eigen/Core>

#include "hybridreg/se3.hpp"

namespace hybridreg {

struct Residuals {
  Eigen::VectorXd rotation;      // ||R_i||_F of eq. (7)
  Eigen::VectorXd rotation_deg;  // the same as an angle, degrees
  Eigen::VectorXd translation;   // ||T_i||, input length unit
  double cost = 0.0;             // eq. (10): sum of all squared entries
};

Residuals ComputeResiduals(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                           const Pose& Y, const Pose& Z);

}  // namespace hybridreg
