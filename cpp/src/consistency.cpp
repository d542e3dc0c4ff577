// The model-free checks of consistency.hpp.

#include "hybridreg/consistency.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include "hybridreg/groups.hpp"
#include "hybridreg/interrupt.hpp"
#include "hybridreg/model.hpp"
#include "noise.hpp"
#include "stats.hpp"

namespace hybridreg {
namespace {

constexpr double kDeg = 180.0 / M_PI;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Median of chi-square with 1 degree of freedom (noise.hpp has 3's): a robust
// variance from the median of squares.
constexpr double kMedianChiSquare1 = 0.454936423119573;
// Noise levels below this (degrees) are rounding: noise-free data agree.
constexpr double kNoiseFloorDeg = 1e-7;
constexpr double kFitFloorFraction = 1e-3;
constexpr int kTrimPasses = 3;

// stats.hpp's Median, NaN for no values.
double MedianOrNaN(const std::vector<double>& values) {
  if (values.empty()) return kNaN;
  return Median(
      Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size())));
}

// The relative motion M_j^-1 M_i as its angle (radians), unit axis and translation.
struct Motion {
  double angle;
  Eigen::Vector3d axis;
  Eigen::Vector3d translation;
};

Motion Relative(const Pose& mi, const Pose& mj) {
  const Eigen::Matrix3d rj_t = mj.topLeftCorner<3, 3>().transpose();
  Motion motion;
  motion.angle = AngleAxisOf(rj_t * mi.topLeftCorner<3, 3>(), &motion.axis);
  motion.translation = rj_t * (mi.topRightCorner<3, 1>() - mj.topRightCorner<3, 1>());
  return motion;
}

// The invariant length of a motion: its translation along the screw axis,
// or, when both motions barely rotate, the translation's norm.
double ScrewLength(const Motion& m, bool pure_translation) {
  return pure_translation ? m.translation.norm() : m.axis.dot(m.translation);
}

struct Streams {
  Poses p, q;
};

Streams GroupStreams(const Poses& A, const Poses& B, const Poses& C, Lock lock,
                     const std::vector<int>& members) {
  Streams s;
  s.p.reserve(members.size());
  s.q.reserve(members.size());
  for (int i : members) {
    s.p.push_back(lock == Lock::kC || lock == Lock::kB ? A[i] : Invert(B[i]));
    s.q.push_back(lock == Lock::kC ? B[i] : C[i]);
  }
  return s;
}

// Squared rotation residuals of P U = V Q.
std::vector<double> SquaredResiduals(const Streams& s, const AxYbResult& fit) {
  const Eigen::Matrix3d ru = fit.X.topLeftCorner<3, 3>();
  const Eigen::Matrix3d rv = fit.Y.topLeftCorner<3, 3>();
  std::vector<double> squares;
  squares.reserve(s.p.size());
  for (std::size_t i = 0; i < s.p.size(); ++i) {
    const double r =
        RotationAngle(rv * s.q[i].topLeftCorner<3, 3>(), s.p[i].topLeftCorner<3, 3>() * ru);
    squares.push_back(r * r);
  }
  return squares;
}

// Per-axis rotation noise (degrees) from squared residuals, robustly and
// corrected for the 6 rotation unknowns.
double NoiseDeg(const std::vector<double>& squares) {
  const double n = static_cast<double>(squares.size());
  const double redundancy = (3.0 * n - 6.0) / (3.0 * n);
  return std::sqrt(MedianOrNaN(squares) / kChiSquare3Median / redundancy) * kDeg;
}

std::optional<AxYbResult> TrySolve(const Poses& p, const Poses& q) {
  try {
    return SolveAxYb(p, q);
  } catch (const std::invalid_argument&) {
    return std::nullopt;
  }
}

// The group's fit noise: of the given fit (D-K's), and when that is too
// large for the angle noise, of the best of two refits: the automatic A X = Y
// B method (D-K may have been asked for Li's), and one without the
// measurements whose residual is beyond 3x the median (a few outliers pull a
// least-squares fit off every other measurement, and the median with it).
// The data are consistent if any fit explains them. NaN when nothing solves.
double FitNoiseDeg(const Streams& s, const AxYbResult* given, double allowed_deg) {
  double best = std::numeric_limits<double>::infinity();
  std::vector<double> squares;
  if (given != nullptr) {
    squares = SquaredResiduals(s, *given);
    best = NoiseDeg(squares);
    if (best <= allowed_deg) return best;
  }
  const std::optional<AxYbResult> automatic = TrySolve(s.p, s.q);
  if (automatic) {
    const std::vector<double> automatic_squares = SquaredResiduals(s, *automatic);
    const double noise = NoiseDeg(automatic_squares);
    if (noise < best) {
      best = noise;
      squares = automatic_squares;
    }
  }
  // Trimmed refits: a least-squares fit pulled by outliers leaves most
  // residuals a few times the noise, so the trimming is repeated on each refit.
  for (int pass = 0; pass < kTrimPasses && !squares.empty() && best > allowed_deg; ++pass) {
    const double cut = 9.0 * MedianOrNaN(squares);
    Streams kept;
    for (std::size_t i = 0; i < squares.size(); ++i) {
      if (squares[i] > cut) continue;
      kept.p.push_back(s.p[i]);
      kept.q.push_back(s.q[i]);
    }
    if (kept.p.size() == s.p.size() || static_cast<int>(kept.p.size()) < kMinGroupSize) break;
    const std::optional<AxYbResult> trimmed = TrySolve(kept.p, kept.q);
    if (!trimmed) break;
    squares = SquaredResiduals(s, *trimmed);
    best = std::min(best, NoiseDeg(squares));
  }
  return best;
}

// A translating group's translations map onto each other by a rotation,
// t_P,i = R t_Q,i + c (P U = V Q with constant rotations; Kabsch on the
// centred translations, cross-covariance singular values s1 >= s2 >= s3).
//   mirror_ratio: the squared residuals of the best rotation over those of
//     the best orthogonal map. 1 for consistent data. An inverted stream
//     mirrors its translations (t -> -R0^T t): the best orthogonal map is a
//     reflection, the rotation's residuals are larger by 4 s3, and the ratio
//     is 1 + 4/3 (e3 / sigma)^2 (e3 the third principal extent, sigma the
//     per-axis noise): a planar motion's mirror is a rotation, and passes.
//   scale: the best similarity's scale (Umeyama), (s1 + s2 +- s3) / |t_Q|^2,
//     where it explains at least kMinExplained of P's spread (a stream in
//     another length unit); NaN otherwise (small translations against the
//     lever arms of the remaining rotations).
struct TranslationMap {
  double mirror_ratio = 1.0;
  double scale = kNaN;
};

TranslationMap FitTranslations(const Streams& s) {
  const CentredTranslations sums = CentreTranslations(s.p, s.q);
  const double p2 = sums.squares_a, q2 = sums.squares_b;
  TranslationMap out;
  if (!(p2 > 0.0 && q2 > 0.0)) return out;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sums.cross,
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  const bool mirrored = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0;
  const double trace = sv(0) + sv(1) + (mirrored ? -sv(2) : sv(2));  // the best rotation's
  if (mirrored) {
    const double orthogonal = std::max(p2 + q2 - 2.0 * sv.sum(), 0.0);
    // Exact data: the floor keeps the ratio finite (and far above the limit).
    out.mirror_ratio = (orthogonal + 4.0 * sv(2)) / std::max(orthogonal, 1e-24 * (p2 + q2));
  }
  const double unexplained = p2 - trace * trace / q2;
  if (trace > 0.0 && unexplained <= (1.0 - kMinExplained) * p2) out.scale = trace / q2;
  return out;
}

GroupConsistency CheckGroup(const Streams& s, Lock lock, const AxYbResult* fit) {
  const int n = static_cast<int>(s.p.size());
  GroupConsistency out;
  out.group = lock;
  out.size = n;
  std::vector<double> angles, differences, squares, ratios, lengths_q;
  std::vector<std::pair<double, double>> lengths;
  const int strides = std::min(kConsistencyStrides, n / 2);
  // Medians of a few thousand pairs are as good as of all: large groups take every step-th i.
  const int step = std::max(1, strides * n / kMaxConsistencyPairs);
  // Angles from neighbouring measurements, whose small motions show a misalignment in time;
  // lengths from pairs a tenth of the group apart: where neighbouring readings barely move
  // (a log of continuous motion), (I - R) t_U breaks the translations' invariance.
  const int far = std::max(1, n / 10);
  for (const int unit : {1, far}) {
    if (unit == far && far == 1 && !angles.empty()) break;
    for (int k = 1; k <= strides; ++k) {
      const int shift = k * unit;
      for (int i = 0; i < n && !(2 * shift == n && i >= shift); i += step) {
        CheckInterrupt();
        const int j = (i + shift) % n;
        const Motion mp = Relative(s.p[i], s.p[j]);
        const Motion mq = Relative(s.q[i], s.q[j]);
        if (unit == 1) {
          const double difference = mp.angle - mq.angle;
          angles.push_back((mp.angle + mq.angle) / 2.0);
          differences.push_back(std::abs(difference));
          squares.push_back(difference * difference);
        }
        if (unit != far) continue;
        const double smaller = std::min(mp.angle, mq.angle) * kDeg;
        const double larger = std::max(mp.angle, mq.angle) * kDeg;
        const bool pure = larger < kMaxPureTranslationDeg;
        if (pure || smaller >= kMinScrewAngleDeg) {
          lengths.emplace_back(ScrewLength(mp, pure), ScrewLength(mq, pure));
          lengths_q.push_back(std::abs(lengths.back().second));
        }
      }
    }
  }
  out.pairs = static_cast<int>(angles.size());
  out.motion_deg = MedianOrNaN(angles) * kDeg;
  out.invariant_noise_deg = std::sqrt(MedianOrNaN(squares) / (2.0 * kMedianChiSquare1)) * kDeg;
  out.angle_mismatch = out.motion_deg >= kMinTestedMotionDeg
                           ? MedianOrNaN(differences) * kDeg / out.motion_deg
                           : kNaN;
  out.motions_agree = !(out.angle_mismatch > kMaxAngleMismatch);

  // Lengths: the ratio over the pairs whose Q length is not small.
  const double typical = MedianOrNaN(lengths_q);
  for (const auto& [lp, lq] : lengths) {
    if (std::abs(lq) >= 0.5 * typical && std::abs(lq) > 0.0) ratios.push_back(lp / lq);
  }
  out.length_ratio = ratios.size() >= 3 ? MedianOrNaN(ratios) : kNaN;
  out.lengths_agree =
      !(out.length_ratio < 1.0 / kMaxLengthRatio || out.length_ratio > kMaxLengthRatio);

  // A group that only translates has its rotations fitted to its
  // translations (ax_yb.hpp): their residuals show the translations' noise,
  // not the rotations'. Its test is the translations' handedness instead.
  if (OnlyTranslates(s.p) && OnlyTranslates(s.q)) {
    const TranslationMap map = FitTranslations(s);
    out.fit_noise_deg = kNaN;
    out.fit_noise_ratio = map.mirror_ratio;
    out.fit_agrees = !(out.fit_noise_ratio > kMaxFitNoiseRatio);
    // Few screw pairs where rotations are this small: the translations' scale.
    if (std::isnan(out.length_ratio)) {
      out.length_ratio = map.scale;
      out.lengths_agree =
          !(out.length_ratio < 1.0 / kMaxLengthRatio || out.length_ratio > kMaxLengthRatio);
    }
    return out;
  }
  // A residual below kFitFloorFraction of the motion is no fault (a weakly
  // moving group's fit is inexact to about that on exact data).
  const double floor =
      std::max({out.invariant_noise_deg, kNoiseFloorDeg, kFitFloorFraction * out.motion_deg});
  out.fit_noise_deg = FitNoiseDeg(s, fit, std::sqrt(kMaxFitNoiseRatio) * floor);
  out.fit_noise_ratio = out.fit_noise_deg <= kNoiseFloorDeg
                            ? 0.0
                            : (out.fit_noise_deg / floor) * (out.fit_noise_deg / floor);
  out.fit_agrees = !(out.fit_noise_ratio > kMaxFitNoiseRatio);
  return out;
}

}  // namespace

