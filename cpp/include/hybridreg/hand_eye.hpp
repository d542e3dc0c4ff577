#pragma once
// Two devices, hand-eye A_i X = Y B_i: the closed form refined by a weighted
// least-squares fit, its covariance, and the data's consistency checks.
//
// A_i = tracker_from_marker (camera_from_target), B_i = base_from_flange;
// X = marker_from_flange, Y = tracker_from_base. Two devices are the hybrid
// model's lock group 'C' with Z = C = I (model.hpp's IdentityFactor), so the
// residual of a measurement is model.hpp's MinimalResidual6 of that chain:
// the rotation vector log(R_rhs^T R_lhs) (flange frame) and t_lhs - t_rhs
// (tracker frame), rows weighted by 1 / sigma_rot and 1 / sigma_trans.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "hybridreg/ax_yb.hpp"
#include "hybridreg/consistency.hpp"
#include "hybridreg/pipeline.hpp"
#include "hybridreg/residuals.hpp"
#include "hybridreg/se3.hpp"
#include "hybridreg/validate.hpp"

namespace hybridreg {

struct HandEyeOptions {
  AxYbOptions closed_form;
  // Refine the closed form by the weighted fit (else report the closed form,
  // with the same weights' covariance at it).
  bool refine = true;
  int max_iterations = 50;
  // The weights are re-estimated from the residuals this many times at most,
  // stopping when they change by less than kHandEyeWeightTolerance.
  int max_weight_passes = 5;
};

inline constexpr double kHandEyeWeightTolerance = 0.01;

struct HandEyeResult {
  Pose X = Pose::Identity();
  Pose Y = Pose::Identity();
  bool refined = false;
  bool converged = true;  // the last LM run converged (true for the closed form)
  int iterations = 0;     // LM steps over all weight passes
  // Noise per residual component estimated from the residuals: rotation
  // (degrees, about each axis) and translation (input length unit), with the
  // 12 unknowns' degrees of freedom removed.
  double rotation_noise_deg = 0.0;
  double translation_noise = 0.0;
  // First-order covariance of [phi_X, rho_X, phi_Y, rho_Y] in the project's
  // tangent space (README "Tangent space": rotation vectors right-multiplied,
  // radians; translations added), from the weighted fit's Jacobian; NaN when
  // the data do not determine every direction (covariance_ok false).
  Eigen::Matrix<double, 12, 12> covariance = Eigen::Matrix<double, 12, 12>::Zero();
  bool covariance_ok = false;
};

// The weighted fit from the start X0, Y0 (poses already checked).
HandEyeResult RefineHandEye(const Poses& A, const Poses& B, const Pose& X0, const Pose& Y0,
                            const HandEyeOptions& options);

struct HandEyeOutcome {
  AxYbReport closed_form;
  HandEyeResult result;
  Residuals residuals;  // of result.X, result.Y
  // The data's checks (one group 'C', fitted by the closed form), with the
  // answer's fit (CheckAnswer) filled in.
  std::vector<GroupConsistency> consistency;
  std::string message;
  std::vector<Warning> warnings;
  double solve_time_s = 0.0;
};

// hybridreg.solve_hand_eye in one call: checks, closed form, consistency,
// refinement, covariance, residuals and message.
HandEyeOutcome RunHandEye(const ArrayView& A, const ArrayView& B, const HandEyeOptions& options);

}  // namespace hybridreg
