#pragma once
// One pipeline per public solve: what hybridreg.solve_ax_yb, solve_dk,
// solve_pn and analyze_solution do, each in one call. A pipeline checks the
// raw arrays, parses or detects the lock groups, checks their motion, solves,
// fixes the gauge, analyses the solution, computes the residuals and writes
// every message; warnings come back in the result for the caller to emit.

#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "hybridreg/ax_yb.hpp"
#include "hybridreg/consistency.hpp"
#include "hybridreg/dk.hpp"
#include "hybridreg/enum_names.hpp"
#include "hybridreg/groups.hpp"
#include "hybridreg/ml.hpp"
#include "hybridreg/pn.hpp"
#include "hybridreg/residuals.hpp"
#include "hybridreg/uncertainty.hpp"
#include "hybridreg/validate.hpp"

namespace hybridreg {

// HybridregWarning: an answer the user must judge; GaugeWarning: parameters
// the data leave undetermined, fixed by a rule.
enum class WarningKind { kHybridreg, kGauge };
constexpr EnumNames<WarningKind, 2> Names(WarningKind) {
  return {{{WarningKind::kHybridreg, "hybridreg"}, {WarningKind::kGauge, "gauge"}}};
}
struct Warning {
  WarningKind kind = WarningKind::kHybridreg;
  std::string message;
};

// A refusal that comes after warnings were already given (e.g. a weak lock
// group, then a sub-problem no method solves reliably): the caller emits the
// warnings, then reports the error.
class RefusalAfterWarnings : public std::invalid_argument {
 public:
  RefusalAfterWarnings(const std::string& what, std::vector<Warning> warnings)
      : std::invalid_argument(what), warnings_(std::move(warnings)) {}
  const std::vector<Warning>& warnings() const { return warnings_; }

