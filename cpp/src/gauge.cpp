// Translational gauges of A_i X = Y B_i Z C_i and the rule that fixes the
// tool gauge; conventions in uncertainty.hpp.

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <tuple>

#include "analysis_internal.hpp"
#include "hybridreg/model.hpp"

namespace hybridreg {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The tool-gauge shift s (tool frame) that makes options.rule hold at X, Z.
Eigen::Vector3d RuleShift(const AnalysisOptions& options, const Eigen::Matrix3d& mean_rotation_c,
                          const Pose& X, const Pose& Z) {
  const Eigen::Matrix3d r_x = X.topLeftCorner<3, 3>();
  const Eigen::Matrix3d m = Z.topLeftCorner<3, 3>() * mean_rotation_c;  // R_Z R_C0
  const Eigen::Vector3d t_x = X.topRightCorner<3, 1>();
  const Eigen::Vector3d t_z = Z.topRightCorner<3, 1>();
  switch (options.rule) {
    case GaugeRule::kKeep:
      return Eigen::Vector3d::Zero();
    case GaugeRule::kMinimumNorm:
      return -0.5 * (r_x.transpose() * t_x + m.transpose() * t_z);
    case GaugeRule::kPriorX:
      return r_x.transpose() * (options.prior - t_x);
    case GaugeRule::kPriorZ:
      return m.transpose() * (options.prior - t_z);
  }
  throw std::invalid_argument("unknown gauge rule");
}

void ShiftToolGauge(const Eigen::Vector3d& s, const Eigen::Matrix3d& mean_rotation_c, Pose* X,
                    Pose* Z) {
  X->topRightCorner<3, 1>() += X->topLeftCorner<3, 3>() * s;
  Z->topRightCorner<3, 1>() += Z->topLeftCorner<3, 3>() * (mean_rotation_c * s);
}

struct RotationScatter {
  double largest = 0.0;  // radians
  double rms = 0.0;      // radians
};

// The angles of the rotations of poses (not empty) from `mean`.
RotationScatter ScatterAbout(const Eigen::Matrix3d& mean, const Poses& poses) {
  RotationScatter scatter;
  for (const Pose& pose : poses) {
    const double angle = RotationAngle(mean, pose.topLeftCorner<3, 3>());
    scatter.largest = std::max(scatter.largest, angle);
    scatter.rms += angle * angle;
  }
  scatter.rms = std::sqrt(scatter.rms / static_cast<double>(poses.size()));
  return scatter;
}

// Whether rotations with RMS angle `rms` from their mean vary no more than the
// noise of the stream's locked readings shows (uncertainty.hpp).
bool WithinNoise(double rms, const Poses& poses, const std::vector<Lock>& locks, Lock lock) {
  if (locks.size() != poses.size()) return false;
  Poses locked;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    if (locks[i] == lock) locked.push_back(poses[i]);
  }
  if (static_cast<int>(locked.size()) < kMinGaugeNoiseReadings) return false;
  const Eigen::Matrix3d mean = ChordalMean(locked).topLeftCorner<3, 3>();
  // The RMS about the locked readings' own mean understates their scatter by
  // sqrt((m - 1) / m); the factor's margin covers it.
  const double noise = ScatterAbout(mean, locked).rms;
  return noise > 0.0 && rms <= kGaugeNoiseFactor * noise;
}

}  // namespace

const Gauge* FindGauge(const std::vector<Gauge>& gauges, GaugeKind kind) {
  for (const Gauge& gauge : gauges) {
    if (gauge.kind == kind) return &gauge;
  }
  return nullptr;
}

