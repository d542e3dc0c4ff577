#include "hybridreg/groups.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <optional>
#include <stdexcept>

#include "hybridreg/ax_yb.hpp"
#include "hybridreg/interrupt.hpp"
#include "hybridreg/model.hpp"
#include "hybridreg/validate.hpp"

namespace hybridreg {
namespace {

constexpr Lock kKinds[] = {Lock::kC, Lock::kB, Lock::kA};
constexpr double kDegPerRad = 180.0 / M_PI;

// r0^T r, summed in one fixed order for every entry: for r == r0 it is then
// exactly symmetric and its angle exactly 0.
Eigen::Matrix3d Relative(const Eigen::Matrix3d& r0, const Eigen::Matrix3d& r) {
  Eigen::Matrix3d rel;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j)
      rel(i, j) = r0(0, i) * r(0, j) + r0(1, i) * r(1, j) + r0(2, i) * r(2, j);
  }
  return rel;
}

double AngleDeg(const Eigen::Matrix3d& rel) { return kDegPerRad * GeodesicAngle(rel); }

double StreamLength(const Poses& poses) {
  double sum = 0.0;
  for (const Pose& pose : poses) sum += pose.topRightCorner<3, 1>().squaredNorm();
  const double length = std::sqrt(sum / static_cast<double>(poses.size()));
  return length > 0.0 ? length : 1.0;
}

// Grid cell of a reading: its translation in cells of side `tolerance` and its
// geodesic angles from two reference rotations (R0 and R0 turned 90 deg about
// x, so that the two angles vary along different directions) in cells of
// kDetectRotationDeg. Two readings within the tolerances of each other lie in
// neighbouring cells (the angles by the triangle inequality:
// |d(Q, Ri) - d(Q, Rj)| <= d(Ri, Rj)).
using Cell = std::array<std::int64_t, 5>;

Cell CellOf(const Pose& pose, double tolerance, const Eigen::Matrix3d& r0) {
  static const Eigen::Matrix3d kQuarterTurnX =
      (Eigen::Matrix3d() << 1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0).finished();
  const Eigen::Matrix3d rotation = pose.topLeftCorner<3, 3>();
  Cell cell;
  for (int k = 0; k < 3; ++k)
    cell[k] = static_cast<std::int64_t>(std::floor(pose(k, 3) / tolerance));
  const Eigen::Matrix3d references[2] = {r0, r0 * kQuarterTurnX};
  for (int k = 0; k < 2; ++k) {
    cell[3 + k] = static_cast<std::int64_t>(
        std::floor(AngleDeg(Relative(references[k], rotation)) / kDetectRotationDeg));
  }
  return cell;
}

// The readings sorted by grid cell, to find those near one of them: the 3
// cells along the last angle are one run, so the 243 neighbouring cells take
// 81 binary searches. |t| / tolerance <= 50 sqrt(n): the cell indices cannot
// overflow.
class CellIndex {
 public:
  CellIndex(const Poses& poses, double tolerance) : cells_(poses.size()), order_(poses.size()) {
    for (size_t i = 0; i < poses.size(); ++i) {
      cells_[i] = CellOf(poses[i], tolerance, poses[0].topLeftCorner<3, 3>());
      order_[i] = static_cast<int>(i);
    }
    std::stable_sort(order_.begin(), order_.end(),
                     [&](int a, int b) { return cells_[a] < cells_[b]; });
    sorted_.reserve(poses.size());
    for (int i : order_) sorted_.push_back(cells_[i]);
  }

  // Calls visit(j) for every reading j in the cells around reading i's.
  template <class Visit>
  void ForNeighbours(int i, const Visit& visit) const {
    for (int d = 0; d < 81; ++d) {
      Cell low = cells_[i];
      for (int k = 0, rest = d; k < 4; ++k, rest /= 3) low[k] += rest % 3 - 1;
      Cell high = low;
      low[4] -= 1;
      high[4] += 1;
      const auto first = std::lower_bound(sorted_.begin(), sorted_.end(), low);
      const auto last = std::upper_bound(first, sorted_.end(), high);
      for (auto k = first; k != last; ++k) visit(order_[k - sorted_.begin()]);
    }
  }

