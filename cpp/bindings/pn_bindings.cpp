// The PN pipeline, its options and results (after RegisterAnalysis: it uses its types).

#include <string>

#include "common.hpp"
#include "hybridreg/batch.hpp"
#include "hybridreg/pipeline.hpp"

namespace hybridreg::bindings {

void RegisterPn(py::module_& m) {
  BindEnum<PnWeighting>(m, "PnWeighting");
  BindEnum<PnLinearSolver>(m, "PnLinearSolver");
  BindEnum<PnJacobian>(m, "PnJacobian");
  BindEnum<PnInit>(m, "PnInit");

  m.attr("PN_DEFAULT_LOSS_SCALE") = kDefaultLossScale;
  m.attr("PN_OUTLIER_CHI_SQUARE") = kOutlierChiSquare;

  py::class_<PnOptions>(m, "PnOptions")
      .def(py::init<>())
      .def_readwrite("w_rot", &PnOptions::w_rot)
      .def_readwrite("w_trans", &PnOptions::w_trans)
      .def_readwrite("loss", &PnOptions::loss)
      .def_readwrite("loss_scale", &PnOptions::loss_scale)
      .def_readwrite("max_iterations", &PnOptions::max_iterations)
      .def_readwrite("num_threads", &PnOptions::num_threads)
      .def_readwrite("linear_solver", &PnOptions::linear_solver)
      .def_readwrite("jacobian", &PnOptions::jacobian)
      .def_readwrite("max_polish_steps", &PnOptions::max_polish_steps)
      .def_readwrite("function_tolerance", &PnOptions::function_tolerance)
      .def_readwrite("gradient_tolerance", &PnOptions::gradient_tolerance)
      .def_readwrite("parameter_tolerance", &PnOptions::parameter_tolerance);
  py::class_<PnMultistartOptions>(m, "PnMultistartOptions")
      .def(py::init<>())
      .def_readwrite("max_starts", &PnMultistartOptions::max_starts)
      .def_readwrite("min_agreeing", &PnMultistartOptions::min_agreeing)
      .def_readwrite("agreement_tolerance", &PnMultistartOptions::agreement_tolerance)
      .def_readwrite("translation_range", &PnMultistartOptions::translation_range)
      .def_readwrite("seed", &PnMultistartOptions::seed);
  py::class_<PnRegistrationOptions>(m, "PnRegistrationOptions")
      .def(py::init<>())
      .def_readwrite("solve", &PnRegistrationOptions::solve)
      .def_readwrite("weighting", &PnRegistrationOptions::weighting)
      .def_readwrite("max_reweightings", &PnRegistrationOptions::max_reweightings)
      .def_readwrite("weight_tolerance", &PnRegistrationOptions::weight_tolerance)
      .def_readwrite("multistart", &PnRegistrationOptions::multistart);
  py::class_<PnPipelineOptions>(m, "PnPipelineOptions")
      .def(py::init<>())
      .def_readwrite("registration", &PnPipelineOptions::registration)
      .def_readwrite("init", &PnPipelineOptions::init)
      .def_readwrite("require_dk", &PnPipelineOptions::require_dk)
      .def_readwrite("gauge_rule", &PnPipelineOptions::gauge_rule)
      .def_readwrite("gauge_prior", &PnPipelineOptions::gauge_prior)
      .def_readwrite("draw_seed", &PnPipelineOptions::draw_seed)
      .def_readwrite("ml", &PnPipelineOptions::ml)
      .def_readwrite("ml_options", &PnPipelineOptions::ml_options);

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
  py::class_<VarianceComponents>(m, "VarianceComponents")
      .def_readonly("sigma_rot", &VarianceComponents::sigma_rot)
      .def_readonly("sigma_trans", &VarianceComponents::sigma_trans)
      .def_readonly("redundancy_rot", &VarianceComponents::redundancy_rot)
      .def_readonly("redundancy_trans", &VarianceComponents::redundancy_trans)
      .def_readonly("rank_deficiency", &VarianceComponents::rank_deficiency);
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
      .def_readonly("sigmas", &PnRegistration::sigmas)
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
  py::class_<PnOutcome>(m, "PnOutcome")
      .def_readonly("registration", &PnOutcome::registration)
      .def_property_readonly("fixed", [](const PnOutcome& o) { return LockText(o.fixed); })
      .def_readonly("init", &PnOutcome::init)
      .def_readonly("init_reason", &PnOutcome::init_reason)
      .def_readonly("has_dk", &PnOutcome::has_dk)
      .def_readonly("dk", &PnOutcome::dk)
      .def_readonly("has_ml", &PnOutcome::has_ml)
      .def_readonly("ml", &PnOutcome::ml)
      .def_readonly("consistency", &PnOutcome::consistency)
      .def_readonly("mislabels", &PnOutcome::mislabels)
      .def_readonly("seed", &PnOutcome::seed)
      .def_readonly("gauge", &PnOutcome::gauge)
      .def_readonly("analysis", &PnOutcome::analysis)
      .def_readonly("X", &PnOutcome::X)
      .def_readonly("Y", &PnOutcome::Y)
      .def_readonly("Z", &PnOutcome::Z)
      .def_readonly("objective", &PnOutcome::objective)
      .def_readonly("residuals", &PnOutcome::residuals)
      .def_readonly("message", &PnOutcome::message)
      .def_readonly("warnings", &PnOutcome::warnings)
      .def_readonly("init_time_s", &PnOutcome::init_time_s)
      .def_readonly("solve_time_s", &PnOutcome::solve_time_s)
      .def_readonly("analysis_time_s", &PnOutcome::analysis_time_s)
      .def_readonly("pipeline_time_s", &PnOutcome::pipeline_time_s);

  m.def(
      "solve_pn",
      [](const Array& A, const Array& B, const Array& C,
         const std::optional<std::vector<std::string>>& fixed, const PnPipelineOptions& options,
         const std::optional<Array>& X0, const std::optional<Array>& Y0,
         const std::optional<Array>& Z0) {
        const ArrayView a = View(A), b = View(B), c = View(C);
        ArrayView x0, y0, z0;
        if (X0) x0 = View(*X0);
        if (Y0) y0 = View(*Y0);
        if (Z0) z0 = View(*Z0);
        return Interruptible([&] {
          return RunPn(a, b, c, fixed ? &*fixed : nullptr, options, X0 ? &x0 : nullptr,
                       Y0 ? &y0 : nullptr, Z0 ? &z0 : nullptr);
        });
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("fixed"), py::arg("options"),
      py::arg("X0") = py::none(), py::arg("Y0") = py::none(), py::arg("Z0") = py::none(),
      "The PN pipeline: checks, lock groups, the start (D-K, multistart or X0, Y0, Z0), PN "
      "with reweighting, the gauge rule, the analysis, residuals, message and warnings.");
  m.def(
      "solve_pn_batch",
      [](const Array& A, const Array& B, const Array& C,
         const std::vector<std::vector<std::string>>& fixed, const PnPipelineOptions& options,
         int num_threads) {
        const ArrayView a = View(A), b = View(B), c = View(C);
        return Interruptible([&] { return RunPnBatch(a, b, c, fixed, options, num_threads); });
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("fixed"), py::arg("options"),
      py::arg("num_threads"),
      "solve_pn for each problem of (k, n, 4, 4) stacks on num_threads std::threads.");
}

}  // namespace hybridreg::bindings
