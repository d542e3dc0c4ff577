// Two devices, hand-eye A X = Y B (hand_eye.hpp): options, result and the pipeline.

#include "common.hpp"
#include "hybridreg/hand_eye.hpp"

namespace hybridreg::bindings {

void RegisterHandEye(py::module_& m) {
  py::class_<HandEyeOptions>(m, "HandEyeOptions")
      .def(py::init<>())
      .def_readwrite("closed_form", &HandEyeOptions::closed_form)
      .def_readwrite("refine", &HandEyeOptions::refine)
      .def_readwrite("max_iterations", &HandEyeOptions::max_iterations)
      .def_readwrite("max_weight_passes", &HandEyeOptions::max_weight_passes);
  py::class_<HandEyeResult>(m, "HandEyeResult")
      .def_readonly("X", &HandEyeResult::X)
      .def_readonly("Y", &HandEyeResult::Y)
      .def_readonly("refined", &HandEyeResult::refined)
      .def_readonly("converged", &HandEyeResult::converged)
      .def_readonly("iterations", &HandEyeResult::iterations)
      .def_readonly("rotation_noise_deg", &HandEyeResult::rotation_noise_deg)
      .def_readonly("translation_noise", &HandEyeResult::translation_noise)
      .def_readonly("covariance", &HandEyeResult::covariance)
      .def_readonly("covariance_ok", &HandEyeResult::covariance_ok);
  py::class_<HandEyeOutcome>(m, "HandEyeOutcome")
      .def_readonly("closed_form", &HandEyeOutcome::closed_form)
      .def_readonly("result", &HandEyeOutcome::result)
      .def_readonly("residuals", &HandEyeOutcome::residuals)
      .def_readonly("consistency", &HandEyeOutcome::consistency)
      .def_readonly("message", &HandEyeOutcome::message)
      .def_readonly("warnings", &HandEyeOutcome::warnings)
      .def_readonly("solve_time_s", &HandEyeOutcome::solve_time_s);
  m.def(
      "solve_hand_eye",
      [](const Array& A, const Array& B, const HandEyeOptions& options) {
        const ArrayView a = View(A), b = View(B);
        return Interruptible([&] { return RunHandEye(a, b, options); });
      },
      py::arg("A"), py::arg("B"), py::arg("options"),
      "Hand-eye A X = Y B: checks, closed form, the data's consistency, the weighted fit, "
      "its covariance, residuals, message and warnings.");
}

}  // namespace hybridreg::bindings