 private:
  std::vector<Cell> cells_, sorted_;
  std::vector<int> order_;
};

// Below this many readings every pair is tested: cheaper than the grid's 81
// binary searches per reading (they made D-K at n = 20 2.5x slower).
constexpr int kGridMinReadings = 256;

// Largest set of readings that agree with one of them: for each reading not
// yet in a set (in index order), the readings within the tolerances of it.
// From kGridMinReadings on, the candidates come from the CellIndex, so that a
// lock group is not rescanned for every moving reading that is near it in one
// coordinate (that made detection quadratic at large n).
std::vector<int> LargestCluster(const Poses& poses) {
  const double tolerance = kDetectTranslationFraction * StreamLength(poses);
  const int n = static_cast<int>(poses.size());
  std::optional<CellIndex> index;
  if (n >= kGridMinReadings) index.emplace(poses, tolerance);
  std::vector<bool> visited(n, false);
  std::vector<int> best, members;
  for (int i = 0; i < n; ++i) {
    CheckInterrupt();
    if (visited[i]) continue;
    members.clear();
    const auto collect = [&](int j) {
      if ((poses[j].topRightCorner<3, 1>() - poses[i].topRightCorner<3, 1>()).norm() < tolerance &&
          AngleDeg(Relative(poses[i].topLeftCorner<3, 3>(), poses[j].topLeftCorner<3, 3>())) <
              kDetectRotationDeg)
        members.push_back(j);
    };
    if (index) {
      index->ForNeighbours(i, collect);
    } else {
      for (int j = 0; j < n; ++j) collect(j);
    }
    std::sort(members.begin(), members.end());
    for (int j : members) visited[j] = true;
    if (members.size() > best.size()) best = members;
  }
  return best;
}

// RMS extents of m points along their principal axes, descending, from the
// sum of their outer products p p^T: the singular values of the m x 3 matrix
// of the points over sqrt(m), by the 3 x 3 eigenproblem in closed form (two
// m x 3 JacobiSVDs per group, which allocate, cost ~3 us of D-K at n = 20).
Eigen::Vector3d PrincipalExtents(const Eigen::Matrix3d& outer_sum, std::size_t m) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
  eigen.computeDirect(outer_sum, Eigen::EigenvaluesOnly);
  return (eigen.eigenvalues().reverse().cwiseMax(0.0) / static_cast<double>(m)).cwiseSqrt();
}

}  // namespace

std::vector<Lock> DetectGroups(const Poses& A, const Poses& B, const Poses& C) {
  struct Cluster {
    Lock kind;
    std::vector<int> members;
  };
  std::vector<Cluster> clusters = {
      {Lock::kC, LargestCluster(C)}, {Lock::kB, LargestCluster(B)}, {Lock::kA, LargestCluster(A)}};
  std::stable_sort(clusters.begin(), clusters.end(), [](const Cluster& a, const Cluster& b) {
    return a.members.size() > b.members.size();
  });
  std::vector<Lock> labels(A.size(), Lock::kNone);
  for (const Cluster& cluster : clusters) {
    std::vector<int> free;
    for (int i : cluster.members) {
      if (labels[i] == Lock::kNone) free.push_back(i);
    }
    if (static_cast<int>(free.size()) < kMinGroupSize) continue;
    for (int i : free) labels[i] = cluster.kind;
  }
  return labels;
}

