#pragma once
// The outlier screen of the ML estimator (ml.hpp): per measurement, its chain
// and prior rows standardised by (I - H) into a chi-square statistic.

#include <vector>

#include <Eigen/Core>

#include "ml_cost.hpp"

namespace hybridreg::ml {

struct TestStatistics {
  Eigen::VectorXd statistic;
  Eigen::VectorXi dof;
};

// r^T (I - H)^+ r over the rows of each of the n measurements (blocks with
// measurement_of[b] = i; -1 rows belong to none), its dof the rank of I - H.
TestStatistics Standardize(const std::vector<BlockLinearization>& blocks,
                           const std::vector<int>& measurement_of, int n, int groups,
                           const std::vector<double>& theta);

}  // namespace hybridreg::ml
