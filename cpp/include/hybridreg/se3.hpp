#pragma once
// Rigid transforms as 4x4 matrices and the few operations every solver needs.
//
// A transform named `a_from_b` maps coordinates in frame b to frame a. The
// paper's letters (A X = Y B Z C) are kept where its equations are written.

#include <Eigen/Core>
#include <vector>

namespace hybridreg {

using Pose = Eigen::Matrix4d;

// Lengths are in the input's unit, which the core does not know: its messages
// name it with this token, which the command line and the report replace by
// the declared unit.
inline constexpr const char* kInputLengthUnit = "input length unit";
// C++17 aligned new makes std::vector safe for fixed-size Eigen types.
using Poses = std::vector<Pose>;

// Which known transform was held constant while a measurement was taken.
enum class Lock : char { kNone = ' ', kA = 'A', kB = 'B', kC = 'C' };

// The measurements labelled `lock`, ascending.
std::vector<int> Members(const std::vector<Lock>& labels, Lock lock);

Pose MakePose(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation);
Pose Invert(const Pose& pose);

// Closest rotation in the Frobenius norm, det = +1. Newton's polar iteration
// (~10x faster than the 3 x 3 SVD) when det m > 0 and m is well conditioned,
// the SVD otherwise; tests/test_projection.py checks the two agree.
Eigen::Matrix3d ProjectToRotation(const Eigen::Matrix3d& m);
// The same by the SVD, also storing the singular values of m (descending).
Eigen::Matrix3d ProjectToRotation(const Eigen::Matrix3d& m, Eigen::Vector3d* singular_values);

// Geodesic angle between two rotations, radians: GeodesicAngle of a^T b.
double RotationAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

// Mean pose of a set: projected mean rotation (chordal L2 mean) and the
// arithmetic mean translation.
Pose ChordalMean(const Poses& poses);

// RMS translation norm over all given streams; 1 when every translation is 0.
double LengthScale(std::initializer_list<const Poses*> streams);

}  // namespace hybridreg
