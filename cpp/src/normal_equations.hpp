#pragma once
// PN's unknowns as Ceres parameter blocks and the normal equations of the
// weighted residuals accumulated per measurement (18 x 18, whatever n), in
// model.hpp's tangent space. Shared by the PN solve, its noise estimates and
// the analysis. Internal header.

#include <ceres/loss_function.h>

#include <Eigen/Core>
#include <vector>

#include "hybridreg/pn.hpp"
#include "hybridreg/pn_cost.hpp"
#include "hybridreg/se3.hpp"

namespace hybridreg {

using Matrix18d = Eigen::Matrix<double, 18, 18>;
using Vector18d = Eigen::Matrix<double, 18, 1>;

// The six parameter blocks, quaternions in Eigen's order (x, y, z, w).
struct Parameters {
  double q_x[4], t_x[3], q_y[4], t_y[3], q_z[4], t_z[3];
};

Parameters MakeParameters(const Pose& X, const Pose& Y, const Pose& Z);
Pose FromBlocks(const double* q, const double* t);
// p moved by a tangent step (RightQuaternionManifold for the quaternions).
Parameters Plus(const Parameters& p, const Vector18d& step);

std::vector<HybridTangentResidual> MakeTangentResiduals(const Poses& A, const Poses& B,
                                                        const Poses& C, double w_rot,
                                                        double w_trans);

// A new loss for Ceres to own; nullptr for plain least squares.
ceres::LossFunction* MakeLoss(PnLoss loss, double scale);

// What Linearize adds up besides the normal matrices.
struct LinearizeOptions {
  bool curvature = false;  // the curvature term S (see HybridTangentResidual)
  // Each measurement's rows weighted by rho'(|r_i|^2) (iteratively
  // reweighted least squares at this point) and, in meat_*, by rho'^2; the
  // cost is then sum rho. nullptr: plain least squares.
  const ceres::LossFunction* loss = nullptr;
};

// The normal matrices of the rotation rows and of the translation rows, J^T r,
// the cost and, when asked for, S. Columns phi_x, rho_x, phi_y, rho_y, phi_z,
// rho_z.
struct NormalEquations {
  Matrix18d normal_rot = Matrix18d::Zero();
  Matrix18d normal_trans = Matrix18d::Zero();
  Matrix18d meat_rot = Matrix18d::Zero();    // with a loss only
  Matrix18d meat_trans = Matrix18d::Zero();  // with a loss only
  Matrix18d curvature = Matrix18d::Zero();
  Vector18d gradient = Vector18d::Zero();
  double cost = 0.0;
};

NormalEquations Linearize(const std::vector<HybridTangentResidual>& residuals, const Parameters& p,
                          const LinearizeOptions& options = {});

}  // namespace hybridreg
