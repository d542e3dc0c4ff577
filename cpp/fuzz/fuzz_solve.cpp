// libFuzzer target of the core's entry point: bytes -> (A, B, C, locks, options) ->
// the pipeline RunDk or RunPn (validation, groups, D-K, PN or ML, gauge, analysis).
// The promise under test: bad input throws std::invalid_argument that does not blame the
// solver's own X, Y, Z; anything else ends in finite X, Y, Z (PN: or converged == false).
// A crash, a sanitizer report, another exception type, a refusal of X, Y or Z or a
// non-finite answer is a finding (__builtin_trap).
//
// Built by CMake with -DHYBRIDREG_FUZZ=ON and clang (`make fuzz`). Only Solve() below
// names the solvers, so switching to another entry point touches that function alone.
// cpp/fuzz/make_seeds.py writes inputs in the byte layout of ReadProblem.

#include <glog/logging.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "hybridreg/model.hpp"
#include "hybridreg/pipeline.hpp"

namespace {

using hybridreg::Lock;
using hybridreg::Pose;
using hybridreg::Poses;

// Small problems and few iterations keep an execution around a millisecond (make fuzz:
// 10^6 of them); the code paths are those of any n.
constexpr int kMaxMeasurements = 12;

// Little-endian values from the front of the input; zeros once it is used up.
class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  template <typename T>
  T Next() {
    T value{};
    const std::size_t n = pos_ + sizeof(T) <= size_ ? sizeof(T) : size_ - pos_;
    std::memcpy(&value, data_ + pos_, n);
    pos_ += n;
    return value;
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

// kind 0: 16 arbitrary doubles; else a unit quaternion from 4 int16 and a translation of
// 3 int16 / 10 (kind 1: 3 arbitrary doubles); kind 2 nudges one entry off the rotation.
Pose ReadPose(Reader& in) {
  const int kind = in.Next<std::uint8_t>() % 8;
  Pose pose = Pose::Identity();
  if (kind == 0) {
    for (int k = 0; k < 16; ++k) pose(k / 4, k % 4) = in.Next<double>();
    return pose;
  }
  Eigen::Quaterniond q;
  for (int k = 0; k < 4; ++k) q.coeffs()[k] = in.Next<std::int16_t>() / 32768.0;
  if (q.norm() > 0.0) pose.topLeftCorner<3, 3>() = q.normalized().toRotationMatrix();
  for (int k = 0; k < 3; ++k) {
    pose(k, 3) = kind == 1 ? in.Next<double>() : in.Next<std::int16_t>() / 10.0;
  }
  if (kind == 2)
    pose(in.Next<std::uint8_t>() % 4, in.Next<std::uint8_t>() % 4) += in.Next<double>();
  return pose;
}

struct Problem {
  Poses A, B, C;
  std::vector<Lock> locks;
  bool detect_groups = false;
  bool pn = false;  // RunPn, else RunDk (RunPn's D-K start runs RunDk's solver too)
  hybridreg::PnPipelineOptions pipeline;
};

// Measurements of a lock group repeat the locked pose, and A can be made consistent with a
// ground truth (A = Y B Z C X^-1), so that inputs get past validation and the group checks.
Problem ReadProblem(Reader& in) {
  Problem p;
  const int n = in.Next<std::uint8_t>() % (kMaxMeasurements + 1);
  const std::uint8_t flags = in.Next<std::uint8_t>();
  const std::uint8_t options = in.Next<std::uint8_t>();
  p.detect_groups = flags & 4;
  p.pipeline.ml = flags & 8;
  p.pipeline.init = flags & 16 ? hybridreg::PnInit::kMultistart : hybridreg::PnInit::kDk;
  p.pn = options & 64;
  p.pipeline.registration.multistart.max_starts = 2;
  p.pipeline.ml_options.max_iterations = 1 + (options >> 3) % 4;
  constexpr hybridreg::GaugeRule kRules[] = {
      hybridreg::GaugeRule::kMinimumNorm, hybridreg::GaugeRule::kKeep,
      hybridreg::GaugeRule::kPriorX, hybridreg::GaugeRule::kPriorZ};
  p.pipeline.gauge_rule = kRules[(flags >> 5) % 4];
  hybridreg::PnRegistrationOptions& o = p.pipeline.registration;
  o.weighting = options & 1 ? hybridreg::PnWeighting::kFixed : hybridreg::PnWeighting::kAuto;
  constexpr hybridreg::PnLoss kLosses[] = {hybridreg::PnLoss::kNone, hybridreg::PnLoss::kHuber,
                                           hybridreg::PnLoss::kCauchy, hybridreg::PnLoss::kSoftL1};
  o.solve.loss = kLosses[(options >> 1) % 4];
  o.solve.max_iterations = (options >> 3) % 8;
  o.max_reweightings = options >> 7;  // 0 or 1
  const Pose X = ReadPose(in), Y = ReadPose(in), Z = ReadPose(in);
  const Pose locked_A = ReadPose(in), locked_B = ReadPose(in), locked_C = ReadPose(in);
  constexpr Lock kLocks[] = {Lock::kNone, Lock::kA, Lock::kB, Lock::kC};
  for (int i = 0; i < n; ++i) {
    const Lock lock = kLocks[in.Next<std::uint8_t>() % 4];
    p.locks.push_back(lock);
    p.B.push_back(lock == Lock::kB ? locked_B : ReadPose(in));
    p.C.push_back(lock == Lock::kC ? locked_C : ReadPose(in));
    const bool consistent = (flags & 1) && lock != Lock::kA;
    p.A.push_back(consistent         ? Pose(Y * p.B.back() * Z * p.C.back() * hybridreg::Invert(X))
                  : lock == Lock::kA ? locked_A
                                     : ReadPose(in));
  }
  if ((flags & 2) && !p.A.empty()) p.A.pop_back();  // unequal lengths
  // ML: estimating the noise (the default, flags & 128) costs most of an execution, so the
  // rest of ML is fuzzed fast with noise given per stream (deg, length units) at the end.
  p.pipeline.ml_options.noise_given = !(flags & 128);
  for (hybridreg::StreamNoise& noise : p.pipeline.ml_options.noise) {
    noise.rotation_deg = in.Next<std::uint8_t>() / 64.0;
    noise.translation = in.Next<std::uint8_t>() / 16.0;
  }
  // Then a byte: its low 6 bits scatter the locked readings about the locked pose by up to
  // that many 1e-4 rad and 1e-3 length units (0, or an input that ends before it: they
  // repeat it exactly), so that ML sees groups with and without scatter; its top 2 bits
  // pick ML's loss (0 and 3 the default kAuto, whose outlier screen can refit 6 times).
  const std::uint8_t last = in.Next<std::uint8_t>();
  constexpr hybridreg::MlLoss kMlLosses[] = {hybridreg::MlLoss::kAuto, hybridreg::MlLoss::kNone,
                                             hybridreg::MlLoss::kCauchy, hybridreg::MlLoss::kAuto};
  p.pipeline.ml_options.loss = kMlLosses[last >> 6];
  const double scatter = (last & 63) * 1e-4;
  for (int i = 0; scatter > 0.0 && i < static_cast<int>(p.locks.size()); ++i) {
    Poses* stream = p.locks[i] == Lock::kA   ? &p.A
                    : p.locks[i] == Lock::kB ? &p.B
                    : p.locks[i] == Lock::kC ? &p.C
                                             : nullptr;
    if (stream == nullptr || i >= static_cast<int>(stream->size())) continue;
    const Eigen::Vector3d direction(std::sin(i + 1.0), std::cos(2.0 * i + 1.0), std::sin(3.0 * i));
    Pose& reading = (*stream)[i];
    reading.topLeftCorner<3, 3>() =
        reading.topLeftCorner<3, 3>() * hybridreg::Exp(scatter * direction);
    reading.topRightCorner<3, 1>() += 10.0 * scatter * direction;
  }
  return p;
}

bool Finite(const Pose& X, const Pose& Y, const Pose& Z) {
  return X.allFinite() && Y.allFinite() && Z.allFinite();
}

// The poses as the caller's C-contiguous (n, 4, 4) float64 array.
struct Array {
  std::vector<double> values;
  hybridreg::ArrayView view;
  explicit Array(const Poses& poses) {
    for (const Pose& pose : poses) {
      for (int k = 0; k < 16; ++k) values.push_back(pose(k / 4, k % 4));
    }
    view = {values.data(), {static_cast<std::ptrdiff_t>(poses.size()), 4, 4}};
  }
};

std::vector<std::string> Labels(const std::vector<Lock>& locks) {
  std::vector<std::string> labels;
  for (const Lock lock : locks) {
    labels.push_back(lock == Lock::kA ? "A" : lock == Lock::kB ? "B" : lock == Lock::kC ? "C" : "");
  }
  return labels;
}

// The inputs are A, B, C and the labels: a refusal that names X, Y or Z ("X[0]: ...")
// refuses the solver's own answer.
void CheckRefusal(const std::invalid_argument& error) {
  const char first = error.what()[0];
  if ((first == 'X' || first == 'Y' || first == 'Z') && error.what()[1] == '[') __builtin_trap();
}

// The pipelines behind solve_dk and solve_pn, as the bindings call them.
void Solve(const Problem& p) {
  const Array A(p.A), B(p.B), C(p.C);
  const std::vector<std::string> labels = Labels(p.locks);
  const std::vector<std::string>* given = p.detect_groups ? nullptr : &labels;
  try {
    if (p.pn) {
      const hybridreg::PnOutcome pn = hybridreg::RunPn(A.view, B.view, C.view, given, p.pipeline);
      if (pn.registration.converged && !Finite(pn.X, pn.Y, pn.Z)) __builtin_trap();
    } else {
      const hybridreg::DkOutcome dk = hybridreg::RunDk(A.view, B.view, C.view, given, {});
      if (!Finite(dk.result.X, dk.result.Y, dk.result.Z)) __builtin_trap();
    }
  } catch (const std::invalid_argument& error) {
    CheckRefusal(error);
  }
}

}  // namespace

// Ceres logs each failed solve through glog; the Python module silences it the same way.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  FLAGS_minloglevel = 3;
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader in(data, size);
  Solve(ReadProblem(in));
  return 0;
}
