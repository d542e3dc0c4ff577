#include "ml_noise.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include "ml_noise_internal.hpp"

namespace hybridreg::ml {
namespace {

// Relative model: a reading's covariance gets this fraction of its stream's
// mean per-axis variance added per part (a zero angle or a zero translation
// component would make it singular; the paper's model gives it no noise).
constexpr double kRelativeFloor = 1e-4;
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

// The relative model's covariance of a reading of stream s at p = 1, with
// its floor (so positive definite).
Matrix6 RelativeCovariance(const RelativeScales& scales, int s, const Pose& reading) {
  Matrix6 Q = RelativeUnitCovariance(reading);
  for (int p = 0; p < 2; ++p) {
    Q.block<3, 3>(3 * p, 3 * p).diagonal().array() += kRelativeFloor * scales[s](p);
  }
  return Q;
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

int StreamOfComponent(MlNoiseModel model, int component) {
  return model == MlNoiseModel::kAbsolute ? component / 2 : component;
}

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

bool IsFloored(MlNoiseModel model, const std::vector<double>& theta, int component) {
  return theta[component] <= FloorOf(model, theta, component) * (1.0 + 1e-9);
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
