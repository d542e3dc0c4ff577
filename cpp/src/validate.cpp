#include "hybridreg/validate.hpp"
#include "hybridreg/interrupt.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string_view>

namespace hybridreg {
namespace {

std::string ListRepr(const double* values, int count) {
  std::string out = "[";
  for (int k = 0; k < count; ++k) out += (k ? ", " : "") + FloatRepr(values[k]);
  return out + "]";
}

// Python's poses[i].tolist().
std::string PoseRepr(const Pose& pose) {
  std::string out = "[";
  for (int r = 0; r < 4; ++r) {
    const Eigen::RowVector4d row = pose.row(r);
    out += (r ? ", " : "") + ListRepr(row.data(), 4);
  }
  return out + "]";
}

}  // namespace

std::string FloatRepr(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0.0 ? "inf" : "-inf";
  if (value == 0.0) return std::signbit(value) ? "-0.0" : "0.0";
  // The shortest digits that read back as value, placed as Python's repr
  // places them: positional for decimal exponents -4 .. 15, else scientific.
  char buffer[40];
  int precision = 1;
  for (; precision < 17; ++precision) {
    std::snprintf(buffer, sizeof(buffer), "%.*e", precision - 1, value);
    if (std::strtod(buffer, nullptr) == value) break;
  }
  std::snprintf(buffer, sizeof(buffer), "%.*e", precision - 1, value);
  const std::string text = buffer;
  const std::size_t e = text.find('e');
  const int exponent = std::atoi(text.c_str() + e + 1);
  const bool negative = text[0] == '-';
  std::string digits;
  for (std::size_t k = negative ? 1 : 0; k < e; ++k) {
    if (text[k] != '.') digits += text[k];
  }
  std::string out = negative ? "-" : "";
  if (exponent < -4 || exponent >= 16) {
    out += digits.substr(0, 1);
    if (digits.size() > 1) out += "." + digits.substr(1);
    char tail[8];
    std::snprintf(tail, sizeof(tail), "e%c%02d", exponent < 0 ? '-' : '+', std::abs(exponent));
    return out + tail;
  }
  if (exponent < 0) return out + "0." + std::string(-exponent - 1, '0') + digits;
  const std::size_t whole = static_cast<std::size_t>(exponent) + 1;
  if (digits.size() <= whole) return out + digits + std::string(whole - digits.size(), '0') + ".0";
  return out + digits.substr(0, whole) + "." + digits.substr(whole);
}

std::string ShapeRepr(const std::vector<std::ptrdiff_t>& shape) {
  std::string out = "(";
  for (std::size_t k = 0; k < shape.size(); ++k) {
    out += (k ? ", " : "") + std::to_string(shape[k]);
  }
  return out + (shape.size() == 1 ? ",)" : ")");
}

std::string FormatG(double value, int precision) {
  // std::to_chars writes what printf's %.*g would (C++17 [charconv]), several
  // times faster; the D-K messages format a dozen numbers per solve.
  char buffer[40];
  const auto end = std::to_chars(buffer, buffer + sizeof(buffer), value, std::chars_format::general,
                                 precision < 0 ? 6 : precision);
  return std::string(buffer, end.ptr);
}

std::string FormatIndices(const std::vector<int>& indices) {
  std::string out;
  std::size_t i = 0;
  while (i < indices.size()) {
    std::size_t j = i;
    while (j + 1 < indices.size() && indices[j + 1] == indices[j] + 1) ++j;
    if (!out.empty()) out += ", ";
    out += std::to_string(indices[i]);
    if (j > i) out += "-" + std::to_string(indices[j]);
    i = j + 1;
  }
  return out;
}

namespace {

// max |R^T R - I|, from the six distinct entries of the symmetric R^T R. An
// overflow makes a diagonal entry infinite.
double OrthonormalityDeviation(const Eigen::Matrix3d& r) {
  const Eigen::Array3d diagonal = r.colwise().squaredNorm().transpose().array() - 1.0;
  const Eigen::Array3d off(r.col(0).dot(r.col(1)), r.col(0).dot(r.col(2)), r.col(1).dot(r.col(2)));
  return std::max(diagonal.abs().maxCoeff(), off.abs().maxCoeff());
}

}  // namespace

// Each test runs over every pose before the next, and names the worst pose,
// so that the first fault a user sees is the most basic one.
void ValidatePoses(const std::string& name, const Poses& poses) {
  const auto where = [&](std::size_t i) { return name + "[" + std::to_string(i) + "]: "; };
  // One pass measures every test; they are then judged in order (a
  // non-finite pose, the first test, at once). The worst pose is the first
  // with the largest value, as numpy's argmax picks it.
  struct Worst {
    std::size_t index = 0;
    double value = -1.0;
    void Update(std::size_t i, double v) {
      if (i == 0 || v > value) {
        index = i;
        value = v;
      }
    }
  } size, row, ortho;
  std::size_t reflection = poses.size();
  for (std::size_t i = 0; i < poses.size(); ++i) {
    CheckInterrupt();
    const Pose& pose = poses[i];
    if (!pose.allFinite()) {
      throw std::invalid_argument(where(i) + "entries must be finite, got " + PoseRepr(pose));
    }
    size.Update(i, pose.topRightCorner<3, 1>().cwiseAbs().maxCoeff());
    row.Update(i, (pose.row(3) - Eigen::RowVector4d(0.0, 0.0, 0.0, 1.0)).cwiseAbs().maxCoeff());
    const Eigen::Matrix3d rotation = pose.topLeftCorner<3, 3>();
    const double deviation = OrthonormalityDeviation(rotation);
    ortho.Update(i, std::isfinite(deviation) ? deviation : HUGE_VAL);  // huge entries overflow
    if (reflection == poses.size() && rotation.determinant() < 0.0) reflection = i;
  }
  if (poses.empty()) return;
  if (size.value > kMaxTranslation) {
    const Eigen::Vector3d t = poses[size.index].topRightCorner<3, 1>();
    throw std::invalid_argument(where(size.index) + "translation " + ListRepr(t.data(), 3) +
                                " exceeds " + FormatG(kMaxTranslation) + " in magnitude");
  }
  if (row.value > kLastRowTolerance) {
    const Eigen::RowVector4d last = poses[row.index].row(3);
    throw std::invalid_argument(where(row.index) + "last row must be 0 0 0 1, got " +
                                FormatG(last(0)) + " " + FormatG(last(1)) + " " + FormatG(last(2)) +
                                " " + FormatG(last(3)));
  }
  if (ortho.value > kOrthonormalTolerance) {
    throw std::invalid_argument(
        where(ortho.index) + "rotation block is not orthonormal (max |R^T R - I| = " +
        FormatG(ortho.value, 3) + " > " + FormatG(kOrthonormalTolerance) + ")");
  }
  if (reflection < poses.size()) {
    throw std::invalid_argument(where(reflection) + "rotation block has det -1 (a reflection)");
  }
}

Poses CheckPoses(const std::string& name, const ArrayView& array) {
  const auto& shape = array.shape;
  if (shape.size() != 3 || shape[1] != 4 || shape[2] != 4) {
    throw std::invalid_argument("expected " + name + " to have shape (n, 4, 4), got " +
                                ShapeRepr(shape));
  }
  if (shape[0] == 0) {
    throw std::invalid_argument(name + ": no measurements (shape " + ShapeRepr(shape) + ")");
  }
  Poses poses(static_cast<std::size_t>(shape[0]));
  for (std::size_t i = 0; i < poses.size(); ++i) {
    CheckInterrupt();
    // Row-major 4x4 blocks into Eigen's column-major poses.
    poses[i] = Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(array.data + 16 * i);
  }
  ValidatePoses(name, poses);
  return poses;
}

Pose CheckPose(const std::string& name, const ArrayView& array) {
  if (array.shape != std::vector<std::ptrdiff_t>{4, 4}) {
    throw std::invalid_argument("expected " + name + " to have shape (4, 4), got " +
                                ShapeRepr(array.shape));
  }
  const Poses pose{Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(array.data)};
  ValidatePoses(name, pose);
  return pose[0];
}

void ValidateSameLength(const Poses& A, const Poses& B, const Poses& C) {
  if (A.size() != B.size() || A.size() != C.size()) {
    throw std::invalid_argument("A, B and C must have the same number of measurements, got " +
                                std::to_string(A.size()) + ", " + std::to_string(B.size()) + ", " +
                                std::to_string(C.size()));
  }
}

std::vector<Lock> ParseLocks(const std::vector<std::string>& labels, std::size_t n) {
  if (labels.size() != n) {
    throw std::invalid_argument("fixed: expected " + std::to_string(n) +
                                " labels (one per measurement), got " +
                                std::to_string(labels.size()));
  }
  std::vector<Lock> locks(n, Lock::kNone);
  constexpr std::string_view kSpace = " \t\n\r\f\v";
  for (std::size_t i = 0; i < n; ++i) {
    // A view, not a trimmed copy (the copies made this parse 3 % of the D-K pipeline).
    std::string_view text = labels[i];
    const std::size_t first = text.find_first_not_of(kSpace);
    text = first == std::string_view::npos
               ? std::string_view()
               : text.substr(first, text.find_last_not_of(kSpace) - first + 1);
    if (text == "A" || text == "a") {
      locks[i] = Lock::kA;
    } else if (text == "B" || text == "b") {
      locks[i] = Lock::kB;
    } else if (text == "C" || text == "c") {
      locks[i] = Lock::kC;
    } else if (!text.empty()) {
      throw std::invalid_argument("fixed[" + std::to_string(i) +
                                  "]: expected 'A', 'B', 'C' or '', got '" + labels[i] + "'");
    }
  }
  return locks;
}

}  // namespace hybridreg
