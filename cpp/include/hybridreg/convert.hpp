#pragma once
// Rotation conversions on stacks, for the I/O, the simulator and the reports:
// quaternions (w, x, y, z; w >= 0 on output), rotation vectors (radians),
// angle-axis pairs, geodesic angles and the Frobenius norm of a rotation
// difference.

#include <vector>

#include <Eigen/Core>

namespace hybridreg {

using RotationStack = std::vector<Eigen::Matrix3d>;
using QuaternionRows = Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor>;
using VectorRows = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

// Shepperd's method (the largest of four pivots), normalised, w >= 0.
QuaternionRows MatrixToQuaternion(const RotationStack& rotations);
// Rotation of each unit quaternion (not normalised here).
RotationStack QuaternionToMatrix(const QuaternionRows& quaternions);
// Exp (model.hpp) of each rotation vector.
RotationStack RotationVectorToMatrix(const VectorRows& vectors);
// Angle in [0, pi] and unit axis, accurate over the whole range (near pi the
// axis comes from the symmetric part); axis (1, 0, 0) below 1e-12 rad.
void MatrixToAngleAxis(const RotationStack& rotations, Eigen::VectorXd* angles, VectorRows* axes);
// Geodesic angle (degrees) between a[k] and b[k]; a or b of size 1 is
// broadcast. Accurate near 0.
Eigen::VectorXd RotationAnglesDeg(const RotationStack& a, const RotationStack& b);
// ||R_1 - R_2||_F = 2 sqrt(2) sin(theta / 2) and its inverse (degrees),
// clipped to the valid range.
Eigen::ArrayXd FrobeniusToDeg(const Eigen::ArrayXd& frobenius);
Eigen::ArrayXd DegToFrobenius(const Eigen::ArrayXd& degrees);

}  // namespace hybridreg
