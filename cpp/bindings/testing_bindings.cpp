// hybridreg._core._testing: the core's parts one at a time, for the tests
// (parity with the NumPy reference, Jacobians, backstop checks). Poses are
// taken as they are (shape checked only), so the parts' own checks are hit.

#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "common.hpp"
#include "hybridreg/ml.hpp"
#include "hybridreg/pn.hpp"
#include "hybridreg/residuals.hpp"
#include "hybridreg/se3.hpp"
#include "hybridreg/uncertainty.hpp"
#include "hybridreg/validate.hpp"

namespace hybridreg::bindings {
namespace {

Poses ToPoses(const Array& array, const char* name) {
  if (array.ndim() != 3 || array.shape(1) != 4 || array.shape(2) != 4) {
    throw std::invalid_argument(std::string("expected ") + name + " to have shape (n, 4, 4)");
  }
  Poses poses(static_cast<std::size_t>(array.shape(0)));
  for (std::size_t i = 0; i < poses.size(); ++i) {
    poses[i] =
        Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(array.data() + 16 * i);
  }
  return poses;
}

// One character per measurement: 'A', 'B', 'C' or ' ' (nothing locked), by
// the core's parser of the lock labels.
std::vector<Lock> ToLocks(const std::string& fixed) {
  std::vector<std::string> labels;
  for (char c : fixed) labels.emplace_back(1, c);
  return ParseLocks(labels, fixed.size());
}

// Binds name(A, B, C, X, Y, Z, options) (the poses named by `poses`, e.g.
// X0, Y0, Z0 for a start) as part(a, b, c, X, Y, Z, options), GIL released.
template <typename Options, typename Part>
void DefOnPoses(py::module_& m, const char* name, const char* const (&poses)[3], Part part,
                const char* doc) {
  m.def(
      name,
      [part](const Array& A, const Array& B, const Array& C, const Pose& X, const Pose& Y,
             const Pose& Z, const Options& options) {
        const Poses a = ToPoses(A, "A"), b = ToPoses(B, "B"), c = ToPoses(C, "C");
        py::gil_scoped_release release;
        return part(a, b, c, X, Y, Z, options);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg(poses[0]), py::arg(poses[1]),
      py::arg(poses[2]), py::arg("options"), doc);
}

constexpr const char* kStart[3] = {"X0", "Y0", "Z0"};
constexpr const char* kSolution[3] = {"X", "Y", "Z"};

}  // namespace

void RegisterTesting(py::module_& m) {
  DefOnPoses<PnOptions>(m, "solve_pn", kStart, SolvePn,
                        "One Levenberg-Marquardt PN solve (SolvePn).");
  m.def(
      "linearize_pn",
      [](const Array& A, const Array& B, const Array& C, const Pose& X, const Pose& Y,
         const Pose& Z, const PnOptions& options) {
        const Poses a = ToPoses(A, "A"), b = ToPoses(B, "B"), c = ToPoses(C, "C");
        PnLinearization lin;
        {
          py::gil_scoped_release release;
          lin = LinearizePn(a, b, c, X, Y, Z, options);
        }
        return py::make_tuple(lin.residuals, lin.jacobian, lin.curvature);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("X"), py::arg("Y"), py::arg("Z"),
      py::arg("options"),
      "PN residuals (12 n), their Jacobian (12 n x 18) as Ceres evaluates it, and the "
      "curvature term S (18 x 18).");
  DefOnPoses<PnRegistrationOptions>(m, "register_pn", kStart, hybridreg::RegisterPn,
                                    "RegisterPn from (X0, Y0, Z0).");
  m.def(
      "register_pn_multistart",
      [](const Array& A, const Array& B, const Array& C, const PnRegistrationOptions& options) {
        const Poses a = ToPoses(A, "A"), b = ToPoses(B, "B"), c = ToPoses(C, "C");
        py::gil_scoped_release release;
        return RegisterPnMultistart(a, b, c, options);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("options"), "RegisterPnMultistart.");
  m.def(
      "linearize_hybrid",
      [](const Array& A, const Array& B, const Array& C, const Pose& X, const Pose& Y,
         const Pose& Z, double w_rot, double w_trans) {
        const Poses a = ToPoses(A, "A"), b = ToPoses(B, "B"), c = ToPoses(C, "C");
        Linearization lin;
        {
          py::gil_scoped_release release;
          lin = LinearizeHybrid(a, b, c, X, Y, Z, w_rot, w_trans);
        }
        return py::make_tuple(lin.residuals, lin.jacobian);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("X"), py::arg("Y"), py::arg("Z"),
      py::arg("w_rot"), py::arg("w_trans"),
      "Weighted residuals (12 n) and their Jacobian in the README's tangent space.");
  m.def(
      "detect_gauges",
      [](const Array& A, const Array& B, const Array& C,
         const std::optional<std::vector<std::string>>& fixed) {
        const Poses a = ToPoses(A, "A"), b = ToPoses(B, "B"), c = ToPoses(C, "C");
        const std::vector<Lock> locks = fixed ? ParseLocks(*fixed, a.size()) : std::vector<Lock>{};
        py::list out;
        for (const Gauge& gauge : DetectGauges(a, b, c, locks)) {
          out.append(
              py::make_tuple(Name(gauge.kind), gauge.rotation_spread_deg, gauge.mean_rotation));
        }
        return out;
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("fixed") = py::none(),
      "(kind, rotation spread in degrees, mean rotation) of each purely translating stream, "
      "by the rotation spread alone when fixed (the lock labels) is None.");
  DefOnPoses<AnalysisOptions>(m, "fix_tool_gauge", kSolution, FixToolGauge, "FixToolGauge.");
  DefOnPoses<AnalysisOptions>(m, "analyze_solution", kSolution, AnalyzeSolution,
                              "AnalyzeSolution with the weights and sigmas given.");
  m.def(
      "solve_ml",
      [](const Array& A, const Array& B, const Array& C, const std::string& fixed, const Pose& X0,
         const Pose& Y0, const Pose& Z0, const MlOptions& options) {
        const Poses a = ToPoses(A, "A"), b = ToPoses(B, "B"), c = ToPoses(C, "C");
        const std::vector<Lock> locks = ToLocks(fixed);
        return Interruptible([&] { return SolveMl(a, b, c, locks, X0, Y0, Z0, options); });
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("fixed"), py::arg("X0"), py::arg("Y0"),
      py::arg("Z0"), py::arg_v("options", MlOptions(), "MlOptions()"),
      "Lock-structure maximum-likelihood solve of A_i X = Y B_i Z C_i from X0, Y0, Z0 (SolveMl).");
  m.def(
      "linearize_ml_chain",
      [](const Pose& A, const Pose& B, const Pose& C, const std::string& lock, const Pose& X,
         const Pose& Y, const Pose& Z, const Pose& group, bool autodiff) {
        const std::vector<Lock> locks = ToLocks(lock);
        if (locks.size() != 1) throw std::invalid_argument("lock must be one character");
        const MlChainLinearization l =
            LinearizeMlChain(A, B, C, locks[0], X, Y, Z, group, autodiff);
        return py::make_tuple(l.residual, l.jacobian_xyz, l.jacobian_group, l.reading);
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("lock"), py::arg("X"), py::arg("Y"),
      py::arg("Z"), py::arg("group"), py::arg("autodiff"),
      "(residual, d/dXYZ, d/dgroup, [d/dA, d/dB, d/dC]) of one ML chain residual.");
  m.def(
      "linearize_ml_prior",
      [](const Pose& reading, int stream, const Pose& group, bool autodiff) {
        const MlChainLinearization l = LinearizeMlPrior(reading, stream, group, autodiff);
        return py::make_tuple(l.residual, l.jacobian_group, l.reading[stream]);
      },
      py::arg("reading"), py::arg("stream"), py::arg("group"), py::arg("autodiff"),
      "(residual, d/dgroup, d/dreading) of the ML prior of a locked reading of stream 0, 1 or 2.");
  m.def(
      "project_to_rotation",
      [](const Eigen::Matrix3d& M, bool svd) {
        return svd ? ProjectToRotation(M, nullptr) : ProjectToRotation(M);
      },
      py::arg("M"), py::arg("svd"),
      "Closest rotation (det +1) to a 3x3 matrix: the core's helper, or its SVD path.");
}

}  // namespace hybridreg::bindings
