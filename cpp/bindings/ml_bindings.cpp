// Bindings of the ML estimator's types (hybridreg/ml.hpp): RegisterMl adds
// _core.MlNoiseModel, MlLoss, StreamNoise, MlOptions and MlResult (its solve
// alone is _core._testing.solve_ml; the public path is the pipeline's).

#include "common.hpp"
#include "hybridreg/ml.hpp"

namespace hybridreg::bindings {

void RegisterMl(py::module_& m) {
  BindEnum<MlNoiseModel>(m, "MlNoiseModel");
  BindEnum<MlLoss>(m, "MlLoss");

  py::class_<StreamNoise>(m, "StreamNoise")
      .def(py::init<>())
      .def(py::init([](double rotation_deg, double translation, double proportion) {
             return StreamNoise{rotation_deg, translation, proportion};
           }),
           py::arg("rotation_deg") = 0.0, py::arg("translation") = 0.0, py::arg("proportion") = 0.0)
      .def_readwrite("rotation_deg", &StreamNoise::rotation_deg)
      .def_readwrite("translation", &StreamNoise::translation)
      .def_readwrite("proportion", &StreamNoise::proportion);

  py::class_<MlOptions>(m, "MlOptions")
      .def(py::init<>())
      .def_readwrite("noise_model", &MlOptions::noise_model)
      .def_readwrite("noise_given", &MlOptions::noise_given)
      .def_readwrite("noise", &MlOptions::noise)
      .def_readwrite("loss", &MlOptions::loss)
      .def_readwrite("loss_scale", &MlOptions::loss_scale)
      .def_readwrite("max_iterations", &MlOptions::max_iterations);

  py::class_<MlResult>(m, "MlResult")
      .def_readonly("X", &MlResult::X)
      .def_readonly("Y", &MlResult::Y)
      .def_readonly("Z", &MlResult::Z)
      .def_readonly("group_labels", &MlResult::group_labels)
      .def_readonly("group_poses", &MlResult::group_poses)
      .def_readonly("noise", &MlResult::noise)
      .def_readonly("noise_floored", &MlResult::noise_floored)
      .def_readonly("repeated", &MlResult::repeated)
      .def_readonly("covariance", &MlResult::covariance)
      .def_readonly("test_statistic", &MlResult::test_statistic)
      .def_readonly("test_dof", &MlResult::test_dof)
      .def_readonly("outliers", &MlResult::outliers)
      .def_readonly("robust", &MlResult::robust)
      .def_readonly("converged", &MlResult::converged)
      .def_readonly("iterations", &MlResult::iterations)
      .def_readonly("solves", &MlResult::solves)
      .def_readonly("noise_iterations", &MlResult::noise_iterations)
      .def_readonly("objective", &MlResult::objective)
      .def_readonly("message", &MlResult::message);
}

}  // namespace hybridreg::bindings
