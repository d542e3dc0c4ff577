// What the data determine at a solution: singular values of the
// column-scaled Jacobian, the declared gauges and the directions the singular
// values find undetermined; conventions in uncertainty.hpp.

#include <Eigen/QR>
#include <Eigen/SVD>
#include <cmath>
#include <limits>

#include "analysis_internal.hpp"
#include "linalg.hpp"

namespace hybridreg {
namespace {

// Singular values (descending) and right singular vectors of J K from
// K^T N K, N = J^T J: the normal equations are all the analysis keeps, so
// the memory does not grow with n. Their rounding (~1e-16 of the largest
// eigenvalue) limits relative singular values to ~1e-8, far below
// kUnobservableTolerance.
void SingularFromNormal(const Eigen::MatrixXd& projected_normal, Eigen::VectorXd* values,
                        Eigen::MatrixXd* vectors) {
  const SymmetricEigen eigen = EigenDecompose(projected_normal);
  const Eigen::Index size = projected_normal.cols();
  values->resize(size);
  vectors->resize(size, size);
  for (Eigen::Index k = 0; k < size; ++k) {  // eigenvalues ascending
    (*values)(k) = std::sqrt(std::max(eigen.eigenvalues()(size - 1 - k), 0.0));
    vectors->col(k) = eigen.eigenvectors().col(size - 1 - k);
  }
}

// Orthonormal basis of the null space of m (rows x cols), rank decided
// relative to the largest singular value.
Eigen::MatrixXd NullSpace(const Eigen::MatrixXd& m, double relative_tolerance) {
  const Eigen::Index cols = m.cols();
  if (m.rows() == 0) return Eigen::MatrixXd::Identity(cols, cols);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(m, Eigen::ComputeFullV);
  const Eigen::VectorXd& values = svd.singularValues();
  const double largest = values.size() > 0 ? values(0) : 0.0;
  Eigen::Index rank = 0;
  for (Eigen::Index k = 0; k < values.size(); ++k) {
    if (values(k) > relative_tolerance * largest && values(k) > 0.0) ++rank;
  }
  return svd.matrixV().rightCols(cols - rank);
}

// Column norms of J (sqrt of diag N), with 1 for an all-zero column.
TangentVector ColumnScale(const Matrix18d& normal) {
  TangentVector scale = normal.diagonal().cwiseSqrt();
  for (int k = 0; k < kTangentSize; ++k) {
    if (!(scale(k) > 0.0) || !std::isfinite(scale(k))) scale(k) = 1.0;
  }
  return scale;
}

// The columns of `directions` whose indices are listed.
Eigen::MatrixXd Columns(const Eigen::MatrixXd& directions, const std::vector<Eigen::Index>& which) {
  Eigen::MatrixXd out(directions.rows(), static_cast<Eigen::Index>(which.size()));
  for (std::size_t k = 0; k < which.size(); ++k) out.col(k) = directions.col(which[k]);
  return out;
}

}  // namespace

DeterminedSpace AnalyzeObservability(const Matrix18d& normal, const std::vector<Gauge>& gauges,
                                     const Pose& X, const Pose& Y, const Pose& Z, GaugeRule rule,
                                     Analysis* analysis) {
  analysis->column_scale = ColumnScale(normal);
  const TangentVector inverse_scale = analysis->column_scale.cwiseInverse();
  const Eigen::MatrixXd scaled = inverse_scale.asDiagonal() * normal * inverse_scale.asDiagonal();

  // Singular values of the whole column-scaled Jacobian; the directions
  // above tolerance are what the covariance inverts.
  Eigen::VectorXd full_values;
  Eigen::MatrixXd full_vectors;
  SingularFromNormal(scaled, &full_values, &full_vectors);
  const double reference = full_values(0) > 0.0 ? full_values(0) : 1.0;
  analysis->singular_values = full_values / reference;
  const double smallest = analysis->singular_values(kTangentSize - 1);
  analysis->condition_number =
      smallest > 0.0 ? 1.0 / smallest : std::numeric_limits<double>::infinity();
  DeterminedSpace determined;

  // Undetermined subspaces: the declared gauges, then what the singular
  // values leave undetermined in their complement (column-scaled). The
  // covariance inverts the rest: with noise on a translating stream's
  // rotations the normal matrix is not singular along its gauge, only
  // ill-conditioned, and inverting there would fit the gauge to the noise.
  Eigen::MatrixXd kept = Eigen::MatrixXd::Identity(kTangentSize, kTangentSize);
  for (const Gauge& gauge : gauges) {
    const Eigen::Matrix<double, kTangentSize, 3> basis =
        analysis->column_scale.asDiagonal() * GaugeBasis(gauge, X, Y, Z);
    determined.gauge_bases.push_back(basis);
    UnobservableSubspace subspace;
    subspace.kind = Name(gauge.kind);
    subspace.rotation_spread_deg = gauge.rotation_spread_deg;
    subspace.fixed_by_rule = gauge.kind == GaugeKind::kTool && rule != GaugeRule::kKeep;
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(basis);
    subspace.directions = qr.householderQ() * Eigen::MatrixXd::Identity(kTangentSize, 3);
    const Eigen::Index before = kept.cols();
    kept = kept * NullSpace(subspace.directions.transpose() * kept, 1e-8);
    analysis->rank_deficiency += static_cast<int>(before - kept.cols());
    analysis->unobservable.push_back(std::move(subspace));
  }
  Eigen::VectorXd values(0);
  if (kept.cols() > 0) {
    Eigen::VectorXd s;
    Eigen::MatrixXd vectors;
    SingularFromNormal(kept.transpose() * scaled * kept, &s, &vectors);
    const Eigen::MatrixXd directions = kept * vectors;
    std::vector<Eigen::Index> good, null, weak;
    for (Eigen::Index k = 0; k < s.size(); ++k) {
      const double relative = s(k) / reference;
      if (relative < kUnobservableTolerance) {
        null.push_back(k);
      } else {
        good.push_back(k);
        if (relative < kWeakTolerance) weak.push_back(k);
      }
    }
    values.resize(static_cast<Eigen::Index>(good.size()));
    for (std::size_t k = 0; k < good.size(); ++k) values(k) = s(good[k]);
    determined.directions = Columns(directions, good);
    determined.values = values;
    if (!null.empty()) {
      UnobservableSubspace subspace;
      subspace.kind = "numerical";
      subspace.directions = Columns(directions, null);
      subspace.singular_values.resize(static_cast<Eigen::Index>(null.size()));
      for (std::size_t k = 0; k < null.size(); ++k) {
        subspace.singular_values(k) = s(null[k]) / reference;
      }
      analysis->rank_deficiency += static_cast<int>(null.size());
      analysis->unobservable.push_back(std::move(subspace));
    }
    analysis->weak_directions = Columns(directions, weak);
    analysis->weak_singular_values.resize(static_cast<Eigen::Index>(weak.size()));
    for (std::size_t k = 0; k < weak.size(); ++k) {
      analysis->weak_singular_values(k) = s(weak[k]) / reference;
    }
  }
  analysis->determined_singular_values = values / reference;
  analysis->determined_condition_number = values.size() > 0
                                              ? values(0) / values(values.size() - 1)
                                              : std::numeric_limits<double>::infinity();
  return determined;
}

}  // namespace hybridreg
