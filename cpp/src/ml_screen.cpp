// The ML outlier screen (ml_screen.hpp).

#include "ml_screen.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "hybridreg/interrupt.hpp"
#include "ml_noise.hpp"

namespace hybridreg::ml {
namespace {

// Directions of (I - H) of a measurement's rows below this carry no test
// information (the rows are fitted exactly).
constexpr double kMinTestEigenvalue = 1e-8;

}  // namespace

TestStatistics Standardize(const std::vector<BlockLinearization>& blocks,
                           const std::vector<int>& measurement_of, int n, int groups,
                           const std::vector<double>& theta) {
  const WhitenedSystem system = Whiten(blocks, groups, theta, {});
  std::vector<std::vector<int>> rows_of(n);
  for (size_t b = 0; b < blocks.size(); ++b) {
    CheckInterrupt();
    if (measurement_of[b] >= 0) rows_of[measurement_of[b]].push_back(static_cast<int>(b));
  }
  TestStatistics test{Eigen::VectorXd::Zero(n), Eigen::VectorXi::Zero(n)};
  for (int i = 0; i < n; ++i) {
    const int count = static_cast<int>(rows_of[i].size());
    if (count == 0) continue;
    const int size = 6 * count;
    Eigen::MatrixXd residual_projector = Eigen::MatrixXd::Identity(size, size);
    Eigen::VectorXd r(size);
    for (int k = 0; k < count; ++k) {
      const int b = rows_of[i][k];
      const Matrix6& W = system.sqrt_information[b];
      r.segment<6>(6 * k) = W * blocks[b].residual;
      for (int l = 0; l < count; ++l) {
        const int c = rows_of[i][l];
        residual_projector.block<6, 6>(6 * k, 6 * l) -=
            HatCross(blocks[b], W, blocks[c], system.sqrt_information[c], system.normal_inverse);
      }
    }
    // H's block has eigenvalues in [0, 1], the largest at most its trace: below
    // 1 - kMinTestEigenvalue every direction counts, and Cholesky suffices.
    if (size - residual_projector.trace() < 1.0 - kMinTestEigenvalue) {
      const Eigen::LLT<Eigen::MatrixXd> llt(residual_projector);
      test.statistic(i) = r.dot(llt.solve(r));
      test.dof(i) = size;
      continue;
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(residual_projector);
    for (int k = 0; k < size; ++k) {
      const double value = eigen.eigenvalues()(k);
      if (value < kMinTestEigenvalue) continue;
      const double projection = eigen.eigenvectors().col(k).dot(r);
      test.statistic(i) += projection * projection / value;
      ++test.dof(i);
    }
  }
  return test;
}

}  // namespace hybridreg::ml
