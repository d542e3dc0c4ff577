// The covariance of the estimated variance components and the noise-aware
// covariance of the unknowns (ml_noise.hpp).

#include <array>

#include <Eigen/Cholesky>

#include "hybridreg/interrupt.hpp"
#include "linalg.hpp"
#include "ml_noise_internal.hpp"

namespace hybridreg::ml {
namespace {

// out += weight (W J)^T M (W J) of one block (M symmetric), in the columns of
// the unknowns it touches (full, not only the upper triangle).
void AddCongruence(const BlockLinearization& block, const WhitenedBlock& w, const Matrix6& M,
                   double weight, Eigen::MatrixXd* out) {
  const int c = GroupColumn(block);
  const Matrix6 mg = M * w.group;
  if (!block.prior) {
    const Matrix6x18 mx = M * w.xyz;
    out->topLeftCorner<18, 18>().noalias() += weight * w.xyz.transpose() * mx;
    if (c >= 0) {
      out->block<18, 6>(0, c).noalias() += weight * mx.transpose() * w.group;
      out->block<6, 18>(c, 0).noalias() += weight * w.group.transpose() * mx;
    }
  }
  if (c >= 0) out->block<6, 6>(c, c).noalias() += weight * w.group.transpose() * mg;
}

// The whitened components theta_k W Q_k W^T (at most I) of one block, for
// the k with `use`.
struct WhitenedComponents {
  int count = 0;
  std::array<int, 6> component{};
  std::array<Matrix6, 6> matrix;
};

WhitenedComponents WhitenComponents(const BlockLinearization& block, const WhitenedBlock& w,
                                    const std::vector<double>& theta,
                                    const std::vector<bool>& use) {
  WhitenedComponents out;
  for (int f = 0; f < block.factor_count; ++f) {
    const int k = block.factors[f].component;
    if (!use[k]) continue;
    const Matrix6x3 whitened = w.W.lazyProduct(block.factors[f].factor);
    const Matrix6 term = theta[k] * whitened.lazyProduct(whitened.transpose());
    int slot = 0;
    while (slot < out.count && out.component[slot] != k) ++slot;
    if (slot == out.count) {
      out.component[out.count] = k;
      out.matrix[out.count++] = term;
    } else {
      out.matrix[slot] += term;
    }
  }
  return out;
}

}  // namespace

Eigen::MatrixXd VarianceComponentCovariance(MlNoiseModel model, const BlockSource& blocks,
                                            const WhitenedSystem& system,
                                            const std::vector<double>& theta) {
  const int count = ComponentCount(model);
  const int columns = static_cast<int>(system.normal_inverse.rows());
  std::vector<bool> estimated(count);
  for (int k = 0; k < count; ++k) estimated[k] = !IsFloored(model, theta, k);
  // tr((I - H) A (I - H) B) = tr(A B) - 2 tr(H A B) + tr(H A H B) for A, B
  // block diagonal; the last term is tr(N^+ G~_k N^+ G~_l), G~_k = J~^T Q~_k J~
  // = theta_k G_k (AddFactorGrams).
  Eigen::MatrixXd fisher = Eigen::MatrixXd::Zero(count, count);
  std::vector<PieceSums> gram(count, PieceSums((columns - 18) / 6));
  blocks([&](int, const BlockLinearization* units, int units_count) {
    CheckInterrupt();
    for (int j = 0; j < units_count; ++j) {
      const BlockLinearization& block = units[j];
      const WhitenedBlock w = WhitenBlock(block, theta);
      std::array<Matrix6x3, 6> factors;
      AddFactorGrams(block, w, &factors, &gram);
      const Matrix6 hat = HatBlock(HatLeft(block, w, block.group, system.normal_inverse), block, w);
      const WhitenedComponents whitened = WhitenComponents(block, w, theta, estimated);
      // tr(B_a B_b) and tr(H B_a B_b) as inner products with the symmetric
      // B_b: one 6 x 6 product per component instead of two per pair.
      std::array<Matrix6, 6> hat_times;
      for (int a = 0; a < whitened.count; ++a) hat_times[a] = hat * whitened.matrix[a];
      for (int a = 0; a < whitened.count; ++a) {
        const int k = whitened.component[a];
        for (int b = 0; b < whitened.count; ++b) {
          const Matrix6& other = whitened.matrix[b];
          fisher(k, whitened.component[b]) += whitened.matrix[a].cwiseProduct(other).sum() -
                                              2.0 * hat_times[a].cwiseProduct(other).sum();
        }
      }
    }
  });
  std::vector<Eigen::MatrixXd> projected(count);
  for (int k = 0; k < count; ++k) {
    if (estimated[k]) projected[k] = theta[k] * (system.normal_inverse * gram[k].Full());
  }
  std::vector<int> used;
  for (int k = 0; k < count; ++k) {
    if (!estimated[k]) continue;
    for (int l = 0; l < count; ++l) {
      if (estimated[l]) fisher(k, l) += (projected[k].cwiseProduct(projected[l].transpose())).sum();
    }
    if (fisher(k, k) > 0.0) used.push_back(k);
  }
  const int m = static_cast<int>(used.size());
  Eigen::MatrixXd covariance = Eigen::MatrixXd::Zero(count, count);
  if (m == 0) return covariance;
  Eigen::MatrixXd sub(m, m);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < m; ++j) sub(i, j) = 0.5 * fisher(used[i], used[j]);
  }
  const SymmetricEigen eigen = EigenDecompose(sub);
  if (eigen.info() != Eigen::Success ||
      !(eigen.eigenvalues()(0) > kNormalTolerance * eigen.eigenvalues()(m - 1)))
    return covariance;  // components not separable: no second-order term
  const Eigen::MatrixXd inverse = eigen.eigenvectors() *
                                  eigen.eigenvalues().cwiseInverse().asDiagonal() *
                                  eigen.eigenvectors().transpose();
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < m; ++j) covariance(used[i], used[j]) = inverse(i, j);
  }
  return covariance;
}

