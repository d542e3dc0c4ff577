// Reference:
//   "Registration of a hybrid robot using the Degradation-Kronecker method and
//   a purely nonlinear method", section 3, eq. (6): each lock group reduces to
//   A_i X = Y B_i, solved with the Kronecker product.
//   A. Li, L. Wang, D. Wu, "Simultaneous robot-world and hand-eye calibration
//   using dual-quaternions and Kronecker product", Int. J. Phys. Sci. 5(10),
//   2010: rotations and translations in one linear least-squares system (the
//   paper's eq. (6)).
//   M. Shah, "Solving the robot-world/hand-eye calibration problem using the
//   Kronecker product", J. Mechanisms Robotics 5(3), 2013: rotations first,
//   from the leading singular pair of sum_i R_A (x) R_B.
//
// The specification is python/hybridreg/reference.py; this file follows it
// step by step so the two agree to rounding. vec is row-major (the paper's
// Vec(R) = [r1 ... r9]), so vec(M N P) = (M (x) P^T) vec(N).

#include "hybridreg/ax_yb.hpp"
#include "hybridreg/config.hpp"
#include "hybridreg/interrupt.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include "hybridreg/model.hpp"
#include "hybridreg/validate.hpp"
#include "leading_eigenpair.hpp"
#include "linalg.hpp"
#include "min_norm.hpp"

namespace hybridreg {
namespace {

using Matrix24d = Eigen::Matrix<double, 24, 24>;
using Vector24d = Eigen::Matrix<double, 24, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// Row-major vec and its inverse, as the paper writes Vec(R).
Eigen::Matrix3d Unvec(const double* entries) {
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = entries[3 * r + c];
  return m;
}

// Sums over the measurements from which both Li's normal matrix and Shah's
// Kronecker sum are assembled; one pass, no per-measurement 12 x 24 Jacobian.
struct KroneckerSums {
  int count = 0;
  Matrix9d kron_ab = Matrix9d::Zero();               // sum R_A (x) R_B
  Eigen::Matrix3d rat_ra = Eigen::Matrix3d::Zero();  // sum R_A^T R_A
  Eigen::Matrix3d b_gram = Eigen::Matrix3d::Zero();  // sum R_B R_B^T + t_B t_B^T
  Eigen::Matrix<double, 9, 3> tb_ra =
      Eigen::Matrix<double, 9, 3>::Zero();           // [3r+c, j]: t_B[c] R_A(r, j)
  Eigen::Vector3d tb = Eigen::Vector3d::Zero();      // sum t_B
  Eigen::Matrix3d ra = Eigen::Matrix3d::Zero();      // sum R_A
  Eigen::Matrix3d ta_tb = Eigen::Matrix3d::Zero();   // sum t_A t_B^T
  Eigen::Vector3d rat_ta = Eigen::Vector3d::Zero();  // sum R_A^T t_A
  Eigen::Vector3d ta = Eigen::Vector3d::Zero();      // sum t_A
};

// Translations are divided by `unit` (1: the input's length unit).
KroneckerSums AccumulateSums(const Poses& A, const Poses& B, double unit) {
  KroneckerSums sums;
  sums.count = static_cast<int>(A.size());
  for (std::size_t i = 0; i < A.size(); ++i) {
    CheckInterrupt();
    const Eigen::Matrix3d ra = A[i].topLeftCorner<3, 3>();
    const Eigen::Vector3d ta = A[i].topRightCorner<3, 1>() / unit;
    const Eigen::Matrix3d rb = B[i].topLeftCorner<3, 3>();
    const Eigen::Vector3d tb = B[i].topRightCorner<3, 1>() / unit;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) sums.kron_ab.block<3, 3>(3 * r, 3 * c) += ra(r, c) * rb;
    sums.rat_ra.noalias() += ra.transpose() * ra;
    sums.b_gram.noalias() += rb * rb.transpose() + tb * tb.transpose();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) sums.tb_ra.row(3 * r + c) += tb(c) * ra.row(r);
    sums.tb += tb;
    sums.ra += ra;
    sums.ta_tb.noalias() += ta * tb.transpose();
    sums.rat_ta.noalias() += ra.transpose() * ta;
    sums.ta += ta;
  }
  return sums;
}

// Singular values of a 3 x 3 matrix, descending, as the square roots of the
// eigenvalues of m^T m in closed form (accurate to ~1e-16 s_1^2 / s_i; ~0.1 us
// against ~1.3 us for a 3 x 3 JacobiSVD with U, V; the projection goes by the
// polar iteration of ProjectToRotation).
Eigen::Vector3d SingularValues(const Eigen::Matrix3d& m) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
  eigen.computeDirect(m.transpose() * m, Eigen::EigenvaluesOnly);
  return eigen.eigenvalues().reverse().cwiseMax(0.0).cwiseSqrt();
}