 private:
  std::vector<Warning> warnings_;
};

// Checked measurements and their lock labels.
struct Problem {
  Poses A, B, C;
  std::vector<Lock> fixed;
  bool labels_given = false;  // else detected
};
// labels == nullptr: the groups are detected.
Problem CheckProblem(const ArrayView& A, const ArrayView& B, const ArrayView& C,
                     const std::vector<std::string>* labels);

struct AxYbReport {
  AxYbResult solution;
  std::string message;  // how the sub-problem was solved, in one sentence
};

struct AxYbOutcome {
  AxYbReport report;
  std::vector<Warning> warnings;
  double solve_time_s = 0.0;
};
AxYbOutcome RunAxYb(const ArrayView& A, const ArrayView& B, const AxYbOptions& options);

struct DkOutcome {
  DkResult result;
  std::vector<Lock> fixed;
  std::vector<GroupMotion> motions;           // C, B, A order
  std::vector<AxYbReport> groups;             // as result.subproblems
  std::vector<GroupConsistency> consistency;  // of the data, with the groups' fits
  std::vector<Mislabel> mislabels;            // given labels the data contradict
  Residuals residuals;
  std::string message;
  std::vector<Warning> warnings;
  double solve_time_s = 0.0;  // the whole pipeline
};
DkOutcome RunDk(const ArrayView& A, const ArrayView& B, const ArrayView& C,
                const std::vector<std::string>* labels, const DkOptions& options);
// The same on checked measurements.
DkOutcome RunDk(const Problem& problem, const DkOptions& options);

// The analysis of a solution in words.
struct ObservabilityReport {
  std::vector<std::string> descriptions;  // one per Analysis::unobservable
  std::vector<std::string> weak;          // one per weak direction
  bool tool_gauge = false;                // the tool gauge is present
  std::string message;
  std::string gauge_warning;  // empty when every direction is determined
};

struct AnalysisOutcome {
  Analysis analysis;
  ObservabilityReport observability;
  double w_rot = 1.0;
  double w_trans = 1.0;
};

// analyze_solution: the analysis at X, Y, Z, with options.automatic_weights
// (see AnalysisOptions) or the weights given; labels (one per measurement,
// may be null) are the lock labels for the gauge test (options.locks).
AnalysisOutcome RunAnalysis(const ArrayView& A, const ArrayView& B, const ArrayView& C,
                            const std::vector<std::string>* labels, const ArrayView& X,
                            const ArrayView& Y, const ArrayView& Z, const AnalysisOptions& options);

enum class PnInit { kDk, kMultistart, kGiven };
constexpr EnumNames<PnInit, 3> Names(PnInit) {
  return {{{PnInit::kDk, "dk"}, {PnInit::kMultistart, "multistart"}, {PnInit::kGiven, "given"}}};
}

struct PnPipelineOptions {
  PnRegistrationOptions registration;
  PnInit init = PnInit::kDk;
  // kDk only: refuse (instead of falling back to the multistart) when D-K
  // cannot start, as the batch does.
  bool require_dk = false;
  GaugeRule gauge_rule = GaugeRule::kMinimumNorm;
  Eigen::Vector3d gauge_prior = Eigen::Vector3d::Zero();
  // Draw the multistart's seed from std::random_device (reported in
  // PnOutcome::seed for reruns) instead of registration.multistart.seed.
  bool draw_seed = false;
  // weighting "ml": the lock-structure maximum-likelihood estimator (ml.hpp)
  // replaces PN's reweighted least squares from the same start (a multistart
  // runs first, with registration's weighting, to find it). Its covariance
  // replaces the analysis' one when every direction is determined.
  bool ml = false;
  MlOptions ml_options;
};

struct PnOutcome {
  PnRegistration registration;
  std::vector<Lock> fixed;
  PnInit init = PnInit::kDk;  // the start used
  std::string init_reason;    // why D-K could not start (empty otherwise)
  bool has_dk = false;
  DkOutcome dk;            // the D-K start, when init is kDk
  std::uint64_t seed = 0;  // the multistart's seed, when it ran
  bool has_ml = false;
  MlResult ml;                                // the ML estimate, when options.ml
  std::vector<GroupConsistency> consistency;  // of the data (the D-K start's, when it ran)
  std::vector<Mislabel> mislabels;            // given labels the data contradict
  GaugeFix gauge;
  AnalysisOutcome analysis;
  Pose X = Pose::Identity();  // the answer, after the gauge rule
  Pose Y = Pose::Identity();
  Pose Z = Pose::Identity();
  double objective = 0.0;  // the minimised objective at the answer
  Residuals residuals;
  std::string message;
  std::vector<Warning> warnings;
  double init_time_s = 0.0;      // the D-K start
  double solve_time_s = 0.0;     // PN with its reweighting
  double analysis_time_s = 0.0;  // the gauge rule and the analysis
  double pipeline_time_s = 0.0;  // everything, checks included
};
// start: the given start for PnInit::kGiven (ignored otherwise).
PnOutcome RunPn(const ArrayView& A, const ArrayView& B, const ArrayView& C,
                const std::vector<std::string>* labels, const PnPipelineOptions& options,
                const ArrayView* X0 = nullptr, const ArrayView* Y0 = nullptr,
                const ArrayView* Z0 = nullptr);
PnOutcome RunPn(const Problem& problem, const PnPipelineOptions& options, const Pose& X0,
                const Pose& Y0, const Pose& Z0);

}  // namespace hybridreg

namespace hybridreg {

// The words of an Analysis (tool gauge fixed by rule, prior for kPriorX/Z).
ObservabilityReport DescribeObservability(const Analysis& analysis, GaugeRule rule,
                                          const Eigen::Vector3d& prior);

// The analysis step that solve_pn ends with and analyze_solution runs:
// AnalyzeSolution with these options, and its words.
AnalysisOutcome AnalyzeAt(const Poses& A, const Poses& B, const Poses& C, const Pose& X,
                          const Pose& Y, const Pose& Z, const AnalysisOptions& options);

}  // namespace hybridreg
