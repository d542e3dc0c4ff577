#include "ml_noise.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "hybridreg/interrupt.hpp"

namespace hybridreg::ml {
namespace {

// Relative model: a reading's covariance gets this fraction of its stream's
// mean per-axis variance added per part (a zero angle or a zero translation
// component would make it singular; the paper's model gives it no noise).
constexpr double kRelativeFloor = 1e-4;
// Pseudo-inverse of the Jacobi-scaled normal matrix: eigenvalues below this
// fraction of the largest are dropped (a gauge, e.g. a translating C).
constexpr double kNormalTolerance = 1e-10;
// Smallest Cholesky pivot of the scaled normal matrix (diagonal 1) for which
// its eigenvalues are taken to be clear of kNormalTolerance.
constexpr double kCholeskyPivot = 1e-6;
// An update that moves the covariances by less than this ends the iteration
// (as in the fit, ml_problem.cpp: the estimate barely depends on the rest).
constexpr double kVarianceTolerance = 1e-2;
constexpr int kMaxTiedIterations = 30;
constexpr int kMaxFreeIterations = 30;
// A variance component of a stream whose locked readings repeat is kept
// only when it exceeds this many of its standard errors (one-sided 5 %).
constexpr double kSignificance = 1.645;
// Below this the denominator of a component holds no information.
constexpr double kMinRedundancy = 1e-9;
constexpr double kMinVariance = 1e-300;

// The relative model's covariance of a reading at p = 1 (ml.hpp), no floor.
Matrix6 RelativeUnitCovariance(const Pose& reading) {
  Matrix6 S = Matrix6::Zero();
  const Eigen::AngleAxisd angle_axis(Eigen::Matrix3d(reading.topLeftCorner<3, 3>()));
  const double theta = angle_axis.angle();
  if (theta > 1e-12) {
    const Eigen::Vector3d k = angle_axis.axis();
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - k * k.transpose();
    const Eigen::Matrix3d D = k.cwiseAbs2().asDiagonal();
    const Eigen::Matrix3d Jr = RightJacobian(theta * k);
    S.topLeftCorner<3, 3>() = theta * theta * Jr * (k * k.transpose() + P * D * P) * Jr.transpose();
  }
  S.bottomRightCorner<3, 3>() = reading.topRightCorner<3, 1>().cwiseAbs2().asDiagonal();
  return S;
}

// Unit covariance of component `part` (0 rotation, 1 translation, -1 both)
// of a reading of stream s.
Matrix6 UnitCovariance(MlNoiseModel model, const RelativeScales& scales, int s, int part,
                       const Pose& reading) {
  Matrix6 Q = Matrix6::Zero();
  if (model == MlNoiseModel::kAbsolute) {
    Q.block<3, 3>(3 * part, 3 * part).setIdentity();
    return Q;
  }
  Q = RelativeUnitCovariance(reading);
  for (int p = 0; p < 2; ++p) {
    Q.block<3, 3>(3 * p, 3 * p).diagonal().array() += kRelativeFloor * scales[s](p);
  }
  return Q;
}

int StreamOfComponent(MlNoiseModel model, int component) {
  return model == MlNoiseModel::kAbsolute ? component / 2 : component;
}

// Regularised upper incomplete gamma Q(a, x) (Numerical Recipes' gammq).
double UpperGamma(double a, double x) {
  if (x <= 0.0) return 1.0;
  const double log_prefix = -x + a * std::log(x) - std::lgamma(a);
  if (x < a + 1.0) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 1000 && std::abs(term) > 1e-16 * std::abs(sum); ++n) {
      term *= x / (a + n);
      sum += term;
    }
    return 1.0 - sum * std::exp(log_prefix);
  }
  const double tiny = 1e-300;
  double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
  for (int i = 1; i < 1000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double step = d * c;
    h *= step;
    if (std::abs(step - 1.0) < 1e-16) break;
  }
  return std::exp(log_prefix) * h;
}

}  // namespace

int ComponentCount(MlNoiseModel model) { return model == MlNoiseModel::kAbsolute ? 6 : 3; }

