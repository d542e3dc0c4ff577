#pragma once
// Internal header: the two largest eigenvalues and the leading eigenvector of
// a symmetric 9 x 9 matrix, for Shah's A X = Y B (ax_yb.cpp).

#include <Eigen/Core>

namespace hybridreg {

using Matrix9d = Eigen::Matrix<double, 9, 9>;
using Vector9d = Eigen::Matrix<double, 9, 1>;

// The two largest eigenvalues of a symmetric positive semi-definite 9 x 9
// `gram` and the eigenvector of the first, from its tridiagonal form
// Q^T gram Q (as Eigen's solver starts): the first eigenvalue by
// Laguerre from the Gershgorin bound, the second by Laguerre on the deflated
// polynomial (Maehly) from below the first, as close as it takes for a
// Sturm count to show that only the first lies above the start;
// the vector by inverse iteration. False (the caller takes Eigen's solver)
// when a Sturm count refuses an eigenvalue or the vector does not reach an
// eigen-residual of 1e-12 times the first. Eigen's implicit QR steps for all
// nine eigenvalues were ~2.7 of Shah's ~4 us at n = 10.
bool LeadingEigenpair(const Matrix9d& gram, double* first, double* second, Vector9d* vector);

}  // namespace hybridreg
