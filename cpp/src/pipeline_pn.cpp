// The PN pipeline: checks, the D-K start (or the multistart), PN with its
// reweighting, the gauge rule, the analysis, the residuals and the message.

#include <chrono>
#include <random>
#include <stdexcept>
#include <string>

#include "hybridreg/memory.hpp"
#include "hybridreg/pipeline.hpp"

namespace hybridreg {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// An answer the checks of a given pose would refuse.
bool Diverged(const Pose& pose) {
  return !pose.allFinite() ||
         !(pose.topRightCorner<3, 1>().cwiseAbs().maxCoeff() <= kMaxTranslation);
}

// PN's record of an ML estimate: the answer, the counters and the message of
// SolveMl, and the variance components at the answer, which set the weights
// of the observability analysis (the same as weighting "auto" would).
PnRegistration MlRegistration(const Problem& problem, const Pose& X0, const Pose& Y0,
                              const Pose& Z0, const MlResult& ml) {
  const Poses& A = problem.A;
  const Poses& B = problem.B;
  const Poses& C = problem.C;
  PnRegistration reg;
  reg.X = ml.X;
  reg.Y = ml.Y;
  reg.Z = ml.Z;
  reg.initial_cost = ComputeResiduals(A, B, C, X0, Y0, Z0).cost;
  reg.cost = ComputeResiduals(A, B, C, ml.X, ml.Y, ml.Z).cost;
  reg.objective = ml.objective;
  reg.iterations = ml.iterations;
  reg.solves = ml.solves;
  reg.converged = ml.converged;
  reg.message = ml.message;
  reg.outliers = ml.outliers;
  reg.standardized = ml.test_statistic.cwiseMax(0.0).cwiseSqrt();
  const double length = LengthScale({&A, &B, &C});
  reg.sigmas = EstimateResidualSigmas(A, B, C, ml.X, ml.Y, ml.Z, 1.0, 1.0 / length,
                                      /*robust=*/!ml.outliers.empty());
  reg.w_rot = 1.0 / reg.sigmas.sigma_rot;
  reg.w_trans = 1.0 / reg.sigmas.sigma_trans;
  return reg;
}

// Error bars from the ML covariance (group poses marginalised) where the
// analysis finds every direction determined; otherwise the analysis' own,
// which handles the undetermined ones.
void UseMlCovariance(const MlResult& ml, Analysis* analysis) {
  if (analysis->rank_deficiency != 0) return;
  analysis->covariance = ml.covariance;
  analysis->standard_deviation = ml.covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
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
  analysis.locks = problem.fixed;
  outcome->message = reg.message;
  outcome->objective = reg.objective;
  outcome->gauge = FixToolGauge(problem.A, problem.B, problem.C, reg.X, reg.Y, reg.Z, analysis);
  const GaugeFix& fix = outcome->gauge;
  outcome->X = fix.applied ? fix.X : reg.X;
  outcome->Y = fix.applied ? fix.Y : reg.Y;
  outcome->Z = fix.applied ? fix.Z : reg.Z;
  if (fix.applied) {
    outcome->objective = fix.objective;
    outcome->message += std::string("; tool gauge fixed by rule ") + Name(options.gauge_rule) +
                        ": X Trans(s), Z Trans(R_C0 s) with s = [" + FormatG(fix.shift(0), 4) +
                        " " + FormatG(fix.shift(1), 4) + " " + FormatG(fix.shift(2), 4) +
                        "] (tool frame, " + std::string(kInputLengthUnit) + ")";
  }
  outcome->analysis =
      AnalyzeAt(problem.A, problem.B, problem.C, outcome->X, outcome->Y, outcome->Z, analysis);
  if (outcome->has_ml) UseMlCovariance(outcome->ml, &outcome->analysis.analysis);
  outcome->analysis_time_s = SecondsSince(start);
  const std::string& warning = outcome->analysis.observability.gauge_warning;
  if (!warning.empty()) {
    outcome->message += "; " + warning;
    outcome->warnings.push_back({WarningKind::kGauge, "PN: " + warning});
  }
  outcome->residuals =
      ComputeResiduals(problem.A, problem.B, problem.C, outcome->X, outcome->Y, outcome->Z);
  CheckAnswer(problem.A, problem.B, problem.C, problem.fixed, outcome->X, outcome->Y, outcome->Z,
              &outcome->consistency);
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
  if (outcome.has_dk) {
    outcome.consistency = outcome.dk.consistency;
    outcome.mislabels = outcome.dk.mislabels;
  } else {
    outcome.consistency = CheckConsistency(problem.A, problem.B, problem.C, problem.fixed, nullptr);
    if (problem.labels_given) {
      outcome.mislabels = FindMislabels(problem.A, problem.B, problem.C, problem.fixed);
    }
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
  } else if (!options.ml) {
    outcome.registration =
        RegisterPn(problem.A, problem.B, problem.C, x0, y0, z0, options.registration);
  }
  if (options.ml) {
    if (outcome.init == PnInit::kMultistart) {
      x0 = outcome.registration.X;
      y0 = outcome.registration.Y;
      z0 = outcome.registration.Z;
    }
    outcome.ml =
        SolveMl(problem.A, problem.B, problem.C, problem.fixed, x0, y0, z0, options.ml_options);
    // Else the analysis refuses the answer as if the caller had passed it ("X[0]: entries
    // must be finite", "X[0]: translation ... exceeds 1e+100").
    if (Diverged(outcome.ml.X) || Diverged(outcome.ml.Y) || Diverged(outcome.ml.Z)) {
      throw std::invalid_argument("PN (ML): the estimate diverged (not finite, or beyond " +
                                  FormatG(kMaxTranslation) + ") on these " +
                                  std::to_string(problem.A.size()) +
                                  " measurements; weighting=\"auto\" does not estimate the noise");
    }
    outcome.has_ml = true;
    PnRegistration ml = MlRegistration(problem, x0, y0, z0, outcome.ml);
    // The multistart's record stays with the answer it started.
    ml.starts = outcome.registration.starts;
    ml.agreeing = outcome.registration.agreeing;
    ml.multistart_iterations = outcome.registration.multistart_iterations;
    ml.translation_range = outcome.registration.translation_range;
    ml.start_objectives = outcome.registration.start_objectives;
    outcome.registration = std::move(ml);
  }
  outcome.solve_time_s = SecondsSince(start);
  Finish(problem, options, &outcome);
  return outcome;
}

PnOutcome RunPn(const ArrayView& A, const ArrayView& B, const ArrayView& C,
                const std::vector<std::string>* labels, const PnPipelineOptions& options,
                const ArrayView* X0, const ArrayView* Y0, const ArrayView* Z0) {
  const auto start = Clock::now();
  CheckMemoryFits(options.ml ? "PN (ML)" : "PN", A,
                  options.ml ? kMlBytesPerMeasurement : kPnBytesPerMeasurement);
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