int ComponentPart(MlNoiseModel model, int component) {
  return model == MlNoiseModel::kAbsolute ? component % 2 : -1;
}

RelativeScales ComputeRelativeScales(const std::array<const Poses*, 3>& streams) {
  RelativeScales scales;
  for (int s = 0; s < 3; ++s) {
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    for (const Pose& reading : *streams[s]) {
      const Matrix6 S = RelativeUnitCovariance(reading);
      sum += Eigen::Vector2d(S.topLeftCorner<3, 3>().trace(), S.bottomRightCorner<3, 3>().trace());
    }
    scales[s] = sum / (3.0 * std::max<size_t>(1, streams[s]->size()));
    // A stream that never rotates or never translates: any positive scale.
    for (int p = 0; p < 2; ++p) {
      if (!(scales[s](p) > 0.0)) scales[s](p) = 1.0;
    }
  }
  return scales;
}

void AddComponents(MlNoiseModel model, const RelativeScales& scales,
                   const std::array<const Pose*, 3>& readings, BlockLinearization* block) {
  block->components.clear();
  for (int s = 0; s < 3; ++s) {
    if (!block->noisy[s]) continue;
    const Matrix6& J = block->reading[s];
    if (model == MlNoiseModel::kAbsolute) {
      for (int part = 0; part < 2; ++part) {
        const Matrix6 Q = UnitCovariance(model, scales, s, part, *readings[s]);
        block->components.emplace_back(2 * s + part, J * Q * J.transpose());
      }
    } else {
      const Matrix6 Q = UnitCovariance(model, scales, s, -1, *readings[s]);
      block->components.emplace_back(s, J * Q * J.transpose());
    }
  }
}

std::vector<double> ThetaFromNoise(MlNoiseModel model,
                                   const std::array<StreamNoise, kStreams>& noise) {
  std::vector<double> theta(ComponentCount(model));
  for (int s = 0; s < kStreams; ++s) {
    if (model == MlNoiseModel::kAbsolute) {
      const double rotation = noise[s].rotation_deg * M_PI / 180.0;
      theta[2 * s] = rotation * rotation;
      theta[2 * s + 1] = noise[s].translation * noise[s].translation;
    } else {
      theta[s] = noise[s].proportion * noise[s].proportion;
    }
  }
  return theta;
}

std::array<StreamNoise, kStreams> NoiseFromTheta(MlNoiseModel model,
                                                 const std::vector<double>& theta) {
  std::array<StreamNoise, kStreams> noise{};
  for (int s = 0; s < kStreams; ++s) {
    if (model == MlNoiseModel::kAbsolute) {
      noise[s].rotation_deg = std::sqrt(theta[2 * s]) * 180.0 / M_PI;
      noise[s].translation = std::sqrt(theta[2 * s + 1]);
    } else {
      noise[s].proportion = std::sqrt(theta[s]);
    }
  }
  return noise;
}

namespace {

double FloorOf(MlNoiseModel model, const std::vector<double>& theta, int component) {
  double largest = 0.0;
  for (int j = 0; j < ComponentCount(model); ++j) {
    if (ComponentPart(model, j) == ComponentPart(model, component)) {
      largest = std::max(largest, theta[j]);
    }
  }
  // Exact data drive every component to 0; keep the whitening finite.
  return std::max(kMlNoiseFloor * kMlNoiseFloor * largest, kMinVariance);
}

// sum_k share_k |after_k - before_k| / before_k: how much the covariances
// move, not the small components that barely enter them.
double WeightedChange(const std::vector<double>& share, const std::vector<double>& before,
                      const std::vector<double>& after) {
  double change = 0.0;
  for (size_t k = 0; k < before.size(); ++k) {
    change += share[k] * std::abs(after[k] - before[k]) / before[k];
  }
  return change;
}

}  // namespace

void ApplyFloor(MlNoiseModel model, std::vector<double>* theta) {
  const std::vector<double> before = *theta;
  for (int k = 0; k < ComponentCount(model); ++k) {
    (*theta)[k] = std::max((*theta)[k], FloorOf(model, before, k));
  }
}

