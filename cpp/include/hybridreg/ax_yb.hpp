#pragma once
// A_i X = Y B_i: the robot-world / hand-eye sub-problem that each lock group
// of the hybrid problem reduces to.

#include <cstddef>

#include "hybridreg/enum_names.hpp"
#include "hybridreg/se3.hpp"

namespace hybridreg {

// kTranslations: the streams only translate (one of them, and the model
// holds the other constant), so their rotations say nothing about R_X and
// R_Y; R_Y then comes from the translations (kAuto only).
enum class AxYbMethod { kAuto, kLi, kShah, kTranslations };
constexpr EnumNames<AxYbMethod, 4> Names(AxYbMethod) {
  return {{{AxYbMethod::kAuto, "auto"},
           {AxYbMethod::kLi, "li"},
           {AxYbMethod::kShah, "shah"},
           {AxYbMethod::kTranslations, "translations"}}};
}
enum class TranslationMode {
  kResolve,  // re-solve the translations after projecting the rotations
  kPaper,    // keep Li's least-squares translations (the paper's D-K)
};
constexpr EnumNames<TranslationMode, 2> Names(TranslationMode) {
  return {{{TranslationMode::kResolve, "resolve"}, {TranslationMode::kPaper, "paper"}}};
}

struct AxYbOptions {
  AxYbMethod method = AxYbMethod::kAuto;
  TranslationMode translation = TranslationMode::kResolve;
};

struct AxYbResult {
  Pose X = Pose::Identity();
  Pose Y = Pose::Identity();
  AxYbMethod method = AxYbMethod::kLi;  // the method that produced X, Y
  // Singular values of Li's raw R_X block (0-2) and R_Y block (3-5), descending.
  Eigen::Matrix<double, 6, 1> li_singular_values = Eigen::Matrix<double, 6, 1>::Zero();
  double shah_gap = 0.0;    // (s1 - s2) / s1 of Shah's Kronecker sum
  int rank_deficiency = 0;  // directions dropped from the translation solve
  double cost = 0.0;        // SubproblemCost of X, Y
  bool li_reliable = false;
  bool shah_reliable = false;
};

// Thresholds, documented in the README (Conventions).
inline constexpr double kRankTolerance = 1e-5;
inline constexpr double kLiMinSingularRatio = 0.5;
inline constexpr double kShahMinGap = 1e-4;
// A stream whose rotations all lie within this of their mean only translates
// (kTranslations), up to noise: 0.5 % relative noise on a 100 deg rotation is
// 0.5 deg per reading. Their translations must then span a plane: the second
// principal extent at least kMinTranslationPlane of the first. (Only tried when
// neither Li's nor Shah's reliability test passes: rotations that really vary
// pass one of them.)
inline constexpr double kPureTranslationDeg = 5.0;
inline constexpr double kMinTranslationPlane = 0.05;
// Whether every rotation of poses lies within kPureTranslationDeg of their
// chordal mean.
bool OnlyTranslates(const Poses& poses);
// Sums over the translations of A and B, each centred on its mean (as
// ChordalMean's): cross = sum t_A t_B^T, spread_b = sum t_B t_B^T, and the
// squared norms. What a rotation between two translating streams (Kabsch) is
// fitted from.
struct CentredTranslations {
  Eigen::Matrix3d cross = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d spread_b = Eigen::Matrix3d::Zero();
  double squares_a = 0.0;
  double squares_b = 0.0;
};
CentredTranslations CentreTranslations(const Poses& A, const Poses& B);
// Candidate costs closer than kCostTieTolerance * (cost + n) are a tie, which
// the first candidate wins: noise-free costs differ only by rounding.
inline constexpr double kCostTieTolerance = 1e-12;

// Whether `cost` beats `best` by more than the tie tolerance (n measurements).
inline bool ClearlyBetter(double cost, double best, std::size_t n) {
  return cost < best - kCostTieTolerance * (best + static_cast<double>(n));
}

// Throws std::invalid_argument when A and B differ in length or hold fewer
// than 3 measurements, or when kAuto finds neither method reliable.
AxYbResult SolveAxYb(const Poses& A, const Poses& B, const AxYbOptions& options = {});

// sum_i ||R_A R_X - R_Y R_B||_F^2 + ||R_A t_X + t_A - R_Y t_B - t_Y||^2 / L^2,
// L = scale = LengthScale({A, B}) (passed in: the candidates share it).
double SubproblemCost(const Poses& A, const Poses& B, const Pose& X, const Pose& Y, double scale);

}  // namespace hybridreg