struct LiRaw {
  Eigen::Matrix3d rx, ry;  // the raw blocks projected to rotations
  Eigen::Vector3d tx, ty;
  Eigen::Matrix<double, 6, 1> singular_values;
  int rank_deficiency = 0;
};

// eq. (6): per measurement the 12 x 24 system
//   [R_A (x) I   -I (x) R_B^T   0     0] [vec R_X]   [ 0 ]
//   [0            I (x) t_B^T  -R_A   I] [vec R_Y] = [t_A]
//                                         [t_X; t_Y]
// whose normal matrix J^T J is assembled here block by block from the sums,
// with the unknowns ordered t_X, t_Y, vec R_X, vec R_Y: vec R_X is not coupled
// with the translations, so its rows start after them (LiProfile), which
// spares the factorisations a third of their products.
constexpr int kTx = 0, kTy = 3, kRx = 6, kRy = 15;

struct LiProfile {
  static constexpr int First(int row) { return row >= kRx && row < kRy ? kRx : 0; }
};

LiRaw LiRotations(const KroneckerSums& s) {
  Matrix24d normal = Matrix24d::Zero();
  Vector24d rhs = Vector24d::Zero();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      // (R_A^T R_A) (x) I for vec R_X.
      for (int k = 0; k < 3; ++k) normal(kRx + 3 * r + k, kRx + 3 * c + k) = s.rat_ra(r, c);
      // I (x) (R_B R_B^T + t_B t_B^T) for vec R_Y.
      normal.block<3, 3>(kRy + 3 * r, kRy + 3 * r) = s.b_gram;
    }
  }
  // -(R_A^T (x) R_B^T) couples vec R_X and vec R_Y.
  normal.block<9, 9>(kRx, kRy) = -s.kron_ab.transpose();
  normal.block<9, 9>(kRy, kRx) = -s.kron_ab;
  // -(I (x) t_B) R_A couples vec R_Y and t_X; I (x) t_B couples vec R_Y and t_Y.
  normal.block<9, 3>(kRy, kTx) = -s.tb_ra;
  normal.block<3, 9>(kTx, kRy) = -s.tb_ra.transpose();
  for (int r = 0; r < 3; ++r) {
    normal.block<3, 1>(kRy + 3 * r, kTy + r) = s.tb;
    normal.block<1, 3>(kTy + r, kRy + 3 * r) = s.tb.transpose();
  }
  normal.block<3, 3>(kTx, kTx) = s.rat_ra;
  normal.block<3, 3>(kTx, kTy) = -s.ra.transpose();
  normal.block<3, 3>(kTy, kTx) = -s.ra;
  normal.block<3, 3>(kTy, kTy) = static_cast<double>(s.count) * Eigen::Matrix3d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) rhs(kRy + 3 * r + c) = s.ta_tb(r, c);
  rhs.segment<3>(kTx) = -s.rat_ta;
  rhs.segment<3>(kTy) = s.ta;

  Vector24d x;
  LiRaw raw;
  raw.rank_deficiency = SolveMinNorm<24, 1, LiProfile>(normal, rhs, kRankTolerance, &x);
  // eq. (6) does not keep the blocks orthogonal; their singular values say how
  // far from a (scaled) rotation they came out.
  const Eigen::Matrix3d block_x = Unvec(x.data() + kRx), block_y = Unvec(x.data() + kRy);
  raw.rx = ProjectToRotation(block_x);
  raw.ry = ProjectToRotation(block_y);
  raw.singular_values << SingularValues(block_x), SingularValues(block_y);
  raw.tx = x.segment<3>(kTx);
  raw.ty = x.segment<3>(kTy);
  return raw;
}

struct ShahRotations {
  Eigen::Matrix3d rx, ry;
  double gap = 0.0;
};

