// hybridreg-bench: time the closed-form D-K solver on seeded simulated data.
//
//   hybridreg-bench [--n N] [--noise-deg D] [--noise-mm M] [--noise-on A|ABC]
//                   [--parallel general|translational] [--repeats R] [--seed S] [--csv]
//
// Each method gets its own Time* function returning one BenchRow, so further
// methods (e.g. PN) slot into main() beside TimeDk.

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "hybridreg/dk.hpp"
#include "hybridreg/simulate.hpp"

namespace {

struct BenchConfig {
  int n_per_group = 10;
  double noise_deg = 0.1;
  double noise_mm = 0.5;
  hybridreg::NoiseOn noise_on = hybridreg::NoiseOn::kA;
  hybridreg::ParallelKind parallel = hybridreg::ParallelKind::kGeneral;
  int repeats = 1000;
  std::uint64_t seed = 1;
  bool csv = false;
};

struct BenchRow {
  std::string method;
  double median_us = 0.0;
  double min_us = 0.0;
  double cost = 0.0;  // HybridCost of the final answer
};

constexpr const char* kUsage =
    "usage: hybridreg-bench [--n N] [--noise-deg D] [--noise-mm M] [--noise-on A|ABC]\n"
    "                       [--parallel general|translational] [--repeats R] [--seed S] [--csv]\n"
    "  --n N         measurements per lock group (C locked, then B locked), >= 3; default 10\n"
    "  --noise-deg   rotation noise per axis, degrees; default 0.1\n"
    "  --noise-mm    translation noise per axis, mm; default 0.5\n"
    "  --noise-on    noise on A only or on A, B and C; default A\n"
    "  --parallel    parallel manipulator kind; default general\n"
    "  --repeats R   timed solves per method, >= 1; default 1000\n"
    "  --seed S      simulation seed (unsigned 64-bit); default 1\n"
    "  --csv         print CSV instead of a table\n";

// Thrown for a bad command line; main() prints it as one line and exits 2.
struct UsageError {
  std::string message;
};

double ParseDouble(const std::string& flag, const char* text) {
  char* end = nullptr;
  const double value = std::strtod(text, &end);
  if (end == text || *end != '\0') {
    throw UsageError{flag + " expects a number, got '" + text + "'"};
  }
  return value;
}

long long ParseInteger(const std::string& flag, const char* text) {
  char* end = nullptr;
  const long long value = std::strtoll(text, &end, 10);
  if (end == text || *end != '\0') {
    throw UsageError{flag + " expects an integer, got '" + text + "'"};
  }
  return value;
}

// Returns false when --help was given.
bool ParseArgs(int argc, char** argv, BenchConfig* config) {
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--help" || flag == "-h") return false;
    if (flag == "--csv") {
      config->csv = true;
      continue;
    }
    if (flag != "--n" && flag != "--noise-deg" && flag != "--noise-mm" && flag != "--noise-on" &&
        flag != "--parallel" && flag != "--repeats" && flag != "--seed") {
      throw UsageError{"unknown flag '" + flag + "' (see --help)"};
    }
    if (i + 1 >= argc) throw UsageError{flag + " needs a value"};
    const char* value = argv[++i];
    const std::string text = value;
    if (flag == "--n") {
      const long long n = ParseInteger(flag, value);
      if (n < 3 || n > 1000000) throw UsageError{"--n must be in [3, 1000000], got " + text};
      config->n_per_group = static_cast<int>(n);
    } else if (flag == "--noise-deg" || flag == "--noise-mm") {
      const double noise = ParseDouble(flag, value);
      if (!(noise >= 0.0) || noise > 1e300) {
        throw UsageError{flag + " must be finite and >= 0, got " + text};
      }
      (flag == "--noise-deg" ? config->noise_deg : config->noise_mm) = noise;
    } else if (flag == "--noise-on") {
      if (text == "A") {
        config->noise_on = hybridreg::NoiseOn::kA;
      } else if (text == "ABC") {
        config->noise_on = hybridreg::NoiseOn::kABC;
      } else {
        throw UsageError{"--noise-on must be A or ABC, got '" + text + "'"};
      }
    } else if (flag == "--parallel") {
      if (text == "general") {
        config->parallel = hybridreg::ParallelKind::kGeneral;
      } else if (text == "translational") {
        config->parallel = hybridreg::ParallelKind::kTranslational;
      } else {
        throw UsageError{"--parallel must be general or translational, got '" + text + "'"};
      }
    } else if (flag == "--repeats") {
      const long long repeats = ParseInteger(flag, value);
      if (repeats < 1 || repeats > 100000000) {
        throw UsageError{"--repeats must be in [1, 100000000], got " + text};
      }
      config->repeats = static_cast<int>(repeats);
    } else {  // --seed
      if (text.empty() || text[0] == '-') {
        throw UsageError{"--seed expects an unsigned integer, got '" + text + "'"};
      }
      char* end = nullptr;
      const unsigned long long seed = std::strtoull(value, &end, 10);
      if (*end != '\0') throw UsageError{"--seed expects an unsigned integer, got '" + text + "'"};
      config->seed = seed;
    }
  }
  return true;
}