GroupMotion MeasureGroupMotion(Lock kind, const std::vector<int>& indices, const Poses& B,
                               const Poses& C) {
  const Poses& stream = kind == Lock::kC ? B : C;
  const std::size_t m = indices.size();
  GroupMotion motion;
  motion.kind = kind;
  motion.indices = indices;
  const Eigen::Matrix3d r0 = stream[indices[0]].topLeftCorner<3, 3>();
  std::vector<Eigen::Vector3d> axes;
  axes.reserve(m);
  Eigen::Matrix3d rotvec_outer = Eigen::Matrix3d::Zero();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < m; ++k) {
    CheckInterrupt();
    const Pose& pose = stream[indices[k]];
    const Eigen::Matrix3d rel = Relative(r0, pose.topLeftCorner<3, 3>());
    Eigen::Vector3d axis;
    const double angle = kDegPerRad * AngleAxisOf(rel, &axis);
    motion.max_rotation_deg = std::max(motion.max_rotation_deg, angle);
    if (angle >= kMinRotationDeg) axes.push_back(axis);
    const Eigen::Vector3d rotvec = angle * axis;
    rotvec_outer.noalias() += rotvec * rotvec.transpose();
    mean += pose.topRightCorner<3, 1>();
  }
  mean /= static_cast<double>(m);
  // Centred first: the outer products of the raw translations would cancel.
  Eigen::Matrix3d centred_outer = Eigen::Matrix3d::Zero();
  for (int i : indices) {
    const Eigen::Vector3d centred = stream[i].topRightCorner<3, 1>() - mean;
    centred_outer.noalias() += centred * centred.transpose();
  }
  if (axes.size() >= 2) {
    // Pairwise angles are O(m^2): an evenly spaced subset, as numpy's
    // linspace(0, m - 1, count).astype(int) picks it.
    const std::size_t count = std::min<std::size_t>(axes.size(), kMaxAxisPairs);
    const double step = static_cast<double>(axes.size() - 1) / static_cast<double>(count - 1);
    std::vector<Eigen::Vector3d> subset(count);
    for (std::size_t k = 0; k < count; ++k) {
      subset[k] = axes[k + 1 == count ? axes.size() - 1
                                      : static_cast<std::size_t>(static_cast<double>(k) * step)];
    }
    double min_cos = 1.0;
    for (std::size_t a = 0; a < count; ++a) {
      for (std::size_t b = a + 1; b < count; ++b) {
        min_cos = std::min(min_cos, std::abs(subset[a].dot(subset[b])));
      }
    }
    motion.axis_spread_deg = kDegPerRad * std::acos(std::clamp(min_cos, 0.0, 1.0));
  }
  motion.rotation_extent_deg = PrincipalExtents(rotvec_outer, m);
  motion.translation_spread = std::sqrt(centred_outer.trace() / static_cast<double>(m));
  motion.translation_extent = PrincipalExtents(centred_outer, m);

  const Eigen::Vector3d& rot = motion.rotation_extent_deg;
  const Eigen::Vector3d& ext = motion.translation_extent;
  if (!motion.pure_translation()) {
    if (motion.max_rotation_deg < kWeakRotationDeg) {
      motion.notes.push_back("largest relative rotation " + FormatG(motion.max_rotation_deg, 3) +
                             " deg < " + FormatG(kWeakRotationDeg) + " deg");
    }
    if (motion.axis_spread_deg < kWeakAxisSpreadDeg) {
      motion.notes.push_back("rotation axes within " + FormatG(motion.axis_spread_deg, 3) +
                             " deg of one line (< " + FormatG(kWeakAxisSpreadDeg) + " deg)");
    } else if (rot(1) < kWeakSecondAxisFraction * rot(0)) {
      motion.notes.push_back(
          "rotation mostly about one axis (RMS rotation about the principal "
          "axes " +
          FormatG(rot(0), 3) + ", " + FormatG(rot(1), 3) + ", " + FormatG(rot(2), 3) + " deg)");
    }
  } else if (ext(0) > 0.0 && ext(2) < kWeakPlaneFraction * ext(0)) {
    motion.notes.push_back("translations nearly in a plane or on a line (principal extents " +
                           FormatG(ext(0), 3) + ", " + FormatG(ext(1), 3) + ", " +
                           FormatG(ext(2), 3) + ")");
  }
  return motion;
}

