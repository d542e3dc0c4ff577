// The analysis pipeline (analyze_solution) and the words of an analysis.

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "hybridreg/pipeline.hpp"

namespace hybridreg {
namespace {

// A block of a direction is named in its description when it carries at
// least this share of the direction (column-scaled).
constexpr double kDescribeShare = 0.01;
constexpr const char* kBlockNames[] = {"rotation of X",    "translation of X", "rotation of Y",
                                       "translation of Y", "rotation of Z",    "translation of Z"};
constexpr const char* kBlockFrames[] = {"tool frame",    "marker frame",        "serial-base frame",
                                        "tracker frame", "parallel-base frame", "flange frame"};

std::string FormatVector(const Eigen::Vector3d& v) {
  return "(" + FormatG(v(0), 3) + ", " + FormatG(v(1), 3) + ", " + FormatG(v(2), 3) + ")";
}

// One tangent direction (column-scaled coordinates) in words.
std::string DescribeDirection(const TangentVector& direction, const TangentVector& column_scale) {
  std::array<double, 6> shares;
  for (int k = 0; k < 6; ++k) shares[k] = direction.segment<3>(3 * k).squaredNorm();
  const double total = std::max(std::accumulate(shares.begin(), shares.end(), 0.0), 1e-300);
  for (double& share : shares) share /= total;
  std::array<int, 6> order;
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return shares[a] > shares[b]; });
  const TangentVector natural = direction.cwiseQuotient(column_scale);
  std::string out;
  for (int k : order) {
    if (shares[k] < kDescribeShare) break;
    const Eigen::Vector3d block = natural.segment<3>(3 * k);
    char percent[16];
    std::snprintf(percent, sizeof(percent), "%.0f", 100.0 * shares[k]);
    out += (out.empty() ? "" : " with ") + std::string(kBlockNames[k]) +
           (k % 2 == 0 ? " about " : " along ") + FormatVector(block.normalized()) + " in the " +
           kBlockFrames[k] + " (" + percent + " %)";
  }
  return out;
}

std::string GaugeText(const std::string& kind, double spread) {
  const std::string s = FormatG(spread, 2);
  if (kind == "tool") {
    return "t_X and t_Z shift together: X -> X Trans(s), Z -> Z Trans(R_C0 s) fit every "
           "measurement equally well for any s, a common shift in the tool frame (every "
           "rotation of C is within " +
           s +
           " deg of one rotation R_C0: the parallel "
           "manipulator only translates, or it was locked in every measurement); R_C0 itself "
           "is taken as read: the data cannot show a fault in it (another quaternion order, a "
           "turned frame), which turns R_X with it";
  }
  if (kind == "base") {
    return "t_Y and t_Z shift together: Y -> Y Trans(s), Z -> Trans(-R_B0^T s) Z fit every "
           "measurement equally well for any s in the serial-base frame (every rotation of B "
           "is within " +
           s +
           " deg of one rotation R_B0: the serial robot only translates, or "
           "it was locked in every measurement)";
  }
  return "t_X and t_Y shift together: X -> Trans(s) X, Y -> Trans(R_A0 s) Y fit every "
         "measurement equally well for any s in the marker frame (every rotation of A is "
         "within " +
         s + " deg of one rotation R_A0: the marker never turns in the tracker)";
}

std::string RuleText(GaugeRule rule, const Eigen::Vector3d& prior) {
  switch (rule) {
    case GaugeRule::kKeep:
      return "no rule (gauge='keep'): the solver's values were kept; they are set by the "
             "start and the noise, not by the data";
    case GaugeRule::kMinimumNorm:
      return "the minimum-norm rule: the shift minimising |t_X|^2 + |t_Z|^2, i.e. "
             "R_X^T t_X + (R_Z R_C0)^T t_Z = 0";
    case GaugeRule::kPriorX:
      return "t_X set to the given prior " + FormatVector(prior) + " (marker frame)";
    case GaugeRule::kPriorZ:
      return "t_Z set to the given prior " + FormatVector(prior) + " (flange frame)";
  }
  return "";
}

std::string Join(const std::vector<std::string>& parts, const char* separator) {
  std::string out;
  for (const std::string& part : parts) out += (out.empty() ? "" : separator) + part;
  return out;
}

}  // namespace