hybridreg::Simulation MakeData(const BenchConfig& config) {
  hybridreg::SimulationOptions options;
  options.n_parallel_locked = config.n_per_group;
  options.n_serial_locked = config.n_per_group;
  options.parallel = config.parallel;
  options.noise_deg = config.noise_deg;
  options.noise_mm = config.noise_mm;
  options.noise_on = config.noise_on;
  options.seed = config.seed;
  return hybridreg::Simulate(options);
}

// Times `solve` (returning the final HybridCost) after a warm-up; per-solve
// times in microseconds.
template <typename Solve>
BenchRow TimeSolves(const std::string& method, int repeats, Solve solve) {
  const int warm_up = std::max(10, repeats / 10);
  double cost = 0.0;
  for (int i = 0; i < warm_up; ++i) cost = solve();
  std::vector<double> times_us(repeats);
  for (int i = 0; i < repeats; ++i) {
    const auto start = std::chrono::steady_clock::now();
    cost = solve();
    const auto stop = std::chrono::steady_clock::now();
    times_us[i] = std::chrono::duration<double, std::micro>(stop - start).count();
  }
  std::sort(times_us.begin(), times_us.end());
  const std::size_t mid = times_us.size() / 2;
  BenchRow row;
  row.method = method;
  row.median_us = times_us.size() % 2 == 1 ? times_us[mid]
                                           : 0.5 * (times_us[mid - 1] + times_us[mid]);
  row.min_us = times_us.front();
  row.cost = cost;
  return row;
}

BenchRow TimeDk(const hybridreg::Simulation& sim, const BenchConfig& config) {
  return TimeSolves("dk", config.repeats, [&sim]() {
    const hybridreg::DkResult result = hybridreg::SolveDk(sim.A, sim.B, sim.C, sim.fixed);
    return result.selection_cost;
  });
}

void PrintRows(const BenchConfig& config, const std::vector<BenchRow>& rows) {
  const char* parallel =
      config.parallel == hybridreg::ParallelKind::kGeneral ? "general" : "translational";
  const char* noise_on = config.noise_on == hybridreg::NoiseOn::kA ? "A" : "ABC";
  if (config.csv) {
    std::printf(
        "method,n_per_group,parallel,noise_deg,noise_mm,noise_on,seed,repeats,median_us,min_us,"
        "cost\n");
    for (const BenchRow& row : rows) {
      std::printf("%s,%d,%s,%g,%g,%s,%llu,%d,%.3f,%.3f,%.17g\n", row.method.c_str(),
                  config.n_per_group, parallel, config.noise_deg, config.noise_mm, noise_on,
                  static_cast<unsigned long long>(config.seed), config.repeats, row.median_us,
                  row.min_us, row.cost);
    }
    return;
  }
  std::printf("n = %d + %d, parallel %s, noise %g deg / %g mm on %s, seed %llu, %d repeats\n",
              config.n_per_group, config.n_per_group, parallel, config.noise_deg,
              config.noise_mm, noise_on, static_cast<unsigned long long>(config.seed),
              config.repeats);
  std::printf("%-8s %12s %12s %14s\n", "method", "median [us]", "min [us]", "cost");
  for (const BenchRow& row : rows) {
    std::printf("%-8s %12.2f %12.2f %14.6g\n", row.method.c_str(), row.median_us, row.min_us,
                row.cost);
  }
}

}  // namespace

int main(int argc, char** argv) {
  BenchConfig config;
  try {
    if (!ParseArgs(argc, argv, &config)) {
      std::fputs(kUsage, stdout);
      return 0;
    }
  } catch (const UsageError& error) {
    std::fprintf(stderr, "hybridreg-bench: %s\n", error.message.c_str());
    return 2;
  }
  try {
    const hybridreg::Simulation sim = MakeData(config);
    std::vector<BenchRow> rows;
    rows.push_back(TimeDk(sim, config));
    PrintRows(config, rows);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "hybridreg-bench: %s\n", error.what());
    return 1;
  }
  return 0;
}
