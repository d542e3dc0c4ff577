// Autodiff instantiations of the ML cost functors and their linearisation by
// forward-mode Jets, all on model.hpp's chain.

#include "ml_cost.hpp"

#include <cmath>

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
    case Lock::kA:
      return 0;
    case Lock::kB:
      return 1;
    case Lock::kC:
      return 2;
    case Lock::kNone:
      return -1;
  }
  return -1;
}

BlockLinearization LinearizeChainAutodiff(const Pose& A, const Pose& B, const Pose& C, Lock locked,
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

BlockLinearization LinearizeChain(const Pose& A, const Pose& B, const Pose& C, Lock locked,
                                  const Pose& X, const Pose& Y, const Pose& Z, const Pose& group) {
  const int stream = StreamOf(locked);
  const Pose& a = stream == 0 ? group : A;
  const Pose& b = stream == 1 ? group : B;
  const Pose& c = stream == 2 ? group : C;
  const Eigen::Matrix3d ra = a.topLeftCorner<3, 3>(), rb = b.topLeftCorner<3, 3>(),
                        rc = c.topLeftCorner<3, 3>(), rx = X.topLeftCorner<3, 3>(),
                        ry = Y.topLeftCorner<3, 3>(), rz = Z.topLeftCorner<3, 3>();
  const Eigen::Vector3d tc = c.topRightCorner<3, 1>(), tx = X.topRightCorner<3, 1>();
  const MeasurementSides<double> sides = ChainMeasurement(a, b, c, X, Y, Z);
  BlockLinearization block;
  MinimalResidual6(sides, block.residual.data());
  const Eigen::Matrix3d E = sides.rhs_rotation.transpose() * sides.lhs_rotation;
  const Eigen::Matrix3d jinv = InverseRightJacobian(block.residual.head<3>());
  const Eigen::Matrix3d right = -jinv * E.transpose();  // for R_rhs -> R_rhs Exp(psi)
  const Eigen::Vector3d u = rz * tc + Z.topRightCorner<3, 1>();
  const Eigen::Vector3d p = rb * u + b.topRightCorner<3, 1>();
  const Eigen::Matrix3d ryrb = ry * rb;
  // d r / d (phi, rho) of each factor (the table in docs/ml.md, at any residual).
  std::array<Matrix6, 3> factor;
  for (Matrix6& f : factor) f.setZero();
  factor[0].topLeftCorner<3, 3>() = jinv * rx.transpose();
  factor[0].bottomLeftCorner<3, 3>() = -ra * Skew(tx);
  factor[0].bottomRightCorner<3, 3>().setIdentity();
  factor[1].topLeftCorner<3, 3>() = right * (rz * rc).transpose();
  factor[1].bottomLeftCorner<3, 3>() = ryrb * Skew(u);
  factor[1].bottomRightCorner<3, 3>() = -ry;
  factor[2].topLeftCorner<3, 3>() = right;
  factor[2].bottomRightCorner<3, 3>() = -ryrb * rz;
  block.jacobian_xyz.block<3, 3>(0, 0) = jinv;
  block.jacobian_xyz.block<3, 3>(3, 3) = ra;
  block.jacobian_xyz.block<3, 3>(0, 6) = right * (rb * rz * rc).transpose();
  block.jacobian_xyz.block<3, 3>(3, 6) = ry * Skew(p);
  block.jacobian_xyz.block<3, 3>(3, 9) = -Eigen::Matrix3d::Identity();
  block.jacobian_xyz.block<3, 3>(0, 12) = right * rc.transpose();
  block.jacobian_xyz.block<3, 3>(3, 12) = ryrb * rz * Skew(tc);
  block.jacobian_xyz.block<3, 3>(3, 15) = -ryrb;
  for (int s = 0; s < 3; ++s) {
    if (s == stream) {
      block.jacobian_group = factor[s];
    } else {
      block.reading[s] = factor[s];
      block.noisy[s] = true;
    }
  }
  return block;
}

BlockLinearization LinearizePrior(const Pose& reading, int stream, const Pose& group) {
  BlockLinearization block;
  block.prior = true;
  block.residual = PriorResidual(reading, group);
  // E = R_M^T R_G = Exp(r): G (+) phi moves r by Jr^-1 phi, M (+) phi by
  // -Jr^-1 E^T phi (E Exp(d) = Exp(E d) E); translations by +-I.
  const Eigen::Matrix3d jinv = InverseRightJacobian(block.residual.head<3>());
  const Eigen::Matrix3d E = reading.topLeftCorner<3, 3>().transpose() * group.topLeftCorner<3, 3>();
  block.jacobian_group.topLeftCorner<3, 3>() = jinv;
  block.jacobian_group.bottomRightCorner<3, 3>().setIdentity();
  block.reading[stream].topLeftCorner<3, 3>() = -jinv * E.transpose();
  block.reading[stream].bottomRightCorner<3, 3>() = -Eigen::Matrix3d::Identity();
  block.noisy[stream] = true;
  return block;
}

BlockLinearization LinearizePriorAutodiff(const Pose& reading, int stream, const Pose& group) {
  const Rigid<JetPrior> g = Perturbed<JetPrior>(group, 0);
  const Rigid<JetPrior> m = Perturbed<JetPrior>(reading, 6);
  const Eigen::Matrix<JetPrior, 3, 3> difference = m.rotation.transpose() * g.rotation;
  JetPrior jets[6];
  ceres::RotationMatrixToAngleAxis(difference.data(), jets);
  for (int k = 0; k < 3; ++k) jets[3 + k] = g.translation(k) - m.translation(k);
  BlockLinearization block;
  block.prior = true;
  Eigen::Matrix<double, 6, Eigen::Dynamic> derivative;
  Unpack(jets, 0, 6, &block.residual, &derivative);
  block.jacobian_group = derivative;
  Unpack(jets, 6, 6, &block.residual, &derivative);
  block.reading[stream] = derivative;
  block.noisy[stream] = true;
  return block;
}

Vector6 ChainResidual(const Pose& A, const Pose& B, const Pose& C, Lock locked, const Pose& X,
                      const Pose& Y, const Pose& Z, const Pose& group) {
  const int stream = StreamOf(locked);
  Vector6 residual;
  MinimalResidual6(ChainMeasurement(stream == 0 ? group : A, stream == 1 ? group : B,
                                    stream == 2 ? group : C, X, Y, Z),
                   residual.data());
  return residual;
}

Vector6 PriorResidual(const Pose& reading, const Pose& group) {
  const Eigen::Matrix3d difference =
      reading.topLeftCorner<3, 3>().transpose() * group.topLeftCorner<3, 3>();
  Vector6 residual;
  ceres::RotationMatrixToAngleAxis(difference.data(), residual.data());
  residual.tail<3>() = group.topRightCorner<3, 1>() - reading.topRightCorner<3, 1>();
  return residual;
}

}  // namespace hybridreg::ml
