#pragma once
// Eigen's dynamic-size symmetric eigen-decomposition, compiled once for the
// whole core (linalg.cpp). Every unit that instantiated it (or a fixed-size
// one) paid about 5 s of compile time for it; eight did (docs/performance.md,
// "Build time"). Internal header.

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

namespace hybridreg {

using SymmetricEigen = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>;

// Eigen's decomposition of a symmetric matrix: eigenvalues ascending, the
// eigenvectors in the columns.
SymmetricEigen EigenDecompose(const Eigen::MatrixXd& symmetric);

}  // namespace hybridreg
