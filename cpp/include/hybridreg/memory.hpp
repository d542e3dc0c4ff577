#pragma once
// Refusal of a problem that cannot fit: before a pipeline allocates, it
// estimates the memory its solve needs from the number of measurements and
// compares it with the memory available, so that a huge input ends in a
// ValueError instead of the OOM killer.

#include <cstddef>
#include <string>

#include "hybridreg/validate.hpp"

namespace hybridreg {

// Peak resident memory above the loaded inputs, per measurement, of each
// pipeline, measured with bench/scale.py (n = 2e5 and 1e6) and rounded up.
inline constexpr std::size_t kDkBytesPerMeasurement = 700;
inline constexpr std::size_t kPnBytesPerMeasurement = 3200;
inline constexpr std::size_t kMlBytesPerMeasurement = 1100;

// Environment variable that caps the memory considered available, in MiB
// (for tests, and for users who want a solve to stay within a budget).
inline constexpr const char* kMemoryLimitVariable = "HYBRIDREG_MEMORY_LIMIT_MIB";

struct MemoryLimit {
  std::size_t bytes = 0;
  std::string source;  // "MemAvailable", "the cgroup limit", or the variable
};

// Smaller estimates are checked against kMemoryLimitVariable only: they
// cannot exhaust a working machine, and reading /proc and the cgroup files
// costs ~55 us, more than the whole D-K pipeline at n = 20.
inline constexpr std::size_t kSystemCheckBytes = std::size_t{64} << 20;

// The smallest of kMemoryLimitVariable and, when read_system, MemAvailable
// (/proc/meminfo) and the free room under every cgroup (v2 or v1) memory
// limit of this process.
MemoryLimit AvailableMemory(bool read_system);

// Throws std::invalid_argument naming n, the estimate and the limit when
// n * bytes_per_measurement exceeds AvailableMemory() (the system's read from
// kSystemCheckBytes on); n is the first
// dimension of A (other shapes are left to CheckPoses).
void CheckMemoryFits(const std::string& method, const ArrayView& A,
                     std::size_t bytes_per_measurement);

}  // namespace hybridreg
