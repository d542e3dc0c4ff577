#pragma once
// Minimum-norm solution of small normal equations, shared by the closed-form
// solvers (ax_yb.cpp) and PN's Gauss-Newton polish (pn.cpp). Internal header.

#include <Eigen/Core>
#include <cmath>

#include "hybridreg/config.hpp"
#include "linalg.hpp"

namespace hybridreg {

// Where the rows of a symmetric matrix start: Profile::First(j) is the first
// column in which row j may be nonzero. The Cholesky factor keeps that
// profile (its row j is zero before First(j) too), so the products skip it.
struct DenseProfile {
  static constexpr int First(int /*row*/) { return 0; }
};

// In-place Cholesky factor L (lower triangle, m = L L^T) of a fixed-size
// symmetric matrix with the given profile, column J at a time, each column
// less its fixed-size products with the ones before it; false when a pivot
// is not positive. Eigen's LLT runs dynamic-size kernels per column at these
// sizes, 1.5x slower for 24 x 24 (its two factorisations per A X = Y B solve
// were a fifth of the D-K pipeline under perf). The loop over the earlier
// columns stays rolled: unrolled, the 24 x 24 factorisation took 24 KB of
// code instead of 10 KB, at the same speed. flatten: GCC -O2 leaves the
// columns' steps as calls otherwise.
template <int N, typename Profile = DenseProfile, int J = 0>
HYBRIDREG_FLATTEN bool CholeskyInPlace(Eigen::Matrix<double, N, N>* m) {
  if constexpr (J == N) {
    return true;
  } else {
    auto& a = *m;
    constexpr int kFirst = Profile::First(J);
    static_assert(kFirst >= 0 && kFirst <= J, "a row starts at or before its diagonal");
    if constexpr (J > kFirst) {
      Eigen::Matrix<double, N - J, 1> column = a.col(J).template tail<N - J>();
#pragma GCC unroll 1
      for (int k = kFirst; k < J; ++k) column -= a(J, k) * a.col(k).template tail<N - J>();
      a.col(J).template tail<N - J>() = column;
    }
    const double pivot = a(J, J);
    if (!(pivot > 0.0)) return false;
    // One division per column, not one per entry.
    a.col(J).template tail<N - J>() *= 1.0 / std::sqrt(pivot);
    return CholeskyInPlace<N, Profile, J + 1>(m);
  }
}

// Solves L L^T x = b in place for the factor of CholeskyInPlace, both
// substitutions along the columns of L, by products with the inverse pivots:
// Eigen's triangular solver takes its blocked dynamic-size path at these
// sizes and chains the divisions' latency through the substitution (together
// 1.3x slower for 24 x 24).
template <int N>
void CholeskySolveInPlace(const Eigen::Matrix<double, N, N>& l, Eigen::Matrix<double, N, 1>* b) {
  const Eigen::Matrix<double, N, 1> inverse = l.diagonal().cwiseInverse();
  auto& x = *b;
  for (int j = 0; j < N; ++j) {  // L y = b
    x(j) *= inverse(j);
    x.tail(N - 1 - j) -= x(j) * l.col(j).tail(N - 1 - j);
  }
  for (int j = N - 1; j >= 0; --j) {  // L^T x = y: row j of L^T is column j of L
    x(j) = (x(j) - l.col(j).tail(N - 1 - j).dot(x.tail(N - 1 - j))) * inverse(j);
  }
}

// Minimum-norm solution of the normal equations N x = b, for each of the K
// columns of b (one factorisation serves them all). Jacobi scaling (unit
// diagonal) makes the rank test independent of the units of the unknowns
// (rotation entries next to millimetres); eigen-directions with a relative
// eigenvalue at or below `tolerance` are dropped rather than inverted, so a
// gauge freedom (e.g. a translational parallel manipulator) yields the
// smallest solution instead of noise-amplified garbage. Returns the number of
// dropped directions.
//
// A Cholesky is much cheaper than the eigen-decomposition (README,
// "Performance"), so it is tried first: when a
// Cholesky of Ns - 1.5 tau I succeeds, with tau = tolerance times the
// Gershgorin bound on the largest eigenvalue, every eigenvalue exceeds
// tolerance * lambda_max: nothing would be dropped and the minimum-norm
// solution is the ordinary one. Otherwise the eigen-decomposition decides.
// Profile: where the rows of `normal` start (CholeskyInPlace).
template <int N, int K, typename Profile = DenseProfile>
int SolveMinNorm(const Eigen::Matrix<double, N, N>& normal, const Eigen::Matrix<double, N, K>& rhs,
                 double tolerance, Eigen::Matrix<double, N, K>* solution) {
  using Matrix = Eigen::Matrix<double, N, N>;
  using Vector = Eigen::Matrix<double, N, 1>;
  using Columns = Eigen::Matrix<double, N, K>;
  Vector scale = normal.diagonal().cwiseSqrt();
  for (int i = 0; i < N; ++i)
    if (!(scale(i) > 0.0)) scale(i) = 1.0;
  // Products with the N inverses instead of N^2 divisions: this scaling was
  // SolveMinNorm<24>'s own time, 7 % of the D-K pipeline under perf.
  const Vector inverse = scale.cwiseInverse();
  const Matrix scaled = inverse.asDiagonal() * normal * inverse.asDiagonal();
  const Columns scaled_rhs = inverse.asDiagonal() * rhs;

  const double gershgorin = scaled.cwiseAbs().rowwise().sum().maxCoeff();
  Matrix factor = scaled;
  factor.diagonal().array() -= 1.5 * tolerance * gershgorin;
  if (CholeskyInPlace<N, Profile>(&factor)) {
    factor = scaled;
    if (CholeskyInPlace<N, Profile>(&factor)) {
      for (int column = 0; column < K; ++column) {
        Vector x = scaled_rhs.col(column);
        CholeskySolveInPlace<N>(factor, &x);
        solution->col(column) = x.cwiseProduct(inverse);
      }
      return 0;
    }
  }

  // Dynamic size: this path is rare (a gauge freedom), and a fixed-size
  // solver per N took a third of the compile time of ax_yb.cpp.
  const SymmetricEigen eigen = EigenDecompose(Eigen::MatrixXd{scaled});
  const Eigen::VectorXd& values = eigen.eigenvalues();  // ascending
  const Eigen::MatrixXd& vectors = eigen.eigenvectors();
  const double threshold = tolerance * values(N - 1);
  Columns y = Columns::Zero();
  int dropped = 0;
  for (int k = 0; k < N; ++k) {
    if (values(k) > threshold) {
      y += vectors.col(k) * (vectors.col(k).transpose() * scaled_rhs / values(k));
    } else {
      ++dropped;
    }
  }
  *solution = inverse.asDiagonal() * y;
  return dropped;
}

}  // namespace hybridreg