// Shah: R_A R_X = R_Y R_B gives (R_A (x) R_B) vec R_X = vec R_Y, so the sum K
// has vec R_X, vec R_Y (scaled) as its leading right/left singular pair.
// The pair comes from the two largest eigenvalues of K^T K and its leading
// eigenvector by inverse iteration: its right singular vector, at least as
// accurately as a 9 x 9 JacobiSVD gives it (the eigenvalue gap is about twice
// the singular value gap), and u_1 = K v_1 / s_1. ~2 us at n = 10, against
// ~5 us with Eigen's eigenvalues and ~35 us for a 9 x 9 JacobiSVD.
ShahRotations ShahFromKronecker(const Matrix9d& kron_ab) {
  // lazyProduct: at 9 x 9 Eigen otherwise takes its blocked GEMM path, whose
  // packing costs more than the 729 products.
  const Matrix9d gram = kron_ab.transpose().lazyProduct(kron_ab);
  double largest = 0.0, second = 0.0;  // squared singular values
  Vector9d vx;
  if (!LeadingEigenpair(gram, &largest, &second, &vx)) {
    // Dynamic size: a rare path, not worth a fixed-size solver's compile time.
    const SymmetricEigen eigen = EigenDecompose(Eigen::MatrixXd{gram});
    largest = eigen.eigenvalues()(8);
    second = eigen.eigenvalues()(7);
    vx = eigen.eigenvectors().col(8);
  }
  const double s1 = std::sqrt(std::max(largest, 0.0));
  const double s2 = std::sqrt(std::max(second, 0.0));
  Vector9d vy = kron_ab * vx;
  const double vy_norm = vy.norm();
  if (vy_norm > 0.0) vy /= vy_norm;
  // The singular pair is defined up to a joint sign; a rotation has det +1.
  if (Unvec(vx.data()).determinant() < 0.0) {
    vx = -vx;
    vy = -vy;
  }
  ShahRotations shah;
  shah.rx = ProjectToRotation(Unvec(vx.data()));
  shah.ry = ProjectToRotation(Unvec(vy.data()));
  shah.gap = s1 > 0.0 ? (s1 - s2) / s1 : 0.0;
  return shah;
}

struct Translations {
  Eigen::Vector3d tx, ty;
  int rank_deficiency = 0;
};

// R_A t_X - t_Y = R_Y t_B - t_A in least squares, for Li's and for Shah's
// fixed R_Y: the normal matrix does not depend on R_Y, so one factorisation
// serves both (it was factorised twice, 0.3 us each). R_A^T R_A is taken as
// I (as in the reference): inputs are validated as rotations.
std::array<Translations, 2> SolveTranslations(const Poses& A, const Poses& B,
                                              const Eigen::Matrix3d& li_ry,
                                              const Eigen::Matrix3d& shah_ry,
                                              const Eigen::Matrix3d& sum_ra) {
  const double count = static_cast<double>(A.size());
  Matrix6d normal;
  normal.topLeftCorner<3, 3>() = count * Eigen::Matrix3d::Identity();
  normal.bottomRightCorner<3, 3>() = count * Eigen::Matrix3d::Identity();
  normal.topRightCorner<3, 3>() = -sum_ra.transpose();
  normal.bottomLeftCorner<3, 3>() = -sum_ra;
  const Eigen::Matrix3d* ry[2] = {&li_ry, &shah_ry};
  Eigen::Matrix<double, 6, 2> rhs = Eigen::Matrix<double, 6, 2>::Zero();
  for (std::size_t i = 0; i < A.size(); ++i) {
    CheckInterrupt();
    for (int k = 0; k < 2; ++k) {
      const Eigen::Vector3d residual =
          *ry[k] * B[i].topRightCorner<3, 1>() - A[i].topRightCorner<3, 1>();
      rhs.col(k).head<3>().noalias() += A[i].topLeftCorner<3, 3>().transpose() * residual;
      rhs.col(k).tail<3>() -= residual;
    }
  }
  Eigen::Matrix<double, 6, 2> x;
  const int rank_deficiency = SolveMinNorm<6>(normal, rhs, kRankTolerance, &x);
  std::array<Translations, 2> out;
  for (int k = 0; k < 2; ++k) out[k] = {x.col(k).head<3>(), x.col(k).tail<3>(), rank_deficiency};
  return out;
}

struct Candidate {
  Pose X, Y;
  int rank_deficiency = 0;
};

bool LiReliable(const Eigen::Matrix<double, 6, 1>& sv) {
  return sv.head<3>().maxCoeff() > 0.0 && sv.tail<3>().maxCoeff() > 0.0 &&
         sv.head<3>().minCoeff() >= kLiMinSingularRatio * sv.head<3>().maxCoeff() &&
         sv.tail<3>().minCoeff() >= kLiMinSingularRatio * sv.tail<3>().maxCoeff();
}

double SingularRatio(const Eigen::Vector3d& sv) {
  return sv.maxCoeff() > 0.0 ? sv.minCoeff() / sv.maxCoeff() : 0.0;
}

