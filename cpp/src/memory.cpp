#include "hybridreg/memory.hpp"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>

namespace hybridreg {
namespace {

using Bytes = unsigned long long;

// The first number in a file ("max" or a missing file: none).
std::optional<Bytes> ReadNumber(const std::string& path) {
  std::ifstream file(path);
  Bytes value = 0;
  if (file >> value) return value;
  return std::nullopt;
}

// The value of "key value" in a file of such lines (meminfo, memory.stat).
std::optional<Bytes> ReadField(const std::string& path, const std::string& key) {
  std::ifstream file(path);
  std::string name;
  Bytes value = 0;
  while (file >> name >> value) {
    if (name == key) return value;
    file.ignore(std::numeric_limits<std::streamsize>::max(), '\n');
  }
  return std::nullopt;
}

struct Cgroup {
  std::string root;      // where the hierarchy is mounted
  std::string path;      // this process' cgroup in it
  std::string limit;     // the file of the limit
  std::string usage;     // the file of the usage
  std::string inactive;  // the field of reclaimable page cache in memory.stat
};

// This process' memory cgroup: v2 ("0::/path") when the unified hierarchy
// is mounted at /sys/fs/cgroup, else v1 ("N:...memory...:/path").
std::optional<Cgroup> FindCgroup() {
  std::ifstream file("/proc/self/cgroup");
  std::string line;
  const bool v2 = std::ifstream("/sys/fs/cgroup/cgroup.controllers").good();
  while (std::getline(file, line)) {
    const std::size_t first = line.find(':');
    const std::size_t second = line.find(':', first + 1);
    if (first == std::string::npos || second == std::string::npos) continue;
    const std::string controllers = "," + line.substr(first + 1, second - first - 1) + ",";
    const std::string path = line.substr(second + 1);
    if (v2 && line.compare(0, 3, "0::") == 0) {
      return Cgroup{"/sys/fs/cgroup", path, "memory.max", "memory.current", "inactive_file"};
    }
    if (!v2 && controllers.find(",memory,") != std::string::npos) {
      return Cgroup{"/sys/fs/cgroup/memory", path, "memory.limit_in_bytes", "memory.usage_in_bytes",
                    "total_inactive_file"};
    }
  }
  return std::nullopt;
}

// The least free room under the limits of the cgroup and its ancestors; the
// page cache the kernel would reclaim first counts as free, as MemAvailable
// counts it.
std::optional<Bytes> CgroupHeadroom() {
  const std::optional<Cgroup> cgroup = FindCgroup();
  if (!cgroup) return std::nullopt;
  std::optional<Bytes> headroom;
  std::string path = cgroup->path;
  while (true) {
    const std::string dir = cgroup->root + (path == "/" ? "" : path) + "/";
    const std::optional<Bytes> limit = ReadNumber(dir + cgroup->limit);
    const std::optional<Bytes> usage = ReadNumber(dir + cgroup->usage);
    if (limit && usage) {
      const Bytes inactive = ReadField(dir + "memory.stat", cgroup->inactive).value_or(0);
      const Bytes used = *usage > inactive ? *usage - inactive : 0;
      const Bytes room = *limit > used ? *limit - used : 0;
      headroom = std::min(headroom.value_or(room), room);
    }
    if (path.empty() || path == "/") break;
    path = path.substr(0, path.rfind('/'));
  }
  return headroom;
}

std::string FormatBytes(double bytes) {
  constexpr double kMiB = 1024.0 * 1024.0;
  if (bytes >= 1024.0 * kMiB) return FormatG(bytes / (1024.0 * kMiB), 3) + " GiB";
  return FormatG(bytes / kMiB, 3) + " MiB";
}

}  // namespace

MemoryLimit AvailableMemory(bool read_system) {
  MemoryLimit limit{std::numeric_limits<std::size_t>::max(), "no known limit"};
  const auto lower = [&limit](Bytes bytes, const std::string& source) {
    if (bytes < limit.bytes) limit = {static_cast<std::size_t>(bytes), source};
  };
  if (read_system) {
    if (const auto kib = ReadField("/proc/meminfo", "MemAvailable:")) {
      lower(*kib * 1024, "MemAvailable");
    }
    if (const auto room = CgroupHeadroom()) lower(*room, "the cgroup memory limit");
  }
  if (const char* value = std::getenv(kMemoryLimitVariable)) {
    char* end = nullptr;
    const double mib = std::strtod(value, &end);
    if (end == value || *end != '\0' || !(mib >= 0.0)) {
      throw std::invalid_argument(std::string(kMemoryLimitVariable) +
                                  " must be a number of MiB, got '" + value + "'");
    }
    lower(static_cast<Bytes>(std::min(mib * 1024.0 * 1024.0, 1e18)), kMemoryLimitVariable);
  }
  return limit;
}

void CheckMemoryFits(const std::string& method, const ArrayView& A,
                     std::size_t bytes_per_measurement) {
  if (A.shape.size() != 3 || A.shape[0] <= 0) return;
  const auto n = static_cast<std::size_t>(A.shape[0]);
  const double needed = static_cast<double>(n) * static_cast<double>(bytes_per_measurement);
  const MemoryLimit limit = AvailableMemory(needed >= static_cast<double>(kSystemCheckBytes));
  if (needed <= static_cast<double>(limit.bytes)) return;
  throw std::invalid_argument(method + ": " + std::to_string(n) + " measurements need about " +
                              FormatBytes(needed) + " (" + std::to_string(bytes_per_measurement) +
                              " bytes each), more than the " +
                              FormatBytes(static_cast<double>(limit.bytes)) + " available (" +
                              limit.source + "); solve a subset or free memory");
}

}  // namespace hybridreg
