// hybridreg-bench: time the D-K closed form and PN (from the D-K start) on seeded simulated
// data or on a CSV data file. Links only the core library.
//
//   hybridreg-bench [--n N] [--noise SPEC] [--noise-on A|ABC] [--parallel general|translational]
//                   [--input FILE.csv] [--repeats R] [--seed S] [--csv]
//
// Each method gets its own Time* function returning one BenchRow.

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <ceres/ceres.h>

#include <Eigen/Geometry>

#include "hybridreg/dk.hpp"
#include "hybridreg/model.hpp"
#include "hybridreg/pipeline.hpp"
#include "hybridreg/pn.hpp"
#include "hybridreg/pn_cost.hpp"
#include "hybridreg/residuals.hpp"
#include "hybridreg/simulate.hpp"
#include "hybridreg/uncertainty.hpp"

namespace {

// The simulation of the bench: --n measurements per lock group, seed 1 and the
// paper's relative protocol (1 % on A, B and C) by default.
hybridreg::SimulationOptions DefaultSimulation() {
  hybridreg::SimulationOptions simulation;
  simulation.noise_percent = 1.0;
  simulation.noise_on = hybridreg::NoiseOn::kABC;
  simulation.seed = 1;
  return simulation;
}

struct BenchConfig {
  hybridreg::SimulationOptions simulation = DefaultSimulation();
  bool noise_on_given = false;
  std::string input;  // CSV file instead of simulated data
  int repeats = 200;
  bool csv = false;
  // dk, pn-paper, pn-auto, all; or analysis, ceres-covariance (only when named)
  std::string method = "all";
};

struct Data {
  hybridreg::Poses A, B, C;
  std::vector<hybridreg::Lock> fixed;
};

struct BenchRow {
  std::string method;
  double median_us = 0.0;
  double min_us = 0.0;
  int iterations = 0;  // LM iterations (PN), 0 for D-K
  double cost = 0.0;   // eq. (10) at the answer
};

constexpr const char* kUsage =
    "usage: hybridreg-bench [--n N] [--noise SPEC] [--noise-on A|ABC]\n"
    "                       [--parallel general|translational] [--input FILE.csv]\n"
    "                       [--method dk|dk-pipeline|pn-paper|pn-auto|all|analysis|\n"
    "                                 ceres-covariance]\n"
    "                       [--repeats R] [--seed S] [--csv]\n"
    "  --n N         measurements per lock group (C locked, then B locked), >= 3; default 10\n"
    "  --noise SPEC  P% (the paper's relative protocol), Ddeg,Mmm (absolute, per axis) or 0;\n"
    "                default 1%\n"
    "  --noise-on    noise on A only or on A, B and C; default ABC for P%, A for Ddeg,Mmm\n"
    "  --parallel    parallel manipulator kind; default general\n"
    "  --input FILE  time on the measurements of a CSV file (hybridreg's format: header\n"
    "                fixed,A_x,A_y,A_z,A_qw,A_qx,A_qy,A_qz,B_...,C_...; fixed labels needed)\n"
    "  --method M    time only this method (the others still run once for PN's start);\n"
    "                default all\n"
    "  --repeats R   timed solves per method after a warm-up, >= 1; default 200\n"
    "  --seed S      simulation seed (unsigned 64-bit); default 1\n"
    "  --csv         print CSV instead of a table\n"
    "Methods: dk (closed form), dk-pipeline (what hybridreg.solve_dk runs in the core: checks,\n"
    "lock groups and their motion, D-K, residuals, messages), pn-paper (PN, eq. (10) unweighted) "
    "and pn-auto (PN, the\n"
    "default variance-component weighting), both PN from the D-K answer (not timed).\n";

// Thrown for a bad command line or input file; main() prints it as one line and exits 2.
struct UsageError {
  std::string message;
};

double ParseDouble(const std::string& what, const std::string& text) {
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(value)) {
    throw UsageError{what + " expects a finite number, got '" + text + "'"};
  }
  return value;
}

long long ParseInteger(const std::string& flag, const std::string& text) {
  char* end = nullptr;
  const long long value = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || end != text.c_str() + text.size()) {
    throw UsageError{flag + " expects an integer, got '" + text + "'"};
  }
  return value;
}

