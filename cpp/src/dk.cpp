// Reference:
//   "Registration of a hybrid robot using the Degradation-Kronecker method and
//   a purely nonlinear method", section 3. Locking one known transform
//   degrades A_i X = Y B_i Z C_i to an A X = Y B problem: C locked gives
//   eq. (4) A X_t = Y B with X_t = X C^-1 Z^-1, B locked gives eq. (5)
//   A X = Y_t C with Y_t = Y B Z; each is solved as in ax_yb.cpp (eq. (6),
//   Li et al. 2010; Shah 2013). Z follows as Z_1 = X_t^-1 X C^-1 or
//   Z_2 = B^-1 Y^-1 Y_t, whichever has the smaller residual.
//   This implementation also accepts A locked (B^-1 W = Z C with
//   W = Y^-1 A X) and pairs every two lock kinds present.
//
// The specification is python/hybridreg/reference.py (solve_dk).

#include "hybridreg/dk.hpp"
#include "hybridreg/config.hpp"
#include "hybridreg/interrupt.hpp"

#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "hybridreg/model.hpp"
#include "hybridreg/validate.hpp"

namespace hybridreg {
namespace {

// Lock kinds in the order the reference visits them.
constexpr Lock kGroupOrder[] = {Lock::kC, Lock::kB, Lock::kA};

char LockName(Lock lock) { return static_cast<char>(lock); }

Poses Select(const Poses& poses, const std::vector<int>& indices) {
  Poses out;
  out.reserve(indices.size());
  for (int i : indices) out.push_back(poses[i]);
  return out;
}

// The A X = Y B problem a lock group reduces to, as (P, Q) with P U = V Q:
//   'C' locked: A X_t = Y B,       X_t = X C0^-1 Z^-1  (eq. (4))
//   'B' locked: A X = Y_t C,       Y_t = Y B0 Z        (eq. (5))
//   'A' locked: B^-1 W = Z C,      W = Y^-1 A0 X
struct GroupData {
  Poses a, b, c;
  Poses b_inverse;  // filled for 'A' only

  GroupData(const Poses& A, const Poses& B, const Poses& C, const std::vector<int>& indices)
      : a(Select(A, indices)), b(Select(B, indices)), c(Select(C, indices)) {}

  std::pair<const Poses*, const Poses*> Problem(Lock kind) {
    if (kind == Lock::kC) return {&a, &b};
    if (kind == Lock::kB) return {&a, &c};
    b_inverse.clear();
    b_inverse.reserve(b.size());
    for (const Pose& pose : b) b_inverse.push_back(Invert(pose));
    return {&b_inverse, &c};
  }

