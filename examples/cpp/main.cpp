// Simulates a hybrid-robot registration problem, A_i X = Y B_i Z C_i, solves it by D-K and by
// PN (from the D-K answer) and prints each method's error against the ground truth. Exits 1
// when either misses the truth by more than the tolerances.

#include <algorithm>
#include <cstdio>
#include <utility>

#include "hybridreg/dk.hpp"
#include "hybridreg/pn.hpp"
#include "hybridreg/simulate.hpp"

using hybridreg::Pose;

constexpr double kToleranceDeg = 0.1;  // ten times the simulated noise
constexpr double kToleranceMm = 0.5;

// Prints the largest rotation (degrees) and translation (mm) error of X, Y and Z; true if
// both are within the tolerances.
bool Recovered(const char* method, const hybridreg::Simulation& truth, const Pose& x, const Pose& y,
               const Pose& z) {
  double deg = 0.0, mm = 0.0;
  for (const auto& [estimate, exact] : {std::pair{x, truth.X}, {y, truth.Y}, {z, truth.Z}}) {
    const double angle =
        hybridreg::RotationAngle(estimate.topLeftCorner<3, 3>(), exact.topLeftCorner<3, 3>());
    deg = std::max(deg, angle * 180.0 / 3.141592653589793);
    mm = std::max(mm, (estimate.topRightCorner<3, 1>() - exact.topRightCorner<3, 1>()).norm());
  }
  std::printf("%s: rotation error %.5f deg, translation error %.5f mm\n", method, deg, mm);
  return deg <= kToleranceDeg && mm <= kToleranceMm;
}

int main() {
  hybridreg::SimulationOptions options;  // 10 measurements with C locked, 10 with B locked
  options.noise_deg = 0.01;
  options.noise_mm = 0.05;
  options.seed = 7;
  const hybridreg::Simulation sim = hybridreg::Simulate(options);

  const hybridreg::DkResult dk = hybridreg::SolveDk(sim.A, sim.B, sim.C, sim.fixed);
  const hybridreg::PnRegistration pn = hybridreg::RegisterPn(sim.A, sim.B, sim.C, dk.X, dk.Y, dk.Z);
  const bool dk_ok = Recovered("D-K", sim, dk.X, dk.Y, dk.Z);
  const bool pn_ok = Recovered("PN", sim, pn.X, pn.Y, pn.Z);
  return dk_ok && pn_ok ? 0 : 1;
}
