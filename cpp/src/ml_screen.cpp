// The ML outlier screen (ml_screen.hpp).

#include "ml_screen.hpp"

#include <array>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "hybridreg/interrupt.hpp"

namespace hybridreg::ml {
namespace {

// Directions of (I - H) of a measurement's rows below this carry no test
// information (the rows are fitted exactly).
constexpr double kMinTestEigenvalue = 1e-8;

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
    const int size = 6 * count;
    std::array<WhitenedBlock, 2> whitened;
    // At most two blocks (a chain block and its prior): no heap.
    using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 12, 12>;
    using Vector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 12, 1>;
    Matrix residual_projector = Matrix::Identity(size, size);
    Vector r(size);
    for (int k = 0; k < count; ++k) {
      whitened[k] = WhitenBlock(units[k], theta);
      r.segment<6>(6 * k) = whitened[k].residual;
    }
    for (int k = 0; k < count; ++k) {
      for (int l = 0; l < count; ++l) {
        residual_projector.block<6, 6>(6 * k, 6 * l) -=
            HatCross(units[k], whitened[k], units[l], whitened[l], system.normal_inverse);
      }
    }
    // Every direction counts (the inverse is the pseudo-inverse) when the
    // smallest eigenvalue, at least 1 / tr(inverse), clears kMinTestEigenvalue.
    const Eigen::LLT<Matrix> llt(residual_projector);
    if (llt.info() == Eigen::Success) {
      const Matrix inverse = llt.solve(Matrix::Identity(size, size));
      if (1.0 / inverse.trace() > kMinTestEigenvalue) {
        test.statistic(i) = r.dot(inverse * r);
        test.dof(i) = size;
        return;
      }
    }
    const Eigen::SelfAdjointEigenSolver<Matrix> eigen(residual_projector);
    for (int k = 0; k < size; ++k) {
      const double value = eigen.eigenvalues()(k);
      if (value < kMinTestEigenvalue) continue;
      const double projection = eigen.eigenvectors().col(k).dot(r);
      test.statistic(i) += projection * projection / value;
      ++test.dof(i);
    }
  });
  return test;
}

}  // namespace hybridreg::ml
