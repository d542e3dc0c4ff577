#pragma once
// Small statistics shared by PN's reweighting and the analysis. Internal header.

#include <Eigen/Core>
#include <algorithm>

namespace hybridreg {

// Median of a non-empty vector (the mean of the two middle values for an
// even size).
inline double Median(Eigen::VectorXd values) {
  const Eigen::Index n = values.size();
  double* begin = values.data();
  std::nth_element(begin, begin + n / 2, begin + n);
  const double upper = begin[n / 2];
  if (n % 2 == 1) return upper;
  return 0.5 * (upper + *std::max_element(begin, begin + n / 2));
}

}  // namespace hybridreg
