// Whitening, the hat matrix and the whitened normal equations of the ML
// noise estimation (ml_noise.hpp).

#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

#include "hybridreg/interrupt.hpp"
#include "linalg.hpp"
#include "min_norm.hpp"
#include "ml_noise_internal.hpp"

namespace hybridreg::ml {
namespace {

// A block covariance that is singular to round-off gets this on the diagonal
// of its Jacobi-scaled (unit-diagonal) form.
constexpr double kCovarianceRoundOff = 1e-12;

}  // namespace

Matrix6 Whitening(const BlockLinearization& block, const std::vector<double>& theta) {
  Matrix6 S = Matrix6::Zero();
  for (int f = 0; f < block.factor_count; ++f) {
    const NoiseFactor& term = block.factors[f];
    S.noalias() += theta[term.component] * term.factor.lazyProduct(term.factor.transpose());
  }
  // Jacobi scaling: the rotation rows are O(rad^2), the translation rows
  // O(length^2); unscaled, data in a large unit exhaust Cholesky's precision.
  Vector6 scale = S.diagonal().cwiseSqrt();
  for (int k = 0; k < 6; ++k) {
    if (!(scale(k) > 0.0)) scale(k) = 1.0;
  }
  const Vector6 inverse_scale = scale.cwiseInverse();
  // W = L^-1 D^-1 for D^-1 S D^-1 = L L^T. Fixed-size Cholesky and L^-1 by
  // forward substitution: Eigen's LLT and triangular solve run dynamic-size
  // kernels at 6 x 6 (a tenth of a default solve_pn under perf).
  const Matrix6 scaled = inverse_scale.asDiagonal() * S * inverse_scale.asDiagonal();
  Matrix6 L = scaled;
  if (!CholeskyInPlace<6>(&L)) {
    // Singular to round-off (e.g. noise at the floor beside a lever arm's
    // rotation noise, which spans only part of the translation rows): every
    // row gets kCovarianceRoundOff of its own variance added.
    L = scaled;
    L.diagonal().array() += kCovarianceRoundOff;
    if (!CholeskyInPlace<6>(&L)) return Matrix6::Constant(std::numeric_limits<double>::quiet_NaN());
  }
  Matrix6 W = Matrix6::Zero();
  for (int j = 0; j < 6; ++j) {
    W(j, j) = 1.0 / L(j, j);
    for (int i = j + 1; i < 6; ++i) {
      W(i, j) = -L.row(i).segment(j, i - j).dot(W.col(j).segment(j, i - j)) / L(i, i);
    }
  }
  return W * inverse_scale.asDiagonal();
}

WhitenedBlock WhitenBlock(const BlockLinearization& block, const std::vector<double>& theta) {
  WhitenedBlock out;
  out.W = Whitening(block, theta);
  out.residual = out.W * block.residual;
  if (block.prior) {
    out.xyz.setZero();
  } else {
    out.xyz = out.W.lazyProduct(block.jacobian_xyz);
  }
  if (block.group >= 0) {
    out.group = out.W.lazyProduct(block.jacobian_group);
  } else {
    out.group.setZero();
  }
  return out;
}

HatRow HatLeft(const BlockLinearization& a, const WhitenedBlock& wa, int group,
               const Eigen::MatrixXd& normal_inverse) {
  // Fixed-size blocks: a block touches X, Y, Z (18 columns, none for a
  // prior) and at most one group (6). lazyProduct: Eigen would otherwise run
  // its general matrix product (packing, blocking) on these small sizes.
  HatRow row{Matrix6x18::Zero(), Matrix6::Zero()};
  if (!a.prior) {
    row.xyz = wa.xyz.lazyProduct(normal_inverse.topLeftCorner<18, 18>());
    if (group >= 0) row.group = wa.xyz.lazyProduct(normal_inverse.block<18, 6>(0, 18 + 6 * group));
  }
  if (a.group >= 0) {
    row.xyz += wa.group.lazyProduct(normal_inverse.block<6, 18>(18 + 6 * a.group, 0));
    if (group >= 0) {
      row.group +=
          wa.group.lazyProduct(normal_inverse.block<6, 6>(18 + 6 * a.group, 18 + 6 * group));
    }
  }
  return row;
}

Matrix6 HatBlock(const HatRow& row, const BlockLinearization& b, const WhitenedBlock& wb) {
  Matrix6 hat = Matrix6::Zero();
  if (!b.prior) hat = row.xyz.lazyProduct(wb.xyz.transpose());
  if (b.group >= 0) hat += row.group.lazyProduct(wb.group.transpose());
  return hat;
}

// Cauchy's IRLS weight rho'(s) at s = |W r|^2 (1 without a robust loss).
double RobustWeight(const WhitenedBlock& block, double robust_scale) {
  if (!(robust_scale > 0.0)) return 1.0;
  return 1.0 / (1.0 + block.residual.squaredNorm() / (robust_scale * robust_scale));
}

Eigen::MatrixXd PieceSums::Full() const {
  const int groups = static_cast<int>(group_.size());
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(18 + 6 * groups, 18 + 6 * groups);
  out.topLeftCorner<18, 18>() = xyz_.selfadjointView<Eigen::Upper>();
  for (int g = 0; g < groups; ++g) {
    const int c = 18 + 6 * g;
    out.block<18, 6>(0, c) = cross_[g];
    out.block<6, 18>(c, 0) = cross_[g].transpose();
    out.block<6, 6>(c, c) = group_[g].selfadjointView<Eigen::Upper>();
  }
  return out;
}

int GroupColumn(const BlockLinearization& block) {
  return block.group >= 0 ? 18 + 6 * block.group : -1;
}

void AddFactorGrams(const BlockLinearization& block, const WhitenedBlock& w,
                    std::array<Matrix6x3, 6>* whitened, std::vector<PieceSums>* gram) {
  for (int f = 0; f < block.factor_count; ++f) {
    (*whitened)[f] = w.W.lazyProduct(block.factors[f].factor);
    const Eigen::Matrix<double, 3, 18> x = (*whitened)[f].transpose().lazyProduct(w.xyz);
    const Eigen::Matrix<double, 3, 6> g = (*whitened)[f].transpose().lazyProduct(w.group);
    (*gram)[block.factors[f].component].AddOuter<3>(x, g, block.prior, block.group, 1.0);
  }
}

WhitenedSystem Accumulate(const BlockSource& source, int groups, const std::vector<double>& theta,
                          double robust_scale, ComponentSums* sums) {
  const int columns = 18 + 6 * groups;
  PieceSums normal_sums(groups);
  WhitenedSystem system;
  system.gradient = Eigen::VectorXd::Zero(columns);
  const double c2 = robust_scale * robust_scale;
  source([&](int, const BlockLinearization* blocks, int count) {
    CheckInterrupt();
    for (int j = 0; j < count; ++j) {
      const BlockLinearization& block = blocks[j];
      const WhitenedBlock w = WhitenBlock(block, theta);
      const double s = w.residual.squaredNorm();
      system.objective += robust_scale > 0.0 ? c2 * std::log1p(s / c2) : s;
      const double weight = RobustWeight(w, robust_scale);
      const int c = GroupColumn(block);
      normal_sums.AddOuter<6>(w.xyz, w.group, block.prior, block.group, weight);
      if (!block.prior)
        system.gradient.head<18>().noalias() += weight * w.xyz.transpose() * w.residual;
      if (c >= 0)
        system.gradient.segment<6>(c).noalias() += weight * w.group.transpose() * w.residual;
      if (sums == nullptr) continue;
      sums->blocks += 1.0;
      std::array<Matrix6x3, 6> whitened;
      AddFactorGrams(block, w, &whitened, &sums->gram);
      for (int f = 0; f < block.factor_count; ++f) {
        const int k = block.factors[f].component;
        sums->numerator[k] += (whitened[f].transpose() * w.residual).squaredNorm();
        sums->trace[k] += whitened[f].squaredNorm();
        // tr(B_k B_l) with B_k = W Q_k W^T, over the factor pairs.
        for (int h = 0; h <= f; ++h) {
          const double t = (whitened[f].transpose() * whitened[h]).squaredNorm();
          const int l = block.factors[h].component;
          sums->information(k, l) += 0.5 * t;
          if (h != f) sums->information(l, k) += 0.5 * t;
        }
      }
    }
  });
  const Eigen::MatrixXd normal = normal_sums.Full();
  // Jacobi scaling, so that the tolerance does not depend on the units.
  Eigen::VectorXd scale = normal.diagonal().cwiseSqrt();
  for (int k = 0; k < columns; ++k) {
    if (!(scale(k) > 0.0)) scale(k) = 1.0;
  }
  const Eigen::MatrixXd scaled =
      scale.cwiseInverse().asDiagonal() * normal * scale.cwiseInverse().asDiagonal();
  // Cholesky's inverse when it is the pseudo-inverse, no eigenvalue below the
  // tolerance (lambda_min >= 1 / tr(inverse), lambda_max <= tr = columns);
  // else the eigen-decomposition's pseudo-inverse (a gauge).
  const Eigen::LLT<Eigen::MatrixXd> llt(scaled);
  if (llt.info() == Eigen::Success) {
    const Eigen::MatrixXd inverse = llt.solve(Eigen::MatrixXd::Identity(columns, columns));
    if (1.0 / inverse.trace() > kNormalTolerance * columns) {
      system.normal_inverse =
          scale.cwiseInverse().asDiagonal() * inverse * scale.cwiseInverse().asDiagonal();
      return system;
    }
  }
  const SymmetricEigen eigen = EigenDecompose(scaled);
  const Eigen::VectorXd& values = eigen.eigenvalues();
  Eigen::VectorXd inverse_values = Eigen::VectorXd::Zero(columns);
  for (int k = 0; k < columns; ++k) {
    if (values(k) > kNormalTolerance * values(columns - 1)) inverse_values(k) = 1.0 / values(k);
  }
  const Eigen::MatrixXd& V = eigen.eigenvectors();
  system.normal_inverse = scale.cwiseInverse().asDiagonal() *
                          (V * inverse_values.asDiagonal() * V.transpose()) *
                          scale.cwiseInverse().asDiagonal();
  return system;
}

WhitenedSystem Whiten(const BlockSource& blocks, int groups, const std::vector<double>& theta,
                      double robust_scale) {
  return Accumulate(blocks, groups, theta, robust_scale, nullptr);
}
}  // namespace hybridreg::ml
