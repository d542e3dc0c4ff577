#include "hybridreg/batch.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <stdexcept>
#include <string>
#include <thread>

namespace hybridreg {
namespace {

int ThreadCount(int requested, std::size_t problems) {
  int threads = requested > 0 ? requested : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::max(threads, 1);
  return static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(threads), problems));
}

void CheckCounts(std::size_t a, std::size_t b, std::size_t c, std::size_t other,
                 const char* other_name) {
  if (a != b || a != c || a != other) {
    throw std::invalid_argument("batch: A, B, C and " + std::string(other_name) +
                                " must hold the same number of problems, got " +
                                std::to_string(a) + ", " + std::to_string(b) + ", " +
                                std::to_string(c) + ", " + std::to_string(other));
  }
}

// Runs solve(k) for every k on the threads; per-problem exceptions are kept
// and the one of the lowest k is rethrown after all threads joined.
template <typename Result, typename Solve>
std::vector<Result> RunBatch(std::size_t count, int num_threads, Solve solve) {
  std::vector<Result> results(count);
  std::vector<std::exception_ptr> errors(count);
  std::atomic<std::size_t> next{0};
  const auto worker = [&]() {
    for (std::size_t k = next.fetch_add(1); k < count; k = next.fetch_add(1)) {
      try {
        results[k] = solve(k);
      } catch (...) {
        errors[k] = std::current_exception();
      }
    }
  };
  const int threads = ThreadCount(num_threads, count);
  std::vector<std::thread> pool;
  pool.reserve(threads > 1 ? threads - 1 : 0);
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();  // the calling thread works too
  for (std::thread& thread : pool) thread.join();
  for (std::size_t k = 0; k < count; ++k) {
    if (!errors[k]) continue;
    try {
      std::rethrow_exception(errors[k]);
    } catch (const std::invalid_argument& error) {
      throw std::invalid_argument("problem " + std::to_string(k) + ": " + error.what());
    }
  }
  return results;
}

}  // namespace

std::vector<DkResult> SolveDkBatch(const std::vector<Poses>& A, const std::vector<Poses>& B,
                                   const std::vector<Poses>& C,
                                   const std::vector<std::vector<Lock>>& fixed,
                                   const DkOptions& options, int num_threads) {
  CheckCounts(A.size(), B.size(), C.size(), fixed.size(), "fixed");
  return RunBatch<DkResult>(A.size(), num_threads, [&](std::size_t k) {
    return SolveDk(A[k], B[k], C[k], fixed[k], options);
  });
}

std::vector<PnRegistration> RegisterPnBatch(const std::vector<Poses>& A,
                                            const std::vector<Poses>& B,
                                            const std::vector<Poses>& C, const Poses& X0,
                                            const Poses& Y0, const Poses& Z0,
                                            const PnRegistrationOptions& options,
                                            int num_threads) {
  CheckCounts(A.size(), B.size(), C.size(), X0.size(), "X0");
  CheckCounts(A.size(), B.size(), C.size(), Y0.size(), "Y0");
  CheckCounts(A.size(), B.size(), C.size(), Z0.size(), "Z0");
  return RunBatch<PnRegistration>(A.size(), num_threads, [&](std::size_t k) {
    return RegisterPn(A[k], B[k], C[k], X0[k], Y0[k], Z0[k], options);
  });
}

}  // namespace hybridreg
