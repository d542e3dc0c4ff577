#pragma once
// Input checks of the public API, with every message it gives: each throws
// std::invalid_argument naming the argument, the measurement and the fault,
// e.g. "B[3]: rotation block has det -1 (a reflection)". Python converts its
// arguments to float64 arrays and passes them here unchecked.

#include <cstddef>
#include <string>
#include <vector>

#include "hybridreg/se3.hpp"

namespace hybridreg {

// Largest |R^T R - I| entry accepted as a rotation.
inline constexpr double kOrthonormalTolerance = 1e-6;
// Largest deviation of the last row from 0 0 0 1.
inline constexpr double kLastRowTolerance = 1e-9;
// Translations beyond this magnitude would overflow the squared sums of the
// solvers; no length unit needs them.
inline constexpr double kMaxTranslation = 1e100;

// A C-contiguous float64 array of any shape, as it arrived from the caller.
struct ArrayView {
  const double* data = nullptr;
  std::vector<std::ptrdiff_t> shape;
};

// The poses of an (n, 4, 4) array, n >= 1, every one a rigid transform.
Poses CheckPoses(const std::string& name, const ArrayView& array);
// One (4, 4) rigid transform (messages as CheckPoses, index 0).
Pose CheckPose(const std::string& name, const ArrayView& array);
// The per-pose checks of CheckPoses on poses already in memory.
void ValidatePoses(const std::string& name, const Poses& poses);
void ValidateSameLength(const Poses& A, const Poses& B, const Poses& C);

// Lock labels given by the user, one per measurement: 'A', 'B', 'C' or ''
// (surrounding blanks and case ignored).
std::vector<Lock> ParseLocks(const std::vector<std::string>& labels, std::size_t n);

// Python's spellings, so messages read as the Python API always wrote them:
// repr() of a float ("0.5", "1e+100", "nan"), of a shape tuple ("(20, 3, 4)"),
// f"{x:.{precision}g}" (precision < 0: f"{x:g}"), and index runs
// ("0-9, 12, 15-17", indices sorted).
std::string FloatRepr(double value);
std::string ShapeRepr(const std::vector<std::ptrdiff_t>& shape);
std::string FormatG(double value, int precision = -1);
std::string FormatIndices(const std::vector<int>& indices);

}  // namespace hybridreg
