#pragma once
// Whether the data can fit the model at all, before any answer is trusted.
//
// Within a lock group the two moving streams P, Q of its A X = Y B
// sub-problem P U = V Q (dk.cpp: 'C' (A, B), 'B' (A, C), 'A' (B^-1, C)) see
// one motion in two frames: P_j^-1 P_i = U (Q_j^-1 Q_i) U^-1. A relative
// motion and its conjugate have the same rotation angle and the same
// translation along the screw axis (Chen 1991), whatever U and V are. So
// three checks need no estimate of the unknowns and no noise model:
//   motions:  the pairs' angles agree (a reading paired with another
//             measurement's, a clock offset, a wrong stream break this);
//   fit:      the group's own A X = Y B fit leaves residuals like the noise
//             that the angle differences show (a stream inverted, or its
//             quaternions read in another order, keeps the angles, since
//             q -> a q* b preserves them, but no U, V fits);
//   lengths:  the screw translations agree in scale (a stream in another
//             length unit).
// The noise levels are robust (medians), so a few outliers do not trip them.

#include <limits>
#include <vector>

#include "hybridreg/dk.hpp"
#include "hybridreg/se3.hpp"

namespace hybridreg {

// Thresholds, set from 100 clean simulated data sets of 5-40 measurements
// per group with 0.02-0.5 deg / 0.1-2 mm or 0.5-1 % noise (docs/faults.md):
// there the fit ratio stayed <= 6, the angle mismatch <= 0.042 and the
// length ratio within 0.83-1.2, while one stream inverted or in another
// quaternion order gave fit ratios >= 18, and readings paired off by one an
// angle mismatch >= 0.2.
inline constexpr double kMaxFitNoiseRatio = 12.0;  // (fit / invariant noise)^2
inline constexpr double kMaxAngleMismatch = 0.15;  // median |dtheta| / median theta
inline constexpr double kMaxLengthRatio = 2.0;     // and its inverse
// A translating group's translations give its length ratio where its
// rotations are too small for screws, when one scaled rotation explains at
// least this share of the tracker-side spread (consistency.cpp).
inline constexpr double kMinExplained = 0.75;
// The angle test needs motions well above the noise: with 0.5 deg per axis on
// both streams the mismatch of clean data is 0.067 at 10 deg.
inline constexpr double kMinTestedMotionDeg = 10.0;
// An answer of the whole problem is a wrong minimum beyond this (fit /
// invariant noise)^2 on a consistent group: a 10x misfit. The paper's
// unweighted PN fits rotations a few times worse than the noise by design.
inline constexpr double kMaxAnswerNoiseRatio = 100.0;
inline constexpr double kMinScrewAngleDeg = 5.0;       // screw translation needs an axis
inline constexpr double kMaxPureTranslationDeg = 1.0;  // below: compare |t| instead
inline constexpr int kMaxConsistencyPairs = 3000;      // per group, about
inline constexpr int kConsistencyStrides = 3;  // pairs (i, i + k u), k = 1..3, u = 1, n / 10

struct GroupConsistency {
  Lock group = Lock::kNone;
  int size = 0;
  int pairs = 0;
  double motion_deg = 0.0;      // median relative rotation angle of the pairs
  double angle_mismatch = 0.0;  // median |theta_P - theta_Q| / motion_deg (NaN: too little motion)
  double invariant_noise_deg =
      0.0;  // per-axis rotation noise of P and Q from the angle differences
  // The same from the group's own fit (NaN when nothing solves, or the group
  // only translates: its rotations are fitted to its translations), and
  // (fit / invariant)^2; for a group that only translates, the squared
  // residuals of the best rotation between its translations over the best
  // orthogonal map's (above 1: they are mirrored; consistency.cpp).
  double fit_noise_deg = 0.0;
  double fit_noise_ratio = 0.0;
  double length_ratio = 1.0;  // median screw translation of P over Q's (NaN: too few)
  bool motions_agree = true;
  bool fit_agrees = true;
  bool lengths_agree = true;
  // The same fit test for an answer X, Y, Z of the whole problem (CheckAnswer;
  // NaN and true until then): the group's P U = V Q with U, V made from X, Y,
  // Z and the group's mean locked pose. An answer that fits the group within
  // kMaxFitNoiseRatio proves it consistent (fit_agrees: the group's own
  // least-squares fit may have been pulled off by outliers that a robust
  // answer ignores); consistent data that the answer misfits beyond
  // kMaxAnswerNoiseRatio mean a wrong minimum (the multistart can stop in one).
  double answer_noise_deg = std::numeric_limits<double>::quiet_NaN();
  double answer_noise_ratio = std::numeric_limits<double>::quiet_NaN();
  bool answer_agrees = true;
  bool ok() const { return motions_agree && fit_agrees && lengths_agree; }
};

// One entry per lock group of >= 3 measurements, in the order C, B, A.
// solved: D-K's sub-problems, whose A X = Y B solutions are the groups' fits
// (nullptr, or a group not among them: solved here; a group that cannot be
// solved is not fit-tested).
std::vector<GroupConsistency> CheckConsistency(const Poses& A, const Poses& B, const Poses& C,
                                               const std::vector<Lock>& fixed,
                                               const std::vector<DkSubproblem>* solved);

// Fills the answer_* fields of each group for the answer X, Y, Z.
void CheckAnswer(const Poses& A, const Poses& B, const Poses& C, const std::vector<Lock>& fixed,
                 const Pose& X, const Pose& Y, const Pose& Z,
                 std::vector<GroupConsistency>* groups);

// Lock labels that the data contradict. The readings of a lock group's
// locked stream are repeated readings of one pose, so they differ only by
// noise: a member whose reading lies farther from the group's chordal mean
// than kMislabelScatter times the group's median distance, and beyond the
// detection tolerances (groups.hpp), was not taken with that stream locked.
// Other labels are not judged: a measurement of group 'B' whose C happens to
// match the locked C (the parallel manipulator passing its home pose) is
// still correctly labelled.
inline constexpr double kMislabelScatter = 10.0;

struct Mislabel {
  int index = 0;
  Lock label = Lock::kNone;
  double rotation_deg = 0.0;  // its reading's distance from the group's mean
  double translation = 0.0;
};
std::vector<Mislabel> FindMislabels(const Poses& A, const Poses& B, const Poses& C,
                                    const std::vector<Lock>& fixed);

}  // namespace hybridreg
