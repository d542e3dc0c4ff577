#include "normal_equations.hpp"

#include <Eigen/Geometry>
#include <stdexcept>

#include "hybridreg/interrupt.hpp"
#include "hybridreg/model.hpp"

namespace hybridreg {
namespace {

void ToBlocks(const Pose& pose, double* q, double* t) {
  const Eigen::Quaterniond quaternion(Eigen::Matrix3d(pose.topLeftCorner<3, 3>()));
  Eigen::Map<Eigen::Vector4d> q_map(q);
  Eigen::Map<Eigen::Vector3d> t_map(t);
  q_map = quaternion.normalized().coeffs();
  t_map = pose.topRightCorner<3, 1>();
}

// Tangent columns that the rotation rows touch (phi_x, phi_y, phi_z): the
// rotation residual does not depend on any translation.
constexpr int kRotationColumns[9] = {0, 1, 2, 6, 7, 8, 12, 13, 14};

}  // namespace

Parameters MakeParameters(const Pose& X, const Pose& Y, const Pose& Z) {
  Parameters p;
  ToBlocks(X, p.q_x, p.t_x);
  ToBlocks(Y, p.q_y, p.t_y);
  ToBlocks(Z, p.q_z, p.t_z);
  return p;
}

Pose FromBlocks(const double* q, const double* t) {
  const Eigen::Quaterniond quaternion = Eigen::Map<const Eigen::Quaterniond>(q).normalized();
  return MakePose(quaternion.toRotationMatrix(), Eigen::Map<const Eigen::Vector3d>(t));
}

Parameters Plus(const Parameters& p, const Vector18d& step) {
  Parameters moved = p;
  const RightQuaternionManifold manifold;
  manifold.Plus(p.q_x, step.data() + 0, moved.q_x);
  manifold.Plus(p.q_y, step.data() + 6, moved.q_y);
  manifold.Plus(p.q_z, step.data() + 12, moved.q_z);
  for (int k = 0; k < 3; ++k) {
    moved.t_x[k] += step(3 + k);
    moved.t_y[k] += step(9 + k);
    moved.t_z[k] += step(15 + k);
  }
  return moved;
}

std::vector<HybridTangentResidual> MakeTangentResiduals(const Poses& A, const Poses& B,
                                                        const Poses& C, double w_rot,
                                                        double w_trans) {
  std::vector<HybridTangentResidual> residuals;
  residuals.reserve(A.size());
  for (std::size_t i = 0; i < A.size(); ++i) {
    residuals.emplace_back(PnMeasurement(A[i], B[i], C[i], w_rot, w_trans));
  }
  return residuals;
}

ceres::LossFunction* MakeLoss(PnLoss loss, double scale) {
  switch (loss) {
    case PnLoss::kNone:
      return nullptr;
    case PnLoss::kHuber:
      return new ceres::HuberLoss(scale);
    case PnLoss::kCauchy:
      return new ceres::CauchyLoss(scale);
    case PnLoss::kSoftL1:
      return new ceres::SoftLOneLoss(scale);
  }
  throw std::invalid_argument("unknown PnLoss");
}

NormalEquations Linearize(const std::vector<HybridTangentResidual>& residuals, const Parameters& p,
                          const LinearizeOptions& options) {
  // Sums over the measurements in compact form; small lazy products keep
  // Eigen off its general (blocked) matrix product, which costs more than
  // the arithmetic at these sizes.
  using Matrix9d = Eigen::Matrix<double, 9, 9>;
  Matrix9d normal_rot = Matrix9d::Zero();
  Matrix9d meat_rot = Matrix9d::Zero();
  NormalEquations equations;
  HybridTangentResidual::TangentJacobian jacobian;
  HybridTangentResidual::TangentMatrix curvature;
  Eigen::Matrix<double, 12, 1> residual;
  Matrix9d rotation_rows;  // rows 0-8, kRotationColumns
  const Eigen::Index n = static_cast<Eigen::Index>(residuals.size());
  for (Eigen::Index i = 0; i < n; ++i) {
    CheckInterrupt();
    residuals[i].Evaluate(p.q_x, p.t_x, p.q_y, p.t_y, p.q_z, p.t_z, residual.data(), &jacobian,
                          options.curvature ? &curvature : nullptr);
    const double squared = residual.squaredNorm();
    for (int c = 0; c < 9; ++c) rotation_rows.col(c) = jacobian.block<9, 1>(0, kRotationColumns[c]);
    const auto translation_rows = jacobian.bottomRows<3>();
    if (options.loss == nullptr) {
      normal_rot.noalias() += rotation_rows.transpose().lazyProduct(rotation_rows);
      equations.normal_trans.noalias() +=
          translation_rows.transpose().lazyProduct(translation_rows);
      equations.gradient.noalias() += jacobian.transpose().lazyProduct(residual);
      equations.cost += squared;
      if (options.curvature) equations.curvature += curvature;
      continue;
    }
    double rho[3];
    options.loss->Evaluate(squared, rho);
    const Matrix9d rot = rotation_rows.transpose().lazyProduct(rotation_rows);
    const Matrix18d trans = translation_rows.transpose().lazyProduct(translation_rows);
    normal_rot.noalias() += rho[1] * rot;
    equations.normal_trans.noalias() += rho[1] * trans;
    meat_rot.noalias() += (rho[1] * rho[1]) * rot;
    equations.meat_trans.noalias() += (rho[1] * rho[1]) * trans;
    equations.gradient.noalias() += rho[1] * jacobian.transpose().lazyProduct(residual);
    equations.cost += rho[0];
    if (options.curvature) equations.curvature += rho[1] * curvature;
  }
  for (int r = 0; r < 9; ++r) {
    for (int c = 0; c < 9; ++c) {
      equations.normal_rot(kRotationColumns[r], kRotationColumns[c]) = normal_rot(r, c);
      equations.meat_rot(kRotationColumns[r], kRotationColumns[c]) = meat_rot(r, c);
    }
  }
  return equations;
}

}  // namespace hybridreg
