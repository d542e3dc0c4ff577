// The PN pipeline: checks, the D-K start (or the multistart), PN with its
// reweighting, the gauge rule, the analysis, the residuals and the message.

#include <chrono>
#include <random>
#include <stdexcept>

#include "hybridreg/pipeline.hpp"

namespace hybridreg {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::string RuleName(GaugeRule rule) {
  switch (rule) {
    case GaugeRule::kKeep: return "keep";
    case GaugeRule::kMinimumNorm: return "min_norm";
    case GaugeRule::kPriorX: return "prior_t_X";
    case GaugeRule::kPriorZ: return "prior_t_Z";
  }
  return "";
}

// The gauge rule, the analysis and the residuals at PN's answer.
void Finish(const Problem& problem, const PnPipelineOptions& options, PnOutcome* outcome) {
  const auto start = Clock::now();
  const PnRegistration& reg = outcome->registration;
  AnalysisOptions analysis;
  analysis.w_rot = reg.w_rot;
  analysis.w_trans = reg.w_trans;
  analysis.loss = options.registration.solve.loss;
  // PnRegistration::loss_scale is already in weighted units.
  analysis.loss_scale = analysis.loss == PnLoss::kNone ? 1.0 : reg.loss_scale;
  analysis.rule = options.gauge_rule;
  analysis.prior = options.gauge_prior;
  outcome->message = reg.message;
  outcome->objective = reg.objective;
  outcome->gauge = FixToolGauge(problem.A, problem.B, problem.C, reg.X, reg.Y, reg.Z, analysis);
  const GaugeFix& fix = outcome->gauge;
  outcome->X = fix.applied ? fix.X : reg.X;
  outcome->Y = fix.applied ? fix.Y : reg.Y;
  outcome->Z = fix.applied ? fix.Z : reg.Z;
  if (fix.applied) {
    outcome->objective = fix.objective;
    outcome->message += "; tool gauge fixed by rule " + RuleName(options.gauge_rule) +
                        ": X Trans(s), Z Trans(R_C0 s) with s = [" + FormatG(fix.shift(0), 4) +
                        " " + FormatG(fix.shift(1), 4) + " " + FormatG(fix.shift(2), 4) +
                        "] (tool frame)";
  }
  outcome->analysis =
      AnalyzeAt(problem.A, problem.B, problem.C, outcome->X, outcome->Y, outcome->Z, analysis);
  outcome->analysis_time_s = SecondsSince(start);
  const std::string& warning = outcome->analysis.observability.gauge_warning;
  if (!warning.empty()) {
    outcome->message += "; " + warning;
    outcome->warnings.push_back({WarningKind::kGauge, "PN: " + warning});
  }
  outcome->residuals =
      ComputeResiduals(problem.A, problem.B, problem.C, outcome->X, outcome->Y, outcome->Z);
}

}  // namespace

PnOutcome RunPn(const Problem& problem, const PnPipelineOptions& options, const Pose& X0,
                const Pose& Y0, const Pose& Z0) {
  if (problem.A.size() < 3) {
    throw std::invalid_argument("PN needs at least 3 measurements, got " +
                                std::to_string(problem.A.size()));
  }
  PnOutcome outcome;
  outcome.fixed = problem.fixed;
  outcome.init = options.init;
  Pose x0 = X0, y0 = Y0, z0 = Z0;
  if (options.init == PnInit::kDk) {
    const auto start = Clock::now();
    try {
      outcome.dk = RunDk(problem, DkOptions{});
      outcome.has_dk = true;
      x0 = outcome.dk.result.X;
      y0 = outcome.dk.result.Y;
      z0 = outcome.dk.result.Z;
    } catch (const std::invalid_argument& error) {
      if (options.require_dk) {
        throw std::invalid_argument(std::string(error.what()) +
                                    " (solve_pn_batch starts from D-K; use solve_pn with "
                                    "init='multistart' for such problems)");
      }
      outcome.init = PnInit::kMultistart;
      outcome.init_reason = std::string("D-K not possible: ") + error.what();
    }
    outcome.init_time_s = SecondsSince(start);
  }
  const auto start = Clock::now();
  if (outcome.init == PnInit::kMultistart) {
    PnRegistrationOptions registration = options.registration;
    if (options.draw_seed) {
      std::random_device entropy;
      registration.multistart.seed =
          (static_cast<std::uint64_t>(entropy()) << 32) ^ static_cast<std::uint64_t>(entropy());
    }
    outcome.seed = registration.multistart.seed;
    outcome.registration = RegisterPnMultistart(problem.A, problem.B, problem.C, registration);
  } else {
    outcome.registration =
        RegisterPn(problem.A, problem.B, problem.C, x0, y0, z0, options.registration);
  }
  outcome.solve_time_s = SecondsSince(start);
  Finish(problem, options, &outcome);
  return outcome;
}

PnOutcome RunPn(const ArrayView& A, const ArrayView& B, const ArrayView& C,
                const std::vector<std::string>* labels, const PnPipelineOptions& options,
                const ArrayView* X0, const ArrayView* Y0, const ArrayView* Z0) {
  const auto start = Clock::now();
  Pose x0 = Pose::Identity(), y0 = Pose::Identity(), z0 = Pose::Identity();
  if (options.init == PnInit::kGiven) {
    if (X0 == nullptr || Y0 == nullptr || Z0 == nullptr) {
      throw std::invalid_argument("init: a given start needs X, Y and Z");
    }
    x0 = CheckPose("init X", *X0);
    y0 = CheckPose("init Y", *Y0);
    z0 = CheckPose("init Z", *Z0);
  }
  PnOutcome outcome = RunPn(CheckProblem(A, B, C, labels), options, x0, y0, z0);
  outcome.pipeline_time_s = SecondsSince(start);
  return outcome;
}

}  // namespace hybridreg
