#pragma once
// The outlier screen of the ML estimator (ml.hpp): per measurement, its chain
// and prior rows standardised by (I - H) into a chi-square statistic.

#include <vector>

#include <Eigen/Core>

#include "ml_noise.hpp"

namespace hybridreg::ml {

struct TestStatistics {
  Eigen::VectorXd statistic;
  Eigen::VectorXi dof;
};

// r^T (I - H)^+ r over the rows of each of the n measurements (the blocks
// of its unit; units of measurement -1 belong to none), its dof the rank of
// I - H; system: Whiten(blocks, groups, theta, 0). When `fitted` is given,
// the measurements it does not mark were left out of the system's fit: their
// whitened prediction residual |W r|^2 instead, 6 dof per block.
TestStatistics Standardize(const BlockSource& blocks, const WhitenedSystem& system, int n,
                           const std::vector<double>& theta,
                           const std::vector<bool>* fitted = nullptr);

}  // namespace hybridreg::ml