std::array<bool, kStreams> AtFloor(MlNoiseModel model, const std::vector<double>& theta) {
  std::array<bool, kStreams> floored{};
  for (int k = 0; k < ComponentCount(model); ++k) {
    if (theta[k] <= FloorOf(model, theta, k) * (1.0 + 1e-9)) {
      floored[StreamOfComponent(model, k)] = true;
    }
  }
  return floored;
}

Matrix6 SqrtInformation(const BlockLinearization& block, const std::vector<double>& theta) {
  Matrix6 S = Matrix6::Zero();
  for (const auto& [k, Q] : block.components) S += theta[k] * Q;
  // Jacobi scaling: the rotation rows are O(rad^2), the translation rows
  // O(length^2); unscaled, data in a large unit exhaust Cholesky's precision.
  Vector6 scale = S.diagonal().cwiseSqrt();
  for (int k = 0; k < 6; ++k) {
    if (!(scale(k) > 0.0)) scale(k) = 1.0;
  }
  const Vector6 inverse_scale = scale.cwiseInverse();
  const Eigen::LLT<Matrix6> llt(inverse_scale.asDiagonal() * S * inverse_scale.asDiagonal());
  return llt.matrixL().solve(Matrix6::Identity()) * inverse_scale.asDiagonal();
}

Matrix6 HatCross(const BlockLinearization& a, const Matrix6& wa, const BlockLinearization& b,
                 const Matrix6& wb, const Eigen::MatrixXd& normal_inverse) {
  // Fixed-size blocks: a block touches X, Y, Z (18 columns) and at most one
  // group (6). lazyProduct: Eigen would otherwise run its general matrix
  // product (packing, blocking) on these small sizes, most of the time.
  const Matrix6x18 ax = wa.lazyProduct(a.jacobian_xyz);
  const Matrix6x18 bx = wb.lazyProduct(b.jacobian_xyz);
  Matrix6x18 left = ax.lazyProduct(normal_inverse.topLeftCorner<18, 18>());
  Matrix6 left_group = Matrix6::Zero();
  if (b.group >= 0) left_group = ax.lazyProduct(normal_inverse.block<18, 6>(0, 18 + 6 * b.group));
  if (a.group >= 0) {
    const Matrix6 ag = wa.lazyProduct(a.jacobian_group);
    left += ag.lazyProduct(normal_inverse.block<6, 18>(18 + 6 * a.group, 0));
    if (b.group >= 0) {
      left_group += ag.lazyProduct(normal_inverse.block<6, 6>(18 + 6 * a.group, 18 + 6 * b.group));
    }
  }
  Matrix6 hat = left.lazyProduct(bx.transpose());
  if (b.group >= 0) hat += left_group.lazyProduct((wb * b.jacobian_group).transpose());
  return hat;
}

