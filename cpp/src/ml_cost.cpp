// Autodiff instantiations of the ML cost functors and their linearisation by
// forward-mode Jets, all on model.hpp's chain.

#include "ml_cost.hpp"

namespace hybridreg::ml {
namespace {

// Tangent columns of one linearisation: X, Y, Z (18), the group pose (6),
// then the readings A, B, C (6 each).
constexpr int kGroupColumn = 18;
constexpr int kReadingColumn = 24;
constexpr int kColumns = 42;
using Jet = ceres::Jet<double, kColumns>;
using JetPrior = ceres::Jet<double, 12>;

// pose (+) (phi, rho) with the 6 perturbations as Jets of columns
// offset .. offset + 5, evaluated at zero.
template <typename J>
Rigid<J> Perturbed(const Pose& pose, int offset) {
  J phi[3];
  Rigid<J> out;
  for (int k = 0; k < 3; ++k) phi[k] = J(0.0, offset + k);
  Eigen::Matrix<J, 3, 3> step;
  ceres::AngleAxisToRotationMatrix(phi, step.data());  // column-major, as Eigen
  out.rotation = pose.topLeftCorner<3, 3>().cast<J>() * step;
  for (int k = 0; k < 3; ++k) {
    out.translation(k) = J(pose(k, 3)) + J(0.0, offset + 3 + k);
  }
  return out;
}

template <int N>
void Unpack(const ceres::Jet<double, N>* jets, int offset, int columns, Vector6* value,
            Eigen::Matrix<double, 6, Eigen::Dynamic>* derivative) {
  derivative->resize(6, columns);
  for (int row = 0; row < 6; ++row) {
    (*value)(row) = jets[row].a;
    derivative->row(row) = jets[row].v.segment(offset, columns).transpose();
  }
}

}  // namespace

int StreamOf(Lock lock) {
  switch (lock) {
    case Lock::kA: return 0;
    case Lock::kB: return 1;
    case Lock::kC: return 2;
    case Lock::kNone: return -1;
  }
  return -1;
}

ceres::CostFunction* MlChainResidual::Create(const Pose& tracker_from_marker,
                                             const Pose& base_from_flange,
                                             const Pose& platform_from_tool, Lock locked,
                                             const Matrix6& sqrt_information) {
  auto* functor = new MlChainResidual(tracker_from_marker, base_from_flange, platform_from_tool,
                                      locked, sqrt_information);
  if (locked == Lock::kNone) {
    return new ceres::AutoDiffCostFunction<MlChainResidual, 6, 4, 3, 4, 3, 4, 3>(functor);
  }
  return new ceres::AutoDiffCostFunction<MlChainResidual, 6, 4, 3, 4, 3, 4, 3, 4, 3>(functor);
}

ceres::CostFunction* MlPriorResidual::Create(const Pose& reading,
                                             const Matrix6& sqrt_information) {
  return new ceres::AutoDiffCostFunction<MlPriorResidual, 6, 4, 3>(
      new MlPriorResidual(reading, sqrt_information));
}

BlockLinearization LinearizeChain(const Pose& A, const Pose& B, const Pose& C, Lock locked,
                                  const Pose& X, const Pose& Y, const Pose& Z,
                                  const Pose& group) {
  const int stream = StreamOf(locked);
  const std::array<const Pose*, 3> readings{&A, &B, &C};
  std::array<Rigid<Jet>, 3> factors;
  for (int s = 0; s < 3; ++s) {
    factors[s] = s == stream ? Perturbed<Jet>(group, kGroupColumn)
                             : Perturbed<Jet>(*readings[s], kReadingColumn + 6 * s);
  }
  Jet jets[6];
  MinimalResidual6(ChainMeasurement(factors[0], factors[1], factors[2], Perturbed<Jet>(X, 0),
                                    Perturbed<Jet>(Y, 6), Perturbed<Jet>(Z, 12)),
                   jets);
  BlockLinearization block;
  Eigen::Matrix<double, 6, Eigen::Dynamic> derivative;
  Unpack(jets, 0, 18, &block.residual, &derivative);
  block.jacobian_xyz = derivative;
  if (stream >= 0) {
    Unpack(jets, kGroupColumn, 6, &block.residual, &derivative);
    block.jacobian_group = derivative;
  }
  for (int s = 0; s < 3; ++s) {
    if (s == stream) continue;
    Unpack(jets, kReadingColumn + 6 * s, 6, &block.residual, &derivative);
    block.reading[s] = derivative;
    block.noisy[s] = true;
  }
  return block;
}

BlockLinearization LinearizePrior(const Pose& reading, int stream, const Pose& group) {
  const Rigid<JetPrior> g = Perturbed<JetPrior>(group, 0);
  const Rigid<JetPrior> m = Perturbed<JetPrior>(reading, 6);
  const Eigen::Matrix<JetPrior, 3, 3> difference = m.rotation.transpose() * g.rotation;
  JetPrior jets[6];
  ceres::RotationMatrixToAngleAxis(difference.data(), jets);
  for (int k = 0; k < 3; ++k) jets[3 + k] = g.translation(k) - m.translation(k);
  BlockLinearization block;
  Eigen::Matrix<double, 6, Eigen::Dynamic> derivative;
  Unpack(jets, 0, 6, &block.residual, &derivative);
  block.jacobian_group = derivative;
  Unpack(jets, 6, 6, &block.residual, &derivative);
  block.reading[stream] = derivative;
  block.noisy[stream] = true;
  return block;
}

}  // namespace hybridreg::ml
