// Bindings of the ML estimator (hybridreg/ml.hpp): RegisterMl adds
// _core.MlOptions, _core.MlResult, _core.StreamNoise and _core.solve_ml.

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <stdexcept>
#include <string>

#include "common.hpp"
#include "hybridreg/ml.hpp"

namespace py = pybind11;

namespace {

using PoseArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

hybridreg::Poses ToMlPoses(const PoseArray& array, const char* name) {
  if (array.ndim() != 3 || array.shape(1) != 4 || array.shape(2) != 4) {
    throw std::invalid_argument(std::string("expected ") + name + " to have shape (n, 4, 4)");
  }
  const auto view = array.unchecked<3>();
  hybridreg::Poses poses(static_cast<size_t>(view.shape(0)));
  for (py::ssize_t i = 0; i < view.shape(0); ++i) {
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) poses[i](r, c) = view(i, r, c);
    }
  }
  return poses;
}

// One character per measurement: 'A', 'B', 'C' or ' ' (nothing locked).
std::vector<hybridreg::Lock> ToMlLocks(const std::string& fixed) {
  std::vector<hybridreg::Lock> locks;
  for (size_t i = 0; i < fixed.size(); ++i) {
    switch (fixed[i]) {
      case 'A':
        locks.push_back(hybridreg::Lock::kA);
        break;
      case 'B':
        locks.push_back(hybridreg::Lock::kB);
        break;
      case 'C':
        locks.push_back(hybridreg::Lock::kC);
        break;
      case ' ':
        locks.push_back(hybridreg::Lock::kNone);
        break;
      default:
        throw std::invalid_argument("fixed[" + std::to_string(i) +
                                    "]: expected 'A', 'B', 'C' or ' ', got '" +
                                    std::string(1, fixed[i]) + "'");
    }
  }
  return locks;
}

}  // namespace

namespace hybridreg::bindings {

void RegisterMl(py::module_& m) {
  using hybridreg::MlOptions;
  using hybridreg::MlResult;
  using hybridreg::StreamNoise;

  py::enum_<hybridreg::MlNoiseModel>(m, "MlNoiseModel")
      .value("absolute", hybridreg::MlNoiseModel::kAbsolute)
      .value("relative", hybridreg::MlNoiseModel::kRelative);
  py::enum_<hybridreg::MlLoss>(m, "MlLoss")
      .value("auto", hybridreg::MlLoss::kAuto)
      .value("none", hybridreg::MlLoss::kNone)
      .value("cauchy", hybridreg::MlLoss::kCauchy);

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

  m.def(
      "linearize_ml_chain",
      [](const Eigen::Matrix4d& A, const Eigen::Matrix4d& B, const Eigen::Matrix4d& C,
         const std::string& lock, const Eigen::Matrix4d& X, const Eigen::Matrix4d& Y,
         const Eigen::Matrix4d& Z, const Eigen::Matrix4d& group, bool autodiff) {
        const std::vector<hybridreg::Lock> locks = ToMlLocks(lock);
        if (locks.size() != 1) throw std::invalid_argument("lock must be one character");
        const hybridreg::MlChainLinearization l =
            hybridreg::LinearizeMlChain(A, B, C, locks[0], X, Y, Z, group, autodiff);
        return py::make_tuple(l.residual, l.jacobian_xyz, l.jacobian_group, l.reading);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("lock"), py::arg("X"), py::arg("Y"),
      py::arg("Z"), py::arg("group"), py::arg("autodiff"),
      "(residual, d/dXYZ, d/dgroup, [d/dA, d/dB, d/dC]) of one ML chain residual.");

  m.def(
      "linearize_ml_prior",
      [](const Eigen::Matrix4d& reading, int stream, const Eigen::Matrix4d& group, bool autodiff) {
        const hybridreg::MlChainLinearization l =
            hybridreg::LinearizeMlPrior(reading, stream, group, autodiff);
        return py::make_tuple(l.residual, l.jacobian_group, l.reading[stream]);
      },
      py::arg("reading"), py::arg("stream"), py::arg("group"), py::arg("autodiff"),
      "(residual, d/dgroup, d/dreading) of the ML prior of a locked reading of stream 0, 1 or 2.");

  m.def(
      "solve_ml",
      [](const PoseArray& A, const PoseArray& B, const PoseArray& C, const std::string& fixed,
         const Eigen::Matrix4d& X0, const Eigen::Matrix4d& Y0, const Eigen::Matrix4d& Z0,
         const MlOptions& options) {
        const hybridreg::Poses a = ToMlPoses(A, "A");
        const hybridreg::Poses b = ToMlPoses(B, "B");
        const hybridreg::Poses c = ToMlPoses(C, "C");
        const std::vector<hybridreg::Lock> locks = ToMlLocks(fixed);
        return hybridreg::bindings::Interruptible(
            [&] { return hybridreg::SolveMl(a, b, c, locks, X0, Y0, Z0, options); });
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("fixed"), py::arg("X0"), py::arg("Y0"),
      py::arg("Z0"), py::arg_v("options", MlOptions(), "MlOptions()"),
      "Lock-structure maximum-likelihood solve of A_i X = Y B_i Z C_i from X0, Y0, Z0.");
}

}  // namespace hybridreg::bindings
