// hybridreg._core: the private pybind11 module over the C++ core. The only
// file that includes pybind11. Every solve releases the GIL; every argument
// is named so that stubs and error messages read well. std::invalid_argument
// from the core becomes ValueError.

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdlib>
#include <stdexcept>
#include <string>

#include <glog/logging.h>

#include "hybridreg/ax_yb.hpp"
#include "hybridreg/batch.hpp"
#include "hybridreg/dk.hpp"
#include "hybridreg/pn.hpp"
#include "hybridreg/residuals.hpp"
#include "hybridreg/se3.hpp"
#include "hybridreg/uncertainty.hpp"
#include "hybridreg/validate.hpp"

namespace py = pybind11;

// cpp/bindings/ml.cpp
void register_ml(py::module_& m);

namespace {

using hybridreg::Lock;
using hybridreg::Poses;
using PoseArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

Poses ToPoses(const PoseArray& array, const char* name) {
  if (array.ndim() != 3 || array.shape(1) != 4 || array.shape(2) != 4) {
    throw std::invalid_argument(std::string("expected ") + name +
                                " to have shape (n, 4, 4)");
  }
  const auto view = array.unchecked<3>();
  Poses poses(static_cast<size_t>(view.shape(0)));
  for (py::ssize_t i = 0; i < view.shape(0); ++i) {
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) poses[i](r, c) = view(i, r, c);
    }
  }
  return poses;
}

// A (k, n, 4, 4) stack of problems.
std::vector<Poses> ToBatch(const PoseArray& array, const char* name) {
  if (array.ndim() != 4 || array.shape(2) != 4 || array.shape(3) != 4) {
    throw std::invalid_argument(std::string("expected ") + name +
                                " to have shape (k, n, 4, 4)");
  }
  const auto view = array.unchecked<4>();
  std::vector<Poses> batch(static_cast<size_t>(view.shape(0)));
  for (py::ssize_t k = 0; k < view.shape(0); ++k) {
    batch[k].resize(static_cast<size_t>(view.shape(1)));
    for (py::ssize_t i = 0; i < view.shape(1); ++i) {
      for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) batch[k][i](r, c) = view(k, i, r, c);
      }
    }
  }
  return batch;
}

// Labels arrive as one character per measurement: 'A', 'B', 'C' or ' '.
std::vector<Lock> ToLocks(const std::string& fixed) {
  std::vector<Lock> locks;
  locks.reserve(fixed.size());
  for (size_t i = 0; i < fixed.size(); ++i) {
    switch (fixed[i]) {
      case 'A': locks.push_back(Lock::kA); break;
      case 'B': locks.push_back(Lock::kB); break;
      case 'C': locks.push_back(Lock::kC); break;
      case ' ': locks.push_back(Lock::kNone); break;
      default:
        throw std::invalid_argument("fixed[" + std::to_string(i) +
                                    "]: expected 'A', 'B', 'C' or ' '");
    }
  }
  return locks;
}

hybridreg::AxYbOptions ToAxYbOptions(const std::string& method,
                                     const std::string& translation) {
  hybridreg::AxYbOptions options;
  if (method == "auto") {
    options.method = hybridreg::AxYbMethod::kAuto;
  } else if (method == "li") {
    options.method = hybridreg::AxYbMethod::kLi;
  } else if (method == "shah") {
    options.method = hybridreg::AxYbMethod::kShah;
  } else {
    throw std::invalid_argument("method must be 'auto', 'li' or 'shah', got '" +
                                method + "'");
  }
  if (translation == "resolve") {
    options.translation = hybridreg::TranslationMode::kResolve;
  } else if (translation == "paper") {
    options.translation = hybridreg::TranslationMode::kPaper;
  } else {
    throw std::invalid_argument("translation must be 'resolve' or 'paper', got '" +
                                translation + "'");
  }
  return options;
}

std::string MethodName(hybridreg::AxYbMethod method) {
  switch (method) {
    case hybridreg::AxYbMethod::kLi: return "li";
    case hybridreg::AxYbMethod::kShah: return "shah";
    case hybridreg::AxYbMethod::kAuto: return "auto";
  }
  return "unknown";
}

// Quiet glog (Ceres' warnings) unless the user asked for its output.
void QuietLogging() {
  if (std::getenv("GLOG_minloglevel") == nullptr) FLAGS_minloglevel = 3;
}

