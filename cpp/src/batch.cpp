#include "hybridreg/batch.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <stdexcept>
#include <thread>

#include "hybridreg/interrupt.hpp"

namespace hybridreg {
namespace {

int ThreadCount(int requested, std::size_t problems) {
  int threads = requested > 0 ? requested : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::max(threads, 1);
  return static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(threads), problems));
}

// The problems of a (k, n, 4, 4) stack as (n, 4, 4) views.
std::vector<ArrayView> Split(const std::string& name, const ArrayView& stack) {
  const auto& shape = stack.shape;
  if (shape.size() != 4 || shape[2] != 4 || shape[3] != 4 || shape[0] == 0) {
    throw std::invalid_argument("expected " + name +
                                " to have shape (k, n, 4, 4) with k >= 1, got " + ShapeRepr(shape));
  }
  std::vector<ArrayView> problems(static_cast<std::size_t>(shape[0]));
  for (std::size_t k = 0; k < problems.size(); ++k) {
    problems[k].data = stack.data + k * static_cast<std::size_t>(shape[1]) * 16;
    problems[k].shape = {shape[1], 4, 4};
  }
  return problems;
}

struct Stacks {
  std::vector<ArrayView> a, b, c;
};

Stacks SplitAll(const ArrayView& A, const ArrayView& B, const ArrayView& C,
                const std::vector<std::vector<std::string>>& labels) {
  Stacks stacks{Split("A", A), Split("B", B), Split("C", C)};
  const std::size_t k = stacks.a.size();
  if (stacks.b.size() != k || stacks.c.size() != k) {
    throw std::invalid_argument("A, B and C must hold the same number of problems, got " +
                                std::to_string(k) + ", " + std::to_string(stacks.b.size()) + ", " +
                                std::to_string(stacks.c.size()));
  }
  if (!labels.empty() && labels.size() != k) {
    throw std::invalid_argument("fixed: expected " + std::to_string(k) +
                                " label lists (one per problem), got " +
                                std::to_string(labels.size()));
  }
  return stacks;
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
  CheckInterrupt();  // before any problem's error: every problem saw it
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

std::vector<DkOutcome> RunDkBatch(const ArrayView& A, const ArrayView& B, const ArrayView& C,
                                  const std::vector<std::vector<std::string>>& labels,
                                  const DkOptions& options, int num_threads) {
  const Stacks s = SplitAll(A, B, C, labels);
  return RunBatch<DkOutcome>(s.a.size(), num_threads, [&](std::size_t k) {
    return RunDk(s.a[k], s.b[k], s.c[k], labels.empty() ? nullptr : &labels[k], options);
  });
}

std::vector<PnOutcome> RunPnBatch(const ArrayView& A, const ArrayView& B, const ArrayView& C,
                                  const std::vector<std::vector<std::string>>& labels,
                                  const PnPipelineOptions& options, int num_threads) {
  const Stacks s = SplitAll(A, B, C, labels);
  return RunBatch<PnOutcome>(s.a.size(), num_threads, [&](std::size_t k) {
    return RunPn(s.a[k], s.b[k], s.c[k], labels.empty() ? nullptr : &labels[k], options);
  });
}

}  // namespace hybridreg