  // The poses of the transform the group held constant.
  const Poses& Locked(Lock kind) const { return kind == Lock::kC ? c : kind == Lock::kB ? b : a; }
};

struct Candidate {
  const char* name;
  Pose X, Y, Z;
};

}  // namespace

// flatten: GCC -O2 leaves the chain's 3 x 3 products as calls otherwise.
HYBRIDREG_FLATTEN double HybridCost(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                                    const Pose& Y, const Pose& Z, double scale) {
  double rotation_sq = 0.0;
  double translation_sq = 0.0;
  const Rigid<double> x = ToRigid(X), y = ToRigid(Y), z = ToRigid(Z);
  for (std::size_t i = 0; i < A.size(); ++i) {
    CheckInterrupt();
    const SquaredParts parts = SquaredResidualParts(
        ChainMeasurement(ToRigid(A[i]), ToRigid(B[i]), ToRigid(C[i]), x, y, z));
    rotation_sq += parts.rotation;
    translation_sq += parts.translation;
  }
  return rotation_sq + translation_sq / (scale * scale);
}

DkResult SolveDk(const Poses& A, const Poses& B, const Poses& C, const std::vector<Lock>& fixed,
                 const DkOptions& options) {
  ValidateSameLength(A, B, C);
  if (options.validate_poses) {
    ValidatePoses("A", A);
    ValidatePoses("B", B);
    ValidatePoses("C", C);
  }
  const AxYbMethod method = options.ax_yb.method;
  if (method != AxYbMethod::kAuto && method != AxYbMethod::kLi && method != AxYbMethod::kShah) {
    throw std::invalid_argument("unknown AX=YB method (enum value " +
                                std::to_string(static_cast<int>(method)) + ")");
  }
  const TranslationMode translation = options.ax_yb.translation;
  if (translation != TranslationMode::kResolve && translation != TranslationMode::kPaper) {
    throw std::invalid_argument("unknown translation mode (enum value " +
                                std::to_string(static_cast<int>(translation)) + ")");
  }
  const std::size_t n = A.size();
  if (fixed.size() != n) {
    throw std::invalid_argument("fixed: expected " + std::to_string(n) +
                                " labels (one per measurement), got " +
                                std::to_string(fixed.size()));
  }

  for (std::size_t i = 0; i < n; ++i) {
    const Lock lock = fixed[i];
    if (!(lock == Lock::kNone || lock == Lock::kA || lock == Lock::kB || lock == Lock::kC)) {
      const int code = static_cast<unsigned char>(LockName(lock));
      const std::string got = code >= 0x20 && code < 0x7f
                                  ? std::string("'") + LockName(lock) + "'"
                                  : "character code " + std::to_string(code);
      throw std::invalid_argument("fixed[" + std::to_string(i) +
                                  "]: expected 'A', 'B', 'C' or ' ', got " + got);
    }
  }
  // Group the measurements by the transform they held constant.
  std::vector<int> groups[3];
  for (int g = 0; g < 3; ++g) groups[g] = Members(fixed, kGroupOrder[g]);
  std::string present;
  for (int g = 0; g < 3; ++g) {
    if (groups[g].empty()) continue;
    // Shah: an A X = Y B problem needs at least three poses to be unique.
    if (groups[g].size() < 3) {
      throw std::invalid_argument(std::string("group '") + LockName(kGroupOrder[g]) +
                                  "' (measurements " + FormatIndices(groups[g]) + ") has " +
                                  std::to_string(groups[g].size()) +
                                  " measurements; each lock group needs at least 3");
    }
    present += present.empty() ? "" : " and ";
    present += std::string("'") + LockName(kGroupOrder[g]) + "'";
  }
  const bool has_c = !groups[0].empty(), has_b = !groups[1].empty(), has_a = !groups[2].empty();
  if (static_cast<int>(has_c) + static_cast<int>(has_b) + static_cast<int>(has_a) < 2) {
    throw std::invalid_argument(
        "D-K needs lock groups of two different kinds ('C' and 'B', 'A' and 'C', or 'A' and "
        "'B'); got " +
        (present.empty() ? std::string("none") : present));
  }

  // Steps 1 and 2: eqs. (4) and (5), one A X = Y B problem per lock group.
  DkResult result;
  result.subproblems.reserve(3);
  AxYbResult sub[3];
  Pose mean[3];
  for (int g = 0; g < 3; ++g) {
    if (groups[g].empty()) continue;
    const Lock kind = kGroupOrder[g];
    GroupData data(A, B, C, groups[g]);
    const auto [p, q] = data.Problem(kind);
    try {
      sub[g] = SolveAxYb(*p, *q, options.ax_yb);
    } catch (const std::invalid_argument& error) {
      throw std::invalid_argument(std::string("group '") + LockName(kind) + "' (measurements " +
                                  FormatIndices(groups[g]) + "): " + error.what());
    }
    mean[g] = ChordalMean(data.Locked(kind));
    result.subproblems.push_back({kind, groups[g], sub[g]});
  }

  // Step 3 (section 3, after eq. (6)): each pair of groups gives the third
  // unknown two ways, Z_1 = X_t^-1 X C^-1 and Z_2 = B^-1 Y^-1 Y_t for the
  // paper's pairing; noise makes them differ, so all candidates compete on
  // the cost over every measurement. The locked pose is the group's chordal
  // mean, because with noise on B or C its readings scatter.
  std::vector<Candidate> candidates;
  candidates.reserve(6);
  if (has_c && has_b) {  // the paper's pairing
    const Pose& x_t = sub[0].X;
    const Pose& y = sub[0].Y;
    const Pose& x = sub[1].X;
    const Pose& y_t = sub[1].Y;
    candidates.push_back({"CB:Z1", x, y, Invert(x_t) * x * Invert(mean[0])});
    candidates.push_back({"CB:Z2", x, y, Invert(mean[1]) * Invert(y) * y_t});
  }
  if (has_a && has_c) {
    const Pose& w = sub[2].X;
    const Pose& z = sub[2].Y;
    const Pose& x_t = sub[0].X;
    const Pose& y = sub[0].Y;
    candidates.push_back({"AC:X1", x_t * z * mean[0], y, z});
    candidates.push_back({"AC:X2", Invert(mean[2]) * y * w, y, z});
  }
  if (has_a && has_b) {
    const Pose& w = sub[2].X;
    const Pose& z = sub[2].Y;
    const Pose& x = sub[1].X;
    const Pose& y_t = sub[1].Y;
    candidates.push_back({"AB:Y1", x, y_t * Invert(z) * Invert(mean[1]), z});
    candidates.push_back({"AB:Y2", x, mean[2] * x * Invert(w), z});
  }

  // The first of the (near-)minimal candidates wins; a NaN cost never does.
  std::size_t best = 0;
  double best_cost = 0.0;
  const double scale = LengthScale({&A, &B, &C});
  for (std::size_t k = 0; k < candidates.size(); ++k) {
    const double cost =
        HybridCost(A, B, C, candidates[k].X, candidates[k].Y, candidates[k].Z, scale);
    if (k == 0 || std::isnan(best_cost) || ClearlyBetter(cost, best_cost, A.size())) {
      best = k;
      best_cost = cost;
    }
  }
  result.X = candidates[best].X;
  result.Y = candidates[best].Y;
  result.Z = candidates[best].Z;
  result.choice = candidates[best].name;
  result.selection_cost = best_cost;
  return result;
}

}  // namespace hybridreg
