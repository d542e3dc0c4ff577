#pragma once
// The Degradation-Kronecker (D-K) closed-form solver for A_i X = Y B_i Z C_i.

#include <string>
#include <vector>

#include "hybridreg/ax_yb.hpp"

namespace hybridreg {

struct DkOptions {
  AxYbOptions ax_yb;
  // Run ValidatePoses on A, B, C; the pipeline (pipeline.hpp), which has
  // checked them already, turns it off.
  bool validate_poses = true;
};

struct DkSubproblem {
  Lock group = Lock::kNone;  // which transform the group held constant
  std::vector<int> indices;  // the measurements of the group
  AxYbResult solution;
};

struct DkResult {
  Pose X = Pose::Identity();
  Pose Y = Pose::Identity();
  Pose Z = Pose::Identity();
  std::string choice;           // e.g. "CB:Z1", which candidate won
  double selection_cost = 0.0;  // HybridCost of the answer
  std::vector<DkSubproblem> subproblems;
};

// fixed[i] says which transform measurement i held constant. Throws
// std::invalid_argument for inconsistent input or when no two lock groups of
// different kinds (each of >= 3 measurements) are present.
DkResult SolveDk(const Poses& A, const Poses& B, const Poses& C, const std::vector<Lock>& fixed,
                 const DkOptions& options = {});

// Dimensionless selection cost on all measurements:
// sum_i ||dR_i||_F^2 + ||dt_i||^2 / L^2, L = scale = LengthScale({A, B, C})
// (passed in: the candidates share it), with dR, dt the blocks of
// A_i X - Y B_i Z C_i.
double HybridCost(const Poses& A, const Poses& B, const Poses& C, const Pose& X, const Pose& Y,
                  const Pose& Z, double scale);

}  // namespace hybridreg
