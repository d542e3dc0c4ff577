#pragma once
// What the data determine at a solution of A_i X = Y B_i Z C_i, and how well:
// the Jacobian of PN's weighted residual in an 18-dimensional tangent space,
// its singular values, the directions it does not determine (gauges), the
// rule that fixes a gauge, and the covariance of the estimate.
//
// Tangent space. 18 coordinates, in this order:
//
//   [phi_X, rho_X, phi_Y, rho_Y, phi_Z, rho_Z]        (3 each)
//
// with T (+) (phi, rho) = (R_T Exp(phi), t_T + rho) for T = X, Y, Z: phi is a
// rotation vector in radians, right-multiplied, so it is expressed in the
// transform's source frame (X: tool, Y: serial base, Z: parallel base); rho
// is added to the translation, so it is expressed in the transform's target
// frame (X: marker, Y: tracker, Z: flange), in the input's length unit.
// PN's Ceres problem uses the same tangent space (RightQuaternionManifold,
// model.hpp), so its Jacobians need no conversion.
//
// Residual rows per measurement (model.hpp's HybridResidual12): the 9
// entries of R_A R_X - R_Y R_B R_Z R_C (row-major) times w_rot, then the 3 of
// R_A t_X + t_A - R_Y (R_B (R_Z t_C + t_Z) + t_B) - t_Y times w_trans.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "hybridreg/pn.hpp"
#include "hybridreg/se3.hpp"

namespace hybridreg {

inline constexpr int kTangentSize = 18;
using TangentVector = Eigen::Matrix<double, kTangentSize, 1>;
using TangentMatrix = Eigen::Matrix<double, kTangentSize, kTangentSize>;

// A direction is not determined by the data when its singular value, in the
// column-scaled Jacobian (every column scaled to unit norm, so units do not
// matter), is below this fraction of the largest: the same test as PN's
// rank count (an eigenvalue of 1e-10 of the Jacobi-scaled normal matrix).
inline constexpr double kUnobservableTolerance = 1e-5;
// Determined, but weakly: below this fraction (reported, not warned about).
inline constexpr double kWeakTolerance = 1e-3;
// When every rotation of a stream stays within this angle (degrees) of their
// chordal mean, the stream counts as purely translating and its
// translational gauge is declared whatever the singular values say: noise
// then makes the direction look determined, but it is fitted to the noise
// (to lever arms of the rotation noise), not to the data. Equal to
// MIN_ROTATION_DEG of python/hybridreg/_validate.py.
inline constexpr double kGaugeRotationDeg = 1.0;
// A stream also counts as purely translating when its rotations vary no more
// than its noise does: their RMS angle from their mean is at most this factor
// times that of its locked readings (the stream's noise, seen directly; at
// least kMinGaugeNoiseReadings of them, not all equal). Noisy readings of a
// translating manipulator scatter by more than kGaugeRotationDeg (0.5 deg per
// axis gives a spread of about 1.5 deg), and what lever arms that scatter
// gives are fitted to the noise.
inline constexpr double kGaugeNoiseFactor = 3.0;
inline constexpr int kMinGaugeNoiseReadings = 3;
// A component of a parameter counts as touched by an undetermined direction
// (its standard deviation is then infinite) when the direction, a unit vector
// in column-scaled coordinates, has at least this entry there.
inline constexpr double kTouchedTolerance = 1e-6;

// The weighted residual (12 per measurement) and its Jacobian (12 n x 18) in
// the tangent space above, at X, Y, Z.
struct Linearization {
  Eigen::VectorXd residuals;
  Eigen::MatrixXd jacobian;
};
Linearization LinearizeHybrid(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                              const Pose& Y, const Pose& Z, double w_rot, double w_trans);

// Translational gauges: the three ways a purely translating stream leaves
// translations determined only up to a common shift s (a 3-vector).
//   kTool    every R_C equal (R_C0), e.g. the paper's triglide:
//            X -> X Trans(s), Z -> Z Trans(R_C0 s); s in the tool frame.
//   kBase    every R_B equal (R_B0), a Cartesian serial robot:
//            Y -> Y Trans(s), Z -> Trans(-R_B0^T s) Z; s in the serial base frame.
//   kTracker every R_A equal (R_A0), the marker never turns in the tracker:
//            X -> Trans(s) X, Y -> Trans(R_A0 s) Y; s in the marker frame.
enum class GaugeKind { kTool, kBase, kTracker };

struct Gauge {
  GaugeKind kind = GaugeKind::kTool;
  double rotation_spread_deg = 0.0;  // largest angle of the stream from its mean
  Eigen::Matrix3d mean_rotation = Eigen::Matrix3d::Identity();  // R_C0, R_B0 or R_A0
};

// The gauges present in the data: a stream whose rotations stay within
// kGaugeRotationDeg of their mean, or, with the lock label of each
// measurement (locks; empty when unknown), within kGaugeNoiseFactor of its
// locked readings' scatter.
std::vector<Gauge> DetectGauges(const Poses& A, const Poses& B, const Poses& C,
                                const std::vector<Lock>& locks);

// Tangent vectors (18 x 3, column k for s = e_k) of a gauge at X, Y, Z.
Eigen::Matrix<double, kTangentSize, 3> GaugeBasis(const Gauge& gauge, const Pose& X, const Pose& Y,
                                                  const Pose& Z);

// How the tool gauge (kTool) is fixed.
//   kKeep         leave the solver's values (they are then set by the start
//                 and the noise, not by the data; reported as undetermined)
//   kMinimumNorm  the common shift that minimises |t_X|^2 + |t_Z|^2, i.e.
//                 R_X^T t_X + (R_Z R_C0)^T t_Z = 0
//   kPriorX       t_X equals a given value (marker frame)
//   kPriorZ       t_Z equals a given value (flange frame)
enum class GaugeRule { kKeep, kMinimumNorm, kPriorX, kPriorZ };

struct AnalysisOptions {
  double w_rot = 1.0;
  double w_trans = 1.0;
  PnLoss loss = PnLoss::kNone;
  double loss_scale = 1.0;  // Ceres' scale a in weighted units (as SolvePn)
  // Noise of the unweighted rotation entries and translations. Both > 0:
  // used as given; otherwise estimated from the residuals at the solution
  // with their redundancies (as EstimateVarianceComponents; robust, from
  // medians, when a loss is set).
  double sigma_rot = 0.0;
  double sigma_trans = 0.0;
  // The lock label of each measurement, when known (empty: unknown), for the
  // noise-aware gauge test of DetectGauges.
  std::vector<Lock> locks;
  GaugeRule rule = GaugeRule::kMinimumNorm;
  Eigen::Vector3d prior = Eigen::Vector3d::Zero();  // for kPriorX / kPriorZ
};

// Fixes the tool gauge by options.rule with a pure shift along it,
// X -> X Trans(s), Z -> Z Trans(R_C0 s), s chosen so that the rule holds;
// everything the data determine (the rotations, Y, and
// R_X^T t_X - (R_Z R_C0)^T t_Z) stays as the solver left it. With noise the
// objective is not exactly flat along the gauge (the solver fits s to the
// lever arms of the rotation noise), so the objective rises a little; a
// re-minimisation with the rule held would drag the rotations after the
// rule's lever arm instead (docs/uncertainty.md). No tool gauge in C, or kKeep:
// X, Y, Z unchanged (applied = false).
struct GaugeFix {
  Pose X = Pose::Identity();
  Pose Y = Pose::Identity();
  Pose Z = Pose::Identity();
  bool applied = false;
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();                // s (tool frame)
  Eigen::Matrix3d mean_rotation_c = Eigen::Matrix3d::Identity();  // R_C0
  double initial_objective = 0.0;  // sum_i rho(|r_i|^2) at the given X, Y, Z
  double objective = 0.0;          // at the returned X, Y, Z
};
GaugeFix FixToolGauge(const Poses& A, const Poses& B, const Poses& C, const Pose& X, const Pose& Y,
                      const Pose& Z, const AnalysisOptions& options);

// One undetermined subspace: a declared gauge or directions the singular
// values find.
struct UnobservableSubspace {
  std::string kind;                  // "tool", "base", "tracker" (gauges) or "numerical"
  bool fixed_by_rule = false;        // the tool gauge with a rule other than kKeep
  double rotation_spread_deg = 0.0;  // gauges: of the translating stream
  // Unit columns (column-scaled coordinates) mapped back to natural units.
  Eigen::Matrix<double, kTangentSize, Eigen::Dynamic> directions;
  Eigen::VectorXd singular_values;  // relative; numerical directions only
};

struct Analysis {
  // Column-scaled weighted Jacobian J D^-1, D = diag of its column norms.
  TangentVector column_scale = TangentVector::Ones();
  TangentVector singular_values = TangentVector::Zero();  // descending, relative to the largest
  double condition_number = 0.0;  // largest / smallest (inf when the smallest is 0)
  // The same after removing every undetermined direction (what the
  // covariance inverts).
  Eigen::VectorXd determined_singular_values;
  double determined_condition_number = 0.0;
  std::vector<UnobservableSubspace> unobservable;
  // Determined but weak (relative singular value below kWeakTolerance).
  Eigen::Matrix<double, kTangentSize, Eigen::Dynamic> weak_directions;
  Eigen::VectorXd weak_singular_values;

