#include "noise.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "hybridreg/config.hpp"
#include "hybridreg/interrupt.hpp"
#include "hybridreg/model.hpp"
#include "linalg.hpp"
#include "pn_internal.hpp"
#include "stats.hpp"

namespace hybridreg {

// flatten: GCC -O2 leaves the chain's 3 x 3 products as calls otherwise.
HYBRIDREG_FLATTEN void ComputeSquaredParts(const Poses& A, const Poses& B, const Poses& C,
                                           const Pose& X, const Pose& Y, const Pose& Z,
                                           Eigen::VectorXd* rot, Eigen::VectorXd* trans) {
  const Eigen::Index n = static_cast<Eigen::Index>(A.size());
  rot->resize(n);
  trans->resize(n);
  const Rigid<double> x = ToRigid(X), y = ToRigid(Y), z = ToRigid(Z);
  for (Eigen::Index i = 0; i < n; ++i) {
    CheckInterrupt();
    const SquaredParts parts = SquaredResidualParts(
        ChainMeasurement(ToRigid(A[i]), ToRigid(B[i]), ToRigid(C[i]), x, y, z));
    (*rot)(i) = parts.rotation;
    (*trans)(i) = parts.translation;
  }
}

HatTraces ComputeHatTraces(const Matrix18d& normal_rot, const Matrix18d& normal_trans) {
  // N^+ from the Jacobi-scaled N (units differ between the columns).
  const Matrix18d normal = normal_rot + normal_trans;
  Vector18d scale = normal.diagonal().cwiseSqrt();
  for (int k = 0; k < 18; ++k) {
    if (!(scale(k) > 0.0)) scale(k) = 1.0;
  }
  const Vector18d inverse_scale = scale.cwiseInverse();
  const Matrix18d scaled = inverse_scale.asDiagonal() * normal * inverse_scale.asDiagonal();
  // Full rank (the usual case): the inverse from a Cholesky, decided as in
  // SolveMinNorm (every eigenvalue above the tolerance); otherwise the
  // eigen-decomposition, undetermined directions dropped.
  HatTraces traces;
  Matrix18d scaled_inverse;
  const double gershgorin = scaled.cwiseAbs().rowwise().sum().maxCoeff();
  const Eigen::LLT<Matrix18d> shifted(scaled - (1.5 * kHatRankTolerance * gershgorin) *
                                                   Matrix18d::Identity());
  const Eigen::LLT<Matrix18d> cholesky(scaled);
  if (shifted.info() == Eigen::Success && cholesky.info() == Eigen::Success) {
    scaled_inverse = cholesky.solve(Matrix18d::Identity());
  } else {
    const SymmetricEigen eigen = EigenDecompose(scaled);
    const Eigen::VectorXd& values = eigen.eigenvalues();
    const double threshold = kHatRankTolerance * values.maxCoeff();
    Vector18d inverse_values = Vector18d::Zero();
    for (int k = 0; k < 18; ++k) {
      if (values(k) > threshold) {
        inverse_values(k) = 1.0 / values(k);
      } else {
        ++traces.rank_deficiency;
      }
    }
    scaled_inverse =
        eigen.eigenvectors() * inverse_values.asDiagonal() * eigen.eigenvectors().transpose();
  }
  const Matrix18d scaled_rot = inverse_scale.asDiagonal() * normal_rot * inverse_scale.asDiagonal();
  const Matrix18d scaled_trans =
      inverse_scale.asDiagonal() * normal_trans * inverse_scale.asDiagonal();
  // tr(M S) = sum_ij M_ij S_ji, S symmetric.
  traces.rot = scaled_rot.cwiseProduct(scaled_inverse).sum();
  traces.trans = scaled_trans.cwiseProduct(scaled_inverse).sum();
  return traces;
}

VarianceComponents ResidualSigmasFromParts(const HatTraces& traces, const Eigen::VectorXd& rot,
                                           const Eigen::VectorXd& trans, bool robust,
                                           double length) {
  const double dof = kDofPerPart * static_cast<double>(rot.size());
  // One part's variance from its squared residuals; a redundancy below 1
  // (n <= 3: no redundancy at all) would divide by ~0.
  const auto variance = [&](const Eigen::VectorXd& squared, double trace, double* redundancy) {
    *redundancy = std::max(dof - trace, 1.0);
    return robust ? Median(squared) / kChiSquare3Median * dof / *redundancy
                  : squared.sum() / *redundancy;
  };
  VarianceComponents sigmas;
  sigmas.rank_deficiency = traces.rank_deficiency;
  const double variance_rot = variance(rot, traces.rot, &sigmas.redundancy_rot);
  const double variance_trans = variance(trans, traces.trans, &sigmas.redundancy_trans);
  sigmas.sigma_rot = std::max(std::sqrt(variance_rot), kMinSigmaRotation);
  sigmas.sigma_trans = std::max(std::sqrt(variance_trans), kMinSigmaTranslationRelative * length);
  return sigmas;
}

VarianceComponents EstimateResidualSigmasUnchecked(const Poses& A, const Poses& B, const Poses& C,
                                                   const Pose& X, const Pose& Y, const Pose& Z,
                                                   double w_rot, double w_trans, bool robust) {
  // The normal matrices of the weighted Jacobian, without any loss.
  const NormalEquations equations =
      Linearize(MakeTangentResiduals(A, B, C, w_rot, w_trans), MakeParameters(X, Y, Z));
  Eigen::VectorXd rot, trans;
  ComputeSquaredParts(A, B, C, X, Y, Z, &rot, &trans);
  return ResidualSigmasFromParts(ComputeHatTraces(equations.normal_rot, equations.normal_trans),
                                 rot, trans, robust, LengthScale({&A, &B, &C}));
}

double WeightedScale(const Eigen::VectorXd& rot, const Eigen::VectorXd& trans, double w_rot,
                     double w_trans, const VarianceComponents& sigmas) {
  const Eigen::VectorXd weighted = w_rot * w_rot * rot + w_trans * w_trans * trans;
  const Eigen::VectorXd standardized = rot / (sigmas.sigma_rot * sigmas.sigma_rot) +
                                       trans / (sigmas.sigma_trans * sigmas.sigma_trans);
  const double denominator = Median(standardized);
  if (!(denominator > 0.0)) return 1.0;
  return std::sqrt(Median(weighted) / denominator);
}

VarianceComponents EstimateResidualSigmas(const Poses& A, const Poses& B, const Poses& C,
                                          const Pose& X, const Pose& Y, const Pose& Z, double w_rot,
                                          double w_trans, bool robust) {
  CheckData(A, B, C);
  PnOptions options;
  options.w_rot = w_rot;
  options.w_trans = w_trans;
  CheckOptions(options, /*check_weights=*/true);
  return EstimateResidualSigmasUnchecked(A, B, C, X, Y, Z, w_rot, w_trans, robust);
}

}  // namespace hybridreg