Eigen::MatrixXd NoiseAwareCovariance(const BlockSource& blocks, const WhitenedSystem& system,
                                     const std::vector<double>& theta, double robust_scale,
                                     const Eigen::MatrixXd& component_covariance) {
  const int count = static_cast<int>(component_covariance.rows());
  const int columns = static_cast<int>(system.normal_inverse.rows());
  std::vector<bool> use(count);
  for (int k = 0; k < count; ++k) use[k] = component_covariance(k, k) > 0.0;
  Eigen::MatrixXd bias = Eigen::MatrixXd::Zero(columns, columns);
  blocks([&](int, const BlockLinearization* units, int units_count) {
    CheckInterrupt();
    for (int j = 0; j < units_count; ++j) {
      const BlockLinearization& block = units[j];
      const WhitenedBlock w = WhitenBlock(block, theta);
      const WhitenedComponents whitened = WhitenComponents(block, w, theta, use);
      if (whitened.count == 0) continue;
      // M = sum_a B_a sum_b cov(a, b) B_b: one 6 x 6 product per component.
      Matrix6 M = Matrix6::Zero();
      for (int a = 0; a < whitened.count; ++a) {
        Matrix6 weighted = Matrix6::Zero();
        for (int b = 0; b < whitened.count; ++b) {
          weighted += component_covariance(whitened.component[a], whitened.component[b]) *
                      whitened.matrix[b];
        }
        M.noalias() += whitened.matrix[a] * weighted;
      }
      AddCongruence(block, w, 0.5 * (M + M.transpose()), RobustWeight(w, robust_scale), &bias);
    }
  });
  const Eigen::MatrixXd& P = system.normal_inverse;
  // (I - P D)^-1 P = (N - D)^-1 for an invertible N.
  Eigen::MatrixXd corrected =
      (Eigen::MatrixXd::Identity(columns, columns) - P * bias).partialPivLu().solve(P);
  corrected = 0.5 * (corrected + corrected.transpose()).eval();
  const Eigen::VectorXd scale = corrected.diagonal().cwiseMax(0.0).cwiseSqrt();
  bool definite = (scale.array() > 0.0).all();
  if (definite) {
    const Eigen::MatrixXd scaled =
        scale.cwiseInverse().asDiagonal() * corrected * scale.cwiseInverse().asDiagonal();
    definite = Eigen::LLT<Eigen::MatrixXd>(scaled).info() == Eigen::Success;
  }
  if (definite) return corrected;
  return P + P * bias * P;
}
}  // namespace hybridreg::ml
