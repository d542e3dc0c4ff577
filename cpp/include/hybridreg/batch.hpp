#pragma once
// Many independent registrations at once, on std::threads: Monte-Carlo
// studies, or one registration per tracked tool. Each problem is solved
// exactly as the single-problem function would solve it (same code, same
// options), so the results are identical to single solves.

#include <vector>

#include "hybridreg/dk.hpp"
#include "hybridreg/pn.hpp"

namespace hybridreg {

// num_threads <= 0: std::thread::hardware_concurrency(). The problems are
// dealt out dynamically; each result lands at its problem's index. A problem
// that throws std::invalid_argument makes the batch throw it (after every
// thread has finished), prefixed with "problem k: " for the lowest such k.
std::vector<DkResult> SolveDkBatch(const std::vector<Poses>& A, const std::vector<Poses>& B,
                                   const std::vector<Poses>& C,
                                   const std::vector<std::vector<Lock>>& fixed,
                                   const DkOptions& options = {}, int num_threads = 0);

// RegisterPn of problem k from (X0[k], Y0[k], Z0[k]).
std::vector<PnRegistration> RegisterPnBatch(const std::vector<Poses>& A,
                                            const std::vector<Poses>& B,
                                            const std::vector<Poses>& C, const Poses& X0,
                                            const Poses& Y0, const Poses& Z0,
                                            const PnRegistrationOptions& options = {},
                                            int num_threads = 0);

}  // namespace hybridreg