bool EndsWith(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// "1%", "0.1deg,0.5mm" or "0".
void ParseNoise(const std::string& text, hybridreg::SimulationOptions* simulation) {
  const std::string bad = "--noise expects P%, Ddeg,Mmm or 0, got '" + text + "'";
  simulation->noise_percent = simulation->noise_deg = simulation->noise_mm = 0.0;
  if (text == "0") return;
  if (EndsWith(text, "%")) {
    const double percent = ParseDouble("--noise", text.substr(0, text.size() - 1));
    if (percent < 0.0) throw UsageError{bad};
    simulation->noise_percent = percent;
    return;
  }
  const std::size_t comma = text.find(',');
  if (comma == std::string::npos) throw UsageError{bad};
  const std::string deg = text.substr(0, comma), mm = text.substr(comma + 1);
  if (!EndsWith(deg, "deg") || !EndsWith(mm, "mm")) throw UsageError{bad};
  simulation->noise_deg = ParseDouble("--noise", deg.substr(0, deg.size() - 3));
  simulation->noise_mm = ParseDouble("--noise", mm.substr(0, mm.size() - 2));
  if (simulation->noise_deg < 0.0 || simulation->noise_mm < 0.0) throw UsageError{bad};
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
    if (flag != "--n" && flag != "--noise" && flag != "--noise-on" && flag != "--parallel" &&
        flag != "--input" && flag != "--repeats" && flag != "--seed" && flag != "--method") {
      throw UsageError{"unknown flag '" + flag + "' (see --help)"};
    }
    if (i + 1 >= argc) throw UsageError{flag + " needs a value"};
    const std::string text = argv[++i];
    if (flag == "--n") {
      const long long n = ParseInteger(flag, text);
      if (n < 3 || n > 1000000) throw UsageError{"--n must be in [3, 1000000], got " + text};
      config->simulation.n_parallel_locked = config->simulation.n_serial_locked =
          static_cast<int>(n);
    } else if (flag == "--noise") {
      ParseNoise(text, &config->simulation);
    } else if (flag == "--noise-on") {
      if (text == "A") {
        config->simulation.noise_on = hybridreg::NoiseOn::kA;
      } else if (text == "ABC") {
        config->simulation.noise_on = hybridreg::NoiseOn::kABC;
      } else {
        throw UsageError{"--noise-on must be A or ABC, got '" + text + "'"};
      }
      config->noise_on_given = true;
    } else if (flag == "--parallel") {
      if (text == "general") {
        config->simulation.parallel = hybridreg::ParallelKind::kGeneral;
      } else if (text == "translational") {
        config->simulation.parallel = hybridreg::ParallelKind::kTranslational;
      } else {
        throw UsageError{"--parallel must be general or translational, got '" + text + "'"};
      }
    } else if (flag == "--input") {
      if (!EndsWith(text, ".csv")) {
        throw UsageError{"--input reads CSV files (.csv), got '" + text + "'"};
      }
      config->input = text;
    } else if (flag == "--method") {
      if (text != "dk" && text != "dk-pipeline" && text != "pn-paper" && text != "pn-auto" &&
          text != "all" && text != "analysis" && text != "ceres-covariance") {
        throw UsageError{
            "--method must be dk, dk-pipeline, pn-paper, pn-auto, all, analysis or "
            "ceres-covariance, got '" +
            text + "'"};
      }
      config->method = text;
    } else if (flag == "--repeats") {
      const long long repeats = ParseInteger(flag, text);
      if (repeats < 1 || repeats > 100000000) {
        throw UsageError{"--repeats must be in [1, 100000000], got " + text};
      }
      config->repeats = static_cast<int>(repeats);
    } else {  // --seed
      char* end = nullptr;
      const unsigned long long seed = std::strtoull(text.c_str(), &end, 10);
      if (text.empty() || text[0] == '-' || *end != '\0') {
        throw UsageError{"--seed expects an unsigned integer, got '" + text + "'"};
      }
      config->simulation.seed = seed;
    }
  }
  if (!config->noise_on_given) {
    config->simulation.noise_on =
        config->simulation.noise_percent > 0.0 ? hybridreg::NoiseOn::kABC : hybridreg::NoiseOn::kA;
  }
  return true;
}