std::vector<GroupMotion> CheckGroupsForDk(const std::vector<Lock>& fixed, const Poses& B,
                                          const Poses& C, std::vector<std::string>* weak) {
  std::vector<GroupMotion> motions;
  motions.reserve(std::size(kKinds));
  for (Lock kind : kKinds) {
    const std::vector<int> indices = Members(fixed, kind);
    if (indices.empty()) continue;
    // Built only for a message: FormatIndices allocates.
    const auto where = [&] {
      return std::string("group '") + static_cast<char>(kind) + "' (measurements " +
             FormatIndices(indices) + ")";
    };
    if (static_cast<int>(indices.size()) < kMinGroupSize) {
      throw std::invalid_argument(where() + " has " + std::to_string(indices.size()) +
                                  " measurements; each lock group needs at least " +
                                  std::to_string(kMinGroupSize));
    }
    GroupMotion motion = MeasureGroupMotion(kind, indices, B, C);
    // Rotations within kPureTranslationDeg (noise on a translating stream's
    // readings) leave the group to its translations (ax_yb.hpp), whatever
    // their axes.
    if (motion.max_rotation_deg >= kPureTranslationDeg &&
        motion.axis_spread_deg < kMinAxisSpreadDeg) {
      throw std::invalid_argument(where() +
                                  ": all relative rotations share one axis (axes within " +
                                  FormatG(motion.axis_spread_deg, 2) +
                                  " deg), so the group cannot determine its transforms; rotate "
                                  "about at least two different axes");
    }
    if (motion.pure_translation()) {
      const Poses& stream = kind == Lock::kC ? B : C;
      const std::string moving = kind == Lock::kC ? "B" : "C";
      const Eigen::Vector3d& e = motion.translation_extent;
      if (e(0) < kDetectTranslationFraction * StreamLength(stream)) {
        throw std::invalid_argument(
            where() + ": " + moving + " neither rotates (largest relative rotation " +
            FormatG(motion.max_rotation_deg, 2) + " deg) nor translates (RMS extent " +
            FormatG(e(0), 3) + "), so the group carries no information; move it");
      }
      if (e(1) < kMinPlaneFraction * e(0)) {
        throw std::invalid_argument(
            where() + ": " + moving + " only translates, and along one line (principal extents " +
            FormatG(e(0), 3) + ", " + FormatG(e(1), 3) + ", " + FormatG(e(2), 3) +
            "), so the rotation about that line is not determined; translate in at least two "
            "directions");
      }
    }
    if (!motion.notes.empty() && weak != nullptr) {
      std::string notes;
      for (const std::string& note : motion.notes) notes += (notes.empty() ? "" : "; ") + note;
      weak->push_back(where() + ": weak motion (" + notes +
                      "): the sub-problem is poorly determined and the D-K answer less "
                      "accurate; " +
                      (motion.pure_translation() ? "translate in more varied directions"
                                                 : "rotate further and about more varied axes"));
    }
    motions.push_back(std::move(motion));
  }
  if (motions.size() < 2) {
    const std::string got =
        motions.empty() ? "none" : std::string("'") + static_cast<char>(motions[0].kind) + "'";
    throw std::invalid_argument(
        "D-K needs lock groups of two different kinds ('C' and 'B', 'A' and 'C', or 'A' and "
        "'B'); got " +
        got);
  }
  bool all_translating = true;
  double largest = 0.0;
  for (const GroupMotion& motion : motions) {
    all_translating = all_translating && motion.pure_translation();
    largest = std::max(largest, motion.max_rotation_deg);
  }
  if (all_translating) {
    // Then every rotation of the chain is constant and only one combination
    // of the three translations is observable.
    throw std::invalid_argument(
        "every lock group moves in pure translation (largest relative rotation " +
        FormatG(largest, 2) +
        " deg): the translations of X, Y and Z are not determined; at least one group must "
        "rotate");
  }
  return motions;
}

}  // namespace hybridreg
