// The AX=YB and D-K pipelines, their options, results and the warnings type.

#include <cstdint>
#include <string>
#include <tuple>
#include <unordered_map>

#include "common.hpp"
#include "hybridreg/batch.hpp"
#include "hybridreg/pipeline.hpp"

namespace hybridreg::bindings {
namespace {

py::array_t<int> IntArray(const std::vector<int>& values) {
  return py::array_t<int>(static_cast<py::ssize_t>(values.size()), values.data());
}

// A dict key, made once per name (keyed by the literal's address; never freed,
// as a static Python object must not outlive the interpreter). With the
// "<U1" dtype below made once too, a public D-K call at n = 20 took 97-99 us
// against 103 us with a fresh str per key and call (bench/compare.py --sizes 20
// --budget 0.3, two builds each way, at load 4-6).
py::handle Key(const char* name) {
  static auto* keys = new std::unordered_map<const char*, PyObject*>();
  PyObject*& key = (*keys)[name];
  if (key == nullptr) key = py::str(name).release().ptr();
  return key;
}

std::tuple<double, double, double> Triple(const Eigen::Vector3d& v) { return {v(0), v(1), v(2)}; }

// Arrays as read-only views that keep `owner` (the Python result object) alive.
template <typename Matrix>
py::object View(const Matrix& matrix, py::handle owner) {
  return py::cast(matrix, py::return_value_policy::reference_internal, owner);
}

// A report as a dict, keys as hybridreg.AxYbSolution's fields (the method by
// its name in the core's table).
py::dict ReportFields(const AxYbReport& report, py::handle owner) {
  const AxYbResult& s = report.solution;
  py::dict fields;
  fields[Key("X")] = View(s.X, owner);
  fields[Key("Y")] = View(s.Y, owner);
  fields[Key("method")] = Name(s.method);
  fields[Key("li_singular_values")] = View(s.li_singular_values, owner);
  fields[Key("shah_gap")] = s.shah_gap;
  fields[Key("rank_deficiency")] = s.rank_deficiency;
  fields[Key("cost")] = s.cost;
  fields[Key("li_reliable")] = s.li_reliable;
  fields[Key("shah_reliable")] = s.shah_reliable;
  fields[Key("message")] = report.message;
  return fields;
}

// A group's motion as a dict, keys as hybridreg.GroupDiversity's fields;
// tuples, as GroupDiversity holds them.
py::dict MotionFields(const GroupMotion& motion) {
  py::dict fields;
  fields[Key("kind")] = std::string(1, static_cast<char>(motion.kind));
  fields[Key("indices")] = py::tuple(py::cast(motion.indices));
  fields[Key("max_rotation_deg")] = motion.max_rotation_deg;
  fields[Key("axis_spread_deg")] = motion.axis_spread_deg;
  fields[Key("translation_spread")] = motion.translation_spread;
  fields[Key("rotation_extent_deg")] = Triple(motion.rotation_extent_deg);
  fields[Key("translation_extent")] = Triple(motion.translation_extent);
  fields[Key("notes")] = py::tuple(py::cast(motion.notes));
  fields[Key("assessment")] = motion.notes.empty() ? "ok" : "weak";
  return fields;
}

// The labels as a '<U1' array, '' for none (hybridreg.registration.labels_array).
py::array LabelArray(const std::vector<Lock>& locks) {
  // py::dtype("<U1") would parse a buffer format; from_args asks NumPy. Made
  // once and never freed (see Key).
  static const py::dtype* unicode = new py::dtype(py::dtype::from_args(py::str("<U1")));
  py::array labels(*unicode, py::array::ShapeContainer{static_cast<py::ssize_t>(locks.size())});
  auto* out = static_cast<std::uint32_t*>(labels.mutable_data());
  for (std::size_t i = 0; i < locks.size(); ++i) {
    out[i] = locks[i] == Lock::kNone ? 0 : static_cast<std::uint32_t>(locks[i]);
  }
  return labels;
}

// Everything hybridreg.Registration takes from a D-K outcome, in one crossing
// (the public call built it from ~40 attribute reads before): every array a
// read-only view; "dk" holds hybridreg.solve_info.DkInfo's fields, its groups
// and motions as field dicts.
py::dict OutcomeFields(const py::object& self) {
  const DkOutcome& outcome = self.cast<const DkOutcome&>();
  const DkResult& result = outcome.result;
  py::dict groups;
  for (std::size_t k = 0; k < result.subproblems.size(); ++k) {
    groups[py::str(std::string(1, static_cast<char>(result.subproblems[k].group)))] =
        ReportFields(outcome.groups[k], self);
  }
  py::dict motions;
  for (const GroupMotion& motion : outcome.motions) {
    py::dict fields = MotionFields(motion);
    motions[fields[Key("kind")]] = fields;
  }
  py::dict dk;
  dk[Key("choice")] = result.choice;
  dk[Key("selection_cost")] = result.selection_cost;
  dk[Key("groups")] = groups;
  dk[Key("motion")] = motions;
  py::dict fields;
  fields[Key("X")] = View(result.X, self);
  fields[Key("Y")] = View(result.Y, self);
  fields[Key("Z")] = View(result.Z, self);
  fields[Key("rotation_residuals")] = View(outcome.residuals.rotation, self);
  fields[Key("rotation_residuals_deg")] = View(outcome.residuals.rotation_deg, self);
  fields[Key("translation_residuals")] = View(outcome.residuals.translation, self);
  fields[Key("cost")] = outcome.residuals.cost;
  fields[Key("method")] = "dk";
  fields[Key("message")] = outcome.message;
  fields[Key("solve_time_s")] = outcome.solve_time_s;
  fields[Key("fixed")] = LabelArray(outcome.fixed);
  fields[Key("initial_cost")] = outcome.residuals.cost;
  fields[Key("dk")] = dk;
  return fields;
}

}  // namespace

void RegisterAxYbAndDk(py::module_& m) {
  BindEnum<AxYbMethod>(m, "AxYbMethod");
  BindEnum<TranslationMode>(m, "TranslationMode");
  BindEnum<WarningKind>(m, "WarningKind");

  m.attr("DETECT_ROTATION_DEG") = kDetectRotationDeg;
  m.attr("DETECT_TRANSLATION_FRACTION") = kDetectTranslationFraction;
  m.attr("MIN_GROUP_SIZE") = kMinGroupSize;
  m.attr("MIN_ROTATION_DEG") = kMinRotationDeg;
  m.attr("MIN_AXIS_SPREAD_DEG") = kMinAxisSpreadDeg;
  m.attr("WEAK_ROTATION_DEG") = kWeakRotationDeg;
  m.attr("WEAK_AXIS_SPREAD_DEG") = kWeakAxisSpreadDeg;
  m.attr("WEAK_SECOND_AXIS_FRACTION") = kWeakSecondAxisFraction;
  m.attr("MIN_PLANE_FRACTION") = kMinPlaneFraction;
  m.attr("WEAK_PLANE_FRACTION") = kWeakPlaneFraction;

  py::class_<AxYbOptions>(m, "AxYbOptions")
      .def(py::init<>())
      .def_readwrite("method", &AxYbOptions::method)
      .def_readwrite("translation", &AxYbOptions::translation);
  py::class_<DkOptions>(m, "DkOptions").def(py::init<>()).def_readwrite("ax_yb", &DkOptions::ax_yb);

  py::class_<Warning>(m, "Warning")
      .def_readonly("kind", &Warning::kind)
      .def_readonly("message", &Warning::message);
  py::class_<Residuals>(m, "Residuals")
      .def_readonly("rotation", &Residuals::rotation)
      .def_readonly("rotation_deg", &Residuals::rotation_deg)
      .def_readonly("translation", &Residuals::translation)
      .def_readonly("cost", &Residuals::cost);
  py::class_<AxYbResult>(m, "AxYbResult")
      .def_readonly("X", &AxYbResult::X)
      .def_readonly("Y", &AxYbResult::Y)
      .def_readonly("method", &AxYbResult::method)
      .def_readonly("li_singular_values", &AxYbResult::li_singular_values)
      .def_readonly("shah_gap", &AxYbResult::shah_gap)
      .def_readonly("rank_deficiency", &AxYbResult::rank_deficiency)
      .def_readonly("cost", &AxYbResult::cost)
      .def_readonly("li_reliable", &AxYbResult::li_reliable)
      .def_readonly("shah_reliable", &AxYbResult::shah_reliable);
  py::class_<AxYbReport>(m, "AxYbReport")
      .def_readonly("solution", &AxYbReport::solution)
      .def_readonly("message", &AxYbReport::message)
      .def_property_readonly(
          "fields",
          [](const py::object& self) { return ReportFields(self.cast<const AxYbReport&>(), self); },
          "The solution and message as a dict, keys as hybridreg.AxYbSolution's fields "
          "(the method by name).");
  py::class_<AxYbOutcome>(m, "AxYbOutcome")
      .def_readonly("report", &AxYbOutcome::report)
      .def_readonly("warnings", &AxYbOutcome::warnings)
      .def_readonly("solve_time_s", &AxYbOutcome::solve_time_s);
  py::class_<DkSubproblem>(m, "DkSubproblem")
      .def_property_readonly(
          "group", [](const DkSubproblem& s) { return std::string(1, static_cast<char>(s.group)); })
      .def_property_readonly("indices", [](const DkSubproblem& s) { return IntArray(s.indices); })
      .def_readonly("solution", &DkSubproblem::solution);
  py::class_<DkResult>(m, "DkResult")
      .def_readonly("X", &DkResult::X)
      .def_readonly("Y", &DkResult::Y)
      .def_readonly("Z", &DkResult::Z)
      .def_readonly("choice", &DkResult::choice)
      .def_readonly("selection_cost", &DkResult::selection_cost)
      .def_readonly("subproblems", &DkResult::subproblems);
  py::class_<GroupMotion>(m, "GroupMotion")
      .def_property_readonly(
          "kind", [](const GroupMotion& g) { return std::string(1, static_cast<char>(g.kind)); })
      // Tuples, as hybridreg.GroupDiversity holds them (no array to convert).
      .def_property_readonly("indices",
                             [](const GroupMotion& g) { return py::tuple(py::cast(g.indices)); })
      .def_readonly("max_rotation_deg", &GroupMotion::max_rotation_deg)
      .def_readonly("axis_spread_deg", &GroupMotion::axis_spread_deg)
      .def_readonly("translation_spread", &GroupMotion::translation_spread)
      .def_property_readonly("rotation_extent_deg",
                             [](const GroupMotion& g) { return Triple(g.rotation_extent_deg); })
      .def_property_readonly("translation_extent",
                             [](const GroupMotion& g) { return Triple(g.translation_extent); })
      .def_property_readonly("notes",
                             [](const GroupMotion& g) { return py::tuple(py::cast(g.notes)); });
  // Before DkOutcome, whose consistency and mislabels hold them.
  m.attr("MAX_FIT_NOISE_RATIO") = kMaxFitNoiseRatio;
  m.attr("MAX_ANGLE_MISMATCH") = kMaxAngleMismatch;
  m.attr("MAX_LENGTH_RATIO") = kMaxLengthRatio;
  py::class_<GroupConsistency>(m, "GroupConsistency")
      .def_property_readonly(
          "group",
          [](const GroupConsistency& g) { return std::string(1, static_cast<char>(g.group)); })
      .def_readonly("size", &GroupConsistency::size)
      .def_readonly("pairs", &GroupConsistency::pairs)
      .def_readonly("motion_deg", &GroupConsistency::motion_deg)
      .def_readonly("angle_mismatch", &GroupConsistency::angle_mismatch)
      .def_readonly("invariant_noise_deg", &GroupConsistency::invariant_noise_deg)
      .def_readonly("fit_noise_deg", &GroupConsistency::fit_noise_deg)
      .def_readonly("fit_noise_ratio", &GroupConsistency::fit_noise_ratio)
      .def_readonly("length_ratio", &GroupConsistency::length_ratio)
      .def_readonly("motions_agree", &GroupConsistency::motions_agree)
      .def_readonly("fit_agrees", &GroupConsistency::fit_agrees)
      .def_readonly("lengths_agree", &GroupConsistency::lengths_agree)
      .def_readonly("answer_noise_deg", &GroupConsistency::answer_noise_deg)
      .def_readonly("answer_noise_ratio", &GroupConsistency::answer_noise_ratio)
      .def_readonly("answer_agrees", &GroupConsistency::answer_agrees);
  m.attr("MISLABEL_SCATTER") = kMislabelScatter;
  py::class_<Mislabel>(m, "Mislabel")
      .def_readonly("index", &Mislabel::index)
      .def_property_readonly(
          "label", [](const Mislabel& m) { return std::string(1, static_cast<char>(m.label)); })
      .def_readonly("rotation_deg", &Mislabel::rotation_deg)
      .def_readonly("translation", &Mislabel::translation);
  py::class_<DkOutcome>(m, "DkOutcome")
      .def_readonly("result", &DkOutcome::result)
      .def_property_readonly(
          "fixed", [](const DkOutcome& o) { return LockText(o.fixed); },
          "One character per measurement: 'A', 'B', 'C' or ' '.")
      .def_readonly("motions", &DkOutcome::motions)
      .def_readonly("groups", &DkOutcome::groups)
      .def_readonly("consistency", &DkOutcome::consistency)
      .def_readonly("mislabels", &DkOutcome::mislabels)
      .def_readonly("residuals", &DkOutcome::residuals)
      .def_readonly("message", &DkOutcome::message)
      .def_readonly("warnings", &DkOutcome::warnings)
      .def_readonly("solve_time_s", &DkOutcome::solve_time_s)
      .def_property_readonly("fields", &OutcomeFields,
                             "hybridreg.Registration's fields as a dict; dk: DkInfo's, its "
                             "groups and motion as field dicts (AxYbReport.fields, "
                             "GroupMotion's).");

  m.def(
      "solve_ax_yb",
      [](const Array& A, const Array& B, const AxYbOptions& options) {
        const ArrayView a = View(A), b = View(B);
        return Interruptible([&] { return RunAxYb(a, b, options); });
      },
      py::arg("A"), py::arg("B"), py::arg("options"),
      "The AX=YB pipeline: checks, solve, message and warnings.");
  m.def(
      "solve_dk",
      [](const Array& A, const Array& B, const Array& C,
         const std::optional<std::vector<std::string>>& fixed, const DkOptions& options) {
        const ArrayView a = View(A), b = View(B), c = View(C);
        return Interruptible([&] { return RunDk(a, b, c, fixed ? &*fixed : nullptr, options); });
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("fixed"), py::arg("options"),
      "The D-K pipeline: checks, lock groups (detected when fixed is None), their motion, "
      "solve, residuals, message and warnings.");
  m.def(
      "solve_dk_batch",
      [](const Array& A, const Array& B, const Array& C,
         const std::vector<std::vector<std::string>>& fixed, const DkOptions& options,
         int num_threads) {
        const ArrayView a = View(A), b = View(B), c = View(C);
        return Interruptible([&] { return RunDkBatch(a, b, c, fixed, options, num_threads); });
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("fixed"), py::arg("options"),
      py::arg("num_threads"),
      "solve_dk for each problem of (k, n, 4, 4) stacks (fixed: empty, or one label list per "
      "problem) on num_threads std::threads (0: hardware concurrency).");

  m.def(
      "check_consistency",
      [](const Array& A, const Array& B, const Array& C,
         const std::optional<std::vector<std::string>>& fixed) {
        const ArrayView a = View(A), b = View(B), c = View(C);
        return Interruptible([&] {
          const Problem problem = CheckProblem(a, b, c, fixed ? &*fixed : nullptr);
          return std::make_pair(
              CheckConsistency(problem.A, problem.B, problem.C, problem.fixed, nullptr),
              LockText(problem.fixed));
        });
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("fixed"),
      "The model-free consistency checks of each lock group (consistency.hpp), each group's "
      "A X = Y B fit solved here, and the labels used (detected when fixed is None).");
  m.def(
      "find_mislabels",
      [](const Array& A, const Array& B, const Array& C, const std::vector<std::string>& fixed) {
        const ArrayView a = View(A), b = View(B), c = View(C);
        return Interruptible([&] {
          const Problem problem = CheckProblem(a, b, c, &fixed);
          return FindMislabels(problem.A, problem.B, problem.C, problem.fixed);
        });
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("fixed"),
      "The measurements whose locked reading the data contradict (consistency.hpp).");
}

}  // namespace hybridreg::bindings