std::vector<GroupConsistency> CheckConsistency(const Poses& A, const Poses& B, const Poses& C,
                                               const std::vector<Lock>& fixed,
                                               const std::vector<DkSubproblem>* solved) {
  std::vector<GroupConsistency> out;
  for (Lock lock : {Lock::kC, Lock::kB, Lock::kA}) {
    const std::vector<int> members = Members(fixed, lock);
    if (static_cast<int>(members.size()) < kMinGroupSize) continue;
    const AxYbResult* fit = nullptr;
    if (solved != nullptr) {
      for (const DkSubproblem& sub : *solved) {
        if (sub.group == lock) fit = &sub.solution;
      }
    }
    out.push_back(CheckGroup(GroupStreams(A, B, C, lock, members), lock, fit));
  }
  return out;
}

void CheckAnswer(const Poses& A, const Poses& B, const Poses& C, const std::vector<Lock>& fixed,
                 const Pose& X, const Pose& Y, const Pose& Z,
                 std::vector<GroupConsistency>* groups) {
  for (GroupConsistency& g : *groups) {
    const std::vector<int> members = Members(fixed, g.group);
    const Poses& locked = g.group == Lock::kC ? C : g.group == Lock::kB ? B : A;
    Poses readings;
    for (int i : members) readings.push_back(locked[i]);
    const Pose mean = ChordalMean(readings);
    // dk.cpp's sub-problems: 'C' A X_t = Y B, X_t = X C0^-1 Z^-1; 'B' A X = Y_t C,
    // Y_t = Y B0 Z; 'A' B^-1 W = Z C, W = Y^-1 A0 X.
    AxYbResult fit;
    if (g.group == Lock::kC) {
      fit.X = X * Invert(mean) * Invert(Z);
      fit.Y = Y;
    } else if (g.group == Lock::kB) {
      fit.X = X;
      fit.Y = Y * mean * Z;
    } else {
      fit.X = Invert(Y) * mean * X;
      fit.Y = Z;
    }
    const double floor =
        std::max({g.invariant_noise_deg, kNoiseFloorDeg, kFitFloorFraction * g.motion_deg});
    const Streams streams = GroupStreams(A, B, C, g.group, members);
    if (OnlyTranslates(streams.p) && OnlyTranslates(streams.q)) continue;  // as CheckGroup
    g.answer_noise_deg = NoiseDeg(SquaredResiduals(streams, fit));
    g.answer_noise_ratio = (g.answer_noise_deg / floor) * (g.answer_noise_deg / floor);
    g.answer_agrees = !(g.answer_noise_ratio > kMaxAnswerNoiseRatio);
    if (g.answer_noise_ratio <= kMaxFitNoiseRatio) g.fit_agrees = true;
  }
}