Data Simulated(const BenchConfig& config) {
  hybridreg::Simulation sim = hybridreg::Simulate(config.simulation);
  return {std::move(sim.A), std::move(sim.B), std::move(sim.C), std::move(sim.fixed)};
}

std::vector<std::string> SplitFields(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream stream(line);
  std::string field;
  while (std::getline(stream, field, ',')) {
    const auto first = field.find_first_not_of(" \t\r");
    const auto last = field.find_last_not_of(" \t\r");
    fields.push_back(first == std::string::npos ? "" : field.substr(first, last - first + 1));
  }
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

// hybridreg's CSV format (docs/cli.md, "File formats"): a header naming the columns in any
// order, one measurement per line, positions then unit quaternions scalar first.
Data ReadCsv(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw UsageError{path + ": cannot open"};
  static const char* kParts[] = {"x", "y", "z", "qw", "qx", "qy", "qz"};
  std::map<std::string, int> column;
  Data data;
  std::string line;
  int line_number = 0;
  std::size_t columns = 0;
  while (std::getline(file, line)) {
    ++line_number;
    const std::string where = path + ": line " + std::to_string(line_number);
    const auto start = line.find_first_not_of(" \t\r");
    if (start == std::string::npos || line[start] == '#') continue;
    const std::vector<std::string> fields = SplitFields(line);
    if (column.empty()) {
      for (std::size_t k = 0; k < fields.size(); ++k) {
        if (!column.emplace(fields[k], static_cast<int>(k)).second) {
          throw UsageError{where + ": duplicate column '" + fields[k] + "'"};
        }
      }
      for (const char* pose : {"A", "B", "C"}) {
        for (const char* part : kParts) {
          const std::string name = std::string(pose) + "_" + part;
          if (column.count(name) == 0) throw UsageError{where + ": missing column " + name};
        }
      }
      columns = fields.size();
      continue;
    }
    if (fields.size() != columns) {
      throw UsageError{where + ": expected " + std::to_string(columns) + " fields, got " +
                       std::to_string(fields.size())};
    }
    for (const char* pose : {"A", "B", "C"}) {
      double v[7];
      for (int k = 0; k < 7; ++k) {
        const std::string name = std::string(pose) + "_" + kParts[k];
        v[k] = ParseDouble(where + ", column " + name, fields[column[name]]);
      }
      Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
      if (std::abs(q.norm() - 1.0) > 1e-3) {
        throw UsageError{where + ", columns " + pose + "_qw.." + pose +
                         "_qz: quaternion is not of unit norm"};
      }
      q.normalize();
      hybridreg::Pose T = hybridreg::MakePose(q.toRotationMatrix(), {v[0], v[1], v[2]});
      (*pose == 'A' ? data.A : *pose == 'B' ? data.B : data.C).push_back(T);
    }
    std::string label = column.count("fixed") ? fields[column["fixed"]] : "";
    if (label.size() == 1) label[0] = static_cast<char>(std::toupper(label[0]));
    if (label == "A" || label == "B" || label == "C") {
      data.fixed.push_back(static_cast<hybridreg::Lock>(label[0]));
    } else if (label.empty()) {
      data.fixed.push_back(hybridreg::Lock::kNone);
    } else {
      throw UsageError{where + ": fixed must be A, B, C or empty, got '" + label + "'"};
    }
  }
  if (data.A.empty()) throw UsageError{path + ": no measurements"};
  return data;
}

// Times `solve` (returning iterations) after a warm-up; per-solve times in microseconds.
template <typename Solve>
BenchRow TimeSolves(const std::string& method, int repeats, Solve solve) {
  const int warm_up = std::max(3, std::min(repeats / 10, 100));
  int iterations = 0;
  for (int i = 0; i < warm_up; ++i) iterations = solve();
  std::vector<double> times_us(repeats);
  for (int i = 0; i < repeats; ++i) {
    const auto start = std::chrono::steady_clock::now();
    iterations = solve();
    const auto stop = std::chrono::steady_clock::now();
    times_us[i] = std::chrono::duration<double, std::micro>(stop - start).count();
  }
  std::sort(times_us.begin(), times_us.end());
  const std::size_t mid = times_us.size() / 2;
  BenchRow row;
  row.method = method;
  row.median_us =
      times_us.size() % 2 == 1 ? times_us[mid] : 0.5 * (times_us[mid - 1] + times_us[mid]);
  row.min_us = times_us.front();
  row.iterations = iterations;
  return row;
}

void PrintRows(const BenchConfig& config, const Data& data, const std::vector<BenchRow>& rows) {
  const char* parallel =
      config.simulation.parallel == hybridreg::ParallelKind::kGeneral ? "general" : "translational";
  const char* noise_on = config.simulation.noise_on == hybridreg::NoiseOn::kA ? "A" : "ABC";
  char noise[64];
  if (config.simulation.noise_percent > 0.0) {
    std::snprintf(noise, sizeof(noise), "%g%%", config.simulation.noise_percent);
  } else {
    std::snprintf(noise, sizeof(noise), "%gdeg,%gmm", config.simulation.noise_deg,
                  config.simulation.noise_mm);
  }
  const std::string source = config.input.empty() ? "simulated" : config.input;
  if (config.csv) {
    std::printf(
        "method,n,data,parallel,noise,noise_on,seed,repeats,median_us,min_us,iterations,"
        "cost\n");
    for (const BenchRow& row : rows) {
      std::printf("%s,%zu,%s,%s,%s,%s,%llu,%d,%.3f,%.3f,%d,%.17g\n", row.method.c_str(),
                  data.A.size(), source.c_str(), parallel, noise, noise_on,
                  static_cast<unsigned long long>(config.simulation.seed), config.repeats,
                  row.median_us, row.min_us, row.iterations, row.cost);
    }
    return;
  }
  if (config.input.empty()) {
    std::printf("n = %d + %d, parallel %s, noise %s on %s, seed %llu, %d repeats\n",
                config.simulation.n_parallel_locked, config.simulation.n_serial_locked, parallel,
                noise, noise_on, static_cast<unsigned long long>(config.simulation.seed),
                config.repeats);
  } else {
    std::printf("%s: n = %zu, %d repeats\n", config.input.c_str(), data.A.size(), config.repeats);
  }
  std::printf("%-9s %12s %12s %6s %16s\n", "method", "median [us]", "min [us]", "iters",
              "cost eq. (10)");
  for (const BenchRow& row : rows) {
    std::printf("%-9s %12.2f %12.2f %6d %16.8g\n", row.method.c_str(), row.median_us, row.min_us,
                row.iterations, row.cost);
  }
}

// The 18 x 18 covariance by ceres::Covariance (DENSE_SVD, so that a
// near-gauge does not fail it) on PN's problem at X, Y, Z: what the analysis
// would cost with Ceres' own covariance (time here, memory with
// /usr/bin/time -f %M).
void CeresCovariance(const Data& data, const hybridreg::Pose& X, const hybridreg::Pose& Y,
                     const hybridreg::Pose& Z) {
  double blocks[6][4];
  for (int k = 0; k < 3; ++k) {
    const hybridreg::Pose& pose = k == 0 ? X : (k == 1 ? Y : Z);
    const Eigen::Quaterniond q(Eigen::Matrix3d(pose.topLeftCorner<3, 3>()));
    for (int j = 0; j < 4; ++j) blocks[2 * k][j] = q.coeffs()(j);
    for (int j = 0; j < 3; ++j) blocks[2 * k + 1][j] = pose(j, 3);
  }
  ceres::Problem problem;
  for (std::size_t i = 0; i < data.A.size(); ++i) {
    problem.AddResidualBlock(hybridreg::HybridResidualAnalytic::Create(hybridreg::PnMeasurement(
                                 data.A[i], data.B[i], data.C[i], 1.0, 1.0)),
                             nullptr, blocks[0], blocks[1], blocks[2], blocks[3], blocks[4],
                             blocks[5]);
  }
  for (int k = 0; k < 3; ++k) {
    problem.SetManifold(blocks[2 * k], new hybridreg::RightQuaternionManifold);
  }
  ceres::Covariance::Options options;
  options.algorithm_type = ceres::DENSE_SVD;
  ceres::Covariance covariance(options);
  std::vector<std::pair<const double*, const double*>> pairs;
  for (int a = 0; a < 6; ++a) {
    for (int b = a; b < 6; ++b) pairs.emplace_back(blocks[a], blocks[b]);
  }
  if (!covariance.Compute(pairs, &problem)) throw std::runtime_error("ceres::Covariance failed");
  double block[9];
  covariance.GetCovarianceBlockInTangentSpace(blocks[0], blocks[0], block);
}

std::vector<BenchRow> Run(const BenchConfig& config, const Data& data) {
  const auto timed = [&config](const char* method) {
    return config.method == "all" || config.method == method;
  };
  std::vector<BenchRow> rows;
  hybridreg::DkResult dk;
  const auto solve_dk = [&]() {
    dk = hybridreg::SolveDk(data.A, data.B, data.C, data.fixed);
    return 0;
  };
  BenchRow row;
  if (timed("dk")) {
    row = TimeSolves("dk", config.repeats, solve_dk);
    row.cost = hybridreg::ComputeResiduals(data.A, data.B, data.C, dk.X, dk.Y, dk.Z).cost;
    rows.push_back(row);
  } else {
    solve_dk();
  }
  if (timed("dk-pipeline")) {
    // The arrays and labels as they cross from Python: row-major (n, 4, 4).
    std::vector<double> arrays[3];
    const hybridreg::Poses* streams[3] = {&data.A, &data.B, &data.C};
    hybridreg::ArrayView views[3];
    for (int k = 0; k < 3; ++k) {
      for (const hybridreg::Pose& pose : *streams[k]) {
        const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> row_major = pose;
        arrays[k].insert(arrays[k].end(), row_major.data(), row_major.data() + 16);
      }
      views[k] = {arrays[k].data(), {static_cast<std::ptrdiff_t>(streams[k]->size()), 4, 4}};
    }
    std::vector<std::string> labels;
    for (hybridreg::Lock lock : data.fixed) {
      labels.push_back(lock == hybridreg::Lock::kNone ? ""
                                                      : std::string(1, static_cast<char>(lock)));
    }
    hybridreg::DkOutcome outcome;
    row = TimeSolves("dk-pipe", config.repeats, [&]() {
      outcome = hybridreg::RunDk(views[0], views[1], views[2], &labels, {});
      return 0;
    });
    row.cost = outcome.residuals.cost;
    rows.push_back(row);
  }
  if (config.method == "analysis") {
    row = TimeSolves("analysis", config.repeats, [&]() {
      hybridreg::AnalyzeSolution(data.A, data.B, data.C, dk.X, dk.Y, dk.Z, {});
      return 0;
    });
    rows.push_back(row);
  }
  if (config.method == "ceres-covariance") {
    row = TimeSolves("ceres-cov", config.repeats, [&]() {
      CeresCovariance(data, dk.X, dk.Y, dk.Z);
      return 0;
    });
    rows.push_back(row);
  }
  for (const bool paper : {true, false}) {
    const char* method = paper ? "pn-paper" : "pn-auto";
    if (!timed(method)) continue;
    hybridreg::PnRegistrationOptions options;
    options.weighting = paper ? hybridreg::PnWeighting::kFixed : hybridreg::PnWeighting::kAuto;
    hybridreg::PnRegistration pn;
    row = TimeSolves(method, config.repeats, [&]() {
      pn = hybridreg::RegisterPn(data.A, data.B, data.C, dk.X, dk.Y, dk.Z, options);
      return pn.iterations;
    });
    row.cost = pn.cost;
    rows.push_back(row);
  }
  return rows;
}

}  // namespace

int main(int argc, char** argv) {
  BenchConfig config;
  Data data;
  try {
    if (!ParseArgs(argc, argv, &config)) {
      std::fputs(kUsage, stdout);
      return 0;
    }
    data = config.input.empty() ? Simulated(config) : ReadCsv(config.input);
  } catch (const UsageError& error) {
    std::fprintf(stderr, "hybridreg-bench: error: %s\n", error.message.c_str());
    return 2;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "hybridreg-bench: error: %s\n", error.what());
    return 2;
  }
  try {
    PrintRows(config, data, Run(config, data));
  } catch (const std::exception& error) {
    std::fprintf(stderr, "hybridreg-bench: error: %s\n", error.what());
    return 2;
  }
  return 0;
}
