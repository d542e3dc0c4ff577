#include "hybridreg/simulate.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "hybridreg/model.hpp"

namespace hybridreg {
namespace {

constexpr double kRadiansPerDegree = 3.14159265358979323846 / 180.0;

// Uniform and normal variates drawn from the raw 64-bit stream: the standard
// distributions are implementation defined, and the same seed should give the
// same data with every standard library.
class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}

  // [0, 1) with 53 random bits.
  double Unit() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double Uniform(double low, double high) { return low + (high - low) * Unit(); }
  // Marsaglia's polar method; the second variate is kept for the next call.
  double Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u, v, s;
    do {
      u = 2.0 * Unit() - 1.0;
      v = 2.0 * Unit() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double factor = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * factor;
    has_spare_ = true;
    return u * factor;
  }
  Eigen::Vector3d Normal3() {
    const double x = Normal(), y = Normal(), z = Normal();
    return {x, y, z};
  }
  Eigen::Vector3d Uniform3(double low, double high) {
    const double x = Uniform(low, high), y = Uniform(low, high), z = Uniform(low, high);
    return {x, y, z};
  }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// A uniformly random axis and an angle uniform in [0, max_deg].
Eigen::Matrix3d RandomRotation(Random& random, double max_deg = 180.0) {
  const Eigen::Vector3d axis = random.Normal3().normalized();
  return Exp(axis * (random.Uniform(0.0, max_deg) * kRadiansPerDegree));
}

// Absolute noise: rotation vector ~ N(0, rot_deg^2) per axis, applied on the
// right as in simulate.py.
void Perturb(Random& random, double rot_deg, double trans, Poses* poses) {
  if (rot_deg == 0.0 && trans == 0.0) return;
  for (Pose& pose : *poses) {
    const Eigen::Matrix3d delta = Exp(random.Normal3() * (rot_deg * kRadiansPerDegree));
    pose.topLeftCorner<3, 3>() = Eigen::Matrix3d(pose.topLeftCorner<3, 3>() * delta);
  }
  for (Pose& pose : *poses) pose.topRightCorner<3, 1>() += random.Normal3() * trans;
}

// The paper's relative noise (see SimulationOptions::noise_percent).
void PerturbRelative(Random& random, double fraction, Poses* poses) {
  if (fraction == 0.0) return;
  for (Pose& pose : *poses) {
    const Eigen::AngleAxisd angle_axis(Eigen::Matrix3d(pose.topLeftCorner<3, 3>()));
    const double angle = angle_axis.angle();
    const Eigen::Vector3d axis = angle_axis.axis();
    const double noisy_angle = angle + random.Normal() * fraction * std::abs(angle);
    Eigen::Vector3d noisy_axis = axis;
    for (int k = 0; k < 3; ++k) noisy_axis(k) += random.Normal() * fraction * std::abs(axis(k));
    Eigen::Vector3d noisy_translation = pose.topRightCorner<3, 1>();
    for (int k = 0; k < 3; ++k) {
      noisy_translation(k) += random.Normal() * fraction * std::abs(noisy_translation(k));
    }
    if (angle >= 1e-12) {
      pose.topLeftCorner<3, 3>() =
          Eigen::AngleAxisd(noisy_angle, noisy_axis.normalized()).toRotationMatrix();
    }
    pose.topRightCorner<3, 1>() = noisy_translation;
  }
}

}  // namespace

Simulation Simulate(const SimulationOptions& options) {
  if (options.n_parallel_locked < 0 || options.n_serial_locked < 0) {
    throw std::invalid_argument("measurement counts must be >= 0, got " +
                                std::to_string(options.n_parallel_locked) + " and " +
                                std::to_string(options.n_serial_locked));
  }
  if (!(options.noise_percent >= 0.0) || !std::isfinite(options.noise_percent)) {
    throw std::invalid_argument("noise_percent must be finite and >= 0, got " +
                                std::to_string(options.noise_percent));
  }
  if (options.noise_percent > 0.0 && (options.noise_deg != 0.0 || options.noise_mm != 0.0)) {
    throw std::invalid_argument(
        "noise_percent (relative) cannot be combined with noise_deg / noise_mm (absolute)");
  }
  if (!(options.noise_deg >= 0.0) || !(options.noise_mm >= 0.0) ||
      !std::isfinite(options.noise_deg) || !std::isfinite(options.noise_mm)) {
    throw std::invalid_argument("noise must be finite and >= 0, got " +
                                std::to_string(options.noise_deg) + " deg and " +
                                std::to_string(options.noise_mm) + " mm");
  }
  Random random(options.seed);
  Simulation sim;
  // Ground truth: tracker 1-2 m from the robot base, small tool and adapter.
  const Eigen::Vector3d direction = random.Normal3().normalized();
  const Eigen::Matrix3d base_rotation = RandomRotation(random);
  sim.Y = MakePose(base_rotation, direction * random.Uniform(1000.0, 2000.0));
  const Eigen::Matrix3d tool_rotation = RandomRotation(random);
  sim.X = MakePose(tool_rotation, random.Uniform3(-100.0, 100.0));
  const Eigen::Matrix3d adapter_rotation = RandomRotation(random);
  sim.Z = MakePose(adapter_rotation, random.Uniform3(-150.0, 150.0));

  const int n_c = options.n_parallel_locked;
  const int n = n_c + options.n_serial_locked;
  // Serial flange: rotations up to 75 degrees about varied axes around a home
  // orientation, positions in a 600 mm workspace.
  const Eigen::Matrix3d home = RandomRotation(random);
  sim.B.resize(n);
  for (Pose& flange : sim.B) {
    const Eigen::Matrix3d rotation = home * RandomRotation(random, 75.0);
    flange = MakePose(rotation, random.Uniform3(-300.0, 300.0) + Eigen::Vector3d(0, 0, 500.0));
  }
  // Parallel platform: +-40 mm, rotations up to 25 degrees when general.
  sim.C.resize(n);
  for (Pose& platform : sim.C) {
    const Eigen::Matrix3d rotation = options.parallel == ParallelKind::kGeneral
                                         ? RandomRotation(random, 25.0)
                                         : Eigen::Matrix3d::Identity();
    platform = MakePose(rotation, random.Uniform3(-40.0, 40.0) + Eigen::Vector3d(0, 0, 80.0));
  }
  sim.fixed.assign(n, Lock::kB);
  for (int i = 0; i < n_c; ++i) {
    sim.C[i] = sim.C[0];  // parallel manipulator locked
    sim.fixed[i] = Lock::kC;
  }
  for (int i = n_c + 1; i < n; ++i) sim.B[i] = sim.B[n_c];  // serial robot locked

  const Pose tool_from_marker = Invert(sim.X);
  sim.A.resize(n);
  for (int i = 0; i < n; ++i) sim.A[i] = sim.Y * sim.B[i] * sim.Z * sim.C[i] * tool_from_marker;
  const double fraction = options.noise_percent / 100.0;
  if (fraction > 0.0) {
    PerturbRelative(random, fraction, &sim.A);
    if (options.noise_on == NoiseOn::kABC) {
      PerturbRelative(random, fraction, &sim.B);
      PerturbRelative(random, fraction, &sim.C);
    }
  } else {
    Perturb(random, options.noise_deg, options.noise_mm, &sim.A);
    if (options.noise_on == NoiseOn::kABC) {
      Perturb(random, options.noise_deg, options.noise_mm, &sim.B);
      Perturb(random, options.noise_deg, options.noise_mm, &sim.C);
    }
  }
  return sim;
}

}  // namespace hybridreg
