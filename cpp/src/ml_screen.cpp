// The ML outlier screen (ml_screen.hpp).

#include "ml_screen.hpp"

#include <array>

#include <Eigen/Cholesky>

#include "hybridreg/interrupt.hpp"
#include "linalg.hpp"
#include "min_norm.hpp"

namespace hybridreg::ml {
namespace {

// Directions of (I - H) of a measurement's rows below this carry no test
// information (the rows are fitted exactly).
constexpr double kMinTestEigenvalue = 1e-8;

// r^T (I - H)^+ r and its dof for one measurement of Count blocks (a chain
// block, and its prior when it has one). Fixed sizes and L^-1 of a Cholesky
// (tr (I - H)^-1 = |L^-1|_F^2, r^T (I - H)^-1 r = |L^-1 r|^2) instead of
// Eigen's dynamic-size LLT and a full inverse.
template <int Count>
void StandardizeUnit(const BlockLinearization* units, const WhitenedSystem& system,
                     const std::vector<double>& theta, double* statistic, int* dof) {
  constexpr int kSize = 6 * Count;
  using Matrix = Eigen::Matrix<double, kSize, kSize>;
  using Vector = Eigen::Matrix<double, kSize, 1>;
  std::array<WhitenedBlock, Count> whitened;
  Matrix projector = Matrix::Identity();
  Vector r;
  for (int k = 0; k < Count; ++k) {
    whitened[k] = WhitenBlock(units[k], theta);
    r.template segment<6>(6 * k) = whitened[k].residual;
  }
  // The blocks share one group (a chain block and its prior), so one HatRow
  // per block serves its row; H is symmetric.
  const int group = units[0].group;
  for (int k = 0; k < Count; ++k) {
    const HatRow row = HatLeft(units[k], whitened[k], group, system.normal_inverse);
    for (int l = k; l < Count; ++l) {
      const Matrix6 hat = HatBlock(row, units[l], whitened[l]);
      projector.template block<6, 6>(6 * k, 6 * l) -= hat;
      if (l != k) projector.template block<6, 6>(6 * l, 6 * k) -= hat.transpose();
    }
  }
  // Every direction counts (the inverse is the pseudo-inverse) when the
  // smallest eigenvalue, at least 1 / tr(inverse), clears kMinTestEigenvalue.
  Matrix factor = projector;
  if (CholeskyInPlace<kSize>(&factor)) {
    Matrix inverse = Matrix::Identity();
    factor.template triangularView<Eigen::Lower>().solveInPlace(inverse);
    if (1.0 / inverse.squaredNorm() > kMinTestEigenvalue) {
      *statistic = (inverse * r).squaredNorm();
      *dof = kSize;
      return;
    }
  }
  // Dynamic size: a rare path (rows fitted almost exactly).
  const SymmetricEigen eigen = EigenDecompose(Eigen::MatrixXd{projector});
  for (int k = 0; k < kSize; ++k) {
    const double value = eigen.eigenvalues()(k);
    if (value < kMinTestEigenvalue) continue;
    const double projection = eigen.eigenvectors().col(k).dot(r);
    *statistic += projection * projection / value;
    ++*dof;
  }
}

}  // namespace

TestStatistics Standardize(const BlockSource& blocks, const WhitenedSystem& system, int n,
                           const std::vector<double>& theta, const std::vector<bool>* fitted) {
  TestStatistics test{Eigen::VectorXd::Zero(n), Eigen::VectorXi::Zero(n)};
  blocks([&](int i, const BlockLinearization* units, int count) {
    CheckInterrupt();
    if (i < 0) return;
    if (fitted != nullptr && !(*fitted)[i]) {
      for (int k = 0; k < count; ++k) {
        test.statistic(i) += (Whitening(units[k], theta) * units[k].residual).squaredNorm();
        test.dof(i) += 6;
      }
      return;
    }
    if (count == 1) {
      StandardizeUnit<1>(units, system, theta, &test.statistic(i), &test.dof(i));
    } else {
      StandardizeUnit<2>(units, system, theta, &test.statistic(i), &test.dof(i));
    }
  });
  return test;
}

}  // namespace hybridreg::ml
