#include "ml_noise.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "hybridreg/interrupt.hpp"
#include "min_norm.hpp"

namespace hybridreg::ml {
namespace {

// Relative model: a reading's covariance gets this fraction of its stream's
// mean per-axis variance added per part (a zero angle or a zero translation
// component would make it singular; the paper's model gives it no noise).
constexpr double kRelativeFloor = 1e-4;
// A block covariance that is singular to round-off gets this on the diagonal
// of its Jacobi-scaled (unit-diagonal) form.
constexpr double kCovarianceRoundOff = 1e-12;
// Pseudo-inverse of the Jacobi-scaled normal matrix: eigenvalues below this
// fraction of the largest are dropped (a gauge, e.g. a translating C).
constexpr double kNormalTolerance = 1e-10;
// An update that moves the covariances by less than this ends the iteration
// (as in the fit, ml_problem.cpp: the estimate barely depends on the rest).
constexpr double kVarianceTolerance = 1e-2;
// The tied stage gives the free one a common start of the right scale: one
// update does, and the fit's later updates refine it.
constexpr int kMaxTiedIterations = 1;
// A variance component of a stream whose locked readings repeat is kept
// only when it exceeds this many of its standard errors (one-sided 5 %).
constexpr double kSignificance = 1.645;
// Below this the denominator of a component holds no information.
constexpr double kMinRedundancy = 1e-9;
constexpr double kMinVariance = 1e-300;
// Fisher scoring is used where Foerstner's update moves no component by
// more than this factor, and a scoring step moves none by more than it.
constexpr double kScoringRange = 2.0;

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

// The relative model's covariance of a reading of stream s at p = 1, with
// its floor (so positive definite).
Matrix6 RelativeCovariance(const RelativeScales& scales, int s, const Pose& reading) {
  Matrix6 Q = RelativeUnitCovariance(reading);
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

void AddNoiseFactors(MlNoiseModel model, const RelativeScales& scales,
                     const std::array<const Pose*, 3>& readings, BlockLinearization* block) {
  block->factor_count = 0;
  auto add = [block](int component, const Matrix6x3& factor) {
    block->factors[block->factor_count++] = {component, factor};
  };
  for (int s = 0; s < 3; ++s) {
    if (!block->noisy[s]) continue;
    const Matrix6& J = block->reading[s];
    if (model == MlNoiseModel::kAbsolute) {  // S_s = I per part
      add(2 * s, J.leftCols<3>());
      add(2 * s + 1, J.rightCols<3>());
    } else {
      const Matrix6 L = RelativeCovariance(scales, s, *readings[s]).llt().matrixL();
      const Matrix6 F = J * L;
      add(s, F.leftCols<3>());
      add(s, F.rightCols<3>());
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

namespace {

// Cauchy's IRLS weight rho'(s) at s = |W r|^2 (1 without a robust loss).
double RobustWeight(const WhitenedBlock& block, double robust_scale) {
  if (!(robust_scale > 0.0)) return 1.0;
  return 1.0 / (1.0 + block.residual.squaredNorm() / (robust_scale * robust_scale));
}

// *upper += weight M^T M, upper triangle only.
template <int K, int N>
void AddUpper(const Eigen::Matrix<double, K, N>& M, double weight,
              Eigen::Matrix<double, N, N>* upper) {
  for (int j = 0; j < N; ++j) {
    for (int i = 0; i <= j; ++i) (*upper)(i, j) += weight * M.col(i).dot(M.col(j));
  }
}

// A symmetric matrix over the unknowns' columns (X, Y, Z, then 6 per
// group) summed from blocks in fixed-size pieces, which Eigen unrolls and
// vectorises (+= on blocks of a dynamic matrix was a third of the time): the
// X, Y, Z block, and per group its cross and diagonal blocks (no residual
// block touches two groups, so the rest is zero).
class PieceSums {
 public:
  explicit PieceSums(int groups)
      : xyz_(Matrix18::Zero()),
        cross_(groups, Matrix18x6::Zero()),
        group_(groups, Matrix6::Zero()) {}

  // += weight M^T M for M = [x | g], the rows of one whitened block in the
  // X, Y, Z columns (x, none for a prior) and in its group's (g, none for
  // group < 0).
  // Column dot products, and the symmetric blocks' upper triangles only:
  // at these sizes twice as fast as Eigen's lazy products.
  template <int K>
  void AddOuter(const Eigen::Matrix<double, K, 18>& x, const Eigen::Matrix<double, K, 6>& g,
                bool prior, int group, double weight) {
    if (!prior) AddUpper(x, weight, &xyz_);
    if (group < 0) return;
    if (!prior) {
      for (int j = 0; j < 6; ++j) {
        for (int i = 0; i < 18; ++i) cross_[group](i, j) += weight * x.col(i).dot(g.col(j));
      }
    }
    AddUpper(g, weight, &group_[group]);
  }

  Eigen::MatrixXd Full() const {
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

 private:
  using Matrix18 = Eigen::Matrix<double, 18, 18>;
  using Matrix18x6 = Eigen::Matrix<double, 18, 6>;
  Matrix18 xyz_;
  std::vector<Matrix18x6> cross_;
  std::vector<Matrix6> group_;
};

int GroupColumn(const BlockLinearization& block) {
  return block.group >= 0 ? 18 + 6 * block.group : -1;
}

// Per noise factor F of the block (of component k), its whitened W F into
// *whitened and G_k += (W J)^T (W F) (W F)^T (W J): G_k / theta_k's share of
// sum (W J)^T W Q_k W^T (W J), which the hat traces and the components'
// Fisher information need.
void AddFactorGrams(const BlockLinearization& block, const WhitenedBlock& w,
                    std::array<Matrix6x3, 6>* whitened, std::vector<PieceSums>* gram) {
  for (int f = 0; f < block.factor_count; ++f) {
    (*whitened)[f] = w.W.lazyProduct(block.factors[f].factor);
    const Eigen::Matrix<double, 3, 18> x = (*whitened)[f].transpose().lazyProduct(w.xyz);
    const Eigen::Matrix<double, 3, 6> g = (*whitened)[f].transpose().lazyProduct(w.group);
    (*gram)[block.factors[f].component].AddOuter<3>(x, g, block.prior, block.group, 1.0);
  }
}

// Foerstner's sums of one pass, per component k: sum u^T Q_k u (u = W^T W r),
// sum tr(W^T W Q_k), and G_k = sum J^T W^T W Q_k W^T W J, from which
// tr(H W Q_k W^T) = tr(N^+ G_k) once N is complete: one pass per update.
// And the Fisher information of theta without the hat terms,
// 1/2 sum tr(B_k B_l) (B_k = W Q_k W^T): the scoring step's metric.
struct ComponentSums {
  ComponentSums(int count, int groups)
      : numerator(count, 0.0),
        trace(count, 0.0),
        gram(count, PieceSums(groups)),
        information(Eigen::MatrixXd::Zero(count, count)) {}
  std::vector<double> numerator, trace;
  std::vector<PieceSums> gram;
  Eigen::MatrixXd information;
  double blocks = 0.0;
};

// One pass: the normal equations at theta and, when sums is set, Foerstner's sums.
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

}  // namespace

WhitenedSystem Whiten(const BlockSource& blocks, int groups, const std::vector<double>& theta,
                      double robust_scale) {
  return Accumulate(blocks, groups, theta, robust_scale, nullptr);
}

namespace {

bool IsFloored(MlNoiseModel model, const std::vector<double>& theta, int component) {
  return theta[component] <= FloorOf(model, theta, component) * (1.0 + 1e-9);
}

// Fisher scoring on the REML likelihood: theta + F^-1 s over the free
// components, with the score s_k = (num_k - den_k) / 2 of Foerstner's sums
// and F without its hat terms (a metric only: the fixed point s = 0 is
// Foerstner's). It takes a few updates where Foerstner's takes tens (its
// convergence is linear, slow for components that are hard to tell apart).
// Each component moves by at most a factor kScoringRange; empty when F is
// singular.
std::vector<double> ScoringStep(const Eigen::MatrixXd& information,
                                const std::vector<double>& numerator,
                                const std::vector<double>& denominator,
                                const std::vector<bool>& held, const std::vector<double>& theta) {
  std::vector<int> free;
  for (size_t k = 0; k < theta.size(); ++k) {
    if (!held[k] && denominator[k] > kMinRedundancy && information(k, k) > 0.0) {
      free.push_back(static_cast<int>(k));
    }
  }
  const int m = static_cast<int>(free.size());
  Eigen::MatrixXd F(m, m);
  Eigen::VectorXd score(m);
  for (int i = 0; i < m; ++i) {
    score(i) = 0.5 * (numerator[free[i]] - denominator[free[i]]);
    for (int j = 0; j < m; ++j) F(i, j) = information(free[i], free[j]);
  }
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(F);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return {};
  const Eigen::VectorXd step = ldlt.solve(score);
  std::vector<double> next = theta;
  for (int i = 0; i < m; ++i) {
    const double value = theta[free[i]];
    next[free[i]] = std::clamp(value + step(i), value / kScoringRange, value * kScoringRange);
  }
  return next;
}

// Foerstner's update theta_k num_k / den_k (tied: the sums of each part).
std::vector<double> FoerstnerStep(MlNoiseModel model, const std::vector<double>& numerator,
                                  const std::vector<double>& denominator, bool tied,
                                  const std::vector<double>& theta) {
  const int count = static_cast<int>(theta.size());
  std::vector<double> next = theta;
  for (int k = 0; k < count; ++k) {
    double num = numerator[k], den = denominator[k];
    if (tied) {
      num = den = 0.0;
      for (int j = 0; j < count; ++j) {
        if (ComponentPart(model, j) == ComponentPart(model, k)) {
          num += numerator[j];
          den += denominator[j];
        }
      }
    }
    if (den > kMinRedundancy) next[k] = theta[k] * num / den;
  }
  return next;
}

// One update from the sums of a pass at theta: a scoring step (Foerstner's
// when tied, far from the fixed point, or when scoring fails), floored, `held` components at the
// floor. share gets each component's share of the whitened variance, change
// how much the update moves the covariances.
std::vector<double> NextTheta(MlNoiseModel model, const ComponentSums& sums,
                              const WhitenedSystem& system, bool tied,
                              const std::vector<bool>& held, const std::vector<double>& theta,
                              std::vector<double>* share, double* change) {
  const int count = ComponentCount(model);
  std::vector<double> denominator(count, 0.0);
  for (int k = 0; k < count; ++k) {
    denominator[k] = sums.trace[k] - system.normal_inverse.cwiseProduct(sums.gram[k].Full()).sum();
  }
  // Scoring for the components near the fixed point (Foerstner's ratio within
  // a factor kScoringRange), Foerstner's for the rest: far from it, Newton's
  // step in theta is no guide, and Foerstner's multiplicative one stays
  // positive and robust. Per component, so that one component falling to
  // the floor does not hold the others to Foerstner's linear convergence.
  std::vector<double> next = FoerstnerStep(model, sums.numerator, denominator, tied, theta);
  if (!tied) {
    std::vector<bool> far = held;
    for (int k = 0; k < count; ++k) {
      if (next[k] > theta[k] * kScoringRange || next[k] < theta[k] / kScoringRange) far[k] = true;
    }
    const std::vector<double> scored =
        ScoringStep(sums.information, sums.numerator, denominator, far, theta);
    for (int k = 0; k < count && !scored.empty(); ++k) {
      if (!far[k]) next[k] = scored[k];
    }
  }
  ApplyFloor(model, &next);
  const std::vector<double> floored = next;
  for (int k = 0; k < count; ++k) {
    if (held[k]) next[k] = FloorOf(model, floored, k);
  }
  // They sum to 1.
  share->assign(count, 0.0);
  for (int k = 0; k < count; ++k) (*share)[k] = theta[k] * sums.trace[k] / (6.0 * sums.blocks);
  *change = WeightedChange(*share, theta, next);
  return next;
}

// Updates until theta settles (tied first when theta is empty: one factor
// per part); components marked `held` stay at the floor. `shares` gets each
// component's share of the whitened variance.
VarianceUpdate IterateComponents(MlNoiseModel model, const BlockSource& blocks, int groups,
                                 int max_updates, double length_scale,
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
  for (int stage = tie_first ? 0 : 1; stage < 2; ++stage) {
    const bool tied = stage == 0;
    const int max_iterations = tied ? kMaxTiedIterations : max_updates;
    for (int iteration = 0; iteration < max_iterations; ++iteration) {
      ComponentSums sums(count, groups);
      update.system = Accumulate(blocks, groups, *theta, 0.0, &sums);
      update.system_theta = *theta;
      double change = 0.0;
      *theta = NextTheta(model, sums, update.system, tied, held, *theta, shares, &change);
      ++update.updates;
      if (change < kVarianceTolerance) break;
    }
  }
  update.change = WeightedChange(*shares, start, *theta);
  return update;
}

}  // namespace

VarianceUpdate EstimateVarianceComponents(MlNoiseModel model, const BlockSource& blocks, int groups,
                                          const std::array<bool, kStreams>& repeated,
                                          int max_updates, double length_scale,
                                          std::vector<double>* theta) {
  const int count = ComponentCount(model);
  const std::vector<double> start = theta->empty() ? std::vector<double>{} : *theta;
  std::vector<double> shares;
  std::vector<bool> held(count, false);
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
      VarianceComponentCovariance(model, blocks, Whiten(blocks, groups, *theta, 0.0), *theta);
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
  const int updates = update.updates;
  update =
      IterateComponents(model, blocks, groups, max_updates, length_scale, held, theta, &shares);
  update.updates += updates;
  if (!start.empty()) update.change = WeightedChange(shares, start, *theta);
  return update;
}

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
