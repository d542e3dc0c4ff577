// The analysis pipeline (observability, gauge, covariance) and its results.

#include <optional>
#include <string>
#include <vector>

#include "common.hpp"
#include "hybridreg/pipeline.hpp"

namespace hybridreg::bindings {

void RegisterAnalysis(py::module_& m) {
  // PN's loss too: the analysis weights rows by it.
  BindEnum<PnLoss>(m, "PnLoss");
  BindEnum<GaugeRule>(m, "GaugeRule");

  m.attr("UNOBSERVABLE_TOLERANCE") = kUnobservableTolerance;
  m.attr("WEAK_TOLERANCE") = kWeakTolerance;
  m.attr("GAUGE_ROTATION_DEG") = kGaugeRotationDeg;

  py::class_<AnalysisOptions>(m, "AnalysisOptions")
      .def(py::init<>())
      .def_readwrite("w_rot", &AnalysisOptions::w_rot)
      .def_readwrite("w_trans", &AnalysisOptions::w_trans)
      .def_readwrite("loss", &AnalysisOptions::loss)
      .def_readwrite("loss_scale", &AnalysisOptions::loss_scale)
      .def_readwrite("sigma_rot", &AnalysisOptions::sigma_rot)
      .def_readwrite("sigma_trans", &AnalysisOptions::sigma_trans)
      .def_readwrite("rule", &AnalysisOptions::rule)
      .def_readwrite("prior", &AnalysisOptions::prior)
      .def_readwrite("automatic_weights", &AnalysisOptions::automatic_weights)
      .def_readwrite("max_reweightings", &AnalysisOptions::max_reweightings)
      .def_readwrite("weight_tolerance", &AnalysisOptions::weight_tolerance);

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
  py::class_<ObservabilityReport>(m, "ObservabilityReport")
      .def_readonly("descriptions", &ObservabilityReport::descriptions)
      .def_readonly("weak", &ObservabilityReport::weak)
      .def_readonly("tool_gauge", &ObservabilityReport::tool_gauge)
      .def_readonly("message", &ObservabilityReport::message)
      .def_readonly("gauge_warning", &ObservabilityReport::gauge_warning);
  py::class_<AnalysisOutcome>(m, "AnalysisOutcome")
      .def_readonly("analysis", &AnalysisOutcome::analysis)
      .def_readonly("observability", &AnalysisOutcome::observability)
      .def_readonly("w_rot", &AnalysisOutcome::w_rot)
      .def_readonly("w_trans", &AnalysisOutcome::w_trans);

  m.def(
      "compute_residuals",
      [](const Array& A, const Array& B, const Array& C, const Pose& X, const Pose& Y,
         const Pose& Z) {
        const Poses a = CheckPoses("A", View(A)), b = CheckPoses("B", View(B)),
                    c = CheckPoses("C", View(C));
        ValidateSameLength(a, b, c);
        return ComputeResiduals(a, b, c, X, Y, Z);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("X"), py::arg("Y"), py::arg("Z"),
      "Per-measurement residuals and the eq. (10) cost.");
  m.def(
      "analyze_solution",
      [](const Array& A, const Array& B, const Array& C, const Array& X, const Array& Y,
         const Array& Z, const AnalysisOptions& options,
         const std::optional<std::vector<std::string>>& fixed) {
        const ArrayView a = View(A), b = View(B), c = View(C);
        const ArrayView x = View(X), y = View(Y), z = View(Z);
        return Interruptible(
            [&] { return RunAnalysis(a, b, c, fixed ? &*fixed : nullptr, x, y, z, options); });
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("X"), py::arg("Y"), py::arg("Z"),
      py::arg("options"), py::arg("fixed") = py::none(),
      "The analysis pipeline at X, Y, Z: checks, weights (estimated when automatic), "
      "observability, covariance and their words.");
}

}  // namespace hybridreg::bindings
