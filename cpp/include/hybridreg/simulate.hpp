#pragma once
// Seeded simulation of hybrid-robot registration data, the geometry of
// python/hybridreg/simulate.py (not its random stream):
// A_i = tracker_from_marker, X = marker_from_tool, Y = tracker_from_base,
// B_i = base_from_flange, Z = flange_from_platform, C_i = platform_from_tool,
// so that A_i X = Y B_i Z C_i. Lengths in mm.

#include <cstdint>
#include <vector>

#include "hybridreg/se3.hpp"

namespace hybridreg {

enum class ParallelKind {
  kGeneral,        // the platform moves in 6 DOF, rotations up to 25 degrees
  kTranslational,  // translation only, like the paper's triglide
};
enum class NoiseOn { kA, kABC };

struct SimulationOptions {
  int n_parallel_locked = 10;  // first measurements: C held (Lock::kC)
  int n_serial_locked = 10;    // then: B held (Lock::kB)
  ParallelKind parallel = ParallelKind::kGeneral;
  // Absolute Gaussian noise: rotation vector per axis (degrees), translation
  // per axis (mm), on A only or on A, B and C.
  double noise_deg = 0.0;
  double noise_mm = 0.0;
  // Relative noise, the paper's Section 5 protocol (python/hybridreg/simulate.py,
  // noise_percent): per pose, in angle-axis form, theta += N(0, (p theta)^2),
  // k_j += N(0, (p |k_j|)^2) and k renormalised, t_j += N(0, (p |t_j|)^2),
  // p = noise_percent / 100. Not combinable with noise_deg / noise_mm.
  double noise_percent = 0.0;
  NoiseOn noise_on = NoiseOn::kA;
  std::uint64_t seed = 0;  // seeds std::mt19937_64; the same seed gives the same data everywhere
};

struct Simulation {
  Poses A, B, C;
  std::vector<Lock> fixed;
  Pose X = Pose::Identity();  // ground truth, noise free
  Pose Y = Pose::Identity();
  Pose Z = Pose::Identity();
};

// Throws std::invalid_argument for negative counts, negative/non-finite noise,
// or relative and absolute noise together.
Simulation Simulate(const SimulationOptions& options = {});

}  // namespace hybridreg
