#pragma once
// Backstop input checks (the Python API checks first, with the same words).
// Each throws std::invalid_argument naming the argument, the measurement and
// the fault, e.g. "B[3]: rotation block has det -1 (a reflection)".

#include <string>
#include <vector>

#include "hybridreg/se3.hpp"

namespace hybridreg {

// Largest |R^T R - I| entry accepted as a rotation.
inline constexpr double kOrthonormalTolerance = 1e-6;

void ValidatePoses(const std::string& name, const Poses& poses);
void ValidateSameLength(const Poses& A, const Poses& B, const Poses& C);

}  // namespace hybridreg
