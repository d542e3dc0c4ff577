#pragma once
// Lock groups: which transform each measurement held constant (detected from
// the data when the user does not say), and whether each group's motion can
// carry its A X = Y B sub-problem of the D-K method.

#include <string>
#include <vector>

#include "hybridreg/se3.hpp"

namespace hybridreg {

// Group detection: two readings agree when their relative rotation is below
// kDetectRotationDeg and their translations differ by less than
// kDetectTranslationFraction of the stream's RMS translation norm.
inline constexpr double kDetectRotationDeg = 2.0;
inline constexpr double kDetectTranslationFraction = 0.02;
inline constexpr int kMinGroupSize = 3;
// A group whose relative rotations all stay below this angle moves in pure
// translation (allowed: the rotation comes from the translations).
inline constexpr double kMinRotationDeg = 1.0;
// Relative rotations whose axes all lie within this angle of one line share
// one axis: the group cannot determine its AX=YB sub-problem.
inline constexpr double kMinAxisSpreadDeg = 1.0;
// Motion diversity, from the moving stream's relative rotations (to its first
// reading) and translations. A rotating group is weak (warned about) when its
// largest relative rotation is below kWeakRotationDeg, its two most distinct
// rotation axes are closer than kWeakAxisSpreadDeg, or the RMS rotation about
// the second principal axis of the rotation vectors is below
// kWeakSecondAxisFraction of that about the first (the axes of small
// rotations are noisy, so the axis spread alone can look wide for a one-axis
// motion). A purely translating group gets its rotation from its
// translations; with principal RMS extents e1 >= e2 >= e3 of them it is
// refused when e1 is below kDetectTranslationFraction of the stream's RMS
// translation norm (it does not move) or e2 < kMinPlaneFraction e1 (a line:
// the rotation about it is free), weak when e3 < kWeakPlaneFraction e1 (D-K's
// linear solve needs the translations spread in three dimensions). None of
// them fires on hybridreg.simulate's data (400 seeds checked).
inline constexpr double kWeakRotationDeg = 5.0;
inline constexpr double kWeakAxisSpreadDeg = 5.0;
inline constexpr double kWeakSecondAxisFraction = 0.05;
inline constexpr double kMinPlaneFraction = 0.02;
inline constexpr double kWeakPlaneFraction = 0.1;
// Most rotation axes compared pairwise when measuring a group's axis spread
// (an evenly spaced subset stands for a larger group: a lower bound).
inline constexpr int kMaxAxisPairs = 400;

// Labels by the transform held constant (Lock::kNone when none): for each of
// C, B, A the largest set of at least kMinGroupSize readings that agree
// within the tolerances is a group; larger groups are labelled first and a
// measurement keeps its first label.
std::vector<Lock> DetectGroups(const Poses& A, const Poses& B, const Poses& C);

// How much the moving stream of a lock group moves (B for a 'C' group, C for
// 'B' and 'A' groups), rotations relative to its first reading.
struct GroupMotion {
  Lock kind = Lock::kNone;
  std::vector<int> indices;
  double max_rotation_deg = 0.0;    // largest relative rotation
  double axis_spread_deg = 0.0;     // angle between the two most distinct axes
  double translation_spread = 0.0;  // RMS distance of the translations from their mean
  // RMS rotation (degrees) about the principal axes of the relative rotation
  // vectors, and RMS extent of the translations along theirs, descending.
  Eigen::Vector3d rotation_extent_deg = Eigen::Vector3d::Zero();
  Eigen::Vector3d translation_extent = Eigen::Vector3d::Zero();
  std::vector<std::string> notes;  // why the motion is weak (empty: ok)
  bool pure_translation() const { return max_rotation_deg < kMinRotationDeg; }
};

GroupMotion MeasureGroupMotion(Lock kind, const std::vector<int>& indices, const Poses& B,
                               const Poses& C);

// The motion of every lock group, in the order C, B, A, after checking that
// they can carry a D-K solve: throws std::invalid_argument for a group that
// cannot determine its sub-problem (or too few groups); appends one message
// per weak group to weak.
std::vector<GroupMotion> CheckGroupsForDk(const std::vector<Lock>& fixed, const Poses& B,
                                          const Poses& C, std::vector<std::string>* weak);

}  // namespace hybridreg