ObservabilityReport DescribeObservability(const Analysis& analysis, GaugeRule rule,
                                          const Eigen::Vector3d& prior) {
  ObservabilityReport report;
  std::vector<std::string> warned;
  for (const UnobservableSubspace& sub : analysis.unobservable) {
    std::string text;
    if (sub.kind == "numerical") {
      std::vector<std::string> words;
      for (Eigen::Index j = 0; j < sub.directions.cols(); ++j) {
        words.push_back(DescribeDirection(sub.directions.col(j), analysis.column_scale) +
                        " (singular value " + FormatG(sub.singular_values(j), 2) + ")");
      }
      text = std::to_string(sub.directions.cols()) +
             " direction(s) with relative singular value below " + FormatG(kUnobservableTolerance) +
             ": " + Join(words, "; ");
    } else {
      text = GaugeText(sub.kind, sub.rotation_spread_deg);
      if (sub.fixed_by_rule) text += "; fixed by " + RuleText(rule, prior);
    }
    report.tool_gauge = report.tool_gauge || sub.kind == "tool";
    report.descriptions.push_back(text);
    warned.push_back(sub.fixed_by_rule ? text
                                       : text +
                                             "; these values are not determined by the data "
                                             "(their standard deviations are inf)");
  }
  for (Eigen::Index j = 0; j < analysis.weak_directions.cols(); ++j) {
    report.weak.push_back(
        DescribeDirection(analysis.weak_directions.col(j), analysis.column_scale) +
        " (singular value " + FormatG(analysis.weak_singular_values(j), 2) + ")");
  }
  const int rank = analysis.rank_deficiency;
  const std::string cond = FormatG(analysis.determined_condition_number, 3);
  if (rank) {
    report.message = std::to_string(rank) + " of 18 directions are not determined by the data: " +
                     Join(report.descriptions, "; ") + "; the rest has condition number " + cond;
  } else {
    report.message = "all 18 directions are determined (condition number " + cond + ")";
  }
  if (!report.weak.empty()) {
    report.message += "; " + std::to_string(report.weak.size()) +
                      " weak direction(s): " + Join(report.weak, "; ");
  }
  if (!warned.empty()) {
    report.gauge_warning =
        std::to_string(rank) + " parameter direction(s) undetermined: " + Join(warned, "; ");
  }
  return report;
}

AnalysisOutcome AnalyzeAt(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                          const Pose& Y, const Pose& Z, const AnalysisOptions& options) {
  AnalysisOutcome outcome;
  outcome.analysis = AnalyzeSolution(A, B, C, X, Y, Z, options);
  outcome.observability = DescribeObservability(outcome.analysis, options.rule, options.prior);
  outcome.w_rot = options.w_rot;
  outcome.w_trans = options.w_trans;
  return outcome;
}

AnalysisOutcome RunAnalysis(const ArrayView& A, const ArrayView& B, const ArrayView& C,
                            const std::vector<std::string>* labels, const ArrayView& X,
                            const ArrayView& Y, const ArrayView& Z,
                            const AnalysisOptions& options) {
  const Poses a = CheckPoses("A", A), b = CheckPoses("B", B), c = CheckPoses("C", C);
  ValidateSameLength(a, b, c);
  const Pose x = CheckPose("X", X), y = CheckPose("Y", Y), z = CheckPose("Z", Z);
  AnalysisOptions analysis = options;
  if (labels != nullptr) analysis.locks = ParseLocks(*labels, a.size());
  if (options.automatic_weights) {
    // Automatic weights start from the units' scale: rotation entries are
    // dimensionless, translations in the length unit of the data.
    analysis.w_rot = 1.0;
    analysis.w_trans = 1.0 / LengthScale({&a, &b, &c});
    // w = 1 / sigma, re-estimated until stable; the last weights are analysed below.
    Analysis result = AnalyzeSolution(a, b, c, x, y, z, analysis);
    for (int pass = 0; pass < options.max_reweightings; ++pass) {
      const double w_rot = 1.0 / result.sigma_rot;
      const double w_trans = 1.0 / result.sigma_trans;
      const double change = std::max(std::abs(w_rot - analysis.w_rot) / analysis.w_rot,
                                     std::abs(w_trans - analysis.w_trans) / analysis.w_trans);
      analysis.w_rot = w_rot;
      analysis.w_trans = w_trans;
      if (change <= options.weight_tolerance || pass + 1 == options.max_reweightings) break;
      result = AnalyzeSolution(a, b, c, x, y, z, analysis);
    }
  }
  return AnalyzeAt(a, b, c, x, y, z, analysis);
}

}  // namespace hybridreg