// PN: one solve, the reweighted/robust registration, and the paper's multistart.
// Poses arrive as sequences of 4x4 arrays (an (n, 4, 4) array is one).
void BindPn(py::module_& m) {
  using hybridreg::PnLinearSolver;
  using hybridreg::PnLoss;
  using hybridreg::PnRegistration;
  using hybridreg::PnRegistrationOptions;
  using hybridreg::PnResult;
  using hybridreg::PnWeighting;

  const auto parse_loss = [](const std::string& name) {
    if (name == "none") return PnLoss::kNone;
    if (name == "huber") return PnLoss::kHuber;
    if (name == "cauchy") return PnLoss::kCauchy;
    if (name == "soft_l1") return PnLoss::kSoftL1;
    throw std::invalid_argument(
        "loss must be 'none', 'huber', 'cauchy' or 'soft_l1', got '" + name + "'");
  };
  const auto parse_linear_solver = [](const std::string& name) {
    if (name == "dense_normal_cholesky") return PnLinearSolver::kDenseNormalCholesky;
    if (name == "dense_qr") return PnLinearSolver::kDenseQr;
    throw std::invalid_argument(
        "linear_solver must be 'dense_normal_cholesky' or 'dense_qr', got '" + name + "'");
  };
  const auto parse_jacobian = [](const std::string& name) {
    if (name == "analytic") return hybridreg::PnJacobian::kAnalytic;
    if (name == "autodiff") return hybridreg::PnJacobian::kAutodiff;
    throw std::invalid_argument("jacobian must be 'analytic' or 'autodiff', got '" + name + "'");
  };
  const auto parse_weighting = [](const std::string& name) {
    if (name == "auto") return PnWeighting::kAuto;
    if (name == "fixed") return PnWeighting::kFixed;
    throw std::invalid_argument("weighting must be 'auto' or 'fixed', got '" + name + "'");
  };
  // Everything but the multistart settings, shared by both entry points.
  const auto make_options = [=](const std::string& weighting, double w_rot, double w_trans,
                                const std::string& loss, double loss_scale,
                                int max_iterations, int num_threads,
                                const std::string& linear_solver, double function_tolerance,
                                double gradient_tolerance, double parameter_tolerance,
                                int max_reweightings, double weight_tolerance) {
    PnRegistrationOptions options;
    options.weighting = parse_weighting(weighting);
    options.solve.w_rot = w_rot;
    options.solve.w_trans = w_trans;
    options.solve.loss = parse_loss(loss);
    options.solve.loss_scale = loss_scale;
    options.solve.max_iterations = max_iterations;
    options.solve.num_threads = num_threads;
    options.solve.linear_solver = parse_linear_solver(linear_solver);
    options.solve.function_tolerance = function_tolerance;
    options.solve.gradient_tolerance = gradient_tolerance;
    options.solve.parameter_tolerance = parameter_tolerance;
    options.max_reweightings = max_reweightings;
    options.weight_tolerance = weight_tolerance;
    return options;
  };

  const hybridreg::PnOptions pn_defaults;
  const PnRegistrationOptions reg_defaults;
  m.attr("PN_DEFAULT_LOSS_SCALE") = hybridreg::kDefaultLossScale;
  m.attr("PN_OUTLIER_CHI_SQUARE") = hybridreg::kOutlierChiSquare;

  py::class_<PnResult>(m, "PnResult")
      .def_readonly("X", &PnResult::X)
      .def_readonly("Y", &PnResult::Y)
      .def_readonly("Z", &PnResult::Z)
      .def_readonly("iterations", &PnResult::iterations)
      .def_readonly("initial_cost", &PnResult::initial_cost)
      .def_readonly("final_cost", &PnResult::final_cost)
      .def_readonly("converged", &PnResult::converged)
      .def_readonly("polish_steps", &PnResult::polish_steps)
      .def_readonly("gradient_before_polish", &PnResult::gradient_before_polish)
      .def_readonly("gradient_after_polish", &PnResult::gradient_after_polish)
      .def_readonly("message", &PnResult::message);

  py::class_<PnRegistration>(m, "PnRegistration")
      .def_readonly("X", &PnRegistration::X)
      .def_readonly("Y", &PnRegistration::Y)
      .def_readonly("Z", &PnRegistration::Z)
      .def_readonly("initial_cost", &PnRegistration::initial_cost)
      .def_readonly("cost", &PnRegistration::cost)
      .def_readonly("initial_objective", &PnRegistration::initial_objective)
      .def_readonly("objective", &PnRegistration::objective)
      .def_readonly("iterations", &PnRegistration::iterations)
      .def_readonly("polish_steps", &PnRegistration::polish_steps)
      .def_readonly("solves", &PnRegistration::solves)
      .def_readonly("converged", &PnRegistration::converged)
      .def_readonly("message", &PnRegistration::message)
      .def_readonly("w_rot", &PnRegistration::w_rot)
      .def_readonly("w_trans", &PnRegistration::w_trans)
      .def_readonly("loss_scale", &PnRegistration::loss_scale)
      .def_property_readonly("sigma_rot",
                             [](const PnRegistration& r) { return r.sigmas.sigma_rot; })
      .def_property_readonly("sigma_trans",
                             [](const PnRegistration& r) { return r.sigmas.sigma_trans; })
      .def_property_readonly("redundancy_rot",
                             [](const PnRegistration& r) { return r.sigmas.redundancy_rot; })
      .def_property_readonly("redundancy_trans",
                             [](const PnRegistration& r) { return r.sigmas.redundancy_trans; })
      .def_property_readonly("rank_deficiency",
                             [](const PnRegistration& r) { return r.sigmas.rank_deficiency; })
      .def_readonly("reweightings", &PnRegistration::reweightings)
      .def_readonly("weights_converged", &PnRegistration::weights_converged)
      .def_readonly("standardized", &PnRegistration::standardized)
      .def_readonly("standardized_rotation", &PnRegistration::standardized_rotation)
      .def_readonly("standardized_translation", &PnRegistration::standardized_translation)
      .def_readonly("outliers", &PnRegistration::outliers)
      .def_readonly("starts", &PnRegistration::starts)
      .def_readonly("agreeing", &PnRegistration::agreeing)
      .def_readonly("multistart_iterations", &PnRegistration::multistart_iterations)
      .def_readonly("translation_range", &PnRegistration::translation_range)
      .def_readonly("start_objectives", &PnRegistration::start_objectives);

  m.def(
      "solve_pn",
      [=](const PoseArray& A, const PoseArray& B, const PoseArray& C,
          const hybridreg::Pose& X0, const hybridreg::Pose& Y0, const hybridreg::Pose& Z0,
          double w_rot, double w_trans, const std::string& loss, double loss_scale,
          int max_iterations, int num_threads, const std::string& linear_solver,
          double function_tolerance, double gradient_tolerance, double parameter_tolerance,
          const std::string& jacobian, int max_polish_steps) {
        hybridreg::PnOptions options;
        options.w_rot = w_rot;
        options.w_trans = w_trans;
        options.loss = parse_loss(loss);
        options.loss_scale = loss_scale;
        options.max_iterations = max_iterations;
        options.num_threads = num_threads;
        options.linear_solver = parse_linear_solver(linear_solver);
        options.function_tolerance = function_tolerance;
        options.gradient_tolerance = gradient_tolerance;
        options.parameter_tolerance = parameter_tolerance;
        options.jacobian = parse_jacobian(jacobian);
        options.max_polish_steps = max_polish_steps;
        const Poses a = ToPoses(A, "A"), b = ToPoses(B, "B"), c = ToPoses(C, "C");
        py::gil_scoped_release release;
        return hybridreg::SolvePn(a, b, c, X0, Y0, Z0, options);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("X0"), py::arg("Y0"), py::arg("Z0"),
      py::arg("w_rot") = pn_defaults.w_rot, py::arg("w_trans") = pn_defaults.w_trans,
      py::arg("loss") = "none", py::arg("loss_scale") = pn_defaults.loss_scale,
      py::arg("max_iterations") = pn_defaults.max_iterations,
      py::arg("num_threads") = pn_defaults.num_threads,
      py::arg("linear_solver") = "dense_normal_cholesky",
      py::arg("function_tolerance") = pn_defaults.function_tolerance,
      py::arg("gradient_tolerance") = pn_defaults.gradient_tolerance,
      py::arg("parameter_tolerance") = pn_defaults.parameter_tolerance,
      py::arg("jacobian") = "analytic", py::arg("max_polish_steps") = pn_defaults.max_polish_steps,
      "One Levenberg-Marquardt PN solve from (X0, Y0, Z0) with fixed weights; loss_scale "
      "is Ceres' scale in weighted residual units.");

  m.def(
      "linearize_pn",
      [=](const hybridreg::Poses& A, const hybridreg::Poses& B, const hybridreg::Poses& C,
          const hybridreg::Pose& X, const hybridreg::Pose& Y, const hybridreg::Pose& Z,
          double w_rot, double w_trans, const std::string& jacobian) {
        hybridreg::PnOptions options;
        options.w_rot = w_rot;
        options.w_trans = w_trans;
        options.jacobian = parse_jacobian(jacobian);
        hybridreg::PnLinearization lin;
        {
          py::gil_scoped_release release;
          lin = hybridreg::LinearizePn(A, B, C, X, Y, Z, options);
        }
        return py::make_tuple(lin.residuals, lin.jacobian, lin.curvature);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("X"), py::arg("Y"), py::arg("Z"),
      py::arg("w_rot") = pn_defaults.w_rot, py::arg("w_trans") = pn_defaults.w_trans,
      py::arg("jacobian") = "analytic",
      "PN residuals (12n), their tangent-space Jacobian (12n x 18) as Ceres evaluates it "
      "with the chosen cost function, and the closed-form curvature term S (18 x 18).");

  m.def(
      "register_pn",
      [=](const PoseArray& A, const PoseArray& B, const PoseArray& C,
          const hybridreg::Pose& X0, const hybridreg::Pose& Y0, const hybridreg::Pose& Z0,
          const std::string& weighting, double w_rot, double w_trans, const std::string& loss,
          double loss_scale, int max_iterations, int num_threads,
          const std::string& linear_solver, double function_tolerance,
          double gradient_tolerance, double parameter_tolerance, int max_reweightings,
          double weight_tolerance) {
        const PnRegistrationOptions options = make_options(
            weighting, w_rot, w_trans, loss, loss_scale, max_iterations, num_threads,
            linear_solver, function_tolerance, gradient_tolerance, parameter_tolerance,
            max_reweightings, weight_tolerance);
        const Poses a = ToPoses(A, "A"), b = ToPoses(B, "B"), c = ToPoses(C, "C");
        py::gil_scoped_release release;
        return hybridreg::RegisterPn(a, b, c, X0, Y0, Z0, options);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("X0"), py::arg("Y0"), py::arg("Z0"),
      py::arg("weighting") = "auto", py::arg("w_rot") = pn_defaults.w_rot,
      py::arg("w_trans") = pn_defaults.w_trans, py::arg("loss") = "none",
      py::arg("loss_scale") = hybridreg::kDefaultLossScale,
      py::arg("max_iterations") = pn_defaults.max_iterations,
      py::arg("num_threads") = pn_defaults.num_threads,
      py::arg("linear_solver") = "dense_normal_cholesky",
      py::arg("function_tolerance") = pn_defaults.function_tolerance,
      py::arg("gradient_tolerance") = pn_defaults.gradient_tolerance,
      py::arg("parameter_tolerance") = pn_defaults.parameter_tolerance,
      py::arg("max_reweightings") = reg_defaults.max_reweightings,
      py::arg("weight_tolerance") = reg_defaults.weight_tolerance,
      "PN from (X0, Y0, Z0) with fixed or variance-component ('auto') weights and an "
      "optional robust loss; loss_scale in standardised units.");

  m.def(
      "register_pn_batch",
      [=](const PoseArray& A, const PoseArray& B, const PoseArray& C, const PoseArray& X0,
          const PoseArray& Y0, const PoseArray& Z0, const std::string& weighting, double w_rot,
          double w_trans, const std::string& loss, double loss_scale, int max_iterations,
          int max_reweightings, double weight_tolerance, int num_threads) {
        const PnRegistrationOptions options = make_options(
            weighting, w_rot, w_trans, loss, loss_scale, max_iterations, 1,
            "dense_normal_cholesky", pn_defaults.function_tolerance,
            pn_defaults.gradient_tolerance, pn_defaults.parameter_tolerance, max_reweightings,
            weight_tolerance);
        const std::vector<Poses> a = ToBatch(A, "A"), b = ToBatch(B, "B"), c = ToBatch(C, "C");
        const Poses x0 = ToPoses(X0, "X0"), y0 = ToPoses(Y0, "Y0"), z0 = ToPoses(Z0, "Z0");
        py::gil_scoped_release release;
        return hybridreg::RegisterPnBatch(a, b, c, x0, y0, z0, options, num_threads);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("X0"), py::arg("Y0"), py::arg("Z0"),
      py::arg("weighting") = "auto", py::arg("w_rot") = pn_defaults.w_rot,
      py::arg("w_trans") = pn_defaults.w_trans, py::arg("loss") = "none",
      py::arg("loss_scale") = hybridreg::kDefaultLossScale,
      py::arg("max_iterations") = pn_defaults.max_iterations,
      py::arg("max_reweightings") = reg_defaults.max_reweightings,
      py::arg("weight_tolerance") = reg_defaults.weight_tolerance, py::arg("num_threads") = 0,
      "register_pn for each problem of (k, n, 4, 4) stacks from (k, 4, 4) starts, on "
      "num_threads std::threads (0: hardware concurrency), the GIL released.");

  m.def(
      "register_pn_multistart",
      [=](const hybridreg::Poses& A, const hybridreg::Poses& B, const hybridreg::Poses& C,
          const std::string& weighting, double w_rot, double w_trans, const std::string& loss,
          double loss_scale, int max_iterations, int num_threads,
          const std::string& linear_solver, double function_tolerance,
          double gradient_tolerance, double parameter_tolerance, int max_reweightings,
          double weight_tolerance, int max_starts, int min_agreeing,
          double agreement_tolerance, double translation_range, std::uint64_t seed) {
        PnRegistrationOptions options = make_options(
            weighting, w_rot, w_trans, loss, loss_scale, max_iterations, num_threads,
            linear_solver, function_tolerance, gradient_tolerance, parameter_tolerance,
            max_reweightings, weight_tolerance);
        options.multistart.max_starts = max_starts;
        options.multistart.min_agreeing = min_agreeing;
        options.multistart.agreement_tolerance = agreement_tolerance;
        options.multistart.translation_range = translation_range;
        options.multistart.seed = seed;
        return hybridreg::RegisterPnMultistart(A, B, C, options);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("weighting") = "auto",
      py::arg("w_rot") = pn_defaults.w_rot, py::arg("w_trans") = pn_defaults.w_trans,
      py::arg("loss") = "none", py::arg("loss_scale") = hybridreg::kDefaultLossScale,
      py::arg("max_iterations") = pn_defaults.max_iterations,
      py::arg("num_threads") = pn_defaults.num_threads,
      py::arg("linear_solver") = "dense_normal_cholesky",
      py::arg("function_tolerance") = pn_defaults.function_tolerance,
      py::arg("gradient_tolerance") = pn_defaults.gradient_tolerance,
      py::arg("parameter_tolerance") = pn_defaults.parameter_tolerance,
      py::arg("max_reweightings") = reg_defaults.max_reweightings,
      py::arg("weight_tolerance") = reg_defaults.weight_tolerance,
      py::arg("max_starts") = reg_defaults.multistart.max_starts,
      py::arg("min_agreeing") = reg_defaults.multistart.min_agreeing,
      py::arg("agreement_tolerance") = reg_defaults.multistart.agreement_tolerance,
      py::arg("translation_range") = reg_defaults.multistart.translation_range,
      py::arg("seed") = reg_defaults.multistart.seed,
      py::call_guard<py::gil_scoped_release>(),
      "PN from the paper's random multistart (seeded), then as register_pn.");
}

// Observability, gauge fixing and covariance (uncertainty.hpp). Poses arrive
// as (n, 4, 4) arrays; the GIL is released around the computation.
void BindUncertainty(py::module_& m) {
  using hybridreg::Analysis;
  using hybridreg::AnalysisOptions;
  using hybridreg::GaugeFix;
  using hybridreg::GaugeRule;
  using hybridreg::PnLoss;
  using hybridreg::UnobservableSubspace;

  const auto parse_loss = [](const std::string& name) {
    if (name == "none") return PnLoss::kNone;
    if (name == "huber") return PnLoss::kHuber;
    if (name == "cauchy") return PnLoss::kCauchy;
    if (name == "soft_l1") return PnLoss::kSoftL1;
    throw std::invalid_argument(
        "loss must be 'none', 'huber', 'cauchy' or 'soft_l1', got '" + name + "'");
  };
  const auto parse_rule = [](const std::string& name) {
    if (name == "keep") return GaugeRule::kKeep;
    if (name == "min_norm") return GaugeRule::kMinimumNorm;
    if (name == "prior_t_X") return GaugeRule::kPriorX;
    if (name == "prior_t_Z") return GaugeRule::kPriorZ;
    throw std::invalid_argument(
        "gauge rule must be 'keep', 'min_norm', 'prior_t_X' or 'prior_t_Z', got '" + name +
        "'");
  };
  const auto make_options = [=](double w_rot, double w_trans, const std::string& loss,
                                double loss_scale, double sigma_rot, double sigma_trans,
                                const std::string& rule, const Eigen::Vector3d& prior) {
    AnalysisOptions options;
    options.w_rot = w_rot;
    options.w_trans = w_trans;
    options.loss = parse_loss(loss);
    options.loss_scale = loss_scale;
    options.sigma_rot = sigma_rot;
    options.sigma_trans = sigma_trans;
    options.rule = parse_rule(rule);
    options.prior = prior;
    return options;
  };

  m.attr("UNOBSERVABLE_TOLERANCE") = hybridreg::kUnobservableTolerance;
  m.attr("WEAK_TOLERANCE") = hybridreg::kWeakTolerance;
  m.attr("GAUGE_ROTATION_DEG") = hybridreg::kGaugeRotationDeg;

  py::class_<GaugeFix>(m, "GaugeFix")
      .def_readonly("X", &GaugeFix::X)
      .def_readonly("Y", &GaugeFix::Y)
      .def_readonly("Z", &GaugeFix::Z)
      .def_readonly("applied", &GaugeFix::applied)
      .def_readonly("shift", &GaugeFix::shift)
      .def_readonly("mean_rotation_c", &GaugeFix::mean_rotation_c)
      .def_readonly("initial_objective", &GaugeFix::initial_objective)
      .def_readonly("objective", &GaugeFix::objective);

  py::class_<UnobservableSubspace>(m, "UnobservableSubspace")
      .def_readonly("kind", &UnobservableSubspace::kind)
      .def_readonly("fixed_by_rule", &UnobservableSubspace::fixed_by_rule)
      .def_readonly("rotation_spread_deg", &UnobservableSubspace::rotation_spread_deg)
      .def_readonly("directions", &UnobservableSubspace::directions)
      .def_readonly("singular_values", &UnobservableSubspace::singular_values);

  py::class_<Analysis>(m, "Analysis")
      .def_readonly("column_scale", &Analysis::column_scale)
      .def_readonly("singular_values", &Analysis::singular_values)
      .def_readonly("condition_number", &Analysis::condition_number)
      .def_readonly("determined_singular_values", &Analysis::determined_singular_values)
      .def_readonly("determined_condition_number", &Analysis::determined_condition_number)
      .def_readonly("unobservable", &Analysis::unobservable)
      .def_readonly("weak_directions", &Analysis::weak_directions)
      .def_readonly("weak_singular_values", &Analysis::weak_singular_values)
      .def_readonly("covariance", &Analysis::covariance)
      .def_readonly("standard_deviation", &Analysis::standard_deviation)
      .def_readonly("sigma_rot", &Analysis::sigma_rot)
      .def_readonly("sigma_trans", &Analysis::sigma_trans)
      .def_readonly("redundancy_rot", &Analysis::redundancy_rot)
      .def_readonly("redundancy_trans", &Analysis::redundancy_trans)
      .def_readonly("objective", &Analysis::objective)
      .def_readonly("rank_deficiency", &Analysis::rank_deficiency);

  m.def(
      "linearize_hybrid",
      [](const PoseArray& A, const PoseArray& B, const PoseArray& C, const hybridreg::Pose& X,
         const hybridreg::Pose& Y, const hybridreg::Pose& Z, double w_rot, double w_trans) {
        const Poses a = ToPoses(A, "A");
        const Poses b = ToPoses(B, "B");
        const Poses c = ToPoses(C, "C");
        hybridreg::Linearization lin;
        {
          py::gil_scoped_release release;
          lin = hybridreg::LinearizeHybrid(a, b, c, X, Y, Z, w_rot, w_trans);
        }
        return py::make_tuple(lin.residuals, lin.jacobian);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("X"), py::arg("Y"), py::arg("Z"),
      py::arg("w_rot") = 1.0, py::arg("w_trans") = 1.0,
      "Weighted residuals (12 n) and their Jacobian (12 n x 18) in the tangent space "
      "[phi_X, rho_X, phi_Y, rho_Y, phi_Z, rho_Z].");

  m.def(
      "detect_gauges",
      [](const PoseArray& A, const PoseArray& B, const PoseArray& C, double tolerance_deg) {
        const Poses a = ToPoses(A, "A");
        const Poses b = ToPoses(B, "B");
        const Poses c = ToPoses(C, "C");
        std::vector<hybridreg::Gauge> gauges;
        {
          py::gil_scoped_release release;
          hybridreg::ValidateSameLength(a, b, c);
          gauges = hybridreg::DetectGauges(a, b, c, tolerance_deg);
        }
        py::list out;
        for (const hybridreg::Gauge& gauge : gauges) {
          const char* kind = gauge.kind == hybridreg::GaugeKind::kTool   ? "tool"
                             : gauge.kind == hybridreg::GaugeKind::kBase ? "base"
                                                                         : "tracker";
          out.append(py::make_tuple(kind, gauge.rotation_spread_deg, gauge.mean_rotation));
        }
        return out;
      },
      py::arg("A"), py::arg("B"), py::arg("C"),
      py::arg("tolerance_deg") = hybridreg::kGaugeRotationDeg,
      "Translational gauges: (kind, rotation spread in degrees, mean rotation) for each "
      "purely translating stream (C: 'tool', B: 'base', A: 'tracker').");

  m.def(
      "fix_tool_gauge",
      [=](const PoseArray& A, const PoseArray& B, const PoseArray& C, const hybridreg::Pose& X,
          const hybridreg::Pose& Y, const hybridreg::Pose& Z, double w_rot, double w_trans,
          const std::string& loss, double loss_scale, const std::string& rule,
          const Eigen::Vector3d& prior) {
        const Poses a = ToPoses(A, "A");
        const Poses b = ToPoses(B, "B");
        const Poses c = ToPoses(C, "C");
        const AnalysisOptions options =
            make_options(w_rot, w_trans, loss, loss_scale, 0.0, 0.0, rule, prior);
        py::gil_scoped_release release;
        return hybridreg::FixToolGauge(a, b, c, X, Y, Z, options);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("X"), py::arg("Y"), py::arg("Z"),
      py::arg("w_rot") = 1.0, py::arg("w_trans") = 1.0, py::arg("loss") = "none",
      py::arg("loss_scale") = 1.0, py::arg("rule") = "min_norm",
      py::arg("prior") = Eigen::Vector3d::Zero().eval(),
      "Fix the tool gauge (every rotation of C equal) by a rule with a pure shift "
      "X Trans(s), Z Trans(R_C0 s); loss_scale in weighted units.");

  m.def(
      "analyze_solution",
      [=](const PoseArray& A, const PoseArray& B, const PoseArray& C, const hybridreg::Pose& X,
          const hybridreg::Pose& Y, const hybridreg::Pose& Z, double w_rot, double w_trans,
          const std::string& loss, double loss_scale, double sigma_rot, double sigma_trans,
          const std::string& rule, const Eigen::Vector3d& prior) {
        const Poses a = ToPoses(A, "A");
        const Poses b = ToPoses(B, "B");
        const Poses c = ToPoses(C, "C");
        const AnalysisOptions options =
            make_options(w_rot, w_trans, loss, loss_scale, sigma_rot, sigma_trans, rule, prior);
        py::gil_scoped_release release;
        return hybridreg::AnalyzeSolution(a, b, c, X, Y, Z, options);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("X"), py::arg("Y"), py::arg("Z"),
      py::arg("w_rot") = 1.0, py::arg("w_trans") = 1.0, py::arg("loss") = "none",
      py::arg("loss_scale") = 1.0, py::arg("sigma_rot") = 0.0, py::arg("sigma_trans") = 0.0,
      py::arg("rule") = "min_norm", py::arg("prior") = Eigen::Vector3d::Zero().eval(),
      "Singular values, undetermined directions, covariance and standard deviations at "
      "X, Y, Z; sigmas <= 0 are estimated from the residuals.");
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "C++ core of hybridreg (private; use the hybridreg package).";
  QuietLogging();
  register_ml(m);

  py::class_<hybridreg::AxYbResult>(m, "AxYbResult")
      .def_readonly("X", &hybridreg::AxYbResult::X)
      .def_readonly("Y", &hybridreg::AxYbResult::Y)
      .def_property_readonly(
          "method", [](const hybridreg::AxYbResult& r) { return MethodName(r.method); })
      .def_readonly("li_singular_values", &hybridreg::AxYbResult::li_singular_values)
      .def_readonly("shah_gap", &hybridreg::AxYbResult::shah_gap)
      .def_readonly("rank_deficiency", &hybridreg::AxYbResult::rank_deficiency)
      .def_readonly("cost", &hybridreg::AxYbResult::cost)
      .def_readonly("li_reliable", &hybridreg::AxYbResult::li_reliable)
      .def_readonly("shah_reliable", &hybridreg::AxYbResult::shah_reliable);

  py::class_<hybridreg::DkSubproblem>(m, "DkSubproblem")
      .def_property_readonly("group",
                             [](const hybridreg::DkSubproblem& s) {
                               return std::string(1, static_cast<char>(s.group));
                             })
      .def_readonly("indices", &hybridreg::DkSubproblem::indices)
      .def_readonly("solution", &hybridreg::DkSubproblem::solution);

  py::class_<hybridreg::DkResult>(m, "DkResult")
      .def_readonly("X", &hybridreg::DkResult::X)
      .def_readonly("Y", &hybridreg::DkResult::Y)
      .def_readonly("Z", &hybridreg::DkResult::Z)
      .def_readonly("choice", &hybridreg::DkResult::choice)
      .def_readonly("selection_cost", &hybridreg::DkResult::selection_cost)
      .def_readonly("subproblems", &hybridreg::DkResult::subproblems);

  m.def(
      "solve_ax_yb",
      [](const PoseArray& A, const PoseArray& B, const std::string& method,
         const std::string& translation) {
        const Poses a = ToPoses(A, "A");
        const Poses b = ToPoses(B, "B");
        const hybridreg::AxYbOptions options = ToAxYbOptions(method, translation);
        py::gil_scoped_release release;
        return hybridreg::SolveAxYb(a, b, options);
      },
      py::arg("A"), py::arg("B"), py::arg("method") = "auto",
      py::arg("translation") = "resolve", "Solve A_i X = Y B_i.");

  m.def(
      "solve_dk",
      [](const PoseArray& A, const PoseArray& B, const PoseArray& C,
         const std::string& fixed, const std::string& method,
         const std::string& translation) {
        const Poses a = ToPoses(A, "A");
        const Poses b = ToPoses(B, "B");
        const Poses c = ToPoses(C, "C");
        const std::vector<Lock> locks = ToLocks(fixed);
        hybridreg::DkOptions options;
        options.ax_yb = ToAxYbOptions(method, translation);
        py::gil_scoped_release release;
        return hybridreg::SolveDk(a, b, c, locks, options);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("fixed"),
      py::arg("method") = "auto", py::arg("translation") = "resolve",
      "Degradation-Kronecker solve of A_i X = Y B_i Z C_i.");

  m.def(
      "project_to_rotation",
      [](const Eigen::Matrix3d& M, bool svd) {
        return svd ? hybridreg::ProjectToRotation(M, nullptr) : hybridreg::ProjectToRotation(M);
      },
      py::arg("M"), py::arg("svd") = false,
      "Closest rotation (det +1) to a 3x3 matrix: the core's helper, or its SVD path.");

  m.def(
      "solve_dk_batch",
      [](const PoseArray& A, const PoseArray& B, const PoseArray& C,
         const std::vector<std::string>& fixed, const std::string& method,
         const std::string& translation, int num_threads) {
        const std::vector<Poses> a = ToBatch(A, "A"), b = ToBatch(B, "B"), c = ToBatch(C, "C");
        std::vector<std::vector<Lock>> locks;
        locks.reserve(fixed.size());
        for (const std::string& labels : fixed) locks.push_back(ToLocks(labels));
        hybridreg::DkOptions options;
        options.ax_yb = ToAxYbOptions(method, translation);
        py::gil_scoped_release release;
        return hybridreg::SolveDkBatch(a, b, c, locks, options, num_threads);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("fixed"), py::arg("method") = "auto",
      py::arg("translation") = "resolve", py::arg("num_threads") = 0,
      "solve_dk for each problem of (k, n, 4, 4) stacks (fixed: one label string per "
      "problem) on num_threads std::threads (0: hardware concurrency), the GIL released.");

  m.def(
      "compute_residuals",
      [](const PoseArray& A, const PoseArray& B, const PoseArray& C,
         const hybridreg::Pose& X, const hybridreg::Pose& Y, const hybridreg::Pose& Z) {
        const Poses a = ToPoses(A, "A");
        const Poses b = ToPoses(B, "B");
        const Poses c = ToPoses(C, "C");
        hybridreg::Residuals r;
        {
          py::gil_scoped_release release;
          r = hybridreg::ComputeResiduals(a, b, c, X, Y, Z);
        }
        return py::make_tuple(r.rotation, r.rotation_deg, r.translation, r.cost);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("X"), py::arg("Y"),
      py::arg("Z"),
      "Per-measurement residuals (rotation, rotation_deg, translation) and the eq. (10) cost.");

  BindPn(m);
  BindUncertainty(m);
}