  // Covariance of the estimate (tangent space above): the sandwich
  // N^+ (J^T W S W J) N^+ with N = J^T J of the weighted (and, with a loss,
  // IRLS-weighted) Jacobian and S = diag(sigma_rot^2, sigma_trans^2) per row
  // part. With weights 1 / sigma (PN's auto weighting) it is N^-1. N^+
  // drops the directions whose singular value is below
  // kUnobservableTolerance. Then each gauge is projected out: the tool gauge
  // with a rule by the oblique projector I - G (D G)^-1 D onto the rule
  // (G the gauge basis, D the rule's constraint Jacobian), which is how the
  // shift of FixToolGauge propagates errors (zero variance along the gauge
  // for a prior; the min-norm rule couples t_X, t_Z to the rotations); any
  // other undetermined direction orthogonally (column-scaled coordinates),
  // with standard_deviation +inf for every component it touches.
  TangentMatrix covariance = TangentMatrix::Zero();
  TangentVector standard_deviation = TangentVector::Zero();  // radians and length unit
  double sigma_rot = 0.0;
  double sigma_trans = 0.0;
  double redundancy_rot = 0.0;
  double redundancy_trans = 0.0;
  double objective = 0.0;   // sum_i rho(|r_i|^2)
  int rank_deficiency = 0;  // undetermined directions, all subspaces
};

// Throws std::invalid_argument for invalid poses, sizes, weights or scales.
Analysis AnalyzeSolution(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                         const Pose& Y, const Pose& Z, const AnalysisOptions& options);

}  // namespace hybridreg