WhitenedSystem Whiten(const std::vector<BlockLinearization>& blocks, int groups,
                      const std::vector<double>& theta, const std::vector<double>& weights) {
  const int columns = 18 + 6 * groups;
  WhitenedSystem system;
  system.sqrt_information.reserve(blocks.size());
  Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(columns, columns);
  system.gradient = Eigen::VectorXd::Zero(columns);
  for (size_t b = 0; b < blocks.size(); ++b) {
    CheckInterrupt();
    system.sqrt_information.push_back(SqrtInformation(blocks[b], theta));
    const Matrix6& W = system.sqrt_information.back();
    const double weight = weights.empty() ? 1.0 : weights[b];
    const Matrix6x18 jx = W.lazyProduct(blocks[b].jacobian_xyz);
    const Matrix6x18 weighted = weight * jx;
    const Vector6 r = W * blocks[b].residual;
    normal.topLeftCorner<18, 18>() += weighted.transpose().lazyProduct(jx);
    system.gradient.head<18>().noalias() += weighted.transpose() * r;
    if (blocks[b].group >= 0) {
      const int c = 18 + 6 * blocks[b].group;
      const Matrix6 jg = W.lazyProduct(blocks[b].jacobian_group);
      system.gradient.segment<6>(c).noalias() += weight * (jg.transpose() * r);
      normal.block<18, 6>(0, c) += weighted.transpose().lazyProduct(jg);
      normal.block<6, 6>(c, c) += weight * jg.transpose().lazyProduct(jg);
    }
  }
  normal = normal.selfadjointView<Eigen::Upper>();
  // Jacobi scaling, so that the tolerance does not depend on the units.
  Eigen::VectorXd scale = normal.diagonal().cwiseSqrt();
  for (int k = 0; k < columns; ++k) {
    if (!(scale(k) > 0.0)) scale(k) = 1.0;
  }
  const Eigen::MatrixXd scaled =
      scale.cwiseInverse().asDiagonal() * normal * scale.cwiseInverse().asDiagonal();
  // Cholesky when every pivot is clear of the tolerance (no gauge), else the
  // eigen-decomposition's pseudo-inverse.
  const Eigen::LLT<Eigen::MatrixXd> llt(scaled);
  if (llt.info() == Eigen::Success &&
      llt.matrixLLT().diagonal().cwiseAbs2().minCoeff() > kCholeskyPivot) {
    system.normal_inverse = scale.cwiseInverse().asDiagonal() *
                            llt.solve(Eigen::MatrixXd::Identity(columns, columns)) *
                            scale.cwiseInverse().asDiagonal();
    return system;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(scaled);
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

namespace {

bool IsFloored(MlNoiseModel model, const std::vector<double>& theta, int component) {
  return theta[component] <= FloorOf(model, theta, component) * (1.0 + 1e-9);
}

// Foerstner's updates until theta settles (tied first when theta is empty:
// one factor per part); components marked `held` stay at the floor. `shares`
// gets each component's share of the whitened variance.
VarianceUpdate IterateComponents(MlNoiseModel model, const std::vector<BlockLinearization>& blocks,
                                 int groups, int max_updates, double length_scale,
                                 const std::vector<bool>& held, std::vector<double>* theta,
                                 std::vector<double>* shares) {
  const int count = ComponentCount(model);
  const bool tie_first = theta->empty();
  if (tie_first) {
    theta->assign(count, 1.0);
    for (int k = 0; k < count; ++k) {
      if (ComponentPart(model, k) == 1) (*theta)[k] = length_scale * length_scale;
    }
  }
  const std::vector<double> start = *theta;
  VarianceUpdate update;
  std::vector<double>& share = *shares;
  share.assign(count, 0.0);
  for (int stage = tie_first ? 0 : 1; stage < 2; ++stage) {
    const bool tied = stage == 0;
    const int max_iterations =
        tied ? kMaxTiedIterations : std::min(kMaxFreeIterations, max_updates);
    for (int iteration = 0; iteration < max_iterations; ++iteration) {
      const WhitenedSystem system = Whiten(blocks, groups, *theta, {});
      std::vector<double> numerator(count, 0.0), denominator(count, 0.0), trace(count, 0.0);
      for (size_t b = 0; b < blocks.size(); ++b) {
        CheckInterrupt();
        // With B_k = W Q_k W^T: r^T W^T B_k W r = u^T Q_k u (u = W^T W r),
        // tr(B_k) = tr(W^T W Q_k), tr(H B_k) = tr(W^T H W Q_k).
        const Matrix6& W = system.sqrt_information[b];
        const Matrix6 hat = HatCross(blocks[b], W, blocks[b], W, system.normal_inverse);
        const Matrix6 information = W.transpose().lazyProduct(W);
        const Matrix6 projected = W.transpose().lazyProduct(hat.lazyProduct(W));
        const Vector6 u = information * blocks[b].residual;
        for (const auto& [k, Q] : blocks[b].components) {
          numerator[k] += u.dot(Q * u);
          const double t = information.cwiseProduct(Q).sum();  // Q symmetric
          trace[k] += t;
          denominator[k] += t - projected.cwiseProduct(Q).sum();
        }
      }
      std::vector<double> next = *theta;
      for (int k = 0; k < count; ++k) {
        double num = numerator[k], den = denominator[k];
        if (tied) {  // one factor per part: sum the part's components
          num = den = 0.0;
          for (int j = 0; j < count; ++j) {
            if (ComponentPart(model, j) == ComponentPart(model, k)) {
              num += numerator[j];
              den += denominator[j];
            }
          }
        }
        if (den > kMinRedundancy) next[k] = (*theta)[k] * num / den;
      }
      ApplyFloor(model, &next);
      const std::vector<double> floored = next;
      for (int k = 0; k < count; ++k) {
        if (held[k]) next[k] = FloorOf(model, floored, k);
      }
      // Each component's share of the whitened variance (they sum to 1).
      const double total = 6.0 * static_cast<double>(blocks.size());
      for (int k = 0; k < count; ++k) share[k] = (*theta)[k] * trace[k] / total;
      const double change = WeightedChange(share, *theta, next);
      *theta = next;
      ++update.updates;
      if (change < kVarianceTolerance) break;
    }
  }
  update.change = WeightedChange(share, start, *theta);
  return update;
}

}  // namespace

VarianceUpdate EstimateVarianceComponents(MlNoiseModel model,
                                          const std::vector<BlockLinearization>& blocks, int groups,
                                          const std::array<bool, kStreams>& repeated,
                                          int max_updates, double length_scale,
                                          std::vector<double>* theta) {
  const int count = ComponentCount(model);
  const std::vector<double> start = theta->empty() ? std::vector<double>{} : *theta;
  std::vector<bool> held(count, false);
  std::vector<double> shares;
  // The first estimate starts every stream at the tied value, so that a
  // repeating stream whose moving readings are noisy can show it (from the
  // floor, the others absorb its noise and it never rises); the test below
  // then holds the repeating streams whose estimate is not significant.
  VarianceUpdate update =
      IterateComponents(model, blocks, groups, max_updates, length_scale, held, theta, &shares);
  if (std::none_of(repeated.begin(), repeated.end(), [](bool r) { return r; })) return update;
  // A repeating stream is seen only through the chain residuals, where
  // its noise and that of the others are hard to tell apart: an estimate
  // within kSignificance standard errors of zero is noise of the others
  // assigned to it, and costs them weight. Such components are held at the floor.
  const Eigen::MatrixXd covariance =
      VarianceComponentCovariance(model, blocks, Whiten(blocks, groups, *theta, {}), *theta);
  bool any = false;
  for (int k = 0; k < count; ++k) {
    if (!repeated[StreamOfComponent(model, k)] || IsFloored(model, *theta, k)) continue;
    held[k] = 1.0 < kSignificance * std::sqrt(covariance(k, k));
    any = any || held[k];
  }
  if (!any) return update;
  const std::vector<double> before = *theta;
  for (int k = 0; k < count; ++k) {
    if (held[k]) (*theta)[k] = FloorOf(model, before, k);
  }
  const VarianceUpdate again =
      IterateComponents(model, blocks, groups, max_updates, length_scale, held, theta, &shares);
  update.updates += again.updates;
  if (!start.empty()) update.change = WeightedChange(shares, start, *theta);
  return update;
}

namespace {

// out += (W J)^T M (W J) of one block (M symmetric), in the columns of the
// unknowns it touches.
void AddCongruence(const BlockLinearization& block, const Matrix6& W, const Matrix6& M,
                   double weight, Eigen::MatrixXd* out) {
  const Matrix6x18 jx = W * block.jacobian_xyz;
  const Matrix6x18 mjx = M * jx;
  out->topLeftCorner<18, 18>().noalias() += weight * jx.transpose() * mjx;
  if (block.group < 0) return;
  const int c = 18 + 6 * block.group;
  const Matrix6 jg = W * block.jacobian_group;
  out->block<18, 6>(0, c).noalias() += weight * mjx.transpose() * jg;
  out->block<6, 18>(c, 0).noalias() += weight * jg.transpose() * mjx;
  out->block<6, 6>(c, c).noalias() += weight * jg.transpose() * M * jg;
}

// The whitened components theta_k W Q_k W^T (at most I) of one block whose k
// has `use`.
std::vector<std::pair<int, Matrix6>> WhitenedComponents(const BlockLinearization& block,
                                                        const Matrix6& W,
                                                        const std::vector<double>& theta,
                                                        const std::vector<bool>& use) {
  std::vector<std::pair<int, Matrix6>> out;
  for (const auto& [k, Q] : block.components) {
    if (use[k]) out.emplace_back(k, theta[k] * W * Q * W.transpose());
  }
  return out;
}

}  // namespace

Eigen::MatrixXd VarianceComponentCovariance(MlNoiseModel model,
                                            const std::vector<BlockLinearization>& blocks,
                                            const WhitenedSystem& system,
                                            const std::vector<double>& theta) {
  const int count = ComponentCount(model);
  const int columns = static_cast<int>(system.normal_inverse.rows());
  std::vector<bool> estimated(count);
  for (int k = 0; k < count; ++k) estimated[k] = !IsFloored(model, theta, k);
  // tr((I - H) A (I - H) B) = tr(A B) - 2 tr(H A B) + tr(H A H B) for A, B
  // block diagonal; the last term is tr(N^+ G_k N^+ G_l), G_k = J~^T Q~_k J~.
  Eigen::MatrixXd fisher = Eigen::MatrixXd::Zero(count, count);
  std::vector<Eigen::MatrixXd> gram(count, Eigen::MatrixXd::Zero(columns, columns));
  for (size_t b = 0; b < blocks.size(); ++b) {
    CheckInterrupt();
    const Matrix6& W = system.sqrt_information[b];
    const Matrix6 hat = HatCross(blocks[b], W, blocks[b], W, system.normal_inverse);
    const auto whitened = WhitenedComponents(blocks[b], W, theta, estimated);
    for (const auto& [k, Qk] : whitened) {
      AddCongruence(blocks[b], W, Qk, 1.0, &gram[k]);
      for (const auto& [l, Ql] : whitened) {
        const Matrix6 product = Qk * Ql;
        fisher(k, l) += product.trace() - 2.0 * (hat * product).trace();
      }
    }
  }
  std::vector<Eigen::MatrixXd> projected(count);
  for (int k = 0; k < count; ++k) {
    if (estimated[k]) projected[k] = system.normal_inverse * gram[k];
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
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(sub);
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

Eigen::MatrixXd NoiseAwareCovariance(const std::vector<BlockLinearization>& blocks,
                                     const WhitenedSystem& system, const std::vector<double>& theta,
                                     const std::vector<double>& weights,
                                     const Eigen::MatrixXd& component_covariance) {
  const int count = static_cast<int>(component_covariance.rows());
  const int columns = static_cast<int>(system.normal_inverse.rows());
  std::vector<bool> use(count);
  for (int k = 0; k < count; ++k) use[k] = component_covariance(k, k) > 0.0;
  Eigen::MatrixXd bias = Eigen::MatrixXd::Zero(columns, columns);
  for (size_t b = 0; b < blocks.size(); ++b) {
    CheckInterrupt();
    const Matrix6& W = system.sqrt_information[b];
    const auto whitened = WhitenedComponents(blocks[b], W, theta, use);
    Matrix6 M = Matrix6::Zero();
    for (const auto& [k, Qk] : whitened) {
      for (const auto& [l, Ql] : whitened) M += component_covariance(k, l) * Qk * Ql;
    }
    if (whitened.empty()) continue;
    AddCongruence(blocks[b], W, 0.5 * (M + M.transpose()), weights.empty() ? 1.0 : weights[b],
                  &bias);
  }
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

double ChiSquareUpperQuantile(int dof, double tail) {
  const double a = 0.5 * dof;
  double low = 0.0, high = 1.0;
  while (UpperGamma(a, 0.5 * high) > tail) high *= 2.0;
  for (int i = 0; i < 200 && high - low > 1e-12 * high; ++i) {
    const double mid = 0.5 * (low + high);
    if (UpperGamma(a, 0.5 * mid) > tail) {
      low = mid;
    } else {
      high = mid;
    }
  }
  return 0.5 * (low + high);
}

}  // namespace hybridreg::ml
