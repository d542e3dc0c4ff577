#pragma once
// Noise levels of the rotation and translation rows at a solution (the
// variance components of pn.hpp), shared by PN's reweighting and the
// analysis. Internal header.

#include <Eigen/Core>

#include "hybridreg/pn.hpp"
#include "hybridreg/se3.hpp"
#include "normal_equations.hpp"

namespace hybridreg {

// Eigenvalues of the Jacobi-scaled normal matrix below this fraction of the
// largest are directions the data do not determine (the gauge of a purely
// translational parallel manipulator: a common shift of t_X and t_Z); the
// analysis' kUnobservableTolerance is its square root on singular values.
inline constexpr double kHatRankTolerance = 1e-10;
// A small rotation error dR gives ||R_A R_X - R_Y R_B R_Z R_C||_F^2 = 2 |dR|^2:
// the 9 rotation entries of a measurement carry 3 degrees of freedom, as do
// its 3 translation entries. Each part's standardised squared residuals are
// thus about chi-square(3), whose median sets the robust scale estimates.
inline constexpr int kDofPerPart = 3;
inline constexpr double kChiSquare3Median = 2.365973884375338;
// Smallest estimated sigmas (noise-free data): rotation entries, and
// translations relative to LengthScale(A, B, C).
inline constexpr double kMinSigmaRotation = 1e-12;
inline constexpr double kMinSigmaTranslationRelative = 1e-12;

// Unweighted squared rotation (9 entries) and translation (3) residual norms
// of every measurement.
void ComputeSquaredParts(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                         const Pose& Y, const Pose& Z, Eigen::VectorXd* rot,
                         Eigen::VectorXd* trans);

// tr(H_k) = tr(N_k N^+) of the rotation and translation rows of the hat
// matrix J N^+ J^T, N = N_rot + N_trans, undetermined directions dropped.
struct HatTraces {
  double rot = 0.0;
  double trans = 0.0;
  int rank_deficiency = 0;
};
HatTraces ComputeHatTraces(const Matrix18d& normal_rot, const Matrix18d& normal_trans);

// sigma_k from the squared parts and the redundancies 3n - tr(H_k), see
// VarianceComponents; floored at kMinSigmaRotation and
// kMinSigmaTranslationRelative * length.
VarianceComponents ResidualSigmasFromParts(const HatTraces& traces, const Eigen::VectorXd& rot,
                                           const Eigen::VectorXd& trans, bool robust,
                                           double length);

// The same from the data at X, Y, Z with the given weights (inputs checked).
VarianceComponents EstimateResidualSigmasUnchecked(const Poses& A, const Poses& B, const Poses& C,
                                                   const Pose& X, const Pose& Y, const Pose& Z,
                                                   double w_rot, double w_trans, bool robust);

// The factor that turns standardised block norms into weighted ones:
// median_i ||W r_i||^2 = factor^2 * median_i (standardised norm_i)^2.
double WeightedScale(const Eigen::VectorXd& rot, const Eigen::VectorXd& trans, double w_rot,
                     double w_trans, const VarianceComponents& sigmas);

}  // namespace hybridreg
