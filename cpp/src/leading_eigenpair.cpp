// The leading eigenpair of a symmetric 9 x 9 matrix for Shah's method
// (leading_eigenpair.hpp).

#include "leading_eigenpair.hpp"

#include <algorithm>
#include <cmath>

namespace hybridreg {
namespace {

// A symmetric tridiagonal T (diagonal, sub-diagonal).
struct Tridiagonal {
  Vector9d diagonal;
  Eigen::Matrix<double, 8, 1> sub;
};

// The characteristic polynomial p(x) = det(T - x I) by the recurrence of the
// leading principal minors p_k, which also counts the eigenvalues above x
// (Sturm: the sign agreements of consecutive minors; -1 when a minor is 0).
struct Characteristic {
  double g;  // p'/p = -sum 1 / (lambda_i - x)
  double h;  // (p'/p)^2 - p''/p = sum 1 / (lambda_i - x)^2
  int above;
};

Characteristic Evaluate(const Tridiagonal& t, double x) {
  // p_k and its first and second derivatives, each from the two before.
  double p_prev = 1.0, p = t.diagonal(0) - x;
  double d_prev = 0.0, d = -1.0;
  double dd_prev = 0.0, dd = 0.0;
  int above = p > 0.0 ? 1 : 0;
  bool zero = p == 0.0;
  for (int k = 1; k < 9; ++k) {
    const double shifted = t.diagonal(k) - x;
    const double sub_squared = t.sub(k - 1) * t.sub(k - 1);
    const double p_next = shifted * p - sub_squared * p_prev;
    const double d_next = shifted * d - p - sub_squared * d_prev;
    const double dd_next = shifted * dd - 2.0 * d - sub_squared * dd_prev;
    above += (p_next > 0.0) == (p > 0.0) ? 1 : 0;
    zero = zero || p_next == 0.0;
    p_prev = p;
    p = p_next;
    d_prev = d;
    d = d_next;
    dd_prev = dd;
    dd = dd_next;
  }
  const double g = d / p;
  return {g, g * g - dd / p, zero ? -1 : above};
}

// The largest root of q(x) = p(x) / (x - deflated) (deflated = +inf: of p),
// of degree `degree`, by Laguerre's method from `start` above every root: for
// a polynomial with real roots it converges from there onto the largest,
// cubically (Parlett 1964 uses it so for tridiagonal eigenvalues; Newton took
// ~20 steps). It stops after a step of at most kLaguerreFinalStep, which
// leaves an error of the order of its cube, below rounding (waiting for a
// step at rounding level took one more evaluation per root), or once
// rounding stops the steps from shrinking or from moving x; the caller
// checks the root with Sturm counts.
constexpr int kMaxLaguerreSteps = 50;
constexpr double kLaguerreFinalStep = 1e-7;  // T is scaled to eigenvalues <= 1

double LargestRoot(const Tridiagonal& t, double start, double deflated, int degree) {
  const double m = degree;
  double x = start;
  double last_step = HUGE_VAL;
  for (int k = 0; k < kMaxLaguerreSteps; ++k) {
    const Characteristic c = Evaluate(t, x);
    const double pole = 1.0 / (x - deflated);
    const double g = c.g - pole;
    const double h = c.h - pole * pole;
    const double step = m / (g + std::sqrt(std::max((m - 1.0) * (m * h - g * g), 0.0)));
    if (!(std::abs(step) < last_step) || x - step == x) break;
    x -= step;
    if (std::abs(step) <= kLaguerreFinalStep) break;
    last_step = std::abs(step);
  }
  return x;
}

// True when exactly `rank` eigenvalues of T lie above x + kRootTolerance and
// at least `rank` above x - kRootTolerance: x is within kRootTolerance of
// the rank-th largest (T is scaled to eigenvalues <= 1).
constexpr double kRootTolerance = 1e-13;

bool IsEigenvalue(const Tridiagonal& t, double x, int rank) {
  return Evaluate(t, x + kRootTolerance).above == rank - 1 &&
         Evaluate(t, x - kRootTolerance).above >= rank;
}

// The eigenvector of T for its largest eigenvalue `largest`, by inverse
// iteration shifted just above it: each step shrinks the other
// eigen-directions by (sigma - largest) / (sigma - lambda_2). sigma I - T =
// L D L^T with L unit lower bidiagonal, so the factorisation and each solve
// take 9 steps.
constexpr double kInverseIterationShift = 1e-10;
constexpr int kInverseIterations = 3;

Vector9d LeadingEigenvector(const Tridiagonal& t, double largest) {
  const double sigma = largest * (1.0 + kInverseIterationShift);
  Vector9d inverse_pivot;
  Eigen::Matrix<double, 8, 1> lower;
  double pivot = sigma - t.diagonal(0);
  for (int k = 0; k < 8; ++k) {
    inverse_pivot(k) = 1.0 / pivot;
    lower(k) = -t.sub(k) * inverse_pivot(k);
    pivot = sigma - t.diagonal(k + 1) + t.sub(k) * lower(k);
  }
  inverse_pivot(8) = 1.0 / pivot;
  Vector9d w = Vector9d::Ones();
  for (int step = 0; step < kInverseIterations; ++step) {
    for (int k = 1; k < 9; ++k) w(k) -= lower(k - 1) * w(k - 1);
    w = w.cwiseProduct(inverse_pivot);
    for (int k = 7; k >= 0; --k) w(k) -= lower(k) * w(k + 1);
    w.normalize();
  }
  return w;
}

// Q^T gram Q = T for a symmetric 9 x 9 `gram` by Householder reflections
// H_k = I - tau_k u_k u_k^T on entries k + 1 .. 8 (Golub & Van Loan,
// algorithm 8.3.1, with the reflections of Eigen's makeHouseholder), Q =
// H_0 ... H_6. Fixed-size steps: Eigen's Tridiagonalization takes
// dynamic-size blocks and selfadjoint kernels, 0.7 of Shah's ~2 us.
struct Householder9 {
  Tridiagonal t;
  Matrix9d u;  // column k: u_k on entries k + 1 .. 8, u_k(k + 1) = 1
  Eigen::Matrix<double, 7, 1> tau;
};

// Step K: the reflection that zeroes a(K + 2 .., K), applied to both sides of
// the trailing block.
template <int K>
void Tridiagonalize(Matrix9d* a, Householder9* out) {
  constexpr int M = 8 - K;  // entries below the diagonal in column K
  if constexpr (M == 1) {
    out->t.sub(K) = (*a)(8, 7);
    out->t.diagonal = a->diagonal();
  } else {
    using VectorM = Eigen::Matrix<double, M, 1>;
    const VectorM x = a->col(K).template tail<M>();
    const double sigma = x.template tail<M - 1>().squaredNorm();
    VectorM u = VectorM::Unit(0);
    double beta = x(0), tau = 0.0;
    if (sigma > 0.0) {
      const double norm = std::sqrt(x(0) * x(0) + sigma);
      beta = x(0) >= 0.0 ? -norm : norm;
      u.template tail<M - 1>() = x.template tail<M - 1>() / (x(0) - beta);
      tau = (beta - x(0)) / beta;
      // H A H = A - u w^T - w u^T, w = p - (tau / 2) (p . u) u, p = tau A u.
      auto block = a->template bottomRightCorner<M, M>();
      const VectorM p = tau * block.lazyProduct(u);
      const VectorM w = p - (0.5 * tau * p.dot(u)) * u;
      block -= u * w.transpose() + w * u.transpose();
    }
    out->t.sub(K) = beta;
    out->tau(K) = tau;
    out->u.col(K).template tail<M>() = u;
    Tridiagonalize<K + 1>(a, out);
  }
}

Householder9 Tridiagonalize(Matrix9d a) {
  Householder9 out;
  Tridiagonalize<0>(&a, &out);
  return out;
}

// Q w, the reflections applied last first.
Vector9d ApplyQ(const Householder9& householder, Vector9d w) {
  for (int k = 6; k >= 0; --k) {
    const auto u = householder.u.col(k).tail(8 - k);
    auto part = w.tail(8 - k);
    part -= (householder.tau(k) * u.dot(part)) * u;
  }
  return w;
}

}  // namespace

constexpr double kSecondRootStarts[] = {1e-2, 1e-4, 1e-6};  // relative distances below the first
constexpr double kEigenResidual = 1e-12;

bool LeadingEigenpair(const Matrix9d& gram, double* first, double* second, Vector9d* vector) {
  const Householder9 householder = Tridiagonalize(gram);
  const Tridiagonal& unscaled = householder.t;
  Vector9d bound = unscaled.diagonal;
  bound.head<8>() += unscaled.sub.cwiseAbs();
  bound.tail<8>() += unscaled.sub.cwiseAbs();
  const double scale = bound.maxCoeff();
  if (!(scale > 0.0) || !std::isfinite(scale)) return false;
  // Scaled to eigenvalues <= 1, so that the minors neither overflow nor underflow.
  const Tridiagonal t{unscaled.diagonal / scale, unscaled.sub / scale};
  const double largest = LargestRoot(t, 1.0, HUGE_VAL, 9);
  if (!(largest > 0.0) || !IsEigenvalue(t, largest, 1)) return false;
  double next = std::nan("");
  for (double distance : kSecondRootStarts) {
    const double start = largest * (1.0 - distance);
    if (Evaluate(t, start).above == 1) {
      next = LargestRoot(t, start, largest, 8);
      break;
    }
  }
  if (!IsEigenvalue(t, next, 2)) return false;
  const Vector9d v = ApplyQ(householder, LeadingEigenvector(t, largest));
  *first = scale * largest;
  *second = scale * next;
  *vector = v;
  return v.allFinite() && (gram * v - *first * v).norm() <= kEigenResidual * *first;
}

}  // namespace hybridreg
