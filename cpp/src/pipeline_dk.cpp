// The AX=YB and D-K pipelines, and the checks every pipeline starts with.

#include <chrono>
#include <stdexcept>
#include <utility>

#include "hybridreg/memory.hpp"
#include "hybridreg/pipeline.hpp"

namespace hybridreg {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

AxYbReport Describe(const AxYbResult& solution, const std::string& where,
                    std::vector<Warning>* warnings) {
  const bool li = solution.method == AxYbMethod::kLi;
  const bool translations = solution.method == AxYbMethod::kTranslations;
  std::string text;
  text.reserve(256);
  text.append(where).append(": ");
  text.append(li             ? "Li's joint Kronecker method"
              : translations ? "rotations from the translations (both streams only translate)"
                             : "Shah's rotation-first method");
  text.append(" (Li singular values [");
  for (int k = 0; k < 6; ++k) {
    if (k) text += ' ';
    text.append(FormatG(solution.li_singular_values(k), 3));
  }
  text.append("], Shah gap ").append(FormatG(solution.shah_gap, 3)).append(")");
  const bool reliable = translations || (li ? solution.li_reliable : solution.shah_reliable);
  if (!reliable) text += "; WARNING: this method's reliability test failed";
  if (solution.rank_deficiency) {
    text += "; " + std::to_string(solution.rank_deficiency) +
            " translation direction(s) not determined by the data, minimum-norm choice";
  }
  if (solution.rank_deficiency) {
    warnings->push_back({WarningKind::kGauge, text});
  } else if (!reliable) {
    warnings->push_back({WarningKind::kHybridreg, text});
  }
  return {solution, std::move(text)};
}

}  // namespace

Problem CheckProblem(const ArrayView& A, const ArrayView& B, const ArrayView& C,
                     const std::vector<std::string>* labels) {
  Problem problem{CheckPoses("A", A), CheckPoses("B", B), CheckPoses("C", C), {}};
  ValidateSameLength(problem.A, problem.B, problem.C);
  problem.fixed = labels == nullptr ? DetectGroups(problem.A, problem.B, problem.C)
                                    : ParseLocks(*labels, problem.A.size());
  problem.labels_given = labels != nullptr;
  return problem;
}

AxYbOutcome RunAxYb(const ArrayView& A, const ArrayView& B, const AxYbOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const Poses a = CheckPoses("A", A);
  const Poses b = CheckPoses("B", B);
  AxYbOutcome outcome;  // SolveAxYb checks the sizes
  outcome.report = Describe(SolveAxYb(a, b, options), "AX=YB", &outcome.warnings);
  outcome.solve_time_s = SecondsSince(start);
  return outcome;
}

DkOutcome RunDk(const Problem& problem, const DkOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  DkOutcome outcome;
  outcome.fixed = problem.fixed;
  if (problem.labels_given) {
    outcome.mislabels = FindMislabels(problem.A, problem.B, problem.C, problem.fixed);
  }
  std::vector<std::string> weak;
  outcome.motions = CheckGroupsForDk(problem.fixed, problem.B, problem.C, &weak);
  for (std::string& message : weak) {
    outcome.warnings.push_back({WarningKind::kHybridreg, std::move(message)});
  }
  DkOptions checked = options;
  checked.validate_poses = false;  // CheckProblem did
  try {
    outcome.result = SolveDk(problem.A, problem.B, problem.C, problem.fixed, checked);
  } catch (const std::invalid_argument& error) {
    if (outcome.warnings.empty()) throw;
    throw RefusalAfterWarnings(error.what(), outcome.warnings);
  }
  outcome.message = "D-K candidate " + outcome.result.choice;
  outcome.groups.reserve(outcome.result.subproblems.size());
  for (const DkSubproblem& sub : outcome.result.subproblems) {
    const std::string where = std::string("group '") + static_cast<char>(sub.group) +
                              "' (measurements " + FormatIndices(sub.indices) + ")";
    outcome.groups.push_back(Describe(sub.solution, where, &outcome.warnings));
    outcome.message.append("; ").append(outcome.groups.back().message);
  }
  outcome.consistency =
      CheckConsistency(problem.A, problem.B, problem.C, problem.fixed, &outcome.result.subproblems);
  outcome.residuals = ComputeResiduals(problem.A, problem.B, problem.C, outcome.result.X,
                                       outcome.result.Y, outcome.result.Z);
  outcome.solve_time_s = SecondsSince(start);
  return outcome;
}

DkOutcome RunDk(const ArrayView& A, const ArrayView& B, const ArrayView& C,
                const std::vector<std::string>* labels, const DkOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  CheckMemoryFits("D-K", A, kDkBytesPerMeasurement);
  DkOutcome outcome = RunDk(CheckProblem(A, B, C, labels), options);
  outcome.solve_time_s = SecondsSince(start);
  return outcome;
}

}  // namespace hybridreg
