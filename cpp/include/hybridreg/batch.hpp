#pragma once
// Many independent registrations at once, on std::threads: Monte-Carlo
// studies, or one registration per tracked tool. Each problem runs through
// the whole pipeline of a single solve (checks included, same code, same
// options), so the results are identical to single solves.

#include <string>
#include <vector>

#include "hybridreg/pipeline.hpp"

namespace hybridreg {

// Problem k of (k, n, 4, 4) stacks, on num_threads std::threads (<= 0:
// hardware concurrency), dealt out dynamically. labels: empty (detected) or
// one list per problem. An invalid problem makes the batch throw
// std::invalid_argument (after every thread has finished), prefixed with
// "problem k: " for the lowest such k.
std::vector<DkOutcome> RunDkBatch(const ArrayView& A, const ArrayView& B, const ArrayView& C,
                                  const std::vector<std::vector<std::string>>& labels,
                                  const DkOptions& options, int num_threads);
std::vector<PnOutcome> RunPnBatch(const ArrayView& A, const ArrayView& B, const ArrayView& C,
                                  const std::vector<std::vector<std::string>>& labels,
                                  const PnPipelineOptions& options, int num_threads);

}  // namespace hybridreg
