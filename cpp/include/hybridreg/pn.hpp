#pragma once
// The PN method for A_i X = Y B_i Z C_i: Levenberg-Marquardt on X, Y and Z at
// once (paper Section 4, eqs. 7-10), the paper's random multistart (Section 5),
// variance-component weighting of the rotation and translation rows, and
// robust losses.
//
// Units. Rotation residuals are dimensionless (entries of a rotation-matrix
// difference), translation residuals are in the input's length unit. The
// paper's cost (weights 1, 1) therefore adds numbers of different units.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hybridreg/se3.hpp"

namespace hybridreg {

enum class PnLoss { kNone, kHuber, kCauchy, kSoftL1 };
enum class PnLinearSolver { kDenseNormalCholesky, kDenseQr };
// The cost function Ceres differentiates: HybridResidualAnalytic (default) or
// the autodiff HybridResidual; same residual, tests/test_pn_jacobian.py checks
// that the Jacobians agree.
enum class PnJacobian { kAnalytic, kAutodiff };
enum class PnWeighting {
  kFixed,  // PnOptions::w_rot / w_trans as given ("paper" is 1, 1)
  kAuto,   // variance-component estimation, see RegisterPn
};

// A measurement is an outlier when its standardised squared residual (about
// chi-square with 3 + 3 degrees of freedom, see noise.cpp) exceeds the 99.9 %
// quantile of chi-square(6).
inline constexpr double kOutlierChiSquare = 22.457744484825323;
// Default robust-loss scale in standardised units: sqrt of the 95 % quantile
// of chi-square(6), so that 95 % of good measurements stay in the quadratic
// part of the loss.
inline constexpr double kDefaultLossScale = 3.5484810269778;
// Newton polish after a converged LM solve without loss (SolvePn): at
// most kMaxPolishSteps steps, each taken only while it is small (rotation
// tangent step, radians, and translation step relative to LengthScale(A, B, C)
// both at most kPolishMaxStep: LM has converged, so a large step means the
// linearisation is not to be trusted) and lowers the Jacobi-scaled gradient.
inline constexpr int kMaxPolishSteps = 3;
inline constexpr double kPolishMaxStep = 1e-3;

// One Levenberg-Marquardt solve.
struct PnOptions {
  double w_rot = 1.0;    // multiplies the 9 rotation entries
  double w_trans = 1.0;  // multiplies the 3 translation entries
  PnLoss loss = PnLoss::kNone;
  // Ceres' scale a of the loss on each measurement's weighted residual norm.
  // SolvePn uses it as given; RegisterPn reads it in standardised units.
  double loss_scale = kDefaultLossScale;
  int max_iterations = 100;
  int num_threads = 1;
  // DENSE_NORMAL_CHOLESKY: as accurate here as DENSE_QR and faster (README,
  // "Performance").
  PnLinearSolver linear_solver = PnLinearSolver::kDenseNormalCholesky;
  PnJacobian jacobian = PnJacobian::kAnalytic;
  // Newton polish steps after convergence (0: none), see SolvePn.
  int max_polish_steps = kMaxPolishSteps;
  // LM's tolerances when no polish follows (a robust loss, or
  // max_polish_steps = 0). Tight on purpose: with the paper's weights LM
  // converges only linearly and Ceres' defaults stop short of the minimum
  // (docs/performance.md). So the cost test is nearly off and the step test
  // (relative to |x|, which the translations dominate) decides.
  double function_tolerance = 1e-15;
  double gradient_tolerance = 1e-20;
  double parameter_tolerance = 1e-12;
  // LM's tolerances when the Newton polish follows: it converges
  // quadratically to the zero-gradient point, so LM need only bring the
  // estimate into its reach (fewer LM iterations, the same minimum). Should
  // the polish find its first step too large, LM resumes with the tight
  // tolerances above.
  double polished_function_tolerance = 1e-6;
  double polished_parameter_tolerance = 1e-6;
};

struct PnResult {
  Pose X = Pose::Identity();
  Pose Y = Pose::Identity();
  Pose Z = Pose::Identity();
  int iterations = 0;
  // The minimised objective sum_i rho(||r_i||^2) with r_i the weighted
  // residual (twice Ceres' cost; with weights 1, 1 and no loss: eq. 10).
  double initial_cost = 0.0;
  double final_cost = 0.0;
  bool converged = false;
  // Newton polish: steps taken, and the norm of the Jacobi-scaled
  // gradient D^-1 J^T r (D^2 = diag J^T J) before and after it.
  int polish_steps = 0;
  double gradient_before_polish = 0.0;
  double gradient_after_polish = 0.0;
  std::string message;  // Ceres' termination message, then the polish
};

// Levenberg-Marquardt (Ceres) from (X0, Y0, Z0). When it converges without a
// robust loss, Newton steps (J^T J + S) d = -J^T r in the 18-dimensional
// tangent space follow (kMaxPolishSteps, kPolishMaxStep; S the residuals'
// curvature, see HybridTangentResidual): with the paper's weights the cost is
// so flat near the minimum that its changes fall to the rounding floor while
// the gradient is still far from zero, so a cost-based LM stops anywhere in
// that flat region; the polish goes on to the point of zero gradient. (Plain
// Gauss-Newton, without S, diverges along weakly determined directions.) Throws
// std::invalid_argument for inconsistent input (sizes, non-positive weights or loss scale,
// max_iterations < 0, num_threads < 1, max_polish_steps < 0).
PnResult SolvePn(const Poses& A, const Poses& B, const Poses& C, const Pose& X0, const Pose& Y0,
                 const Pose& Z0, const PnOptions& options = {});

// The stacked weighted residuals (12 per measurement) and their Jacobian in
// the tangent space of the quaternion manifolds (columns dx, t_x, dy, t_y,
// dz, t_z, 3 each), as Ceres evaluates them with options.jacobian's cost
// function (tests compare the analytic and the autodiff one); and the
// curvature term S of the Hessian J^T J + S, in closed form (18 x 18, see
// HybridTangentResidual), which PN's Newton polish uses.
struct PnLinearization {
  Eigen::VectorXd residuals;
  Eigen::MatrixXd jacobian;
  Eigen::MatrixXd curvature;
};
PnLinearization LinearizePn(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                            const Pose& Y, const Pose& Z, const PnOptions& options);

// The minimised objective of PnResult at X, Y, Z.
double PnObjective(const Poses& A, const Poses& B, const Poses& C, const Pose& X, const Pose& Y,
                   const Pose& Z, const PnOptions& options);

// Noise levels of the rotation and translation rows at a solution.
//   sigma_k^2 = sum_i ||r_k,i||^2 / redundancy_k                (least squares)
//   sigma_k^2 = median_i ||r_k,i||^2 / median(chi2_3) * 3n / redundancy_k
//                                                              (robust)
// with r_k,i the unweighted rotation (k = rot) or translation (k = trans) part
// of measurement i, and redundancy_k = 3n - tr(H_k), H_k the rows of part k of
// the weighted least-squares hat matrix J (J^T J)^+ J^T at the solution; the
// two redundancies sum to 6n minus the number of determined parameters.
struct VarianceComponents {
  double sigma_rot = 1.0;
  double sigma_trans = 1.0;
  double redundancy_rot = 0.0;
  double redundancy_trans = 0.0;
  // Parameter directions the data do not determine at the solution (3 for a
  // purely translational parallel manipulator: a common shift of t_X, t_Z).
  int rank_deficiency = 0;
};

VarianceComponents EstimateVarianceComponents(const Poses& A, const Poses& B, const Poses& C,
                                              const Pose& X, const Pose& Y, const Pose& Z,
                                              double w_rot, double w_trans, bool robust);

struct PnMultistartOptions {
  int max_starts = 50;
  // Stop once this many starts reach the best objective so far.
  int min_agreeing = 2;
  // Two starts agree when their residual norms sqrt(objective) differ by at
  // most this fraction (paper: 1e-6) plus a noise-free floor of
  // 1e-9 * sqrt(n) * (w_rot + w_trans * L).
  double agreement_tolerance = 1e-6;
  // Start translations uniform in [-s, s] per axis. s <= 0: s = L, the RMS
  // translation norm LengthScale(A, B, C) of the data (about 1000 for the
  // paper's robot measured in mm, the paper's value).
  double translation_range = 0.0;
  std::uint64_t seed = 0;
};

struct PnRegistrationOptions {
  // Loss, iterations, tolerances, and for kFixed the weights. loss_scale is
  // in standardised units (residuals divided by their estimated sigma).
  PnOptions solve;
  PnWeighting weighting = PnWeighting::kAuto;
  // Reweighting passes (auto weights, or the loss scale for fixed weights),
  // until the weights and the scale change by at most weight_tolerance.
  int max_reweightings = 20;
  double weight_tolerance = 1e-3;
  PnMultistartOptions multistart;
};

struct PnRegistration {
  Pose X = Pose::Identity();
  Pose Y = Pose::Identity();
  Pose Z = Pose::Identity();
  double initial_cost = 0.0;  // eq. (10) at the starting point
  double cost = 0.0;          // eq. (10) at the solution
  // The objective of the last solve (final weights and loss scale) at the
  // starting point and at the solution.
  double initial_objective = 0.0;
  double objective = 0.0;
  int iterations = 0;    // LM iterations of all solves after the start
  int polish_steps = 0;  // Newton polish steps of all those solves
  int solves = 0;
  bool converged = false;  // last solve converged and the weights are stable
  std::string message;
  double w_rot = 1.0;
  double w_trans = 1.0;
  double loss_scale = 0.0;    // Ceres' scale a in weighted units (0: no loss)
  VarianceComponents sigmas;  // at the solution
  int reweightings = 0;
  bool weights_converged = true;
  // Per measurement: standardised residual norm sqrt(rot^2 + trans^2), with
  // rot = ||r_rot,i|| / sigma_rot and trans = ||r_trans,i|| / sigma_trans.
  Eigen::VectorXd standardized;
  Eigen::VectorXd standardized_rotation;
  Eigen::VectorXd standardized_translation;
  std::vector<int> outliers;  // standardized^2 > kOutlierChiSquare
  // Multistart only (starts == 0 otherwise).
  int starts = 0;
  int agreeing = 0;
  int multistart_iterations = 0;
  double translation_range = 0.0;
  std::vector<double> start_objectives;
};

// PN from a given start. Weighting kAuto: sigmas estimated at the start set
// w = (1 / sigma_rot, 1 / sigma_trans); then solve, re-estimate the sigmas at
// the solution, reweight and solve again until stable (robust estimates when
// a loss is set). Weighting kFixed with a loss: the loss scale is re-estimated
// the same way; without a loss: one solve.
PnRegistration RegisterPn(const Poses& A, const Poses& B, const Poses& C, const Pose& X0,
                          const Pose& Y0, const Pose& Z0,
                          const PnRegistrationOptions& options = {});

// PN from the paper's random multistart: random rotations (uniform on SO(3))
// and translations, each solved without loss with the fixed weights (kAuto:
// w_rot = 1, w_trans = 1 / L), until min_agreeing starts reach the best; then
// RegisterPn from the best.
PnRegistration RegisterPnMultistart(const Poses& A, const Poses& B, const Poses& C,
                                    const PnRegistrationOptions& options = {});

}  // namespace hybridreg
