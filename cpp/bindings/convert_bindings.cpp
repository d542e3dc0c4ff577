// Rotation conversions on stacks: (n, 3, 3) matrices, (n, 4) quaternions
// (w, x, y, z), (n, 3) rotation vectors and axes, (n,) angles. Python
// reshapes other leading dimensions to these.

#include <stdexcept>
#include <string>

#include "common.hpp"
#include "hybridreg/convert.hpp"
#include "hybridreg/pipeline.hpp"

namespace hybridreg::bindings {
namespace {

using RowMatrix3d = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

void ExpectShape(const Array& array, const char* name, std::initializer_list<py::ssize_t> tail) {
  bool ok = array.ndim() == static_cast<py::ssize_t>(tail.size()) + 1;
  py::ssize_t axis = 1;
  for (py::ssize_t size : tail) ok = ok && array.shape(axis++) == size;
  if (!ok) throw std::invalid_argument(std::string(name) + ": unexpected shape");
}

RotationStack ToRotations(const Array& array, const char* name) {
  ExpectShape(array, name, {3, 3});
  RotationStack out(static_cast<std::size_t>(array.shape(0)));
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i] = Eigen::Map<const RowMatrix3d>(array.data() + 9 * i);
  }
  return out;
}

py::array_t<double> FromRotations(const RotationStack& rotations) {
  py::array_t<double> out(
      {static_cast<py::ssize_t>(rotations.size()), py::ssize_t{3}, py::ssize_t{3}});
  double* data = out.mutable_data();
  for (std::size_t i = 0; i < rotations.size(); ++i) {
    Eigen::Map<RowMatrix3d>(data + 9 * i) = rotations[i];
  }
  return out;
}

template <int Columns>
Eigen::Matrix<double, Eigen::Dynamic, Columns, Eigen::RowMajor> ToRows(const Array& array,
                                                                       const char* name) {
  ExpectShape(array, name, {Columns});
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Columns, Eigen::RowMajor>>(
      array.data(), array.shape(0), Columns);
}

py::array_t<double> FromPoses(const Poses& poses) {
  py::array_t<double> out({static_cast<py::ssize_t>(poses.size()), py::ssize_t{4}, py::ssize_t{4}});
  double* data = out.mutable_data();
  for (std::size_t i = 0; i < poses.size(); ++i) {
    Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(data + 16 * i) = poses[i];
  }
  return out;
}

Eigen::ArrayXd ToFlat(const Array& array) {
  return Eigen::Map<const Eigen::ArrayXd>(array.data(), array.size());
}

}  // namespace

void RegisterConvert(py::module_& m) {
  m.def("format_indices", &FormatIndices, py::arg("indices"),
        "Sorted indices as runs, e.g. '0-9, 12, 15-17' (as the core's messages write them).");
  m.def(
      "check_poses",
      [](const std::string& name, const Array& poses) {
        return FromPoses(CheckPoses(name, View(poses)));
      },
      py::arg("name"), py::arg("poses"),
      "A checked (n, 4, 4) copy of poses; messages name them `name`.");
  m.def(
      "check_measurements",
      [](const Array& A, const Array& B, const Array& C,
         const std::optional<std::vector<std::string>>& fixed, bool detect) {
        const ArrayView a = View(A), b = View(B), c = View(C);
        // Interruptible: the checks and the group detection of a large file take seconds.
        const Problem problem = Interruptible([&] {
          if (fixed || detect) return CheckProblem(a, b, c, fixed ? &*fixed : nullptr);
          Problem checked{CheckPoses("A", a), CheckPoses("B", b), CheckPoses("C", c), {}};
          ValidateSameLength(checked.A, checked.B, checked.C);
          checked.fixed.assign(checked.A.size(), Lock::kNone);
          return checked;
        });
        return py::make_tuple(FromPoses(problem.A), FromPoses(problem.B), FromPoses(problem.C),
                              LockText(problem.fixed));
      },
      py::arg("A"), py::arg("B"), py::arg("C"), py::arg("fixed"), py::arg("detect"),
      "The checks of every solve: checked (n, 4, 4) copies of A, B, C and the labels (one "
      "character per measurement, ' ' for none; detected when fixed is None and detect).");
  m.def(
      "matrix_to_quaternion",
      [](const Array& R) { return MatrixToQuaternion(ToRotations(R, "R")); }, py::arg("R"),
      "Unit quaternions (w, x, y, z), w >= 0, of (n, 3, 3) rotations (Shepperd).");
  m.def(
      "quaternion_to_matrix",
      [](const Array& q) { return FromRotations(QuaternionToMatrix(ToRows<4>(q, "q"))); },
      py::arg("q"), "Rotations (n, 3, 3) of (n, 4) quaternions (w, x, y, z).");
  m.def(
      "rotation_vector_to_matrix",
      [](const Array& v) { return FromRotations(RotationVectorToMatrix(ToRows<3>(v, "v"))); },
      py::arg("v"), "Rotations (n, 3, 3) of (n, 3) rotation vectors in radians (Rodrigues).");
  m.def(
      "matrix_to_angle_axis",
      [](const Array& R) {
        Eigen::VectorXd angles;
        VectorRows axes;
        MatrixToAngleAxis(ToRotations(R, "R"), &angles, &axes);
        return py::make_tuple(angles, axes);
      },
      py::arg("R"), "Angles (n,) in [0, pi] and unit axes (n, 3) of (n, 3, 3) rotations.");
  m.def(
      "rotation_angles_deg",
      [](const Array& R0, const Array& R) {
        return RotationAnglesDeg(ToRotations(R0, "R0"), ToRotations(R, "R"));
      },
      py::arg("R0"), py::arg("R"),
      "Geodesic angles (degrees) between R0[k] and R[k] ((1, 3, 3) stacks broadcast).");
  m.def(
      "frobenius_to_deg", [](const Array& r) { return FrobeniusToDeg(ToFlat(r)); }, py::arg("r"),
      "||R_1 - R_2||_F as the angle between the rotations, degrees (flat).");
  m.def(
      "deg_to_frobenius", [](const Array& deg) { return DegToFrobenius(ToFlat(deg)); },
      py::arg("deg"), "The inverse of frobenius_to_deg (flat).");
}

}  // namespace hybridreg::bindings