std::string UnreliableMessage(const Eigen::Matrix<double, 6, 1>& sv, double gap) {
  return "neither Li's nor Shah's method determines the rotation: Li's raw rotation blocks "
         "have singular value ratios " +
         FormatG(SingularRatio(sv.head<3>()), 3) + " (R_X) and " +
         FormatG(SingularRatio(sv.tail<3>()), 3) +
         " (R_Y), both must be >= " + FormatG(kLiMinSingularRatio, 3) +
         "; Shah's Kronecker sum has a singular value gap of " + FormatG(gap, 3) +
         ", must be >= " + FormatG(kShahMinGap, 3) +
         " (are the rotations of the group too similar?)";
}

// When A and B only translate, R_A R_X = R_Y R_B holds for their constant
// rotations alone and t_A,i = R_Y t_B,i + (t_Y - R_A t_X): R_Y is the rotation
// that best maps the centred t_B onto the centred t_A (Kabsch, det +1), and
// R_X = R_A0^T R_Y R_B0. One stream that only translates is enough: the
// model then holds the other's rotations constant too, and what they vary is
// noise (1 % relative noise on a 120 deg rotation spreads 40 readings by more
// than 5 deg). nullopt when both streams rotate or the translations of B do
// not span a plane.
std::optional<std::pair<Eigen::Matrix3d, Eigen::Matrix3d>> RotationsFromTranslations(
    const Poses& A, const Poses& B) {
  if (!OnlyTranslates(A) && !OnlyTranslates(B)) return std::nullopt;
  const Pose mean_a = ChordalMean(A), mean_b = ChordalMean(B);
  const CentredTranslations sums = CentreTranslations(A, B);
  const Eigen::Vector3d extents = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(sums.spread_b)
                                      .eigenvalues()
                                      .cwiseMax(0.0)
                                      .cwiseSqrt();
  if (!(extents(1) >= kMinTranslationPlane * extents(2)) || extents(2) <= 0.0) return std::nullopt;
  const Eigen::Matrix3d ry = ProjectToRotation(sums.cross);
  return std::make_pair(
      Eigen::Matrix3d(mean_a.topLeftCorner<3, 3>().transpose() * ry * mean_b.topLeftCorner<3, 3>()),
      ry);
}

}  // namespace

CentredTranslations CentreTranslations(const Poses& A, const Poses& B) {
  Eigen::Vector3d mean_a = Eigen::Vector3d::Zero(), mean_b = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < A.size(); ++i) {
    mean_a += A[i].topRightCorner<3, 1>();
    mean_b += B[i].topRightCorner<3, 1>();
  }
  mean_a /= static_cast<double>(A.size());
  mean_b /= static_cast<double>(B.size());
  CentredTranslations sums;
  for (std::size_t i = 0; i < A.size(); ++i) {
    const Eigen::Vector3d ta = A[i].topRightCorner<3, 1>() - mean_a;
    const Eigen::Vector3d tb = B[i].topRightCorner<3, 1>() - mean_b;
    sums.cross.noalias() += ta * tb.transpose();
    sums.spread_b.noalias() += tb * tb.transpose();
    sums.squares_a += ta.squaredNorm();
    sums.squares_b += tb.squaredNorm();
  }
  return sums;
}

bool OnlyTranslates(const Poses& poses) {
  const Eigen::Matrix3d mean = ChordalMean(poses).topLeftCorner<3, 3>();
  const double limit = kPureTranslationDeg * M_PI / 180.0;
  for (const Pose& pose : poses) {
    if (RotationAngle(mean, pose.topLeftCorner<3, 3>()) > limit) return false;
  }
  return true;
}

// flatten: GCC -O2 leaves the chain's 3 x 3 products as calls otherwise.
HYBRIDREG_FLATTEN double SubproblemCost(const Poses& A, const Poses& B, const Pose& X,
                                        const Pose& Y, double scale) {
  double rotation_sq = 0.0;
  double translation_sq = 0.0;
  const Rigid<double> x = ToRigid(X), y = ToRigid(Y);
  for (std::size_t i = 0; i < A.size(); ++i) {
    // AX = YB is the model with Z = C = I.
    const SquaredParts parts = SquaredResidualParts(
        ChainMeasurement(ToRigid(A[i]), ToRigid(B[i]), IdentityFactor{}, x, y, IdentityFactor{}));
    rotation_sq += parts.rotation;
    translation_sq += parts.translation;
  }
  return rotation_sq + translation_sq / (scale * scale);
}