// Jacobian (3 x 18, natural units) of the rule's constraint c(x) = 0.
Eigen::Matrix<double, 3, kTangentSize> RuleConstraint(const AnalysisOptions& options,
                                                      const Eigen::Matrix3d& mean_rotation_c,
                                                      const Pose& X, const Pose& Z) {
  Eigen::Matrix<double, 3, kTangentSize> d = Eigen::Matrix<double, 3, kTangentSize>::Zero();
  const Eigen::Matrix3d r_x = X.topLeftCorner<3, 3>();
  const Eigen::Matrix3d r_z = Z.topLeftCorner<3, 3>();
  switch (options.rule) {
    case GaugeRule::kKeep:
      break;
    case GaugeRule::kMinimumNorm: {
      // c = R_X^T t_X + (R_Z R_C0)^T t_Z; with R Exp(phi),
      // d(R^T t) = [R^T t]x phi.
      const Eigen::Vector3d u = r_x.transpose() * X.topRightCorner<3, 1>();
      const Eigen::Vector3d w = r_z.transpose() * Z.topRightCorner<3, 1>();
      d.block<3, 3>(0, 0) = Skew(u);
      d.block<3, 3>(0, 3) = r_x.transpose();
      d.block<3, 3>(0, 12) = mean_rotation_c.transpose() * Skew(w);
      d.block<3, 3>(0, 15) = (r_z * mean_rotation_c).transpose();
      break;
    }
    case GaugeRule::kPriorX:
      d.block<3, 3>(0, 3).setIdentity();
      break;
    case GaugeRule::kPriorZ:
      d.block<3, 3>(0, 15).setIdentity();
      break;
  }
  return d;
}

std::vector<Gauge> DetectGauges(const Poses& A, const Poses& B, const Poses& C,
                                const std::vector<Lock>& locks) {
  std::vector<Gauge> gauges;
  const std::tuple<GaugeKind, Lock, const Poses*> streams[3] = {
      {GaugeKind::kTool, Lock::kC, &C},
      {GaugeKind::kBase, Lock::kB, &B},
      {GaugeKind::kTracker, Lock::kA, &A}};
  for (const auto& [kind, lock, poses] : streams) {
    if (poses->empty()) continue;
    const Eigen::Matrix3d mean = ChordalMean(*poses).topLeftCorner<3, 3>();
    const RotationScatter all = ScatterAbout(mean, *poses);
    const double spread_deg = all.largest * 180.0 / kPi;
    if (spread_deg < kGaugeRotationDeg || WithinNoise(all.rms, *poses, locks, lock)) {
      gauges.push_back(Gauge{kind, spread_deg, mean});
    }
  }
  return gauges;
}

Eigen::Matrix<double, kTangentSize, 3> GaugeBasis(const Gauge& gauge, const Pose& X, const Pose& Y,
                                                  const Pose& Z) {
  Eigen::Matrix<double, kTangentSize, 3> basis = Eigen::Matrix<double, kTangentSize, 3>::Zero();
  switch (gauge.kind) {
    case GaugeKind::kTool:  // X Trans(s), Z Trans(R_C0 s)
      basis.block<3, 3>(3, 0) = X.topLeftCorner<3, 3>();
      basis.block<3, 3>(15, 0) = Z.topLeftCorner<3, 3>() * gauge.mean_rotation;
      break;
    case GaugeKind::kBase:  // Y Trans(s), Trans(-R_B0^T s) Z
      basis.block<3, 3>(9, 0) = Y.topLeftCorner<3, 3>();
      basis.block<3, 3>(15, 0) = -gauge.mean_rotation.transpose();
      break;
    case GaugeKind::kTracker:  // Trans(s) X, Trans(R_A0 s) Y
      basis.block<3, 3>(3, 0) = Eigen::Matrix3d::Identity();
      basis.block<3, 3>(9, 0) = gauge.mean_rotation;
      break;
  }
  return basis;
}

GaugeFix FixToolGauge(const Poses& A, const Poses& B, const Poses& C, const Pose& X, const Pose& Y,
                      const Pose& Z, const AnalysisOptions& options) {
  CheckAnalysisInputs(A, B, C, X, Y, Z, options.w_rot, options.w_trans);
  CheckAnalysisOptions(options);
  GaugeFix fix;
  fix.X = X;
  fix.Y = Y;
  fix.Z = Z;
  fix.initial_objective = AnalysisObjective(A, B, C, X, Y, Z, options);
  fix.objective = fix.initial_objective;
  const std::vector<Gauge> gauges = DetectGauges(A, B, C, options.locks);
  const Gauge* tool = FindGauge(gauges, GaugeKind::kTool);
  if (tool == nullptr || options.rule == GaugeRule::kKeep) return fix;
  fix.applied = true;
  fix.mean_rotation_c = tool->mean_rotation;
  fix.shift = RuleShift(options, tool->mean_rotation, X, Z);
  ShiftToolGauge(fix.shift, tool->mean_rotation, &fix.X, &fix.Z);
  fix.objective = AnalysisObjective(A, B, C, fix.X, fix.Y, fix.Z, options);
  return fix;
}

}  // namespace hybridreg