std::vector<Mislabel> FindMislabels(const Poses& A, const Poses& B, const Poses& C,
                                    const std::vector<Lock>& fixed) {
  std::vector<Mislabel> out;
  for (Lock lock : {Lock::kC, Lock::kB, Lock::kA}) {
    const std::vector<int> members = Members(fixed, lock);
    if (static_cast<int>(members.size()) < kMinGroupSize) continue;
    const Poses& stream = lock == Lock::kC ? C : lock == Lock::kB ? B : A;
    Poses readings;
    readings.reserve(members.size());
    for (int i : members) readings.push_back(stream[i]);
    // The mean of the readings near the first mean: a mislabelled reading moved
    // the first by a tenth of its distance in a group of ten.
    std::vector<double> rotations, translations;
    Pose mean = ChordalMean(readings);
    for (int pass = 0; pass < 2; ++pass) {
      rotations.clear();
      translations.clear();
      for (const Pose& reading : readings) {
        CheckInterrupt();
        rotations.push_back(
            RotationAngle(mean.topLeftCorner<3, 3>(), reading.topLeftCorner<3, 3>()) * kDeg);
        translations.push_back(
            (reading.topRightCorner<3, 1>() - mean.topRightCorner<3, 1>()).norm());
      }
      if (pass == 1) break;
      const double near_rotation = 3.0 * MedianOrNaN(rotations) + kDetectRotationDeg;
      const double near_translation =
          3.0 * MedianOrNaN(translations) + kDetectTranslationFraction * LengthScale({&stream});
      Poses near;
      for (std::size_t k = 0; k < readings.size(); ++k) {
        if (rotations[k] <= near_rotation && translations[k] <= near_translation) {
          near.push_back(readings[k]);
        }
      }
      if (near.empty() || near.size() == readings.size()) break;
      mean = ChordalMean(near);
    }
    const double max_rotation =
        std::max(kDetectRotationDeg, kMislabelScatter * MedianOrNaN(rotations));
    const double max_translation = std::max(kDetectTranslationFraction * LengthScale({&stream}),
                                            kMislabelScatter * MedianOrNaN(translations));
    for (std::size_t k = 0; k < members.size(); ++k) {
      if (rotations[k] > max_rotation || translations[k] > max_translation) {
        out.push_back({members[k], lock, rotations[k], translations[k]});
      }
    }
  }
  std::sort(out.begin(), out.end(),
            [](const Mislabel& a, const Mislabel& b) { return a.index < b.index; });
  return out;
}

}  // namespace hybridreg
