#pragma once
// Pieces of PN shared by its files (pn_solve.cpp, pn_register.cpp, noise.cpp)
// and the analysis. Internal header.

#include <cmath>
#include <string>

#include "hybridreg/pn.hpp"
#include "hybridreg/se3.hpp"

namespace hybridreg {

inline bool IsPositive(double value) { return std::isfinite(value) && value > 0.0; }

// Input checks; each throws std::invalid_argument naming the problem.
void CheckData(const Poses& A, const Poses& B, const Poses& C);
void CheckStart(const Pose& X0, const Pose& Y0, const Pose& Z0);
void CheckOptions(const PnOptions& options, bool check_weights);

// SolvePn and PnObjective without the input checks, for RegisterPn, which
// checks once.
PnResult SolvePnUnchecked(const Poses& A, const Poses& B, const Poses& C, const Pose& X0,
                          const Pose& Y0, const Pose& Z0, const PnOptions& options);
double PnObjectiveUnchecked(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                            const Pose& Y, const Pose& Z, const PnOptions& options);

}  // namespace hybridreg
