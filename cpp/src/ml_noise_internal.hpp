#pragma once
// Pieces of the ML noise estimation (ml_noise.hpp) shared by its files:
// ml_noise.cpp (the noise models and the floor), ml_whiten.cpp (whitening,
// the hat matrix and the normal equations), ml_variance.cpp (the variance
// components) and ml_noise_covariance.cpp (their covariance, and the
// covariance of the unknowns with it). Internal header.

#include <array>
#include <vector>

#include <Eigen/Core>

#include "ml_noise.hpp"

namespace hybridreg::ml {

// Pseudo-inverse of the Jacobi-scaled normal matrix: eigenvalues below this
// fraction of the largest are dropped (a gauge, e.g. a translating C).
constexpr double kNormalTolerance = 1e-10;

int StreamOfComponent(MlNoiseModel model, int component);

// The floor of a component: kMlNoiseFloor^2 times the largest of its part.
double FloorOf(MlNoiseModel model, const std::vector<double>& theta, int component);
bool IsFloored(MlNoiseModel model, const std::vector<double>& theta, int component);

// sum_k share_k |after_k - before_k| / before_k: how much the covariances
// move, not the small components that barely enter them.
double WeightedChange(const std::vector<double>& share, const std::vector<double>& before,
                      const std::vector<double>& after);

// Cauchy's IRLS weight rho'(s) at s = |W r|^2 (1 without a robust loss).
double RobustWeight(const WhitenedBlock& block, double robust_scale);

// *upper += weight M^T M, upper triangle only.
template <int K, int N>
void AddUpper(const Eigen::Matrix<double, K, N>& M, double weight,
              Eigen::Matrix<double, N, N>* upper) {
  for (int j = 0; j < N; ++j) {
    for (int i = 0; i <= j; ++i) (*upper)(i, j) += weight * M.col(i).dot(M.col(j));
  }
}

// A symmetric matrix over the unknowns' columns (X, Y, Z, then 6 per
// group) summed from blocks in fixed-size pieces, which Eigen unrolls and
// vectorises (+= on blocks of a dynamic matrix was a third of the time): the
// X, Y, Z block, and per group its cross and diagonal blocks (no residual
// block touches two groups, so the rest is zero).
class PieceSums {
 public:
  explicit PieceSums(int groups)
      : xyz_(Matrix18::Zero()),
        cross_(groups, Matrix18x6::Zero()),
        group_(groups, Matrix6::Zero()) {}

  // += weight M^T M for M = [x | g], the rows of one whitened block in the
  // X, Y, Z columns (x, none for a prior) and in its group's (g, none for
  // group < 0).
  // Column dot products, and the symmetric blocks' upper triangles only:
  // at these sizes twice as fast as Eigen's lazy products.
  template <int K>
  void AddOuter(const Eigen::Matrix<double, K, 18>& x, const Eigen::Matrix<double, K, 6>& g,
                bool prior, int group, double weight) {
    if (!prior) AddUpper(x, weight, &xyz_);
    if (group < 0) return;
    if (!prior) {
      for (int j = 0; j < 6; ++j) {
        for (int i = 0; i < 18; ++i) cross_[group](i, j) += weight * x.col(i).dot(g.col(j));
      }
    }
    AddUpper(g, weight, &group_[group]);
  }

  Eigen::MatrixXd Full() const;

 private:
  using Matrix18 = Eigen::Matrix<double, 18, 18>;
  using Matrix18x6 = Eigen::Matrix<double, 18, 6>;
  Matrix18 xyz_;
  std::vector<Matrix18x6> cross_;
  std::vector<Matrix6> group_;
};

int GroupColumn(const BlockLinearization& block);

// Per noise factor F of the block (of component k), its whitened W F into
// *whitened and G_k += (W J)^T (W F) (W F)^T (W J): G_k / theta_k's share of
// sum (W J)^T W Q_k W^T (W J), which the hat traces and the components'
// Fisher information need.
void AddFactorGrams(const BlockLinearization& block, const WhitenedBlock& w,
                    std::array<Matrix6x3, 6>* whitened, std::vector<PieceSums>* gram);

// Foerstner's sums of one pass, per component k: sum u^T Q_k u (u = W^T W r),
// sum tr(W^T W Q_k), and G_k = sum J^T W^T W Q_k W^T W J, from which
// tr(H W Q_k W^T) = tr(N^+ G_k) once N is complete: one pass per update.
// And the Fisher information of theta without the hat terms,
// 1/2 sum tr(B_k B_l) (B_k = W Q_k W^T): the scoring step's metric.
struct ComponentSums {
  ComponentSums(int count, int groups)
      : numerator(count, 0.0),
        trace(count, 0.0),
        gram(count, PieceSums(groups)),
        information(Eigen::MatrixXd::Zero(count, count)) {}
  std::vector<double> numerator, trace;
  std::vector<PieceSums> gram;
  Eigen::MatrixXd information;
  double blocks = 0.0;
};

// One pass: the normal equations at theta and, when sums is set, Foerstner's sums.
WhitenedSystem Accumulate(const BlockSource& source, int groups, const std::vector<double>& theta,
                          double robust_scale, ComponentSums* sums);

}  // namespace hybridreg::ml