AxYbResult SolveAxYb(const Poses& A, const Poses& B, const AxYbOptions& options) {
  if (A.size() != B.size()) {
    throw std::invalid_argument("A and B must have the same number of measurements, got " +
                                std::to_string(A.size()) + ", " + std::to_string(B.size()));
  }
  if (A.size() < 3) {
    throw std::invalid_argument("AX=YB needs at least 3 measurements, got " +
                                std::to_string(A.size()));
  }
  const AxYbMethod method = options.method;
  if (method != AxYbMethod::kAuto && method != AxYbMethod::kLi && method != AxYbMethod::kShah) {
    throw std::invalid_argument("unknown AX=YB method (enum value " +
                                std::to_string(static_cast<int>(method)) + ")");
  }
  if (options.translation != TranslationMode::kResolve &&
      options.translation != TranslationMode::kPaper) {
    throw std::invalid_argument("unknown translation mode (enum value " +
                                std::to_string(static_cast<int>(options.translation)) + ")");
  }

  // Both methods always run: their reliability figures are part of the result.
  // For kAuto, Li's rows are made dimensionless (translations in units of L)
  // so that its candidate and its reliability do not depend on the length
  // unit; kLi keeps the paper's rows in the input unit.
  const double scale = LengthScale({&A, &B});
  const double unit = method == AxYbMethod::kAuto ? scale : 1.0;
  const KroneckerSums sums = AccumulateSums(A, B, unit);
  LiRaw li = LiRotations(sums);
  li.tx *= unit;
  li.ty *= unit;
  const ShahRotations shah = ShahFromKronecker(sums.kron_ab);

  AxYbResult result;
  result.li_singular_values = li.singular_values;
  result.shah_gap = shah.gap;
  result.li_reliable = LiReliable(li.singular_values);
  result.shah_reliable = shah.gap >= kShahMinGap;

  // Li's column goes unused for translation kPaper, or when only Shah runs.
  const auto [li_t, shah_t] = SolveTranslations(A, B, li.ry, shah.ry, sums.ra);
  Candidate li_candidate, shah_candidate;
  const bool want_li = method == AxYbMethod::kLi || method == AxYbMethod::kAuto;
  const bool want_shah = method == AxYbMethod::kShah || method == AxYbMethod::kAuto;
  if (want_li) {
    if (options.translation == TranslationMode::kPaper) {
      // The paper keeps eq. (6)'s translations, solved jointly with the
      // unprojected rotations.
      li_candidate = {MakePose(li.rx, li.tx), MakePose(li.ry, li.ty), li.rank_deficiency};
    } else {
      // Re-solving against the projected R_Y removes the error the
      // orthogonalisation introduced into the joint solution.
      li_candidate = {MakePose(li.rx, li_t.tx), MakePose(li.ry, li_t.ty), li_t.rank_deficiency};
    }
  }
  if (want_shah) {
    shah_candidate = {MakePose(shah.rx, shah_t.tx), MakePose(shah.ry, shah_t.ty),
                      shah_t.rank_deficiency};
  }

  AxYbMethod chosen = method;
  double cost = 0.0;
  if (method == AxYbMethod::kAuto) {
    if (!result.li_reliable && !result.shah_reliable) {
      const auto rotations = RotationsFromTranslations(A, B);
      if (!rotations) throw std::invalid_argument(UnreliableMessage(li.singular_values, shah.gap));
      const Translations t =
          SolveTranslations(A, B, rotations->second, rotations->second, sums.ra)[0];
      result.X = MakePose(rotations->first, t.tx);
      result.Y = MakePose(rotations->second, t.ty);
      result.method = AxYbMethod::kTranslations;
      result.rank_deficiency = t.rank_deficiency;
      result.cost = SubproblemCost(A, B, result.X, result.Y, scale);
      return result;
    }
    // The reliable method with the clearly smaller cost wins; a tie goes to "li".
    const double li_cost =
        result.li_reliable ? SubproblemCost(A, B, li_candidate.X, li_candidate.Y, scale) : 0.0;
    const double shah_cost = result.shah_reliable
                                 ? SubproblemCost(A, B, shah_candidate.X, shah_candidate.Y, scale)
                                 : 0.0;
    if (!result.shah_reliable ||
        (result.li_reliable && !ClearlyBetter(shah_cost, li_cost, A.size()))) {
      chosen = AxYbMethod::kLi;
      cost = li_cost;
    } else {
      chosen = AxYbMethod::kShah;
      cost = shah_cost;
    }
  }
  const Candidate& winner = chosen == AxYbMethod::kLi ? li_candidate : shah_candidate;
  if (method != AxYbMethod::kAuto) cost = SubproblemCost(A, B, winner.X, winner.Y, scale);
  result.X = winner.X;
  result.Y = winner.Y;
  result.method = chosen;
  result.rank_deficiency = winner.rank_deficiency;
  result.cost = cost;
  return result;
}

}  // namespace hybridreg
